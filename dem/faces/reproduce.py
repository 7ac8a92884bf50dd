"""``make reproduce``: the campaign (cached), then every notebook executed with papermill.

Executed notebooks go to build/<fidelity>/; figures and tables to figures/ at the defaults
(standard fidelity, seeds 0 1 2), else to build/figures/<label>/ (``dem.faces.parameters.folder``)
or the folder given. The terminal shows what the notebooks warn of, each warning once in a block
at the end, not the kernels' chatter.
"""
from __future__ import annotations

import argparse
import os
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
        ("accuracy_cost", {}), ("optimum", {}), ("versions", {})]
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


#: starts of a notebook's kernel before one that dies at its start is an error: jupyter_client
#: picks a kernel's ports by binding and releasing them, so a kernel another process starts at
#: the same moment can take one of them first, and this one dies before it answers (papermill
#: issue 511); no cell has run then, and the notebook starts again on new ports
KERNEL_STARTS = 3
DIED_AT_START = "Kernel died before replying to kernel_info"


def execute(notebook: Path, out: Path, params: dict, manager=QuietKernelManager) -> list:
    """Run ``notebook`` with papermill into ``out`` (from notebooks/), its kernel started by
    ``manager`` (up to KERNEL_STARTS times where it dies at its start); returns what its cells
    warned of (``warnings_of``)."""
    import papermill as pm
    for start in range(1, KERNEL_STARTS + 1):
        try:
            pm.execute_notebook(str(notebook), str(out), parameters=params, kernel_name=KERNEL,
                                cwd=str(NOTEBOOKS), progress_bar=False, kernel_manager_class=manager)
            break
        except RuntimeError as err:
            if DIED_AT_START not in str(err) or start == KERNEL_STARTS:
                raise
    return warnings_of(out)


def warning_block(said: dict) -> str:
    """The notebooks' warnings, each once (its text without the source line Python prints
    under a warning), with the notebooks that gave it: ``said`` maps notebook name → texts."""
    seen = {}
    for name, texts in said.items():
        for text in texts:
            for line in text.splitlines():
                if "Warning:" not in line:
                    continue
                message = line.split("Warning:", 1)[1].strip()
                seen.setdefault(message, []).append(name)
    if not seen:
        return "warnings: none"
    lines = [f"warnings ({len(seen)}, each once):"]
    lines += [f"- {message} [{', '.join(dict.fromkeys(names))}]" for message, names in seen.items()]
    return "\n".join(lines)


def plan(fidelity: str) -> list:
    """``PLAN``'s notebooks that have something to show at ``fidelity``: (notebook, its extra
    parameters, the executed copy's name)."""
    out = []
    for name, extra in PLAN:
        if (name == "accuracy_cost" and fidelity not in accuracy.STUDIES) or \
                (name == "robustness" and fidelity not in robustness.STUDIES) or \
                (name == "optimum" and fidelity not in reproduction.SURFACE_AT) or \
                (name == "versions" and not versions.summary_path(versions.PREVIOUS, fidelity).exists()):
            continue
        out.append((name, extra, f"{name}{'_' + extra['factor'] if 'factor' in extra else ''}.ipynb"))
    return out


def execute_all(notebooks: list, build: Path, common: dict, workers: int) -> dict:
    """Execute the ``plan``'s ``notebooks`` into ``build``, ``workers`` at a time (each in a
    kernel of its own: none reads another's products), saying each one as it is done; returns
    executed copy's name → what its cells warned of, in the plan's order."""
    from concurrent.futures import ThreadPoolExecutor
    said = {}

    def one(item):
        name, extra, copy = item
        found = execute(NOTEBOOKS / f"{name}.ipynb", build / copy, {**common, **extra})
        out = build / copy
        print(f"executed {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}", flush=True)
        return found

    with ThreadPoolExecutor(max(1, workers)) as pool:
        for (_, _, copy), found in zip(notebooks, pool.map(one, notebooks)):
            said[copy] = found
    return said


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
    placed = campaign.ensure(reproduction.placed_runs(a.fidelity, a.seeds), workers=a.workers, scheduler=a.scheduler)
    t1 = time.perf_counter()
    local = [p for p in status.local_runs() or () if p.parent.name == a.fidelity]
    note = f"; {len(local)} files there were computed here, not shipped (make status lists them)" if local else ""
    print(f"campaign: {done.summary()}, and {placed.summary()} where they decide, in data/runs/{a.fidelity}/ "
          f"({t1 - t0:.0f} s){note}", flush=True)
    build = ROOT / "build" / a.fidelity
    build.mkdir(parents=True, exist_ok=True)
    common = parameters.check(fidelity=a.fidelity, seeds=a.seeds, figures_dir=a.figures_dir, scheduler=a.scheduler)
    folder = common["figures_dir"]
    print(f"figures and tables go to {folder.relative_to(ROOT) if folder.is_relative_to(ROOT) else folder}/",
          flush=True)
    common = {**common, "figures_dir": str(folder)}
    said = execute_all(plan(a.fidelity), build, common, a.workers or os.cpu_count() or 1)
    if folder == FIGURES and parameters.folder(**common) == FIGURES:
        readme.update()                  # the README's numbers are the standard campaign's
    print(warning_block(said), file=sys.stderr, flush=True)
    print(f"make reproduce: {time.perf_counter() - t0:.0f} s in all "
          f"({time.perf_counter() - t1:.0f} s for the notebooks and the README)")


if __name__ == "__main__":
    main()
