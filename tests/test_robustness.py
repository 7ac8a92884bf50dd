"""The robustness study (dem.study.robustness): both grids of each sweep, the peak finder on
every run of a sweep, a peak at the end of a sweep, and the readings' table from the
shipped runs."""
import numpy as np
import pandas as pd
import pytest
import xarray as xr

from dem.paths import FIGURES
from dem.study import campaign, findings, robustness, tables
from dem.study.fits import EQUATIONS

import _by_hand as by_hand


#: the runs of each sweep on both grids at seeds 0-2: 3 a level, 6 on the amplitude sweep's line
#: (20 Hz, 45°: campaign.REPLICATED), which every amplitude level and one level of each other sweep is on
BOTH_GRIDS = {"frequency": 3 * 7 + 6, "amplitude": 6 * 9, "angle": 3 * 8 + 6}


def test_every_level_holds_both_grids_each_gap_between_two_of_table_1s_levels():
    for factor, (levels, *_fixed) in campaign.SWEEPS.items():
        runs = robustness.every_level(factor, "standard", (0, 1, 2))
        col = tables.FACTOR_COLUMNS[factor]
        got = [getattr(r, col) for r in runs]
        assert got == sorted(got) and sorted(set(got)) == sorted(set(levels) | set(robustness.GAPS[factor]))
        assert len(runs) == BOTH_GRIDS[factor]
        on_line = [r for r in runs if (r.frequency_hz, r.angle_deg) == (20.0, 45.0)]
        assert {r.seed for r in on_line} == set(range(6)) and all(r.seed < 3 for r in runs if r not in on_line)
        fixed = {c for r in runs for c in [tuple(getattr(r, k) for k in tables.FACTOR_COLUMNS.values() if k != col)]}
        assert len(fixed) == 1, "every run at the sweep's fixed values"
        for g in robustness.GAPS[factor]:
            assert min(levels) < g < max(levels) and g not in levels


def _frame(factor, eta_of, seeds=(0, 1, 2), extra=()):
    """An ``efficiencies`` frame of the sweep of ``factor`` on Table 1's levels and ``extra``,
    η = eta_of(level) + a seed offset of ±1 %/s at both cut sizes."""
    levels, *fixed = campaign.SWEEPS[factor]
    col = tables.FACTOR_COLUMNS[factor]
    rows = []
    for x in sorted(set(levels) | set(extra)):
        for s in seeds:
            row = dict(zip(tables.FACTOR_COLUMNS.values(), fixed))
            row.update({col: x, "seed": s, "finished": True, "outcome": "finished", "retained_pct": 0.5})
            for c in (0.6e-3, 0.7e-3):
                row[tables.eta_column(c)] = eta_of(x) + (s - 1.0)
            rows.append(row)
    return pd.DataFrame(rows)


def test_the_peak_finder_uses_every_run_of_a_sweep_both_grids():
    """Eq. 11 with its peak at 18 Hz (3/p) on Table 1's levels, the seeds ±1 %/s about it: the
    tolerance is the noise's, the bootstrap interval of the peak, which holds 18 Hz (the fit to
    the exact means is exact only to the fitter's convergence on this nearly degenerate family,
    0.02 Hz here; and within the former 0.3 Hz). Two added levels, whose η lies 10 %/s above the
    curve at 17.5 and below it at 22.5, move the peak to lower frequency beyond the noise, the
    8-level interval wholly below the 6-level one: the peak is fitted to all 8 levels."""
    curve = lambda f: EQUATIONS["frequency"].basis(np.atleast_1d(f), 0.1) @ np.array([0.0, 0.0, 0.0, 1.0])  # noqa: E731
    scale = 150.0 / float(curve(30.0)[0])       # f³ e^(-0.1 f): highest at 30 Hz
    shifted = lambda f: scale * float(curve(f * 30.0 / 18.0)[0])  # noqa: E731  (its peak at 18 Hz)
    paper_grid = findings.peak_row("frequency", _frame("frequency", shifted), 0.7e-3)
    assert paper_grid["levels"] == 6 and paper_grid["lo"] <= 18.0 <= paper_grid["hi"], paper_grid
    assert paper_grid["peak"] == pytest.approx(18.0, abs=0.3)
    bumped = lambda f: shifted(f) + {17.5: 10.0, 22.5: -10.0}.get(f, 0.0)  # noqa: E731
    both = findings.peak_row("frequency", _frame("frequency", bumped, extra=robustness.GAPS["frequency"]), 0.7e-3)
    assert both["levels"] == 8 and both["interior"]
    assert both["lo"] <= both["peak"] <= both["hi"] < paper_grid["lo"], (both, paper_grid)


def test_a_peak_at_the_end_of_a_sweep_is_not_called_interior():
    """η falling over the whole angle sweep: the highest point of the fit is its first level,
    and the row says it is no interior peak (in the fit and in every bootstrap resample)."""
    row = findings.peak_row("angle", _frame("angle", lambda a: 200.0 - 2.0 * a), 0.6e-3)
    assert not row["interior"] and row["peak"] == pytest.approx(25.0)
    assert row["interior_share_pct"] == 0.0


def _l16_of_runs(runs, cut_size):
    """``_by_hand.l16`` of the η (residence reading) stored in each run file at ``cut_size`` (m)."""
    rows = []
    for run in runs:
        with xr.open_dataset(run.path()) as ds:
            eta = float(ds["efficiency"].sel(reading="residence", cut_size=cut_size))
        rows.append({"frequency_hz": run.frequency_hz, "amplitude_mm": run.amplitude_mm, "angle_deg": run.angle_deg,
                     "eta": eta})
    return by_hand.l16(pd.DataFrame(rows), "eta")


def test_the_readings_table_is_the_shipped_runs():
    """Each reading's L16 optimum, setting, factor order and η range, computed here from the run
    files by numpy group-bys and argmax (``_by_hand.l16``, not the study's code), are those of
    ``readings_table`` and of the shipped figures/readings.csv (η at its 4 printed digits); the
    default reading's runs are Table 4's design at the campaign's seeds (else the campaign's row
    comes last)."""
    shipped = pd.read_csv(FIGURES / "readings.csv").set_index(["reading", "cut_size_mm"])
    table = robustness.readings_table("standard")
    seeds = robustness.study("standard").reading_seeds
    designs = dict(robustness.reading_runs("standard"))
    if tuple(seeds) == tuple(campaign.DEFAULT_SEEDS):
        assert designs["default"] == campaign.orthogonal("standard", campaign.DEFAULT_SEEDS)
    else:
        designs[robustness.CAMPAIGN_ROW] = campaign.orthogonal("standard", campaign.DEFAULT_SEEDS)
    assert list(shipped.index.unique("reading")) == list(table.index.unique("reading")) == list(designs)
    for name, runs in designs.items():
        for c in (0.6e-3, 0.7e-3):
            want = _l16_of_runs(runs, c)
            for got, digits in ((table.loc[(name, round(c * 1e3, 3))], 1e-12), (shipped.loc[(name, round(c * 1e3, 3))], 5e-4)):
                assert [got.seeds, got.optimum, got.order, got.setting] == \
                    [want["seeds"], want["optimum"], want["order"], want["setting"]], (name, c)
                assert [got.eta_min, got.eta_max] == pytest.approx([want["eta_min"], want["eta_max"]], rel=digits)
