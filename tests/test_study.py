"""The study layer on synthetic data with known answers: peaks of fitted curves and their
bootstrap intervals, Table 5 with the pure error of replicates, the orthogonal bootstrap."""
import numpy as np
import pandas as pd
import pytest
import scipy.stats

from dem.study import fits, orthogonal, paper, findings as study
from dem.study.tables import FACTOR_COLUMNS, figure_data, level_samples, sweep_table

from test_fits import CASES


def test_peak_finds_a_known_interior_maximum():
    p = fits.peak(lambda x: 50.0 - 0.3 * (x - 21.37) ** 2, 15.0, 40.0)
    assert p.interior and p.x == pytest.approx(21.37, abs=1e-6) and p.y == pytest.approx(50.0, abs=1e-9)


def test_peak_of_a_monotone_curve_is_at_the_end():
    p = fits.peak(lambda x: 80.0 - x, 15.0, 40.0)
    assert not p.interior and p.x == 15.0 and p.y == 65.0


@pytest.mark.parametrize("ripple", [0.0, 1e-13])
def test_peak_of_a_curve_rising_to_a_plateau_is_at_the_end(ripple):
    """Eq. 12 fitted to a sweep that rises and then stays flat can be a plateau to rounding: its
    grid maximum lies anywhere on it. That is no interior peak: the curve is highest at the end."""
    p = fits.peak(lambda x: np.where(x < 2.0, 150.0 - 20.0 * (2.0 - x) ** 2, 150.0) + ripple * np.sin(50.0 * x),
                  1.5, 4.5)
    assert not p.interior and p.x == 4.5


def test_peak_refuses_an_empty_range():
    with pytest.raises(ValueError, match="lo < hi"):
        fits.peak(lambda x: x, 3.0, 3.0)


@pytest.mark.parametrize("factor", CASES)
def test_peak_of_a_fitted_equation_is_the_known_hump(factor):
    """Fitted to exact Eq. 11-13 values at Table 1's levels, the peak is the formula's maximum
    (found here on a fine grid, independently of dem.study.fits.peak)."""
    formula, coefficients, x = CASES[factor]
    dense = np.linspace(x.min(), x.max(), 200_001)
    true_x = dense[np.argmax(formula(dense, **coefficients))]
    p = fits.peak(fits.fit(factor, x, formula(x, **coefficients)).curve, x.min(), x.max())
    assert p.interior and p.x == pytest.approx(true_x, rel=1e-3)


def _sweep_frame(factor, seeds, noise, rng):
    """An ``efficiencies`` frame for a sweep of ``factor`` whose seed means follow CASES."""
    formula, coefficients, x = CASES[factor]
    rows = [{**{c: 1.0 for c in FACTOR_COLUMNS.values()}, FACTOR_COLUMNS[factor]: v, "seed": s,
             "eta_0.6mm": y * (1 + noise * rng.standard_normal()), "eta_0.7mm": y * (1 + noise * rng.standard_normal()),
             "finished": True, "outcome": "finished", "retained_pct": 0.5}
            for v, y in zip(x, formula(x, **coefficients)) for s in range(seeds)]
    return pd.DataFrame(rows)


def test_identical_seeds_give_a_zero_width_interval_at_the_peak():
    eff = _sweep_frame("angle", 3, 0.0, np.random.default_rng(0))
    row = study.peak_row("angle", eff, 0.7e-3, resamples=20)
    assert row["seeds"] == 3 and row["interior"] and row["interior_share_pct"] == 100.0
    assert row["lo"] == pytest.approx(row["peak"], abs=1e-6) and row["hi"] == pytest.approx(row["peak"], abs=1e-6)
    assert row["paper"] == 35.0 and (row["swept_from"], row["swept_to"]) == (25.0, 55.0)
    assert row["paper_inside"] == (abs(row["peak"] - 35.0) < 1e-6)


def test_noisy_seeds_give_an_interval_around_the_peak_that_widens_with_noise():
    widths = []
    for noise in (0.005, 0.03):
        row = study.peak_row("frequency", _sweep_frame("frequency", 3, noise, np.random.default_rng(1)),
                             0.6e-3, resamples=40)
        assert row["lo"] <= row["peak"] <= row["hi"]
        widths.append(row["hi"] - row["lo"])
    assert 0 < widths[0] < widths[1]


def test_one_seed_gives_a_peak_without_interval():
    row = study.peak_row("amplitude", _sweep_frame("amplitude", 1, 0.0, np.random.default_rng(0)), 0.6e-3)
    assert row["seeds"] == 1 and np.isnan(row["lo"]) and np.isnan(row["interior_share_pct"])


def test_figure_data_holds_every_seed_the_mean_and_sd_and_the_curve():
    eff = _sweep_frame("angle", 3, 0.02, np.random.default_rng(2))
    results = study.fitted(eff, "angle")
    data = figure_data(eff, "angle", {c: r.curve for c, r in results.items()}, points=50)
    table = sweep_table(eff, "angle")
    means = data[(data.series == "mean") & (data.cut_size_mm == 0.7)]
    np.testing.assert_allclose(means.eta, table["eta_0.7mm"])
    np.testing.assert_allclose(means.sd, table["eta_0.7mm_sd"])
    assert (data.series.str.startswith("seed")).sum() == 2 * len(eff)
    assert (data.series == "fit").sum() == 2 * 50
    samples = level_samples(eff, "angle", 0.7e-3)
    assert {k: v.size for k, v in samples.items()} == {float(v): 3 for v in CASES["angle"][2]}


# ----------------------------------------------------------------------------- Table 5
EFFECT_A = np.array([-6.0, 0.0, 4.0, 2.0])      # %/s per level of A; B and C have none


def _replicates(seeds, sd, seed=0):
    rng = np.random.default_rng(seed)
    return 50.0 + EFFECT_A[orthogonal.L16[:, 0] - 1][:, None] + rng.normal(0.0, sd, (16, seeds))


def test_pure_error_table_finds_the_known_effect_and_only_it():
    table = orthogonal.anova_pure_error(orthogonal.L16, _replicates(3, 1.0))
    assert list(table.index) == ["A", "B", "C", "Lack of fit", "Pure error"]
    assert table.loc["Pure error", "df"] == 32 and table.loc["Lack of fit", "df"] == 6
    assert table.loc["A", "significant"] and table.loc["A", "p"] < 1e-10
    for row in ("B", "C", "Lack of fit"):
        assert not table.loc[row, "significant"] and table.loc[row, "p"] > 0.05, row


def test_pure_error_table_against_closed_forms():
    """Pure error = the seeds' scatter about their run's mean; factor sums of squares = seeds x
    those of the run means; lack of fit = seeds x the blank columns' sums; p = F's upper tail."""
    reps = _replicates(4, 1.5, seed=3)
    table = orthogonal.anova_pure_error(orthogonal.L16, reps)
    means = reps.mean(axis=1)
    assert table.loc["Pure error", "ss"] == pytest.approx(np.sum((reps - means[:, None]) ** 2), rel=1e-10)
    by_column = {c: sum(4 * (means[orthogonal.L16[:, j] == k].mean() - means.mean()) ** 2 * 4
                        for k in range(1, 5)) for j, c in enumerate(orthogonal.COLUMNS)}
    for f in orthogonal.FACTORS:
        assert table.loc[f, "ss"] == pytest.approx(by_column[f], rel=1e-10), f
    assert table.loc["Lack of fit", "ss"] == pytest.approx(by_column["blank1"] + by_column["blank2"], rel=1e-10)
    ms_pure = table.loc["Pure error", "ss"] / 48
    assert table.loc["A", "f"] == pytest.approx(table.loc["A", "ss"] / 3 / ms_pure, rel=1e-10)
    assert table.loc["A", "p"] == pytest.approx(scipy.stats.f.sf(table.loc["A", "f"], 3, 48), rel=1e-10)


def test_pure_error_table_refuses_one_seed():
    with pytest.raises(ValueError, match="seeds >= 2"):
        orthogonal.anova_pure_error(orthogonal.L16, _replicates(1, 1.0))


def test_papers_table5_p_values_are_the_upper_tail_of_f():
    design = paper.load("table4_design")
    table = orthogonal.anova(design[list(orthogonal.COLUMNS)].to_numpy(), design["efficiency"].to_numpy())
    for f in orthogonal.FACTORS:
        assert table.loc[f, "p"] == pytest.approx(scipy.stats.f.sf(table.loc[f, "f"], 3, 6), rel=1e-10)
    assert table.loc["C", "p"] > 0.05 > table.loc["A", "p"]     # C is not significant at 0.05


# ----------------------------------------------------------------------------- optimum
def _design_frame(reps):
    s = orthogonal.settings(orthogonal.L16)
    return pd.DataFrame([{**s.iloc[i].to_dict(), "seed": k, "eta_0.6mm": reps[i, k], "eta_0.7mm": reps[i, k]}
                         for i in range(16) for k in range(reps.shape[1])])


def test_replicate_matrix_puts_the_seeds_of_each_run_in_design_order():
    reps = _replicates(3, 1.0)
    frame = _design_frame(reps).sample(frac=1.0, random_state=0)        # shuffled rows
    np.testing.assert_array_equal(np.sort(orthogonal.replicate_matrix(frame, "eta_0.7mm"), axis=1),
                                  np.sort(reps, axis=1))
    with pytest.raises(ValueError, match="unequal numbers of seeds"):
        orthogonal.replicate_matrix(frame.iloc[1:], "eta_0.7mm")


def test_bootstrap_share_of_the_optimum_falls_with_noise():
    """A alone matters (best level 3, then 4 by 2 %/s): every resample finds A3 when the seeds
    barely differ, some find A4 when they scatter by 1.5 %/s; the summary's share is the share
    of ``bootstrap_optimum``'s resamples (same generator seed) that give its optimum."""
    quiet, loud = _replicates(3, 0.01), _replicates(3, 1.5)
    assert (orthogonal.bootstrap_optimum(orthogonal.L16, quiet, resamples=500).optimum.str[:2] == "A3").all()
    boot = orthogonal.bootstrap_optimum(orthogonal.L16, loud, resamples=500)
    assert 0.5 < (boot.optimum.str[:2] == "A3").mean() < 1.0
    summary = study.orthogonal_summary(_design_frame(loud), 0.7e-3, resamples=500)
    assert summary["optimum"].startswith("A3") and summary["seeds"] == 3
    assert summary["optimum_share_pct"] == pytest.approx(100.0 * (boot.optimum == summary["optimum"]).mean())
    assert summary["order_share_pct"] == pytest.approx(100.0 * (boot.order == summary["order"]).mean())


def test_scale_argument_uses_the_papers_numbers():
    s = study.scale_argument({"residence": [1.0, 2.0], "process": [6.3, 7.4]})
    assert s["paper_eta_min"] == pytest.approx(42.239) and s["paper_t_max_s"] == pytest.approx(100 / 42.239)
    assert s["paper_t_max_s"] < 2.4 and s["paper_feed_s"] == pytest.approx(10000 / 1666)
    assert (s["residence_t_min_s"], s["process_t_max_s"]) == (1.0, 7.4)


def test_headline_has_the_papers_claims_and_one_column_per_reading():
    rng = np.random.default_rng(5)
    sweeps = {(r, f): _sweep_frame(f, 3, 0.01, rng) for r in ("residence", "process") for f in CASES}
    designs = {r: _design_frame(_replicates(3, 1.0)) for r in ("residence", "process")}
    peaks = study.peak_table(sweeps, resamples=2)
    orth = study.orthogonal_table(designs, resamples=20)
    head = study.headline(peaks, orth, {r: study.anovas(designs[r]) for r in designs})
    assert list(head.columns) == ["paper", "this project, t = residence (default)",
                                  "this project, t = process (former)"]
    assert head.loc["optimum levels", "paper"] == "A3B3C4"
    assert head.loc["frequency optimum (Hz)", "paper"] == "20"
    assert head.loc["angle optimum (°)", "this project, t = process (former)"].startswith("0.6 mm: 3")
    assert "C no" in head.loc[head.index.str.contains("blank columns"), "paper"].item()
    assert head.loc["η range of the L16 runs (%/s)", "paper"] == "42.2–69.0"
    assert "A yes" in head.iloc[:, 1].loc[head.index.str.contains("pure error")].item()


def test_bootstrap_optimum_is_the_range_analysis_of_each_resample():
    """Each resample's optimum and order are those of ``range_analysis`` on the same draw."""
    reps = _replicates(3, 1.5, seed=4)
    boot = orthogonal.bootstrap_optimum(orthogonal.L16, reps, resamples=20, seed=9)
    pick = np.random.default_rng(9).integers(0, 3, size=(20, *reps.shape))
    for i in range(20):
        table = orthogonal.range_analysis(orthogonal.L16, np.take_along_axis(reps, pick[i], axis=1).mean(axis=1))
        assert (boot.optimum[i], boot.order[i]) == (orthogonal.optimum(table), orthogonal.order_of_importance(table))


def test_a_peak_keeps_its_interval_when_one_level_has_lost_seeds_to_unfinished_runs():
    """A sweep whose lowest level has one finished seed (the others reached the time limit,
    their η NaN) still gets a bootstrap interval from the levels with several seeds, and the
    row reports the fewest seeds of a level."""
    import numpy as np
    import pandas as pd
    from dem.study import findings, tables
    rows = []
    for f in (15.0, 20.0, 25.0, 30.0, 35.0, 40.0):
        for s in range(3):
            eta = 160.0 - 0.15 * (f - 21.0) ** 2 + 3.0 * (s - 1) + (0.7 * s if f == 25.0 else 0.0)
            if f == 15.0 and s > 0:
                eta = np.nan
            rows.append({"frequency_hz": f, "amplitude_mm": 2.0, "angle_deg": 45.0, "seed": s, "finished": bool(np.isfinite(eta)),
                         tables.eta_column(0.6e-3): eta, tables.eta_column(0.7e-3): eta})
    row = findings.peak_row("frequency", pd.DataFrame(rows), 0.6e-3, resamples=40)
    assert row["seeds"] == 1 and np.isfinite(row["lo"]) and row["lo"] <= row["peak"] <= row["hi"]
