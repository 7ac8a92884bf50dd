"""Stability hard cases (issue item 6): near-coincident centres, fast impacts, a bed at
Γ = 30, rolling friction at ω ≈ 0, a step at its limit, insertion into a crowded region.

A run that goes unstable must stop with InstabilityError naming particle, step and cause and
never return a dataset; a run that is stable must also be right (theory, stated tolerance).
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

import dem
from dem.core.engine import Engine
from dem.core.scene import IMPACT_STEP_FRACTION

from _dem_theory import (G, GLASS, SAND, STEEL, contact_time, e_star, interactions, peak_overlap,
                         sphere_mass, static_overlap, wall_scene)

D = 5e-4
R = 0.5 * D
M = sphere_mass(SAND, D)


def _instability_message_ok(msg, particle):
    """The message names the particle, the step and the cause (the overlap bound)."""
    return (re.search(rf"\bparticle {particle}\b", msg) is not None
            and re.search(r"\bstep \d+", msg) is not None
            and "overlap" in msg)


def _impact_limit(scene):
    """The largest step the scene accepts (s), from its own limits."""
    return min(scene.rayleigh_step(), IMPACT_STEP_FRACTION * scene.impact_contact_time())


# ------------------------------------------------------------------ near-coincident centres
def test_scene_refuses_overlapping_start_naming_both_particles():
    """Particles overlapping at t = 0 (here near-coincident centres, 1 nm apart, and exactly
    coincident ones across two groups) are refused with a ValueError naming both particles
    by their index in the scene."""
    x = np.array([[k * 1e-3, 0.0, 0.0] for k in range(6)])
    x[5] = x[2] + (0.0, 0.0, 1e-9)
    with pytest.raises(ValueError, match=r"particles 2 and 5\b"):
        dem.Scene(materials=[SAND], interactions=interactions(["sand"], 0.5),
                  particles=dem.Particles("sand", np.full(6, D), x), gravity=(0, 0, 0))
    a = dem.Particles("sand", np.full(3, D), x[:3])
    b = dem.Particles("sand", [D, D], [[5e-3, 0, 0], x[1]])
    with pytest.raises(ValueError, match=r"particles 1 and 4\b"):
        dem.Scene(materials=[SAND], interactions=interactions(["sand"], 0.5),
                  particles=[a, b], gravity=(0, 0, 0))


@pytest.mark.parametrize("separation", [0.0, 1e-15, 1e-12, 0.3 * R])
def test_coincident_centres_forced_into_engine_raise_instability_not_nan(separation):
    """Two spheres forced into (near-)coincident centres behind the scene's back: the first
    step stops with InstabilityError naming the particle, step 1 and the overlap bound
    (overlap ≥ 1.7 R > overlap_limit 0.5), and leaves no NaN in the engine's state."""
    sc = dem.Scene(materials=[SAND], interactions=interactions(["sand"], 0.5),
                   particles=dem.Particles("sand", [D, D], [[0, 0, 0], [2e-3, 0, 0]],
                                           [[0.01, 0, 0], [0, 0, 0]]),
                   gravity=(0, 0, 0), duration=1e-4)
    en = Engine(sc)
    en.bx[1] = en.bx[0] + (0.0, 0.0, separation)
    if en.sx is not en.bx:
        en.sx[:] = en.bx
    with pytest.raises(dem.InstabilityError) as info:
        en.advance(10)
    msg = str(info.value)
    assert re.search(r"\bparticle [01]\b", msg) and re.search(r"\bstep 1\b", msg) and "overlap" in msg, msg
    for arr in (en.bx, en.bv, en.bw, en.bforce, en.btorque):
        assert np.all(np.isfinite(arr))


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("steps", [1, 10])
def test_a_spin_made_nan_behind_the_scenes_back_stops_the_run_naming_that_particle(threads, steps):
    """Five spheres apart, falling; particle 3's angular velocity set to NaN behind the scene's
    back (particle 1 waits to be fed, so the active bodies are not every body): the first step
    stops with InstabilityError naming particle 3, step 1 and the NaN, on 1 and 2 threads,
    whether it is a call's last step (its second half kick in the body stage) or not (in the
    next step's ``move``)."""
    x = np.array([[k * 2e-3, 0.0, 0.0] for k in range(5)])
    sc = dem.Scene(materials=[SAND], interactions=interactions(["sand"], 0.5),
                   particles=dem.Particles("sand", np.full(5, D), x, release_time=[0, 1.0, 0, 0, 0]),
                   duration=1e-3)
    en = Engine(sc, threads=threads)
    en.bw[3] = (0.0, np.nan, 0.0)
    with pytest.raises(dem.InstabilityError) as info:
        en.advance(steps)
    msg = str(info.value)
    assert re.search(r"\bparticle 3\b", msg) and re.search(r"\bstep 1\b", msg) and "NaN" in msg, msg


# ------------------------------------------------------------------ fast impacts
def test_impact_beyond_overlap_bound_raises_not_nan():
    """A sand sphere at 50 m/s onto steel, undamped (e = 1), at a step the impact check
    accepts: Hertz theory puts the peak overlap at 0.69 R > overlap_limit 0.5, so the run
    stops with InstabilityError (particle 0, the step, the overlap bound) and returns nothing."""
    v = 50.0
    probe = wall_scene(SAND, D, R + 1e-6, (0, 0, -v), 1.0, dt=1e-10, duration=4e-5)
    sc = wall_scene(SAND, D, R + 1e-6, (0, 0, -v), 1.0, dt=0.5 * _impact_limit(probe), duration=4e-5)
    assert peak_overlap(M, R, e_star(SAND, STEEL), v) / R > 1.2 * sc.overlap_limit
    result = None
    with pytest.raises(dem.InstabilityError) as info:
        result = dem.run(sc)
    assert result is None
    assert _instability_message_ok(str(info.value), 0), str(info.value)


def test_glass_sphere_at_10_m_s_is_stable_and_rebounds_with_e():
    """A 1 mm glass sphere (G = 25 GPa, ρ = 2500, ν = 0.25) at 10 m/s onto steel, e = 0.5,
    default dt: no error, peak overlap ratio at most the undamped Hertz value (+1 %), and
    v_out/v_in = e within 2 % for every phase of the first contact step."""
    d, e, v = 1e-3, 0.5, 10.0
    r = d / 2
    dt = wall_scene(GLASS, d, r + 1e-6, (0, 0, -v), e).dt
    bound = peak_overlap(sphere_mass(GLASS, d), r, e_star(GLASS, STEEL), v) / r
    ratios = []
    for k in range(8):
        sc = wall_scene(GLASS, d, r + 1e-6 + k / 8 * v * dt, (0, 0, -v), e, duration=5e-6)
        ds = dem.run(sc)
        assert ds.position.values[-1, 0, 2] > r, "the sphere must have left the wall"
        assert ds.attrs["max_overlap_ratio"] <= 1.01 * bound
        assert np.all(np.isfinite(ds.velocity.values))
        ratios.append(ds.velocity.values[-1, 0, 2] / v)
    err = np.array(ratios) / e - 1
    assert bool(np.all(np.abs(err) <= 0.02)), \
        f"rebound/approach ratios {np.round(ratios, 5)} (relative errors {np.round(err, 4)}) not within 2 % of e"


def test_sand_at_10_m_s_default_step_is_refused():
    """The same 10 m/s impact with Table 1 sand (0.5 mm): the default step (0.2 T_R) exceeds a
    tenth of the Hertz contact time and the scene is refused with StepTooLargeError."""
    with pytest.raises(dem.StepTooLargeError, match="impact") as info:
        wall_scene(SAND, D, R + 1e-6, (0, 0, -10.0), 0.2, duration=5e-5)
    assert isinstance(info.value, ValueError)


def test_sand_at_10_m_s_tiny_step_ends_in_instability_error():
    """Sand at 10 m/s, e = 0.2, at half the largest accepted step, with overlap_limit 0.04:
    the peak overlap is at least e^0.8 times the undamped Hertz value (the energy left at
    the peak is at least e² of the impact energy) = 0.053 R > 0.04, so the run ends in
    InstabilityError naming particle 0, the step and the overlap bound; no dataset."""
    v, e, limit = 10.0, 0.2, 0.04
    probe = wall_scene(SAND, D, R + 1e-6, (0, 0, -v), e, dt=1e-10)
    sc = wall_scene(SAND, D, R + 1e-6, (0, 0, -v), e, dt=0.5 * _impact_limit(probe),
                    duration=5e-5, overlap_limit=limit)
    assert e ** 0.8 * peak_overlap(M, R, e_star(SAND, STEEL), v) / R > 1.2 * limit
    result = None
    with pytest.raises(dem.InstabilityError) as info:
        result = dem.run(sc)
    assert result is None
    msg = str(info.value)
    assert _instability_message_ok(msg, 0) and f"{limit:g}" in msg, msg


# ------------------------------------------------------------------ vibrated bed, Γ = 30
def test_bed_on_plate_vibrating_at_gamma_30():
    """64 sand spheres (0.5–1 mm, Table 1 contacts) on a steel plate vibrating vertically at
    50 Hz with Γ = Aω²/g = 30, box periodic in x, y: three cycles run without error or NaN,
    nobody is lost, the bed takes off (Γ > 1), no centre ever gets below the plate by the
    overlap bound, and no contact is harder than a head-on Hertz impact at the scene's own
    fastest-impact bound (worst pair or sphere–plate)."""
    f, gamma = 50.0, 30.0
    omega = 2 * math.pi * f
    amp = gamma * G / omega ** 2
    size = 5e-3
    rng = np.random.default_rng(3)
    grid = (np.arange(4) + 0.5) * size / 4
    pos = np.array([[a, b, 0.6e-3 + 1.1e-3 * k] for k in range(4) for a in grid for b in grid])
    n = len(pos)
    diam = rng.uniform(0.5e-3, 1.0e-3, n)
    inter = {("sand", "sand"): dem.Interaction(0.1, 0.545, 0.01),
             ("sand", "steel"): dem.Interaction(0.2, 0.5, 0.01)}
    plate = dem.Plane((0, 0, 0), (0, 0, 1), "steel", dem.Vibration(f, amp, (0, 0, 1)))
    sc = dem.Scene(materials=[SAND, STEEL], interactions=inter,
                   particles=dem.Particles("sand", diam, pos), walls=[plate],
                   domain=dem.Box((0, 0, -amp - 5e-3), (size, size, 0.1), (True, True, False)),
                   duration=3 / f, output_interval=1e-4, dt_fraction=0.15)
    ds = dem.run(sc)
    z, t = ds.position.values[:, :, 2], ds.time.values
    assert int(ds.active.values[-1]) == n
    for name in ("position", "velocity", "angular_velocity"):
        assert np.all(np.isfinite(ds[name].values)), name
    assert ds.attrs["max_overlap_ratio"] < sc.overlap_limit
    plate_z = amp * np.sin(omega * t)
    gap = (z - plate_z[:, None]) / (0.5 * diam[None, :])
    assert gap.min() > 1.0 - sc.overlap_limit, f"a centre got {gap.min():.3f} R above the plate"
    assert z.max() > pos[:, 2].max() + amp, "at Γ = 30 the bed must take off"
    vb = sc.fastest_impact()
    m = sphere_mass(SAND, 1.0) * diam ** 3
    rad = 0.5 * diam
    i, j = np.triu_indices(n, 1)
    pair = peak_overlap(m[i] * m[j] / (m[i] + m[j]), rad[i] * rad[j] / (rad[i] + rad[j]),
                        e_star(SAND, SAND), vb) / np.minimum(rad[i], rad[j])
    wall = peak_overlap(m, rad, e_star(SAND, STEEL), vb) / rad
    assert ds.attrs["max_overlap_ratio"] <= max(pair.max(), wall.max())


# ------------------------------------------------------------------ rolling friction at ω ≈ 0
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_rolling_friction_at_near_zero_spin(mu):
    """A sand sphere settled on a steel plane (μ_r = 0.1) is given ω0 = 1e-6 rad/s: ω decays
    to 0 and stays there (|ω| ≤ 1e-9 ω0 at the end), its sign never flips (no value below
    −1e-6 ω0; a chattering constant torque would flip it by μ_r F_n R dt/I ≈ 2e4 ω0 each
    step), and there is no energy gain. With μ = 0 the kinetic energy never increases
    (1e-9 KE0); with μ = 0.5 the tangential spring may hand back part of the energy it
    stored, so KE may rise but never above KE0 (the sphere has no other energy to give)."""
    w0 = 1e-6
    d0 = static_overlap(M * G, R, e_star(SAND, STEEL))
    sc = wall_scene(SAND, D, R - d0, (0, 0, 0), 0.5, mu=mu, mur=0.1, gravity=(0, 0, -G),
                    duration=1.0)
    en = Engine(sc)
    en.advance(int(round(5e-3 / sc.dt)))          # settle the start-up bounce (≈ 30 decay times)
    assert np.abs(en.bv[0]).max() < 1e-12
    en.bw[0] = (0.0, w0, 0.0)
    ke0 = en.kinetic_energy()
    assert ke0 == pytest.approx(0.5 * 0.4 * M * R * R * w0 ** 2, rel=1e-3)
    w, ke = [], []
    for _ in range(2000):
        en.advance(1)
        w.append(en.bw[0].copy())
        ke.append(en.kinetic_energy())
    w, ke = np.array(w), np.array(ke)
    assert np.abs(w[-1]).max() <= 1e-9 * w0
    assert bool(w[:, 1].min() >= -1e-6 * w0), \
        f"ω_y reversed to {w[:, 1].min():.3e} rad/s (ω0 = {w0:g}); flips in {int(np.sum(w[:, 1] < 0))} of 2000 steps"
    if mu == 0.0:
        assert np.abs(w[:, [0, 2]]).max() == 0.0
        assert np.diff(np.r_[ke0, ke]).max() <= 1e-9 * ke0
    else:
        assert ke.max() <= ke0 * (1 + 1e-9)


# ------------------------------------------------------------------ a step at its limit
@pytest.mark.parametrize("case", ["impact-limited sand", "rayleigh-limited glass"])
def test_step_at_its_limit(case):
    """dt equal to the largest accepted step: 1.01× is refused (StepTooLargeError), 1.0× runs,
    and v_out/v_in is within 5 % of e (e = 0.5) for several contact phases. Sand at 0.1 m/s
    is bounded by the impact check, slow (5 mm/s) glass by the Rayleigh time."""
    mat, d, v = (SAND, D, 0.1) if case.startswith("impact") else (GLASS, 1e-3, 0.005)
    r, e = d / 2, 0.5
    probe = wall_scene(mat, d, r + 1e-6, (0, 0, -v), e, dt=1e-12)
    t_r, t_i = probe.rayleigh_step(), IMPACT_STEP_FRACTION * probe.impact_contact_time()
    assert (t_i < t_r) == case.startswith("impact")
    limit = min(t_r, t_i)
    t_c = contact_time(sphere_mass(mat, d), r, e_star(mat, STEEL), v)
    with pytest.raises(dem.StepTooLargeError):
        wall_scene(mat, d, r + 1e-6, (0, 0, -v), e, dt=1.01 * limit)
    ratios = []
    for k in range(4):
        gap = 1e-6 + k / 4 * v * limit
        sc = wall_scene(mat, d, r + gap, (0, 0, -v), e, dt=limit, duration=(gap / v + 3 * t_c))
        assert sc.dt == limit
        ds = dem.run(sc)
        assert ds.position.values[-1, 0, 2] > r, "the sphere must have left the wall"
        ratios.append(ds.velocity.values[-1, 0, 2] / v)
    err = np.array(ratios) / e - 1
    assert bool(np.all(np.abs(err) <= 0.05)), \
        f"at dt = {limit:.3e} s: ratios {np.round(ratios, 5)} (relative errors {np.round(err, 4)})"


# ------------------------------------------------------------------ insertion into a crowd
V_OCC = 0.2     # m/s, speed of the particle leaving the first release spot


@pytest.fixture(scope="module")
def crowded_feed():
    """Sphere 0 starts at the origin moving +x at V_OCC; spheres 1–8 form a touching 2×2×2
    block at rest 3 mm away. Sphere 9 waits (release 1 µs) on sphere 0's start, exactly
    coincident; spheres 10, 11 wait (release 2 µs) on the centres of block spheres 1 and 6,
    which never move. No gravity, no walls."""
    s = D * (1 + 1e-6)
    block = [[3e-3 + a * s, 3e-3 + b * s, c * s] for a in range(2) for b in range(2) for c in range(2)]
    pos = [[0, 0, 0]] + block + [[0, 0, 0], block[0], block[5]]
    vel = [[V_OCC, 0, 0]] + [[0, 0, 0]] * 11
    rel = [0.0] * 9 + [1e-6, 2e-6, 2e-6]
    sc = dem.Scene(materials=[SAND], interactions=interactions(["sand"], 0.5),
                   particles=dem.Particles("sand", np.full(12, D), pos, vel, release_time=rel),
                   gravity=(0, 0, 0), duration=4e-3, output_interval=2e-5)
    return sc, dem.run(sc)


def test_insertion_waits_for_a_free_spot_in_a_crowd(crowded_feed):
    """Release spots occupied at their release time are not filled on top of the occupant:
    sphere 9 appears only once sphere 0 has moved a diameter away (t ≥ 2R/V_OCC, and within
    50 steps plus one output interval of it) at its own spot and at rest; 10 and 11, whose
    spots stay occupied, keep waiting; no particle is lost (12 = 10 in the run + 2 waiting,
    nobody leaves once in), and no two particles ever overlap by more than 1e-3 R."""
    sc, ds = crowded_feed
    x, t = ds.position.values, ds.time.values
    inside = ~np.isnan(x[:, :, 0])
    t_clear = D / V_OCC
    first = t[np.argmax(inside[:, 9])]
    assert inside[:, 9].any()
    assert t_clear <= first <= t_clear + 50 * sc.dt + sc.output_interval
    k = int(np.argmax(inside[:, 9]))
    np.testing.assert_allclose(x[k, 9], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(ds.velocity.values[k, 9], [0, 0, 0], atol=1e-12)
    assert not inside[:, 10:].any(), "spheres 10, 11 must wait: their spots stay occupied"
    assert inside[:, :9].all()
    for p in range(12):                              # once in, always in
        seen = np.flatnonzero(inside[:, p])
        assert seen.size == 0 or inside[seen[0]:, p].all()
    assert int(ds.active.values[-1]) == 10 and int(ds.active.values[0]) == 9
    np.testing.assert_array_equal(ds.active.values, inside.sum(axis=1))
    assert ds.attrs["max_overlap_ratio"] <= 1e-3
    i, j = np.triu_indices(12, 1)
    dist = np.linalg.norm(x[:, i] - x[:, j], axis=2)
    assert np.nanmin(dist) >= D * (1 - 1e-3 / 2)


def test_coincident_release_spot_never_makes_nan(crowded_feed):
    """The same run: three waiting spheres sit exactly on the centres of others; no NaN or
    infinity ever appears in any particle that is in the run."""
    _, ds = crowded_feed
    inside = ~np.isnan(ds.position.values[:, :, 0])
    for name in ("position", "velocity", "angular_velocity"):
        a = ds[name].values
        assert np.all(np.isfinite(a[inside])), name
    assert np.all(np.isfinite(ds.kinetic_energy.values))
