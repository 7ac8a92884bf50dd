"""The written outputs do not carry digits the results cannot support: with every run's clock
stretched by a relative 1e-9 (what another CPU type does to the analysis, and more), ``make
reproduce`` writes the same bytes in every table, and the figures drawn from the same rounded
values.

Two copies of the project (its package, notebooks and shipped data) are reproduced at CI's
quick fidelity, seeds 0 and 1, at once: one as shipped, one with every run file ``_moved``:
its times (s) × (1 + 1e-9) and its stored η ÷ (1 + 1e-9), so that η moves alike where it is
read (the quick tables) and where it is recomputed from the particles' times (the cross-code
outputs, and every sieving time t). Real papermill runs in the project's kernel, which imports
each copy's package (PYTHONPATH goes before the checkout's own path); nothing is simulated (the
runs are shipped)."""
import os
import shutil
import subprocess
import sys

import pytest

from dem.core.io import read_run, write_run
from dem.paths import DATA, ROOT
from dem.study import crosscode, reproduction, tables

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
        write_run(_moved(read_run(path)), path)
    return len(paths), len(cross)


def _moved(ds):
    """A run dataset with its clock stretched: every variable and coordinate in s × (1 +
    RELATIVE), the stored η ÷ (1 + RELATIVE) (η = E/t), all else kept."""
    out = ds.copy()
    for name in [n for n, v in ds.variables.items() if v.attrs.get("units") == "s"]:
        moved = ds[name].copy(data=ds[name].values * (1.0 + RELATIVE))
        out = out.assign_coords({name: moved}) if name in ds.coords else out.assign({name: moved})
    out["efficiency"] = ds["efficiency"] / (1.0 + RELATIVE)
    return out


def test_a_moved_run_moves_what_every_output_reads_by_the_relative_step():
    """What the quick tables read (the stored η, ``tables.efficiencies``' t) and what the
    cross-code outputs recompute (``crosscode.summary``'s η and t, the friction check's unpegged
    residence) each move by 1e-9 relative (within 1e-12, rounding) in a ``_moved`` run: neither
    half of the stability check is left unperturbed."""
    run = crosscode.engine_runs()[0]
    ds = read_run(run.path())
    moved = _moved(ds)

    def change(a, b):
        return abs(b / a - 1.0)

    for reading in ("residence", "process"):
        a, b = (tables.efficiencies([run], [x], reading).iloc[0] for x in (ds, moved))
        assert change(a["eta_0.7mm"], b["eta_0.7mm"]) == pytest.approx(RELATIVE, abs=1e-12)
        assert change(a.sieving_time_s, b.sieving_time_s) == pytest.approx(RELATIVE, abs=1e-12)
    a, b = crosscode.summary(ds), crosscode.summary(moved)
    for q in ("eta_0.6", "eta_0.7", "residence_s"):
        assert change(a[q], b[q]) == pytest.approx(RELATIVE, abs=1e-12), q
    cap = 0.865e-3
    assert change(crosscode.unpegged_residence(ds, cap), crosscode.unpegged_residence(moved, cap)) == \
        pytest.approx(RELATIVE, abs=1e-12)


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
    assert not differ, f"written differently after the runs' clocks moved by {RELATIVE:g}: {differ}"
