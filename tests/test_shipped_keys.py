"""The keys of the shipped runs stay what they were: every run ``make reproduce`` reads at the
standard fidelity (seeds 0-2) and at CI's quick one (seeds 0, 1) finds its file in data/runs/,
so a change to the scene builder (a new ScreenSetup knob) that moved ``scene.to_dict()`` of a
default call shows here as missing files. The replicated line's extra seeds
(``campaign.replicated_seeds``: 3-5, and 2-3 at quick) are left out: a campaign is computing them."""
import pytest

from dem.study import reproduction


@pytest.mark.parametrize("fidelity,seeds,at_least", [("standard", [0, 1, 2], 290), ("quick", [0, 1], 147)])
def test_every_run_of_make_reproduce_at_its_seeds_has_its_shipped_file(fidelity, seeds, at_least):
    runs = [r for r in reproduction.runs(fidelity, seeds) if r.seed in seeds]
    missing = [r for r in runs if not r.path().exists()]
    assert len(runs) >= at_least and not missing, f"{len(missing)} of {len(runs)} runs have no file, e.g. {missing[:2]}"
