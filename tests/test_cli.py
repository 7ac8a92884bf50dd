"""The command line as a user meets it: an unfinished run says so and exits non-zero, a vibration
that lifts nothing is warned about at the start, errors come under the subcommand's usage."""
import re
import warnings

import pytest
import xarray as xr

from dem.banana import presets as scenes
from dem.faces.cli import UNFINISHED, main

SETTING = ["run", "--frequency", "20", "--amplitude", "2", "--angle", "45", "--fidelity", "quick"]


def test_an_unfinished_run_says_so_and_exits_non_zero_unless_kept(tmp_path, capsys):
    out = tmp_path / "x.nc"
    assert main([*SETTING, "--time-limit", "0.3", "--no-progress", "-o", str(out)]) == UNFINISHED
    err = capsys.readouterr().err
    with xr.open_dataset(out) as ds:
        on = int(ds.on_screen[-1])
        assert ds.attrs["finished"] == 0 and on > 0
    assert (f"UNFINISHED: run 20 Hz, 2 mm, 45°, quick fidelity, seed 0 ended at its time limit of 0.3 s "
            f"with {on} of 150 particles") in err
    assert "η is NaN under every reading" in err and "η(0.6 mm)" not in err
    assert main([*SETTING, "--time-limit", "0.3", "--no-progress", "--keep-unfinished", "-o", str(out)]) == 0


def test_a_vibration_that_lifts_nothing_is_warned_about(tmp_path, capsys):
    with pytest.warns(UserWarning, match=r"amplitude_mm = 0.0022 mm give a peak deck acceleration "
                                         r"Γ = Aω²/g = 0.0042\d, well below 1.*was it given in metres\?"):
        scenes.banana_screen(22, 0.0022, 39, fidelity="quick")
    with warnings.catch_warnings():
        warnings.simplefilter("error")              # the paper's gentlest setting: Γ = 1.36
        scenes.banana_screen(15, 1.5, 45, fidelity="quick")
    # the command line prints it as one plain line before the run starts
    main(["run", "--frequency", "22", "--amplitude", "0.0022", "--angle", "39", "--fidelity", "quick",
          "--time-limit", "0.05", "--no-progress", "--keep-unfinished", "-o", str(tmp_path / "x.nc")])
    first = capsys.readouterr().err.splitlines()[0]
    assert first.startswith("warning: banana_screen: frequency_hz = 22 Hz and amplitude_mm = 0.0022 mm")


@pytest.mark.parametrize("argv,message", [
    ([*SETTING, "--frequncy", "22", "-o", "x.nc"], r"unrecognized argument '--frequncy' \(did you mean --frequency\?\)"),
    (["run", "--frequency", "22", "-o", "x.nc"], r"the following arguments are required: --amplitude, --angle"),
    (["run", "--frequency", "22", "--amplitude", "2.2", "--angle", "95", "-o", "x.nc"],
     r"angle_deg = 95.0 is outside the allowed range \[0, 90\] °"),
    (["run", "--frequency", "22", "--amplitude", "2.2", "--angle", "39", "--threads", "0", "-o", "x.nc"],
     r"threads = 0; allowed: a whole number from 1 to \d+"),
])
def test_errors_come_under_the_subcommands_usage(argv, message, capsys):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.startswith("usage: python -m dem run [-h]")
    assert re.search(message, err), err
