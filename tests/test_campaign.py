"""The campaign: cache keys, skipping cached runs, resuming after a kill, local = dask."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import numba
import numpy as np
import xarray as xr

from dem.core.io import read_run
from dem.core.provenance import KEY_DIGITS, described, digest, result_attrs
from dem.study import campaign
from dem.version import MODEL_VERSION

TINY = dict(fidelity="quick", count=12, time_limit=0.4)


def _tiny(freq, seed=0):
    return campaign.spec(freq, 2.0, 45.0, seed=seed, **TINY)


def _settings(runs) -> set:
    return {(r.frequency_hz, r.amplitude_mm, r.angle_deg) for r in runs}


def test_run_sets_have_the_papers_sizes():
    """Table 1's and Table 2's settings, and the L16 design's, at one seed; the amplitude
    sweep's line (20 Hz, 45°: campaign.REPLICATED) runs at twice the seeds, 0 and 1."""
    sets = {f: campaign.single_factor(f) for f in ("frequency", "amplitude", "angle")}
    assert [len(_settings(rs)) for rs in sets.values()] == [6, 7, 7]
    assert [len(rs) for rs in sets.values()] == [6 + 1, 2 * 7, 7 + 1]
    assert {r.seed for r in sets["amplitude"]} == {0, 1}
    assert [len(_settings(campaign.table2(f))) for f in ("frequency", "amplitude", "angle")] == [5, 5, 4]
    orth = campaign.orthogonal()
    assert len(orth) == 16 and (orth[10].frequency_hz, orth[10].amplitude_mm, orth[10].angle_deg) == (22.0, 2.2, 33.0)
    # Table 2's groups lie inside Table 1's sweeps, and the three sweeps share their centre
    # (20 Hz, 2 mm, 45°): 6 + 7 + 7 - 2 = 18 single-factor settings and 16 orthogonal ones
    assert len(_settings(campaign.paper_campaign())) == 34


def test_key_depends_on_scene_seed_and_model_version_only():
    a, b = _tiny(20.0), _tiny(20.0)
    assert a.key == b.key and a.path() == b.path()
    assert _tiny(20.0, seed=1).key != a.key
    assert _tiny(25.0).key != a.key
    assert campaign.spec(20.0, 2.0, 45.0, seed=0, **{**TINY, "count": 13}).key != a.key
    assert len(MODEL_VERSION) > 0


def test_a_time_step_that_differs_in_its_last_bits_keeps_the_key():
    """Another CPU type computes the masses, and so dt, in other last bits (figures/usage.md): the key
    hashes the scene's numbers to KEY_DIGITS significant digits, so it stays, while a setting
    that differs in its KEY_DIGITS-th digit does not."""
    scene = _tiny(20.0).scene().to_dict()
    dt = float(scene["dt"])
    key = digest(described(scene))
    for bits in (np.nextafter(dt, 0.0), np.nextafter(dt, 1.0), dt * (1 + 4e-16)):
        assert digest(described({**scene, "dt": float(bits)})) == key
    assert digest(described({**scene, "dt": dt * (1 + 10.0 ** -(KEY_DIGITS - 1))})) != key


def _volatile_free(ds):
    return ds.drop_attrs(), result_attrs(ds)


def test_cached_runs_are_skipped_and_local_equals_dask(tmp_path):
    runs = [_tiny(20.0), _tiny(30.0)]
    paths = campaign.ensure(runs, root=tmp_path / "local", workers=2, progress=False)
    stamps = [p.stat().st_mtime_ns for p in paths]
    again = campaign.ensure(runs, root=tmp_path / "local", workers=2, progress=False)
    assert again == paths and [p.stat().st_mtime_ns for p in paths] == stamps
    dask_paths = campaign.ensure(runs, root=tmp_path / "dask", workers=2, scheduler="local", progress=False)
    for p, q in zip(paths, dask_paths):
        a, b = _volatile_free(read_run(p)), _volatile_free(read_run(q))
        xr.testing.assert_identical(a[0], b[0])
        assert a[1] == b[1]


def test_an_interrupted_campaign_leaves_no_partial_file_and_resumes(tmp_path):
    runs = [_tiny(f) for f in (15.0, 20.0, 25.0, 30.0)]
    script = textwrap.dedent(f"""
        from dem.study import campaign
        runs = [campaign.spec(f, 2.0, 45.0, seed=0, **{TINY!r}) for f in (15.0, 20.0, 25.0, 30.0)]
        campaign.ensure(runs, root={str(tmp_path)!r}, workers=1, progress=False)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    folder = tmp_path / "quick"
    deadline = time.time() + 300
    while time.time() < deadline and not list(folder.glob("*.nc")):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = list(folder.glob("*.nc"))
    assert 1 <= len(done) < 4
    for p in done:
        read_run(p)                                    # every .nc present is complete
    paths = campaign.ensure(runs, root=tmp_path, workers=2, progress=False)
    assert all(p.exists() for p in paths)
    assert not [p for p in folder.iterdir() if p.suffix != ".nc"]


def _compile_in_worker(k):
    """What a campaign worker does at a step variant it has not compiled yet (the accuracy
    study's full-width run): set the step's thread count, then compile."""
    numba.set_num_threads(1)
    return numba.njit(lambda x: x + k)(1)


def test_a_local_worker_compiles_what_it_has_not_yet():
    """The local pool leaves numba's thread count as its workers inherit it: a compile in a
    worker after the thread pool has started does not stop on a changed NUMBA_NUM_THREADS."""
    pending = [1, 2, 3]
    done = campaign._execute(_compile_in_worker, lambda: pending.pop() if pending else None,
                             lambda: False, 2, 2, None, 0.1)
    assert dict(done) == {1: 2, 2: 3, 3: 4}
