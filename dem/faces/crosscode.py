"""``make crosscode``: the cross-code campaign (``dem.study.crosscode``), LIGGGHTS' runs one at a
time at low priority, then this engine's; resumable run by run (a killed campaign goes on with
the runs not yet written). ``make reproduce`` only reads what this has shipped."""
from __future__ import annotations

import argparse

from dem.study import campaign, crosscode, seedset


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dem.faces.crosscode", description=__doc__)
    ap.add_argument("--code", choices=("liggghts", "engine", "both"), default="both")
    ap.add_argument("--liggghts-seeds", nargs="+", default=[str(s) for s in crosscode.run_set("liggghts").seeds],
                    help="the seeds of the run set 'liggghts' (default: %(default)s)")
    ap.add_argument("--engine-seeds", nargs="+", default=[str(s) for s in crosscode.run_set("engine").seeds],
                    help="the seeds of the run set 'engine' (default: %(default)s)")
    ap.add_argument("--centre-only", action="store_true", help="only the centre condition")
    ap.add_argument("--nice", type=int, default=19, help="niceness of the LIGGGHTS process")
    ap.add_argument("--keep-work", action="store_true", help="keep each LIGGGHTS run's folder in build/liggghts/")
    a = ap.parse_args(argv)
    try:
        a.liggghts_seeds = seedset.option(a.liggghts_seeds, "--liggghts-seeds")
        a.engine_seeds = seedset.option(a.engine_seeds, "--engine-seeds")
    except ValueError as err:
        ap.error(str(err))
    centre = lambda r: (r.frequency_hz, r.amplitude_mm, r.angle_deg) == crosscode.CENTRE  # noqa: E731
    if a.code in ("liggghts", "both"):
        runs = [r for r in crosscode.campaign_runs(a.liggghts_seeds) if centre(r) or not a.centre_only]
        done = crosscode.ensure_liggghts(runs, nice=a.nice, keep=a.keep_work)
        print(f"LIGGGHTS: {len(done)} of {len(runs)} runs cached in {crosscode.LIGGGHTS_RUNS}", flush=True)
    if a.code in ("engine", "both"):
        runs = [r for r in crosscode.engine_runs(a.engine_seeds) if centre(r) or not a.centre_only]
        campaign.ensure(runs, workers=1)
        print(f"this engine: {len(runs)} runs cached in {campaign.RUNS / crosscode.FIDELITY}", flush=True)


if __name__ == "__main__":
    main()
