"""What accuracy costs: the screen scene under each reduction against a fine reference, and seed noise.

A study belongs to the fidelity whose campaign it backs. Its reference is that preset refined
as far as this machine affords; each reduction changes one ScreenSetup knob of the reference
(its cost and its error are then those of that knob alone); the presets are placed as they
are, combinations of reductions. All runs are at one vibration setting, the paper's optimum,
and are cached like every campaign run (``dem.campaign``).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from dem.banana.presets import FIDELITY, setup_for
from dem.banana.sieving import CUT_SIZES, READINGS
from dem.study.campaign import RUNS, load, paper_campaign, spec

#: the vibration of every study run: the paper's optimum A3B3C4 (Hz, mm, °)
CONDITION = (22.0, 2.2, 39.0)


@dataclass(frozen=True)
class Study:
    """fidelity: the preset the study backs (its runs are cached with it); reference: overrides
    of that preset giving the finest affordable run; reductions: overrides applied one at a
    time on top of the reference; presets: presets placed on the cost–error plot; seeds: the
    seeds of the preset run that measure seed noise."""

    fidelity: str
    reference: dict
    reductions: tuple
    presets: tuple
    seeds: tuple

    def reference_setup(self):
        return setup_for(self.fidelity, **self.reference)


def _count_of(fidelity, reference, share):
    return max(1, round(setup_for(fidelity, **reference).feed_count * share))


_STD_REF = dict(dt_fraction=0.1, shear_modulus_scale=1.0, width=5.6e-3)
_QUICK_REF = dict(dt_fraction=0.1, shear_modulus_scale=0.3)
STUDIES = {
    "standard": Study(
        "standard", _STD_REF,
        reductions=(dict(dt_fraction=0.2), dict(dt_fraction=0.3),
                    dict(shear_modulus_scale=0.1),
                    dict(width=4.2e-3), dict(width=2.8e-3),
                    dict(count=_count_of("standard", _STD_REF, 0.25)),
                    dict(spheres_only=True), dict(rolling=False)),
        presets=("paper", "standard", "quick"), seeds=(0, 1, 2, 3, 4)),
    "quick": Study(
        "quick", _QUICK_REF,
        reductions=(dict(dt_fraction=0.2), dict(shear_modulus_scale=0.1),
                    dict(spheres_only=True), dict(rolling=False)),
        presets=("quick",), seeds=(0, 1, 2)),
}


def study(fidelity: str) -> Study:
    if fidelity not in STUDIES:
        raise ValueError(f"fidelity = {fidelity!r} has no accuracy study; allowed: {', '.join(STUDIES)}")
    return STUDIES[fidelity]


def preset_overrides(preset: str, base: str) -> dict:
    """The ScreenSetup knobs (name → value) that turn preset ``base`` into ``preset``."""
    a, b = asdict(FIDELITY[preset]), asdict(FIDELITY[base])
    return {k: v for k, v in a.items() if v != b[k]}


def variants(fidelity: str) -> list:
    """(kind, label, RunSpec) of every run of the study: the reference, each reduction, each
    preset and the preset's extra seeds. kind is reference | reduction | preset | seed."""
    s = study(fidelity)
    out = [("reference", "reference", spec(*CONDITION, s.fidelity, 0, **s.reference))]
    for red in s.reductions:
        out.append(("reduction", label(red), spec(*CONDITION, s.fidelity, 0, **{**s.reference, **red})))
    for p in s.presets:
        out.append(("preset", f"{p} preset", spec(*CONDITION, s.fidelity, 0, **preset_overrides(p, s.fidelity))))
    out += [("seed", f"seed {r.seed}", r) for r in seed_runs(fidelity) if r.seed != 0]   # seed 0: the preset
    return out


def runs(fidelity: str) -> list:
    """The RunSpecs of the study (none for a fidelity without one)."""
    return [r for _, _, r in variants(fidelity)] if fidelity in STUDIES else []


def seed_runs(fidelity: str) -> list:
    """The runs that measure seed noise: the preset at CONDITION, one per study seed."""
    return [spec(*CONDITION, fidelity, k) for k in study(fidelity).seeds] if fidelity in STUDIES else []


_NAMES = {"dt_fraction": "dt = {} T_R", "shear_modulus_scale": "G × {}", "width": "width {:.1f} mm",
          "periodic": "periodic slice",
          "count": "{} particles", "spheres_only": "spheres for clumps", "rolling": "no rolling friction",
          "time_limit": "time limit {} s"}


def label(overrides: dict) -> str:
    """A reader's name for a set of ScreenSetup overrides."""
    parts = []
    for k, v in overrides.items():
        fmt = _NAMES.get(k, k + " {}")
        parts.append(fmt.format(v * 1e3 if k == "width" else v) if "{" in fmt else fmt)
    return ", ".join(parts) or "nothing"


# ----------------------------------------------------------------------------- analysis
ETA = [f"eta_{c * 1e3:.1f}mm" for c in CUT_SIZES]


def wall_seconds(ds) -> float:
    """Wall time (s) of one run without compilation."""
    return float(ds.attrs["wall_seconds"] - ds.attrs["compile_seconds"])


def run_seconds(ds) -> float:
    """Compute time (s) of one run without compilation: CPU time where recorded, else wall."""
    return float(ds.attrs["cpu_seconds"]) if "cpu_seconds" in ds.attrs else wall_seconds(ds)


def metrics(ds, reading: str = READINGS[0]) -> dict:
    """η (%/s) at both cut sizes with t under ``reading``, the undersize share of the fed mass (%) and of each panel
    in the undersize (%), and the run's compute time and wall time without compilation (s;
    they differ when other work shares the core)."""
    fed = float(ds.fed_mass.values[-1])
    under = ds.undersize_mass.values[-1]
    out = {col: float(ds.efficiency.sel(reading=reading, cut_size=c)) for col, c in zip(ETA, CUT_SIZES)}
    out["undersize_pct"] = 100.0 * under.sum() / fed
    out.update({f"panel{k + 1}_pct": 100.0 * u / under.sum() for k, u in enumerate(under)})
    out["compute_seconds"] = run_seconds(ds)
    out["wall_seconds"] = wall_seconds(ds)
    out["sphere_steps_per_second"] = float(ds.attrs["sphere_steps_per_second"])
    return out


def table(fidelity: str, root=RUNS) -> pd.DataFrame:
    """One row per study run (cached): its metrics, the relative error of η at each cut size
    against the reference (%), the change of the undersize share (percentage points) and of
    the panel split (largest change, points), the speed-up, and the error used for the
    cost–error plot: the larger |η error|."""
    vs = variants(fidelity)
    rows = [{"kind": k, "label": lab, **metrics(ds)} for (k, lab, _), ds in zip(vs, load([r for *_, r in vs], root))]
    df = pd.DataFrame(rows).set_index("label")
    ref = df.loc["reference"]
    panels = [c for c in df.columns if c.startswith("panel")]
    for col in ETA:
        df[f"{col}_error_pct"] = 100.0 * (df[col] / ref[col] - 1.0)
    df["undersize_change_pp"] = df["undersize_pct"] - ref["undersize_pct"]
    df["panel_split_change_pp"] = (df[panels] - ref[panels]).abs().max(axis=1)
    df["speedup"] = ref["compute_seconds"] / df["compute_seconds"]
    df["error_pct"] = df[[f"{c}_error_pct" for c in ETA]].abs().max(axis=1)
    return df


def seed_noise(fidelity: str, root=RUNS) -> pd.DataFrame:
    """η (t: the default reading) over the study's seeds of the preset run at CONDITION, per
    cut size: number of seeds, mean and standard deviation (%/s) and coefficient of variation (%)."""
    runs_ = seed_runs(fidelity)
    eta = np.array([[metrics(ds)[col] for col in ETA] for ds in load(runs_, root)])
    sd = eta.std(axis=0, ddof=1)
    return pd.DataFrame({"seeds": len(runs_), "mean": eta.mean(axis=0), "sd": sd,
                         "cv_pct": 100.0 * sd / eta.mean(axis=0)},
                        index=pd.Index([round(c * 1e3, 3) for c in CUT_SIZES], name="cut_size_mm"))


def noise_band(noise: pd.DataFrame, z: float = 2.0) -> float:
    """|η error| (%) that two single runs reach from seed noise alone (z sd of a difference
    of two runs, √2 · the larger coefficient of variation of ``seed_noise``)."""
    return z * np.sqrt(2.0) * float(noise["cv_pct"].max())


def within_noise(study_table: pd.DataFrame, noise: pd.DataFrame) -> pd.Series:
    """For each reduction and preset of a ``table``: is its |η error| against the reference
    within ``noise_band``?"""
    setups = study_table["kind"].isin(("reduction", "preset"))
    return study_table.loc[setups, "error_pct"] <= noise_band(noise)


def range_threshold(sd: float, runs_per_mean: int, levels: int = 4, alpha: float = 0.05) -> float:
    """Largest range (max − min) of ``levels`` means of ``runs_per_mean`` runs each that seed
    noise of standard deviation ``sd`` alone exceeds with probability ``alpha``: the
    studentized range quantile q(1 − α; levels, ∞) · sd / √n (Table 4's ranges, sd known)."""
    from scipy.stats import studentized_range
    return float(studentized_range.ppf(1.0 - alpha, levels, np.inf)) * sd / np.sqrt(runs_per_mean)


def pareto(cost, error) -> np.ndarray:
    """Mask of the points no other point beats in both cost and error (the Pareto front)."""
    c, e = np.asarray(cost, float), np.asarray(error, float)
    dominated = [bool(np.any((c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i])))) for i in range(c.size)]
    return ~np.array(dominated, bool)


def campaign_seconds(preset: str, root=RUNS) -> float | None:
    """Sum of the run compute times (s) of the paper campaign at ``preset``; None unless every
    run of it is cached."""
    runs_ = paper_campaign(preset)
    if not all(r.path(root).exists() for r in runs_):
        return None
    return sum(run_seconds(ds) for ds in load(runs_, root))


def presets_table(fidelity: str, root=RUNS) -> pd.DataFrame:
    """The README's preset table: what each preset of the study reduces against the paper's
    setup, the compute time of one run at CONDITION and of the whole campaign (only for the
    study's own preset, whose campaign is cached with it), the speed-up against the reference
    and the error against it."""
    df = table(fidelity, root)
    n = len(paper_campaign(fidelity))
    rows = {}
    for p in study(fidelity).presets:
        r = df.loc[f"{p} preset"]
        total = campaign_seconds(p, root) if p == fidelity else None
        rows[p] = {"reduces (against the paper's setup)": label(preset_overrides(p, "paper")),
                   "one run (s)": f"{r.compute_seconds:.0f}",
                   f"campaign of {n} runs (s)": "not cached here" if total is None else f"{total:.0f}",
                   "speed-up against the reference": f"{r.speedup:.1f}×",
                   **{f"η {c * 1e3:.1f} mm error (%)": f"{r[f'{col}_error_pct']:+.1f}"
                      for c, col in zip(CUT_SIZES, ETA)},
                   "undersize share change (pp)": f"{r.undersize_change_pp:+.1f}"}
    out = pd.DataFrame(rows).T
    out.index.name = "preset"
    return out
