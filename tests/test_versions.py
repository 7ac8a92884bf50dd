"""Engine versions compared in their statistics (dem.study.versions): Welch's test per
condition as the textbook writes it, the equivalence test (TOST) worked by hand, the shipped
summaries of model versions 2 and this one, and this version's equivalence to the previous."""
import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from dem.study import campaign, versions
from dem.study.versions import CONDITION

import _by_hand as by_hand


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
    readings of t, every run finished; ``findings_of`` it gives the L16 optimum and order that
    numpy group-bys and argmax give (``_by_hand.l16``) and the frequency peak at 0.7 mm of an
    Eq. 11 fit made here (``_by_hand.eq11_peak``: within its grids' 1e-3 Hz)."""
    table = versions.read_summary(versions.summary_path("2"))
    conditions = {(r.frequency_hz, r.amplitude_mm, r.angle_deg) for r in campaign.paper_campaign("standard", (0, 1, 2))}
    seeds = table.groupby(["reading", *CONDITION]).seed.agg(lambda s: tuple(sorted(s)))
    assert len(conditions) == 34 and len(table) == 2 * 34 * 3
    assert set(seeds.index.droplevel("reading")) == conditions and set(seeds) == {(0, 1, 2)}
    assert table.finished.all() and set(table.model_version) == {"2"}
    peaks, optimum = versions.findings_of(table)
    residence = table[table.reading == "residence"]
    keys = residence.set_index(CONDITION + ["seed"]).index
    design = residence[keys.isin([(r.frequency_hz, r.amplitude_mm, r.angle_deg, r.seed)
                                  for r in campaign.orthogonal("standard", (0, 1, 2))])]
    want = by_hand.l16(design, "eta_0.7mm")
    assert optimum.loc[("residence", 0.7), ["optimum", "order"]].tolist() == [want["optimum"], want["order"]]
    levels, _f, a, ang = campaign.SWEEPS["frequency"]
    sweep = residence[(residence.amplitude_mm == a) & (residence.angle_deg == ang) & residence.frequency_hz.isin(levels)]
    means = sweep.groupby("frequency_hz")["eta_0.7mm"].mean()
    assert len(means) == len(levels)
    assert peaks.loc[("residence", "frequency", 0.7), "peak"] == pytest.approx(
        by_hand.eq11_peak(means.index, means.to_numpy()), abs=1e-3)


def _pegged_eta(ds, readings) -> np.ndarray:
    """η (%/s) at 0.6 and 0.7 mm of a run file that ended pegged, by hand: Eq. 10 over every
    fed particle, t over the particles that left (residence: mass-weighted from landing to
    exit; process: first release to the last exit)."""
    m, d, exit_ = ds.mass.values, ds.diameter.values, ds.exit_time.values
    left = np.isfinite(exit_)
    t = {"residence": np.sum(m[left] * (exit_[left] - ds.landing_time.values[left])) / m[left].sum(),
         "process": exit_[left].max() - ds.release_time.values.min()}
    under = ds.fate.values == 1
    share = [(m[(d < c) & under].sum() / m[d < c].sum() - m[(d >= c) & under].sum() / m[d >= c].sum()) * 100
             for c in (0.6e-3, 0.7e-3)]
    return np.array([[s / t[r] for s in share] for r in readings])


def test_the_shipped_summary_of_this_version_is_fresh_and_holds_each_run_files_eta():
    """Each η of data/versions/model<MODEL_VERSION>_standard.csv is the one stored in that
    run's file (read here with xarray, not with ``tables``; for a pegged run whose file was
    written before the pegging rule, its η worked here by hand); and, a freshness check of the
    shipped file, it is what ``summary`` reads from the shipped runs of the standard campaign
    now (so the next version can be compared with it)."""
    shipped = versions.read_summary(versions.summary_path(versions.MODEL_VERSION))
    for (f, a, ang, seed), rows in shipped.groupby([*CONDITION, "seed"]):
        with xr.open_dataset(campaign.spec(f, a, ang, "standard", seed).path()) as ds:
            stored = ds["efficiency"].sel(reading=rows.reading.to_numpy(), cut_size=[0.6e-3, 0.7e-3]).values
            if np.isnan(stored).all() and not ds.attrs["finished"]:      # written before the pegging rule
                np.testing.assert_allclose(rows[["eta_0.6mm", "eta_0.7mm"]].to_numpy(float),
                                           _pegged_eta(ds, rows.reading.to_numpy()), rtol=1e-12)
                continue
        np.testing.assert_array_equal(rows[["eta_0.6mm", "eta_0.7mm"]].to_numpy(float), stored)
    pd.testing.assert_frame_equal(shipped, versions.summary(), check_exact=False, rtol=1e-12)


def test_equivalence_is_tost_on_the_conditions_mean_difference_in_seed_sd():
    """Three conditions, 3 seeds a side, old η 100, 102, 104 (sd 2), new the same shifted by 0,
    +2 and −2 %/s at both cut sizes: per condition d = 0, 1, −1 seed sd (the two cut sizes one
    value), d̄ = 0, its sd 1, se 1/√3; the 90 % interval ±t(0.95, 2)/√3 = ±1.686 is not inside
    ±1, p_tost = P(t₂ > √3) = 0.1127; no condition's Welch p (0.288 at ±2: t = ±1.225, 4 dof)
    below 0.05/2, so 0 significant, chance_p 1."""
    from scipy.stats import t as student
    shifts = {(20.0, 2.0, 45.0): 0.0, (25.0, 2.0, 45.0): 2.0, (30.0, 2.0, 45.0): -2.0}
    old = _frame("2", {c: [100.0, 102.0, 104.0] for c in shifts})
    new = _frame("3", {c: [100.0 + s, 102.0 + s, 104.0 + s] for c, s in shifts.items()})
    got = versions.equivalence(old, new, margin=1.0, alpha=0.05)
    half = student.ppf(0.95, 2) / math.sqrt(3.0)
    assert got["conditions"] == 3 and got["mean_difference_sd"] == pytest.approx(0.0, abs=1e-12)
    assert [got["lo"], got["hi"]] == pytest.approx([-half, half], rel=1e-9) and half == pytest.approx(1.686, abs=1e-3)
    assert got["p_tost"] == pytest.approx(student.sf(math.sqrt(3.0), 2), rel=1e-9) == pytest.approx(0.1127, abs=1e-4)
    assert not got["equivalent"] and got["significant"] == 0 and got["chance_p"] == 1.0
    close = versions.equivalence(old, new, margin=2.0)
    assert close["equivalent"] and close["p_tost"] == pytest.approx(student.sf(2 * math.sqrt(3.0), 2), rel=1e-9)


def test_this_version_equals_the_previous_in_its_statistics():
    """Equivalence, judged by a criterion fixed before the data: per condition the difference
    of this version's η from the previous version's in seed sd, the two cut sizes averaged (one
    value per condition: their tests share the runs); TOST on the 34 conditions' mean with a
    margin of one seed sd (``versions.MARGIN_SD``) rejects a difference that large at 5 % (the
    90 % interval inside ±1); and beside it, Welch's tests, Bonferroni-corrected for the two cut
    sizes per condition, find no more significant conditions than chance makes likely (the
    binomial probability of at least that many of 34 at 5 % above 0.001)."""
    old = versions.read_summary(versions.summary_path(versions.PREVIOUS))
    new = versions.read_summary(versions.summary_path(versions.MODEL_VERSION))
    assert (versions.equality(old, new).tests == 34 * 2).all(), "every one of the 34 × 2 tests is made"
    found = versions.equivalence(old, new)
    assert found["conditions"] == 34 and found["margin"] == 1.0
    assert found["equivalent"] and -1.0 < found["lo"] <= found["hi"] < 1.0, found
    assert found["chance_p"] > 1e-3, found
