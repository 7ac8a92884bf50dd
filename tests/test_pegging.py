"""The end rule's reading of pegging (dem.screening.outcome): a run whose remnant has stopped
leaving gets an η, with t over the particles that left and the pegged mass fed but in no
product; a run still losing particles at its time limit has none. On hand-made datasets of
known masses, on a shipped run that pegs and on a shipped run cut short while it still worked."""
import numpy as np
import pytest
import xarray as xr

from dem.banana.sieving import (OVERSIZE, READINGS, STALL_SECONDS, UNDERSIZE, efficiency, outcome,
                                retained_share, sieving_time, unfinished, with_outcome)
from dem.study import campaign, robustness

ON_SCREEN = 0


def _run(exit_time, end, fate, finished=0):
    """Four particles, 0.5/0.65/0.8/1.0 mm, masses 1, 2, 3, 4 (kg), released at 0 and landed
    at 0.5 s, with their ``exit_time`` (NaN: on the screen) and ``fate``; the run ended at
    ``end`` s. Its stored η and t are NaN, as an unfinished run's file has them."""
    d = np.array([0.5, 0.65, 0.8, 1.0]) * 1e-3
    return xr.Dataset({
        "diameter": ("particle", d), "mass": ("particle", np.array([1.0, 2.0, 3.0, 4.0])),
        "fate": ("particle", np.array(fate)), "release_time": ("particle", np.zeros(4)),
        "landing_time": ("particle", np.full(4, 0.5)), "exit_time": ("particle", np.array(exit_time, float)),
        "efficiency": (("reading", "cut_size"), np.full((2, 2), np.nan)),
        "sieving_time": ("reading", np.full(2, np.nan))},
        coords={"time": [0.0, end], "reading": list(READINGS), "cut_size": [0.6e-3, 0.7e-3]},
        attrs={"finished": finished})


def test_a_pegged_run_has_eta_over_the_particles_that_left():
    """Particle 1 (0.65 mm, 2 kg) is pegged; the others left at 2.5, 3.5 and 4.5 s, and the run
    hit its 12 s limit. t = (1·2 + 3·3 + 4·4) / (1 + 3 + 4) = 27/8 s over those that left; at
    0.7 mm M_S1/M_S2 = 1/3 (the pegged fine counts in the feed), M_L1/M_L2 = 3/7, so
    η = (1/3 − 3/7) × 100 / (27/8); the retained share is 2/10 = 20 %."""
    ds = with_outcome(_run([2.5, np.nan, 3.5, 4.5], 12.0, [UNDERSIZE, ON_SCREEN, UNDERSIZE, OVERSIZE]))
    assert outcome(ds) == ds.attrs["outcome"] == "pegged"
    assert sieving_time(ds) == pytest.approx(27 / 8, rel=1e-12)
    assert sieving_time(ds, "process") == pytest.approx(4.5, rel=1e-12)    # until the last particle left
    assert efficiency(ds, 0.7e-3) == pytest.approx((1 / 3 - 3 / 7) * 100 / (27 / 8), rel=1e-12)
    assert float(ds.efficiency.sel(reading="residence", cut_size=0.7e-3)) == pytest.approx(efficiency(ds, 0.7e-3))
    assert float(ds.retained_share) == pytest.approx(20.0) and unfinished(ds) is None


def test_a_run_still_leaving_at_its_limit_has_no_eta():
    """The last particle left 0.5 s before the end, less than STALL_SECONDS: unfinished."""
    ds = with_outcome(_run([2.5, np.nan, 3.5, 11.5], 12.0, [UNDERSIZE, ON_SCREEN, UNDERSIZE, OVERSIZE]))
    assert STALL_SECONDS > 0.5
    assert outcome(ds) == "unfinished" and np.isnan(float(ds.efficiency[0, 0]))
    with pytest.warns(UserWarning, match="still on the screen and leaving"):
        assert np.isnan(sieving_time(ds))


def test_a_finished_run_keeps_its_reading():
    """A run its end rule finished: the particle still on it counts to the end (12 s)."""
    ds = _run([2.5, np.nan, 3.5, 4.5], 12.0, [UNDERSIZE, ON_SCREEN, UNDERSIZE, OVERSIZE], finished=1)
    assert outcome(ds) == "finished"
    assert sieving_time(ds) == pytest.approx((1 * 2 + 2 * 11.5 + 3 * 3 + 4 * 4) / 10, rel=1e-12)
    assert retained_share(ds.mass.values, ds.exit_time.values) == pytest.approx(20.0)


def test_the_shipped_paper_run_at_15_hz_pegs_and_gets_its_eta():
    """The paper-fidelity run at 15 Hz, seed 0, ended at its 12 s limit with 243 particles
    (1.33 % of the mass) on the wires since about 9 s: pegged. Its η, recomputed here by hand
    from the per-particle data (t over the particles that left), is the dataset's."""
    run = next(r for r in robustness.finer_runs("standard") if r.frequency_hz == 15.0 and r.seed == 0)
    ds = campaign.load([run])[0]
    assert not ds.attrs["finished"] and outcome(ds) == "pegged"
    left = np.isfinite(ds.exit_time.values)
    assert int((~left).sum()) == 243 and float(ds.retained_share) == pytest.approx(1.33, abs=0.005)
    m, d = ds.mass.values, ds.diameter.values
    t = np.sum(m[left] * (ds.exit_time.values[left] - ds.landing_time.values[left])) / m[left].sum()
    under, fine = ds.fate.values == UNDERSIZE, d < 0.6e-3
    eta = (m[fine & under].sum() / m[fine].sum() - m[~fine & under].sum() / m[~fine].sum()) * 100 / t
    assert float(ds.efficiency.sel(reading="residence", cut_size=0.6e-3)) == pytest.approx(eta, rel=1e-9)


def test_a_shipped_run_cut_short_while_it_works_is_unfinished():
    """A finished standard run cut at the moment half of its particles had left (its files'
    later exits erased) is still losing particles: unfinished, not pegged."""
    run = campaign.spec(22.0, 2.2, 39.0, "standard", 0)
    ds = campaign.load([run])[0]
    cut = float(np.nanmedian(ds.exit_time.values))
    exits = ds.exit_time.values.copy()
    exits[exits > cut] = np.nan
    short = ds.sel(time=ds.time <= cut).assign(exit_time=("particle", exits))
    short.attrs.update(finished=0)
    del short.attrs["outcome"]
    assert outcome(short) == "unfinished"
