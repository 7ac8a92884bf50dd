"""Materials, interaction coefficients and the Hertz–Mindlin pair constants (Eqs. 3–8).

Everything is SI: Pa, kg/m³, metres, seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from dem.errors import check_range


@dataclass(frozen=True)
class Material:
    """A solid: ``density`` (kg/m³), ``shear_modulus`` G (Pa), ``poisson`` ν (−1 < ν < 0.5)."""

    name: str
    density: float
    shear_modulus: float
    poisson: float

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError("Material.name: must be a non-empty string")
        check_range(f"Material({self.name!r}).density", self.density, 0.0, math.inf, "kg/m³")
        check_range(f"Material({self.name!r}).shear_modulus", self.shear_modulus, 0.0, math.inf, "Pa")
        check_range(f"Material({self.name!r}).poisson", self.poisson, -1.0, 0.5, "")

    @property
    def youngs_modulus(self) -> float:
        """E = 2G(1+ν) in Pa."""
        return 2.0 * self.shear_modulus * (1.0 + self.poisson)


@dataclass(frozen=True)
class Interaction:
    """Collision coefficients of a material pair: restitution e in (0, 1], static friction
    μ_s ≥ 0, rolling friction μ_r ≥ 0 (dimensionless)."""

    restitution: float
    friction: float = 0.0
    rolling_friction: float = 0.0

    def __post_init__(self):
        check_range("Interaction.restitution", self.restitution, 0.0, 1.0, "", closed_high=True)
        check_range("Interaction.friction", self.friction, 0.0, math.inf, "", closed_low=True)
        check_range("Interaction.rolling_friction", self.rolling_friction, 0.0, math.inf, "",
                    closed_low=True)

    @property
    def damping_factor(self) -> float:
        """2√(5/6)|β| with β = ln e / √(ln²e + π²): F_d = −factor·√(S m*)·v (Eqs. 4, 6)."""
        ln_e = math.log(self.restitution)
        beta = ln_e / math.sqrt(ln_e * ln_e + math.pi * math.pi)
        return 2.0 * math.sqrt(5.0 / 6.0) * abs(beta)


def effective_youngs(a: Material, b: Material) -> float:
    """E* in Pa: 1/E* = (1−ν1²)/E1 + (1−ν2²)/E2."""
    return 1.0 / ((1 - a.poisson**2) / a.youngs_modulus + (1 - b.poisson**2) / b.youngs_modulus)


def effective_shear(a: Material, b: Material) -> float:
    """G* in Pa: 1/G* = 2(2−ν1)(1+ν1)/E1 + 2(2−ν2)(1+ν2)/E2."""
    return 1.0 / (2 * (2 - a.poisson) * (1 + a.poisson) / a.youngs_modulus
                  + 2 * (2 - b.poisson) * (1 + b.poisson) / b.youngs_modulus)


def rayleigh_time(radius: float, material: Material) -> float:
    """Rayleigh time T_R = πR√(ρ/G)/(0.1631ν + 0.8766) in s."""
    return (math.pi * radius * math.sqrt(material.density / material.shear_modulus)
            / (0.1631 * material.poisson + 0.8766))


def hertz_contact_time(m_eff: float, r_eff: float, e_eff: float, speed: float) -> float:
    """Duration (s) of an undamped Hertz impact at normal ``speed`` (m/s):
    t_c = 2.8683 (m*²/(R* E*² v))^(1/5)."""
    return 2.8683 * (m_eff**2 / (r_eff * e_eff**2 * speed)) ** 0.2


def hertz_peak_overlap(m_eff: float, r_eff: float, e_eff: float, speed: float) -> float:
    """Largest overlap (m) of an undamped Hertz impact: δ_max = (15 m* v² / (16 E* √R*))^(2/5)."""
    return (15.0 * m_eff * speed**2 / (16.0 * e_eff * math.sqrt(r_eff))) ** 0.4
