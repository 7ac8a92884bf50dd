"""The run loop of a generic scene and its dataset (positions, velocities over time)."""
from __future__ import annotations

import json
import math
import time

import numpy as np
import xarray as xr

from dem.core.engine import Engine
from dem.core.kernels.records import REBUILDS
from dem.core.provenance import run_attrs
from dem.core.scene import Scene


def run(scene: Scene, threads: int | None = None) -> xr.Dataset:
    """Simulate ``scene`` (one without a screen deck: ``dem.run`` gives a screen scene its
    screen dataset) and return its trajectories as an xarray.Dataset.

    Variables: position (m), velocity (m/s), angular_velocity (rad/s) over (time, particle,
    xyz), NaN where a particle is not in the run; kinetic_energy (J) and active count over
    time. attrs: the scene as JSON, dt, steps, wall time, throughput, software. ``threads``: of
    the step (``dem.core.engine.Engine``; None: every core numba may use): the same results for
    any count."""
    if scene.screen is not None:
        raise ValueError("Scene.screen: the trajectory run loop takes scenes without a screen deck; "
                         "dem.run(scene) runs a screen scene")
    engine = Engine(scene, threads=threads)
    total = max(1, int(math.ceil(scene.duration / scene.dt - 1e-9)))
    every = total if scene.output_interval is None else max(1, int(round(scene.output_interval / scene.dt)))
    marks = list(range(0, total, every)) + [total]
    rec = {k: [] for k in ("time", "position", "velocity", "angular_velocity", "kinetic_energy", "active")}

    def record():
        a = engine.active[:, None]
        rec["time"].append(engine.time)
        rec["position"].append(np.where(a, engine.bx, np.nan))
        rec["velocity"].append(np.where(a, engine.bv, np.nan))
        rec["angular_velocity"].append(np.where(a, engine.bw, np.nan))
        rec["kinetic_energy"].append(engine.kinetic_energy())
        rec["active"].append(int(a.sum()))

    wall = time.perf_counter()
    record()
    for start, stop in zip(marks[:-1], marks[1:]):
        engine.advance(stop - start)
        record()
    wall = time.perf_counter() - wall
    run_seconds = wall - engine.compile_seconds
    vec = ("time", "particle", "xyz")
    ds = xr.Dataset(
        {
            "position": (vec, np.array(rec["position"]), {"units": "m", "long_name": "centre of mass position"}),
            "velocity": (vec, np.array(rec["velocity"]), {"units": "m s-1", "long_name": "velocity"}),
            "angular_velocity": (vec, np.array(rec["angular_velocity"]),
                                 {"units": "rad s-1", "long_name": "angular velocity"}),
            "kinetic_energy": ("time", np.array(rec["kinetic_energy"]),
                               {"units": "J", "long_name": "kinetic energy, translational and rotational"}),
            "active": ("time", np.array(rec["active"]), {"units": "1", "long_name": "particles in the run"}),
            "diameter": ("particle", scene.all_particles("diameter"),
                         {"units": "m", "long_name": "diameter (virtual diameter of a clump, Eq. 9)"}),
            "mass": ("particle", engine.bmass, {"units": "kg", "long_name": "particle mass"}),
            "exit_time": ("particle", engine.bexit_t, {"units": "s", "long_name": "time of leaving the domain"}),
        },
        coords={"time": ("time", np.array(rec["time"]), {"units": "s", "long_name": "simulated time"}),
                "particle": np.arange(scene.n_particles), "xyz": ["x", "y", "z"]},
        attrs={
            "scene": json.dumps(scene.to_dict()),
            "dt": engine.dt, "steps": engine.steps,
            "wall_seconds": wall, "compile_seconds": engine.compile_seconds,
            "sphere_steps_per_second": engine.sphere_steps / run_seconds if run_seconds > 0 else math.nan,
            "neighbour_rebuilds": int(engine.counters[REBUILDS]),
            "max_overlap_ratio": engine.max_overlap_ratio,
            "effects": json.dumps(vars(scene.effects)),
            **run_attrs(),
        },
    )
    return ds
