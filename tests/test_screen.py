"""The banana-screen scene: geometry, kinematics, products, determinism, Eq. 10, netCDF."""
import contextlib
import io
import math
import re

import numpy as np
import pytest
import xarray as xr

import dem
from dem.banana import presets as scenes
from dem.banana.screen_run import BAR_WORDS, run_screen
from dem.banana.sieving import LOST, OVERSIZE, UNDERSIZE, efficiency, efficiency_parts
from dem.core.engine import Engine
from dem.core.io import read_run, write_run
from dem.core.provenance import result_attrs
from dem.faces import plot
from dem.study import campaign
from dem.model.deck import Screen, vibration_direction

from _dem_theory import G, SAND, STEEL, e_star, sphere_mass, static_overlap

SMALL = dict(fidelity="quick", count=30, time_limit=1.5)


@pytest.fixture(scope="module")
def run0():
    return dem.run(scenes.banana_screen(22.0, 2.2, 39.0, seed=0, **SMALL))


@pytest.fixture(scope="module")
def with_bar():
    """run0's scene again, its progress bar drawn (to a string, not a terminal): the dataset and
    what the bar wrote."""
    out = io.StringIO()
    with contextlib.redirect_stderr(out):
        ds = run_screen(scenes.banana_screen(22.0, 2.2, 39.0, seed=0, **SMALL), progress=True)
    return ds, out.getvalue()


# ----------------------------------------------------------------------------- conservation
def test_fed_equals_products_plus_screen_by_count_and_mass(run0):
    r = run0
    count = r.undersize_count + r.oversize_count + r.on_screen + r.lost_count
    assert (count == r.fed).all()
    mass = r.undersize_mass.sum("panel") + r.oversize_mass + r.on_screen_mass
    np.testing.assert_allclose(mass, r.fed_mass, rtol=1e-12, atol=0)
    assert int(r.fed[-1]) == r.sizes["particle"]
    assert r.attrs["finished"] == 1          # 99 % of the mass left within the time limit


def test_no_particle_leaves_through_side_or_back_and_none_hides_below_the_mesh(run0):
    r = run0
    assert int(r.lost_count.max()) == 0 and not (r.fate == LOST).any()
    scr = plot.screen_of(r)
    over = r.fate == OVERSIZE
    # oversize left past the discharge end (the screen moves by at most A along x)
    assert (r.exit_position.sel(xyz="x")[over] > scr.discharge_x - 2.2e-3).all()
    under = (r.fate == UNDERSIZE).values
    motion = scenes.banana_screen(22.0, 2.2, 39.0, seed=0, **SMALL).screen.motion
    u = motion.displacement(r.exit_time.values[under].astype(float))      # the screen then
    x = r.exit_position.sel(xyz="x").values[under] - u[:, 0]
    z = r.exit_position.sel(xyz="z").values[under] - u[:, 2]
    assert (z < scr.surface_z(x) - scr.wire_diameter).all()
    # every particle on the screen at a snapshot is above its panel's mesh plane minus r + d_wire
    pos = r.snapshot_position.values
    d = r.diameter.values
    for snap in pos:
        on = np.isfinite(snap[:, 0])
        below = scr.surface_z(snap[on, 0]) - snap[on, 2]
        bound = 0.5 * d[on] * 1.6 + scr.wire_diameter + 2.2e-3   # bounding radius, wire, amplitude
        assert (below < bound / np.cos(np.radians(25))).all()


# ----------------------------------------------------------------------------- geometry
def _on_flat_mesh(diameter, s, y, drop=0.3e-3):
    sand = dem.Material("sand", 2678, 23e6, 0.3)
    steel = dem.Material("steel", 7861, 79.98e9, 0.29)
    scr = Screen("steel", slopes_deg=(0.0,), panel_length=14e-3, width=7e-3)
    z = 0.5 * diameter + 0.5 * scr.wire_diameter + drop
    scene = dem.Scene(
        materials=[sand, steel],
        interactions={("sand", "steel"): dem.Interaction(0.2, 0.5, 0.01), ("sand", "sand"): dem.Interaction(0.1, 0.545, 0.01)},
        particles=dem.Particles("sand", [diameter], [[s, y, z]]), screen=scr,
        domain=dem.Box((-2e-3, 0.0, -10e-3), (16e-3, 7e-3, 10e-3), periodic=(False, True, False)),
        duration=0.05)
    return scene, scr


def _resting_heights(r, rw, half, weight, es, mu):
    """The lowest and highest centre height above the wire axes (m) of a sphere (radius ``r``)
    carried by four wires (radius ``rw``, at ``half`` from its centre in plan): the contact
    normal at α from the vertical, cos α = h/(r + r_w) with h = √((r + r_w)² − half²); each
    contact's normal force F_n with its tangential force F_t (|F_t| ≤ μ F_n) carries a quarter
    of the ``weight``: F_n cos α ± F_t sin α = W/4, so W/(4(cos α + μ sin α)) ≤ F_n ≤
    W/(4(cos α − μ sin α)); Hertz's static overlap δ = (3 F_n/(4 E* √r))^(2/3) (a wire counts
    flat, R* = r) at each bound, and the centre at √((r + r_w − δ)² − half²)."""
    h = math.sqrt((r + rw) ** 2 - half ** 2)
    cos, sin = h / (r + rw), half / (r + rw)
    heights = []
    for share in (cos - mu * sin, cos + mu * sin):          # the deepest overlap first
        delta = static_overlap(weight / (4.0 * share), r, es)
        heights.append(math.sqrt((r + rw - delta) ** 2 - half ** 2))
    return tuple(heights)


def test_large_sphere_stays_on_a_static_mesh():
    """It rests on the four wires around the aperture, its centre at the height that Hertz's
    static overlap on each wire leaves (``_resting_heights``: between the bounds of the load
    the tangential forces may share, with Coulomb's cap), about 0.04 µm below the rigid
    contact height, and at rest."""
    scene, scr = _on_flat_mesh(1.0e-3, 4.2e-3, 1.4e-3)      # over an aperture centre
    e = Engine(scene)
    e.advance(int(0.05 / scene.dt))
    assert e.bfate[0] == 0 and e.bstate[0] == 1
    r, rw, half = 0.5e-3, 0.35e-3, 0.7e-3
    weight = sphere_mass(SAND, 2 * r) * G
    lo, hi = _resting_heights(r, rw, half, weight, e_star(SAND, STEEL), 0.5)
    assert lo <= e.bx[0, 2] <= hi, (e.bx[0, 2], lo, hi)
    assert np.linalg.norm(e.bv[0]) < 1e-3


def test_small_sphere_over_an_aperture_falls_through():
    scene, scr = _on_flat_mesh(0.4e-3, 4.2e-3, 1.4e-3)
    e = Engine(scene)
    e.advance(int(0.05 / scene.dt))
    assert e.bfate[0] == UNDERSIZE and e.bpanel[0] == 0


def test_small_sphere_on_a_wire_crossing_does_not_pass_through_the_wire():
    scene, scr = _on_flat_mesh(0.4e-3, 3.5e-3, 0.7e-3)      # wires at s = 3.5 mm and y = 0.7 mm
    e = Engine(scene)
    lowest = np.inf
    for _ in range(200):
        e.advance(int(1e-4 / scene.dt))
        lowest = min(lowest, e.bx[0, 2])
    r, rw = 0.2e-3, 0.35e-3
    assert e.bfate[0] == 0
    assert lowest > r + rw - 0.2 * r          # stopped by the wire, overlap well below r


# ----------------------------------------------------------------------------- kinematics
@pytest.mark.parametrize("angle", [25.0, 39.0, 55.0])
def test_screen_motion_is_A_sin_wt_along_the_requested_direction(angle):
    scene = scenes.banana_screen(20.0, 2.0, angle, **SMALL)
    m = scene.screen.motion
    deck = np.array([math.cos(math.radians(14)), 0.0, -math.sin(math.radians(14))])
    measured = math.degrees(math.acos(np.dot(m.direction, deck)))
    assert measured == pytest.approx(angle, abs=1e-9)
    t = np.linspace(0, 0.1, 7)
    e_hat = np.array(vibration_direction(angle, 14.0))
    np.testing.assert_allclose(m.displacement(t), 2e-3 * np.sin(2 * np.pi * 20 * t)[:, None] * e_hat, atol=1e-15)
    np.testing.assert_allclose(m.velocity(t), 2e-3 * 2 * np.pi * 20 * np.cos(2 * np.pi * 20 * t)[:, None] * e_hat,
                               atol=1e-14)
    eng = Engine(scene)                        # what the kernel moves the mesh by
    np.testing.assert_allclose(eng.mesh_motion[:3], 2e-3 * e_hat, atol=1e-15)
    assert eng.mesh_motion[3] == pytest.approx(2 * np.pi * 20)


# ----------------------------------------------------------------------------- determinism
def test_same_seed_same_dataset_other_seed_other_feed(run0, with_bar):
    again = with_bar[0]                       # the same scene, with its progress bar on
    xr.testing.assert_identical(again.drop_attrs(), run0.drop_attrs())
    assert result_attrs(again) == result_attrs(run0)
    other = scenes.banana_screen(22.0, 2.2, 39.0, seed=1, **SMALL)
    assert not np.array_equal(other.all_particles("diameter"), run0.diameter.values.astype(float))


def test_the_progress_bar_fills_toward_the_end_rule_and_ends_full_when_the_mass_has_left(with_bar):
    """The bar counts toward 90 % (quick) of the fed mass off the screen, not toward the time
    limit: the run ends by that rule well before its limit, at 100 %."""
    ds, text = with_bar
    frames = [f for f in re.split(r"[\r\n]", text) if "%|" in f]
    shares = [float(f.split("%|")[0].split()[-1]) for f in frames]
    assert shares == sorted(shares) and shares[-1] == 100.0
    end = float(ds.time[-1])
    assert ds.attrs["finished"] == 1 and end < 0.9 * SMALL["time_limit"]
    off = 1.0 - float(ds.on_screen_mass[-1]) / float(ds.mass.sum())
    assert frames[-1].endswith(f"mass off {off:.0%}/90%, t {end:.2f}/{SMALL['time_limit']:g} s, fed 30, "
                               f"on {int(ds.on_screen[-1])}, under {int(ds.undersize_count[-1])}, "
                               f"over {int(ds.oversize_count[-1])}]")
    for word in BAR_WORDS:                    # each word after the bar is explained in --help
        assert f" {word} " in frames[-1]


def test_every_coordinate_and_variable_of_a_run_dataset_has_units(run0):
    """Fresh or shipped (files written before every index had units get them on loading);
    lengths are in m, cut sizes included, as the coordinate's long_name says."""
    shipped = campaign.load([campaign.spec(22.0, 2.2, 39.0, "quick", 0)])[0]
    for ds in (run0, shipped):
        assert [name for name, var in ds.variables.items() if "units" not in var.attrs] == []
    assert run0.cut_size.attrs["units"] == "m" and ".sel(cut_size=0.6e-3)" in run0.cut_size.attrs["long_name"]
    assert float(run0.efficiency.sel(reading="residence", cut_size=0.6e-3)) == float(run0.efficiency[0, 0])


# ----------------------------------------------------------------------------- Eq. 10
def test_eq10_on_a_hand_made_dataset():
    d = np.array([0.5, 0.65, 0.8, 1.0]) * 1e-3
    m = np.array([1.0, 2.0, 3.0, 4.0])
    fate = np.array([UNDERSIZE, UNDERSIZE, UNDERSIZE, OVERSIZE])
    ds = xr.Dataset({"diameter": ("particle", d), "mass": ("particle", m), "fate": ("particle", fate),
                     "release_time": ("particle", np.zeros(4)), "landing_time": ("particle", np.full(4, 0.5)),
                     "exit_time": ("particle", np.full(4, 2.5))},
                    coords={"time": [0.0, 3.0]}, attrs={"finished": 1})      # every residence 2 s
    assert efficiency(ds, 0.7e-3) == pytest.approx((1 - 3 / 7) * 100 / 2, rel=1e-12)
    assert efficiency(ds, 0.6e-3) == pytest.approx((1 - 5 / 9) * 100 / 2, rel=1e-12)
    parts = efficiency_parts(d, m, fate == UNDERSIZE, 2.0, 0.7e-3)
    assert (parts["m_s1"], parts["m_s2"], parts["m_l1"], parts["m_l2"]) == (3.0, 3.0, 3.0, 7.0)
    with pytest.raises(ValueError, match="cut_size"):
        efficiency(ds, 1.5e-3)


def test_run_round_trips_through_netcdf(run0, tmp_path):
    path = write_run(run0, tmp_path / "run.nc")
    back = read_run(path)
    xr.testing.assert_identical(back, run0)
    assert efficiency(back, 0.6e-3) == float(run0.efficiency.sel(reading="residence", cut_size=0.6e-3))
    assert not list(tmp_path.glob("*.tmp"))


def test_bad_screen_inputs_name_the_field():
    with pytest.raises(ValueError, match="fidelity"):
        scenes.banana_screen(20, 2, 45, fidelity="fast")
    with pytest.raises(ValueError, match="frequency_hz"):
        scenes.banana_screen(-5, 2, 45)
    with pytest.raises(ValueError, match="unknown override 'widht'"):
        scenes.banana_screen(20, 2, 45, widht=1e-3)
