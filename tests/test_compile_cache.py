"""The step is compiled once per machine: a second process with the same effects loads the
machine code from the disk cache (numba's cache hits, no miss) and computes the same bits; the
serial step and the threaded one."""
import json
import os

import pytest
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, "tests")
    from _dem_theory import SAND, wall_scene
    import dem.core.engine
    from dem.core.engine import Engine
    threads = int(sys.argv[1])
    dem.core.engine.THREADED_MIN_SPHERES = 1          # the threaded step for this one sphere
    e = Engine(wall_scene(SAND, 1e-3, 0.6e-3, (0.0, 0.0, -0.5), e=0.5, mu=0.3, gravity=(0, 0, -9.81)),
               threads=threads)
    state = e.compile_state
    e.advance(2000)
    stats = (e._threaded if threads > 1 else e._serial).stats
    print(json.dumps({"state": state, "hits": sum(stats.cache_hits.values()),
                      "misses": sum(stats.cache_misses.values()), "z": e.bx[0].tolist(),
                      "v": e.bv[0].tolist(), "compile_s": e.compile_seconds}))
""")


def _process(cache, threads):
    env = {**os.environ, "DEM_KERNEL_CACHE": str(cache), "NUMBA_NUM_THREADS": "2"}
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(threads)], env=env, capture_output=True, text=True,
                         timeout=600, cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("threads", [1, 2])
def test_a_second_process_loads_the_step_instead_of_compiling_it(tmp_path, threads):
    first, second = _process(tmp_path, threads), _process(tmp_path, threads)
    assert first["state"] == "compile" and first["misses"] == 1 and first["hits"] == 0
    assert second["state"] == "cached" and second["misses"] == 0 and second["hits"] == 1
    assert second["z"] == first["z"] and second["v"] == first["v"]      # the same bits
    assert len(list(tmp_path.glob("step_*.py"))) == (1 if threads == 1 else 2)   # serial, threaded
