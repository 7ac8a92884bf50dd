"""Command line: ``python -m dem run --frequency 22 --amplitude 2.2 --angle 39 -o run.nc``."""
from __future__ import annotations

import argparse
import difflib
import re
import sys
import warnings

from dem.banana.presets import FIDELITY, KNOBS, banana_screen
from dem.banana.screen_run import BAR_WORDS, run_screen
from dem.banana.sieving import READINGS, unfinished
from dem.core.io import write_run

#: exit status of a run that ended at its time limit (without --keep-unfinished)
UNFINISHED = 3
REQUIRED = ("--frequency", "--amplitude", "--angle", "--output")
#: the options of your own screen: flag → (ScreenSetup field, factor to its SI unit, type of
#: one value, several values, metavar); their help is ``KNOBS``'. Of "--panel-length", one
#: value stands for every panel
SCREEN_OPTIONS = {
    "--aperture": ("aperture", 1e-3, float, False, "MM"),
    "--wire-diameter": ("wire_diameter", 1e-3, float, False, "MM"),
    "--slopes": ("slopes_deg", 1.0, float, True, "DEG"),
    "--panel-length": ("panel_length", 1e-3, float, True, "MM"),
    "--reference-slope": ("reference_slope_deg", 1.0, float, False, "DEG"),
    "--width": ("width", 1e-3, float, False, "MM"),
    "--count": ("count", 1, int, False, "N"),
    "--rate": ("rate", 1.0, float, False, "PER_S"),
    "--size-means": ("size_means", 1e-3, float, True, "MM"),
    "--size-sd": ("size_sd", 1e-3, float, False, "MM"),
    "--cut-sizes": ("cut_sizes", 1e-3, float, True, "MM"),
}
#: the scene's names of what the options set, as the errors from the scene put them
OPTION_OF = {"allow_weak_vibration=True (--allow-weak-vibration on the command line)": "--allow-weak-vibration",
             "banana_screen: ": "", "frequency_hz": "--frequency", "amplitude_mm": "--amplitude",
             "angle_deg": "--angle", "time_limit": "--time-limit", "seed": "--seed", "fidelity": "--fidelity",
             **{field: flag for flag, (field, *_) in SCREEN_OPTIONS.items()}}


def in_options(message: str) -> str:
    """A scene error in the command line's words: each field named by the option that sets it."""
    names = (rf"(?<![\w-]){re.escape(k)}" + (r"(?!\w)" if k[-1].isalnum() else "") for k in OPTION_OF)
    return re.sub("|".join(names), lambda m: OPTION_OF[m.group(0)], message)


def _bar_help() -> str:
    """What the progress bar counts and what the words after it mean."""
    shares = ", ".join(f"{s.left_fraction:.0%} {name}" for name, s in FIDELITY.items())
    words = "; ".join(f"{w}: {meaning}" for w, meaning in BAR_WORDS.items())
    return (f"The progress bar fills toward the run's end: its preset's share of the fed mass off the "
            f"screen ({shares}), or the time limit where that comes first. After it: {words}.")


def parser() -> tuple:
    """The parser and its ``run`` subcommand's parser."""
    ap = argparse.ArgumentParser(prog="python -m dem", description="banana-screen DEM runs")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="simulate one vibration setting and write its dataset",
                       description="Simulate the banana screen at one vibration setting and write its "
                                   "run dataset (netCDF). Exits 3 when the run ends at its time limit "
                                   "with particles on the screen (the file is written all the same).",
                       epilog=_bar_help())
    r.add_argument("--frequency", type=float, help="Hz (required)")
    r.add_argument("--amplitude", type=float, help="mm (required)")
    r.add_argument("--angle", type=float, help="degrees from the reference deck (required)")
    r.add_argument("--fidelity", choices=sorted(FIDELITY), default="standard",
                   help="the preset (default: %(default)s; `quick` is a smoke test)")
    r.add_argument("--seed", type=int, default=0, help="of the feed (default: %(default)s)")
    r.add_argument("--threads", type=int, default=None,
                   help="threads of the step (default: every core; any count gives the same results)")
    r.add_argument("--time-limit", type=float, default=None,
                   help="s of simulated time before the run stops unfinished (default: the preset's)")
    r.add_argument("-o", "--output", help="netCDF file to write (required)")
    deck = r.add_argument_group("your own screen (default: the preset's; only those given change it)")
    for flag, (field, _, kind, several, metavar) in SCREEN_OPTIONS.items():
        deck.add_argument(flag, dest=field, type=kind, nargs="+" if several else None, metavar=metavar,
                          help=KNOBS[field][1])
    r.add_argument("--allow-weak-vibration", action="store_true",
                   help="run a vibration too weak to lift a particle (Γ = Aω²/g well below 1), "
                        "refused otherwise")
    r.add_argument("--keep-unfinished", action="store_true",
                   help="exit 0 for a run that ended at its time limit (its η is NaN)")
    bar = r.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="show a progress bar even when not on a terminal")
    bar.add_argument("--no-progress", dest="progress", action="store_false")
    return ap, r


def _arguments(ap, r, argv):
    """Parse; unknown flags are reported as unknown (with the closest flag), then missing ones,
    both under the subcommand's usage."""
    a, extra = ap.parse_known_args(argv)
    if extra:
        flags = [s for action in r._actions for s in action.option_strings]
        close = difflib.get_close_matches(extra[0].split("=")[0], flags, n=1)
        r.error(f"unrecognized argument {extra[0]!r}" + (f" (did you mean {close[0]}?)" if close else ""))
    missing = [f for f in REQUIRED if getattr(a, f[2:]) is None]
    if missing:
        r.error(f"the following arguments are required: {', '.join(missing)}")
    return a


def overrides(a) -> dict:
    """The ScreenSetup overrides the options ``a`` give, in SI units (none given: none)."""
    out = {} if a.time_limit is None else {"time_limit": a.time_limit}
    for flag, (field, scale, _, several, _) in SCREEN_OPTIONS.items():
        value = getattr(a, field)
        if value is None:
            continue
        if several and not (flag == "--panel-length" and len(value) == 1):
            out[field] = tuple(v * scale for v in value)
        else:
            out[field] = (value[0] if several else value) * scale
    return out


def main(argv=None) -> int:
    with warnings.catch_warnings():          # warnings as plain lines, not source excerpts
        warnings.showwarning = lambda message, *_, **__: print(f"warning: {message}", file=sys.stderr)
        return _main(argv)


def _main(argv) -> int:
    ap, r = parser()
    a = _arguments(ap, r, argv)
    try:
        scene = banana_screen(a.frequency, a.amplitude, a.angle, fidelity=a.fidelity, seed=a.seed,
                              allow_weak_vibration=a.allow_weak_vibration, **overrides(a))
    except ValueError as err:
        r.error(in_options(str(err)))
    try:
        ds = run_screen(scene, progress=a.progress, threads=a.threads)
    except ValueError as err:            # a thread count out of range
        r.error(str(err))
    write_run(ds, a.output)
    note = unfinished(ds)
    if note is not None:
        print(f"{a.output}: UNFINISHED: {note}. Written all the same; a longer "
              "--time-limit lets it finish.", file=sys.stderr)
        return 0 if a.keep_unfinished else UNFINISHED
    eta = ds["efficiency"].sel(reading=READINGS[0])
    eta = ", ".join(f"η({c * 1e3:.1f} mm) = {v:.2f} %/s" for c, v in zip(eta.cut_size.values, eta.values))
    print(f"{a.output}: {eta}; mean residence time {float(ds.sieving_time.sel(reading=READINGS[0])):.2f} s; "
          f"wall {ds.attrs['wall_seconds']:.1f} s", file=sys.stderr)
    return 0

