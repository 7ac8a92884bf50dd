"""Closed-form contact mechanics and small scene builders for the physics tests.

Everything here is written from the formulas (the paper's Eqs. 1–8 as the README states
them, Hertz 1882, Johnson 1985), not taken from ``dem``, so that the tests compare the
engine against theory. SI units.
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


#: t_c = C (m*²/(R* E*² v))^(1/5) of an undamped Hertz impact: with δ_max from energy,
#: t_c = 2 ∫0^δmax dδ/√(v² − 8/5 E*√R* δ^(5/2)/m*) = 2 δ_max/v ∫0^1 dx/√(1 − x^(5/2)), and
#: ∫0^1 (1 − x^(5/2))^(−1/2) dx = (2/5) B(2/5, 1/2), so C = 2 (15/16)^(2/5) (2/5) B(2/5, 1/2)
#: = 2.86830...
HERTZ_TIME_CONSTANT = (2.0 * (15.0 / 16.0) ** 0.4 * 0.4 * math.gamma(0.4) * math.gamma(0.5)
                       / math.gamma(0.9))


def contact_time(m_eff, r_eff, es, v) -> float:
    """Undamped Hertz impact duration t_c = 2.8683 (m*²/(R* E*² v))^(1/5)."""
    return HERTZ_TIME_CONSTANT * (m_eff ** 2 / (r_eff * es ** 2 * v)) ** 0.2


def peak_overlap(m_eff, r_eff, es, v) -> float:
    """Undamped Hertz impact peak overlap δ_max = (15 m* v²/(16 E* √R*))^(2/5)."""
    return (15.0 * m_eff * v ** 2 / (16.0 * es * np.sqrt(r_eff))) ** 0.4


def static_overlap(weight, r_eff, es) -> float:
    """Overlap under a steady normal load: 4/3 E* √R* δ^(3/2) = weight."""
    return (3.0 * weight / (4.0 * es * math.sqrt(r_eff))) ** (2.0 / 3.0)


def beta(e) -> float:
    """β = ln e / √(ln²e + π²) (Eq. 4); 0 for e = 1."""
    return math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)


def tangential_stiffness(gs, r_eff, delta) -> float:
    """Mindlin's S_t = 8 G* √(R* δ_n) (Eq. 6)."""
    return 8.0 * gs * math.sqrt(r_eff * delta)


def stuck_contact_mode(s_t, m_damp, e, bodies) -> dict:
    """Tangential oscillation of a contact that sticks, bodies free to translate and rotate.

    A tangential force F at the contact point accelerates the contact point of each body i by
    F/m_i (translation) plus (I_i⁻¹ (a_i × F)) × a_i (rotation, a_i the arm from the centre
    of mass to the contact point); for a sphere (isotropic I_i) with F ⊥ a_i that is
    F a_i²/I_i. The relative tangential displacement u therefore obeys
    ü = −F Σ_i (1/m_i + a_i²/I_i) ≡ −F/m_t, with F = S_t u + c u̇ (Eqs. 5, 6):
        m_t ü + c u̇ + S_t u = 0,  c = 2√(5/6) |β| √(S_t m*)   (m* the damping mass of Eq. 6).
    A solid sphere on a fixed flat: m_t = m/(1 + m a²/I) = 2/7 m for a = R. The other degree
    of freedom (rolling without slip, u̇ = 0) is free and carries no force.

    ``bodies``: [(m_i kg, I_i kg m², a_i m)] of the bodies that move (a wall: none).
    Returns dict(m_t, c, omega0 = √(S_t/m_t), zeta = c/(2√(S_t m_t)), gamma = ζ ω0 (decay rate
    of the amplitude, 1/s), omega_d = ω0 √(1 − ζ²) (rad/s))."""
    m_t = 1.0 / sum(1.0 / m + a * a / i for m, i, a in bodies)
    c = 2.0 * math.sqrt(5.0 / 6.0) * abs(beta(e)) * math.sqrt(s_t * m_damp)
    omega0 = math.sqrt(s_t / m_t)
    zeta = c / (2.0 * math.sqrt(s_t * m_t))
    return dict(m_t=m_t, c=c, omega0=omega0, zeta=zeta, gamma=zeta * omega0,
                omega_d=omega0 * math.sqrt(1.0 - zeta ** 2))


def quaternion_matrix(q) -> np.ndarray:
    """Rotation matrix (body → world) of the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def linear_clump_integrals(centres):
    """Volume and principal moments (unit spheres, ρ = 1) of a union of unit spheres with
    centres on the x axis, from the circular cross-sections ρ(x) (1-D quadrature):
    V = ∫ π ρ² dx, I_axis = ∫ π/2 ρ⁴ dx, I_perp = ∫ (π ρ² (x − x_c)² + π/4 ρ⁴) dx."""
    from scipy.integrate import quad

    c = np.asarray(centres, float)

    def rho2(x):
        return max([1.0 - (x - ck) ** 2 for ck in c] + [0.0])

    lo, hi = c.min() - 1.0, c.max() + 1.0
    cuts = [0.5 * (a + b) for a, b in zip(c[:-1], c[1:])]
    opts = dict(points=cuts or None, epsabs=1e-13, epsrel=1e-12, limit=200)
    vol = quad(lambda x: math.pi * rho2(x), lo, hi, **opts)[0]
    xc = quad(lambda x: math.pi * rho2(x) * x, lo, hi, **opts)[0] / vol
    i_axis = quad(lambda x: math.pi / 2 * rho2(x) ** 2, lo, hi, **opts)[0]
    i_perp = quad(lambda x: math.pi * rho2(x) * (x - xc) ** 2 + math.pi / 4 * rho2(x) ** 2,
                  lo, hi, **opts)[0]
    return vol, i_axis, i_perp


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
