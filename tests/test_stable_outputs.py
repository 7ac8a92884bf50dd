"""The written outputs do not carry digits the results cannot support: with every run's η moved
by a relative 1e-9 (what another CPU type does to the analysis, and more), ``make reproduce``
writes the same bytes in every table, and the figures drawn from the same rounded values.

Two copies of the project (its package, notebooks and shipped data) are reproduced at CI's
quick fidelity, seeds 0 and 1, at once: one as shipped, one with the η of every run file
multiplied by 1 + 1e-9. Real papermill runs in the project's kernel, which imports each copy's
package (PYTHONPATH goes before the checkout's own path); nothing is simulated (the runs are
shipped)."""
import os
import shutil
import subprocess
import sys

from dem.core.io import read_run, write_run
from dem.paths import DATA, ROOT
from dem.study import crosscode, reproduction

SEEDS = [0, 1]
RELATIVE = 1e-9


def _copy_project(to):
    """The package, the notebooks and the data the quick reproduction reads, under ``to``."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".*.lock", ".*.ckpt.npz")
    for part in ("dem", "notebooks"):
        shutil.copytree(ROOT / part, to / part, ignore=ignore)
    for part in ("paper", "experiment", "runs/quick", "runs/verification", "runs/standard", "runs/liggghts"):
        shutil.copytree(DATA / part, to / "data" / part, ignore=ignore)
    return to


def _perturb(root):
    """Every run file of the quick reproduction (``reproduction.runs``) and of the cross-code
    check (the runs shipped of both codes) under ``root``: η × (1 + RELATIVE), all else kept.
    Returns the two counts."""
    runs = reproduction.runs("quick", SEEDS)
    paths = [run.path(root / "data" / "runs") for run in runs]
    cross = [run.path(root / "data" / "runs") for run in crosscode.engine_runs()]
    cross += [run.path(root / "data" / "runs" / "liggghts") for run in dict.fromkeys(crosscode.liggghts_runs() + crosscode.bracket_runs())]
    cross = [p for p in cross if p.exists()]
    for path in paths + cross:
        ds = read_run(path)
        ds["efficiency"] = ds["efficiency"] * (1.0 + RELATIVE)
        write_run(ds, path)
    return len(paths), len(cross)


def _reproduce(copy):
    env = {**os.environ, "PYTHONPATH": str(copy)}
    command = [sys.executable, "-m", "dem.faces.reproduce", "--fidelity", "quick", "--seeds",
               *map(str, SEEDS), "--figures-dir", str(copy / "out")]
    return subprocess.Popen(command, cwd=copy, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_eta_moved_by_1e_9_writes_the_same_tables_and_figures(tmp_path):
    shipped, moved = _copy_project(tmp_path / "shipped"), _copy_project(tmp_path / "moved")
    quick, cross = _perturb(moved)
    assert quick == len(reproduction.runs("quick", SEEDS)) and cross >= 1
    imported = subprocess.run([sys.executable, "-c", "import dem; print(dem.__file__)"], cwd=tmp_path,
                              env={**os.environ, "PYTHONPATH": str(moved)}, capture_output=True, text=True)
    assert imported.stdout.strip() == str(moved / "dem" / "__init__.py")     # the kernel's dem is the copy's
    jobs = [_reproduce(shipped), _reproduce(moved)]
    for job in jobs:
        log = job.communicate(timeout=1500)[0]
        assert job.returncode == 0, log[-3000:]
        assert f"{quick} runs: {quick} cached" in log
    a, b = shipped / "out", moved / "out"
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    tables = [n for n in names if n.endswith((".csv", ".md"))]
    assert len(tables) >= 40 and {"fits_frequency.csv", "table5.md", "peaks.csv", "tableA1.csv"} <= set(tables)
    differ = [n for n in names if (a / n).read_bytes() != (b / n).read_bytes()]
    assert not differ, f"written differently after η moved by {RELATIVE:g}: {differ}"
