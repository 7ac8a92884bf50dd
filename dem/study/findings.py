"""The study's findings under each reading of Eq. 10's t, with the noise of the replicate seeds:
the peaks of the fitted sweeps (Eqs. 11-13) with bootstrap intervals, the orthogonal optimum
and factor order with the share of bootstrap resamples that agree, the scale of η against the
paper's, and the headline table of the paper's claims against this project's.

Every function takes ``efficiencies`` frames (``dem.study.tables.efficiencies``: one row per run
and seed) and returns a DataFrame, so that the notebooks stay thin and the README's table is
the one the notebook prints.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from dem.banana.sieving import CUT_SIZES, READINGS
from dem.study import fits, orthogonal, paper
from dem.study.tables import FACTOR_COLUMNS, eta_column, level_samples

#: bootstrap resamples of the seeds, and the numpy generator seed that draws them
RESAMPLES = 100
BOOTSTRAP_SEED = 0
#: the unit of each swept factor, and the factor of the L16 design it is
UNITS = {"frequency": "Hz", "amplitude": "mm", "angle": "°"}
DESIGN_FACTOR = {"frequency": "A", "amplitude": "B", "angle": "C"}
#: the cut size (m) whose η enters the orthogonal design in the headline (the paper does not say)
ORTHOGONAL_CUT_SIZE = 0.7e-3


def fit_means(factor: str, samples: dict) -> fits.FitResult:
    """The Eq. 11-13 curve for ``factor`` fitted to the seed means of ``samples`` (level → η
    of each seed, %/s; see ``dem.study.tables.level_samples``)."""
    x = np.array(sorted(samples))
    return fits.fit(factor, x, np.array([np.mean(samples[v]) for v in x]))


def fitted(eff: pd.DataFrame, factor: str) -> dict:
    """``fit_means`` of a sweep (an ``efficiencies`` frame) at each cut size: cut size (m) →
    ``fits.FitResult``."""
    return {c: fit_means(factor, level_samples(eff, factor, c)) for c in CUT_SIZES}


def curve_peak(factor: str, samples: dict) -> fits.Peak:
    """Maximum over the swept range of ``fit_means`` of ``samples``."""
    return fits.peak(fit_means(factor, samples).curve, min(samples), max(samples))


def bootstrap_peaks(factor: str, samples: dict, resamples: int = RESAMPLES,
                    seed: int = BOOTSTRAP_SEED) -> pd.DataFrame:
    """``curve_peak`` of ``resamples`` bootstrap resamples of the seeds, drawn with replacement
    at each level separately (numpy generator ``seed``): one row per resample, columns x
    (unit of the factor), y (%/s) and interior (False: the curve is highest at an end).

    Resampling each level on its own treats the seeds of different levels as independent;
    a seed shared by all levels (the same feed) shifts the whole curve, which moves no peak,
    so the interval is if anything wide."""
    if resamples < 1:
        raise ValueError(f"resamples = {resamples!r}: allowed: 1 or more")
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(resamples):
        drawn = {x: rng.choice(v, size=v.size, replace=True) for x, v in samples.items()}
        p = curve_peak(factor, drawn)
        rows.append({"x": p.x, "y": p.y, "interior": p.interior})
    return pd.DataFrame(rows)


def peak_row(factor: str, eff: pd.DataFrame, cut_size: float, resamples: int = RESAMPLES,
             seed: int = BOOTSTRAP_SEED) -> dict:
    """One row of the peak table for the sweep of ``factor`` (an ``efficiencies`` frame) at
    ``cut_size`` (m): the peak of the fit to the seed means (x in the factor's unit, y %/s),
    the 2.5-97.5 % bootstrap interval of x (NaN where no level has two finished seeds; a level
    left with one, its other runs unfinished, keeps that one in every resample), the fewest
    seeds of a level, the number of levels fitted, the share of resamples with an interior
    peak (%), the best swept level, the swept range, the paper's optimum and whether it lies
    inside the interval."""
    samples = level_samples(eff, factor, cut_size)
    p = curve_peak(factor, samples)
    seeds = min(v.size for v in samples.values())
    boot = bootstrap_peaks(factor, samples, resamples, seed) if max(v.size for v in samples.values()) > 1 else None
    means = {x: np.mean(v) for x, v in samples.items()}
    published = float(paper.optima()["single_factor"][FACTOR_COLUMNS[factor]])
    lo, hi = (np.nan, np.nan) if boot is None else (float(np.percentile(boot.x, 2.5)), float(np.percentile(boot.x, 97.5)))
    return {"factor": factor, "cut_size_mm": round(cut_size * 1e3, 3), "unit": UNITS[factor],
            "seeds": seeds, "levels": len(samples), "peak": p.x, "peak_eta": p.y, "interior": p.interior,
            "lo": lo, "hi": hi,
            "interior_share_pct": np.nan if boot is None else 100.0 * float(boot.interior.mean()),
            "best_level": max(means, key=means.get), "swept_from": min(samples), "swept_to": max(samples),
            "paper": published, "paper_inside": bool(lo <= published <= hi)}


def peak_table(sweeps: dict, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED) -> pd.DataFrame:
    """``peak_row`` for every (reading, factor) → ``efficiencies`` frame of ``sweeps`` and both
    cut sizes, indexed by reading, factor and cut size (mm)."""
    rows = [{"reading": reading, **peak_row(factor, eff, c, resamples, seed)}
            for (reading, factor), eff in sweeps.items() for c in CUT_SIZES]
    return pd.DataFrame(rows).set_index(["reading", "factor", "cut_size_mm"])


def orthogonal_summary(eff: pd.DataFrame, cut_size: float, resamples: int = RESAMPLES * 10,
                       seed: int = BOOTSTRAP_SEED) -> dict:
    """The orthogonal design's result at ``cut_size`` (m) from its runs (an ``efficiencies``
    frame): optimum levels, its setting (Hz, mm, °), factor order, η's range over the 16 seed
    means (%/s) and, with several seeds, the share (%) of ``orthogonal.bootstrap_optimum``
    resamples that give the same optimum and the same order."""
    reps = orthogonal.replicate_matrix(eff, eta_column(cut_size))
    y = reps.mean(axis=1)
    table = orthogonal.range_analysis(orthogonal.L16, y)
    best = orthogonal.settings([[orthogonal.optimal_levels(table)[f] for f in orthogonal.FACTORS]]).iloc[0]
    out = {"cut_size_mm": round(cut_size * 1e3, 3), "seeds": reps.shape[1],
           "optimum": orthogonal.optimum(table), "order": orthogonal.order_of_importance(table),
           "setting": "{:g} Hz, {:g} mm, {:g}°".format(*best[list(orthogonal.PARAMETERS)]),
           "eta_min": float(y.min()), "eta_max": float(y.max()),
           "optimum_share_pct": np.nan, "order_share_pct": np.nan}
    if reps.shape[1] > 1:
        boot = orthogonal.bootstrap_optimum(orthogonal.L16, reps, resamples, seed)
        out["optimum_share_pct"] = 100.0 * float((boot.optimum == out["optimum"]).mean())
        out["order_share_pct"] = 100.0 * float((boot.order == out["order"]).mean())
    return out


def orthogonal_table(designs: dict, resamples: int = RESAMPLES * 10, seed: int = BOOTSTRAP_SEED) -> pd.DataFrame:
    """``orthogonal_summary`` for every reading → ``efficiencies`` frame of the L16 runs in
    ``designs`` and both cut sizes, indexed by reading and cut size (mm)."""
    rows = [{"reading": reading, **orthogonal_summary(eff, c, resamples, seed)}
            for reading, eff in designs.items() for c in CUT_SIZES]
    return pd.DataFrame(rows).set_index(["reading", "cut_size_mm"])


def anovas(eff: pd.DataFrame, cut_size: float = ORTHOGONAL_CUT_SIZE, alpha: float = 0.05) -> dict:
    """Table 5 of the L16 runs (an ``efficiencies`` frame) at ``cut_size`` (m) both ways:
    "blank columns" (the paper's: seed means, blank columns as error) and, with several
    seeds, "pure error" (``orthogonal.anova_pure_error``)."""
    reps = orthogonal.replicate_matrix(eff, eta_column(cut_size))
    out = {"blank columns": orthogonal.anova(orthogonal.L16, reps.mean(axis=1), alpha)}
    if reps.shape[1] > 1:
        out["pure error"] = orthogonal.anova_pure_error(orthogonal.L16, reps, alpha)
    return out


def design_table(replicates: np.ndarray, cut_size: float = ORTHOGONAL_CUT_SIZE) -> pd.DataFrame:
    """Table 4 of this project beside the paper's: per run of the L16 design (index run) its
    levels of A, B, C and the blank columns, the mean and sd (blank with one seed) over the
    seeds of the DEM's η (%/s) at ``cut_size`` (m), named by it (e.g. dem_eta_0.7mm,
    dem_eta_0.7mm_sd), the number of seeds, how many of them did not finish (NaN η, which
    makes the mean NaN) and the paper's η (paper_eta: the paper does not say its cut size).
    ``replicates``: ``orthogonal.replicate_matrix`` (runs x seeds)."""
    reps = np.asarray(replicates, dtype=float)
    published = paper.load("table4_design")
    dem = f"dem_{eta_column(cut_size)}"
    sd = reps.std(axis=1, ddof=1) if reps.shape[1] > 1 else np.full(reps.shape[0], np.nan)
    return published[["run", *orthogonal.COLUMNS]].assign(
        **{dem: reps.mean(axis=1), f"{dem}_sd": sd}, seeds=reps.shape[1],
        unfinished=np.isnan(reps).sum(axis=1), paper_eta=published.efficiency).set_index("run")


def level_table(table: pd.DataFrame, replicates=None) -> pd.DataFrame:
    """Figure 12's data: one row per factor A, B, C and level 1-4 with the level's value (Hz,
    mm, °), k of this project's ``orthogonal.range_analysis`` ``table`` (dem_k) and of the
    paper's Table 4 (published_k), in %/s, and each divided by its own mean over the 16 runs
    (dem_k_relative, published_k_relative: the mean of a factor's four k in a balanced
    design). With ``replicates`` (η of the 16 runs × the seeds, %/s), the seeds' spread:
    dem_k_sd, the sd over the seeds of k computed from each seed's own 16 runs, and
    dem_k_relative_sd, the same divided by dem_k's mean."""
    published = paper.load("table4_summary").set_index("statistic")
    out = pd.DataFrame({"factor": f, "level": k, "value": orthogonal.LEVEL_VALUES[f][k - 1],
                        "dem_k": float(table.loc[f"k{k}", f]), "published_k": float(published.loc[f"k{k}", f])}
                       for f in orthogonal.FACTORS for k in range(1, orthogonal.N_LEVELS + 1))
    means = out.groupby("factor")[["dem_k", "published_k"]].transform("mean")
    out = out.assign(dem_k_relative=out.dem_k / means.dem_k, published_k_relative=out.published_k / means.published_k)
    if replicates is None:
        return out
    per_seed = [orthogonal.range_analysis(orthogonal.L16, y) for y in np.asarray(replicates, float).T]
    sd = pd.Series([pd.Series([t.loc[f"k{k}", f] for t in per_seed]).std(ddof=1)
                    for f, k in zip(out.factor, out.level)], index=out.index)
    return out.assign(dem_k_sd=sd, dem_k_relative_sd=sd / means.dem_k)


def scale_argument(times: dict) -> dict:
    """The numbers of the scale argument for Eq. 10's t: the paper's η range (%/s, Table 4),
    the longest t (s) that its smallest η allows with a separation of at most 100 %, its feed
    (Table 1's particle count and generation rate, 1/s) and the feed's duration (s), and this project's t range (s) under each
    reading of ``times`` (reading → sieving times, s)."""
    eta = paper.load("table4_design")["efficiency"]
    table1 = paper.load("table1_parameters").set_index("quantity")["value"]
    count, rate = float(table1["total_particle_number"]), float(table1["particle_generation_rate"])
    out = {"paper_eta_min": float(eta.min()), "paper_eta_max": float(eta.max()),
           "paper_t_max_s": 100.0 / float(eta.min()), "paper_count": count, "paper_rate": rate,
           "paper_feed_s": count / rate}
    for reading, t in times.items():
        t = np.asarray(t, dtype=float)
        out[f"{reading}_t_min_s"], out[f"{reading}_t_max_s"] = float(np.nanmin(t)), float(np.nanmax(t))
    return out


def _peak_text(row) -> str:
    interval = "" if np.isnan(row["lo"]) else f" [{row['lo']:.3g}, {row['hi']:.3g}]"
    edge = "" if row["interior"] else " (at an end)"
    return f"{row['peak']:.3g}{interval}{edge}"


def _anova_text(table: pd.DataFrame) -> str:
    return ", ".join(f"{f} {'yes' if table.loc[f, 'significant'] else 'no'} (p {table.loc[f, 'p']:.2g})"
                     for f in orthogonal.FACTORS)


def headline(peaks: pd.DataFrame, designs: pd.DataFrame, tables5: dict, cut_size: float = ORTHOGONAL_CUT_SIZE,
             alpha: float = 0.05) -> pd.DataFrame:
    """The paper's claims against this project's, one column per reading (the default first):
    the three single-factor optima (peak of the fitted curve at each cut size with its 95 %
    bootstrap interval), the factor order and the optimum of the L16 design at ``cut_size``
    (m) with the share of bootstrap resamples that agree, A, B, C's significance at ``alpha``
    both ways, the optimum setting and η's range over the L16 seed means (%/s).

    ``peaks``: a ``peak_table``; ``designs``: an ``orthogonal_table``; ``tables5``: reading →
    ``anovas``."""
    pub = paper.optima()
    design = paper.load("table4_design")
    eta = design["efficiency"]
    recomputed = orthogonal.anova(design[list(orthogonal.COLUMNS)].to_numpy(), design["efficiency"].to_numpy(), alpha)
    paper_col = {f"{f} optimum ({UNITS[f]})": f"{pub['single_factor'][FACTOR_COLUMNS[f]]:g}" for f in UNITS}
    paper_col.update({
        "factor order (by range)": pub["order_of_importance"],
        "optimum levels": pub["optimum"],
        "optimum setting": "{frequency_hz:g} Hz, {amplitude_mm:g} mm, {angle_deg:g}°".format(**pub["orthogonal"]),
        f"A, B, C significant at α = {alpha:g}, blank columns as error":
            f"printed: A, B, C yes; recomputed: {_anova_text(recomputed)}",
        f"A, B, C significant at α = {alpha:g}, pure error of the seeds": "(no replicates)",
        "η range of the L16 runs (%/s)": f"{eta.min():.1f}–{eta.max():.1f}"})
    columns = {"paper": paper_col}
    c = round(cut_size * 1e3, 3)
    for reading in [r for r in READINGS if r in designs.index.get_level_values("reading")]:
        col = {f"{f} optimum ({UNITS[f]})":
               "; ".join(f"{k * 1e3:.1f} mm: " + _peak_text(peaks.loc[(reading, f, round(k * 1e3, 3))])
                         for k in CUT_SIZES) for f in UNITS}
        d = designs.loc[(reading, c)]
        share = lambda key: "" if np.isnan(d[key]) else f" ({d[key]:.0f} % of resamples)"  # noqa: E731
        col.update({
            "factor order (by range)": d["order"] + share("order_share_pct"),
            "optimum levels": d["optimum"] + share("optimum_share_pct"),
            "optimum setting": d["setting"],
            f"A, B, C significant at α = {alpha:g}, blank columns as error": _anova_text(tables5[reading]["blank columns"]),
            f"A, B, C significant at α = {alpha:g}, pure error of the seeds":
                _anova_text(tables5[reading]["pure error"]) if "pure error" in tables5[reading] else "(one seed)",
            "η range of the L16 runs (%/s)": f"{d['eta_min']:.1f}–{d['eta_max']:.1f}"})
        name = "default" if reading == READINGS[0] else "former"
        columns[f"this project, t = {reading} ({name})"] = col
    out = pd.DataFrame(columns)
    out.index.name = f"claim (optima: the single-factor sweeps; the rest: the L16 design at {c:g} mm)"
    return out
