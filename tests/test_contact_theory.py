"""Physics verification of the contact model against closed-form theory (issue item 5).

Each test builds a small scene, runs it with the engine and compares a measured quantity with
the formula it must obey; the tolerance is stated in the test. Theory comes from
``_dem_theory`` (written from the formulas, not from ``dem``). Scenes are grouped by their
physics effects so that the step is compiled as few times as possible:
walls only · pairs only · gravity+walls+friction · walls+friction · gravity+walls+friction+
rolling · pairs+periodic · pairs+friction.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dem
from dem.core.engine import Engine
from dem.core.kernels.contact import normal_force
from dem.model.shapes import unit_shape
from dem.study.verification import gas_positions

from _dem_theory import (G, SAND, STEEL, contact_time, crossing_duration, e_star, g_star,
                         hertz_energy, interactions, peak_overlap, random_rotation, sphere_mass,
                         static_overlap, wall_scene)
from _dem_theory import linear_clump_integrals as _linear_clump_integrals

D = 5e-4            # m, sphere diameter (Table 1 fine fraction)
R = 0.5 * D
M = sphere_mass(SAND, D)
I_SPHERE = 0.4 * M * R * R
ES_WALL = e_star(SAND, STEEL)
ES_PAIR = e_star(SAND, SAND)
GS_WALL = g_star(SAND, STEEL)
V_APPROACH = 0.1    # m/s
#: impacts are started at several phases of the time-step grid: the restitution must hold
#: whatever the phase of the first contact step (a real run samples all of them)
PHASES = 8


def rayleigh(radius, mat):
    """T_R = πR√(ρ/G)/(0.1631ν + 0.8766)."""
    return math.pi * radius * math.sqrt(mat.density / mat.shear_modulus) / (0.1631 * mat.poisson + 0.8766)


def pair_scene(e, gap, mu=0.0, **kw):
    """Two sand spheres on the x axis, ``gap`` (m) apart, approaching head-on at V_APPROACH."""
    return dem.Scene(
        materials=[SAND], interactions=interactions(["sand"], e, mu),
        particles=dem.Particles("sand", [D, D], [[-R - gap / 2, 0, 0], [R + gap / 2, 0, 0]],
                                [[V_APPROACH / 2, 0, 0], [-V_APPROACH / 2, 0, 0]]),
        gravity=(0.0, 0.0, 0.0), **kw)


# ------------------------------------------------------------------ restitution (Eqs. 3, 4)
#: step as a fraction of T_R. At 0.1 T_R every phase of the first contact step gives e within
#: 2 %. At the default 0.2 T_R so does e >= 0.5; for e = 0.1 (about 15 steps per contact) single
#: phases scatter by up to ±7 %, and the test holds their mean (what a run with many impacts
#: sees) to 2 % and each phase to 7 %.
STEPS = [0.1, 0.2]


def _check_restitution(ratios, e, fraction):
    err = np.array(ratios) / e - 1
    worst = 0.02 if (fraction <= 0.1 or e >= 0.5) else 0.07
    assert bool(np.all(np.abs(err) <= worst)), f"e={e}: rebound/approach ratios {np.round(ratios, 5)} " \
        f"(relative errors {np.round(err, 4)}) not within {worst:.0%} of e"
    assert abs(err.mean()) <= 0.02, f"e={e}: mean relative error {err.mean():.4f} over phases exceeds 2 %"


@pytest.mark.parametrize("fraction", STEPS)
@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
def test_restitution_sphere_sphere(e, fraction):
    """Head-on sand–sand impact at 0.1 m/s: rebound/approach speed ratio equals e (see STEPS
    for the tolerance), for every phase of the first contact step."""
    dt = pair_scene(e, 1e-6, dt_fraction=fraction).dt
    ratios = []
    for k in range(PHASES):
        gap = 1e-6 + k / PHASES * V_APPROACH * dt
        ds = dem.run(pair_scene(e, gap, duration=2e-4, dt_fraction=fraction))
        x, v = ds.position.values[-1], ds.velocity.values[-1]
        assert x[1, 0] - x[0, 0] > D, "the spheres must have separated by the end of the run"
        ratios.append((v[1, 0] - v[0, 0]) / V_APPROACH)
    _check_restitution(ratios, e, fraction)


@pytest.mark.parametrize("fraction", STEPS)
@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
def test_restitution_sphere_wall(e, fraction):
    """Normal sand sphere–steel Plane impact at 0.1 m/s: v_out/v_in = e (see STEPS) for every
    phase of the first contact step."""
    dt = wall_scene(SAND, D, R + 1e-6, (0, 0, -V_APPROACH), e, dt_fraction=fraction).dt
    ratios = []
    for k in range(PHASES):
        z0 = R + 1e-6 + k / PHASES * V_APPROACH * dt
        ds = dem.run(wall_scene(SAND, D, z0, (0, 0, -V_APPROACH), e, duration=3e-4,
                                dt_fraction=fraction))
        assert ds.position.values[-1, 0, 2] > R, "the sphere must have left the wall"
        ratios.append(ds.velocity.values[-1, 0, 2] / V_APPROACH)
    _check_restitution(ratios, e, fraction)


# ------------------------------------------------------------------ Hertz impact (Eq. 3)
@pytest.mark.parametrize("target", ["sphere", "wall"])
def test_hertz_contact_time_and_peak_overlap(target):
    """Nearly elastic (e = 0.99) frictionless impact at 0.1 m/s, dt = 0.05 T_R, sampled every
    step: contact duration t_c = 2.8683 (m*²/(R* E*² v))^(1/5) and peak overlap
    δ_max = (15 m* v²/(16 E* √R*))^(2/5) within 3 %, the overlap computed from positions.
    Sphere–sphere: m* = m/2, R* = R/2, E* sand–sand; wall: m* = m, R* = R, E* sand–steel."""
    dt = 0.05 * rayleigh(R, SAND)
    if target == "sphere":
        sc = pair_scene(0.99, 2e-6, dt=dt, duration=1.2e-4, output_interval=dt)
        m_eff, r_eff, es = M / 2, R / 2, ES_PAIR
    else:
        sc = wall_scene(SAND, D, R + 1e-6, (0, 0, -V_APPROACH), 0.99, dt=dt, duration=1.2e-4,
                        output_interval=dt)
        m_eff, r_eff, es = M, R, ES_WALL
    ds = dem.run(sc)
    x, t = ds.position.values, ds.time.values
    if target == "sphere":
        delta = D - np.linalg.norm(x[:, 1] - x[:, 0], axis=1)
    else:
        delta = R - x[:, 0, 2]
    assert delta[0] < 0 and delta[-1] < 0, "the run must cover the whole contact"
    t_c = contact_time(m_eff, r_eff, es, V_APPROACH)
    d_max = peak_overlap(m_eff, r_eff, es, V_APPROACH)
    assert t_c / dt > 50, "the contact must be resolved by many steps"
    assert crossing_duration(t, delta) == pytest.approx(t_c, rel=0.03)
    assert delta.max() == pytest.approx(d_max, rel=0.03)


# ------------------------------------------------------------------ Eq. 3 itself
def test_normal_force_is_eq3_exactly_and_damping_is_eq4():
    """normal_force(δ, 0, R*, m*, E*, damp) returns 4/3 E* √R* δ^(3/2) (Eq. 3) to 1e-12
    relative for overlaps over five decades; with v_n ≠ 0 the damping part is
    −2√(5/6) β √(S_n m*) v_n with S_n = 2E*√(R*δ), β = ln e/√(ln²e + π²) (Eq. 4), 1e-12,
    and it opposes the approach (v_n < 0 pushes apart)."""
    r_eff, m_eff, es = R / 2, M / 2, ES_PAIR
    e = 0.3
    beta = math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)
    damp = 2.0 * math.sqrt(5.0 / 6.0) * abs(beta)
    for delta in [1e-10, 3e-9, 1e-7, 2.5e-6, 4e-5, 1.2e-4]:
        fn, total = normal_force(delta, 0.0, r_eff, m_eff, es, damp)
        expected = 4.0 / 3.0 * es * math.sqrt(r_eff) * delta ** 1.5
        assert fn == pytest.approx(expected, rel=1e-12, abs=0)
        assert total == pytest.approx(expected, rel=1e-12, abs=0)
        for vn in (-0.1, 0.03):
            fn, total = normal_force(delta, vn, r_eff, m_eff, es, damp)
            s_n = 2.0 * es * math.sqrt(r_eff * delta)
            f_d = -2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(s_n * m_eff) * (-vn)
            assert fn == pytest.approx(expected, rel=1e-12, abs=0)
            assert total - fn == pytest.approx(f_d, rel=1e-12, abs=0)
            assert (total - fn) * vn < 0, "the damping force must oppose the normal motion"


def test_sphere_resting_on_plane_settles_at_hertz_static_overlap():
    """A sand sphere released touching a steel plane under gravity comes to rest with
    4/3 E* √R δ^(3/2) = m g, i.e. δ = (3 m g/(4 E* √R))^(2/3), within 1 %."""
    sc = wall_scene(SAND, D, R, (0, 0, 0), 0.5, mu=0.5, gravity=(0, 0, -G), duration=4e-3)
    ds = dem.run(sc)
    delta = R - ds.position.values[-1, 0, 2]
    assert delta == pytest.approx(static_overlap(M * G, R, ES_WALL), rel=0.01)
    assert abs(ds.velocity.values[-1, 0, 2]) < 1e-9, "the sphere must have come to rest"


# ------------------------------------------------------------------ friction (Eqs. 5–7)
def test_oblique_impact_in_gross_sliding():
    """Sand sphere onto steel at v_n = 0.1, v_t = 1.0 m/s, μ = 0.3, e = 0.5, no gravity: the
    contact slides throughout (v_t/v_n > 7/2 μ(1+e)), so the tangential impulse is
    J_t = μ(1+e) m v_n and the spin left is ω = J_t R / I, I = 2/5 m R² (3 %).
    dt_fraction 0.1: the scene's impact check refuses the default step at 2 m/s."""
    vn, vt, mu, e = 0.1, 1.0, 0.3, 0.5
    assert vt / vn > 3.5 * mu * (1 + e)
    sc = wall_scene(SAND, D, R + 1e-6, (vt, 0, -vn), e, mu=mu, duration=2e-4, dt_fraction=0.1)
    ds = dem.run(sc)
    v, w = ds.velocity.values[-1, 0], ds.angular_velocity.values[-1, 0]
    assert ds.position.values[-1, 0, 2] > R, "the sphere must have left the wall"
    j_t = M * (vt - v[0])
    assert j_t == pytest.approx(mu * (1 + e) * M * vn, rel=0.03)
    # friction acts at −R ẑ against +x slip: torque (−R ẑ) × (−F x̂) = +R F ŷ
    assert w[1] == pytest.approx(j_t * R / I_SPHERE, rel=0.03)
    assert v[0] - w[1] * R > 0, "still sliding at the end (gross sliding throughout)"
    assert abs(v[1]) < 1e-12 and abs(w[0]) < 1e-6 and abs(w[2]) < 1e-6


def _incline(theta_deg, mu, duration=6e-3):
    th = math.radians(theta_deg)
    n = np.array([math.sin(th), 0.0, math.cos(th)])       # plane normal
    s = np.array([math.cos(th), 0.0, -math.sin(th)])      # down the slope
    d0 = static_overlap(M * G * math.cos(th), R, ES_WALL)
    sc = wall_scene(SAND, D, R - d0, (0, 0, 0), 0.5, mu=mu, gravity=(0, 0, -G), normal=n,
                    duration=duration, output_interval=1e-4)
    ds = dem.run(sc)
    t = ds.time.values
    v = ds.velocity.values[:, 0] @ s
    w = ds.angular_velocity.values[:, 0] @ np.cross(n, s)  # rolling spin axis n × s
    late = t > 1e-3                                          # after the settling transient
    a = np.polyfit(t[late], v[late], 1)[0]
    alpha = np.polyfit(t[late], w[late], 1)[0]
    return th, a, alpha


def test_sphere_rolls_down_incline_at_five_sevenths_g_sin_theta():
    """θ = 10°, μ = 0.5 (tan θ < 7/2 μ: rolls without slipping), no rolling friction: the
    acceleration along the slope is 5/7 g sin θ and the spin-up rate a/R, within 2 %; the
    fit starts 1 ms after release from the static overlap."""
    th, a, alpha = _incline(10.0, 0.5)
    assert math.tan(th) < 3.5 * 0.5
    assert a == pytest.approx(5.0 / 7.0 * G * math.sin(th), rel=0.02)
    assert alpha == pytest.approx(5.0 / 7.0 * G * math.sin(th) / R, rel=0.02)


def test_sphere_slides_down_steep_incline():
    """θ = 40°, μ = 0.2 (tan θ > 7/2 μ: slides): a = g(sin θ − μ cos θ) and the spin-up rate
    of the Coulomb torque μ m g cos θ R / I = 5/2 μ g cos θ / R, within 2 %."""
    th, a, alpha = _incline(40.0, 0.2)
    assert math.tan(th) > 3.5 * 0.2
    assert a == pytest.approx(G * (math.sin(th) - 0.2 * math.cos(th)), rel=0.02)
    assert alpha == pytest.approx(2.5 * 0.2 * G * math.cos(th) / R, rel=0.02)


# ------------------------------------------------------------------ rolling friction (Eq. 8)
def test_rolling_friction_decelerates_at_five_sevenths_mur_g_and_stops():
    """A sand sphere rolling on a steel plane (v0 = 0.05 m/s, ω0 = v0/arm, μ = 0.5,
    μ_r = 0.05) decelerates at 5/7 μ_r g (2 %) and stops at t = v0/a (2 %). After the stop
    nothing can feed it except the tangential spring's elastic energy at the stop,
    E_s = (m a)²/(2 S_t), S_t = 8G*√(Rδ) (≈ 3e-8 of the initial KE): KE stays below
    KE(stop) + E_s, the backward speed and spin stay below what E_s can give, and 15 ms later
    v and ω are zero to 1e-9 of their initial values (a chattering constant torque would
    keep ω at ± μ_r F_n R dt / I for ever)."""
    mur, v0 = 0.05, 0.05
    d0 = static_overlap(M * G, R, ES_WALL)
    arm = R - d0                                  # lever arm centre → contact point
    w0 = v0 / arm
    sc = wall_scene(SAND, D, arm, (v0, 0, 0), 0.5, mu=0.5, mur=mur, gravity=(0, 0, -G),
                    angular_velocity=(0, w0, 0), duration=1.0)
    en = Engine(sc)
    dt = sc.dt
    a_th = 5.0 / 7.0 * mur * G
    t_stop = v0 / a_th
    rec = []
    chunk = int(round(1e-3 / dt))
    while en.time < t_stop - 3e-3:
        en.advance(chunk)
        rec.append((en.time, en.bv[0, 0], en.bw[0, 1], en.kinetic_energy()))
    while en.time < t_stop + 15e-3:               # every step around and after the stop
        en.advance(1)
        rec.append((en.time, en.bv[0, 0], en.bw[0, 1], en.kinetic_energy()))
    t, v, w, ke = np.array(rec).T
    fit = (t > 5e-3) & (t < t_stop - 5e-3)
    a = -np.polyfit(t[fit], v[fit], 1)[0]
    assert a == pytest.approx(a_th, rel=0.02)
    k = int(np.argmax(w <= 0.0))                  # first sample with the spin stopped
    assert k > 0 and t[k] == pytest.approx(t_stop, rel=0.02)
    s_t = 8.0 * GS_WALL * math.sqrt(R * d0)
    e_s = (M * a_th) ** 2 / (2.0 * s_t) + ke[k]
    assert e_s < 1e-6 * ke[0]
    assert ke[k:].max() <= e_s, f"KE after the stop {ke[k:].max():.3e} J exceeds {e_s:.3e} J"
    assert v[k:].min() >= -math.sqrt(2 * e_s / M)
    assert w[k:].min() >= -math.sqrt(2 * e_s / I_SPHERE)
    assert abs(v[-1]) <= 1e-9 * v0 and abs(w[-1]) <= 1e-9 * w0


# ------------------------------------------------------------------ energy conservation
def test_no_energy_drift_in_elastic_frictionless_gas():
    """40 sand spheres in a box periodic on all axes, e = 1, μ = 0, no gravity, ~0.1 m/s:
    over hundreds of collisions the total energy KE + Σ 8/15 E* √R* δ^(5/2) (pairs by
    minimum image, computed here from positions) stays within 1e-3 of its start."""
    n, size = 40, 2.4e-3
    rng = np.random.default_rng(7)
    pts = gas_positions(n, size, 2.1 * R, rng)
    vel = rng.normal(0, V_APPROACH / math.sqrt(3), (n, 3))
    vel -= vel.mean(axis=0)
    sc = dem.Scene(materials=[SAND], interactions=interactions(["sand"], 1.0),
                   particles=dem.Particles("sand", np.full(n, D), pts, vel),
                   domain=dem.Box((0, 0, 0), (size,) * 3, (True, True, True)),
                   gravity=(0, 0, 0), duration=0.05, output_interval=1e-5)
    ds = dem.run(sc)
    x = ds.position.values
    i, j = np.triu_indices(n, 1)
    sep = x[:, i] - x[:, j]
    sep -= size * np.round(sep / size)
    delta = D - np.linalg.norm(sep, axis=2)
    energy = ds.kinetic_energy.values + hertz_energy(delta, R / 2, ES_PAIR).sum(axis=1)
    touching = delta > 0
    collisions = int(np.sum(touching[1:] & ~touching[:-1]))
    assert collisions >= 200, f"only {collisions} collisions"
    drift = np.abs(energy / energy[0] - 1.0)
    assert drift.max() < 1e-3, f"energy drift {drift.max():.2e} over {collisions} collisions"


# ------------------------------------------------------------------ clump mass properties
@pytest.mark.parametrize("name,centres", [("dimer", [-0.5, 0.5]), ("trimer", [-1.0, 0.0, 1.0])])
def test_linear_clump_mass_properties(name, centres):
    """Unit-sphere clumps in a line, centres one radius apart: the volume of the union
    (dimer closed form 2·4/3 π − π(4+d)(2−d)²/12, d = 1) and the principal moments
    I_axis = ∫ π/2 ρ⁴ dx, I_perp = ∫ (π ρ² x² + π/4 ρ⁴) dx match dem.model.shapes.unit_shape
    within 0.1 %; the sphere offsets lie on the axis of the smallest moment."""
    vol, i_axis, i_perp = _linear_clump_integrals(centres)
    if name == "dimer":
        d = 1.0
        closed = 2 * 4 / 3 * math.pi - math.pi * (4 + d) * (2 - d) ** 2 / 12
        assert vol == pytest.approx(closed, rel=1e-9)
    u = unit_shape(name)
    assert u.volume == pytest.approx(vol, rel=1e-3)
    np.testing.assert_allclose(np.sort(u.inertia), np.sort([i_axis, i_perp, i_perp]), rtol=1e-3)
    axis = np.argmin(u.inertia)
    np.testing.assert_allclose(np.sort(np.abs(u.offsets[:, axis])), np.sort(np.abs(centres)), atol=1e-6)
    np.testing.assert_allclose(np.delete(u.offsets, axis, axis=1), 0.0, atol=1e-6)


def test_clump_mass_follows_virtual_diameter_eq9():
    """A dimer Particles of virtual diameter d gets mass ρ π d³/6 (Eq. 9, 1e-9) and inertia
    ρ r⁵ I_unit with r = d/d_v, d_v = (6V/π)^(1/3) from the dimer's closed-form volume (0.1 %)."""
    d = 0.6e-3
    sc = dem.Scene(materials=[SAND], interactions=interactions(["sand"], 0.5),
                   particles=dem.Particles("sand", [d], [[0, 0, 0]], shape="dimer"),
                   gravity=(0, 0, 0), duration=1e-4)
    en = Engine(sc)
    assert en.bmass[0] == pytest.approx(SAND.density * math.pi * d ** 3 / 6, rel=1e-9)
    vol, i_axis, i_perp = _linear_clump_integrals([-0.5, 0.5])
    r = d / (6 * vol / math.pi) ** (1 / 3)
    np.testing.assert_allclose(np.sort(en.binertia[0]),
                               SAND.density * r ** 5 * np.sort([i_axis, i_perp, i_perp]), rtol=1e-3)


# ------------------------------------------------------------------ Newton's third law
def _set_state(engine, x, v, w):
    engine.bx[:] = x
    engine.bv[:] = v
    engine.bw[:] = w
    if getattr(engine, "sx", engine.bx) is not engine.bx:      # spheres: sphere = body centre
        engine.sx[:] = x


def _pair_step(d1, d2, x, v, w):
    sc = dem.Scene(materials=[SAND], interactions=interactions(["sand"], 0.3, 0.5),
                   particles=dem.Particles("sand", [d1, d2], [[-2e-3, 0, 0], [2e-3, 0, 0]], v, w),
                   gravity=(0, 0, 0), duration=1e-4)
    en = Engine(sc)
    _set_state(en, x, v, w)
    en.advance(1)
    return en.bx.copy(), en.bforce.copy(), en.btorque.copy()


unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(d1=st.floats(0.3e-3, 1.0e-3), d2=st.floats(0.3e-3, 1.0e-3),
       overlap=st.floats(0.005, 0.04), seed=st.integers(0, 2 ** 32 - 1))
def test_pair_force_third_law_angular_momentum_and_frame_invariance(d1, d2, overlap, seed):
    """Random overlapping sand pair with random velocities (≤ 0.1 m/s) and spins, friction on,
    one step: F_i = −F_j (1e-12), r_i×F_i + T_i + r_j×F_j + T_j = 0 (1e-9 of |F|·|r|), and
    the same configuration rotated by a random rotation Q gives Q F and Q T (1e-9)."""
    rng = np.random.default_rng(seed)
    r1, r2 = d1 / 2, d2 / 2
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    centre = rng.uniform(-1e-3, 1e-3, 3)
    dist = r1 + r2 - overlap * min(r1, r2)
    x = np.array([centre + 0.5 * dist * n, centre - 0.5 * dist * n])
    v = rng.uniform(-0.05, 0.05, (2, 3))
    w = rng.uniform(-1, 1, (2, 3)) * (0.05 / np.array([[r1], [r2]]))
    pos, f, tq = _pair_step(d1, d2, x, v, w)
    fmag = np.linalg.norm(f[0])
    assert fmag > 0, "the pair must be in contact"
    np.testing.assert_allclose(f[0], -f[1], rtol=0, atol=1e-12 * fmag)
    ang = np.cross(pos[0], f[0]) + tq[0] + np.cross(pos[1], f[1]) + tq[1]
    scale = fmag * (np.linalg.norm(pos[0]) + np.linalg.norm(pos[1]) + r1 + r2)
    np.testing.assert_allclose(ang, 0.0, rtol=0, atol=1e-9 * scale)
    q = random_rotation(rng)
    pos_q, f_q, tq_q = _pair_step(d1, d2, x @ q.T, v @ q.T, w @ q.T)
    np.testing.assert_allclose(f_q, f @ q.T, rtol=0, atol=1e-9 * fmag)
    np.testing.assert_allclose(tq_q, tq @ q.T, rtol=0, atol=1e-9 * fmag * (r1 + r2))
