"""What the time step costs on the verification scenes: errors against Hertz theory per dt.

Three scenes of the paper's sand (Table 1), each run with dt = fraction × T_R:
- a head-on pair impact with the paper's e = 0.1, at every phase of the first contact step:
  the rebound / approach speed ratio against e;
- the same impact undamped (e = 1), sampled every step: contact duration and peak overlap
  against the Hertz solution;
- an elastic frictionless gas in a periodic box: the drift of KE + Hertz elastic energy,
  and the compute time of its run (0.05 s of 100 spheres), the cost of the step.
The sweep is cached like a run (``data/runs/verification/<key>.nc``, the key hashing its
settings and MODEL_VERSION). The step guard of ``Scene`` is widened (``impact_step_fraction``
1) so that steps coarser than a production run would accept can be measured. SI units; errors are relative.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from dem.study.campaign import RUNS
from dem.errors import InstabilityError
from dem.model.geometry import Box
from dem.core.io import read_run, write_run
from dem.model.materials import (Interaction, Material, effective_youngs, hertz_contact_time,
                        hertz_peak_overlap, rayleigh_time)
from dem.model.particles import Particles
from dem.core.provenance import digest, run_attrs
from dem.core.trajectory import run
from dem.core.scene import Scene
from dem.banana.presets import PARTICLE, PARTICLE_PARTICLE
from dem.version import MODEL_VERSION

SAND = Material("sand", **PARTICLE)
DIAMETER = 0.5e-3          # m, the fine population's mean
SPEED = 0.5                # m/s, relative approach speed (a fast impact on the vibrating screen)
FRACTIONS = (0.05, 0.1, 0.2, 0.4, 0.8)
PHASES = 8


def rayleigh() -> float:
    """T_R (s) of the verification sphere."""
    return rayleigh_time(0.5 * DIAMETER, SAND)


def _mass() -> float:
    return SAND.density * math.pi / 6.0 * DIAMETER ** 3


def _pair(e, gap, dt, duration, output_interval=None) -> Scene:
    r = 0.5 * DIAMETER
    return Scene(materials=[SAND], interactions={("sand", "sand"): Interaction(e)},
                 particles=Particles("sand", [DIAMETER, DIAMETER], [[-r - gap / 2, 0, 0], [r + gap / 2, 0, 0]],
                                     [[SPEED / 2, 0, 0], [-SPEED / 2, 0, 0]]),
                 gravity=(0.0, 0.0, 0.0), dt=dt, duration=duration, output_interval=output_interval,
                 impact_speed=SPEED, impact_step_fraction=1.0)


def _contact_time() -> float:
    return hertz_contact_time(0.5 * _mass(), 0.25 * DIAMETER, effective_youngs(SAND, SAND), SPEED)


def restitution(fraction: float, e: float = PARTICLE_PARTICLE["restitution"]) -> dict:
    """Rebound / approach speed ratio against e over PHASES phases of the first contact step:
    the relative error of its mean and the largest of a single phase."""
    dt = fraction * rayleigh()
    ratios = []
    for k in range(PHASES):
        ds = run(_pair(e, 1e-7 + k / PHASES * SPEED * dt, dt, 2.0 * _contact_time() + 4 * dt))
        v = ds.velocity.values[-1]
        ratios.append((v[1, 0] - v[0, 0]) / SPEED)
    err = np.array(ratios) / e - 1.0
    return {"restitution_error": float(abs(err.mean())), "restitution_worst": float(np.abs(err).max())}


def hertz_impact(fraction: float) -> dict:
    """Undamped impact sampled every step: relative errors of the contact duration (zero
    crossings of the overlap interpolated linearly) and of the largest sampled overlap."""
    dt = fraction * rayleigh()
    t_c = _contact_time()
    ds = run(_pair(1.0, 1e-7, dt, t_c + 6 * dt, output_interval=dt))
    x, t = ds.position.values, ds.time.values
    delta = DIAMETER - np.linalg.norm(x[:, 1] - x[:, 0], axis=1)
    on = np.flatnonzero(delta > 0)
    i0, i1 = on[0], on[-1]
    ta = t[i0 - 1] + (t[i0] - t[i0 - 1]) * -delta[i0 - 1] / (delta[i0] - delta[i0 - 1])
    tb = t[i1] + (t[i1 + 1] - t[i1]) * delta[i1] / (delta[i1] - delta[i1 + 1])
    d_max = hertz_peak_overlap(0.5 * _mass(), 0.25 * DIAMETER, effective_youngs(SAND, SAND), SPEED)
    return {"duration_error": float(abs((tb - ta) / t_c - 1.0)),
            "overlap_error": float(abs(delta.max() / d_max - 1.0)),
            "steps_per_contact": t_c / dt}


def gas_positions(n: int, size: float, gap: float, rng) -> np.ndarray:
    """(n, 3) m: random centres in a cube of side ``size`` (m), periodic on every axis, at
    least ``gap`` (m) apart (random sequential addition)."""
    pts = []
    while len(pts) < n:
        p = rng.uniform(0, size, 3)
        d = np.array(pts) - p if pts else np.zeros((0, 3))
        d -= size * np.round(d / size)
        if np.all(np.linalg.norm(d, axis=1) > gap):
            pts.append(p)
    return np.array(pts)


def _gas(dt, n=100, size=3.3e-3, duration=0.05, seed=7) -> Scene:
    rng = np.random.default_rng(seed)
    pts = gas_positions(n, size, 1.05 * DIAMETER, rng)
    vel = rng.normal(0.0, 0.1 / math.sqrt(3), (n, 3))
    return Scene(materials=[SAND], interactions={("sand", "sand"): Interaction(1.0)},
                 particles=Particles("sand", np.full(n, DIAMETER), pts, vel - vel.mean(axis=0)),
                 domain=Box((0, 0, 0), (size,) * 3, (True, True, True)), gravity=(0.0, 0.0, 0.0),
                 dt=dt, duration=duration, output_interval=2e-4, impact_speed=SPEED,
                 impact_step_fraction=1.0)


def energy_drift(fraction: float) -> dict:
    """Largest relative drift of KE + Σ 8/15 E* √R* δ^(5/2) in the elastic gas, and the CPU
    time (s) of its run (what the step costs, whatever else runs; ``sweep`` compiles first)."""
    sc = _gas(fraction * rayleigh())
    cpu = time.process_time()
    ds = run(sc)
    cpu = time.process_time() - cpu
    x = ds.position.values
    size = sc.domain.upper[0]
    i, j = np.triu_indices(x.shape[1], 1)
    sep = x[:, i] - x[:, j]
    sep -= size * np.round(sep / size)
    delta = np.clip(DIAMETER - np.linalg.norm(sep, axis=2), 0.0, None)
    elastic = 8.0 / 15.0 * effective_youngs(SAND, SAND) * math.sqrt(0.25 * DIAMETER) * delta ** 2.5
    energy = ds.kinetic_energy.values + elastic.sum(axis=1)
    return {"energy_drift": float(np.abs(energy / energy[0] - 1.0).max()),
            "compute_seconds": cpu}


def measure(fraction: float) -> dict:
    """Every error at one step fraction; an unstable scene gives NaN and its message."""
    row = {"dt_fraction": fraction, "note": ""}
    for part in (restitution, hertz_impact, energy_drift):
        try:
            row.update(part(fraction))
        except InstabilityError as err:
            row["note"] += f"{part.__name__}: {err}; "
    return row


def sweep(fractions=FRACTIONS) -> pd.DataFrame:
    """measure() for each fraction, one row each, indexed by dt / T_R."""
    measure(fractions[0])            # compile every step variant before timing (compile_seconds 0)
    return pd.DataFrame([measure(f) for f in fractions]).set_index("dt_fraction")


def sweep_path(fractions=FRACTIONS, root=RUNS) -> Path:
    """Cache file of the sweep: a sha256 over its settings and MODEL_VERSION (16 hex)."""
    key = digest({"fractions": list(fractions), "material": asdict(SAND), "diameter": DIAMETER,
                  "speed": SPEED, "phases": PHASES, "restitution": PARTICLE_PARTICLE["restitution"],
                  "model_version": MODEL_VERSION})[:16]
    return Path(root) / "verification" / f"{key}.nc"


def cached_sweep(fractions=FRACTIONS, root=RUNS) -> pd.DataFrame:
    """``sweep(fractions)``, computed once and then read from its cache file."""
    path = sweep_path(fractions, root)
    if not path.exists():
        ds = xr.Dataset.from_dataframe(sweep(fractions))
        ds.attrs.update(run_attrs())
        write_run(ds, path)
    return read_run(path).to_dataframe()
