"""What compiling the step costs: new processes on one kernel cache, empty at first, each
compiling or loading the step of the quick screen scene (``dem.core.kernels.compiled``), and,
on request, the first ``make test`` with an empty kernel cache."""
from __future__ import annotations

import os
import resource
import signal
import subprocess
import tempfile
import time

from dem.paths import ROOT

from .child import child_result

CHILD = """
import json, sys, time
t = time.perf_counter()
import dem.core.engine
from dem.banana.presets import banana_screen
from dem.core.engine import Engine
spheres, threads = sys.argv[1] == "spheres", int(sys.argv[2])
dem.core.engine.THREADED_MIN_SPHERES = 0          # the threaded step from the first step
kw = dict(spheres_only=True, dt_fraction=0.16) if spheres else {}
e = Engine(banana_screen(22.0, 2.2, 39.0, fidelity="quick", **kw), threads=threads)
state = e.compile_state
e.advance(1)
print(json.dumps({"state": state, "wall": e.compile_seconds, "cpu": e.compile_cpu_seconds,
                  "process": time.perf_counter() - t}))
"""

#: (what the process does, scene: clumps or spheres, threads), in order on one cache
STEPS = (("the quick screen, serial step, empty cache", "clumps", 1),
         ("the same again", "clumps", 1),
         ("its threaded step (the stages' loop bodies shared with the serial)", "clumps", 2),
         ("a new set of effects: the quick screen of spheres (clumps off), serial", "spheres", 1))


def compile_times() -> list:
    """For each of STEPS, in a new process on one kernel cache (empty before the first): a dict
    of the step's state before its first call, compile wall and CPU seconds, and seconds from
    the process's start to its first step."""
    with tempfile.TemporaryDirectory(prefix="dem-kernels-") as cache:
        return [{"what": what, **child_result(CHILD, scene, threads, DEM_KERNEL_CACHE=cache)}
                for what, scene, threads in STEPS]


#: s, the longest a first ``make test`` may take before the bench stops it (it took 4–7 min)
FIRST_TEST_LIMIT = 1800


def first_test() -> dict:
    """``make test`` in this checkout with an empty kernel cache: wall and CPU seconds (the
    process tree's) and pytest's closing line. A run past FIRST_TEST_LIMIT is stopped, its
    whole process group, and raises RuntimeError with its output's tail."""
    with tempfile.TemporaryDirectory(prefix="dem-kernels-") as cache:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.Popen(["make", "test"], cwd=ROOT, env={**os.environ, "DEM_KERNEL_CACHE": cache},
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            stdout = proc.communicate(timeout=FIRST_TEST_LIMIT)[0]
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout = proc.communicate()[0]
            raise RuntimeError(f"make test with an empty kernel cache ran past {FIRST_TEST_LIMIT} s "
                               f"(FIRST_TEST_LIMIT) and was stopped:\n{stdout[-3000:]}") from None
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"make test with an empty kernel cache failed:\n{stdout[-3000:]}")
    return {"wall": wall, "cpu": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "closing": stdout.strip().splitlines()[-1]}


def compile_table() -> str:
    """The compile table (markdown)."""
    lines = ["The step's compile, in new processes one after the other on one kernel cache (s)\n",
             "| process | state | compile wall | compile CPU | process start to first step |",
             "|---|---|---:|---:|---:|"]
    for c in compile_times():
        lines.append(f"| {c['what']} | {c['state']} | {c['wall']:.2f} | {c['cpu']:.2f} | {c['process']:.2f} |")
    return "\n".join(lines)


def first_test_table() -> str:
    """The first ``make test`` with an empty kernel cache (``first_test``), a table (markdown)."""
    t = first_test()
    return "\n".join(["The first `make test` with an empty kernel cache (`DEM_KERNEL_CACHE` an empty folder)\n",
                      "| wall s | CPU s | pytest |", "|---:|---:|---|",
                      f"| {t['wall']:.0f} | {t['cpu']:.0f} | {t['closing'].strip('= ')} |"])
