"""Faults: a run killed with SIGKILL resumes from its checkpoint bit for bit; a campaign killed
at a random moment leaves no partial file and a rerun completes it; a run whose dask worker
is killed is retried and completes, and a serial run does not wait for the numba lock that a
killed process left taken.

Real processes, real SIGKILL, a real dask.distributed LocalCluster, real netCDF files under
``tmp_path``. The processes are forked from this one after the kernel is compiled here, so
none of them compiles it again (dask's workers too: multiprocessing-method ``fork``).
``make reproduce`` itself (about 4 min even at quick fidelity) is not run: its kill is checked
on the two layers it writes through, each killed in its own process group at a random moment
— ``campaign.ensure`` (the runs' .nc and their checkpoints) and ``dem.faces.figures`` (figures and
tables; the notebooks write through nothing else). The random moments come from seeded
generators (one fixed seed per test), so every run of the suite draws the same delays.
"""
import multiprocessing
import os
import random
import signal
import threading
import time
from functools import partial

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from dem.banana.screen_run import run_screen
from dem.core.engine import ACTIVE, REMOVED, Engine
from dem.core.io import CHECKPOINT_SECONDS, read_checkpoint, read_run, write_run
from dem.core.provenance import result_attrs
from dem.faces.figures import markdown, save_figure, save_table
from dem.study import campaign

#: a tiny screen run: 20 particles, 0.6 s simulated in 60 output chunks (about 1 s of CPU); a
#: step well inside the impact limit whatever the seed's smallest particle
TINY = dict(count=20, time_limit=0.6, dt_fraction=0.15)
RUN = campaign.spec(22.0, 2.2, 39.0, "quick", 0, **TINY)
#: output chunks after which every particle of RUN is fed and some have left the screen
SETTLED = 20


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """RUN uninterrupted and without checkpoints, through a netCDF file like a cached run."""
    path = tmp_path_factory.mktemp("reference") / "run.nc"
    return read_run(write_run(run_screen(RUN.scene(), progress=False), path))


def _assert_same_run(ds, ref):
    """Every variable equal bit for bit, every attr equal but the session's."""
    assert sorted(ds.variables) == sorted(ref.variables)
    for name, var in ref.variables.items():
        a, b = ds[name].values, var.values
        assert a.dtype == b.dtype and a.shape == b.shape, name
        same = a.tobytes() == b.tobytes() if b.dtype.kind in "fiub" else a.tolist() == b.tolist()
        assert same, f"{name} differs"
    assert result_attrs(ds) == result_attrs(ref)


def _in_contact(e) -> bool:
    """Forces and wire-contact histories on: a state whose restore is not trivial (the few
    particles of RUN bounce on the vibrating mesh, so not every chunk ends in contact)."""
    return bool(np.abs(e.bforce).max() > 0 and np.abs(e.mhist).max() > 0)


def _fork(target) -> multiprocessing.Process:
    """Start ``target()`` in a forked process that leads its own process group."""
    def lead():
        os.setpgrp()
        target()
    proc = multiprocessing.get_context("fork").Process(target=lead)
    proc.start()
    return proc


def _kill(proc):
    """SIGKILL the process group of ``proc`` (it and its pool workers) and reap it."""
    os.killpg(proc.pid, signal.SIGKILL)
    proc.join()
    assert proc.exitcode == -signal.SIGKILL


def _wait_for(condition, timeout=180.0):
    """Poll ``condition()`` every 2 ms until it holds (AssertionError after ``timeout`` s)."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.002)


def _ensure(runs, root, checkpoint_every=CHECKPOINT_SECONDS):
    return campaign.ensure(runs, root=root, workers=1, progress=False, checkpoint_every=checkpoint_every)


def test_engine_state_restores_a_run_bit_for_bit(reference):
    scene = RUN.scene()
    chunk = round(scene.output_interval / scene.dt)
    a = Engine(scene)
    while not _in_contact(a) and a.time < scene.duration:
        a.advance(chunk)
    assert _in_contact(a)
    a._grow(2 * a.pj.size)                       # as after an OVERFLOW: a grown pair list
    b = Engine(scene)
    b.restore(a.state())
    assert b.pj.size == a.pj.size and b.steps == a.steps and b.time == a.time
    for e in (a, b):
        for _ in range(5):
            e.advance(chunk)
    sa, sb = a.state(), b.state()
    assert sa.keys() == sb.keys()
    timings = {"compile_seconds", "compile_cpu_seconds"}
    assert [k for k in sa if sa[k].tobytes() != sb[k].tobytes() and k not in timings] == []
    with pytest.raises(ValueError, match="another scene"):
        Engine(campaign.spec(22.0, 2.2, 39.0, "quick", 0, **{**TINY, "count": 21}).scene()).restore(sa)


def test_a_run_killed_with_sigkill_resumes_from_its_checkpoint_bit_for_bit(tmp_path, reference):
    """Killed at a random moment once every particle is fed and some have left (one
    checkpoint per output chunk)."""
    nc = RUN.path(tmp_path)
    ckpt = campaign.checkpoint_of(nc)
    chunk = round(RUN.scene().output_interval / reference.attrs["dt"])
    proc = _fork(partial(_ensure, [RUN], tmp_path, checkpoint_every=0.0))
    _wait_for(lambda: ckpt.exists() and read_checkpoint(ckpt)["engine.steps"] >= SETTLED * chunk)
    time.sleep(random.Random(1).uniform(0.0, 0.2))
    _kill(proc)
    assert not nc.exists()                        # killed mid-run
    state = read_checkpoint(ckpt)
    assert (state["engine.bstate"] == ACTIVE).any() and (state["engine.bstate"] == REMOVED).any()
    steps = int(state["engine.steps"])
    assert steps < reference.attrs["steps"]
    [path] = _ensure([RUN], tmp_path)
    ds = read_run(path)
    assert ds.attrs["resumed_at"] == steps * reference.attrs["dt"]
    _assert_same_run(ds, reference)
    assert sorted(p.name for p in nc.parent.iterdir()) == [nc.name]   # checkpoint and temporaries gone


def test_a_campaign_killed_at_a_random_moment_leaves_no_partial_run_and_a_rerun_completes_it(
        tmp_path, reference):
    runs = [RUN] + [campaign.spec(22.0, 2.2, 39.0, "quick", seed, **TINY) for seed in (1, 2)]
    folder = RUN.path(tmp_path).parent
    proc = _fork(partial(_ensure, runs, tmp_path, checkpoint_every=0.0))
    work = reference.attrs["wall_seconds"] - reference.attrs["compile_seconds"]
    time.sleep(random.Random(2).uniform(0.0, 2.0 * work))    # the three runs take about 3 × work: kill inside them
    _kill(proc)
    visible = [p for p in folder.iterdir() if not p.name.startswith(".")] if folder.exists() else []
    assert all(p.suffix == ".nc" for p in visible)
    for p in visible:                             # every .nc there is complete
        assert read_run(p).attrs["steps"] > 0
    paths = _ensure(runs, tmp_path)
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in paths)
    _assert_same_run(read_run(paths[0]), reference)


def _write_forever(fig, df, folder):
    """What a notebook does, over and over: a figure and a table into ``folder``."""
    while True:
        save_figure(fig, "figure", folder)
        save_table(df, "table", folder)


def test_figures_and_tables_killed_mid_write_stay_whole(tmp_path):
    fig = Figure()
    fig.subplots().scatter(*np.random.default_rng(0).random((2, 20000)), s=1)
    df = pd.DataFrame({"eta": [1.25, 2.5]}, index=pd.Index(["A1", "A2"], name="level"))
    whole = save_figure(fig, "figure", tmp_path / "whole") + save_table(df, "table", tmp_path / "whole")
    folder = tmp_path / "killed"
    proc = _fork(partial(_write_forever, fig, df, folder))
    _wait_for(lambda: all((folder / p.name).exists() for p in whole))
    time.sleep(random.Random(3).uniform(0.0, 0.3))
    _kill(proc)
    for p in whole:                               # every file is whole, byte for byte...
        assert (folder / p.name).read_bytes() == p.read_bytes(), p.name
    assert list(folder.glob(".*.tmp"))            # ...though the kill cut a write short
    assert (folder / "table.md").read_text() == markdown(df) + "\n"
    save_figure(fig, "figure", folder)
    save_table(df, "table", folder)
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in whole)


def _hold_numba_thread_lock(held):
    """Take numba's threading-layer lock (shared with the other forks of this process's
    parent), say so, and keep it."""
    from numba.np.ufunc import parallel
    parallel._backend_init_process_lock.acquire()
    held.set()
    time.sleep(3600)


def _nanny_of_a_killed_lock_holder():
    """As a dask nanny whose worker died in a numba thread call: give this process (and its
    forks) a numba lock of its own, fork a process that takes it and kill that one, then fork
    a serial run of RUN. Exit code: 0 the run stepped, 2 it still waits after 120 s, 3 it
    failed, 4 the lock was not left taken."""
    import numba
    from numba.np.ufunc import parallel
    numba.get_num_threads()
    parallel._backend_init_process_lock = multiprocessing.get_context("fork").RLock()   # not the test's
    held = multiprocessing.get_context("fork").Event()
    holder = _fork(partial(_hold_numba_thread_lock, held))
    held.wait(60)
    _kill(holder)
    if parallel._backend_init_process_lock.acquire(timeout=0.5):
        os._exit(4)
    runner = _fork(lambda: Engine(RUN.scene()).advance(10))
    runner.join(120)
    if runner.is_alive():
        _kill(runner)
        os._exit(2)
    os._exit(0 if runner.exitcode == 0 else 3)


def test_a_serial_step_forked_after_a_process_died_holding_numbas_thread_lock_still_runs(reference):
    """A process killed while it held numba's threading-layer lock (as a dask worker killed in
    a numba thread call) leaves that lock taken for every other fork of its parent (the nanny):
    a serial run forked after it steps, for it never takes that lock (``Engine.advance`` sets
    numba's thread count for the threaded step only). The nanny is a fork of its own, so this
    process's lock stays free."""
    nanny = _fork(_nanny_of_a_killed_lock_holder)
    nanny.join(300)
    assert nanny.exitcode == 0


def _kill_worker_when(path, pids, record):
    """Once ``path`` exists, SIGKILL the worker processes ``pids``; note whether the run was done."""
    _wait_for(path.exists)
    record["done_before_kill"] = record["nc"].exists()
    for pid in pids:
        os.kill(pid, signal.SIGKILL)


def test_a_run_whose_dask_worker_is_killed_is_retried_and_resumes(tmp_path, reference):
    import dask
    from dask.distributed import Client, LocalCluster
    nc = RUN.path(tmp_path)
    record = {"nc": nc}
    with dask.config.set({"distributed.worker.multiprocessing-method": "fork"}), \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        first = set(client.run(os.getpid).values())
        killer = threading.Thread(target=_kill_worker_when, args=(campaign.checkpoint_of(nc), first, record))
        killer.start()
        [path] = campaign.ensure([RUN], root=tmp_path, scheduler=cluster.scheduler_address,
                                 progress=False, checkpoint_every=0.0)
        killer.join()
        after = set(client.run(os.getpid).values())
    assert record.get("done_before_kill") is False
    assert after and after.isdisjoint(first)      # the worker died and the nanny restarted it
    ds = read_run(path)
    assert ds.attrs["resumed_at"] > 0             # the retry resumed from the killed one's checkpoint
    _assert_same_run(ds, reference)
