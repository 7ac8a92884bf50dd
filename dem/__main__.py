"""Command line: ``python -m dem run --frequency 22 --amplitude 2.2 --angle 39 -o run.nc``."""
from __future__ import annotations

import argparse
import sys

from .io import write_run
from .products import run_screen
from .scenes import FIDELITY, banana_screen
from .screening import CUT_SIZES, READINGS


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dem", description="banana-screen DEM runs")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="simulate one vibration setting and write its dataset")
    r.add_argument("--frequency", type=float, required=True, help="Hz")
    r.add_argument("--amplitude", type=float, required=True, help="mm")
    r.add_argument("--angle", type=float, required=True, help="degrees from the reference deck")
    r.add_argument("--fidelity", choices=sorted(FIDELITY), default="standard")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("-o", "--output", required=True, help="netCDF file to write")
    bar = r.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="show a progress bar even when not on a terminal")
    bar.add_argument("--no-progress", dest="progress", action="store_false")
    a = ap.parse_args(argv)
    try:
        scene = banana_screen(a.frequency, a.amplitude, a.angle, fidelity=a.fidelity, seed=a.seed)
    except ValueError as err:
        ap.error(str(err))
    ds = run_screen(scene, progress=a.progress)
    write_run(ds, a.output)
    eta = ds["efficiency"].sel(reading=READINGS[0]).values
    eta = ", ".join(f"η({c * 1e3:.1f} mm) = {v:.2f} %/s" for c, v in zip(CUT_SIZES, eta))
    print(f"{a.output}: {eta}; mean residence time {float(ds.sieving_time.sel(reading=READINGS[0])):.2f} s; "
          f"wall {ds.attrs['wall_seconds']:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
