"""The run loop and dataset of a screen scene: products over time, per-particle fates, Eq. 10."""
from __future__ import annotations

import json
import sys
import time

import numpy as np
import xarray as xr

from .engine import ACTIVE, REMOVED, Engine
from .provenance import run_attrs
from .screening import CUT_SIZES, LOST, OVERSIZE, UNDERSIZE, efficiency_parts

LEFT_FRACTION = 0.99   # the run ends when this share of the fed mass has left the screen


def _progress(total_s: float, show: bool | None):
    """A tqdm bar over simulated time on a terminal (None: only when stderr is a terminal)."""
    if show is None:
        show = sys.stderr.isatty()
    if not show:
        return None
    from tqdm import tqdm
    return tqdm(total=round(total_s, 3), unit="s sim", bar_format="{l_bar}{bar}| {n:.2f}/{total} s [{elapsed}] {postfix}")


def run_screen(scene, progress: bool | None = None) -> xr.Dataset:
    """Simulate a screen scene until 99 % of the fed mass has left it (or its time limit)."""
    e = Engine(scene)
    every = max(1, int(round(scene.output_interval / scene.dt)))
    limit = int(np.ceil(scene.duration / scene.dt))
    n_panels = scene.screen.n_panels
    mass = e.bmass
    total_mass = mass.sum()
    first_release = float(e.brelease.min())
    n_snap = getattr(getattr(scene, "setup", None), "snapshots", 6)
    feed_end = float(e.brelease.max())
    snap_every = max(1, int(np.ceil(feed_end / max(n_snap - 1, 1) / scene.output_interval)))
    series = {k: [] for k in ("time", "under", "over", "on", "fed", "ke", "ratio", "n_under", "n_over",
                              "on_mass", "fed_mass", "lost")}
    snaps = {"time": [], "position": []}
    bar = _progress(scene.duration, progress)
    wall = time.perf_counter()
    finished = False
    while e.steps < limit:
        e.max_overlap_ratio = 0.0
        e.advance(min(every, limit - e.steps))
        under = np.array([mass[(e.bfate == UNDERSIZE) & (e.bpanel == k)].sum() for k in range(n_panels)])
        over = mass[e.bfate == OVERSIZE].sum()
        released = e.bstate != 0
        series["time"].append(e.time)
        series["under"].append(under)
        series["over"].append(over)
        on = e.bstate == ACTIVE
        series["on"].append(int(on.sum()))
        series["fed"].append(int(released.sum()))
        series["n_under"].append(int((e.bfate == UNDERSIZE).sum()))
        series["n_over"].append(int((e.bfate == OVERSIZE).sum()))
        series["lost"].append(int((e.bfate == LOST).sum()))
        series["on_mass"].append(mass[on].sum())
        series["fed_mass"].append(mass[released].sum())
        series["ke"].append(e.kinetic_energy())
        series["ratio"].append(e.max_overlap_ratio)
        if len(series["time"]) % snap_every == 0 and len(snaps["time"]) < n_snap:
            snaps["time"].append(e.time)
            snaps["position"].append(np.where(e.active[:, None], e.bx, np.nan))
        if bar is not None:
            bar.update(e.time - bar.n)
            bar.set_postfix_str(f"fed {series['fed'][-1]}, on {series['on'][-1]}, passed {int((e.bfate == UNDERSIZE).sum())}")
        left = mass[e.bstate == REMOVED].sum()
        if released.all() and left >= LEFT_FRACTION * total_mass:
            finished = True
            break
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - wall
    return _dataset(scene, e, series, snaps, n_panels, e.time - first_release, wall, finished)


def _dataset(scene, e, series, snaps, n_panels, sieving, wall, finished):
    n = e.bmass.size
    shape = scene.all_particles("shape").astype(str)
    f32 = np.float32
    under = e.bfate == UNDERSIZE
    eff = [efficiency_parts(scene.all_particles("diameter"), e.bmass, under, sieving, c) for c in CUT_SIZES]
    vars_ = {
        "diameter": ("particle", scene.all_particles("diameter").astype(f32),
                     {"units": "m", "long_name": "virtual diameter (Eq. 9)"}),
        "shape": ("particle", shape, {"long_name": "clump shape"}),
        "mass": ("particle", e.bmass, {"units": "kg", "long_name": "particle mass"}),
        "release_time": ("particle", e.brelease.astype(f32), {"units": "s", "long_name": "release time"}),
        "fate": ("particle", e.bfate.astype(np.int8),
                 {"long_name": "fate", "flag_values": "0 1 2 3",
                  "flag_meanings": "on_screen undersize oversize lost"}),
        "exit_time": ("particle", e.bexit_t.astype(f32), {"units": "s", "long_name": "time of leaving the screen"}),
        "exit_panel": ("particle", e.bpanel.astype(np.int8), {"long_name": "panel passed (0 = feed end), -1 none"}),
        "exit_position": (("particle", "xyz"), e.bexit_x.astype(f32), {"units": "m", "long_name": "centre when leaving"}),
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
        "efficiency": ("cut_size", [p["eta"] for p in eff], {"units": "% s-1", "long_name": "screening efficiency per unit time (Eq. 10)"}),
        "m_s1": ("cut_size", [p["m_s1"] for p in eff], {"units": "kg", "long_name": "fine mass in the undersize"}),
        "m_s2": ("cut_size", [p["m_s2"] for p in eff], {"units": "kg", "long_name": "fine mass fed"}),
        "m_l1": ("cut_size", [p["m_l1"] for p in eff], {"units": "kg", "long_name": "coarse mass in the undersize"}),
        "m_l2": ("cut_size", [p["m_l2"] for p in eff], {"units": "kg", "long_name": "coarse mass fed"}),
    }
    ds = xr.Dataset(vars_, coords={
        "particle": np.arange(n), "xyz": ["x", "y", "z"], "panel": np.arange(n_panels),
        "time": ("time", np.array(series["time"]), {"units": "s", "long_name": "simulated time"}),
        "snapshot": ("snapshot", np.array(snaps["time"]), {"units": "s", "long_name": "snapshot time"}),
        "cut_size": ("cut_size", np.array(CUT_SIZES), {"units": "m", "long_name": "target (cut) size"})},
        attrs={
            "scene": json.dumps(scene.to_dict()),
            "seed": int(scene.origin["kwargs"]["seed"]) if scene.origin else -1,
            "dt": scene.dt, "steps": e.steps, "wall_seconds": wall, "compile_seconds": e.compile_seconds,
            "sphere_steps_per_second": float(e.sphere_steps / max(wall - e.compile_seconds, 1e-9)),
            "sieving_time": sieving, "finished": int(finished), "time_limit": scene.duration,
            "end_rule": f"{LEFT_FRACTION:.0%} of the fed mass has left the screen",
            **run_attrs()})
    return ds
