"""Whether the vibration acts on the screen through the throw number: every default-reading run
against D = A ω² sin δ / (g cos α) on the reference deck (``dem.screening.throw_number``), and
nested models of η in (D, θ) against the full quadratic in (f, A, θ).

Models (OLS, statsmodels; θ in degrees from the reference deck, logarithms natural):

- "f, A, θ": the full second-order model in f, A and θ (10 terms);
- "D, θ": quadratic in ln D and in θ with their product (6 terms): f and A act only through D;
- "D, θ + deck speed": "D, θ" with ln V and (ln V)², V = A ω cos δ the deck's peak speed
  along itself (``dem.screening.deck_speed``): the second group, which splits f from A at a
  given D (at fixed D and θ, V ∝ √A).

"D, θ" is nested in "D, θ + deck speed" (an F-test says whether f and A act beyond D);
"f, A, θ" is not nested with either and is compared by AIC.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from dem.banana.sieving import CUT_SIZES, deck_speed, throw_number
from dem.study import campaign, orthogonal, robustness, surface, tables

MODELS = {
    "f, A, θ": "eta ~ (f + A + th) ** 2 + I(f ** 2) + I(A ** 2) + I(th ** 2)",
    "D, θ": "eta ~ lnD + I(lnD ** 2) + th + I(th ** 2) + lnD:th",
    "D, θ + deck speed": "eta ~ lnD + I(lnD ** 2) + th + I(th ** 2) + lnD:th + lnV + I(lnV ** 2)",
}
#: the nested pair: (the smaller model, the larger)
NESTED = ("D, θ", "D, θ + deck speed")
#: the run sets drawn against D, by name
SETS = ("single-factor", "gaps", "L16", "response surface")


def default_runs(fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> dict:
    """set name → the default-reading runs of that set (single-factor sweeps with Table 2's
    groups, the gaps, the L16 design, the response-surface design)."""
    sweeps = [r for f in campaign.SWEEPS for r in campaign.single_factor(f, fidelity, seeds)]
    sweeps += [r for f in campaign.TABLE2 for r in campaign.table2(f, fidelity, seeds)]
    gaps = [r for f in robustness.GAPS for r in robustness.gaps(f, fidelity, seeds)] \
        if fidelity in robustness.STUDIES else []
    out = {"single-factor": sweeps, "gaps": gaps, "L16": campaign.orthogonal(fidelity, seeds),
           "response surface": surface.runs(fidelity, seeds)}
    return {k: list(dict.fromkeys(v)) for k, v in out.items()}


def with_groups(eff: pd.DataFrame, reference_slope_deg: float = 14.0) -> pd.DataFrame:
    """An ``efficiencies`` frame with the groups of the models: f (Hz), A (mm), th (° from the
    14° deck), D and V (m/s) on the 14° deck, lnD, lnV; ``reference_slope_deg``: the deck
    the runs' angles were measured from (a reading of the paper)."""
    th = eff["angle_deg"].to_numpy(float) - reference_slope_deg + 14.0
    d = throw_number(eff["frequency_hz"], eff["amplitude_mm"], th)
    v = deck_speed(eff["frequency_hz"], eff["amplitude_mm"], th)
    return eff.assign(f=eff["frequency_hz"], A=eff["amplitude_mm"], th=th, D=d, V=v, lnD=np.log(d), lnV=np.log(v))


def frame(fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> pd.DataFrame:
    """Every distinct default-reading run of ``default_runs`` (cached) as ``with_groups``, with
    the set it comes from first (a run in several sets counts once)."""
    seen, parts = set(), []
    for name, rs in default_runs(fidelity, seeds).items():
        rs = [r for r in rs if r not in seen]
        seen.update(rs)
        parts.append(tables.efficiencies(rs, campaign.load(rs)).assign(set=name))
    return with_groups(pd.concat(parts, ignore_index=True))


def fit(data: pd.DataFrame, cut_size: float, model: str):
    """The OLS fit of ``MODELS[model]`` to the runs of ``data`` with an η at ``cut_size`` (m)."""
    import statsmodels.formula.api as smf
    col = tables.eta_column(cut_size)
    return smf.ols(MODELS[model], data=data[np.isfinite(data[col])].assign(eta=lambda d: d[col])).fit()


def comparison(data: pd.DataFrame) -> pd.DataFrame:
    """Per cut size and model: its terms, AIC, BIC, R² and residual sd (%/s); for the larger
    model of ``NESTED``, the F-test against the smaller (F, p: does the deck speed add to D?)."""
    from statsmodels.stats.anova import anova_lm
    rows = []
    for c in CUT_SIZES:
        fits = {m: fit(data, c, m) for m in MODELS}
        test = anova_lm(fits[NESTED[0]], fits[NESTED[1]])
        for m, r in fits.items():
            nested = m == NESTED[1]
            rows.append({"cut_size_mm": round(c * 1e3, 3), "model": m, "terms": int(r.df_model) + 1,
                         "runs": int(r.nobs), "aic": float(r.aic), "bic": float(r.bic), "r_squared": float(r.rsquared),
                         "residual_sd": float(np.sqrt(r.scale)),
                         "F_vs_smaller": float(test["F"].iloc[1]) if nested else np.nan,
                         "p_vs_smaller": float(test["Pr(>F)"].iloc[1]) if nested else np.nan})
    return pd.DataFrame(rows).set_index(["cut_size_mm", "model"])


def seed_sd(data: pd.DataFrame, cut_size: float) -> float:
    """The seeds' sd of η (%/s) at ``cut_size`` (m), pooled over the settings of ``data``."""
    col = tables.eta_column(cut_size)
    ok = data[np.isfinite(data[col])]
    groups = ok.groupby(list(orthogonal.PARAMETERS))[col]
    return float(np.sqrt(((ok[col] - groups.transform("mean")) ** 2).sum() / (len(ok) - groups.ngroups)))


def rule(data: pd.DataFrame, cut_size: float, model: str = "D, θ", points: int = 401) -> dict:
    """The design rule of ``model`` at ``cut_size`` (m): over the runs' range of D and θ, the
    (D, θ) of the largest predicted η, and the range of D and of θ where the prediction stays
    within one seed sd (``seed_sd``) of it."""
    if "lnV" in MODELS[model]:
        raise ValueError(f"model = {model!r}: the rule is read from a model in D and θ alone")
    r = fit(data, cut_size, model)
    col = tables.eta_column(cut_size)
    ok = data[np.isfinite(data[col])]
    sd = seed_sd(data, cut_size)
    dd = np.exp(np.linspace(np.log(ok.D.min()), np.log(ok.D.max()), points))
    tt = np.linspace(ok.th.min(), ok.th.max(), points // 4 + 1)
    grid = pd.DataFrame([(d, t) for d in dd for t in tt], columns=["D", "th"]).assign(lnD=lambda g: np.log(g.D))
    grid["eta"] = r.predict(grid).to_numpy()
    best = grid.loc[grid.eta.idxmax()]
    near = grid[grid.eta >= best.eta - sd]
    return {"cut_size_mm": round(cut_size * 1e3, 3), "model": model, "D": float(best.D), "theta": float(best.th),
            "eta": float(best.eta), "D_lo": float(near.D.min()), "D_hi": float(near.D.max()),
            "theta_lo": float(near.th.min()), "theta_hi": float(near.th.max()), "seed_sd": sd}


def readings_check(data: pd.DataFrame, fidelity: str, model: str = "D, θ") -> pd.DataFrame:
    """Per reading of the vibration angle's reference deck (``robustness.READINGS`` that set
    ``reference_slope_deg``, and the default) and cut size: the L16 optimum the reading's runs
    give (range analysis of their seed means) beside the one ``model``, fitted to the
    default-reading runs in ``data``, predicts for the same 16 settings with their angles
    measured from that deck, and D on the 14° deck of each optimum."""
    s = robustness.study(fidelity)
    rows = []
    for name, ov in s.readings.items():
        if set(ov) - {"reference_slope_deg"}:
            continue
        ref = ov.get("reference_slope_deg", 14.0)
        rs = campaign.orthogonal(fidelity, s.reading_seeds, **ov)
        eff = tables.efficiencies(rs, campaign.load(rs))
        points = with_groups(orthogonal.settings(orthogonal.L16), ref)
        for c in CUT_SIZES:
            measured = np.nanmean(orthogonal.replicate_matrix(eff, tables.eta_column(c)), axis=1)
            predicted = np.asarray(fit(data, c, model).predict(points))
            found = {}
            for what, y in (("measured", measured), ("predicted", predicted)):
                table = orthogonal.range_analysis(orthogonal.L16, np.asarray(y, float))
                levels = orthogonal.optimal_levels(table)
                best = orthogonal.settings([[levels[f] for f in orthogonal.FACTORS]]).iloc[0]
                th14 = best.angle_deg - ref + 14.0
                found[what] = (orthogonal.optimum(table), float(throw_number(best.frequency_hz, best.amplitude_mm, th14)))
            rows.append({"reading": name, "cut_size_mm": round(c * 1e3, 3), "reference_slope_deg": ref,
                         "optimum": found["measured"][0], "optimum_D": found["measured"][1],
                         "predicted_optimum": found["predicted"][0], "predicted_D": found["predicted"][1],
                         "same": found["measured"][0] == found["predicted"][0]})
    return pd.DataFrame(rows).set_index(["reading", "cut_size_mm"])
