"""The orthogonal experiment of Section 4: the L16(4^5) design, its range analysis (Table 4)
and its analysis of variance (Table 5, Eqs. 14-17)."""
from __future__ import annotations

import numbers

import numpy as np
import pandas as pd
import scipy.stats
import statsmodels.formula.api as smf
from statsmodels.stats.anova import anova_lm

from dem.study import paper

FACTORS = ("A", "B", "C")                    # frequency, amplitude, vibration direction angle
COLUMNS = FACTORS + ("blank1", "blank2")     # the five columns of L16(4^5)
PARAMETERS = ("frequency_hz", "amplitude_mm", "angle_deg")   # what A, B, C set (Hz, mm, °)
N_LEVELS = 4


def _l16() -> np.ndarray:
    """L16(4^5) in the paper's column order, levels 1..4: over GF(4) (addition is XOR) the
    columns are a, b, b + a, b + 2a, b + 3a for the 16 pairs (a, b)."""
    gf4_mul = np.array([[0, 0, 0, 0], [0, 1, 2, 3], [0, 2, 3, 1], [0, 3, 1, 2]])
    a, b = np.divmod(np.arange(16), 4)
    return np.column_stack([a, b] + [b ^ gf4_mul[m, a] for m in (1, 2, 3)]) + 1


L16 = _l16()
_TABLE3 = paper.load("table3_levels").set_index("level")
LEVEL_VALUES = {f: tuple(float(v) for v in _TABLE3[p]) for f, p in zip(FACTORS, PARAMETERS)}


def _check(design, y) -> tuple[np.ndarray, np.ndarray]:
    """Validated (design as int array n x m with 3 <= m <= 5, y as float array n)."""
    d = np.asarray(design)
    if d.ndim != 2 or not len(FACTORS) <= d.shape[1] <= len(COLUMNS):
        raise ValueError(f"design has shape {d.shape}; allowed: (runs, m) with "
                         f"{len(FACTORS)} <= m <= {len(COLUMNS)} columns {COLUMNS}")
    if not np.all(np.isin(d, np.arange(1, N_LEVELS + 1))):
        raise ValueError(f"design levels must be integers 1..{N_LEVELS}")
    for j in range(d.shape[1]):
        missing = set(range(1, N_LEVELS + 1)) - set(d[:, j].tolist())
        if missing:
            raise ValueError(f"design column {COLUMNS[j]} lacks levels {sorted(missing)}; "
                             f"every column needs all levels 1..{N_LEVELS}")
    y = np.asarray(y, dtype=float)
    if y.shape != (d.shape[0],) or not np.all(np.isfinite(y)):
        raise ValueError(f"y must be {d.shape[0]} finite values (one per run), got shape {y.shape}")
    return d.astype(int), y


def settings(design) -> pd.DataFrame:
    """Vibration settings of each run (frequency_hz Hz, amplitude_mm mm, angle_deg °) from the
    levels of the first three columns (A, B, C) of ``design``, via Table 3."""
    d = np.atleast_2d(design)[:, :len(FACTORS)]
    if d.shape[1] < len(FACTORS) or not np.all(np.isin(d, np.arange(1, N_LEVELS + 1))):
        raise ValueError(f"design needs columns {FACTORS} with levels 1..{N_LEVELS}")
    return pd.DataFrame({p: np.array(LEVEL_VALUES[f])[d[:, j] - 1]
                         for j, (f, p) in enumerate(zip(FACTORS, PARAMETERS))})


def _k(design: np.ndarray, y: np.ndarray) -> np.ndarray:
    """k_i of every column of ``design``: the mean of y over the runs at level i, for y of
    shape (..., runs); shape (..., columns, levels)."""
    return np.stack([np.stack([y[..., design[:, j] == level].mean(axis=-1) for level in range(1, N_LEVELS + 1)],
                              axis=-1) for j in range(design.shape[1])], axis=-2)


def range_analysis(design, y) -> pd.DataFrame:
    """Table 4's direct analysis: k_i, the mean of y over the runs at level i of a column, for
    rows k1..k4, and range = max k - min k, for every column of ``design`` (units of y)."""
    d, y = _check(design, y)
    table = pd.DataFrame(_k(d, y).T, columns=list(COLUMNS[:d.shape[1]]),
                         index=[f"k{level}" for level in range(1, N_LEVELS + 1)])
    table.loc["range"] = table.max() - table.min()
    return table


def order_of_importance(table: pd.DataFrame) -> str:
    """Factors by decreasing range of a ``range_analysis`` table, e.g. "A > B > C"."""
    return " > ".join(table.loc["range", list(FACTORS)].sort_values(ascending=False,
                                                                     kind="stable").index)


def optimal_levels(table: pd.DataFrame) -> dict[str, int]:
    """Level with the highest k for each factor A, B, C of a ``range_analysis`` table."""
    k = table.drop(index="range")
    return {f: int(k[f].idxmax()[1:]) for f in FACTORS}


def optimum(table: pd.DataFrame) -> str:
    """The optimal combination as the paper writes it, e.g. "A3B3C4"."""
    return "".join(f"{f}{level}" for f, level in optimal_levels(table).items())


def _check_alpha(alpha: float):
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha = {alpha!r} is outside the allowed range 0 < alpha < 1")


def _levels_frame(design) -> pd.DataFrame:
    """The design's columns as <name>_level (a column named C would shadow the formula's C()
    for categoricals)."""
    return pd.DataFrame({f"{c}_level": design[:, j] for j, c in enumerate(COLUMNS[:design.shape[1]])})


def _f_table(table: pd.DataFrame, tested: list, error: str, alpha: float) -> pd.DataFrame:
    """Columns ss, df, ms, f = ms / ms(``error``), f_critical = F_alpha(df, df_error), p (the
    upper tail of F) and significant (f > f_critical) for the rows ``tested``; other rows keep
    ss, df and ms only."""
    df_error = int(table.loc[error, "df"])
    if df_error < 1:
        raise ValueError(f"the design leaves no degrees of freedom for the error ({error}); "
                         "allowed: more runs than model coefficients")
    ms = table["ss"] / table["df"]
    test = table.index.isin(tested)
    f = np.where(test, ms / ms[error], np.nan)
    f_critical = np.where(test, scipy.stats.f.ppf(1.0 - alpha, table["df"], df_error), np.nan)
    p = np.where(test, scipy.stats.f.sf(f, table["df"], df_error), np.nan)
    significant = pd.array([bool(a > b) if t else pd.NA for a, b, t in zip(f, f_critical, test)],
                           dtype="boolean")
    return pd.DataFrame({"ss": table["ss"], "df": table["df"].astype(int), "ms": ms, "f": f,
                         "f_critical": f_critical, "p": p, "significant": significant}, index=table.index)


def anova(design, y, alpha: float = 0.05) -> pd.DataFrame:
    """Table 5 as the paper does it: rows A, B, C, Error; columns ss (Eq. 14), df (Eq. 15),
    ms (Eq. 16), f (Eq. 17), f_critical = F_alpha(df, df_error), p (P(F > f)) and significant
    (f > f_critical).

    OLS of y ~ C(A) + C(B) + C(C) with anova_lm; columns beyond A, B, C (the blanks) are not in
    the model, so they pool into the error (df 6 for L16)."""
    _check_alpha(alpha)
    d, y = _check(design, y)
    frame = _levels_frame(d[:, :len(FACTORS)]).assign(y=y)
    fitted = smf.ols("y ~ " + " + ".join(f"C({f}_level)" for f in FACTORS), data=frame).fit()
    table = anova_lm(fitted).set_axis(list(FACTORS) + ["Error"]).rename(columns={"sum_sq": "ss"})
    if int(table.loc["Error", "df"]) < 1:
        raise ValueError(f"design has {len(y)} runs, which leave no degrees of freedom for the "
                         f"error; allowed: more than {len(y) - int(table.loc['Error', 'df'])} runs")
    return _f_table(table, list(FACTORS), "Error", alpha)


def anova_pure_error(design, replicates, alpha: float = 0.05) -> pd.DataFrame:
    """Table 5 with the pure error of replicated runs: ``replicates`` has one row per run of
    ``design`` (all five L16 columns) and one column per seed (units of y, e.g. %/s).

    OLS of every replicate on all five columns as categorical factors (saturated for L16, so
    its residual is the variation between the seeds of a run alone: the pure error, df
    runs x (seeds - 1)); rows A, B, C (each tested against the pure error), "Lack of fit"
    (the blank columns' sum, tested against it too: does the three-factor model miss an
    interaction?) and "Pure error"; columns as ``anova``."""
    _check_alpha(alpha)
    d = np.asarray(design)
    r = np.asarray(replicates, dtype=float)
    if d.ndim != 2 or d.shape[1] != len(COLUMNS):
        raise ValueError(f"design has shape {d.shape}; allowed: (runs, {len(COLUMNS)}) with columns {COLUMNS}")
    if r.ndim != 2 or r.shape[0] != d.shape[0] or r.shape[1] < 2:
        raise ValueError(f"replicates has shape {r.shape}; allowed: ({d.shape[0]}, seeds) with seeds >= 2")
    d, y = _check(np.repeat(d, r.shape[1], axis=0), r.ravel())
    frame = _levels_frame(d).assign(y=y)
    fitted = smf.ols("y ~ " + " + ".join(f"C({c}_level)" for c in COLUMNS), data=frame).fit()
    table = anova_lm(fitted).set_axis(list(COLUMNS) + ["Pure error"]).rename(columns={"sum_sq": "ss"})
    blanks = list(COLUMNS[len(FACTORS):])
    lack = pd.DataFrame({"ss": [table.loc[blanks, "ss"].sum()], "df": [table.loc[blanks, "df"].sum()]},
                        index=["Lack of fit"])
    table = pd.concat([table.loc[list(FACTORS), ["ss", "df"]], lack, table.loc[["Pure error"], ["ss", "df"]]])
    return _f_table(table, list(FACTORS) + ["Lack of fit"], "Pure error", alpha)


def replicate_matrix(frame: pd.DataFrame, column: str, design=L16) -> np.ndarray:
    """The values of ``column`` of ``frame`` (one row per run and seed, with the vibration
    settings in PARAMETERS' columns, Hz, mm, °) as an array (runs of ``design``, seeds), rows in
    the design's order; every run needs the same number of values."""
    wanted = settings(design)
    groups = frame.groupby(list(PARAMETERS))[column]
    rows = []
    for setting in wanted.itertuples(index=False):
        if tuple(setting) not in groups.groups:
            raise ValueError(f"{column}: no value at the design's setting {tuple(setting)} (Hz, mm, °)")
        rows.append(groups.get_group(tuple(setting)).to_numpy())
    if len({len(v) for v in rows}) != 1:
        raise ValueError(f"{column}: the design's runs have unequal numbers of seeds "
                         f"{sorted({len(v) for v in rows})}; allowed: the same number at every run")
    return np.array(rows, dtype=float)


def bootstrap_optimum(design, replicates, resamples: int = 1000, seed: int = 0) -> pd.DataFrame:
    """The range analysis of ``design`` on seed means of ``replicates`` (runs x seeds),
    resampled: each run's seeds drawn with replacement, ``resamples`` times (numpy generator
    ``seed``). One row per resample: optimum (e.g. "A3B3C4", as ``optimum``) and order (e.g.
    "A > B > C", as ``order_of_importance``)."""
    r = np.asarray(replicates, dtype=float)
    if resamples < 1:
        raise ValueError(f"resamples = {resamples!r}: allowed: 1 or more")
    d, _ = _check(design, r.mean(axis=1))
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, r.shape[1], size=(resamples, *r.shape))
    means = np.take_along_axis(np.broadcast_to(r, pick.shape), pick, axis=2).mean(axis=2)
    k = _k(d[:, :len(FACTORS)], means)                      # (resamples, factors, levels)
    best = np.argmax(k, axis=2) + 1                         # the first of equal k, as idxmax
    ranks = np.argsort(-np.ptp(k, axis=2), axis=1, kind="stable")
    names = np.array(FACTORS)
    return pd.DataFrame({"optimum": ["".join(f"{f}{level}" for f, level in zip(FACTORS, row)) for row in best],
                         "order": [" > ".join(names[row]) for row in ranks]})


def _comparison(source: str, row: str, column: str, printed: str, recomputed) -> dict:
    """One printed value beside its recomputation; numbers compare at the printed precision."""
    if isinstance(recomputed, numbers.Real) and not isinstance(recomputed, (bool, np.bool_)):
        value = float(recomputed)
        return dict(source=source, row=row, column=column, printed=printed, recomputed=value,
                    difference=value - float(printed),
                    matches=paper.matches_printed(value, printed))
    return dict(source=source, row=row, column=column, printed=printed,
                recomputed=str(recomputed), difference=np.nan,
                matches=str(recomputed) == printed)


def compare_with_published() -> pd.DataFrame:
    """Tables 4 and 5 and the orthogonal optimum recomputed from Table 4's published
    efficiencies (alpha = 0.05, as the paper states), beside the printed values.

    Columns: source, row, column, printed (text), recomputed, difference (recomputed - printed,
    numbers only), matches (rounds to the printed text; see ``paper.matches_printed``)."""
    design = paper.load("table4_design")
    levels, y = design[list(COLUMNS)].to_numpy(), design["efficiency"].to_numpy()
    summary, variance = range_analysis(levels, y), anova(levels, y, alpha=0.05)
    stated = paper.optima()
    rows = [_comparison("table4_summary", stat, column, text, summary.loc[stat, column])
            for stat, printed in paper.load("table4_summary", printed=True)
            .set_index("statistic").iterrows() for column, text in printed.items()]
    rows += [_comparison("optima.json", "order_of_importance", "", stated["order_of_importance"],
                         order_of_importance(summary)),
             _comparison("optima.json", "optimum", "", stated["optimum"], optimum(summary))]
    best = settings([list(optimal_levels(summary).values())]).iloc[0]
    rows += [_comparison("optima.json", "orthogonal", p, str(stated["orthogonal"][p]), best[p])
             for p in PARAMETERS]
    rows += [_comparison("table5_anova", factor, column, text, variance.loc[factor, column])
             for factor, printed in paper.load("table5_anova", printed=True)
             .set_index("factor").iterrows() for column, text in printed.items() if text]
    return pd.DataFrame(rows)
