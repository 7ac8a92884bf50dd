"""``make reproduce``: the campaign (cached), then every notebook executed with papermill.

Executed notebooks go to build/<fidelity>/; figures and tables to figures/.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from dem.faces import readme
from dem.paths import ROOT
from dem.study import accuracy, campaign

NOTEBOOKS = ROOT / "notebooks"
KERNEL = "banana-dem"
#: (notebook, extra parameters) in the order they run
PLAN = [("single_factor", {"factor": "frequency"}), ("single_factor", {"factor": "amplitude"}),
        ("single_factor", {"factor": "angle"}), ("screen_snapshot", {}), ("sieve_analysis", {}),
        ("validation", {"factor": "frequency"}), ("validation", {"factor": "amplitude"}),
        ("validation", {"factor": "angle"}), ("crosscode", {}), ("orthogonal", {}), ("sieving_time", {}), ("accuracy_cost", {})]
DEFAULT_SEEDS = campaign.DEFAULT_SEEDS


def execute(name: str, params: dict, build: Path) -> Path:
    """Run notebooks/<name>.ipynb with papermill into ``build``; returns the executed copy."""
    import papermill as pm
    suffix = f"_{params['factor']}" if "factor" in params else ""
    out = build / f"{name}{suffix}.ipynb"
    pm.execute_notebook(str(NOTEBOOKS / f"{name}.ipynb"), str(out), parameters=params,
                        kernel_name=KERNEL, cwd=str(NOTEBOOKS), progress_bar=False)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dem.faces.reproduce", description=__doc__)
    ap.add_argument("--fidelity", default="standard", choices=("quick", "standard", "paper"))
    ap.add_argument("--seeds", type=int, nargs="+", default=DEFAULT_SEEDS)
    ap.add_argument("--scheduler", default=None,
                    help='dask scheduler address ("tcp://host:8786") or "local"; default: local processes')
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    runs = list(dict.fromkeys(campaign.paper_campaign(a.fidelity, a.seeds) + accuracy.runs(a.fidelity)))
    campaign.ensure(runs, workers=a.workers, scheduler=a.scheduler)
    t1 = time.perf_counter()
    print(f"campaign: {len(runs)} runs cached in data/runs/{a.fidelity}/ ({t1 - t0:.0f} s)", flush=True)
    build = ROOT / "build" / a.fidelity
    build.mkdir(parents=True, exist_ok=True)
    common = {"fidelity": a.fidelity, "seeds": a.seeds, "figures_dir": str(ROOT / "figures"),
              "scheduler": a.scheduler}
    for name, extra in PLAN:
        if name == "accuracy_cost" and a.fidelity not in accuracy.STUDIES:
            continue
        out = execute(name, {**common, **extra}, build)
        print(f"executed {out.relative_to(ROOT)}", flush=True)
    if a.fidelity == "standard" and a.seeds == DEFAULT_SEEDS:
        readme.update()                  # the README's numbers are the standard campaign's
    print(f"make reproduce: {time.perf_counter() - t0:.0f} s in all "
          f"({time.perf_counter() - t1:.0f} s for the notebooks and the README)")


if __name__ == "__main__":
    main()
