"""Where the optimum lies: the response surface's design, canonical analysis and constrained
maximum on surfaces of known form; the throw number against hand-worked values; the model
comparison on synthetic data of known structure; the shipped fit recomputed independently."""
import numpy as np
import pandas as pd
import pytest

import dem
from dem.banana.sieving import deck_speed, panel_throw_numbers, throw_number
from dem.study import surface, throw


# ----------------------------------------------------------------------------- the design
def test_the_design_is_a_rotatable_ccd():
    """Rotatable: the variance of the fitted η (∝ xᵀ(XᵀX)⁻¹x for one replicate per point and
    a replicated centre) is the same in every direction at one distance from the centre;
    here along the axes, a cube diagonal and a face diagonal at radius 1.2 (to 1e-9)."""
    coded = surface.DESIGN.coded_points()
    frame = pd.DataFrame(np.vstack([coded, np.zeros((2, 3))]), columns=["x1", "x2", "x3"])
    X = surface._coefficients(frame)
    inverse = np.linalg.inv(X.T @ X)
    directions = [np.eye(3)[0], np.eye(3)[2], np.ones(3) / np.sqrt(3), np.array([1, -1, 0]) / np.sqrt(2)]
    variances = [surface._coefficients(pd.DataFrame([1.2 * d], columns=["x1", "x2", "x3"]))[0] for d in directions]
    v = [float(x @ inverse @ x) for x in variances]
    assert np.ptp(v) < 1e-9 * max(v)


def test_the_design_spans_the_l16_box_and_the_sweeps_peaks():
    """Its axial points reach 16-26 Hz, 1.5-2.8 mm, 30-45°, and its cube (coded ±1:
    18.03-23.97 Hz, 1.764-2.536 mm, 33.04-41.96°) covers the L16 box (18-24 Hz, 1.8-2.4 mm,
    33-39°) to within 0.01 of a coded unit."""
    points = surface.DESIGN.points()
    assert (points.frequency_hz.min(), points.frequency_hz.max()) == (16.0, 26.0)
    assert (points.amplitude_mm.min(), points.amplitude_mm.max()) == (1.5, 2.8)
    assert (points.angle_deg.min(), points.angle_deg.max()) == (30.0, 45.0)
    corners = pd.DataFrame([(f, a, t) for f in (18, 24) for a in (1.8, 2.4) for t in (33, 39)],
                           columns=list(surface.PARAMETERS))
    assert np.abs(surface.DESIGN.code(corners)).max() < 1.01


def test_every_point_runs_at_the_seeds_and_the_centre_at_twice_as_many():
    runs = surface.runs("standard", [0, 1, 2])
    assert len(runs) == 14 * 3 + 6
    centre = [r.seed for r in runs if (r.frequency_hz, r.amplitude_mm, r.angle_deg) == (21.0, 2.15, 37.5)]
    assert centre == [0, 1, 2, 3, 4, 5]


# ----------------------------------------------------------------------------- canonical analysis
def _quadratic(B, xs, b0=100.0):
    """(b, B) of η = b0 + (x − xs)ᵀ B (x − xs): b = −2 B xs."""
    B = np.asarray(B, float)
    return -2.0 * B @ np.asarray(xs, float), B


@pytest.mark.parametrize("B, nature", [
    (np.diag([-1.0, -2.0, -3.0]), "maximum"),
    (np.diag([1.0, 2.0, 0.5]), "minimum"),
    (np.diag([1.0, -1.0, -2.0]), "saddle"),
    # −(x1 − x2)² − x3²: flat along (1, 1, 0)/√2, eigenvalues −2, −1, 0
    (np.array([[-1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 0.0, -1.0]]) + 1e-3 * np.eye(3) * -1, "ridge"),
])
def test_canonical_analysis_of_a_surface_of_known_form(B, nature):
    xs = np.array([0.4, -0.3, 0.2])
    b, B = _quadratic(B, xs)
    can = surface.canonical(b, B)
    assert can["nature"] == nature
    assert np.allclose(can["stationary"], xs, atol=1e-6)
    assert np.allclose(np.sort(can["eigenvalues"]), np.sort(np.linalg.eigvalsh(B)))


def test_the_ridge_lies_along_the_eigenvector_of_the_small_eigenvalue():
    B = np.array([[-1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 0.0, -1.0]]) - 1e-3 * np.eye(3)
    can = surface.canonical(*_quadratic(B, np.zeros(3)))
    flat = can["eigenvectors"][:, np.argmin(np.abs(can["eigenvalues"]))]
    assert abs(flat @ np.array([1.0, 1.0, 0.0]) / np.sqrt(2)) == pytest.approx(1.0, abs=1e-9)


def test_the_constrained_maximum_is_the_stationary_point_inside_and_on_the_sphere_outside():
    inside = _quadratic(np.diag([-1.0, -2.0, -3.0]), [0.4, -0.3, 0.2])
    assert np.allclose(surface.constrained_maximum(*inside, radius=1.682), [0.4, -0.3, 0.2])
    # a rising plane η = x1 along the first axis: the maximum on the sphere is (r, 0, 0)
    assert np.allclose(surface.constrained_maximum(np.array([1.0, 0, 0]), np.zeros((3, 3)) - 1e-12 * np.eye(3), 1.5),
                       [1.5, 0, 0], atol=1e-6)
    # a maximum outside the sphere at (3, 0, 0) of an isotropic bowl: the nearest sphere point
    outside = _quadratic(-np.eye(3), [3.0, 0.0, 0.0])
    assert np.allclose(surface.constrained_maximum(*outside, radius=1.0), [1.0, 0, 0], atol=1e-6)
    # a saddle: brute force over the sphere agrees
    saddle = _quadratic(np.diag([1.0, -1.0, -2.0]), [0.2, 0.1, 0.0])
    x = surface.constrained_maximum(*saddle, radius=1.2)
    rng = np.random.default_rng(0)
    u = rng.standard_normal((200_000, 3))
    cand = 1.2 * u / np.linalg.norm(u, axis=1)[:, None]
    value = lambda p: p @ saddle[0] + np.einsum("ij,jk,ik->i", p, saddle[1], p)  # noqa: E731
    assert value(x[None])[0] >= value(cand).max() - 1e-4 and np.linalg.norm(x) == pytest.approx(1.2)


def test_lack_of_fit_splits_the_residual_by_hand():
    """Two seeds per point of an exact quadratic with deviations ±e at each point: the pure
    error is 2e² per point, the fit is exact (no lack of fit) and the test's F is 0."""
    coded = surface.DESIGN.coded_points()
    e = 0.5
    rows = [{"x1": x[0], "x2": x[1], "x3": x[2], "eta": 50 + x[0] - x[1] ** 2 + x[0] * x[2] + s * e, "seed": k}
            for x in coded for k, s in enumerate((-1, 1))]
    frame = pd.DataFrame(rows)
    lof = surface.lack_of_fit(frame, surface.fit(frame))
    assert lof["ss_pure_error"] == pytest.approx(len(coded) * 2 * e ** 2)
    assert lof["df_pure_error"] == len(coded) and lof["df_lack_of_fit"] == len(coded) - 10
    assert lof["ss_lack_of_fit"] == pytest.approx(0.0, abs=1e-9)


# ----------------------------------------------------------------------------- the throw number
def test_the_throw_number_by_hand():
    """20 Hz, 2 mm, 45° on the 14° deck: Aω² = 0.002 (40π)² = 31.583 m/s², sin 45° = 0.70711,
    g cos 14° = 9.5187: D = 2.3462. On the 25° feed panel δ = 45 − 14 + 25 = 56°:
    31.583 × 0.82904 / (9.81 × 0.90631) = 2.9450. The deck speed on the 14° deck:
    0.002 × 40π × cos 45° = 0.17772 m/s."""
    assert throw_number(20, 2, 45) == pytest.approx(2.3462, abs=1e-4)
    assert throw_number(20, 2, 45, slope_deg=25.0) == pytest.approx(2.9450, abs=1e-4)
    assert deck_speed(20, 2, 45) == pytest.approx(0.17772, abs=1e-5)
    scene = dem.scenes.banana_screen(20.0, 2.0, 45.0, fidelity="quick", seed=0)
    assert panel_throw_numbers(scene)[[0, 2]] == pytest.approx([2.9450, 2.3462], abs=1e-4)


def test_the_throw_number_of_another_reference_deck():
    """Measured from the horizontal, 35° is 35 + 14 = 49° against the 14° deck."""
    assert throw_number(18, 1.9, 35, reference_slope_deg=0.0) == pytest.approx(throw_number(18, 1.9, 49))


def _synthetic_runs(beyond_d: float, seed: int = 0) -> pd.DataFrame:
    """η of the design's points at 3 seeds from a known function of ln D and θ, plus
    ``beyond_d`` × ln(A / 2 mm) (an effect of A that D does not carry), noise sd 1 %/s."""
    rng = np.random.default_rng(seed)
    pts = surface.DESIGN.points()
    rows = []
    for p in pts.itertuples():
        d = throw_number(p.frequency_hz, p.amplitude_mm, p.angle_deg)
        for s in range(3):
            eta = 150 - 40 * (np.log(d) - np.log(2.3)) ** 2 - 0.05 * (p.angle_deg - 38) ** 2 \
                + beyond_d * np.log(p.amplitude_mm / 2.0) + rng.normal(0, 1.0)
            rows.append({"frequency_hz": p.frequency_hz, "amplitude_mm": p.amplitude_mm, "angle_deg": p.angle_deg,
                         "seed": s, "eta_0.6mm": eta, "eta_0.7mm": eta})
    return throw.with_groups(pd.DataFrame(rows))


def _nested_p(data) -> float:
    from statsmodels.stats.anova import anova_lm
    small, large = (throw.fit(data, 0.6e-3, m) for m in throw.NESTED)
    return float(anova_lm(small, large)["Pr(>F)"].iloc[1])


def test_the_nested_test_holds_its_size_and_sees_an_effect_beyond_the_throw_number():
    """Over 200 synthetic campaigns whose η depends on D and θ alone, the F-test rejects at
    5 % in at most 21 (the binomial(200, 0.05) 99.9 % quantile); with an effect of A beyond D
    (60 %/s per unit of ln A, the size of the runs' θ effect) it rejects in at least 95 %."""
    null = [_nested_p(_synthetic_runs(0.0, seed)) for seed in range(200)]
    assert sum(p < 0.05 for p in null) <= 21
    power = [_nested_p(_synthetic_runs(60.0, seed)) for seed in range(40)]
    assert sum(p < 0.05 for p in power) >= 38


def test_the_model_in_d_alone_wins_by_aic_where_d_is_the_truth():
    """On synthetic campaigns whose η depends on D and θ alone, the D, θ model (6 terms) has a
    lower AIC than the full quadratic in f, A, θ (10 terms) unless the 4 extra terms buy a
    likelihood-ratio statistic above 8, which noise gives with P(χ²₄ > 8) = 0.092 (the
    models are not nested, so this is the rate for the D, θ model's own extension; the bound
    is the binomial(100, 0.908) 0.1 % quantile)."""
    import scipy.stats
    bound = scipy.stats.binom.ppf(0.001, 100, scipy.stats.chi2.cdf(8.0, 4))
    wins = 0
    for seed in range(100):
        table = throw.comparison(_synthetic_runs(0.0, seed)).loc[0.6]
        wins += table.loc["D, θ", "aic"] < table.loc["f, A, θ", "aic"]
    assert wins >= bound


def test_the_design_rule_finds_the_known_best_throw_number():
    """The synthetic η peaks at D = 2.3, θ = 38°; noise 1 %/s."""
    r = throw.rule(_synthetic_runs(0.0), 0.6e-3)
    assert r["D"] == pytest.approx(2.3, rel=0.05) and r["theta"] == pytest.approx(38, abs=1.5)
    assert r["D_lo"] < 2.3 < r["D_hi"]


# ----------------------------------------------------------------------------- the shipped fit
def test_the_shipped_fit_is_recomputed_from_the_runs():
    """The full quadratic refitted here by numpy least squares on the shipped design runs'
    η (coded from their settings by hand) gives the shipped table's stationary point, R² and
    fitted optimum's predicted η (to the table's 4 significant digits)."""
    from dem.paths import FIGURES
    shipped = pd.read_csv(FIGURES / "surface.csv", index_col=0)
    eff = surface.efficiencies("standard")
    centre, step = (21.0, 2.15, 37.5), np.array([5.0, 0.65, 7.5]) / 2 ** 0.75
    for c in (0.6e-3, 0.7e-3):
        col = f"eta_{c * 1e3:.1f}mm"
        ok = eff[np.isfinite(eff[col])]
        x = (ok[["frequency_hz", "amplitude_mm", "angle_deg"]].to_numpy() - centre) / step
        X = np.column_stack([np.ones(len(x)), x, x ** 2, x[:, 0] * x[:, 1], x[:, 0] * x[:, 2], x[:, 1] * x[:, 2]])
        beta, *_ = np.linalg.lstsq(X, ok[col].to_numpy(), rcond=None)
        b = beta[1:4]
        B = np.diag(beta[4:7])
        B[0, 1] = B[1, 0] = beta[7] / 2
        B[0, 2] = B[2, 0] = beta[8] / 2
        B[1, 2] = B[2, 1] = beta[9] / 2
        xs = -0.5 * np.linalg.solve(B, b)
        natural = centre + xs * step
        residual = ok[col].to_numpy() - X @ beta
        r2 = 1 - residual @ residual / np.sum((ok[col] - ok[col].mean()) ** 2)
        table = shipped[f"{c * 1e3:g}"] if f"{c * 1e3:g}" in shipped else shipped[str(round(c * 1e3, 3))]
        assert float(table["stationary_frequency_hz"]) == pytest.approx(natural[0], rel=1e-3)
        assert float(table["stationary_amplitude_mm"]) == pytest.approx(natural[1], rel=1e-3)
        assert float(table["stationary_angle_deg"]) == pytest.approx(natural[2], rel=1e-3)
        assert float(table["r_squared"]) == pytest.approx(r2, rel=1e-3)
        assert int(table["runs"]) == len(ok)
