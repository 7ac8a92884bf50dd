"""The step is compiled once per machine: a second process with the same effects loads the
machine code from the disk cache (numba's cache hits, no miss) and computes the same bits; the
serial step and the threaded one. Processes that compile the same step at once compile it once.
The cache is the user's, not the checkout's."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from dem.core.kernels.compiled import COMPILE_GUESS, LAST_COMPILE

SCRIPT = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, "tests")
    from _dem_theory import SAND, wall_scene
    import dem.core.engine
    from dem.banana.screen_run import _compile_note
    from dem.core.engine import Engine
    from dem.core.kernels.compiled import STAGES
    threads, mu = int(sys.argv[1]), float(sys.argv[2])
    dem.core.engine.THREADED_MIN_SPHERES = 1          # the threaded step for this one sphere
    e = Engine(wall_scene(SAND, 1e-3, 0.6e-3, (0.0, 0.0, -0.5), e=0.5, mu=mu, gravity=(0, 0, -9.81)),
               threads=threads)
    state = e.compile_state
    _compile_note(e, None)            # what a run without a terminal says before its first step
    e.advance(2000)
    advance = e._threaded if threads > 1 else e._serial
    stats = advance.stats
    module = sys.modules[advance.py_func.__module__]
    stages = {name: sum(getattr(module, name).stats.cache_misses.values()) for name in STAGES
              if getattr(module, name).signatures}
    print(json.dumps({"state": state, "hits": sum(stats.cache_hits.values()), "stage_misses": stages,
                      "misses": sum(stats.cache_misses.values()), "z": e.bx[0].tolist(),
                      "v": e.bv[0].tolist(), "compile_s": e.compile_seconds}))
""")


def _processes(cache, threads, count=1, mu=0.3):
    """``count`` processes started together on ``cache`` (the sphere's friction ``mu``): what
    each measured and printed."""
    env = {**os.environ, "DEM_KERNEL_CACHE": str(cache), "NUMBA_NUM_THREADS": "2"}
    procs = [subprocess.Popen([sys.executable, "-c", SCRIPT, str(threads), str(mu)], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True,
                              cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
             for _ in range(count)]
    results = []
    for proc in procs:
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err[-2000:]
        results.append({**json.loads(out.strip().splitlines()[-1]), "said": err.splitlines()})
    return results


@pytest.mark.parametrize("threads", [1, 2])
def test_processes_compile_the_step_once_between_them_and_a_later_one_loads_it(tmp_path, threads):
    """Two processes that start together on an empty cache: one compiles, the other waits and
    loads what it cached (no race, no second compile). Without a terminal each says in one
    line that it compiles, with about how long it takes (before any compile here:
    ``COMPILE_GUESS``; then the compile the first one timed). A later process loads the step."""
    together = _processes(tmp_path, threads, count=2)
    assert sorted((r["misses"], r["hits"]) for r in together) == [(0, 1), (1, 0)]
    line = f"compiling the step for this scene's effects, about {COMPILE_GUESS:.0f} s, once per machine (cached in {tmp_path})"
    for r in together:
        assert r["state"] == "compile" and r["said"] == [line]
    compiler = next(r for r in together if r["misses"])
    recorded = float((tmp_path / LAST_COMPILE).read_text())      # written to 0.1 s
    assert 0.5 * compiler["compile_s"] < recorded <= compiler["compile_s"] + 0.05
    [later] = _processes(tmp_path, threads)
    assert later["state"] == "cached" and later["misses"] == 0 and later["hits"] == 1
    assert later["said"] == []                        # loading says nothing without a bar
    for r in [*together, later]:
        assert r["z"] == compiler["z"] and r["v"] == compiler["v"]      # the same bits
    assert len(list(tmp_path.glob("step_*.py"))) == (1 if threads == 1 else 2)   # serial, threaded


def test_a_new_set_of_effects_compiles_only_the_stages_that_read_a_new_switch(tmp_path):
    """The sphere with friction, then without (only the friction switch differs): the second
    process compiles ``advance`` and the stages that read FRICTION, and loads every other
    stage the first one compiled."""
    from dem.core.kernels.compiled import reads
    [with_friction] = _processes(tmp_path, 1)
    [without] = _processes(tmp_path, 1, mu=0.0)
    assert without["state"] == "compile" and without["misses"] == 1
    assert set(without["stage_misses"]) == set(with_friction["stage_misses"])
    assert all(with_friction["stage_misses"].values())              # the first compiled them all
    compiled_again = {name for name, misses in without["stage_misses"].items() if misses}
    assert compiled_again == {name for name in without["stage_misses"] if "FRICTION" in reads(name)}
    assert compiled_again and compiled_again != set(without["stage_misses"])


def test_the_kernel_cache_is_in_the_users_cache_folder_unless_told(tmp_path):
    """Shared by every clone and kept by ``make clean``: $XDG_CACHE_HOME (absolute), else
    ~/.cache, in the project's folder; $DEM_KERNEL_CACHE wins. A new process takes it up."""
    from dem.core.kernels.compiled import cache_folder
    home = {"HOME": "/home/u"}
    assert cache_folder(home) == Path("/home/u/.cache/banana-dem/kernels")
    assert cache_folder({**home, "XDG_CACHE_HOME": "/var/cache/u"}) == Path("/var/cache/u/banana-dem/kernels")
    assert cache_folder({**home, "XDG_CACHE_HOME": "relative"}) == Path("/home/u/.cache/banana-dem/kernels")
    assert cache_folder({**home, "DEM_KERNEL_CACHE": "/k"}) == Path("/k")
    env = {k: v for k, v in os.environ.items() if k != "DEM_KERNEL_CACHE"}
    out = subprocess.run([sys.executable, "-c", "from dem.core.kernels.compiled import CACHE; print(CACHE)"],
                         env={**env, "XDG_CACHE_HOME": str(tmp_path)}, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(tmp_path / "banana-dem" / "kernels")
