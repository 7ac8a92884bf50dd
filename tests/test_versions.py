"""Engine versions compared in their statistics (dem.study.versions): Welch's test per
condition as the textbook writes it, and the shipped summary of model version 2."""
import math

import numpy as np
import pandas as pd
import pytest

from dem.study import campaign, versions


def _frame(version, rows):
    """A summary frame with one condition per key of ``rows`` (η at 0.6 mm; 0.7 mm alike + 1)."""
    out = []
    for (f, a, ang), etas in rows.items():
        for seed, eta in enumerate(etas):
            out.append({"model_version": version, "fidelity": "standard", "reading": "residence",
                        "frequency_hz": f, "amplitude_mm": a, "angle_deg": ang, "seed": seed,
                        "eta_0.6mm": eta, "eta_0.7mm": eta + 1.0, "finished": True, "cpu_seconds": 1.0})
    return pd.DataFrame(out)


def test_compare_is_welchs_test_per_condition():
    """t = (m_new − m_old)/√(s²_old/n_old + s²_new/n_new), its degrees of freedom by
    Welch–Satterthwaite, p two-sided; the difference in units of √((s²_old + s²_new)/2); a
    condition with fewer than two finished seeds on a side is left out."""
    old = _frame("2", {(20.0, 2.0, 45.0): [100.0, 104.0, 96.0], (25.0, 2.0, 45.0): [90.0, 91.0, 95.0],
                       (30.0, 2.0, 45.0): [80.0, np.nan, np.nan]})
    new = _frame("3", {(20.0, 2.0, 45.0): [110.0, 112.0, 114.0], (25.0, 2.0, 45.0): [92.0, 88.0, 93.0, 90.0],
                       (30.0, 2.0, 45.0): [80.0, 81.0, 79.0]})
    table = versions.compare(old, new)
    assert len(table) == 4 and set(table.cut_size_mm) == {0.6, 0.7}
    row = table[(table.frequency_hz == 25.0) & (table.cut_size_mm == 0.6)].iloc[0]
    a, b = np.array([90.0, 91.0, 95.0]), np.array([92.0, 88.0, 93.0, 90.0])
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    t = (b.mean() - a.mean()) / math.sqrt(va + vb)
    dof = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1))
    from scipy.stats import t as student
    assert row.t == pytest.approx(t, rel=1e-12)
    assert row.p == pytest.approx(2 * student.sf(abs(t), dof), rel=1e-9)
    assert row.difference_in_sd == pytest.approx((b.mean() - a.mean()) / math.sqrt(0.5 * (a.var(ddof=1) + b.var(ddof=1))))
    counts = versions.significance_counts(table).set_index("alpha")
    far = table[table.frequency_hz == 20.0].p
    assert (far < 0.05).all() and counts.loc[0.05, "significant"] == int((table.p < 0.05).sum())
    assert counts.loc[0.01, "expected_by_chance"] == pytest.approx(0.04)


def test_the_summary_of_model_version_2_holds_every_run_of_the_standard_campaign():
    """data/versions/model2_standard.csv (kept so that version 2 stays comparable after its run
    files are gone): the 34 conditions of the paper's campaign with 3 seeds each under both
    readings of t, every run finished, and its peaks as the README's headline printed them for
    version 2 (the frequency peak at 0.7 mm 18.5 Hz, the L16 optimum A2B3C4 at 0.7 mm)."""
    table = versions.read_summary(versions.summary_path("2"))
    runs = campaign.paper_campaign("standard", (0, 1, 2))
    assert len(table) == 2 * len(runs) == 2 * 34 * 3
    assert table.finished.all() and set(table.model_version) == {"2"}
    peaks, optimum = versions.findings_of(table)
    assert peaks.loc[("residence", "frequency", 0.7), "peak"] == pytest.approx(18.54, abs=0.01)
    assert optimum.loc[("residence", 0.7), "optimum"] == "A2B3C4"


def test_the_shipped_summary_of_this_version_is_its_campaigns():
    """data/versions/model<MODEL_VERSION>_standard.csv is what ``summary`` reads from the
    shipped runs of the standard campaign (so the next version can be compared with it)."""
    shipped = versions.read_summary(versions.summary_path(versions.MODEL_VERSION))
    pd.testing.assert_frame_equal(shipped, versions.summary(), check_exact=False, rtol=1e-12)


def test_this_version_equals_the_previous_in_its_statistics():
    """Per condition and cut size, Welch's test of this version's η against the previous
    version's: every one of the 34 × 2 tests is made, and at 5 % and at 1 % no more are
    significant than chance makes likely (the binomial probability of at least that many,
    were the versions equal in their statistics, is above 0.001)."""
    old = versions.read_summary(versions.summary_path(versions.PREVIOUS))
    new = versions.read_summary(versions.summary_path(versions.MODEL_VERSION))
    head = versions.equality(old, new)
    assert (head.tests == 34 * 2).all()
    assert (head.chance_p > 1e-3).all(), head
