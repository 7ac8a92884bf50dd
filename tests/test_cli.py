"""The command line as a user meets it: an unfinished run says so and exits non-zero, a vibration
that lifts nothing is refused unless meant, errors come under the subcommand's usage and name
the options the user typed."""
import re
import warnings

import pytest
import xarray as xr

from dem.banana import presets as scenes
from dem.faces.cli import UNFINISHED, main

SETTING = ["run", "--frequency", "20", "--amplitude", "2", "--angle", "45", "--fidelity", "quick"]


def test_an_unfinished_run_says_so_and_exits_non_zero_unless_kept(tmp_path, capsys):
    out = tmp_path / "x.nc"
    assert main([*SETTING, "--time-limit", "0.3", "--progress", "-o", str(out)]) == UNFINISHED
    err = capsys.readouterr().err
    with xr.open_dataset(out) as ds:
        on = int(ds.on_screen[-1])
        assert ds.attrs["finished"] == 0 and on > 0
    # its bar filled to the time limit, the cap, with the mass rule far from met
    last = [f for f in re.split(r"[\r\n]", err) if "%|" in f][-1]
    assert last.startswith("100%|") and ", t 0.30/0.3 s, " in last
    assert int(re.search(r"mass off (\d+)%/90%", last).group(1)) < 90
    assert (f"UNFINISHED: run 20 Hz, 2 mm, 45°, quick fidelity, seed 0 (time_limit=0.3) ended at its time "
            f"limit of 0.3 s with {on} of 150 particles") in err
    assert "η is NaN under every reading" in err and "η(0.6 mm)" not in err
    assert main([*SETTING, "--time-limit", "0.3", "--no-progress", "--keep-unfinished", "-o", str(out)]) == 0


def test_a_vibration_that_lifts_nothing_is_refused_unless_meant(tmp_path, capsys):
    message = (r"amplitude_mm = 0.0022 mm give a peak deck acceleration Γ = Aω²/g = 0.0042\d, well below 1: "
               r"the vibration cannot lift a particle off the deck. amplitude_mm is in millimetres: was it "
               r"given in metres\? If it is meant, say so: allow_weak_vibration=True")
    with pytest.raises(ValueError, match=message):
        scenes.banana_screen(22, 0.0022, 39, fidelity="quick")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        meant = scenes.banana_screen(22, 0.0022, 39, fidelity="quick", allow_weak_vibration=True)
        scenes.banana_screen(15, 1.5, 45, fidelity="quick")         # the paper's gentlest: Γ = 1.36
    assert meant.screen.motion.amplitude == pytest.approx(2.2e-6)
    # a scene said to be meant is rebuilt from its description as it was (a cached run's scene)
    assert type(meant).from_dict(meant.to_dict()).to_dict() == meant.to_dict()
    # the command line refuses it before any work, in its own words, and runs it when told
    weak = ["run", "--frequency", "22", "--amplitude", "0.0022", "--angle", "39", "--fidelity", "quick",
            "--time-limit", "0.05", "--no-progress", "--keep-unfinished", "-o", str(tmp_path / "x.nc")]
    with pytest.raises(SystemExit) as stop:
        main(weak)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and not (tmp_path / "x.nc").exists()
    assert ("error: --frequency = 22 Hz and --amplitude = 0.0022 mm give a peak deck acceleration Γ = Aω²/g = "
            "0.00429, well below 1") in err
    assert err.rstrip().endswith("--amplitude is in millimetres: was it given in metres? If it is meant, say so: "
                                 "--allow-weak-vibration.")
    assert main([*weak, "--allow-weak-vibration"]) == 0
    with xr.open_dataset(tmp_path / "x.nc") as ds:
        assert ds.attrs["time_limit"] == 0.05


@pytest.mark.parametrize("argv,message", [
    ([*SETTING, "--frequncy", "22", "-o", "x.nc"], r"unrecognized argument '--frequncy' \(did you mean --frequency\?\)"),
    (["run", "--frequency", "22", "-o", "x.nc"], r"the following arguments are required: --amplitude, --angle"),
    (["run", "--frequency", "22", "--amplitude", "2.2", "--angle", "95", "-o", "x.nc"],
     r"error: --angle = 95.0 is outside the allowed range \[0, 90\] °"),
    (["run", "--frequency", "22", "--amplitude", "2.2", "--angle", "39", "--threads", "0", "-o", "x.nc"],
     r"threads = 0; allowed: a whole number from 1 to \d+"),
])
def test_errors_come_under_the_subcommands_usage(argv, message, capsys):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.startswith("usage: python -m dem run [-h]")
    assert re.search(message, err), err
