"""Mechanics the contact and rotation laws must reproduce, against closed-form theory.

The checks of ``test_contact_theory`` (restitution, Hertz impacts at 3 %, sliding and rolling
on an incline, rolling friction on a wall, energy of a gas) do not depend on the tangential
stiffness, on the rotation of non-spherical clumps or on rolling friction between two
particles. These do: a stuck contact oscillating at Mindlin's S_t = 8G*√(R*δ) with its
damping (Eqs. 5, 6), the torque-free motion of symmetric clumps (Euler), the twist of two
spheres pressed together braked by T = μ_r F_n R_i (Eq. 7), and head-on elastic Hertz impacts
at 0.5 %. Everything is measured from the public ``dem.run`` dataset; theory comes from
``_dem_theory``. The scenes share three effect sets (one compiled step each): gravity +
pairs + walls + friction (stuck contacts, static loads) · the same with rolling friction
(twisting pair, Hertz impacts) · pairs + clumps (torque-free clumps).

``test_static_load_is_carried_by_the_elastic_force`` checks the static overlaps at 1e-3: it
found a defect of model version 2's implicit normal damping (see its docstring), fixed since.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import dem
from dem.model.shapes import unit_shape

from _dem_theory import (G, SAND, STEEL, contact_time, e_star, g_star, interactions,
                         linear_clump_integrals, peak_overlap, quaternion_matrix, sphere_mass,
                         static_overlap, stuck_contact_mode, tangential_stiffness)

ES_WALL, ES_PAIR = e_star(SAND, STEEL), e_star(SAND, SAND)
GS_WALL, GS_PAIR = g_star(SAND, STEEL), g_star(SAND, SAND)


def rayleigh(radius, mat):
    """T_R = πR√(ρ/G)/(0.1631ν + 0.8766)."""
    return math.pi * radius * math.sqrt(mat.density / mat.shear_modulus) / (0.1631 * mat.poisson + 0.8766)


def sphere(d):
    """(radius, mass, moment of inertia 2/5 m R²) of a sand sphere of diameter d."""
    m = sphere_mass(SAND, d)
    return 0.5 * d, m, 0.4 * m * (0.5 * d) ** 2


def stack(d_small, d_big):
    """A big sand sphere B resting on a steel plane z = 0 and a small one S resting on top of
    it, both at their static Hertz overlaps (so that nothing moves normally at the start):
    B on the wall carries (m_S + m_B) g, S on B carries m_S g with R* = R_S R_B/(R_S + R_B).
    Returns the centres (z of B, z of S) and the overlaps."""
    r_s, m_s, _ = sphere(d_small)
    r_b, m_b, _ = sphere(d_big)
    d_wall = static_overlap((m_s + m_b) * G, r_b, ES_WALL)
    r_pair = r_s * r_b / (r_s + r_b)
    d_pair = static_overlap(m_s * G, r_pair, ES_PAIR)
    z_b = r_b - d_wall
    return dict(z_b=z_b, z_s=z_b + r_b + r_s - d_pair, d_wall=d_wall, d_pair=d_pair, r_pair=r_pair)


def zero_crossings(t, y):
    """Times where y changes sign, linearly interpolated."""
    k = np.flatnonzero(np.signbit(y[:-1]) != np.signbit(y[1:]))
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def extrema(t, y):
    """Local extrema of |y| (uniform sampling), refined by the parabola through 3 samples:
    (times, |values|)."""
    a = np.abs(y)
    k = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:])) + 1
    y0, y1, y2 = a[k - 1], a[k], a[k + 1]
    curv = y0 - 2 * y1 + y2
    h = t[1] - t[0]
    return t[k] + h * (y0 - y2) / (2 * curv), y1 - (y0 - y2) ** 2 / (8 * curv)


# ------------------------------------------------------------------ Mindlin tangential stiffness
D_S = 5e-4            # m, the small sphere (Table 1 fine fraction)
D_HEAVY = 1e-2        # m, a base 8000 times heavier than the small sphere
V_KICK = 5e-5         # m/s, tangential speed given at t = 0 (the contact stays far below μ F_n)
E_STICK = 0.8         # restitution: ζ ≈ 0.12, the amplitude falls ×0.47 per period
MU_STICK = 0.5
DT_STICK = 0.05       # of T_R: ω_t dt = 0.028, γ dt = 0.0034


def test_stuck_contact_oscillates_at_mindlin_stiffness_with_eq6_damping():
    """A sand sphere W resting on a steel plane, and a sand sphere S resting on top of a sand
    sphere B 20 times larger that rests on the plane, each at its static Hertz overlap δ,
    are given a tangential speed of 5e-5 m/s (μ = 0.5 is never reached: the peak tangential
    force is at most 0.11 μ F_n). The contact sticks, and the relative tangential velocity of
    the contact points oscillates and decays as the free vibration of
        m_t ü + c u̇ + S_t u = 0,   S_t = 8 G* √(R* δ),   c = 2√(5/6)|β| √(S_t m*),
    with 1/m_t = Σ_bodies (1/m + a²/I) (``_dem_theory.stuck_contact_mode``: the tangential
    spring at the contact point drives translation and rotation, a = arm to the contact point;
    for a sphere on a flat m_t = m/(1 + m a²/I) = 2/7 m) and m* the damping mass of Eq. 6
    (wall: the sphere's mass; pair: m_S m_B/(m_S + m_B)). B, 8000 times heavier, counts as a
    free body (1.25e-4 of 1/m_t): its own wall contact's tangential mode is 10 times slower,
    which changes that share by 1 % (1e-6 of 1/m_t). Measured: the damped frequency
    ω_d = ω0 √(1−ζ²) from the zero crossings, the decay rate γ = ζ ω0 from the extrema of the
    first five periods.

    Tolerances: ω_d within 0.5 %. The velocity Verlet step shifts it by (ω dt)²/24 ≈ 3e-5, and
    the tangential damping, evaluated at the half-step velocity, lags by dt/2, which stiffens
    the contact by γ dt: +γ dt/2 ≈ 0.17 % in ω_d (the sphere pair: 0.13 %). The pair's R*
    is 5 % below R_S, which the tolerance tells apart (S_t ∝ √R*: 1.2 % in ω_d). γ within 1 %:
    with the damping at the half-step velocity one step multiplies the phase-space area by
    1 − 2γ dt, so the scheme decays at γ_num = −ln(1 − 2γ dt)/(2 dt) = γ (1 + γ dt + …):
    +0.34 % (pair 0.28 %); the extrema are located to 1e-6 by three-point parabolas at 220
    samples per period. Measured: ω_d +0.19 % / +0.15 %, γ +0.36 % / +0.29 % (wall / pair).
    A factor 2 in S_t (41 % in ω_d), the rotation left out of m_t (×√3.5) or a √2 in the
    damping mass (41 % in γ) fail."""
    r_s, m_s, i_s = sphere(D_S)
    r_b, m_b, i_b = sphere(D_HEAVY)
    st = stack(D_S, D_HEAVY)
    d_w = static_overlap(m_s * G, r_s, ES_WALL)
    dt = DT_STICK * rayleigh(r_s, SAND)
    sc = dem.Scene(
        materials=[SAND, STEEL], interactions=interactions(["sand", "steel"], E_STICK, MU_STICK),
        particles=dem.Particles("sand", [D_S, D_HEAVY, D_S],
                                [[-8e-3, 0, r_s - d_w], [0, 0, st["z_b"]], [0, 0, st["z_s"]]],
                                [[V_KICK, 0, 0], [0, 0, 0], [V_KICK, 0, 0]]),
        walls=[dem.Plane((0, 0, 0), (0, 0, 1), "steel")], gravity=(0, 0, -G),
        dt=dt, duration=1.2e-3, output_interval=dt)
    ds = dem.run(sc)
    t, v, w = ds.time.values, ds.velocity.values, ds.angular_velocity.values
    a_w, a_s, a_b = r_s - d_w, r_s - 0.5 * st["d_pair"], r_b - 0.5 * st["d_pair"]
    # contact-point velocity v + ω × a along x: arm a = −a ẑ below a centre, +a ẑ above it
    slip = {"wall": v[:, 0, 0] - a_w * w[:, 0, 1],
            "pair": (v[:, 2, 0] - a_s * w[:, 2, 1]) - (v[:, 1, 0] + a_b * w[:, 1, 1])}
    theory = {
        "wall": stuck_contact_mode(tangential_stiffness(GS_WALL, r_s, d_w), m_s, E_STICK,
                                   [(m_s, i_s, a_w)]) | dict(fn=m_s * G),
        "pair": stuck_contact_mode(tangential_stiffness(GS_PAIR, st["r_pair"], st["d_pair"]),
                                   m_s * m_b / (m_s + m_b), E_STICK,
                                   [(m_s, i_s, a_s), (m_b, i_b, a_b)]) | dict(fn=m_s * G)}
    report = {}
    for name, y in slip.items():
        th = theory[name]
        # the largest tangential force of the linear response: |F| ≤ v0 (√(S_t m_t) + c)
        peak = V_KICK * (th["omega0"] * th["m_t"] + th["c"])
        assert peak < 0.25 * MU_STICK * th["fn"], "the scene must stay far from sliding"
        assert th["omega0"] * dt < 0.03
        window = t < 5 * 2 * math.pi / th["omega_d"]
        tz = zero_crossings(t[window], y[window])
        assert tz.size >= 8, f"{name}: only {tz.size} zero crossings"
        omega_d = math.pi / np.polyfit(np.arange(tz.size), tz, 1)[0]
        te, ae = extrema(t[window], y[window])
        gamma = -np.polyfit(te, np.log(ae), 1)[0]
        report[name] = (omega_d / th["omega_d"] - 1, gamma / th["gamma"] - 1)
        assert omega_d == pytest.approx(th["omega_d"], rel=5e-3), f"{name}: ω_d {report[name]}"
        assert gamma == pytest.approx(th["gamma"], rel=1e-2), f"{name}: γ {report[name]}"
        assert abs(y[-1]) < 1e-3 * V_KICK, f"{name}: the slip must have died out (stuck contact)"
    print("relative errors (ω_d, γ):", report)


def test_static_load_is_carried_by_the_elastic_force():
    """A sand sphere S (0.5 mm) resting on a sand sphere B (1 mm) resting on a steel plane,
    e = 0.1, the default step, released at the static Hertz overlaps: at rest (v_n = 0) the
    damping force of Eq. 4 is zero, so the elastic Hertz forces carry the loads, m_S g at the
    pair and (m_S + m_B) g at the wall, and the overlaps 3 ms later are the static ones,
    δ = (3 F/(4 E* √R*))^(2/3), within 1e-3 (what is left of the settling: ζ ≈ 0.6, about 13
    normal periods; the spheres are checked to be at rest). The implicit normal damping must
    take the other forces into its end-of-step velocity for this: with the contact's own
    forces alone it carried the loads by an elastic force larger by 1 + damp ω_n dt/2, the
    overlaps 1.35 % (wall) and 1.85 % (pair) too deep (model version 2)."""
    r_s, m_s, _ = sphere(D_S)
    r_b, m_b, _ = sphere(1e-3)
    st = stack(D_S, 1e-3)
    sc = dem.Scene(
        materials=[SAND, STEEL], interactions=interactions(["sand", "steel"], 0.1, 0.5),
        particles=dem.Particles("sand", [1e-3, D_S], [[0, 0, st["z_b"]], [0, 0, st["z_s"]]]),
        walls=[dem.Plane((0, 0, 0), (0, 0, 1), "steel")], gravity=(0, 0, -G), duration=3e-3)
    ds = dem.run(sc)
    z = ds.position.values[-1, :, 2]
    assert np.all(np.abs(ds.velocity.values[-1]) < 1e-9), "the stack must be at rest"
    d_wall, d_pair = r_b - z[0], r_b + r_s - (z[1] - z[0])
    print(f"overlap errors: wall {d_wall / st['d_wall'] - 1:+.2e}, pair {d_pair / st['d_pair'] - 1:+.2e}")
    assert d_wall == pytest.approx(st["d_wall"], rel=1e-3)
    assert d_pair == pytest.approx(st["d_pair"], rel=1e-3)


# ------------------------------------------------------------------ rolling friction between particles
D_BASE = 1e-3         # m, the lower sphere of the twisting pair
MUR_PAIR, MUR_WALL = 0.05, 0.005
#: of T_R: fine enough that the samples (every 10 steps) place the stop within 0.5 %. (Model
#: version 2's implicit normal damping raised the elastic F_n of a static contact by
#: damp·ω_n·dt/2, 0.7–1 % at 0.2 T_R; see test_static_load_is_carried_by_the_elastic_force.)
DT_TWIST = 0.02


def test_twisting_pair_is_braked_by_constant_rolling_torque_and_stops_without_reversal():
    """A sand sphere S (0.5 mm) resting on a sand sphere B (1 mm) resting on a steel plane,
    the two spinning in opposite senses about their common vertical line (20 and −1.5 rad/s):
    no contact point slides (ω ∥ the normals), so only the rolling friction of Eq. 7 acts,
    T_i = −μ_r F_n R_i ω̂_i, on each particle with its own arm R_i to the contact point (EDEM's
    model brakes any spin, twist included). With F_n the static loads:
        S: I_S ω̇ = −μ_r,pair m_S g R_S
        B: I_B ω̇ = −μ_r,pair m_S g R_B − μ_r,wall (m_S + m_B) g R_B   (pair and wall add)
    (R_i = R − δ/2 at the pair, R − δ at the wall; δ/R ≤ 8e-5). Each spin falls linearly
    (slope within 0.5 %), stops within one step of ω0/|ω̇| and then stays exactly zero, never
    reversed (nothing else acts on the spin: zero to 1e-12 of ω0).

    Tolerance 0.5 %, on the slopes and on the stop times: the normal loads are static from
    the start (Hertz overlaps set exactly), the kick applies a constant torque exactly, δ/R
    moves the arms by < 1e-4, and the elastic F_n of a static contact is the load (DT_TWIST);
    using R* or the other particle's radius as the arm changes a slope by 33 % (S) or 25 % (B). The stop itself comes where
    the measured straight line reaches zero, within the sampling (10 steps)."""
    r_s, m_s, i_s = sphere(D_S)
    r_b, m_b, i_b = sphere(D_BASE)
    st = stack(D_S, D_BASE)
    w_s0, w_b0 = 20.0, -1.5
    dt = DT_TWIST * rayleigh(r_s, SAND)
    sc = dem.Scene(
        materials=[SAND, STEEL],
        interactions={("sand", "sand"): dem.Interaction(restitution=0.5, friction=0.5,
                                                        rolling_friction=MUR_PAIR),
                      ("sand", "steel"): dem.Interaction(restitution=0.5, friction=0.5,
                                                         rolling_friction=MUR_WALL)},
        particles=dem.Particles("sand", [D_BASE, D_S], [[0, 0, st["z_b"]], [0, 0, st["z_s"]]],
                                angular_velocity=[[0, 0, w_b0], [0, 0, w_s0]]),
        walls=[dem.Plane((0, 0, 0), (0, 0, 1), "steel")], gravity=(0, 0, -G), duration=6e-3,
        dt=dt, output_interval=10 * dt)
    ds = dem.run(sc)
    t, wz = ds.time.values, ds.angular_velocity.values[:, :, 2]
    alpha = {"S": MUR_PAIR * m_s * G * (r_s - 0.5 * st["d_pair"]) / i_s,
             "B": (MUR_PAIR * m_s * G * (r_b - 0.5 * st["d_pair"])
                   + MUR_WALL * (m_s + m_b) * G * (r_b - st["d_wall"])) / i_b}
    for name, k, w0 in (("B", 0, w_b0), ("S", 1, w_s0)):
        w = wz[:, k] * math.copysign(1.0, w0)           # spin magnitude along its own sense
        t_stop = abs(w0) / alpha[name]
        assert t_stop < 0.8 * t[-1]
        fit = (t > 0.05 * t_stop) & (t < 0.95 * t_stop)
        slope = -np.polyfit(t[fit], w[fit], 1)[0]
        assert slope == pytest.approx(alpha[name], rel=5e-3), f"{name}: {slope / alpha[name] - 1:+.2e}"
        stop = int(np.argmax(w <= 0.0))                 # first sample with the spin stopped
        assert stop > 0 and t[stop] == pytest.approx(t_stop, rel=5e-3)
        # where the measured straight line reaches zero, within the sampling interval
        t_line = t[fit][0] + w[fit][0] / slope
        assert t[stop - 1] - 2 * dt < t_line <= t[stop] + 2 * dt, f"{name}: stopped early or late"
        assert np.all(np.diff(w[:stop + 1]) <= 0), f"{name}: the spin must only decrease"
        assert np.all(np.abs(w[stop:]) <= 1e-12 * abs(w0)), f"{name}: spin after the stop (reversal)"
        np.testing.assert_allclose(ds.angular_velocity.values[:, k, :2], 0.0, atol=1e-12 * abs(w0))
        print(f"{name}: slope error {slope / alpha[name] - 1:+.2e}, stop {t[stop] / t_stop - 1:+.2e}")


# ------------------------------------------------------------------ Hertz impact at 0.5 %
@pytest.mark.parametrize("fraction", [0.02, 0.01])
def test_elastic_head_on_impact_matches_hertz_time_and_overlap_to_half_a_percent(fraction):
    """Head-on sand–sand impact at 0.1 m/s with e = 1 (β = 0: no damping at all), dt = 0.02
    and 0.01 T_R (t_c/dt ≈ 220 and 440), sampled every step: the contact duration
    t_c = 2.8683 (m*²/(R* E*² v))^(1/5) and the peak overlap δ_max = (15 m* v²/(16 E* √R*))^(2/5)
    (m* = m/2, R* = R/2) within 0.5 %, the rebound speed equal to the approach speed within
    1e-4. The tolerances: velocity Verlet's error over the contact is O((dt/t_c)²) ≈ 2e-5;
    sampling locates the crossings to linear interpolation (δ is linear in t there) and the
    peak to (π dt/t_c)²/2 ≈ 1e-4 below the true maximum; the energy of an elastic Verlet
    contact returns to its start after the contact to O((dt/t_c)²).

    The scene runs with the full step of the rolling-friction test (gravity, a wall, friction
    and rolling friction on): the impact is along x while both spheres fall along z under
    gravity, with identical z, so that their relative motion is that of free space (the normal
    stays x̂, the tangential slip and every spin stay zero: checked) and the wall, 1 m below,
    is never reached."""
    r, m, _ = sphere(D_S)
    v0 = 0.1
    dt = fraction * rayleigh(r, SAND)
    gap = 2e-6
    sc = dem.Scene(
        materials=[SAND, STEEL],
        interactions={("sand", "sand"): dem.Interaction(restitution=1.0, friction=0.5,
                                                        rolling_friction=0.05),
                      ("sand", "steel"): dem.Interaction(restitution=0.5, friction=0.5,
                                                         rolling_friction=0.05)},
        particles=dem.Particles("sand", [D_S, D_S], [[-r - gap / 2, 0, 0], [r + gap / 2, 0, 0]],
                                [[v0 / 2, 0, 0], [-v0 / 2, 0, 0]]),
        walls=[dem.Plane((0, 0, -1.0), (0, 0, 1), "steel")], gravity=(0.0, 0.0, -G),
        dt=dt, duration=7e-5, output_interval=dt, impact_speed=v0)
    ds = dem.run(sc)
    x, t, v = ds.position.values, ds.time.values, ds.velocity.values
    np.testing.assert_allclose(x[:, 0, 1:], x[:, 1, 1:], rtol=0, atol=1e-15,
                               err_msg="the pair must fall as one")
    np.testing.assert_allclose(ds.angular_velocity.values, 0.0, rtol=0, atol=1e-9)
    delta = D_S - (x[:, 1, 0] - x[:, 0, 0])
    assert delta[0] < 0 and delta[-1] < 0, "the run must cover the whole contact"
    t_c = contact_time(m / 2, r / 2, ES_PAIR, v0)
    d_max = peak_overlap(m / 2, r / 2, ES_PAIR, v0)
    assert t_c / dt > 200
    tz = zero_crossings(t, delta)
    assert tz.size == 2
    duration = tz[1] - tz[0]
    assert duration == pytest.approx(t_c, rel=5e-3), f"t_c error {duration / t_c - 1:+.2e}"
    assert delta.max() == pytest.approx(d_max, rel=5e-3), f"δ_max error {delta.max() / d_max - 1:+.2e}"
    assert (v[-1, 1, 0] - v[-1, 0, 0]) / v0 == pytest.approx(1.0, abs=1e-4)
    print(f"dt = {fraction} T_R: t_c {duration / t_c - 1:+.2e}, δ_max {delta.max() / d_max - 1:+.2e}, "
          f"rebound {(v[-1, 1, 0] - v[-1, 0, 0]) / v0 - 1:+.2e}")


# ------------------------------------------------------------------ torque-free clumps
#: symmetric clumps (I1 = I2 ≠ I3) and the regular tetrahedron (a spherical top)
CLUMPS = ("dimer", "trimer", "triangle", "quad", "tetrahedron")
W0 = 2000.0           # rad/s
D_CLUMP = 5e-4        # m, virtual diameter


def body_moments(name):
    """Principal moments (unit spheres, ρ = 1) in the body frame of ``dem.model.shapes`` (the
    frame the engine's orientations refer to). Dimer and trimer: from the exact 1-D integrals
    of ``_dem_theory.linear_clump_integrals``, the axis being the shape's smallest moment.
    Triangle, quad and tetrahedron have no closed form here: their moments are read from
    ``dem.model.shapes.unit_shape``, whose union quadrature is checked against the closed forms of
    the linear clumps in test_contact_theory::test_linear_clump_mass_properties (and agrees
    with them to 1e-5)."""
    u = unit_shape(name)
    if name in ("dimer", "trimer"):
        centres = np.sort(u.offsets[:, np.argmin(u.inertia)])
        _, i_axis, i_perp = linear_clump_integrals(centres)
        return np.where(np.arange(3) == np.argmin(u.inertia), i_axis, i_perp)
    return np.array(u.inertia, float)


def clump_run(dt, duration, output_interval):
    rng = np.random.default_rng(11)
    n = len(CLUMPS)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w_body = rng.normal(size=(n, 3))
    w_body *= W0 / np.linalg.norm(w_body, axis=1, keepdims=True)
    w_world = np.array([quaternion_matrix(q[k]) @ w_body[k] for k in range(n)])
    sc = dem.Scene(
        materials=[SAND], interactions=interactions(["sand"], 0.5),
        particles=dem.Particles("sand", np.full(n, D_CLUMP), [[5e-3 * k, 0, 0] for k in range(n)],
                                angular_velocity=w_world, shape=list(CLUMPS), orientation=q),
        gravity=(0, 0, 0), dt=dt, duration=duration, output_interval=output_interval,
        impact_speed=0.1)      # nothing ever touches: the spin's rim speed is no impact
    return q, w_world, dem.run(sc)


def torque_free_errors(q, w0, ds):
    """Per clump: energy error max |ω·L0/(ω0·L0) − 1| (2E = ω·L at constant L), the spread of
    |ω⊥| (the part of ω normal to L0) and of ω·L̂0, the measured rate of ω⊥ about L̂0 and the
    theory |L0|/I1 (Euler: ω = L/I1 + (1/I3 − 1/I1) L3 ê3 turns about L at L/I1)."""
    t, w = ds.time.values, ds.angular_velocity.values
    out = {}
    for k, name in enumerate(CLUMPS):
        inertia = body_moments(name)
        rot = quaternion_matrix(q[k])
        big_l = rot @ (inertia * (rot.T @ w0[k]))
        lhat = big_l / np.linalg.norm(big_l)
        par = w[:, k] @ lhat
        perp = w[:, k] - par[:, None] * lhat
        e1 = perp[0] / np.linalg.norm(perp[0])
        e2 = np.cross(lhat, e1)
        phase = np.unwrap(np.arctan2(perp @ e2, perp @ e1))
        i1 = np.median(inertia)                 # the moment repeated in a symmetric top
        out[name] = dict(energy=np.max(np.abs(par / par[0] - 1)),
                         perp=np.ptp(np.linalg.norm(perp, axis=1)) / W0,
                         rate=np.polyfit(t, phase, 1)[0], theory=np.linalg.norm(big_l) / i1,
                         spherical=np.ptp(inertia) < 1e-5 * inertia.max())
    return out


def test_torque_free_clumps_conserve_energy_and_momentum_and_precess_at_euler_rate():
    """Five clumps of 0.5 mm (dimer, trimer, triangle, quad: symmetric tops; the regular
    tetrahedron: a spherical top), no gravity, no contacts, random orientation and a random
    angular velocity of 2000 rad/s, for 50 ms (about 16 precessions), dt = 2 µs (ω dt = 4e-3).
    With L0 = R I R^T ω0 from the initial state:
    - the world ω of a symmetric top turns about L̂0 at the rate |L0|/I1 (I1 the moment about
      an axis normal to the symmetry axis), within 1e-4, its parts along and normal to L̂0
      constant: the spread of |ω⊥| and of ω·L̂0 (= 2E/|L|) below 1e-4 of |ω|;
    - the dataset's kinetic energy constant within 1e-4; the tetrahedron's ω constant.
    The bound 1e-4: a second-order rotation update with a bounded (not secular) error keeps
    these invariants to O((ω dt)²) = 1.6e-5 and the precession phase rate to the same order;
    the theory's moments (exact for the linear clumps, the engine's quadrature of
    ``dem.model.shapes`` differing from them by ≤ 2e-5, and the quadrature's I1 ≠ I2 by ≤ 2e-6)
    add ≤ 2e-5. 1e-4 leaves a factor 5 over the sum. A first-order update (phase error
    ω dt = 4e-3 in the rate) or a secular drift (ω t (ω dt)² = 1.6e-3 over ω t = 100 rad)
    fail. Measured: invariants ≤ 8e-6 (the linear clumps' moments; triangle, quad,
    tetrahedron ≤ 2e-7, scaling as dt³), rates ≤ 8e-7."""
    dt, duration = 2e-6, 0.05
    q, w0, ds = clump_run(dt, duration, 1e-4)
    res = torque_free_errors(q, w0, ds)
    ke = ds.kinetic_energy.values
    ke_err = np.max(np.abs(ke / ke[0] - 1))
    print(f"kinetic energy of the dataset: {ke_err:.1e}")
    assert ke_err < 1e-4, f"kinetic energy varies by {ke_err:.2e}"
    for name, r in res.items():
        print(f"{name}: energy {r['energy']:.1e}, |ω⊥| spread {r['perp']:.1e}, "
              f"rate error {r['rate'] / r['theory'] - 1:+.1e}")
        assert r["energy"] < 1e-4, f"{name}: 2E/|L| drifts by {r['energy']:.2e}"
        assert r["perp"] < 1e-4, f"{name}: |ω⊥| varies by {r['perp']:.2e} of |ω|"
        if r["spherical"]:
            np.testing.assert_allclose(ds.angular_velocity.values[:, CLUMPS.index(name)],
                                       np.broadcast_to(w0[CLUMPS.index(name)], (ds.time.size, 3)),
                                       rtol=0, atol=1e-4 * W0)
        else:
            assert r["rate"] == pytest.approx(r["theory"], rel=1e-4), \
                f"{name}: precession {r['rate']:.6g} rad/s, Euler {r['theory']:.6g} rad/s"
