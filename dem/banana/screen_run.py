"""The run loop and dataset of a screen scene: products over time, per-particle fates, Eq. 10."""
from __future__ import annotations

import json
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import xarray as xr

from dem.banana.sieving import (CUT_SIZES, LOST, OVERSIZE, READINGS, RETAINED_ATTRS, UNDERSIZE, efficiency_parts,
                                outcome_of, retained_share, sieving_times)
from dem.core.engine import ACTIVE, REMOVED, Engine
from dem.core.kernels.compiled import CACHE as KERNEL_CACHE, compile_estimate
from dem.core.io import CHECKPOINT_SECONDS, read_checkpoint, write_checkpoint
from dem.core.progress import bar as progress_bar
from dem.core.provenance import digest, run_attrs
from dem.model.deck import Screen
from dem.version import MODEL_VERSION

LEFT_FRACTION = 0.99   # the run ends when this share of the fed mass has left the screen (default)
#: the words after the progress bar and what each counts (``python -m dem run --help`` lists them)
BAR_WORDS = {
    "mass off": "the share of the fed mass that has left the screen / the share that ends the run (%)",
    "t": "simulated time / the time limit (s), where the run stops unfinished",
    "fed": "particles released so far",
    "on": "particles on the screen now",
    "under": "particles that fell through the mesh (undersize)",
    "over": "particles that left over the discharge end (oversize)",
}


#: the attrs of the run dataset's indices and labels: with them every coordinate and variable
#: has units (``with_units`` adds them to a run file written before they were)
LABEL_ATTRS = {
    "particle": {"units": "1", "long_name": "particle index, in the feed's order"},
    "xyz": {"units": "1", "long_name": "axis: x along the flow, y across, z up (the screen at rest)"},
    "panel": {"units": "1", "long_name": "panel index, 0 = the feed end"},
    "reading": {"units": "1", "long_name": "reading of Eq. 10's t (dem.screening.sieving_times)"},
    "shape": {"units": "1", "long_name": "clump shape"},
    "fate": {"units": "1", "long_name": "fate", "flag_values": "0 1 2 3",
             "flag_meanings": "on_screen undersize oversize lost"},
    "exit_panel": {"units": "1", "long_name": "panel passed (0 = feed end), -1 none"},
}


def with_units(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` with the ``LABEL_ATTRS`` of a run dataset where its file lacks them (in place)."""
    for name, attrs in LABEL_ATTRS.items():
        if name in ds.variables and "units" not in ds[name].attrs:
            ds[name].attrs.update(attrs)
    return ds


def _progress(show: bool | None):
    """A bar in % of the way to the run's end (``_share``): the time so far, the time left,
    then the ``BAR_WORDS`` (``dem.core.progress.bar``; None: on a terminal or in a notebook)."""
    return progress_bar(100.0, show, bar_format="{l_bar}{bar}| [{elapsed}<{remaining}{postfix}]")


def _share(e, fraction: float, limit: int) -> float:
    """How far the run is toward its end, 0–1: the mass off the screen over ``fraction`` of
    the feed's mass (the end rule), or the steps done over ``limit`` steps (the time limit,
    the cap), whichever is further."""
    off = e.bmass[e.bstate == REMOVED].sum() / (fraction * e.bmass.sum())
    return float(min(1.0, max(off, e.steps / limit)))


def _bar_words(e, series, fraction: float, scene) -> str:
    """The bar's postfix: the ``BAR_WORDS`` now."""
    off = e.bmass[e.bstate == REMOVED].sum() / e.bmass.sum()
    return (f"mass off {off:.0%}/{fraction:.0%}, t {e.time:.2f}/{scene.duration:g} s, fed {series['fed'][-1]}, "
            f"on {series['on'][-1]}, under {series['n_under'][-1]}, over {series['n_over'][-1]}")


def _compile_note(e, bar) -> bool:
    """Whether the next ``advance`` compiles (or loads) the step; if so, say it on the bar,
    else (a compile) as one line on stderr with about how long it takes."""
    state = e.compile_state
    if state == "compiled":
        return False
    about = f"about {compile_estimate():.0f} s"
    if bar is not None:
        bar.set_postfix_str({"cached": "loading the compiled step",
                             "compile": f"compiling the step, {about} (once per machine)"}[state])
    elif state == "compile":
        print(f"compiling the step for this scene's effects, {about}, once per machine "
              f"(cached in {KERNEL_CACHE})", file=sys.stderr, flush=True)
    return True


@contextmanager
def _ticking(bar, every: float = 0.5):
    """Redraw ``bar`` every ``every`` s meanwhile, so that its clock runs while the step compiles."""
    if bar is None:
        yield
        return
    stop = threading.Event()

    def tick():
        while not stop.wait(every):
            bar.refresh()

    ticker = threading.Thread(target=tick, daemon=True)
    ticker.start()
    try:
        yield
    finally:
        stop.set()
        ticker.join()


def run_screen(scene, progress: bool | None = None, checkpoint=None,
               checkpoint_every: float = CHECKPOINT_SECONDS, threads: int | None = None) -> xr.Dataset:
    """Simulate a screen scene until 99 % of the fed mass has left it (or its time limit).

    progress: a bar toward the run's end (None: on a terminal or in a notebook); without it, a run that
    compiles the step says so on stderr in one line, with about how long it takes.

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
    bar = _progress(progress)
    fraction = _left_fraction(scene)
    elapsed = _clock(spent)
    saved = elapsed()[0]
    finished = False
    while e.steps < limit:
        e.max_overlap_ratio = 0.0
        loading = _compile_note(e, bar)          # this advance compiles (or loads) the step
        with _ticking(bar if loading else None):
            e.advance(min(every, limit - e.steps))
        _sample(e, series, scene.screen.n_panels)
        if len(series["time"]) % snap_every == 0 and len(snaps["time"]) < n_snap:
            snaps["time"].append(e.time)
            snaps["position"].append(np.where(e.active[:, None], e.bx, np.nan))
        if bar is not None:
            bar.set_postfix_str(_bar_words(e, series, fraction, scene), refresh=False)
            bar.update(100.0 * _share(e, fraction, limit) - bar.n)
        finished = _finished(e, fraction)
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


def _cut_sizes(scene) -> tuple:
    """The cut sizes (m) of Eq. 10 the run's η is computed at (the scene's setup's, else the paper's)."""
    return tuple(getattr(getattr(scene, "setup", None), "cut_sizes", CUT_SIZES))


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
    end = outcome_of(bodies["release_time"], bodies["exit_time"], end_time, finished)
    times = sieving_times(bodies["mass"], bodies["release_time"], bodies["landing_time"],
                          bodies["exit_time"], end_time, end)
    eff = {r: [efficiency_parts(scene.all_particles("diameter"), bodies["mass"], under, times[r], c)
               for c in _cut_sizes(scene)] for r in READINGS}
    vars_ = {
        "diameter": ("particle", scene.all_particles("diameter").astype(f32),
                     {"units": "m", "long_name": "virtual diameter (Eq. 9)"}),
        "shape": ("particle", shape, LABEL_ATTRS["shape"]),
        "mass": ("particle", bodies["mass"], {"units": "kg", "long_name": "particle mass"}),
        "release_time": ("particle", bodies["release_time"], {"units": "s", "long_name": "release time"}),
        "landing_time": ("particle", bodies["landing_time"], {"units": "s", "long_name": "time of the first contact with the deck "
                                                "(or of falling through it untouched); NaN: never reached it"}),
        "fate": ("particle", bodies["fate"].astype(np.int8), LABEL_ATTRS["fate"]),
        "exit_time": ("particle", bodies["exit_time"], {"units": "s", "long_name": "time of leaving the screen"}),
        "exit_panel": ("particle", bodies["exit_panel"].astype(np.int8), LABEL_ATTRS["exit_panel"]),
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
        "retained_share": ((), retained_share(bodies["mass"], bodies["exit_time"]), RETAINED_ATTRS),
        "efficiency": (("reading", "cut_size"), [[p["eta"] for p in eff[r]] for r in READINGS],
                       {"units": "% s-1", "long_name": "screening efficiency per unit time (Eq. 10)"}),
        **{k: ("cut_size", [p[k] for p in eff[READINGS[0]]], {"units": "kg", "long_name": name})
           for k, name in (("m_s1", "fine mass in the undersize"), ("m_s2", "fine mass fed"),
                           ("m_l1", "coarse mass in the undersize"), ("m_l2", "coarse mass fed"))},
    }
    ds = xr.Dataset(vars_, coords={
        "particle": ("particle", np.arange(n), LABEL_ATTRS["particle"]),
        "xyz": ("xyz", ["x", "y", "z"], LABEL_ATTRS["xyz"]),
        "panel": ("panel", np.arange(n_panels), LABEL_ATTRS["panel"]),
        "time": ("time", np.array(series["time"]), {"units": "s", "long_name": "simulated time"}),
        "snapshot": ("snapshot", np.array(snaps["time"]), {"units": "s", "long_name": "snapshot time"}),
        "cut_size": ("cut_size", np.array(_cut_sizes(scene)),
                     {"units": "m", "long_name": "target (cut) size, in m like every length here: "
                                                 "0.6 mm is .sel(cut_size=0.6e-3)"}),
        "reading": ("reading", list(READINGS), LABEL_ATTRS["reading"])},
        attrs={"scene": json.dumps(scene.to_dict()),
               "seed": int(scene.origin["kwargs"]["seed"]) if scene.origin else -1, **attrs, "outcome": end})
    return with_deck(ds)


def with_deck(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` (in place) with the deck it ran on as attrs, from its scene (the ``scene`` attr),
    so that a reader of the file sees them without the scene's JSON: deck_slopes_deg (° of each
    panel, from the feed end), deck_panel_lengths_m (each panel's horizontal length),
    deck_aperture_m, deck_wire_diameter_m, deck_width_m (of the screen or its periodic slice)
    and vibration_angle_from_horizontal_deg (a vibrating deck's). Set on writing and again on reading (a file written
    before they were has them too; netCDF reads a one-value attr back as a number). The cut
    sizes are the ``cut_size`` coordinate."""
    deck = json.loads(ds.attrs["scene"])["screen"]
    screen = Screen(**{k: v for k, v in deck.items() if k not in ("type", "motion")})
    ds.attrs.update(deck_slopes_deg=np.array(screen.slopes_deg), deck_panel_lengths_m=np.array(screen.panel_lengths),
                    deck_aperture_m=screen.aperture, deck_wire_diameter_m=screen.wire_diameter,
                    deck_width_m=screen.width)
    if deck["motion"] is not None:
        ex, _, ez = deck["motion"]["direction"]
        ds.attrs["vibration_angle_from_horizontal_deg"] = float(np.degrees(np.arctan2(ez, ex)))
    return ds
