"""Extreme settings end in a valid dataset or a clear refusal; runs are deterministic.

Every run is a small quick-preset screen (a dozen particles, a fraction of a second), so the
file costs mostly the compilation of the step for two effect sets (a moving and a still screen)."""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import xarray as xr

import dem
from dem.banana import presets as scenes
from dem.banana.screen_run import run_screen
from dem.banana.sieving import LOST, UNDERSIZE
from dem.core.io import read_run
from dem.core.provenance import result_attrs

TINY = dict(fidelity="quick", count=12, time_limit=0.3)
#: the finest step the quick preset takes at 60 Hz × 6 mm (its default 0.2 is refused there)
FINE_STEP = dict(dt_fraction=0.15)


#: a vibration that lifts nothing (a screen at rest too) run as meant
MEANT = dict(allow_weak_vibration=True)


def run(freq, amp, angle, seed=0, **kw):
    return run_screen(scenes.banana_screen(freq, amp, angle, seed=seed, **{**TINY, **kw}), progress=False)


def assert_valid(ds):
    """No NaN where a value must exist; counts and masses conserved; fates and η sane."""
    fate = ds.fate.values
    assert set(np.unique(fate)) <= {0, 1, 2, 3}
    left = fate != 0
    for name, var in ds.data_vars.items():
        if var.dtype.kind != "f" or name == "snapshot_position":   # NaN there: not on the screen
            continue
        finite = np.isfinite(var.values)
        if name in ("exit_time", "exit_position"):                  # exist for particles that left
            assert (finite.reshape(fate.size, -1).all(axis=1) == left).all(), name
        elif name == "landing_time":          # NaN: never reached the deck; the undersize did
            assert finite[fate == UNDERSIZE].all()
            landed = finite & left
            assert (var.values[landed] <= ds.exit_time.values[landed]).all()
        elif name in ("sieving_time", "efficiency"):                # NaN when unfinished: below
            continue
        else:
            assert finite.all(), name
    assert ((ds.exit_panel.values >= 0) == (fate == UNDERSIZE)).all()
    count = ds.undersize_count + ds.oversize_count + ds.on_screen + ds.lost_count
    assert (count == ds.fed).all()
    kept = ds.undersize_mass.sum("panel") + ds.oversize_mass + ds.on_screen_mass
    lost = (ds.fed_mass - kept).values                               # what left through the box
    lost_end = ds.mass.values[fate == LOST].sum()
    scale = float(ds.fed_mass[-1])
    assert np.all(np.diff(lost) >= -1e-12 * scale) and lost.min() >= -1e-12 * scale
    assert lost[-1] == pytest.approx(lost_end, abs=1e-12 * scale)
    assert ds.attrs["finished"] in (0, 1)
    for reading in ds.reading.values:
        t = float(ds.sieving_time.sel(reading=reading))
        eta = ds.efficiency.sel(reading=reading).values
        if ds.attrs["finished"]:
            assert 0 < t <= ds.attrs["time_limit"]
            assert (np.abs(eta) <= 100.0 / t + 1e-9).all()
        else:                                    # no sieving time, no efficiency
            assert np.isnan(t) and np.isnan(eta).all()


# ----------------------------------------------------------------------------- vibration corners
CORNERS = [(f, a, ang) for f in (5.0, 60.0) for a in (0.5, 6.0) for ang in (0.0, 90.0)]
#: (Hz, mm) whose peak screen speed (2.26 m/s) is beyond the quick step (up to ~1.6 m/s)
TOO_FAST = {(60.0, 6.0)}


@pytest.mark.parametrize("freq,amp,angle", CORNERS + [(0.0, 10.0, 45.0), (100.0, 0.5, 45.0)])
def test_corners_of_the_sweeps_run_or_are_refused(freq, amp, angle):
    if amp * 1e-3 * (2 * np.pi * freq) ** 2 / 9.81 < scenes.LIFT_WARNING:     # 5 Hz with 0.5 mm
        with pytest.raises(ValueError, match=r"cannot lift a particle off the deck\. If it is meant"):
            scenes.banana_screen(freq, amp, angle, **TINY)
    if (freq, amp) in TOO_FAST:
        with pytest.raises(dem.StepTooLargeError,
                           match=rf"dt_fraction = 0.2 is too coarse .* 2.26 m/s at frequency_hz = {freq:g}, "
                                 rf"amplitude_mm = {amp:g}\).* allowed range \(0, .*\] s, i.e. dt_fraction <= 0.189"):
            run(freq, amp, angle, **MEANT)
        ds = run(freq, amp, angle, **MEANT, **FINE_STEP)
    else:
        ds = run(freq, amp, angle, **MEANT)
    assert_valid(ds)


def test_beyond_the_sweeps_100_hz_10_mm_is_refused_with_the_step_it_needs():
    with pytest.raises(dem.StepTooLargeError, match=r"6.28 m/s .* dt_fraction <= 0.158"):
        scenes.banana_screen(100.0, 10.0, 0.0, **TINY)
    ds = run(100.0, 10.0, 0.0, dt_fraction=0.15)
    assert_valid(ds)
    # particles thrown out of the box (30 mm above the feed end) are lost, with where they left
    assert int(ds.lost_count[-1]) > 0 and ds.attrs["finished"] == 1
    lost = ds.fate.values == LOST
    assert np.isfinite(ds.exit_position.values[lost]).all()


# ----------------------------------------------------------------------------- feeds
def test_a_feed_that_floods_the_screen_waits_for_room_and_stays_stable():
    ds = run(20.0, 2.0, 45.0, count=150, rate=1e5, time_limit=0.2)   # all due within 1.5 ms
    assert_valid(ds)
    assert int(ds.fed[0]) < 150                  # the feed spots were full: releases waited
    assert float(ds.max_overlap_ratio.max()) < 0.3


def test_a_feed_of_only_the_finest_particles_runs():
    ds = run(20.0, 2.0, 45.0, count=24, seed=1, size_means=(0.5e-3,))
    assert_valid(ds)
    assert ds.diameter.values.max() <= 0.8e-3 + 1e-9
    # the same feed drawn with seed 0 has nothing coarser than 0.7 mm: Eq. 10 is undefined
    with pytest.raises(ValueError, match=r"cut_size = 0.7 mm is outside the feed's size range "
                                         r"\(0.374, 0.651\) mm; .*count = 24 \(seed = 0\)"):
        scenes.banana_screen(20.0, 2.0, 45.0, **{**TINY, "count": 24, "size_means": (0.5e-3,)})


def test_a_feed_of_only_the_coarsest_particles_is_refused():
    with pytest.raises(ValueError, match=r"cut_size = 0.6 mm is outside the feed's size range \(0.7\d*, "
                                         r"1.\d+\) mm; Eq. 10 needs particles finer and coarser"):
        scenes.banana_screen(20.0, 2.0, 45.0, **TINY, size_means=(1.0e-3,))


# ----------------------------------------------------------------------------- screen at rest
def test_a_screen_at_rest():
    still = run(20.0, 0.0, 45.0, **MEANT)
    assert_valid(still)
    assert not scenes.banana_screen(20.0, 0.0, 45.0, **MEANT, **TINY).effects.moving_walls
    # with no amplitude the frequency is irrelevant: the same run, bit for bit
    xr.testing.assert_identical(run(0.0, 0.0, 45.0, **MEANT).drop_attrs(), still.drop_attrs())
    stopped = run(0.0, 2.0, 45.0, **MEANT)      # amplitude set, frequency 0: nothing moves either
    assert_valid(stopped)
    assert int(stopped.lost_count[-1]) == 0 and int(still.lost_count[-1]) == 0


# ----------------------------------------------------------------------------- determinism
VIOLENT = (60.0, 4.0, 45.0)      # particles thrown off the deck: a chaotic run, a strict test


def results(ds):
    return ds.drop_attrs(), result_attrs(ds)


def test_same_scene_and_seed_give_the_same_dataset():
    a, b = run(*VIOLENT), run(*VIOLENT)
    xr.testing.assert_identical(results(a)[0], results(b)[0])
    assert results(a)[1] == results(b)[1]
    assert int(a.lost_count[-1]) > 0             # the run is violent enough to mean something


SCRIPT = textwrap.dedent("""
    import sys, numba
    import dem.core.engine
    from dem.banana import presets as scenes
    from dem.core.io import write_run
    from dem.core.kernels.compiled import make_advance
    from dem.banana.screen_run import run_screen
    assert numba.get_num_threads() == int(sys.argv[2])
    dem.core.engine.THREADED_MIN_SPHERES = 1          # the threaded step however few spheres are in
    scene = scenes.banana_screen({f}, {a}, {ang}, seed=0, **{tiny!r})
    write_run(run_screen(scene, progress=False), sys.argv[1])
    print("threaded step called:", bool(make_advance(scene.effects, True).signatures))
""")


def test_the_result_does_not_depend_on_the_number_of_numba_threads(tmp_path):
    """The violent run in processes of 1 and 2 numba threads, the threaded step taken from the
    first sphere on (``THREADED_MIN_SPHERES`` = 1 there; the process of 2 is checked to have
    called it, the one of 1 to have had none), gives this process's serial dataset bit for bit."""
    code = SCRIPT.format(f=VIOLENT[0], a=VIOLENT[1], ang=VIOLENT[2], tiny=TINY)
    procs = {n: subprocess.Popen([sys.executable, "-c", code, str(tmp_path / f"{n}.nc"), str(n)],
                                 env={**os.environ, "NUMBA_NUM_THREADS": str(n)}, stdout=subprocess.PIPE, text=True,
                                 cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
             for n in (1, 2)}
    said = {n: p.communicate(timeout=300)[0] for n, p in procs.items()}
    assert all(p.returncode == 0 for p in procs.values()), said
    assert said[1].split()[-1] == "False" and said[2].split()[-1] == "True", said
    here = results(run(*VIOLENT))
    for n in procs:
        there = results(read_run(tmp_path / f"{n}.nc"))
        xr.testing.assert_identical(there[0], here[0])
        assert there[1] == here[1]
