"""The screen in LIGGGHTS beside this engine: the writer's input runs, a few-particle screen
gives the same fates and landing times in both codes, the reader's dataset takes every
analysis; and the cases that separate the two codes' contact laws, each against theory.

Skipped, saying so, where Debian's ``liggghts`` is not installed."""
import dataclasses
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import dem
from dem.banana import liggghts as screen_liggghts
from dem.banana.sieving import OVERSIZE
from dem.core.engine import Engine
from dem.core.io import read_run, write_run
from dem.model.deck import Screen

sys.path.insert(0, str(Path(__file__).parent))
from _dem_theory import G, SAND, STEEL, e_star, interactions, sphere_mass, static_overlap  # noqa: E402
from _liggghts_cases import run_spheres  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("liggghts") is None,
                                reason="LIGGGHTS is not installed (Debian: apt-get install liggghts): "
                                       "the cross-code tests are skipped")

SAND_E = dict(shear_modulus=SAND.shear_modulus, poisson=SAND.poisson)
STEEL_E = dict(shear_modulus=STEEL.shear_modulus, poisson=STEEL.poisson)


def rayleigh(radius):
    """T_R = πR√(ρ/G)/(0.1631ν + 0.8766) of a sand sphere (s)."""
    return math.pi * radius * math.sqrt(SAND.density / SAND.shear_modulus) / (0.1631 * SAND.poisson + 0.8766)


# ------------------------------------------------------------------ the screen, few particles
@pytest.fixture(scope="module")
def few():
    """Eight spheres, fed 50 ms apart (they never meet), fines of 0.3–0.45 mm and coarse of
    1.1–1.4 mm, at 20 Hz, 0.8 mm, 45° (Γ = 1.3: the particles hop low, so a fine one's fate
    does not hang on where a high throw lands it); every particle leaves the screen."""
    scene = few_scene(left_fraction=1.0)
    return scene, screen_liggghts.run(scene), dem.run(scene)


def few_scene(left_fraction):
    """``few``'s scene, ending once ``left_fraction`` of the fed mass has left the screen."""
    return dem.scenes.banana_screen(20.0, 0.8, 45.0, fidelity="quick", seed=0, spheres_only=True,
                                    count=8, rate=20.0, size_means=(0.35e-3, 1.2e-3), dt_fraction=0.16,
                                    time_limit=4.0, left_fraction=left_fraction)


def test_few_particles_same_fates_and_landing_times_in_both_codes(few):
    """Same fates for every particle, and the first touch of the deck (before any bounce can
    part the codes) within half a sample interval of LIGGGHTS' trace and two steps."""
    scene, lg, ours = few
    assert bool(lg.attrs["finished"]) and bool(ours.attrs["finished"])
    assert lg["fate"].values.tolist() == ours["fate"].values.tolist()
    assert set(lg["fate"].values.tolist()) == {1, 2}, "fines pass, coarse go over: both fates occur"
    tol = 0.5 * screen_liggghts.DUMP_INTERVAL + 2 * scene.dt
    gap = np.abs(lg["landing_time"].values - ours["landing_time"].values)
    assert np.all(gap <= tol), f"landing times differ by {gap} s (tolerance {tol:.2g} s)"
    assert np.allclose(lg["release_time"].values, ours["release_time"].values, atol=scene.dt)


def test_reader_round_trips_into_a_dataset_every_analysis_takes(few, tmp_path):
    """The LIGGGHTS run has every variable of this engine's run, survives write_run/read_run,
    and dem.screening.efficiency gives its η from the file as from memory."""
    scene, lg, ours = few
    assert set(ours.variables) <= set(lg.variables)
    back = read_run(write_run(lg, tmp_path / "run.nc"))
    for cut in (0.6e-3, 0.7e-3):
        eta = dem.screening.efficiency(back, cut)
        assert np.isfinite(eta) and eta == pytest.approx(dem.screening.efficiency(lg, cut), rel=1e-12)
    assert back.attrs["code"].startswith("LIGGGHTS") and back.attrs["facets"] == screen_liggghts.FACETS
    assert back.attrs["model"] == dem.core.liggghts.MODEL, "the default model, no keywords"


def test_a_run_liggghts_ended_before_its_limit_ends_there_with_what_its_samples_left_on_the_screen(few, tmp_path):
    """LIGGGHTS ends a run by its own count of the mass on the screen, exact at its last step,
    while the reader sees only the samples, so a last crossing can fall after the last one. The
    run then ends at LIGGGHTS' end, finished, with the particle counted on the screen until
    then, not held on to the time limit. Here LIGGGHTS ends the few-particle run once half the
    mass has left; read as the scene that waits for all of it, the run still ends there."""
    scene = few[0]
    end = screen_liggghts.run(few_scene(left_fraction=0.5), tmp_path).attrs["liggghts_end_time"]
    ds = screen_liggghts.read(scene, (tmp_path / "log.liggghts").read_text(), tmp_path / "trace.txt", {})
    assert end < scene.duration - 1.0, "LIGGGHTS ended the run by its own count, well before the limit"
    assert float(ds["time"][-1]) == pytest.approx(end, abs=scene.dt) and bool(ds.attrs["finished"])
    left = ds["fate"].values == 0
    assert left.any() and (ds["mass"].values[left].sum() <= 0.5 * ds["mass"].values.sum() + 1e-12)
    assert np.isnan(ds["exit_time"].values[left]).all()


# ------------------------------------------------------------------ the facets
def _rest_height_on_prisms(radius, wire_r, half_pitch, facets, prism):
    """Height (m) above the mesh plane of a sphere's centre resting over a square aperture on
    four prisms (``dem.banana.liggghts.prism_triangles``): where its distance to each prism's
    cross-section polygon equals its radius (bisection)."""
    rho = wire_r / math.cos(math.pi / facets) if prism == "circumscribed" else wire_r
    th = math.pi / facets + 2 * math.pi * np.arange(facets) / facets
    v = np.c_[rho * np.cos(th), rho * np.sin(th)]

    def dist(h):
        p = np.array([half_pitch, h])
        out = []
        for a, b in zip(v, np.roll(v, -1, axis=0)):
            t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
            out.append(np.linalg.norm(p - (a + t * (b - a))))
        return min(out)
    lo, hi = 0.0, radius + rho
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if dist(mid) < radius else (lo, mid)
    return 0.5 * (lo + hi)


def test_facet_bracket_a_sphere_rests_between_inscribed_and_circumscribed_prisms():
    """A 1 mm sand sphere at rest in an aperture of a flat mesh of 0.7 mm wires: on this
    engine's analytic cylinders its centre is at √((R+r)² − (p/2)²) above the mesh plane; on
    LIGGGHTS' 8-faced prisms at the polygon's height (theory, the same construction), lower
    on the inscribed prism, higher on the circumscribed one: the two bracket the cylinder.
    Tolerance 0.5 µm (the static overlap is 0.1 µm)."""
    d, r_s = 1e-3, 0.5e-3
    screen = Screen("steel", slopes_deg=(0.0,), panel_length=8 * 1.4e-3, width=8 * 1.4e-3)
    p, r_w = screen.pitch, 0.5 * screen.wire_diameter
    box = ((0.0, 0.0, -3e-3), (8 * p, 8 * p, 3e-3))
    dt = 0.2 * rayleigh(r_s)
    steps = int(round(10e-3 / dt))
    cylinder = math.sqrt((r_s + r_w) ** 2 - (0.5 * p) ** 2)
    sc = dem.Scene(materials=[SAND, STEEL], interactions=interactions(["sand", "steel"], 0.1, 0.5, 0.01),
                   particles=dem.Particles("sand", [d], [[4 * p, 4 * p, cylinder + 20e-6]]), screen=screen,
                   domain=dem.Box(*box), gravity=(0.0, 0.0, -G), duration=10e-3, dt=dt)
    e = Engine(sc)
    e.advance(steps)
    assert e.bx[0, 2] == pytest.approx(cylinder, abs=0.5e-6)
    heights = {}
    for prism in screen_liggghts.PRISMS:
        theory = _rest_height_on_prisms(r_s, r_w, 0.5 * p, screen_liggghts.FACETS, prism)
        x, v, _ = run_spheres(d, [4 * p, 4 * p, theory + 20e-6], [0, 0, 0], [0, 0, 0], SAND.density, SAND_E,
                              STEEL_E, (0.1, 0.1), (0.5, 0.5), (0.01, 0.01), dt, steps, box, gravity=G,
                              deck=screen_liggghts.deck_triangles(screen, screen_liggghts.FACETS, prism))
        assert x[0, 2] == pytest.approx(theory, abs=0.5e-6), prism
        heights[prism] = x[0, 2]
    assert heights["inscribed"] < e.bx[0, 2] - 10e-6 < e.bx[0, 2] + 10e-6 < heights["circumscribed"]


# ------------------------------------------------------------------ pegging
def _pegging_scene(duration=1.2, gap=50e-6):
    """The cross-code scene (``standard``, spheres only, dt = 0.16 T_R) at 15 Hz, 2 mm, 45°
    with its feed replaced by three spheres at rest in the lab, each ``gap`` (m) above the
    highest rest of either deck over an aperture centre: 0.74 and 0.82 mm on panel 3 (8.5°),
    the second 10 pitches down the slope and a row across, and a 0.5 mm fine (Eq. 10's
    products need a size below each cut); snapshots every 0.2 s."""
    base = dem.scenes.banana_screen(15.0, 2.0, 45.0, fidelity="standard", seed=0, spheres_only=True,
                                    dt_fraction=0.16, time_limit=duration, output_interval=0.2,
                                    left_fraction=1.0)
    screen = base.screen
    org, tan, nrm, _ = screen.panels()
    p, r_w = screen.pitch, 0.5 * screen.wire_diameter
    d = np.array([0.74e-3, 0.82e-3, 0.5e-3])
    spots = [(3, 6, 0), (3, 16, 1), (0, 3, 2)]                  # (panel, aperture along, row across)
    centres = []
    for dk, (k, j, i) in zip(d, spots):
        on_cylinders = math.sqrt(max((0.5 * dk + r_w) ** 2 - (0.5 * p) ** 2, 0.0))
        on_edges = r_w * math.tan(math.pi / 8) + math.sqrt(max((0.5 * dk) ** 2 - (0.5 * screen.aperture) ** 2, 0.0))
        rest = max(on_cylinders, on_edges)
        centres.append(org[k] + j * p * tan[k] + (rest + gap) * nrm[k] + [0.0, i * p, 0.0])
    scene = dataclasses.replace(base, particles=dem.Particles("sand", d, np.array(centres)), origin=None)
    object.__setattr__(scene, "setup", base.setup)
    return scene


def _drift(run, scene):
    """(n, snapshots) m: each sphere's in-plane distance, in the screen's frame, from where it
    was at the first snapshot (NaN: off the screen); a pegged sphere's stays near zero."""
    m = scene.screen.motion
    t = run["snapshot"].values
    q = run["snapshot_position"].values - m.amplitude * np.sin(m.omega * t)[:, None, None] * np.asarray(m.direction)
    return np.linalg.norm((q - q[0])[..., :2], axis=2).T


def test_a_near_mesh_sphere_pegs_where_its_wedge_angle_is_below_arctan_mu():
    """Pegging, the 15 Hz cross-code gap: a sphere in a square aperture self-locks (friction
    holds the wedge) where its contact normals rise less than arctan μ = 26.6° above the mesh
    plane, i.e. for a < d < p√(1+μ²) − w = 0.865 mm on round wires but only a < d < a√(1+μ²)
    = 0.783 mm on the circumscribed prisms, whose edges tilt the normals up. So 0.74 mm
    stays pegged in both codes, and 0.82 mm stays pegged on this engine's cylinders (as on
    the paper's round wires) and climbs out of LIGGGHTS' prisms: pegged, a sphere moves less
    than 0.1 mm from 0.2 s to 1.2 s; unpegged, it leaves over the discharge end."""
    scene = _pegging_scene()
    mu = scene.interaction("sand", "steel").friction
    small, near = scene.all_particles("diameter")[:2]
    round_lo, round_hi = screen_liggghts.locking_diameters(scene.screen, mu, "round")
    prism_lo, prism_hi = screen_liggghts.locking_diameters(scene.screen, mu, "circumscribed")
    assert round_lo < small < prism_hi < near < round_hi and prism_lo == round_lo
    p, w, a = scene.screen.pitch, scene.screen.wire_diameter, scene.screen.aperture
    for d in (small, near):                      # the wedge angle θ against arctan μ, as the docstring derives it
        assert math.tan(math.acos(0.5 * p / (0.5 * d + 0.5 * w))) < mu
    assert math.tan(math.acos(a / small)) < mu < math.tan(math.acos(a / near))
    ours, lg = dem.run(scene), screen_liggghts.run(scene)
    for code, run, pegged in (("this engine", ours, [0, 1]), ("LIGGGHTS", lg, [0])):
        drift = _drift(run, scene)
        for i in pegged:
            assert run["fate"].values[i] == 0 and np.all(drift[i] < 0.1e-3), f"{code}: sphere {i} moved {drift[i]} m"
    assert lg["fate"].values[1] == OVERSIZE, f"LIGGGHTS: the 0.82 mm sphere moved {_drift(lg, scene)[1]} m"


# ------------------------------------------------------------------ the contact laws
D = 5e-4
R = 0.5 * D
M = sphere_mass(SAND, D)
WALL_BOX = ((-1e-3, -1e-3, -1e-4), (2e-3, 1e-3, 2e-3))


def _wall_scene(velocity, e, mu, dt, duration):
    return dem.Scene(materials=[SAND, STEEL], interactions=interactions(["sand", "steel"], e, mu),
                     particles=dem.Particles("sand", [D], [[0.0, 0.0, R + 1e-6]], [velocity]),
                     walls=[dem.Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "steel")], gravity=(0.0, 0.0, 0.0),
                     duration=duration, dt=dt)


def test_normal_damping_implicit_gives_e_where_liggghts_explicit_loses_it():
    """Normal sand–steel impact at 0.1 m/s, e = 0.1 (Table 1's particle–particle value), dt =
    0.2 T_R: the rebound/approach ratio of the damped Hertz law is e. This engine's damping
    (the normal velocity at the end of the step, implicit) gives it within 3 %; LIGGGHTS'
    (the half-step velocity, explicit) gives ~13 % less, so its particles lose more energy per
    impact at the time step both codes run."""
    e, v = 0.1, 0.1
    dt = 0.2 * rayleigh(R)
    steps = int(round(3e-4 / dt))
    ours = dem.run(_wall_scene((0, 0, -v), e, 0.0, dt, steps * dt)).velocity.values[-1, 0, 2] / v
    _, lv, _ = run_spheres(D, [0, 0, R + 1e-6], [0, 0, -v], [0, 0, 0], SAND.density, SAND_E, STEEL_E,
                           (e, e), (0, 0), (0, 0), dt, steps, WALL_BOX, floor=0.0)
    theirs = lv[0, 2] / v
    assert ours == pytest.approx(e, rel=0.03)
    assert theirs < 0.92 * e, f"LIGGGHTS' rebound ratio {theirs:.4f} against e = {e}"


@pytest.mark.parametrize("e", [0.5, 0.2, 0.1])
def test_friction_in_gross_sliding_gives_coulombs_impulse_where_liggghts_gives_more(e):
    """Oblique sand–steel impact in gross sliding (v_n = 0.1, v_t = 1 m/s, μ = 0.3, dt = 0.1
    T_R), at e = 0.5 and at Table 1's 0.2 (particle–deck) and 0.1 (particle–particle):
    Coulomb's law gives the tangential impulse J_t = μ J_n, J_n = m (v_n + v_n') the normal
    impulse. This engine caps the friction at μ F_n(elastic), whose integral over a contact
    that starts and ends at zero overlap is J_n, and gives Coulomb's within 2 % at every e.

    LIGGGHTS gives more, the more the lower e (×1.06, ×1.8, ×2.1 measured), for two reasons,
    each removed by one of its model keywords: its tangential damping acts outside the cap
    while the spring is below it (a contact's first steps, with the whole of v_t), and it caps
    at μ|F_n + F_dn|, counting the unclipped pull at a contact's end as pressure. With
    ``limitForce on tangential_damping off`` it gives Coulomb's within 2 % too."""
    vn, vt, mu = 0.1, 1.0, 0.3
    dt = 0.1 * rayleigh(R)
    steps = int(round(2e-4 / dt))

    def ratio(v):                          # J_t / (μ J_n) from the velocity after the impact
        return (vt - v[0]) / (mu * (v[2] + vn))

    ours = ratio(dem.run(_wall_scene((vt, 0, -vn), e, mu, dt, steps * dt)).velocity.values[-1, 0])
    theirs = {kw: ratio(run_spheres(D, [0, 0, R + 1e-6], [vt, 0, -vn], [0, 0, 0], SAND.density, SAND_E,
                                    STEEL_E, (e, e), (mu, mu), (0, 0), dt, steps, WALL_BOX, floor=0.0,
                                    keywords=kw)[1][0])
              for kw in ("", "limitForce on tangential_damping off")}
    assert ours == pytest.approx(1.0, abs=0.02)
    assert theirs[""] > 1.04, f"LIGGGHTS' J_t/(μ J_n) {theirs['']:.3f}"
    assert theirs["limitForce on tangential_damping off"] == pytest.approx(1.0, abs=0.02)


def test_rolling_friction_between_spheres_uses_each_radius_not_r_star():
    """Sphere A spinning at 10 rad/s on sphere B on a floor, no sliding friction, μ_r = 0.1
    between the spheres only, 0.5 ms: Eq. 7, T_i = −μ_r F_n R_i ω̂_i, slows A at
    μ_r m g R / I and leaves B still. This engine does (within 3 %); LIGGGHTS' cdt model
    takes R* = R/2 and the relative spin ω_A − ω_B, so A slows half as fast and B spins up."""
    mur, w0, t = 0.1, 10.0, 0.5e-3
    inertia = 0.4 * M * R * R
    zb = R - static_overlap(2 * M * G, R, e_star(SAND, STEEL))
    za = zb + 2 * R - static_overlap(M * G, R / 2, e_star(SAND, SAND))
    dt = 0.2 * rayleigh(R)
    steps = int(round(t / dt))
    drop = mur * M * G * R * (steps * dt) / inertia           # Eq. 7's loss of spin (rad/s)
    its = {("sand", "sand"): dem.Interaction(restitution=0.5, friction=0.0, rolling_friction=mur),
           ("sand", "steel"): dem.Interaction(restitution=0.5, friction=0.0, rolling_friction=0.0)}
    sc = dem.Scene(materials=[SAND, STEEL], interactions=its,
                   particles=dem.Particles("sand", [D, D], [[0, 0, zb], [0, 0, za]], [[0, 0, 0]] * 2,
                                           [[0, 0, 0], [0, w0, 0]]),
                   walls=[dem.Plane((0, 0, 0), (0, 0, 1), "steel")], gravity=(0, 0, -G),
                   duration=steps * dt, dt=dt)
    w = dem.run(sc).angular_velocity.values[-1]
    assert w0 - w[1, 1] == pytest.approx(drop, rel=0.03) and abs(w[0, 1]) < 1e-9
    _, _, lw = run_spheres([D, D], [[0, 0, zb], [0, 0, za]], [[0, 0, 0]] * 2, [[0, 0, 0], [0, w0, 0]],
                           SAND.density, SAND_E, STEEL_E, (0.5, 0.5), (0, 0), (mur, 0.0), dt, steps,
                           ((-2e-3, -2e-3, -1e-4), (2e-3, 2e-3, 3e-3)), gravity=G, floor=0.0)
    assert w0 - lw[1, 1] == pytest.approx(0.5 * drop, rel=0.1), "LIGGGHTS: half the loss (R* = R/2)"
    assert lw[0, 1] == pytest.approx(0.5 * drop, rel=0.1), "LIGGGHTS: B spun up by the relative spin"


def test_the_campaign_resumes_run_by_run(few, tmp_path):
    """``ensure_liggghts`` keeps a run already written (the file untouched) and leaves one that
    another campaign holds (its lock taken) to that campaign: nothing is computed twice."""
    from dem.study import campaign, crosscode
    _, lg, _ = few
    done, held = crosscode.LiggghtsRun(20.0, 2.0, 45.0, 0), crosscode.LiggghtsRun(15.0, 2.0, 45.0, 0)
    path = write_run(lg, done.path(tmp_path))
    stamp = path.stat().st_mtime_ns
    fd = campaign.try_lock(held.path(tmp_path))
    try:
        said = []
        assert crosscode.ensure_liggghts([done, held], root=tmp_path, progress=said.append) == [path]
    finally:
        campaign.unlock(held.path(tmp_path), fd)
    assert path.stat().st_mtime_ns == stamp and not said and not held.path(tmp_path).exists()


def test_the_bench_bed_gives_liggghts_table_1s_coefficients_per_pair_of_types():
    """The settle bench's LIGGGHTS input (make bench): restitution 0.1 / 0.2, friction 0.545 /
    0.5 and rolling friction 0.01 / 0.01 between particles / with the deck, each as LIGGGHTS'
    2 × 2 matrix of type pairs (11 12 21 22), and E = 2G(1 + ν) of both materials."""
    from dem.faces.bench.liggghts import table1_materials
    text = table1_materials()
    assert "coefficientRestitution peratomtypepair 2 0.1 0.2 0.2 0.2" in text
    assert "coefficientFriction peratomtypepair 2 0.545 0.5 0.5 0.5" in text
    assert "coefficientRollingFriction peratomtypepair 2 0.01 0.01 0.01 0.01" in text
    e_sand, e_steel = 2 * 23e6 * 1.3, 2 * 79.98e9 * 1.29
    assert f"youngsModulus peratomtype {e_sand!r} {e_steel!r}" in text
