"""The readings of Eq. 10's t: residence (the default) and process (the former one), on a
hand-made run dataset with known times and on a small real run."""
import json

import numpy as np
import pytest
import xarray as xr

import dem
from dem.banana.sieving import OVERSIZE, READINGS, UNDERSIZE, efficiency, sieving_time
from dem.faces import parameters
from dem.study import tables as analysis, campaign

# Four particles (kg, s): released at 0.1, 0.2, 0.3, 0.4; the first two land 0.2 s after
# release and leave (undersize at 1.0, oversize at 2.5), the third falls through untouched
# (it "lands" when it leaves, at 0.5), the fourth lands at 0.6 and is still on the screen
# when the run ends at 3.0 (it counts to the end). Diameters 0.5, 1.0, 0.5, 1.0 mm.
MASS = np.array([1.0, 2.0, 3.0, 4.0])
RELEASE = np.array([0.1, 0.2, 0.3, 0.4])
LANDING = np.array([0.3, 0.4, 0.5, 0.6])
EXIT = np.array([1.0, 2.5, 0.5, np.nan])
FATE = np.array([UNDERSIZE, OVERSIZE, UNDERSIZE, 0])
END = 3.0
# residence: mass-weighted mean of (exit or end) - landing
RESIDENCE = (1 * 0.7 + 2 * 2.1 + 3 * 0.0 + 4 * 2.4) / 10
PROCESS = END - 0.1


def hand_made(finished=True, **kwargs):
    """A run dataset with the variables Eq. 10 reads, for a run at 22 Hz, 2.2 mm, 39°."""
    origin = {"kwargs": {"frequency_hz": 22.0, "amplitude_mm": 2.2, "angle_deg": 39.0,
                         "fidelity": "quick", "seed": 7}}
    return xr.Dataset(
        {"mass": ("particle", MASS), "release_time": ("particle", RELEASE),
         "landing_time": ("particle", kwargs.get("landing", LANDING)), "exit_time": ("particle", EXIT),
         "fate": ("particle", FATE), "diameter": ("particle", [0.5e-3, 1.0e-3, 0.5e-3, 1.0e-3]),
         "on_screen": ("time", [0, 2, 1])},
        coords={"time": [0.0, 1.5, END]},
        attrs={"finished": int(finished), "scene": json.dumps({"origin": origin})})


def test_residence_reading_is_the_hand_computed_mean_residence_time():
    assert sieving_time(hand_made()) == pytest.approx(RESIDENCE, rel=1e-12)
    assert sieving_time(hand_made(), "residence") == sieving_time(hand_made())


def test_residence_reading_counts_from_first_contact_not_release():
    later = hand_made(landing=LANDING + np.array([0.1, 0.0, 0.0, 0.0]))
    assert sieving_time(later) == pytest.approx(RESIDENCE - 1 * 0.1 / 10, rel=1e-12)


def test_process_reading_is_end_time_minus_first_release():
    assert sieving_time(hand_made(), "process") == pytest.approx(PROCESS, rel=1e-12)


def test_efficiency_divides_the_separation_by_the_chosen_t():
    # cut 0.7 mm: fine = particles 0, 2 (both undersize: 100 %), coarse = 1, 3 (none: 0 %)
    for reading, t in (("residence", RESIDENCE), ("process", PROCESS)):
        assert efficiency(hand_made(), 0.7e-3, reading) == pytest.approx(100.0 / t, rel=1e-12)
    assert efficiency(hand_made(), 0.7e-3) == efficiency(hand_made(), 0.7e-3, "residence")


def test_unknown_reading_is_refused_with_the_allowed_ones():
    with pytest.raises(ValueError, match="allowed: residence, process"):
        sieving_time(hand_made(), "feed")
    with pytest.raises(ValueError, match="reading = 'feed'.*allowed: residence, process"):
        parameters.check(reading="feed")


@pytest.mark.parametrize("reading", READINGS)
def test_unfinished_run_gives_nan_with_a_warning_naming_the_run(reading):
    with pytest.warns(UserWarning, match=r"run 22 Hz, 2.2 mm, 39°, quick fidelity, seed 7 ended at its time limit"):
        assert np.isnan(sieving_time(hand_made(finished=False), reading))
    with pytest.warns(UserWarning, match="seed 7"):
        assert np.isnan(efficiency(hand_made(finished=False), 0.7e-3, reading))


@pytest.fixture(scope="module")
def small_run():
    """A small quick run (30 particles, 1.5 s) at the paper's optimum."""
    return dem.run(dem.scenes.banana_screen(22, 2.2, 39, fidelity="quick", count=30, time_limit=1.5))


def test_landing_lies_between_release_and_exit_for_every_particle_that_left(small_run):
    left = np.isin(small_run.fate.values, (UNDERSIZE, OVERSIZE))
    assert left.sum() >= 10
    release, landing, exit_ = (small_run[v].values[left] for v in ("release_time", "landing_time", "exit_time"))
    assert np.all(np.isfinite(landing))
    assert np.all(landing >= release) and np.all(landing <= exit_)
    assert np.any(landing > release)      # it is a contact time, not the release time again
    assert small_run.landing_time.attrs["units"] == "s"


def test_run_dataset_carries_eta_under_every_reading(small_run):
    assert list(small_run.reading.values) == list(READINGS)
    assert small_run.efficiency.dims == ("reading", "cut_size")
    if not small_run.attrs["finished"]:
        pytest.skip("the small run did not finish within its time limit")
    for reading in READINGS:
        for c in small_run.cut_size.values:
            assert efficiency(small_run, float(c), reading) == pytest.approx(
                float(small_run.efficiency.sel(reading=reading, cut_size=c)), rel=1e-12)
    end, first = float(small_run.time[-1]), float(np.min(small_run.release_time))
    assert sieving_time(small_run, "process") == pytest.approx(end - first, rel=1e-12)


def test_efficiencies_table_reads_the_chosen_reading():
    run = campaign.spec(22.0, 2.2, 39.0, "quick", 7)
    ds = hand_made().assign(efficiency=(("reading", "cut_size"), [[1.0, 2.0], [3.0, 4.0]]))
    ds = ds.assign_coords(reading=list(READINGS), cut_size=[0.6e-3, 0.7e-3])
    for reading, etas in zip(READINGS, ([1.0, 2.0], [3.0, 4.0])):
        row = analysis.efficiencies([run], [ds], reading).iloc[0]
        assert [row["eta_0.6mm"], row["eta_0.7mm"]] == etas
        assert row["sieving_time_s"] == pytest.approx(RESIDENCE if reading == "residence" else PROCESS)
        assert row["seed"] == 7 and row["finished"]
