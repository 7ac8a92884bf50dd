"""The campaign: the paper's run sets, cached per run, computed locally or on dask.distributed.

A run is cached as ``data/runs/<fidelity>/<key>.nc``; the key hashes the scene (its builder
call and every model parameter), the seed and the model version, never the git commit, so
a cached run is recomputed only when its results would change. Only the calling process
writes the cache, atomically, so an interrupted campaign leaves no partial file and resumes.
A run in progress checkpoints itself every few minutes of wall time to the hidden
``data/runs/<fidelity>/.<key>.ckpt.npz`` (``checkpoint_of``), so that a killed run (process,
dask worker or whole campaign) resumes where it was; the checkpoint is removed once the
run's .nc is written.
"""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

from . import orthogonal as orthogonal_design
from .io import CHECKPOINT_SECONDS, read_run, write_run
from .provenance import digest
from .scenes import banana_screen
from .version import MODEL_VERSION

RUNS = Path(__file__).resolve().parent.parent / "data" / "runs"

#: Table 1's single-factor sweeps: (swept levels, fixed frequency Hz, amplitude mm, angle °)
SWEEPS = {
    "frequency": ((15.0, 20.0, 25.0, 30.0, 35.0, 40.0), None, 2.0, 45.0),
    "amplitude": ((1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5), 20.0, None, 45.0),
    "angle": ((25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0), 20.0, 2.0, None),
}
#: Table 2's experimental groups (read as DESIGN.md says: 2.0 mm and 20 Hz)
TABLE2 = {
    "frequency": ((15.0, 20.0, 25.0, 30.0, 35.0), None, 2.0, 45.0),
    "amplitude": ((1.5, 2.0, 2.5, 3.0, 3.5), 20.0, None, 45.0),
    "angle": ((25.0, 35.0, 45.0, 55.0), 20.0, 2.0, None),
}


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
        """sha256 over the scene description, the seed and MODEL_VERSION (first 16 hex)."""
        return digest({"scene": self.scene().to_dict(), "seed": self.seed,
                       "model_version": MODEL_VERSION})[:16]

    def path(self, root: Path = RUNS) -> Path:
        return Path(root) / self.fidelity / f"{self.key}.nc"


def spec(frequency_hz, amplitude_mm, angle_deg, fidelity="standard", seed=0, **overrides) -> RunSpec:
    return RunSpec(float(frequency_hz), float(amplitude_mm), float(angle_deg), fidelity, int(seed),
                   tuple(sorted(overrides.items())))


def _sweep(table, factor, fidelity, seeds, overrides):
    levels, f, a, ang = table[factor]
    out = []
    for x in levels:
        vals = {"frequency": f, "amplitude": a, "angle": ang, factor: x}
        out += [spec(vals["frequency"], vals["amplitude"], vals["angle"], fidelity, s, **overrides)
                for s in seeds]
    return out


def single_factor(factor, fidelity="standard", seeds=(0,), **overrides) -> list:
    """Table 1's sweep of ``factor`` (frequency | amplitude | angle)."""
    _check_factor(factor)
    return _sweep(SWEEPS, factor, fidelity, seeds, overrides)


def table2(factor, fidelity="standard", seeds=(0,), **overrides) -> list:
    """Table 2's validation group of ``factor``."""
    _check_factor(factor)
    return _sweep(TABLE2, factor, fidelity, seeds, overrides)


def orthogonal(fidelity="standard", seeds=(0,), **overrides) -> list:
    """The 16 runs of the L16 orthogonal design (Tables 3 and 4), in Table 4's order."""
    table = orthogonal_design.settings(orthogonal_design.L16)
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
def checkpoint_of(path: Path) -> Path:
    """The hidden checkpoint beside a run's cache file ``path`` (.<key>.ckpt.npz)."""
    return path.with_name(f".{path.stem}.ckpt.npz")


def simulate(run: RunSpec, root: Path = RUNS, checkpoint_every: float = CHECKPOINT_SECONDS):
    """Compute one run's dataset (what a worker process or dask task does), checkpointing
    every ``checkpoint_every`` s of wall time under ``root`` and resuming from a checkpoint
    found there."""
    from .products import run_screen
    return run_screen(run.scene(), progress=False, checkpoint=checkpoint_of(run.path(root)),
                      checkpoint_every=checkpoint_every)


def _init_worker(threads: int):
    os.environ["NUMBA_NUM_THREADS"] = str(threads)


def ensure(runs, root: Path = RUNS, workers: int | None = None, scheduler=None,
           progress: bool | None = None, checkpoint_every: float = CHECKPOINT_SECONDS) -> list:
    """Make sure every run is cached under ``root``; compute the missing ones.

    workers: local processes (default: the machine's cores); scheduler: None for local
    processes, "local" for a dask LocalCluster, or a dask scheduler address
    ("tcp://host:8786"). checkpoint_every: wall seconds between a run's checkpoints (a
    remote cluster's workers must see ``root``). Returns the cache paths, in the order of
    ``runs``. One campaign at a time per cache folder: temporary files of killed writes are
    removed on entry, checkpoints are kept (a run resumes from its own)."""
    runs = list(dict.fromkeys(runs))
    paths = {r: r.path(root) for r in runs}
    for folder in {p.parent for p in paths.values()}:
        for stale in folder.glob(".*.tmp"):      # left by a write that was killed
            stale.unlink()
    todo = [r for r in runs if not paths[r].exists()]
    for run in set(runs) - set(todo):            # killed between its .nc and the unlink below
        checkpoint_of(paths[run]).unlink(missing_ok=True)
    if todo:
        cores = os.cpu_count() or 1
        workers = max(1, min(workers or cores, len(todo)))
        bar = _bar(len(todo), progress)
        task = partial(simulate, root=Path(root), checkpoint_every=checkpoint_every)
        for run, ds in _execute(task, todo, workers, max(1, cores // workers), scheduler):
            write_run(ds, paths[run])
            checkpoint_of(paths[run]).unlink(missing_ok=True)
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
    return [paths[r] for r in runs]


def _execute(task, todo, workers, threads, scheduler):
    """Yield (run, task(run)) as runs finish. On dask, a run whose worker dies is given to
    another worker (or the restarted one), which resumes from the run's checkpoint."""
    if scheduler is None:
        with ProcessPoolExecutor(workers, initializer=_init_worker, initargs=(threads,)) as pool:
            futures = {pool.submit(task, r): r for r in todo}
            for fut in as_completed(futures):
                try:
                    yield futures[fut], fut.result()
                except Exception as err:
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise RuntimeError(f"campaign run {futures[fut]} failed: {err}") from err
        return
    from dask.distributed import Client, LocalCluster, as_completed as dask_completed
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               env={"NUMBA_NUM_THREADS": str(threads)}, dashboard_address=None)
    with Client(cluster if cluster is not None else scheduler) as client:
        futures = {client.submit(task, r, pure=False, retries=2): r for r in todo}
        for fut in dask_completed(futures):
            yield futures[fut], fut.result()
    if cluster is not None:
        cluster.close()


def _bar(total, progress):
    import sys
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm
    return tqdm(total=total, unit="run", desc="campaign")


def load(runs, root: Path = RUNS) -> list:
    """The cached datasets of ``runs`` (they must exist: call ``ensure`` first)."""
    return [read_run(r.path(root)) for r in runs]
