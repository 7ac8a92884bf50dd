"""The run loop and dataset of a screen scene: products over time, per-particle fates, Eq. 10."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

from dem.banana.sieving import CUT_SIZES, LOST, OVERSIZE, READINGS, UNDERSIZE, efficiency_parts, sieving_times
from dem.core.engine import ACTIVE, REMOVED, Engine
from dem.core.io import CHECKPOINT_SECONDS, read_checkpoint, write_checkpoint
from dem.core.provenance import digest, run_attrs
from dem.version import MODEL_VERSION

LEFT_FRACTION = 0.99   # the run ends when this share of the fed mass has left the screen (default)


def _progress(total_s: float, show: bool | None):
    """A tqdm bar over simulated time on a terminal (None: only when stderr is a terminal)."""
    if show is None:
        show = sys.stderr.isatty()
    if not show:
        return None
    from tqdm import tqdm
    return tqdm(total=round(total_s, 3), unit="s sim", bar_format="{l_bar}{bar}| {n:.2f}/{total} s [{elapsed}{postfix}]")


def run_screen(scene, progress: bool | None = None, checkpoint=None,
               checkpoint_every: float = CHECKPOINT_SECONDS, threads: int | None = None) -> xr.Dataset:
    """Simulate a screen scene until 99 % of the fed mass has left it (or its time limit).

    checkpoint: a file (.npz) where the run saves its whole state, atomically, every
    ``checkpoint_every`` s of wall time, at the end of an output interval; a run that finds
    the file at its start resumes from it (the caller removes it once the dataset is stored).
    A resumed run gives the same dataset as an uninterrupted one, every variable bit for bit:
    the engine is deterministic and the run goes on in the same chunks of steps (the feed
    retries a blocked release every 16 steps counted within a chunk). Only attrs that measure
    the session may differ: wall_seconds, cpu_seconds, compile_seconds (summed over the
    sessions), sphere_steps_per_second, git_commit, and resumed_at (s), the simulated time
    of the checkpoint it last resumed from (0: never interrupted). ``threads``: of the step
    (``dem.core.engine.Engine``; None: every core numba may use): the same dataset for any count."""
    e = Engine(scene, threads=threads)
    every = max(1, int(round(scene.output_interval / scene.dt)))
    limit = int(np.ceil(scene.duration / scene.dt))
    n_snap = getattr(getattr(scene, "setup", None), "snapshots", 6)
    feed_end = float(e.brelease.max())
    snap_every = max(1, int(np.ceil(feed_end / max(n_snap - 1, 1) / scene.output_interval)))
    series = {k: [] for k in ("time", "under", "over", "on", "fed", "ke", "ratio", "n_under", "n_over",
                              "on_mass", "fed_mass", "lost")}
    snaps = {"time": [], "position": []}
    spent, resumed_at = np.zeros(2), 0.0
    if checkpoint is not None and Path(checkpoint).exists():
        spent = _resume(checkpoint, scene, e, series, snaps)
        resumed_at = e.time
    bar = _progress(scene.duration, progress)
    if bar is not None and e.compile_state != "compiled":
        bar.set_postfix_str({"cached": "loading the compiled step",
                             "compile": "compiling the step (once per machine)"}[e.compile_state])
    elapsed = _clock(spent)
    saved = elapsed()[0]
    finished = False
    while e.steps < limit:
        e.max_overlap_ratio = 0.0
        e.advance(min(every, limit - e.steps))
        _sample(e, series, scene.screen.n_panels)
        if len(series["time"]) % snap_every == 0 and len(snaps["time"]) < n_snap:
            snaps["time"].append(e.time)
            snaps["position"].append(np.where(e.active[:, None], e.bx, np.nan))
        if bar is not None:
            bar.set_postfix_str(f"fed {series['fed'][-1]}, on {series['on'][-1]}, passed {series['n_under'][-1]}",
                                refresh=False)
            bar.update(e.time - bar.n)
        finished = _finished(e, _left_fraction(scene))
        if finished:
            break
        if checkpoint is not None and elapsed()[0] - saved >= checkpoint_every:
            _save(checkpoint, scene, e, series, snaps, elapsed())
            saved = elapsed()[0]
    if bar is not None:
        bar.close()
    wall, cpu = map(float, elapsed())
    return _dataset(scene, e, series, snaps, wall, cpu, finished, resumed_at)


def _sample(e, series, n_panels):
    """Append the products and the state of the screen now to the time series."""
    mass = e.bmass
    under = np.array([mass[(e.bfate == UNDERSIZE) & (e.bpanel == k)].sum() for k in range(n_panels)])
    released = e.bstate != 0
    on = e.bstate == ACTIVE
    series["time"].append(e.time)
    series["under"].append(under)
    series["over"].append(mass[e.bfate == OVERSIZE].sum())
    series["on"].append(int(on.sum()))
    series["fed"].append(int(released.sum()))
    series["n_under"].append(int((e.bfate == UNDERSIZE).sum()))
    series["n_over"].append(int((e.bfate == OVERSIZE).sum()))
    series["lost"].append(int((e.bfate == LOST).sum()))
    series["on_mass"].append(mass[on].sum())
    series["fed_mass"].append(mass[released].sum())
    series["ke"].append(e.kinetic_energy())
    series["ratio"].append(e.max_overlap_ratio)


def _left_fraction(scene) -> float:
    """The share of the fed mass whose leaving ends the run (the scene's preset, else LEFT_FRACTION)."""
    return getattr(getattr(scene, "setup", None), "left_fraction", LEFT_FRACTION)


def _finished(e, fraction: float) -> bool:
    """Every particle released and ``fraction`` of the mass off the screen."""
    released = e.bstate != 0
    return bool(released.all() and e.bmass[e.bstate == REMOVED].sum() >= fraction * e.bmass.sum())


def _clock(spent):
    """A function giving the run's wall and CPU seconds (2,) so far, ``spent`` included."""
    wall, cpu = time.perf_counter(), time.process_time()
    return lambda: spent + np.array([time.perf_counter() - wall, time.process_time() - cpu])


def _fingerprint(scene) -> str:
    """sha256 of the scene and the model version: which run a checkpoint belongs to."""
    return digest({"scene": scene.to_dict(), "model_version": MODEL_VERSION})


def _save(path, scene, e, series, snaps, spent):
    """Checkpoint: the engine's state, the series and snapshots so far, the seconds spent."""
    arrays = {f"engine.{k}": v for k, v in e.state().items()}
    for group, record in (("series", series), ("snaps", snaps)):
        arrays.update({f"{group}.{k}": np.array(v) for k, v in record.items()})
    write_checkpoint(path, {**arrays, "fingerprint": np.array(_fingerprint(scene)), "spent": spent})


def _resume(path, scene, e, series, snaps) -> np.ndarray:
    """Load the checkpoint at ``path`` into ``e``, ``series`` and ``snaps``; returns the wall
    and CPU seconds (2,) spent before it."""
    saved = read_checkpoint(path)
    if str(saved["fingerprint"]) != _fingerprint(scene):
        raise ValueError(f"checkpoint {path}: made by another scene or model version; remove it")
    e.restore({k.split(".", 1)[1]: v for k, v in saved.items() if k.startswith("engine.")})
    for group, record in (("series", series), ("snaps", snaps)):
        for k in record:
            record[k] = list(saved[f"{group}.{k}"])
    return saved["spent"]


def _dataset(scene, e, series, snaps, wall, cpu, finished, resumed_at):
    bodies = dict(mass=e.bmass, release_time=e.brelease, landing_time=e.bland, exit_time=e.bexit_t,
                  fate=e.bfate, exit_panel=e.bpanel, exit_position=e.bexit_x)
    return screen_dataset(scene, bodies, series, snaps, e.time, finished, {
        "dt": scene.dt, "steps": e.steps, "wall_seconds": wall, "compile_seconds": e.compile_seconds,
        "cpu_seconds": cpu - e.compile_cpu_seconds,
        "sphere_steps_per_second": float(e.sphere_steps / max(wall - e.compile_seconds, 1e-9)),
        "finished": int(finished), "time_limit": scene.duration, "resumed_at": resumed_at,
        "end_rule": f"{_left_fraction(scene):.0%} of the fed mass has left the screen", **run_attrs()})


def screen_dataset(scene, bodies: dict, series: dict, snaps: dict, end_time: float, finished: bool,
                   attrs: dict) -> xr.Dataset:
    """The run dataset of a screen scene, whichever code computed it: ``bodies``, per particle,
    mass (kg), release_time, landing_time, exit_time (s, NaN: none), fate, exit_panel,
    exit_position (m, (n, 3)); ``series`` the time series (lists per output interval: time,
    under (per panel), over, on, fed, ke, ratio, n_under, n_over, on_mass, fed_mass, lost);
    ``snaps`` time and position (n, 3) per snapshot; ``end_time`` (s) where the run stopped;
    ``attrs`` what the code says of the run (the scene and seed are added)."""
    n = bodies["mass"].size
    n_panels = scene.screen.n_panels
    shape = scene.all_particles("shape").astype(str)
    f32 = np.float32
    under = bodies["fate"] == UNDERSIZE
    times = sieving_times(bodies["mass"], bodies["release_time"], bodies["landing_time"],
                          bodies["exit_time"], end_time, finished)
    eff = {r: [efficiency_parts(scene.all_particles("diameter"), bodies["mass"], under, times[r], c)
               for c in CUT_SIZES] for r in READINGS}
    vars_ = {
        "diameter": ("particle", scene.all_particles("diameter").astype(f32),
                     {"units": "m", "long_name": "virtual diameter (Eq. 9)"}),
        "shape": ("particle", shape, {"long_name": "clump shape"}),
        "mass": ("particle", bodies["mass"], {"units": "kg", "long_name": "particle mass"}),
        "release_time": ("particle", bodies["release_time"], {"units": "s", "long_name": "release time"}),
        "landing_time": ("particle", bodies["landing_time"], {"units": "s", "long_name": "time of the first contact with the deck "
                                                "(or of falling through it untouched); NaN: never reached it"}),
        "fate": ("particle", bodies["fate"].astype(np.int8),
                 {"long_name": "fate", "flag_values": "0 1 2 3",
                  "flag_meanings": "on_screen undersize oversize lost"}),
        "exit_time": ("particle", bodies["exit_time"], {"units": "s", "long_name": "time of leaving the screen"}),
        "exit_panel": ("particle", bodies["exit_panel"].astype(np.int8), {"long_name": "panel passed (0 = feed end), -1 none"}),
        "exit_position": (("particle", "xyz"), bodies["exit_position"].astype(f32), {"units": "m", "long_name": "centre when leaving"}),
        "undersize_mass": (("time", "panel"), np.array(series["under"]),
                           {"units": "kg", "long_name": "cumulative undersize mass per panel"}),
        "oversize_mass": ("time", np.array(series["over"]), {"units": "kg", "long_name": "cumulative oversize mass"}),
        "on_screen": ("time", np.array(series["on"], np.int32), {"units": "1", "long_name": "particles on the screen"}),
        "fed": ("time", np.array(series["fed"], np.int32), {"units": "1", "long_name": "particles released"}),
        "fed_mass": ("time", np.array(series["fed_mass"]), {"units": "kg", "long_name": "mass released"}),
        "on_screen_mass": ("time", np.array(series["on_mass"]), {"units": "kg", "long_name": "mass on the screen"}),
        "undersize_count": ("time", np.array(series["n_under"], np.int32), {"units": "1", "long_name": "particles in the undersize"}),
        "oversize_count": ("time", np.array(series["n_over"], np.int32), {"units": "1", "long_name": "particles in the oversize"}),
        "lost_count": ("time", np.array(series["lost"], np.int32),
                       {"units": "1", "long_name": "particles that left through a closed side of the domain"}),
        "kinetic_energy": ("time", np.array(series["ke"], f32), {"units": "J", "long_name": "kinetic energy on the screen"}),
        "max_overlap_ratio": ("time", np.array(series["ratio"], f32),
                              {"units": "1", "long_name": "largest overlap / radius in the interval"}),
        "snapshot_position": (("snapshot", "particle", "xyz"), np.array(snaps["position"], f32).reshape(-1, n, 3),
                              {"units": "m", "long_name": "centre of mass at the snapshot times (NaN: not on the screen)"}),
        "sieving_time": ("reading", [times[r] for r in READINGS],
                         {"units": "s", "long_name": "t of Eq. 10 under each reading (NaN: unfinished run)"}),
        "efficiency": (("reading", "cut_size"), [[p["eta"] for p in eff[r]] for r in READINGS],
                       {"units": "% s-1", "long_name": "screening efficiency per unit time (Eq. 10)"}),
        **{k: ("cut_size", [p[k] for p in eff[READINGS[0]]], {"units": "kg", "long_name": name})
           for k, name in (("m_s1", "fine mass in the undersize"), ("m_s2", "fine mass fed"),
                           ("m_l1", "coarse mass in the undersize"), ("m_l2", "coarse mass fed"))},
    }
    ds = xr.Dataset(vars_, coords={
        "particle": np.arange(n), "xyz": ["x", "y", "z"], "panel": np.arange(n_panels),
        "time": ("time", np.array(series["time"]), {"units": "s", "long_name": "simulated time"}),
        "snapshot": ("snapshot", np.array(snaps["time"]), {"units": "s", "long_name": "snapshot time"}),
        "cut_size": ("cut_size", np.array(CUT_SIZES), {"units": "m", "long_name": "target (cut) size"}),
        "reading": ("reading", list(READINGS), {"long_name": "reading of Eq. 10's t (dem.screening.sieving_times)"})},
        attrs={"scene": json.dumps(scene.to_dict()),
               "seed": int(scene.origin["kwargs"]["seed"]) if scene.origin else -1, **attrs})
    return ds
