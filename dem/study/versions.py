"""Two engine versions compared in their statistics, not their bits.

A DEM run is chaotic: a change of the engine that alters the last bits of one step gives
another trajectory, as another seed would. What must stay is a result's statistics: per
condition the seeds' mean η within their noise, and the peaks and the optimum within their
intervals. ``summary`` keeps a campaign's η per run (and its CPU seconds) as a small table, so
that a version can be compared after its run files are gone; ``compare`` tests each condition
with Welch's two-sample t test; ``findings_of`` recomputes the peaks and the L16 optimum from
such a table.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from dem.banana.sieving import CUT_SIZES, READINGS
from dem.core.io import atomic_write
from dem.paths import DATA
from dem.study import campaign, findings, tables
from dem.version import MODEL_VERSION

#: the folder of the version summaries (``summary_path``)
VERSIONS = DATA / "versions"
#: a condition's columns in a summary
CONDITION = ["frequency_hz", "amplitude_mm", "angle_deg"]
#: the model version this one is compared against (its summary is shipped in ``VERSIONS``)
PREVIOUS = "2"


def summary_path(version: str = MODEL_VERSION, fidelity: str = "standard", root: Path = VERSIONS) -> Path:
    """The CSV of ``summary`` for a model version and fidelity."""
    return Path(root) / f"model{version}_{fidelity}.csv"


def summary(fidelity: str = "standard", seeds=(0, 1, 2), root: Path = campaign.RUNS) -> pd.DataFrame:
    """One row per run of the paper's campaign (``campaign.paper_campaign``) and reading of t:
    its condition (Hz, mm, °), seed, η (%/s) at both cut sizes, whether it finished, its CPU
    seconds and this engine's MODEL_VERSION (the runs must be cached)."""
    runs = campaign.paper_campaign(fidelity, seeds)
    datasets = campaign.load(runs, root)
    cpu = [float(ds.attrs["cpu_seconds"]) for ds in datasets]
    parts = [tables.efficiencies(runs, datasets, reading).assign(reading=reading, cpu_seconds=cpu)
             for reading in READINGS]
    out = pd.concat(parts, ignore_index=True)
    return out.assign(model_version=MODEL_VERSION, fidelity=fidelity)[
        ["model_version", "fidelity", "reading", *CONDITION, "seed",
         *[tables.eta_column(c) for c in CUT_SIZES], "finished", "cpu_seconds"]]


def write_summary(fidelity: str = "standard", seeds=(0, 1, 2), root: Path = campaign.RUNS,
                  folder: Path = VERSIONS) -> Path:
    """``summary`` of this model version's cached campaign, written (atomically) to its
    ``summary_path``, every number as Python prints it (a record, not a display table)."""
    table = summary(fidelity, seeds, root)
    return atomic_write(summary_path(MODEL_VERSION, fidelity, folder), lambda tmp: table.to_csv(tmp, index=False))


def read_summary(path: Path) -> pd.DataFrame:
    """A ``summary`` written as CSV, its columns typed as written (model versions as text)."""
    return pd.read_csv(path, dtype={"model_version": str})


def compare(old: pd.DataFrame, new: pd.DataFrame, reading: str = READINGS[0]) -> pd.DataFrame:
    """Per condition and cut size: the seeds' mean η (%/s) under each summary, the difference
    new − old in units of the pooled seed standard deviation, and Welch's two-sample t test
    (t, p). Unfinished runs (η NaN) are left out."""
    rows = []
    a_all, b_all = (f[f.reading == reading] for f in (old, new))
    for c in CUT_SIZES:
        col = tables.eta_column(c)
        a_by, b_by = a_all.groupby(CONDITION)[col], b_all.groupby(CONDITION)[col]
        b_groups = dict(list(b_by))
        for cond, a in a_by:
            a = a.dropna().to_numpy()
            b = b_groups[cond].dropna().to_numpy() if cond in b_groups else np.array([])
            if a.size < 2 or b.size < 2:
                continue
            pooled = np.sqrt(0.5 * (a.var(ddof=1) + b.var(ddof=1)))
            t, p = stats.ttest_ind(b, a, equal_var=False)
            rows.append({**dict(zip(CONDITION, cond)), "cut_size_mm": round(c * 1e3, 3),
                         "seeds_old": a.size, "seeds_new": b.size, "eta_old": a.mean(), "eta_new": b.mean(),
                         "difference_in_sd": (b.mean() - a.mean()) / pooled, "t": float(t), "p": float(p)})
    return pd.DataFrame(rows)


def significance_counts(table: pd.DataFrame, levels=(0.05, 0.01)) -> pd.DataFrame:
    """How many of ``compare``'s tests are significant at each level, against the share that
    chance alone makes significant (the level itself)."""
    n = len(table)
    return pd.DataFrame([{"alpha": a, "tests": n, "significant": int((table.p < a).sum()),
                          "expected_by_chance": a * n} for a in levels])


def findings_of(eff: pd.DataFrame, reading: str = READINGS[0]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The peaks of the three single-factor sweeps (``findings.peak_table``) and the L16
    optimum (``findings.orthogonal_table``) of a ``summary`` under one reading."""
    eff = eff[eff.reading == reading]
    keys = eff.set_index(CONDITION + ["seed"]).index

    def subset(runs):
        wanted = pd.MultiIndex.from_tuples([(r.frequency_hz, r.amplitude_mm, r.angle_deg, r.seed) for r in runs],
                                           names=CONDITION + ["seed"])
        return eff[keys.isin(wanted)].reset_index(drop=True)

    seeds = tuple(sorted(eff.seed.unique()))
    fidelity = eff.fidelity.iloc[0]
    sweeps = {(reading, f): subset(campaign.single_factor(f, fidelity, seeds)) for f in campaign.SWEEPS}
    design = subset(campaign.orthogonal(fidelity, seeds))
    return findings.peak_table(sweeps), findings.orthogonal_table({reading: design})


def cpu_hours(table: pd.DataFrame) -> float:
    """The CPU hours of a ``summary``'s runs (each run counted once, not once per reading)."""
    return float(table[table.reading == table.reading.iloc[0]].cpu_seconds.sum()) / 3600.0


def findings_side_by_side(old: pd.DataFrame, new: pd.DataFrame, reading: str = READINGS[0]) -> tuple:
    """``findings_of`` both summaries, side by side: the peaks (indexed by factor and cut size: the
    peak and its bootstrap interval under each version, and whether each version's peak lies
    in the other's interval) and the L16 optimum and factor order under each (by cut size)."""
    (p_old, o_old), (p_new, o_new) = findings_of(old, reading), findings_of(new, reading)
    v_old, v_new = (str(t.model_version.iloc[0]) for t in (old, new))
    keep = ["peak", "lo", "hi", "interior"]
    peaks = p_old[keep].add_suffix(f"_v{v_old}").join(p_new[keep].add_suffix(f"_v{v_new}"))
    peaks[f"v{v_new}_in_v{v_old}_interval"] = peaks[f"peak_v{v_new}"].between(peaks[f"lo_v{v_old}"], peaks[f"hi_v{v_old}"])
    peaks[f"v{v_old}_in_v{v_new}_interval"] = peaks[f"peak_v{v_old}"].between(peaks[f"lo_v{v_new}"], peaks[f"hi_v{v_new}"])
    keep = ["optimum", "order", "setting", "optimum_share_pct"]
    optimum = o_old[keep].add_suffix(f"_v{v_old}").join(o_new[keep].add_suffix(f"_v{v_new}"))
    return peaks.droplevel("reading"), optimum.droplevel("reading")


def equality(old: pd.DataFrame, new: pd.DataFrame, reading: str = READINGS[0]) -> pd.DataFrame:
    """The headline of a comparison, by significance level (alpha): the tests of ``compare``,
    how many are significant at 5 % and 1 % against chance's share, the binomial probability of at least that many by
    chance alone (``chance_p``), and each version's CPU hours."""
    counts = significance_counts(compare(old, new, reading))
    counts["chance_p"] = [float(stats.binom.sf(k - 1, n, a)) for k, n, a in
                          counts[["significant", "tests", "alpha"]].itertuples(index=False)]
    v_old, v_new = (str(t.model_version.iloc[0]) for t in (old, new))
    counts = counts.assign(**{f"cpu_hours_v{v_old}": cpu_hours(old), f"cpu_hours_v{v_new}": cpu_hours(new)})
    return counts.set_index("alpha")


#: the equivalence margin of ``equivalence``: one seed standard deviation (``compare``'s unit)
MARGIN_SD = 1.0


def equivalence(old: pd.DataFrame, new: pd.DataFrame, reading: str = READINGS[0], margin: float = MARGIN_SD,
                alpha: float = 0.05) -> dict:
    """Whether the versions are equal in their statistics, one value per condition: the two cut
    sizes' ``difference_in_sd`` averaged (they are computed from the same runs, so not
    independent), and Welch's smaller p of the two, Bonferroni-corrected (× 2).

    TOST on the conditions' mean difference d̄ (in seed sd): equivalent within ±``margin``
    where the two one-sided t tests (n − 1 degrees of freedom) both reject at ``alpha``, i.e.
    the 1 − 2·``alpha`` confidence interval (``lo``, ``hi``) lies inside ±margin; ``p_tost`` the
    larger one-sided p. Beside it, the count of conditions whose corrected p is below
    ``alpha`` and the binomial probability of at least that many by chance (``chance_p``)."""
    table = compare(old, new, reading)
    per = table.groupby(CONDITION).agg(d=("difference_in_sd", "mean"), p=("p", "min"))
    n, mean = len(per), float(per.d.mean())
    se = float(per.d.std(ddof=1)) / np.sqrt(n)
    half = float(stats.t.ppf(1.0 - alpha, n - 1) * se)
    p_tost = max(float(stats.t.sf((mean + margin) / se, n - 1)), float(stats.t.cdf((mean - margin) / se, n - 1)))
    significant = int((np.minimum(2.0 * per.p, 1.0) < alpha).sum())
    return {"conditions": n, "mean_difference_sd": mean, "lo": mean - half, "hi": mean + half, "margin": margin,
            "p_tost": p_tost, "equivalent": bool(p_tost < alpha), "significant": significant,
            "chance_p": float(stats.binom.sf(significant - 1, n, alpha))}
