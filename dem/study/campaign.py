"""The campaign: the paper's run sets, cached per run, computed locally or on dask.distributed.

A run is cached as ``data/runs/<fidelity>/<key>.nc``; the key hashes the scene (its builder
call and every model parameter), the seed and the model version, never the git commit, so
a cached run is recomputed only when its results would change. Only the calling process
writes the cache, atomically, so an interrupted campaign leaves no partial file and resumes.
A run in progress checkpoints itself every few minutes of wall time to the hidden
``data/runs/<fidelity>/.<key>.ckpt.npz`` (``checkpoint_of``), so that a killed run (process,
dask worker or whole campaign) resumes where it was; the checkpoint is removed once the
run's .nc is written.

A cached file is used only if it reads whole: ``ensure`` loads every one fully and checks it
is a run dataset (``read_whole``); one that is not (truncated, overwritten, empty) is
recomputed with a ``DamagedRunWarning`` naming it, or, with ``recompute_damaged=False``,
stops the campaign with a ``DamagedRunError`` naming it (delete the file and rerun).
``load`` raises the same error for a damaged file.

Campaigns may run at once on one cache folder (Linux/POSIX). The rule: a run is computed,
written, and its checkpoint and temporaries removed, only by the process holding the run's
lock, a POSIX record lock (``fcntl.lockf``) on the hidden ``.<key>.lock`` beside the run
(``lock_of``). The campaign's own process takes it, without waiting, just before it gives the
run to a worker, and gives it up once the .nc is written, removing the lock file (one left
by a killed campaign is harmless and removed by the next). A run another campaign holds is
skipped, and waited for once this campaign has nothing else to compute: taken when its lock
is free, then used if it reads whole, else computed here. So no run is computed twice at
once and no campaign removes another's checkpoint or temporary file. The lock belongs to the
campaign's process, not to its pool workers (forked workers do not inherit it), and dies
with it.
"""
from __future__ import annotations

import errno
import fcntl
import os
import threading
import time
import warnings
from collections import OrderedDict
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from functools import lru_cache, partial
from pathlib import Path

from dem.banana.presets import banana_screen
from dem.core.io import CHECKPOINT_SECONDS, read_run, write_run
from dem.core.progress import bar as progress_bar, clock, say, shown
from dem.core.provenance import described, digest
from dem.paths import DATA
from dem.study import orthogonal as orthogonal_design
from dem.study import seedset
from dem.version import MODEL_VERSION

RUNS = DATA / "runs"
#: the seeds of every vibration setting in ``make reproduce`` (the replicates of Figures 4-6,
#: 9-11 and Tables 4, 5)
DEFAULT_SEEDS = [0, 1, 2]

#: Table 1's single-factor sweeps: (swept levels, fixed frequency Hz, amplitude mm, angle °)
SWEEPS = {
    "frequency": ((15.0, 20.0, 25.0, 30.0, 35.0, 40.0), None, 2.0, 45.0),
    "amplitude": ((1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5), 20.0, None, 45.0),
    "angle": ((25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0), 20.0, 2.0, None),
}
#: Table 2's experimental groups (read as the README says: 2.0 mm and 20 Hz)
TABLE2 = {
    "frequency": ((15.0, 20.0, 25.0, 30.0, 35.0), None, 2.0, 45.0),
    "amplitude": ((1.5, 2.0, 2.5, 3.0, 3.5), 20.0, None, 45.0),
    "angle": ((25.0, 35.0, 45.0, 55.0), 20.0, 2.0, None),
}
#: the single-factor sweeps whose seed noise hides the shape of η: every setting on their line
#: (the other two factors at the sweep's fixed values, no overrides) runs at
#: ``replicated_seeds`` of the campaign's, at the campaign presets ``REPLICATED_AT``. Chosen by
#: the rule "the fitted peak is interior in fewer than 90 % of bootstrap resamples" on the
#: standard campaign at seeds 0-2 (the amplitude sweep at 0.6 mm: 24 %; every other sweep and
#: cut size 97-100 %)
REPLICATED = ("amplitude",)
REPLICATED_AT = ("quick", "standard")


@dataclass(frozen=True)
class RunSpec:
    """One simulation: a vibration setting, a fidelity preset, a seed and preset overrides."""

    frequency_hz: float
    amplitude_mm: float
    angle_deg: float
    fidelity: str = "standard"
    seed: int = 0
    overrides: tuple = field(default=())        # sorted (name, value) pairs

    def scene(self):
        return banana_screen(self.frequency_hz, self.amplitude_mm, self.angle_deg,
                             fidelity=self.fidelity, seed=self.seed, **dict(self.overrides))

    @property
    def key(self) -> str:
        """sha256 over the scene description (its numbers to ``dem.core.provenance.KEY_DIGITS``
        significant digits), the seed and MODEL_VERSION (first 16 hex)."""
        return _key_of(self)

    def path(self, root: Path = RUNS) -> Path:
        return Path(root) / self.fidelity / f"{self.key}.nc"


@lru_cache(maxsize=None)
def _key_of(run: RunSpec) -> str:
    """``run.key``, computed once per process (building the scene to hash it takes ~10 ms)."""
    return digest({"scene": described(run.scene().to_dict()), "seed": run.seed,
                   "model_version": MODEL_VERSION})[:16]


def spec(frequency_hz, amplitude_mm, angle_deg, fidelity="standard", seed=0, **overrides) -> RunSpec:
    return RunSpec(float(frequency_hz), float(amplitude_mm), float(angle_deg), fidelity, int(seed),
                   tuple(sorted(overrides.items())))


def replicated_seeds(seeds) -> tuple:
    """``seeds`` and as many more after the largest (e.g. 0, 1, 2 → 0, 1, 2, 3, 4, 5)."""
    seeds = seedset.distinct(seeds)
    top = max(seeds) + 1
    return seeds + tuple(range(top, top + len(seeds)))


def seeds_at(frequency_hz, amplitude_mm, angle_deg, fidelity, seeds, overrides=None) -> tuple:
    """The seeds of a setting (Hz, mm, °): ``replicated_seeds(seeds)`` on the line of a
    ``REPLICATED`` sweep at a ``REPLICATED_AT`` preset without overrides, else ``seeds``."""
    point = {"frequency": frequency_hz, "amplitude": amplitude_mm, "angle": angle_deg}
    on_line = any(all(point[g] == fixed for g, fixed in zip(SWEEPS, SWEEPS[f][1:]) if g != f)
                  for f in REPLICATED)
    if on_line and fidelity in REPLICATED_AT and not overrides:
        return replicated_seeds(seeds)
    return tuple(seeds)


def sweep(table, factor, fidelity, seeds, overrides) -> list:
    """The runs of the sweep ``table[factor]`` = (levels, frequency Hz, amplitude mm, angle °;
    the swept one None), each level with ``seeds_at`` its setting (``seeds`` or more)."""
    levels, f, a, ang = table[factor]
    seeds = seedset.distinct(seeds)
    out = []
    for x in levels:
        vals = {"frequency": f, "amplitude": a, "angle": ang, factor: x}
        at = seeds_at(vals["frequency"], vals["amplitude"], vals["angle"], fidelity, seeds, overrides)
        out += [spec(vals["frequency"], vals["amplitude"], vals["angle"], fidelity, s, **overrides)
                for s in at]
    return out


def single_factor(factor, fidelity="standard", seeds=(0,), **overrides) -> list:
    """Table 1's sweep of ``factor`` (frequency | amplitude | angle)."""
    _check_factor(factor)
    return sweep(SWEEPS, factor, fidelity, seeds, overrides)


def table2(factor, fidelity="standard", seeds=(0,), **overrides) -> list:
    """Table 2's validation group of ``factor``."""
    _check_factor(factor)
    return sweep(TABLE2, factor, fidelity, seeds, overrides)


def orthogonal(fidelity="standard", seeds=(0,), **overrides) -> list:
    """The 16 runs of the L16 orthogonal design (Tables 3 and 4), in Table 4's order."""
    table = orthogonal_design.settings(orthogonal_design.L16)
    seeds = seedset.distinct(seeds)
    return [spec(f, a, ang, fidelity, s, **overrides)
            for f, a, ang in table[list(orthogonal_design.PARAMETERS)].itertuples(index=False) for s in seeds]


def paper_campaign(fidelity="standard", seeds=(0,), **overrides) -> list:
    """Every run the figures and tables need, without repeats."""
    runs = [r for f in SWEEPS for r in single_factor(f, fidelity, seeds, **overrides)]
    runs += [r for f in TABLE2 for r in table2(f, fidelity, seeds, **overrides)]
    runs += orthogonal(fidelity, seeds, **overrides)
    return list(dict.fromkeys(runs))


def _check_factor(factor):
    if factor not in SWEEPS:
        raise ValueError(f"factor = {factor!r} is not one of {', '.join(SWEEPS)}")


# ----------------------------------------------------------------------------- execution
#: what a run dataset has (``_dataset`` of dem.banana.screen_run): a file without them is not a run
RUN_VARIABLES = ("efficiency", "sieving_time", "fate", "mass", "time")
RUN_ATTRS = ("scene", "steps")
#: seconds between two looks at the runs another campaign holds
POLL_SECONDS = 1.0


class DamagedRunError(OSError):
    """A cached run's file cannot be read whole; the message names it (``path``), why
    (``why``) and what to do."""

    def __init__(self, path, why):
        super().__init__(f"cached run {path} cannot be read whole ({why}); delete it and "
                         f"rerun dem.campaign.ensure to recompute it")
        self.path, self.why = Path(path), why


class DamagedRunWarning(UserWarning):
    """A cached run's file could not be read whole and is recomputed."""


def checkpoint_of(path: Path) -> Path:
    """The hidden checkpoint beside a run's cache file ``path`` (.<key>.ckpt.npz)."""
    return path.with_name(f".{path.stem}.ckpt.npz")


def lock_of(path: Path) -> Path:
    """The hidden lock file beside a run's cache file ``path`` (.<key>.lock)."""
    return path.with_name(f".{path.stem}.lock")


#: the run files this process has read whole, (path, inode, size, mtime) → dataset, newest
#: last: ``ensure`` checks each file by reading it, and ``load`` then reads none again
_READ: OrderedDict = OrderedDict()
_READ_KEPT = 128


def read_whole(path: Path):
    """The run dataset at ``path``, read fully; FileNotFoundError if there is none,
    DamagedRunError (naming the file) if it cannot be read whole or is not a run dataset.
    A file read before and unchanged since (same inode, size and mtime) is not read again:
    the caller gets its own deep copy."""
    import netCDF4  # noqa: F401  (a missing library is not a damaged file: let it raise)

    from dem.banana.screen_run import with_deck, with_units
    from dem.banana.sieving import with_outcome
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: not cached (call dem.campaign.ensure first)") from None
    seen = (str(path.resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    if seen in _READ:
        _READ.move_to_end(seen)
        return _READ[seen].copy(deep=True)
    try:
        ds = read_run(path)
    except Exception as err:                      # OSError, RuntimeError, ValueError, ...
        raise DamagedRunError(path, f"{type(err).__name__}: {err}") from err
    missing = [v for v in RUN_VARIABLES if v not in ds.variables] + \
              [f"attr {a}" for a in RUN_ATTRS if a not in ds.attrs]
    if missing:
        raise DamagedRunError(path, f"not a run dataset: no {', '.join(missing)}")
    _READ[seen] = with_outcome(with_deck(with_units(ds)))
    while len(_READ) > _READ_KEPT:
        _READ.popitem(last=False)
    return ds.copy(deep=True)


def _state(path: Path):
    """None if ``path`` holds a whole run, "missing" if there is no file, else the damage."""
    try:
        read_whole(path)
    except FileNotFoundError:
        return "missing"
    except DamagedRunError as err:
        return err
    return None


_HELD: set = set()                 # the lock files this process holds (POSIX locks are per
_HELD_GUARD = threading.Lock()     # process: a second campaign in it must not take them again)


def try_lock(path: Path):
    """Take the lock of the run cached at ``path`` without waiting: its file descriptor, or
    None where another campaign (process, or campaign of this process) holds it."""
    lock = lock_of(path)
    lock.parent.mkdir(parents=True, exist_ok=True)
    with _HELD_GUARD:
        if lock in _HELD:
            return None
        while True:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                os.close(fd)
                if err.errno in (errno.EACCES, errno.EAGAIN):
                    return None
                raise
            try:                   # the holder may have removed the file before we locked it
                here = os.stat(lock)
                mine = os.fstat(fd)
                if (here.st_dev, here.st_ino) == (mine.st_dev, mine.st_ino):
                    _HELD.add(lock)
                    return fd
            except FileNotFoundError:
                pass
            os.close(fd)


def unlock(path: Path, fd: int):
    """Give up the lock taken by ``try_lock``, removing the lock file."""
    lock = lock_of(path)
    with _HELD_GUARD:
        lock.unlink(missing_ok=True)
        os.close(fd)
        _HELD.discard(lock)


def _temporaries(path: Path) -> list:
    """The temporaries that killed writes of the run at ``path`` left (``atomic_write``'s
    .<name>.*.tmp of the run's file and of its checkpoint)."""
    return [stale for target in (path, checkpoint_of(path))
            for stale in path.parent.glob(f".{target.name}.*.tmp")]


def _tidy(path: Path, checkpoint: bool = True):
    """Remove the temporaries (and the checkpoint) of a killed computation of the run at
    ``path``: only with the run's lock held."""
    if checkpoint:
        checkpoint_of(path).unlink(missing_ok=True)
    for stale in _temporaries(path):
        stale.unlink(missing_ok=True)


def _tidy_cached(path: Path):
    """For a whole cached run: remove the checkpoint, temporaries and lock file a killed
    campaign left beside it, if no campaign holds its lock."""
    if not (lock_of(path).exists() or checkpoint_of(path).exists() or _temporaries(path)):
        return
    fd = try_lock(path)
    if fd is not None:
        _tidy(path)
        unlock(path, fd)


def simulate(run: RunSpec, root: Path = RUNS, checkpoint_every: float = CHECKPOINT_SECONDS,
             threads: int = 1):
    """Compute one run's dataset (what a worker process or dask task does) on ``threads``
    threads, checkpointing every ``checkpoint_every`` s of wall time under ``root`` and
    resuming from a checkpoint found there."""
    from dem.banana.screen_run import run_screen
    return run_screen(run.scene(), progress=False, checkpoint=checkpoint_of(run.path(root)),
                      checkpoint_every=checkpoint_every, threads=threads)


class Ensured(list):
    """What ``ensure`` returns: the cache paths, in the order of its runs, and how they came
    to be there: ``computed`` (not cached: computed here), ``recomputed`` (a damaged file:
    computed again here) and ``cached`` (read whole as they were, or written meanwhile by
    another campaign)."""

    def __init__(self, paths, computed: int = 0, recomputed: int = 0):
        super().__init__(paths)
        self.computed, self.recomputed = computed, recomputed

    @property
    def cached(self) -> int:
        return len(self) - self.computed - self.recomputed

    def summary(self) -> str:
        """E.g. "76 runs: 1 recomputed (its file was damaged), 75 cached" (counts of 0 are
        left out, but for the cached)."""
        damaged = "its file was" if self.recomputed == 1 else "their files were"
        parts = [f"{self.computed} computed"] * bool(self.computed) + \
                [f"{self.recomputed} recomputed ({damaged} damaged)"] * bool(self.recomputed)
        return f"{len(self)} runs: " + ", ".join(parts + [f"{self.cached} cached"])


def ensure(runs, root: Path = RUNS, workers: int | None = None, scheduler=None,
           progress: bool | None = None, checkpoint_every: float = CHECKPOINT_SECONDS,
           recompute_damaged: bool = True, poll: float = POLL_SECONDS) -> Ensured:
    """Make sure every run is cached under ``root``; compute the missing ones.

    workers: local processes (default: the machine's cores); scheduler: None for local
    processes, "local" for a dask LocalCluster, or a dask scheduler address
    ("tcp://host:8786"). checkpoint_every: wall seconds between a run's checkpoints (a
    remote cluster's workers must see ``root``). Returns the cache paths, in the order of
    ``runs``, once every one is there and whole, as an ``Ensured`` list (which also counts
    the runs computed, recomputed and cached).

    A cached file that does not read whole is recomputed, with a DamagedRunWarning naming
    it; with ``recompute_damaged=False`` a DamagedRunError naming it is raised instead,
    before anything is computed. Several campaigns may run at once on one folder (see the
    module's docstring): each run is computed by the one holding its lock; the runs another
    holds are waited for (looked at every ``poll`` s), and computed here if it gives up
    without writing them. Checkpoints are kept (a run resumes from its own)."""
    runs = list(dict.fromkeys(runs))
    paths = {r: r.path(root) for r in runs}
    pending = []
    for run in runs:
        state = _state(paths[run])
        if state is None:
            _tidy_cached(paths[run])
        elif isinstance(state, DamagedRunError) and not recompute_damaged:
            raise state
        else:
            pending.append(run)
    if not pending:
        return Ensured(paths[r] for r in runs)
    cores = os.cpu_count() or 1
    workers = max(1, min(workers or cores, len(pending)))
    bar = _bar(pending, progress, root, workers)
    held = {}
    damaged = set()                               # the runs recomputed because damaged

    def take():
        """The next pending run to compute here, its lock taken (None: none now)."""
        for run in list(pending):
            path = paths[run]
            fd = try_lock(path)
            if fd is None:                        # another campaign computes it
                continue
            pending.remove(run)
            held[run] = fd
            state = _state(path)                  # it may have been written meanwhile
            if state is None:
                _tidy(path)
                unlock(path, held.pop(run))
                if bar is not None:
                    bar.update(1)
                continue
            if isinstance(state, DamagedRunError):
                if not recompute_damaged:
                    raise state
                warnings.warn(f"cached run {path} cannot be read whole ({state.why}): "
                              f"recomputing it", DamagedRunWarning)
                damaged.add(run)
            _tidy(path, checkpoint=False)         # the run resumes from its checkpoint
            return run
        return None

    # one thread per run: a campaign uses the cores as processes, and each run's cost (the
    # accuracy study's) is that of one core
    task = partial(simulate, root=Path(root), checkpoint_every=checkpoint_every, threads=1)
    limit = len(pending) if scheduler not in (None, "local") else workers
    done = _execute(task, take, lambda: bool(pending), workers, limit, scheduler, poll)
    computed = 0
    try:
        for run, ds in done:
            computed += 1
            write_run(ds, paths[run])
            checkpoint_of(paths[run]).unlink(missing_ok=True)
            unlock(paths[run], held.pop(run))
            if bar is not None:
                bar.update(1)
    finally:
        done.close()
        for run, fd in held.items():              # a failed campaign: others may take them
            unlock(paths[run], fd)
        if bar is not None:
            bar.close()
    return Ensured((paths[r] for r in runs), computed - len(damaged), len(damaged))


def _drive(submit, first_done, take, more, limit, poll):
    """Keep up to ``limit`` runs from ``take()`` in flight (``submit(run)`` gives a future);
    yield (run, future) as they finish (``first_done(futures, timeout)``: the finished ones);
    while ``more()`` runs remain that only another campaign may give, look again every
    ``poll`` s."""
    futures = {}
    while True:
        while len(futures) < limit and (run := take()) is not None:
            futures[submit(run)] = run
        if not futures:
            if not more():
                return
            time.sleep(poll)
            continue
        for fut in first_done(list(futures), poll if more() else None):
            yield futures.pop(fut), fut


def _execute(task, take, more, workers, limit, scheduler, poll):
    """Yield (run, task(run)) as runs finish, for the runs ``take()`` gives. On dask, a run
    whose worker dies is given to another worker (or the restarted one), which resumes from
    the run's checkpoint. A local worker keeps the NUMBA_NUM_THREADS it inherits (numba was
    imported before the fork, and a value changed under it stops its next compile); the
    task's own thread count (one, ``simulate``) decides what the step uses."""
    if scheduler is None:
        def first_done(futures, timeout):
            return wait(futures, timeout=timeout, return_when=FIRST_COMPLETED).done
        with ProcessPoolExecutor(workers) as pool:
            for run, fut in _drive(partial(pool.submit, task), first_done, take, more, limit, poll):
                try:
                    yield run, fut.result()
                except Exception as err:
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise RuntimeError(f"campaign run {run} failed: {err}") from err
        return
    from dask.distributed import Client, LocalCluster
    from dask.distributed import wait as dask_wait
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               env={"NUMBA_NUM_THREADS": "1"}, dashboard_address=None)

    def first_done(futures, timeout):
        try:
            return dask_wait(futures, timeout=timeout, return_when="FIRST_COMPLETED").done
        except TimeoutError:
            return ()
    try:
        with Client(cluster if cluster is not None else scheduler) as client:
            def submit(run):
                return client.submit(task, run, pure=False, retries=2)
            for run, fut in _drive(submit, first_done, take, more, limit, poll):
                yield run, fut.result()
    finally:
        if cluster is not None:
            cluster.close()


def _bar(pending, progress, root, workers):
    """The campaign's bar (``dem.core.progress.bar``, a line per run in a notebook), after a
    line that says how many runs and about how long."""
    if not shown(progress):
        return None
    n = len(pending)
    say(f"campaign: computing {n} run{'s' * (n != 1)} on {workers} worker{'s' * (workers != 1)}, "
        f"{_about(pending, root, workers)}")
    return progress_bar(n, progress, lines=True, unit="run", desc="campaign")


def _about(pending, root, workers, sample: int = 30) -> str:
    """How long the ``pending`` runs take, from the median CPU seconds of up to ``sample``
    cached runs of their fidelities under ``root``: "about 2 min (…)"."""
    import statistics

    import netCDF4
    seconds = []
    for folder in sorted({Path(root) / r.fidelity for r in pending}):
        for path in sorted(folder.glob("*.nc"))[:sample]:
            try:
                with netCDF4.Dataset(path) as nc:
                    seconds.append(float(nc.getncattr("cpu_seconds")))
            except (OSError, AttributeError):     # damaged, or written before cpu_seconds
                continue
    if not seconds:
        return "how long is known once the first has finished (no cached run to go by)"
    rounds = -(-len(pending) // workers)
    return (f"about {clock(statistics.median(seconds) * rounds)} (the median cached run at this "
            f"fidelity took {clock(statistics.median(seconds))} of CPU)")


def load(runs, root: Path = RUNS) -> list:
    """The cached datasets of ``runs`` (they must exist: call ``ensure`` first); a file that
    cannot be read whole raises DamagedRunError naming it."""
    return [read_whole(r.path(root)) for r in runs]
