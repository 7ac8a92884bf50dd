"""A screen of your own: each knob of ScreenSetup reaches the scene built (the cut sizes and
the deck its run's dataset); a bad value of each is refused by its name with the range
allowed; a periodic width off the pitch is refused once, naming the widths allowed; the feed
stands on the deck built (its drop and the time step's impact speed follow it) and lands on
it; the command line's options and the notebooks' parameter reach the same knobs; a default
call's description names none of the new knobs."""
import math

import numpy as np
import pytest

import xarray as xr

import dem
from dem.core.engine import Engine
from dem.core.io import write_run
from dem.faces import cli, parameters
from dem.model.deck import vibration_direction

FOUR = dict(slopes_deg=(25.0, 17.0, 9.0, 3.0), aperture=0.8e-3, width=3e-3)


def _quick(**knobs):
    return dem.scenes.banana_screen(20.0, 2.0, 45.0, fidelity="quick", seed=0, **knobs)


def test_each_knob_of_the_deck_and_the_feed_reaches_the_scene():
    s = _quick(slopes_deg=(20, 10), panel_length=40e-3, aperture=1.0e-3, wire_diameter=0.5e-3,
               width=4.5e-3, reference_slope_deg=0.0, count=40, rate=200.0,
               size_means=(0.5e-3, 0.9e-3), size_sd=0.05e-3)
    scr = s.screen
    assert (scr.slopes_deg, scr.n_panels, scr.panel_length) == ((20.0, 10.0), 2, 40e-3)
    assert (scr.aperture, scr.wire_diameter, scr.pitch, scr.width) == (1.0e-3, 0.5e-3, 1.5e-3, 4.5e-3)
    assert scr.discharge_x == pytest.approx(80e-3) and s.domain.upper[0] == pytest.approx(110e-3)
    assert s.domain.upper[1] - s.domain.lower[1] == pytest.approx(4.5e-3)
    assert scr.motion.direction == pytest.approx(vibration_direction(45.0, 0.0))     # from the horizontal
    d, release = s.all_particles("diameter"), s.all_particles("release_time")
    assert len(d) == 40 and np.diff(release) == pytest.approx(1 / 200.0)
    fine = d < 0.7e-3
    assert fine.sum() == 20 and abs(d[fine].mean() - 0.5e-3) < 0.03e-3 and abs(d[~fine].mean() - 0.9e-3) < 0.03e-3
    assert 0.03e-3 < d[fine].std() < 0.07e-3
    assert {k: s.origin["kwargs"][k] for k in ("aperture", "count")} == {"aperture": 1.0e-3, "count": 40}


def test_each_panel_takes_its_own_length():
    """Panels of 40, 20 and 10 mm at 20°, 10° and 0°: their ends at x = 0, 40, 60, 70 mm, the
    heights 40 tan 20° + 20 tan 10°, 20 tan 10°, 0, 0; the engine's panels are as long along
    their slopes, and the domain ends 30 mm past the discharge end; one length for all gives
    the paper's panel ends bit for bit as before per-panel lengths (k × 32 mm), and five equal
    ones the same deck."""
    s = _quick(slopes_deg=(20.0, 10.0, 0.0), panel_length=(40e-3, 20e-3, 10e-3))
    v = s.screen.vertices()
    t20, t10 = math.tan(math.radians(20.0)), math.tan(math.radians(10.0))
    assert v[:, 0] == pytest.approx([0.0, 40e-3, 60e-3, 70e-3], abs=1e-15)
    assert v[:, 2] == pytest.approx([40e-3 * t20 + 20e-3 * t10, 20e-3 * t10, 0.0, 0.0], abs=1e-15)
    assert s.screen.discharge_x == pytest.approx(70e-3) and s.domain.upper[0] == pytest.approx(100e-3)
    along = Engine(s, threads=1).mesh_len
    assert along == pytest.approx([40e-3 / math.cos(math.radians(20.0)), 20e-3 / math.cos(math.radians(10.0)), 10e-3])
    paper = _quick().screen                                      # one length for all, as before
    assert paper.vertices()[:, 0].tolist() == [k * 32e-3 for k in range(6)] and paper.discharge_x == 32e-3 * 5
    assert _quick(panel_length=(32e-3,) * 5).screen.vertices() == pytest.approx(paper.vertices(), abs=1e-15)


def test_a_default_call_names_none_of_the_decks_knobs():
    """So the keys of the shipped runs stay (test_shipped_keys checks the files themselves)."""
    kwargs = _quick().origin["kwargs"]
    assert set(kwargs) == {"frequency_hz", "amplitude_mm", "angle_deg", "fidelity", "seed"}


def test_a_periodic_width_off_the_pitch_is_refused_once_with_the_widths_allowed():
    with pytest.raises(ValueError) as err:
        _quick(aperture=0.8e-3)                      # quick's 2.8 mm slice, a 1.5 mm pitch
    assert str(err.value) == (
        "banana_screen: width = 2.8 mm is not a whole number of the mesh's pitch 1.5 mm (aperture 0.8 "
        "+ wire_diameter 0.7 mm), which the periodic slice needs; allowed: width = k × 1.5 mm with "
        "k >= 2 (wider than twice the largest particle's 1.3 mm), the nearest 3 or 4.5 mm")
    assert _quick(aperture=0.8e-3, width=3e-3).screen.pitch == pytest.approx(1.5e-3)
    assert _quick(aperture=0.8e-3, periodic=False, width=30e-3).domain.periodic == (False, False, False)


@pytest.mark.parametrize("knobs,message", [
    (dict(slopes_deg=()), r"banana_screen: slopes_deg = \(\): expected one slope \(°\) per panel"),
    (dict(slopes_deg=25.0), r"banana_screen: slopes_deg = 25.0: expected one slope"),
    (dict(slopes_deg=(25.0, 70.0)), r"banana_screen: slopes_deg\[1\] = 70.0 is outside the allowed range \[-60, 60\] °"),
    (dict(aperture=0.0), r"banana_screen: aperture = 0.0 is outside the allowed range \(0, 0.1\) m"),
    (dict(wire_diameter=0.2), r"banana_screen: wire_diameter = 0.2 is outside the allowed range \(0, 0.1\) m"),
    (dict(panel_length=-1.0), r"banana_screen: panel_length = -1.0 is outside the allowed range \(0, 10\) m"),
    (dict(panel_length=(0.03, 0.03)), r"banana_screen: panel_length = \(0.03, 0.03\): expected one length \(m\) "
                                      r"for all panels or one per panel \(5, as slopes_deg has\)"),
    (dict(slopes_deg=(20.0, 10.0), panel_length=(0.03, 0.0)), r"banana_screen: panel_length\[1\] = 0.0 is outside"),
    (dict(reference_slope_deg=75.0), r"banana_screen: reference_slope_deg = 75.0 is outside the allowed range \[-60, 60\] °"),
    (dict(rate=0.0), r"banana_screen: rate = 0.0 is outside the allowed range \(0, 1e\+07\) particles/s"),
    (dict(count=0), r"banana_screen: count = 0: expected a whole number >= 1"),
    (dict(size_means=(0.2e-3, 1e-3)), r"banana_screen: size_means\[0\] = 0.0002 is outside the allowed range \[0.0003, 0.1\) m"),
    (dict(size_sd=-1e-4), r"banana_screen: size_sd = -0.0001 is outside the allowed range \[0, 0.1\) m"),
    (dict(cut_sizes=(0.7e-3, 0.6e-3)), r"banana_screen: cut_sizes = \(0.0007, 0.0006\): expected one cut size \(m\) "
                                       r"or more, increasing"),
    (dict(cut_sizes=(0.6, 0.7)), r"banana_screen: cut_sizes\[0\] = 0.6 is outside the allowed range \(0, 0.1\) m"),
    (dict(cut_sizes=(0.2e-3,)), r"cut_size = 0.2 mm is outside the feed's size range .*change cut_sizes"),
])
def test_a_bad_deck_is_refused_by_the_knobs_name(knobs, message):
    with pytest.raises(ValueError, match=message):
        _quick(**knobs)


@pytest.mark.parametrize("slopes", [(25.0, 17.0, 9.0, 3.0), (-5.0, 20.0, 10.0), (3.0,)])
def test_the_feed_stands_on_the_deck_built(slopes):
    """4–14 mm above the deck's feed end (or its highest point under the feed, where a panel
    there rises), so at least 4 mm above the deck under each particle, and over the deck;
    the impact speed is that drop's."""
    s = _quick(slopes_deg=slopes, panel_length=20e-3 if len(slopes) == 1 else 32e-3)
    x = s.all_particles("position")
    above = x[:, 2] - s.screen.surface_z(x[:, 0])
    spread = x[:, 0].max() * math.tan(math.radians(abs(slopes[0])))   # the deck's rise or fall under the feed
    assert above.min() > 4e-3 - 1e-12 and above.max() < 14e-3 + spread + 1e-12
    assert (x[:, 0] < s.screen.discharge_x).all()
    if slopes[0] > 0:                                # the feed end is the deck's top: 4–14 mm above it
        over_top = x[:, 2] - s.screen.vertices()[0, 2]
        assert over_top.min() > 4e-3 - 1e-12 and over_top.max() < 14e-3 + 1e-12
    assert s.impact_speed == pytest.approx(math.sqrt(2 * 9.81 * 14e-3) + s.screen.motion.peak_speed,
                                           rel=1e-6)


def test_the_feed_lands_on_a_four_panel_deck_and_its_file_says_the_deck_and_the_cut_sizes(tmp_path):
    """Panels of 32, 32, 24 and 24 mm, η at 0.6, 0.7 and 0.8 mm: the run's file, read back as
    any netCDF reader reads it, holds those cut sizes and that deck; the cut sizes change what
    is computed of the run, not the run (the paper's two alone: the same fates and Eq. 10 parts)."""
    knobs = dict(**FOUR, panel_length=(32e-3, 32e-3, 24e-3, 24e-3), count=12, rate=100.0, time_limit=0.25)
    ds = dem.run(_quick(**knobs, cut_sizes=(0.6e-3, 0.7e-3, 0.8e-3)), threads=1)
    paper = dem.run(_quick(**knobs), threads=1)
    assert paper.cut_size.values.tolist() == [0.6e-3, 0.7e-3] and (ds.fate.values == paper.fate.values).all()
    xr.testing.assert_identical(ds.m_s1.sel(cut_size=paper.cut_size), paper.m_s1)
    assert np.isfinite(ds.landing_time.values).all()                     # each one met the deck
    assert (ds.landing_time.values < ds.release_time.values + 0.1).all()  # after a drop of at most ~25 mm
    write_run(ds, tmp_path / "own.nc")
    with xr.open_dataset(tmp_path / "own.nc") as back:
        assert back.cut_size.values.tolist() == [0.6e-3, 0.7e-3, 0.8e-3] and back.efficiency.shape == (2, 3)
        assert back.attrs["deck_slopes_deg"].tolist() == [25.0, 17.0, 9.0, 3.0]
        assert back.attrs["deck_panel_lengths_m"].tolist() == [32e-3, 32e-3, 24e-3, 24e-3]
        assert (back.attrs["deck_aperture_m"], back.attrs["deck_wire_diameter_m"], back.attrs["deck_width_m"]) == \
               (0.8e-3, 0.7e-3, 3e-3)
        assert back.attrs["vibration_angle_from_horizontal_deg"] == pytest.approx(45.0 - 14.0, abs=1e-12)


def test_a_shipped_run_read_back_says_its_deck():
    """A file written before the deck's attrs: dem.campaign.load adds them from its scene."""
    ds = dem.campaign.load([dem.campaign.spec(22.0, 2.2, 39.0, "quick", 0)])[0]
    assert ds.attrs["deck_slopes_deg"].tolist() == [25.0, 19.5, 14.0, 8.5, 3.0]
    assert ds.attrs["deck_panel_lengths_m"].tolist() == [32e-3] * 5 and ds.attrs["deck_width_m"] == 2.8e-3
    assert ds.cut_size.values.tolist() == [0.6e-3, 0.7e-3]


def test_the_command_lines_options_reach_the_same_knobs():
    ap, r = cli.parser()
    a = ap.parse_args(["run", "--frequency", "20", "--amplitude", "2", "--angle", "45", "-o", "x.nc",
                       "--slopes", "25", "17", "9", "3", "--aperture", "0.8", "--width", "3",
                       "--count", "60", "--size-means", "0.5", "1.0", "--reference-slope", "0"])
    got = cli.overrides(a)
    assert got.pop("slopes_deg") == (25.0, 17.0, 9.0, 3.0) and got.pop("size_means") == pytest.approx((0.5e-3, 1e-3))
    assert got == pytest.approx(dict(aperture=0.8e-3, width=3e-3, count=60, reference_slope_deg=0.0))
    none = ap.parse_args(["run", "--frequency", "20", "--amplitude", "2", "--angle", "45", "-o", "x.nc"])
    assert cli.overrides(none) == {}
    base = ["run", "--frequency", "20", "--amplitude", "2", "--angle", "45", "-o", "x.nc"]
    one = cli.overrides(ap.parse_args(base + ["--panel-length", "30", "--cut-sizes", "0.6", "0.7", "0.8"]))
    assert one["panel_length"] == pytest.approx(30e-3) and isinstance(one["panel_length"], float)
    assert one["cut_sizes"] == pytest.approx((0.6e-3, 0.7e-3, 0.8e-3))
    each = cli.overrides(ap.parse_args(base + ["--panel-length", "30", "20", "10", "10", "10"]))
    assert each["panel_length"] == pytest.approx((30e-3, 20e-3, 10e-3, 10e-3, 10e-3))


def test_the_notebooks_screen_takes_cut_sizes_that_hold_the_papers():
    assert parameters.screen("{'cut_sizes': [0.6e-3, 0.7e-3, 0.8e-3]}") == {"cut_sizes": (0.6e-3, 0.7e-3, 0.8e-3)}
    with pytest.raises(ValueError, match=r"screen: cut_sizes = \(0.0008,\) lacks the paper's cut sizes, at which "
                                         r"the notebooks draw η; allowed: a tuple \(m\) that holds 0.0006, 0.0007"):
        parameters.screen({"cut_sizes": [0.8e-3]})


def test_the_readme_lists_each_knob_from_the_table():
    from dem.banana.presets import KNOBS
    from dem.faces import readme
    block = readme.screen_knobs_block()
    assert f"<!-- BEGIN screen-knobs -->\n{block}\n<!-- END" in readme.README.read_text()
    assert all(f"| `{field}` |" in block for field in KNOBS) and "| `cut_sizes` | m |" in block
    assert "4–14 mm above the deck" in block


def test_the_command_line_names_its_option_in_the_widths_error(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--frequency", "20", "--amplitude", "2", "--angle", "45", "--fidelity", "quick",
                  "--aperture", "0.8", "-o", "build/never.nc"])
    err = capsys.readouterr().err
    assert "--width = 2.8 mm is not a whole number of the mesh's pitch 1.5 mm (--aperture 0.8" in err


def test_the_readme_shows_the_worked_example_as_it_runs_and_its_table():
    from dem.faces import own_screen
    from dem.faces.readme import README
    written = (own_screen.FIGURES / "own_screen.md").read_text().strip()
    assert f"```python\n{own_screen.EXAMPLE}```" in written and "| 25 |" in written   # the code main executes
    assert written in README.read_text()


def test_a_run_of_your_own_screen_rebuilds_from_its_description():
    import json
    s = _quick(**FOUR)
    rebuilt = dem.Scene.from_dict(json.loads(json.dumps(s.to_dict())))
    assert rebuilt.screen == s.screen
    assert json.dumps(rebuilt.to_dict(), default=str) == json.dumps(s.to_dict(), default=str)   # the same key
