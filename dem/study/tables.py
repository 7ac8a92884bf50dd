"""Tables from run datasets: η against the swept factor, Table 4 from runs, sieve analysis."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dem.banana.sieving import CUT_SIZES, OVERSIZE, READINGS, UNDERSIZE, check_reading, outcome, retained_share, sieving_time

FACTOR_COLUMNS = {"frequency": "frequency_hz", "amplitude": "amplitude_mm", "angle": "angle_deg"}
FACTOR_LABELS = {"frequency": "frequency (Hz)", "amplitude": "amplitude (mm)",
                 "angle": "vibration direction angle (° from the 14° deck)"}
#: file names of the paper's figures, by notebook and factor
FIGURE_NAMES = {
    ("single_factor", "frequency"): "fig04_frequency", ("single_factor", "amplitude"): "fig05_amplitude",
    ("single_factor", "angle"): "fig06_angle", ("validation", "frequency"): "fig09_validation_frequency",
    ("validation", "amplitude"): "fig10_validation_amplitude", ("validation", "angle"): "fig11_validation_angle",
}
#: the sieve apertures (m) of the sieve analysis (Figure 8), around the two cut sizes
SIEVES = np.array([0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3]) * 1e-3


def eta_column(cut_size: float) -> str:
    """The column of η (%/s) at ``cut_size`` (m) in ``efficiencies``, e.g. "eta_0.7mm"."""
    return f"eta_{cut_size * 1e3:.1f}mm"


def efficiencies(runs, datasets, reading: str = READINGS[0]) -> pd.DataFrame:
    """One row per run: its vibration setting (Hz, mm, °), seed, η (%/s) at both cut sizes and
    Eq. 10's t (s) under ``reading`` (see ``dem.screening.sieving_times``), how it ended
    (``outcome``: finished, pegged or unfinished), whether it has an η (``finished``: it did
    not end unfinished; an unfinished run has NaN η and ``sieving_time`` warns, naming it),
    how many particles were on the screen at its end and the share of the fed mass they hold
    (``retained_pct``: the pegged mass of a pegged run)."""
    check_reading(reading)
    rows = []
    for r, ds in zip(runs, datasets):
        eta = ds["efficiency"].sel(reading=reading)
        rows.append({"frequency_hz": r.frequency_hz, "amplitude_mm": r.amplitude_mm,
                     "angle_deg": r.angle_deg, "seed": r.seed,
                     **{eta_column(c): float(eta.sel(cut_size=c)) for c in CUT_SIZES},
                     "sieving_time_s": sieving_time(ds, reading),
                     "outcome": outcome(ds), "finished": outcome(ds) != "unfinished",
                     "on_screen_at_end": int(ds["on_screen"][-1]),
                     "retained_pct": retained_share(ds["mass"].values, ds["exit_time"].values)})
    return pd.DataFrame(rows)


def sweep_table(eff: pd.DataFrame, factor: str) -> pd.DataFrame:
    """η (%/s) per level of ``factor`` from an ``efficiencies`` frame: mean and standard
    deviation over seeds (NaN with one seed) at both cut sizes, the number of seeds, how many
    of them did not finish (their η is NaN and left out of the mean), how many ended pegged
    and the largest retained (pegged) share of the fed mass of a seed (%)."""
    col = FACTOR_COLUMNS[factor]
    eta_cols = [eta_column(c) for c in CUT_SIZES]
    g = eff.groupby(col)[eta_cols]
    by = eff.groupby(col)
    counts = pd.DataFrame({"unfinished": (~eff["finished"]).groupby(eff[col]).sum(),
                           "pegged": (eff["outcome"] == "pegged").groupby(eff[col]).sum(),
                           "retained_pct_max": by["retained_pct"].max()})
    return g.mean().join(g.std(ddof=1).add_suffix("_sd")).join(g.size().rename("seeds")).join(counts)


def level_samples(eff: pd.DataFrame, factor: str, cut_size: float) -> dict:
    """η (%/s) at ``cut_size`` (m) of every seed, per level of ``factor`` (level → array),
    from an ``efficiencies`` frame; runs without η (unfinished) are left out."""
    col = eta_column(cut_size)
    finite = eff[np.isfinite(eff[col])]
    return {float(x): g[col].to_numpy() for x, g in finite.groupby(FACTOR_COLUMNS[factor])}


def figure_data(eff: pd.DataFrame, factor: str, curves=None, points: int = 200) -> pd.DataFrame:
    """A sweep figure's data in long form, to re-plot it without the notebook: one row per
    point, with columns series ("seed k": one run; "mean": over the seeds with an η, with
    ``sd``, ``seeds``, ``with_eta`` (the seeds with an η) and ``pegged`` (how many of them
    ended pegged); "fit": the fitted curve), cut_size_mm, the factor's column (Hz, mm or °)
    and eta (%/s). ``curves``: cut size (m) → fitted y(x), drawn at ``points`` x over the sweep."""
    col = FACTOR_COLUMNS[factor]
    table = sweep_table(eff, factor)
    parts = []
    for c in CUT_SIZES:
        e = eta_column(c)
        parts.append(pd.DataFrame({"series": [f"seed {s}" for s in eff.seed], "cut_size_mm": round(c * 1e3, 3),
                                   col: eff[col].to_numpy(), "eta": eff[e].to_numpy()}))
        parts.append(pd.DataFrame({"series": "mean", "cut_size_mm": round(c * 1e3, 3), col: table.index.values,
                                   "eta": table[e].to_numpy(), "sd": table[f"{e}_sd"].to_numpy(),
                                   "seeds": table["seeds"].to_numpy(),
                                   "with_eta": (table["seeds"] - table["unfinished"]).to_numpy(),
                                   "pegged": table["pegged"].to_numpy()}))
        if curves is not None:
            xs = np.linspace(table.index.min(), table.index.max(), points)
            parts.append(pd.DataFrame({"series": "fit", "cut_size_mm": round(c * 1e3, 3), col: xs,
                                       "eta": curves[c](xs)}))
    return pd.concat(parts, ignore_index=True)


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
