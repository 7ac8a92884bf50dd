"""The accuracy–cost study: its design, its verification sweep against theory, its statistics."""
from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest

from dem.banana.presets import FIDELITY, setup_for
from dem.study import accuracy, verification


@pytest.mark.parametrize("fidelity", list(accuracy.STUDIES))
def test_each_reduction_changes_one_knob_of_the_reference(fidelity):
    """A reduction's cost and error are those of one knob: its run differs from the
    reference in exactly one ScreenSetup field, and that field is the reduction's."""
    s = accuracy.study(fidelity)
    ref = asdict(s.reference_setup())
    for red in s.reductions:
        changed = {k for k, v in asdict(setup_for(fidelity, **{**s.reference, **red})).items() if v != ref[k]}
        if "width" in red and red.get("count") is None:
            changed -= {"count"}       # count follows the width unless set (the same feed per width)
        assert changed == set(red), f"{red} changes {changed}"


@pytest.mark.parametrize("preset", list(FIDELITY))
def test_preset_overrides_rebuild_the_preset(preset):
    """The overrides that place a preset in the study turn the study's base preset into it."""
    for base in accuracy.STUDIES:
        assert setup_for(base, **accuracy.preset_overrides(preset, base)) == FIDELITY[preset]


def test_pareto_front():
    """Of (cost, error) points, exactly those no other point beats in both are on the front."""
    cost = [1, 2, 3, 4, 2, 5]
    error = [9, 5, 6, 1, 5, 1]
    assert accuracy.pareto(cost, error).tolist() == [True, True, False, True, True, False]


def test_range_threshold_is_exceeded_by_noise_alone_five_percent_of_the_time():
    """The range of 4 means of n draws of N(0, sd²) exceeds range_threshold with probability
    α = 0.05 (sampled, 200 000 designs)."""
    rng = np.random.default_rng(3)
    sd, n = 0.7, 4
    ranges = np.ptp(rng.normal(0, sd, (200_000, 4, n)).mean(axis=2), axis=1)
    assert np.mean(ranges > accuracy.range_threshold(sd, n)) == pytest.approx(0.05, abs=0.003)


def test_verification_sweep_converges_to_hertz_theory():
    """At dt = 0.05 T_R the measured restitution (phase mean), contact duration and peak
    overlap are within 0.5 % of e and of the Hertz solution, and the elastic gas keeps its
    energy to 1e-3; at 0.8 T_R every one of these errors is larger than at 0.05 T_R."""
    fine, coarse = verification.measure(0.05), verification.measure(0.8)
    assert fine["note"] == "" and coarse["note"] == ""
    assert fine["restitution_error"] < 0.005
    assert fine["duration_error"] < 0.005 and fine["overlap_error"] < 0.005
    assert fine["energy_drift"] < 1e-3
    for key in ("restitution_error", "restitution_worst", "duration_error", "overlap_error", "energy_drift"):
        assert coarse[key] > fine[key], key
    assert coarse["steps_per_contact"] == pytest.approx(fine["steps_per_contact"] / 16)
