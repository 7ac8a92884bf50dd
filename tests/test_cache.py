"""The run cache: damaged files are found and recomputed (or named in an error), and two
campaigns at once on one folder compute every run once and never undo each other's work.

Real netCDF files under ``tmp_path``, real POSIX locks held by real processes. The kernels are
compiled in this process by the ``fresh`` fixture, so the pool workers ``ensure`` forks do not
compile them again; the two campaigns of the last test are independent interpreters
(``python -c``), each compiling once before they start together.
"""
import json
import os
import re
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import xarray as xr

from dem.core.io import read_run, write_run
from dem.core.provenance import result_attrs
from dem.study import campaign

TINY = dict(fidelity="quick", count=12, time_limit=0.4)
RUN = campaign.spec(20.0, 2.0, 45.0, seed=0, **TINY)
OTHER = campaign.spec(20.0, 2.0, 45.0, seed=1, **TINY)


def _volatile_free(ds):
    return ds.drop_attrs(), result_attrs(ds)


def _assert_same_run(a, b):
    a, b = _volatile_free(a), _volatile_free(b)
    xr.testing.assert_identical(a[0], b[0])
    assert a[1] == b[1]


def _only_runs(folder, names):
    """Nothing beside the runs' files: no lock, checkpoint or temporary left."""
    assert sorted(p.name for p in folder.iterdir()) == sorted(names)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """RUN computed here (compiling the kernels in this process) and cached as a file."""
    root = tmp_path_factory.mktemp("fresh")
    path = write_run(campaign.simulate(RUN, root=root), RUN.path(root))
    return path


def _damage(path, kind, fresh):
    data = fresh.read_bytes()
    if kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "overwritten":
        path.write_bytes(np.random.default_rng(0).bytes(len(data)))
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "foreign":                       # a whole netCDF file, but not a run
        xr.Dataset({"x": ("i", np.arange(3.0))}).to_netcdf(path, engine="netcdf4")
    else:
        raise ValueError(kind)


KINDS = ("truncated", "overwritten", "empty", "foreign")


@pytest.mark.parametrize("kind", KINDS)
def test_a_damaged_cache_file_is_recomputed_with_a_warning_naming_it(tmp_path, fresh, kind):
    path = RUN.path(tmp_path)
    path.parent.mkdir(parents=True)
    _damage(path, kind, fresh)
    with pytest.warns(campaign.DamagedRunWarning, match=re.escape(str(path))) as record:
        [got] = campaign.ensure([RUN], root=tmp_path, workers=1, progress=False)
    assert got == path
    assert "recomputing" in str(record[0].message)
    _assert_same_run(read_run(path), read_run(fresh))
    _only_runs(path.parent, [path.name])


def test_the_campaign_counts_the_runs_computed_recomputed_and_cached(tmp_path, fresh):
    """The summary ``make reproduce`` prints says that a damaged run was recomputed."""
    first = campaign.ensure([OTHER], root=tmp_path, workers=1, progress=False)
    assert (first.computed, first.recomputed, first.cached) == (1, 0, 0)
    _damage(RUN.path(tmp_path), "truncated", fresh)
    with pytest.warns(campaign.DamagedRunWarning):
        done = campaign.ensure([RUN, OTHER], root=tmp_path, workers=1, progress=False)
    assert done == [RUN.path(tmp_path), OTHER.path(tmp_path)]
    assert (done.computed, done.recomputed, done.cached) == (0, 1, 1)
    assert done.summary() == "2 runs: 1 recomputed (its file was damaged), 1 cached"
    assert first.summary() == "1 runs: 1 computed, 0 cached"
    again = campaign.ensure([RUN, OTHER], root=tmp_path, workers=1, progress=False)
    assert again.summary() == "2 runs: 2 cached"


@pytest.mark.parametrize("kind", KINDS)
def test_a_damaged_cache_file_is_named_in_an_error_where_recomputing_is_off(tmp_path, fresh, kind):
    path = RUN.path(tmp_path)
    path.parent.mkdir(parents=True)
    _damage(path, kind, fresh)
    before = path.read_bytes()
    with pytest.raises(campaign.DamagedRunError, match=re.escape(str(path)) + ".*delete it and rerun"):
        campaign.ensure([RUN], root=tmp_path, workers=1, progress=False, recompute_damaged=False)
    assert path.read_bytes() == before                 # untouched, nothing computed
    _only_runs(path.parent, [path.name])
    with pytest.raises(campaign.DamagedRunError, match=re.escape(str(path)) + ".*delete it and rerun"):
        campaign.load([RUN], root=tmp_path)


def test_a_whole_cache_file_is_used_as_it_is(tmp_path, fresh):
    path = RUN.path(tmp_path)
    path.parent.mkdir(parents=True)
    path.write_bytes(fresh.read_bytes())
    stamp = path.stat().st_mtime_ns
    campaign.ensure([RUN], root=tmp_path, workers=1, progress=False, recompute_damaged=False)
    assert path.stat().st_mtime_ns == stamp
    _assert_same_run(campaign.load([RUN], root=tmp_path)[0], read_run(fresh))


def test_a_run_file_read_before_is_read_again_once_it_changes(tmp_path, fresh):
    """``read_whole`` keeps what it has read (``ensure`` reads every file, ``load`` again):
    a file rewritten since is read anew, and a caller changing its copy changes nothing kept."""
    path = RUN.path(tmp_path)
    path.parent.mkdir(parents=True)
    path.write_bytes(fresh.read_bytes())
    first = campaign.read_whole(path)
    first["mass"][:] = -1.0                                     # the caller's own copy
    again = campaign.read_whole(path)
    assert (again["mass"] > 0).all()
    write_run(again.assign(mass=again["mass"] * 2.0), path)    # a new file (atomic rename)
    assert np.array_equal(campaign.read_whole(path)["mass"], again["mass"] * 2.0)


HOLD = textwrap.dedent("""
    import fcntl, os, sys, time
    locks, staged, target, hold = sys.argv[1].split(","), sys.argv[2], sys.argv[3], float(sys.argv[4])
    fds = []
    for lock in locks:
        fds.append(os.open(lock, os.O_RDWR | os.O_CREAT, 0o644))
        fcntl.lockf(fds[-1], fcntl.LOCK_EX | fcntl.LOCK_NB)
        open(lock + ".held", "w").close()
    time.sleep(hold)
    os.replace(staged, target)    # writes one of its runs, then gives up (exits) without the other
""")


def test_runs_another_campaign_holds_are_waited_for_and_taken_over_if_it_gives_up(
        tmp_path, fresh, monkeypatch):
    """Another process holds the locks of RUN and OTHER; it writes RUN and exits without
    writing OTHER: this campaign computes neither while they are held, uses RUN as written
    and computes OTHER once the lock is free."""
    run_path, other_path = RUN.path(tmp_path), OTHER.path(tmp_path)
    run_path.parent.mkdir(parents=True)
    staged = tmp_path / "staged.nc"
    staged.write_bytes(fresh.read_bytes())
    inode = staged.stat().st_ino
    locks = [campaign.lock_of(p) for p in (run_path, other_path)]
    hold = 3.0
    holder = subprocess.Popen([sys.executable, "-c", HOLD, ",".join(map(str, locks)), str(staged),
                               str(run_path), str(hold)])
    deadline = time.monotonic() + 60
    while not all(os.path.exists(f"{lock}.held") for lock in locks):
        assert holder.poll() is None and time.monotonic() < deadline
        time.sleep(0.02)
    for lock in locks:
        os.unlink(f"{lock}.held")
    written = []
    real_write = campaign.write_run
    monkeypatch.setattr(campaign, "write_run", lambda ds, path: written.append(path) or real_write(ds, path))
    paths = campaign.ensure([RUN, OTHER], root=tmp_path, workers=1, progress=False, poll=0.1)
    assert holder.wait(10) == 0
    assert paths == [run_path, other_path]
    assert written == [other_path]                      # RUN is the holder's, not recomputed
    assert run_path.stat().st_ino == inode
    assert read_run(other_path).attrs["seed"] == 1
    _only_runs(run_path.parent, [run_path.name, other_path.name])


CAMPAIGN = textwrap.dedent("""
    import json, os, sys, time
    from pathlib import Path
    from dem.study import campaign
    root, me, peer = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
    tiny = json.loads(sys.argv[4])
    runs = [campaign.spec(f, 2.0, 45.0, seed=0, **tiny) for f in (15.0, 20.0, 25.0, 30.0)]
    # compile the kernels here (the pool's forked workers inherit them), then start with the peer
    campaign.simulate(campaign.spec(20.0, 2.0, 45.0, seed=0, **{**tiny, "time_limit": 0.05}),
                      root=root / f"warm-{me}")
    (root / f"ready-{me}").touch()
    deadline = time.monotonic() + 500
    while not (root / f"ready-{peer}").exists():
        if time.monotonic() > deadline:
            sys.exit("the peer never started")
        time.sleep(0.01)
    written, real_write = [], campaign.write_run
    def write_run(ds, path):
        written.append(Path(path).name)
        return real_write(ds, path)
    campaign.write_run = write_run
    paths = campaign.ensure(runs, root=root, workers=1, progress=False, poll=0.1)
    for ds in campaign.load(runs, root=root):
        assert ds.attrs["steps"] > 0
    stats = {p.name: [p.stat().st_ino, p.stat().st_mtime_ns] for p in paths}
    print(json.dumps({"written": written, "paths": [p.name for p in paths], "stats": stats}))
""")


def test_two_campaigns_at_once_on_one_folder_compute_every_run_once(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-c", CAMPAIGN, str(tmp_path), me, peer, json.dumps(TINY)],
                              stdout=subprocess.PIPE, text=True)
             for me, peer in (("a", "b"), ("b", "a"))]
    outs = [proc.communicate(timeout=600)[0] for proc in procs]
    assert [proc.returncode for proc in procs] == [0, 0]
    a, b = (json.loads(out.strip().splitlines()[-1]) for out in outs)
    names = [campaign.spec(f, 2.0, 45.0, seed=0, **TINY).path(tmp_path).name for f in (15.0, 20.0, 25.0, 30.0)]
    assert a["paths"] == b["paths"] == names
    assert not set(a["written"]) & set(b["written"]), "a run was computed by both"
    assert sorted(a["written"] + b["written"]) == sorted(names), "every run computed exactly once"
    assert a["stats"] == b["stats"]                     # neither rewrote a file the other had seen
    folder = tmp_path / "quick"
    _only_runs(folder, names)
    for name in names:
        assert campaign.read_whole(folder / name).attrs["steps"] > 0
    print("written by a:", a["written"], "by b:", b["written"])
