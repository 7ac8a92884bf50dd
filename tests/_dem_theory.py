"""Closed-form contact mechanics and small scene builders for the physics tests.

Everything here is written from the formulas (DESIGN.md, Eqs. 1–8, Hertz 1882, Johnson 1985),
not taken from ``dem``, so that the tests compare the engine against theory. SI units.
"""
from __future__ import annotations

import math

import numpy as np

import dem

#: Table 1 of the paper
SAND = dem.Material("sand", density=2678.0, shear_modulus=23e6, poisson=0.3)
STEEL = dem.Material("steel", density=7861.0, shear_modulus=79.98e9, poisson=0.29)
#: a stiff particle material (soda-lime glass)
GLASS = dem.Material("glass", density=2500.0, shear_modulus=25e9, poisson=0.25)

G = 9.81


def youngs(mat) -> float:
    """E = 2G(1+ν)."""
    return 2.0 * mat.shear_modulus * (1.0 + mat.poisson)


def e_star(a, b) -> float:
    """1/E* = (1−ν1²)/E1 + (1−ν2²)/E2."""
    return 1.0 / ((1 - a.poisson ** 2) / youngs(a) + (1 - b.poisson ** 2) / youngs(b))


def g_star(a, b) -> float:
    """1/G* = 2(2−ν1)(1+ν1)/E1 + 2(2−ν2)(1+ν2)/E2."""
    return 1.0 / (2 * (2 - a.poisson) * (1 + a.poisson) / youngs(a)
                  + 2 * (2 - b.poisson) * (1 + b.poisson) / youngs(b))


def sphere_mass(mat, diameter: float) -> float:
    return mat.density * math.pi / 6.0 * diameter ** 3


def contact_time(m_eff, r_eff, es, v) -> float:
    """Undamped Hertz impact duration t_c = 2.8683 (m*²/(R* E*² v))^(1/5)."""
    return 2.8683 * (m_eff ** 2 / (r_eff * es ** 2 * v)) ** 0.2


def peak_overlap(m_eff, r_eff, es, v) -> float:
    """Undamped Hertz impact peak overlap δ_max = (15 m* v²/(16 E* √R*))^(2/5)."""
    return (15.0 * m_eff * v ** 2 / (16.0 * es * np.sqrt(r_eff))) ** 0.4


def static_overlap(weight, r_eff, es) -> float:
    """Overlap under a steady normal load: 4/3 E* √R* δ^(3/2) = weight."""
    return (3.0 * weight / (4.0 * es * math.sqrt(r_eff))) ** (2.0 / 3.0)


def hertz_energy(delta, r_eff, es):
    """Elastic energy 8/15 E* √R* δ^(5/2) of a Hertz contact (0 where δ ≤ 0)."""
    d = np.clip(np.asarray(delta, float), 0.0, None)
    return 8.0 / 15.0 * es * np.sqrt(r_eff) * d ** 2.5


def interactions(materials, e, mu=0.0, mur=0.0) -> dict:
    """The same Interaction for every unordered pair of ``materials`` (names)."""
    it = dem.Interaction(restitution=e, friction=mu, rolling_friction=mur)
    names = list(materials)
    return {(a, b): it for i, a in enumerate(names) for b in names[i:]}


def wall_scene(mat, diameter, z0, velocity, e, mu=0.0, mur=0.0, gravity=(0.0, 0.0, 0.0),
               normal=(0.0, 0.0, 1.0), angular_velocity=None, **kw) -> dem.Scene:
    """One sphere of ``mat`` at height ``z0`` (m, centre, along ``normal``) above a steel Plane
    through the origin."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    return dem.Scene(
        materials=[mat, STEEL], interactions=interactions([mat.name, "steel"], e, mu, mur),
        particles=dem.Particles(mat.name, [diameter], [n * z0], [velocity],
                                None if angular_velocity is None else [angular_velocity]),
        walls=[dem.Plane((0.0, 0.0, 0.0), tuple(n), "steel")], gravity=gravity, **kw)


def random_rotation(rng) -> np.ndarray:
    """A uniformly random proper rotation matrix (det = +1)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def crossing_duration(t, d) -> float:
    """Duration of the positive stretch of d(t), zero crossings linearly interpolated."""
    pos = d > 0
    i0 = np.flatnonzero(~pos[:-1] & pos[1:])[0]
    i1 = np.flatnonzero(pos[:-1] & ~pos[1:])[-1]
    ta = t[i0] + (t[i0 + 1] - t[i0]) * (-d[i0]) / (d[i0 + 1] - d[i0])
    tb = t[i1] + (t[i1 + 1] - t[i1]) * (-d[i1]) / (d[i1 + 1] - d[i1])
    return tb - ta
