"""``make reproduce``: the campaign (cached), then every notebook executed with papermill.

Executed notebooks go to build/<fidelity>/; figures and tables to figures/ at the defaults
(standard fidelity, seeds 0 1 2), else to build/figures/<label>/ (``dem.faces.parameters.folder``)
or the folder given. The terminal shows what the notebooks warn of, not the kernels' chatter.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from jupyter_client.manager import AsyncKernelManager
from traitlets import default

from dem.faces import kernel, parameters, readme, status
from dem.paths import FIGURES, ROOT
from dem.study import accuracy, campaign, reproduction, robustness, seedset, versions

NOTEBOOKS = ROOT / "notebooks"
KERNEL = kernel.NAME
#: (notebook, extra parameters) in the order they run
PLAN = [("single_factor", {"factor": "frequency"}), ("single_factor", {"factor": "amplitude"}),
        ("single_factor", {"factor": "angle"}), ("screen_snapshot", {}), ("sieve_analysis", {}),
        ("validation", {"factor": "frequency"}), ("validation", {"factor": "amplitude"}),
        ("validation", {"factor": "angle"}), ("crosscode", {}), ("orthogonal", {}), ("sieving_time", {}), ("robustness", {}),
        ("accuracy_cost", {}), ("versions", {})]
DEFAULT_SEEDS = campaign.DEFAULT_SEEDS


class QuietKernelManager(AsyncKernelManager):
    """The notebooks' kernel manager: it gives the kernel CurveZMQ keys (the kernelspec
    supports them; a kernel on plain TCP warns that it is unencrypted) and shuts a finished
    kernel down without interrupting it first (a SIGINT landing while the kernel handles a
    message logs "KeyboardInterrupt caught in kernel"); the shutdown request stops it."""

    @default("transport_encryption")
    def _encrypted(self):
        return "auto"

    async def _async_interrupt_kernel(self):
        if not self.shutting_down:
            await super()._async_interrupt_kernel()


def warnings_of(notebook) -> list:
    """What the cells of an executed notebook wrote to stderr (their warnings), in order."""
    import nbformat
    nb = nbformat.read(notebook, as_version=4)
    return [o["text"] for c in nb.cells for o in c.get("outputs", ())
            if o.get("output_type") == "stream" and o.get("name") == "stderr"]


def execute(notebook: Path, out: Path, params: dict) -> Path:
    """Run ``notebook`` with papermill into ``out`` (from notebooks/), printing on stderr what
    its cells warned of; returns ``out``."""
    import papermill as pm
    pm.execute_notebook(str(notebook), str(out), parameters=params, kernel_name=KERNEL,
                        cwd=str(NOTEBOOKS), progress_bar=False, kernel_manager_class=QuietKernelManager)
    for text in warnings_of(out):
        print(f"{out.name}: {text.rstrip()}", file=sys.stderr, flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dem.faces.reproduce", description=__doc__)
    ap.add_argument("--fidelity", default="standard", choices=("quick", "standard", "paper"))
    ap.add_argument("--seeds", nargs="+", default=[str(s) for s in DEFAULT_SEEDS],
                    help="distinct whole numbers >= 0, as words or one list (0 1 2 or 0,1,2)")
    ap.add_argument("--figures-dir", type=Path, default=None,
                    help="where figures and tables go (default: figures/ at the defaults, else build/figures/<label>/)")
    ap.add_argument("--scheduler", default=None,
                    help='dask scheduler address ("tcp://host:8786") or "local"; default: local processes')
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args(argv)
    try:
        a.seeds = seedset.option(a.seeds, "--seeds")
    except ValueError as err:
        ap.error(str(err))
    t0 = time.perf_counter()
    runs = reproduction.runs(a.fidelity, a.seeds)
    done = campaign.ensure(runs, workers=a.workers, scheduler=a.scheduler)
    t1 = time.perf_counter()
    local = [p for p in status.local_runs() or () if p.parent.name == a.fidelity]
    note = f"; {len(local)} files there were computed here, not shipped (make status lists them)" if local else ""
    print(f"campaign: {done.summary()} in data/runs/{a.fidelity}/ ({t1 - t0:.0f} s){note}", flush=True)
    build = ROOT / "build" / a.fidelity
    build.mkdir(parents=True, exist_ok=True)
    common = parameters.check(fidelity=a.fidelity, seeds=a.seeds, figures_dir=a.figures_dir, scheduler=a.scheduler)
    folder = common["figures_dir"]
    print(f"figures and tables go to {folder.relative_to(ROOT) if folder.is_relative_to(ROOT) else folder}/",
          flush=True)
    common = {**common, "figures_dir": str(folder)}
    for name, extra in PLAN:
        if (name == "accuracy_cost" and a.fidelity not in accuracy.STUDIES) or \
                (name == "robustness" and a.fidelity not in robustness.STUDIES):
            continue
        if name == "versions" and not versions.summary_path(versions.PREVIOUS, a.fidelity).exists():
            continue
        suffix = f"_{extra['factor']}" if "factor" in extra else ""
        out = execute(NOTEBOOKS / f"{name}.ipynb", build / f"{name}{suffix}.ipynb", {**common, **extra})
        print(f"executed {out.relative_to(ROOT)}", flush=True)
    if folder == FIGURES and parameters.folder(**common) == FIGURES:
        readme.update()                  # the README's numbers are the standard campaign's
    print(f"make reproduce: {time.perf_counter() - t0:.0f} s in all "
          f"({time.perf_counter() - t1:.0f} s for the notebooks and the README)")


if __name__ == "__main__":
    main()
