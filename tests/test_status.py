"""No untracked leftovers: ``make status`` tells a run computed here (a file git does not
track under data/runs/) from the shipped ones, with its setting; Lab's checkpoints are ignored."""
import shutil
import subprocess
import uuid

from dem.faces import status
from dem.paths import ROOT
from dem.study import campaign


def test_a_run_computed_here_is_listed_as_not_shipped_with_its_setting():
    shipped = campaign.spec(22.0, 2.2, 39.0, "quick", 0).path()
    folder = campaign.RUNS / f"test_status_{uuid.uuid4().hex[:8]}"
    folder.mkdir()
    try:
        shutil.copy(shipped, folder / shipped.name)
        report = status.report()
        assert f"{folder.relative_to(ROOT)}/: 0 shipped, 1 computed here (not shipped)" in report
        assert f"  not shipped: {(folder / shipped.name).relative_to(ROOT)}  22 Hz, 2.2 mm, 39°, seed 0" in report
        assert shipped not in status.local_runs()
    finally:
        shutil.rmtree(folder)
    assert "data/runs/quick/: " in report and " shipped, " in report


def test_labs_checkpoints_are_ignored():
    for path in ("notebooks/.ipynb_checkpoints/single_factor-checkpoint.ipynb",
                 "figures/.ipynb_checkpoints/x-checkpoint.ipynb"):
        assert subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT).returncode == 0, path
