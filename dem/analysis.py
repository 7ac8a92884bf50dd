"""Tables from run datasets: η against the swept factor, Table 4 from runs, sieve analysis."""
from __future__ import annotations

import numpy as np
import pandas as pd

from .screening import CUT_SIZES, OVERSIZE, UNDERSIZE

FACTOR_COLUMNS = {"frequency": "frequency_hz", "amplitude": "amplitude_mm", "angle": "angle_deg"}
FACTOR_LABELS = {"frequency": "frequency (Hz)", "amplitude": "amplitude (mm)",
                 "angle": "vibration direction angle (°)"}
#: file names of the paper's figures, by notebook and factor
FIGURE_NAMES = {
    ("single_factor", "frequency"): "fig04_frequency", ("single_factor", "amplitude"): "fig05_amplitude",
    ("single_factor", "angle"): "fig06_angle", ("validation", "frequency"): "fig09_validation_frequency",
    ("validation", "amplitude"): "fig10_validation_amplitude", ("validation", "angle"): "fig11_validation_angle",
}
#: the sieve apertures (m) of the sieve analysis (Figure 8), around the two cut sizes
SIEVES = np.array([0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3]) * 1e-3


def efficiencies(runs, datasets) -> pd.DataFrame:
    """One row per run: its vibration setting, seed and η (%/s) at both cut sizes."""
    rows = []
    for r, ds in zip(runs, datasets):
        eta = ds["efficiency"].values
        rows.append({"frequency_hz": r.frequency_hz, "amplitude_mm": r.amplitude_mm,
                     "angle_deg": r.angle_deg, "seed": r.seed,
                     **{f"eta_{c * 1e3:.1f}mm": float(v) for c, v in zip(CUT_SIZES, eta)},
                     "sieving_time_s": float(ds.attrs["sieving_time"]),
                     "finished": bool(ds.attrs["finished"])})
    return pd.DataFrame(rows)


def sweep_table(runs, datasets, factor: str) -> pd.DataFrame:
    """η (%/s) per level of ``factor``: mean and standard deviation over seeds, both cut sizes."""
    col = FACTOR_COLUMNS[factor]
    eta_cols = [f"eta_{c * 1e3:.1f}mm" for c in CUT_SIZES]
    g = efficiencies(runs, datasets).groupby(col)[eta_cols]
    table = g.mean().join(g.std(ddof=1).fillna(0.0), rsuffix="_sd").join(g.size().rename("seeds"))
    return table


def sieve_analysis(ds, sieves=SIEVES) -> pd.DataFrame:
    """Cumulative mass passing (%) each sieve aperture (mm) for the feed, the undersize and the
    oversize of one run, classing particles by virtual diameter."""
    d, m, fate = ds["diameter"].values, ds["mass"].values, ds["fate"].values
    out = {}
    for name, sel in (("feed", np.ones(d.size, bool)), ("undersize", fate == UNDERSIZE),
                      ("oversize", fate == OVERSIZE)):
        total = m[sel].sum()
        out[name] = [100.0 * m[sel & (d < s)].sum() / total if total > 0 else np.nan for s in sieves]
    return pd.DataFrame(out, index=pd.Index(np.round(sieves * 1e3, 3), name="aperture_mm"))
