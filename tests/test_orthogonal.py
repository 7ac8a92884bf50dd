"""The orthogonal analysis (Tables 4 and 5) against closed forms and against the paper."""
import itertools
from decimal import ROUND_HALF_UP, Decimal

import numpy as np
import pytest
import scipy.stats

from dem.study import orthogonal, paper

# Printed numbers that do not reproduce from Table 4's published efficiencies, and why:
EXPECTED_MISMATCHES = {
    ("table4_summary", "k4", "A"),             # misprint: 62.576 printed, the runs give 62.452
    ("table4_summary", "range", "C"),          # range of rounded k: 7.421 printed, 7.420 exact
    ("table4_summary", "range", "blank2"),     # range of rounded k: 4.187 printed, 4.188 exact
    ("table5_anova", "Error", "ss"),           # double rounding: 77.9446 -> 77.945 -> 77.95
    ("table5_anova", "A", "f_critical"),       # 3.290 is F_0.10(3, 6); F_0.05(3, 6) = 4.757
    ("table5_anova", "B", "f_critical"),
    ("table5_anova", "C", "f_critical"),
    ("table5_anova", "C", "significant"),      # F_C = 4.339 < 4.757: not significant at 0.05
}


@pytest.fixture(scope="module")
def comparison():
    return orthogonal.compare_with_published().set_index(["source", "row", "column"])


@pytest.fixture(scope="module")
def published():
    table = paper.load("table4_design")
    return table[list(orthogonal.COLUMNS)].to_numpy(), table["efficiency"].to_numpy()


def test_l16_is_the_papers_column_assignment(published):
    assert orthogonal.L16.shape == (16, 5)
    np.testing.assert_array_equal(orthogonal.L16, published[0])


def test_every_level_pair_appears_once_in_every_two_columns():
    for i, j in itertools.combinations(range(5), 2):
        pairs = sorted(zip(orthogonal.L16[:, i], orthogonal.L16[:, j]))
        assert pairs == list(itertools.product(range(1, 5), repeat=2)), (i, j)


def test_settings_come_from_table3():
    assert orthogonal.LEVEL_VALUES["A"] == (18.0, 20.0, 22.0, 24.0)
    first, last = orthogonal.settings(orthogonal.L16).iloc[[0, -1]].to_numpy()
    np.testing.assert_allclose(first, [18.0, 1.8, 33.0])
    np.testing.assert_allclose(last, [24.0, 2.4, 33.0])   # run 16: A4 B4 C1


def test_only_the_known_numbers_fail_to_reproduce(comparison):
    failing = set(comparison.index[~comparison["matches"]])
    assert failing == EXPECTED_MISMATCHES
    assert comparison["matches"].sum() == len(comparison) - len(EXPECTED_MISMATCHES)


def test_order_and_optimum_reproduce(comparison):
    assert comparison.loc[("optima.json", "order_of_importance", ""), "recomputed"] == "A > B > C"
    assert comparison.loc[("optima.json", "optimum", ""), "recomputed"] == "A3B3C4"
    for parameter, value in paper.optima()["orthogonal"].items():
        assert comparison.loc[("optima.json", "orthogonal", parameter), "recomputed"] == value


def test_k4_of_a_is_a_misprint_not_a_different_dataset(published):
    summary = orthogonal.range_analysis(*published)
    assert summary.loc["k4", "A"] == pytest.approx(62.4515, abs=1e-9)
    # The printed SS_A (271.766) is 4 * sum (k_i - mean)^2 of the exact k, not of the printed ones.
    y_mean = published[1].mean()
    exact_ss = 4 * ((summary.loc[["k1", "k2", "k3", "k4"], "A"] - y_mean) ** 2).sum()
    printed = paper.load("table4_summary").set_index("statistic")
    printed_k = printed.loc[["k1", "k2", "k3", "k4"], "A"]
    assert paper.matches_printed(exact_ss, "271.766")
    assert not paper.matches_printed(4 * ((printed_k - y_mean) ** 2).sum(), "271.766")


def test_printed_ranges_are_ranges_of_the_printed_k():
    printed = paper.load("table4_summary").set_index("statistic")
    k = printed.drop(index="range")
    np.testing.assert_allclose(k.max() - k.min(), printed.loc["range"], atol=1e-9)


def test_error_ss_is_double_rounded_and_ms_uses_the_exact_ss(comparison):
    ss_error = comparison.loc[("table5_anova", "Error", "ss"), "recomputed"]
    once = Decimal(repr(ss_error)).quantize(Decimal("0.01"), ROUND_HALF_UP)
    twice = Decimal(repr(ss_error)).quantize(Decimal("0.001"), ROUND_HALF_UP).quantize(
        Decimal("0.01"), ROUND_HALF_UP)
    assert (str(once), str(twice)) == ("77.94", "77.95")
    assert paper.matches_printed(ss_error / 6, "12.991")
    assert not paper.matches_printed(77.95 / 6, "12.991")


def test_printed_f_critical_is_the_ten_percent_point(published):
    assert scipy.stats.f.ppf(0.95, 3, 6) == pytest.approx(4.757, abs=5e-4)
    assert round(scipy.stats.f.ppf(0.90, 3, 6), 2) == 3.29
    at_10 = orthogonal.anova(*published, alpha=0.10)
    at_5 = orthogonal.anova(*published, alpha=0.05)
    assert list(at_10["significant"][:3]) == [True, True, True]     # the paper's marks
    assert list(at_5["significant"][:3]) == [True, True, False]


def test_anova_of_additive_effects_gives_closed_form_sums_of_squares():
    effects = {"A": [-3.0, 1.0, 4.0, -2.0], "B": [2.0, -2.0, 0.5, -0.5],
               "C": [1.5, 0.0, -1.0, -0.5], "blank1": [0.4, -0.4, 0.2, -0.2], "blank2": [-0.3, 0.1, 0.1, 0.1]}
    y = 60.0 + sum(np.array(e)[orthogonal.L16[:, j] - 1] for j, e in enumerate(effects.values()))
    closed = {c: 4 * np.sum(np.square(e)) for c, e in effects.items()}   # each level on 4 runs
    table = orthogonal.anova(orthogonal.L16, y)
    for factor in orthogonal.FACTORS:
        assert table.loc[factor, "ss"] == pytest.approx(closed[factor], rel=1e-10)
        assert table.loc[factor, "df"] == 3
    assert table.loc["Error", "ss"] == pytest.approx(closed["blank1"] + closed["blank2"], rel=1e-10)
    assert table.loc["Error", "df"] == 6
    ms_error = (closed["blank1"] + closed["blank2"]) / 6
    assert table.loc["A", "f"] == pytest.approx(closed["A"] / 3 / ms_error, rel=1e-10)


def test_range_analysis_of_additive_effects():
    effects = [[0.0, 5.0, 1.0, 2.0], [3.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    y = sum(np.array(e)[orthogonal.L16[:, j] - 1] for j, e in enumerate(effects))
    table = orthogonal.range_analysis(orthogonal.L16[:, :3], y)
    np.testing.assert_allclose(table.loc["range"], [5.0, 3.0, 1.0])
    assert orthogonal.order_of_importance(table) == "A > B > C"
    assert orthogonal.optimum(table) == "A2B1C4"


@pytest.mark.parametrize("design, y, alpha, field", [
    (orthogonal.L16 + 1, np.ones(16), 0.05, "levels"),
    (orthogonal.L16, np.ones(15), 0.05, "y must be 16"),
    (orthogonal.L16[:, :2], np.ones(16), 0.05, "shape"),
    (orthogonal.L16, np.ones(16), 1.5, "alpha"),
])
def test_bad_input_is_refused(design, y, alpha, field):
    with pytest.raises(ValueError, match=field):
        orthogonal.anova(design, y, alpha=alpha)


def test_printed_precision_helpers():
    assert paper.printed_decimals("7.420") == 3 and paper.printed_decimals("6") == 0
    assert paper.matches_printed(8.3665, "8.366") and paper.matches_printed(8.3665, "8.367")
    assert not paper.matches_printed(7.420, "7.421")
    with pytest.raises(ValueError, match="not a printed decimal"):
        paper.printed_decimals("A > B")
    with pytest.raises(ValueError, match="table5_anova"):
        paper.load("table6")
