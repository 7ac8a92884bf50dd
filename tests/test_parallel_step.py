"""The parallel step: bit-identical results for any thread count, and compiled once per effect set."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dem.io import read_run
from dem.provenance import SESSION_ATTRS

from _golden import path_of

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent


def _python(code: str, **env) -> str:
    """Run ``code`` in a new Python process (the project on its path); returns its stdout."""
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{TESTS}", **env})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


@pytest.mark.parametrize("threads", [1, 2, 4])
def test_screen_run_is_bit_identical_for_any_thread_count(tmp_path, threads):
    """The golden screen run (clumps, friction, rolling, mesh, feed, periodic width) on 1, 2 and
    4 threads (more threads than this machine's cores included) equals the committed golden
    dataset in every variable and every attr that is not a timing."""
    out = tmp_path / "run.nc"
    _python("from _golden import screen_scene\nfrom dem.products import run_screen\n"
            "from dem.io import write_run\n"
            f"write_run(run_screen(screen_scene(), progress=False, threads={threads}), {str(out)!r})",
            NUMBA_NUM_THREADS="4")
    ds, golden = read_run(out), read_run(path_of("screen"))
    for var in golden.variables:
        a, b = ds[var].values, golden[var].values
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{var} differs on {threads} threads"
    kept = {k for k in golden.attrs if k not in SESSION_ATTRS}
    assert {k: ds.attrs[k] for k in kept} == {k: golden.attrs[k] for k in kept}


def test_a_second_process_loads_the_compiled_step_from_the_disk_cache():
    """Two processes in turn start the same kind of scene: the second compiles nothing (numba's
    cache serves every stage) and spends under 3 s of CPU getting its step ready."""
    code = ("import json\nfrom dem.engine import Engine\nfrom dem.scenes import banana_screen\n"
            "e = Engine(banana_screen(22.0, 2.2, 39.0, fidelity='quick', count=12))\ne.compile()\n"
            "print(json.dumps({'cpu': e.compile_cpu_seconds, 'misses': sum(e._step.advance.stats.cache_misses.values()),"
            " 'hits': sum(e._step.advance.stats.cache_hits.values())}))")
    _python(code)
    second = json.loads(_python(code).splitlines()[-1])
    assert second["hits"] >= 1 and second["misses"] == 0
    assert second["cpu"] < 3.0
