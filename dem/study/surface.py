"""Where the simulated screen's efficiency is largest: a response-surface study over the three
vibration factors.

The design is a rotatable central composite design (CCD) in (f, A, θ): the 2³ factorial cube
at coded ±1, six axial points at ±α = 2^(3/4) (rotatable: the prediction variance depends only
on the distance from the centre) and the centre, every point at the campaign's seeds and the
centre at twice as many (its replicates give pure error in the middle of the region). A CCD
rather than a Box–Behnken: its axial points reach past the cube to the ends of the range
(16 and 26 Hz, 1.5 and 2.8 mm, 30 and 45°, where the single-factor peaks lie) with five levels
per factor, and its cube covers the L16 box to its corners (18.03-23.97 Hz, 1.764-2.536 mm,
33.04-41.96° against 18-24 Hz, 1.8-2.4 mm, 33-39°), which a Box–Behnken leaves out.

Coded x = (value − centre) / step with step = reach / α; the natural values are rounded to
``DIGITS`` decimals and the fit takes the rounded values as they were run.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd

from dem.study import campaign, seedset
from dem.study.orthogonal import PARAMETERS      # the three factors, as RunSpec fields (Hz, mm, °)

#: the centre of the design and the half-range its axial points reach (Hz, mm, °)
CENTRE = {"frequency_hz": 21.0, "amplitude_mm": 2.15, "angle_deg": 37.5}
REACH = {"frequency_hz": 5.0, "amplitude_mm": 0.65, "angle_deg": 7.5}
#: decimals of each natural value as run
DIGITS = {"frequency_hz": 2, "amplitude_mm": 3, "angle_deg": 2}
#: the axial distance of a rotatable CCD with a 2³ factorial part: (2³)^(1/4)
ALPHA = 2.0 ** 0.75


@dataclass(frozen=True)
class Design:
    """A CCD in natural units: ``centre`` and ``reach`` (Hz, mm, °: the axial points lie at
    centre ± reach), ``alpha`` the axial distance in coded units."""

    centre: dict
    reach: dict
    alpha: float = ALPHA

    @property
    def step(self) -> dict:
        """One coded unit in natural units (Hz, mm, °)."""
        return {p: self.reach[p] / self.alpha for p in PARAMETERS}

    def coded_points(self) -> np.ndarray:
        """(15, 3) coded points: the cube, the axial points, then the centre."""
        cube = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
        axial = np.vstack([s * self.alpha * np.eye(3)[j] for j in range(3) for s in (-1.0, 1.0)])
        return np.vstack([cube, axial, np.zeros((1, 3))])

    def points(self) -> pd.DataFrame:
        """The design's points in natural units (rounded to ``DIGITS``), with their kind
        (cube, axial, centre)."""
        coded = self.coded_points()
        out = pd.DataFrame({p: np.round(self.centre[p] + coded[:, j] * self.step[p], DIGITS[p])
                            for j, p in enumerate(PARAMETERS)})
        out["kind"] = ["cube"] * 8 + ["axial"] * 6 + ["centre"]
        return out

    def code(self, frame: pd.DataFrame) -> np.ndarray:
        """(n, 3) coded values of the natural columns ``PARAMETERS`` of ``frame``."""
        return np.column_stack([(frame[p].to_numpy(float) - self.centre[p]) / self.step[p] for p in PARAMETERS])

    def natural(self, coded) -> dict:
        """Natural values (Hz, mm, °) of a coded point (3,)."""
        coded = np.asarray(coded, float)
        return {p: float(self.centre[p] + coded[j] * self.step[p]) for j, p in enumerate(PARAMETERS)}


DESIGN = Design(CENTRE, REACH)


def runs(fidelity: str = "standard", seeds=campaign.DEFAULT_SEEDS, design: Design = DESIGN) -> list:
    """The design's runs: every point at ``seeds``, the centre at ``campaign.replicated_seeds``."""
    seeds = seedset.distinct(seeds)
    out = []
    for row in design.points().itertuples(index=False):
        for s in (campaign.replicated_seeds(seeds) if row.kind == "centre" else seeds):
            out.append(campaign.spec(row.frequency_hz, row.amplitude_mm, row.angle_deg, fidelity, s))
    return out


# ----------------------------------------------------------------------------- the fit
#: the full second-order model in the coded factors x1 (f), x2 (A), x3 (θ)
FORMULA = ("eta ~ x1 + x2 + x3 + I(x1**2) + I(x2**2) + I(x3**2) + x1:x2 + x1:x3 + x2:x3")
#: an eigenvalue of B smaller in size than this share of the largest makes the surface a ridge
RIDGE_SHARE = 0.1
#: bootstrap resamples of the seeds for the optimum's region, and their generator's seed
RESAMPLES = 1000
BOOTSTRAP_SEED = 0
#: the confidence level of every interval and region here
LEVEL = 0.95


def coded_frame(eff: pd.DataFrame, cut_size: float, design: Design = DESIGN) -> pd.DataFrame:
    """The runs of an ``efficiencies`` frame with an η at ``cut_size`` (m): columns x1, x2, x3
    (coded), eta (%/s), seed and the natural settings."""
    from dem.study.tables import eta_column
    col = eta_column(cut_size)
    data = eff[np.isfinite(eff[col])].reset_index(drop=True)
    x = design.code(data)
    return pd.DataFrame({"x1": x[:, 0], "x2": x[:, 1], "x3": x[:, 2], "eta": data[col].to_numpy(),
                         "seed": data["seed"].to_numpy(), **{p: data[p].to_numpy() for p in PARAMETERS}})


def fit(frame: pd.DataFrame):
    """The second-order model ``FORMULA`` fitted by OLS (statsmodels) to a ``coded_frame``."""
    import statsmodels.formula.api as smf
    return smf.ols(FORMULA, data=frame).fit()


def quadratic(params) -> tuple:
    """(b0, b (3,), B (3, 3) symmetric) of a fitted second-order model's ``params`` (by name):
    η = b0 + b·x + xᵀ B x in coded units."""
    p = dict(params)
    b = np.array([p[f"x{i}"] for i in (1, 2, 3)])
    B = np.diag([p[f"I(x{i} ** 2)"] for i in (1, 2, 3)])
    for i, j in ((1, 2), (1, 3), (2, 3)):
        B[i - 1, j - 1] = B[j - 1, i - 1] = 0.5 * p[f"x{i}:x{j}"]
    return float(p["Intercept"]), b, B


def lack_of_fit(frame: pd.DataFrame, result) -> dict:
    """The lack-of-fit F-test of ``result`` against the pure error of the seeds at each design
    point: sums of squares, degrees of freedom, F and p."""
    import scipy.stats
    groups = frame.groupby(["x1", "x2", "x3"])["eta"]
    ss_pe = float(((frame["eta"] - groups.transform("mean")) ** 2).sum())
    df_pe = len(frame) - groups.ngroups
    ss_res, df_res = float(result.ssr), float(result.df_resid)
    ss_lof, df_lof = ss_res - ss_pe, df_res - df_pe
    f = (ss_lof / df_lof) / (ss_pe / df_pe)
    return {"ss_lack_of_fit": ss_lof, "df_lack_of_fit": int(df_lof), "ss_pure_error": ss_pe,
            "df_pure_error": int(df_pe), "F": f, "p": float(scipy.stats.f.sf(f, df_lof, df_pe))}


def canonical(b, B) -> dict:
    """Canonical analysis of η = b0 + b·x + xᵀBx: the stationary point x_s = −B⁻¹b/2 (coded;
    NaN where B is singular), the eigenvalues (ascending) and eigenvectors (columns) of B and
    the surface's nature: "ridge" where an eigenvalue is smaller in size than ``RIDGE_SHARE``
    of the largest, else "maximum" (all negative), "minimum" (all positive) or "saddle"."""
    lam, vec = np.linalg.eigh(np.asarray(B, float))
    try:
        xs = -0.5 * np.linalg.solve(B, b)
    except np.linalg.LinAlgError:
        xs = np.full(3, np.nan)
    big = np.abs(lam).max()
    if np.abs(lam).min() < RIDGE_SHARE * big:
        nature = "ridge"
    elif np.all(lam < 0):
        nature = "maximum"
    elif np.all(lam > 0):
        nature = "minimum"
    else:
        nature = "saddle"
    return {"stationary": xs, "eigenvalues": lam, "eigenvectors": vec, "nature": nature}


def constrained_maximum(b, B, radius: float) -> np.ndarray:
    """The coded x of the largest b·x + xᵀBx within the ball ‖x‖ ≤ ``radius``: the stationary
    point where it is a maximum inside the ball, else the boundary point where b + 2Bx is
    parallel to x (the trust-region solution, by a root of its secular equation)."""
    import scipy.optimize
    b, B = np.asarray(b, float), np.asarray(B, float)
    lam, vec = np.linalg.eigh(B)
    if np.all(lam < 0):
        xs = -0.5 * np.linalg.solve(B, b)
        if np.linalg.norm(xs) <= radius:
            return xs
    c = vec.T @ b
    norm = lambda mu: np.sqrt(np.sum(c ** 2 / (4.0 * (lam - mu) ** 2))) - radius  # noqa: E731
    lo = lam.max() + 1e-12 * max(1.0, abs(lam).max())
    hi = lam.max() + np.linalg.norm(b) / (2.0 * radius) + abs(lam).max() + 1.0
    mu = scipy.optimize.brentq(norm, lo, hi) if norm(lo) > 0 else lo
    return -vec @ (c / (2.0 * (lam - mu)))


def _coefficients(frame: pd.DataFrame) -> np.ndarray:
    """The design matrix of ``FORMULA`` for a ``coded_frame`` (its columns in the order of
    the parameter names Intercept, x1, x2, x3, squares, x1:x2, x1:x3, x2:x3)."""
    x1, x2, x3 = (frame[k].to_numpy() for k in ("x1", "x2", "x3"))
    return np.column_stack([np.ones_like(x1), x1, x2, x3, x1 ** 2, x2 ** 2, x3 ** 2, x1 * x2, x1 * x3, x2 * x3])


def _params(beta) -> dict:
    names = ["Intercept", "x1", "x2", "x3", "I(x1 ** 2)", "I(x2 ** 2)", "I(x3 ** 2)", "x1:x2", "x1:x3", "x2:x3"]
    return dict(zip(names, beta))


def bootstrap_optima(frame: pd.DataFrame, radius: float = ALPHA, resamples: int = RESAMPLES,
                     seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """(resamples, 3) coded fitted optima (``constrained_maximum`` within ``radius``) of the
    model refitted to bootstrap resamples of the seeds, drawn with replacement at each design
    point separately (numpy generator ``seed``)."""
    rng = np.random.default_rng(seed)
    groups = [g.index.to_numpy() for _, g in frame.groupby(["x1", "x2", "x3"])]
    X, y = _coefficients(frame), frame["eta"].to_numpy()
    out = np.empty((resamples, 3))
    for k in range(resamples):
        rows = np.concatenate([rng.choice(g, size=g.size, replace=True) for g in groups])
        beta = np.linalg.lstsq(X[rows], y[rows], rcond=None)[0]
        _, b, B = quadratic(_params(beta))
        out[k] = constrained_maximum(b, B, radius)
    return out


def region(optima: np.ndarray, level: float = LEVEL):
    """The optimum's confidence region from bootstrap ``optima`` (n, 3 coded): the ellipsoid
    of the cloud's mean and covariance holding ``level`` of the cloud (its squared Mahalanobis
    radius the cloud's own ``level`` quantile). Returns (mean, covariance, radius²)."""
    mean = optima.mean(axis=0)
    cov = np.cov(optima.T)
    d2 = _mahalanobis2(optima, mean, cov)
    return mean, cov, float(np.quantile(d2, level))


def _mahalanobis2(points, mean, cov) -> np.ndarray:
    diff = np.atleast_2d(points) - mean
    return np.einsum("ij,jk,ik->i", diff, np.linalg.pinv(cov), diff)


def inside(point, region_) -> bool:
    """Whether a coded ``point`` (3,) lies in a ``region`` (mean, covariance, radius²)."""
    mean, cov, r2 = region_
    return bool(_mahalanobis2(point, mean, cov)[0] <= r2)


# ----------------------------------------------------------------------------- the study
#: the settings (Hz, mm, °) where η is predicted and measured beside the fitted optimum
CHECKS = {"A3B3C4, the paper's L16 optimum": (22.0, 2.2, 39.0),
          "the paper's single-factor optimum": (20.0, 2.0, 35.0)}
#: the name of the fitted optimum among the checked settings
OPTIMUM = "fitted optimum"
#: decimals of the fitted optimum's setting where it is run (Hz, mm, °)
OPTIMUM_DIGITS = (1, 2, 1)


def efficiencies(fidelity: str, seeds=campaign.DEFAULT_SEEDS, reading: str = "residence") -> pd.DataFrame:
    """``tables.efficiencies`` of the design's runs (they must be cached)."""
    from dem.study import tables
    rs = runs(fidelity, seeds)
    return tables.efficiencies(rs, campaign.load(rs), reading)


@dataclass
class Surface:
    """The fitted surface at one cut size: the ``coded_frame``, the statsmodels ``result``,
    its ``lack_of_fit``, the ``canonical`` analysis, the fitted ``optimum`` (coded, within the
    design's sphere of radius α), its bootstrap ``optima`` and ``region``."""

    cut_size: float
    frame: pd.DataFrame
    result: object
    lack_of_fit: dict
    canonical: dict
    optimum: np.ndarray
    optima: np.ndarray
    region: tuple
    design: Design = DESIGN

    @property
    def pure_error_sd(self) -> float:
        """The seeds' sd (%/s), pooled over the design points."""
        return float(np.sqrt(self.lack_of_fit["ss_pure_error"] / self.lack_of_fit["df_pure_error"]))

    def predict(self, natural: dict) -> dict:
        """η (%/s) the surface predicts at a natural setting, with its ``LEVEL`` interval."""
        x = self.design.code(pd.DataFrame({p: [natural[p]] for p in PARAMETERS}))
        frame = pd.DataFrame({"x1": x[:, 0], "x2": x[:, 1], "x3": x[:, 2]})
        row = self.result.get_prediction(frame).summary_frame(alpha=1.0 - LEVEL).iloc[0]
        return {"predicted": float(row["mean"]), "predicted_lo": float(row["mean_ci_lower"]),
                "predicted_hi": float(row["mean_ci_upper"])}


def surface(eff: pd.DataFrame, cut_size: float, design: Design = DESIGN, resamples: int = RESAMPLES,
            seed: int = BOOTSTRAP_SEED) -> Surface:
    """The ``Surface`` of the design's runs (an ``efficiencies`` frame) at ``cut_size`` (m)."""
    frame = coded_frame(eff, cut_size, design)
    result = fit(frame)
    _, b, B = quadratic(result.params)
    optima = bootstrap_optima(frame, design.alpha, resamples, seed)
    return Surface(cut_size, frame, result, lack_of_fit(frame, result), canonical(b, B),
                   constrained_maximum(b, B, design.alpha), optima, region(optima), design)


def _setting(s: Surface, coded) -> tuple:
    """A coded point's setting (Hz, mm, °) rounded to ``OPTIMUM_DIGITS``, where it is run."""
    nat = s.design.natural(coded)
    return tuple(round(nat[p], d) for p, d in zip(PARAMETERS, OPTIMUM_DIGITS))


def optimum_setting(s: Surface) -> tuple:
    """The fitted optimum's setting (Hz, mm, °), rounded to ``OPTIMUM_DIGITS``."""
    return _setting(s, s.optimum)


#: coded radii of the ridge path beyond the design's sphere (the path of the constrained
#: maximum, as rsm's ``canonical.path`` walks it): where the fitted optimum lies on the sphere,
#: runs along the path show whether η keeps rising outside the design
PATH_RADII = (2.0, 2.5, 3.0)


def path_settings(s: Surface) -> dict:
    """Coded radius → setting (Hz, mm, °) of the fitted surface's maximum within that radius,
    for ``PATH_RADII``; none where the fitted optimum lies inside the design's sphere."""
    if np.linalg.norm(s.optimum) < s.design.alpha * (1.0 - 1e-6):
        return {}
    _, b, B = quadratic(s.result.params)
    return {r: _setting(s, constrained_maximum(b, B, r)) for r in PATH_RADII}


def path_runs(surfaces_: dict, fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> list:
    """The runs along each cut size's ridge path (``path_settings``), each at ``seeds``."""
    return list(dict.fromkeys(campaign.spec(*setting, fidelity, k) for s in surfaces_.values()
                              for setting in path_settings(s).values() for k in seeds))


def checked_settings(surfaces: dict) -> dict:
    """name → setting (Hz, mm, °) of the settings checked: each cut size's fitted optimum
    (cut size m → ``Surface`` in ``surfaces``), then ``CHECKS``."""
    out = {f"{OPTIMUM}, {c * 1e3:.1f} mm": optimum_setting(s) for c, s in surfaces.items()}
    return {**out, **CHECKS}


def confirmation_runs(surfaces: dict, fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> list:
    """The runs that measure η at the ``checked_settings``: each at ``campaign.replicated_seeds``."""
    return list(dict.fromkeys(campaign.spec(*setting, fidelity, s) for setting in checked_settings(surfaces).values()
                              for s in campaign.replicated_seeds(seeds)))


def measured(setting: tuple, fidelity: str, seeds, cut_size: float) -> dict:
    """η (%/s) at ``cut_size`` (m) measured at a setting (Hz, mm, °) by its cached runs at
    ``seeds``: the mean over those with an η, its ``LEVEL`` t interval and their count."""
    import scipy.stats

    from dem.study import tables
    rs = [campaign.spec(*setting, fidelity, k) for k in seeds]
    y = tables.efficiencies(rs, campaign.load(rs))[tables.eta_column(cut_size)].dropna().to_numpy()
    half = scipy.stats.t.ppf(0.5 + LEVEL / 2, y.size - 1) * y.std(ddof=1) / np.sqrt(y.size) if y.size > 1 else np.nan
    return {"measured": float(y.mean()), "measured_lo": float(y.mean() - half),
            "measured_hi": float(y.mean() + half), "seeds": int(y.size)}


def path_table(surfaces_: dict, fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> pd.DataFrame:
    """Per cut size and coded radius of its ridge path (``path_settings``; the design's own
    optimum first, at radius α): the setting, its throw number on the 14° deck, η the fitted
    surface predicts there (beyond α an extrapolation) and η measured (``measured``, at
    ``seeds``; the optimum at its confirmation seeds)."""
    from dem.banana.sieving import throw_number
    rows = []
    for c, s in surfaces_.items():
        steps = {s.design.alpha: (optimum_setting(s), campaign.replicated_seeds(seeds))}
        steps.update({r: (setting, tuple(seeds)) for r, setting in path_settings(s).items()})
        for r, (setting, ks) in steps.items():
            natural = dict(zip(PARAMETERS, setting))
            rows.append({"cut_size_mm": round(c * 1e3, 3), "radius": round(r, 3), **natural,
                         "throw_number": float(throw_number(*setting)), **s.predict(natural),
                         **measured(setting, fidelity, ks, c)})
    return pd.DataFrame(rows).set_index(["cut_size_mm", "radius"])


def surfaces(fidelity: str, seeds=campaign.DEFAULT_SEEDS, resamples: int = RESAMPLES) -> dict:
    """cut size (m) → ``Surface`` of the design's cached runs at ``fidelity``."""
    from dem.banana.sieving import CUT_SIZES
    eff = efficiencies(fidelity, seeds)
    return {c: surface(eff, c, resamples=resamples) for c in CUT_SIZES}


def checks_table(surfaces_: dict, fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> pd.DataFrame:
    """Per checked setting and cut size: η predicted by that cut size's surface with its
    interval, η measured (mean over the finished confirmation seeds, its t interval), the
    shortfall of the measured mean from the measured fitted optimum in seed sd (the design's
    pooled pure-error sd), whether the setting lies in the optimum's region, and its throw
    number on the reference deck. From the cached confirmation runs."""
    from dem.banana.sieving import throw_number
    settings = checked_settings(surfaces_)
    rows = []
    for c, s in surfaces_.items():
        found = {}
        for name, setting in settings.items():
            natural = dict(zip(PARAMETERS, setting))
            coded = s.design.code(pd.DataFrame({p: [v] for p, v in natural.items()}))[0]
            found[name] = measured(setting, fidelity, campaign.replicated_seeds(seeds), c)
            rows.append({"setting": name, "cut_size_mm": round(c * 1e3, 3), **natural,
                         "throw_number": float(throw_number(*setting)), **s.predict(natural),
                         **found[name], "in_region": inside(coded, s.region)})
        best = found[f"{OPTIMUM}, {c * 1e3:.1f} mm"]["measured"]
        for row in rows[-len(settings):]:
            row["shortfall_sd"] = float((best - row["measured"]) / s.pure_error_sd)
    return pd.DataFrame(rows).set_index(["cut_size_mm", "setting"])


def summary_table(surfaces_: dict) -> pd.DataFrame:
    """Per cut size: the fit (R², lack-of-fit F and p, the seeds' pooled sd), the canonical
    analysis (nature, eigenvalues, the stationary point in natural units and its coded
    distance from the centre) and the fitted optimum in natural units with the region's
    2.5–97.5 % bootstrap bounds of each factor."""
    rows = []
    for c, s in surfaces_.items():
        can, lof = s.canonical, s.lack_of_fit
        row = {"cut_size_mm": round(c * 1e3, 3), "runs": len(s.frame), "r_squared": float(s.result.rsquared),
               "lack_of_fit_F": lof["F"], "lack_of_fit_p": lof["p"], "seed_sd": s.pure_error_sd,
               "nature": can["nature"], **{f"eigenvalue_{k + 1}": float(v) for k, v in enumerate(can["eigenvalues"])},
               "stationary_radius": float(np.linalg.norm(can["stationary"]))}
        stationary = s.design.natural(can["stationary"])
        best = s.design.natural(s.optimum)
        boot = np.array([list(s.design.natural(x).values()) for x in s.optima])
        for j, p in enumerate(PARAMETERS):
            row[f"stationary_{p}"] = stationary[p]
            row[f"optimum_{p}"] = best[p]
            row[f"optimum_{p}_lo"], row[f"optimum_{p}_hi"] = np.percentile(boot[:, j], [2.5, 97.5])
        row["optimum_eta"] = s.predict(best)["predicted"]
        row["optimum_on_boundary"] = bool(np.linalg.norm(s.optimum) >= s.design.alpha * (1 - 1e-6))
        rows.append(row)
    return pd.DataFrame(rows).set_index("cut_size_mm")


def design_table(eff: pd.DataFrame, design: Design = DESIGN) -> pd.DataFrame:
    """Per design point (kind, coded and natural setting, D on the 14° deck): η's mean and sd
    over its seeds at both cut sizes (%/s), its seeds with an η, and how many runs ended pegged."""
    from dem.banana.sieving import CUT_SIZES, throw_number
    from dem.study import tables
    points = design.points()
    cols = [tables.eta_column(c) for c in CUT_SIZES]
    g = eff.groupby(list(PARAMETERS))
    stats = g[cols].mean().join(g[cols].std(ddof=1).add_suffix("_sd")).join(g[cols[0]].count().rename("seeds"))
    stats = stats.join((eff.outcome == "pegged").groupby([eff[p] for p in PARAMETERS]).sum().rename("pegged"))
    out = points.join(stats, on=list(PARAMETERS))
    coded = design.code(points)
    out.insert(3, "coded", [", ".join(f"{v:+.3g}" for v in row) for row in coded])
    out.insert(4, "throw_number", throw_number(points.frequency_hz, points.amplitude_mm, points.angle_deg))
    return out.set_index("kind")
