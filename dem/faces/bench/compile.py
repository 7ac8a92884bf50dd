"""Cold and warm compile times of the step: a new process with an empty kernel cache compiles
it; a second new process with the same cache loads it (``dem.core.kernels.compiled``)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

CHILD = """
import json, time
t = time.perf_counter()
from dem.banana.presets import banana_screen
from dem.core.engine import Engine
e = Engine(banana_screen(22.0, 2.2, 39.0, fidelity="quick"))
state = e.compile_state
e.advance(1)
print(json.dumps({"state": state, "wall": e.compile_seconds, "cpu": e.compile_cpu_seconds,
                  "process": time.perf_counter() - t}))
"""


def compile_times() -> list:
    """[cold, warm] dicts: state before the first step, compile wall and CPU seconds, and the
    seconds from the process's start to its first step, for the quick screen scene."""
    with tempfile.TemporaryDirectory(prefix="dem-kernels-") as cache:
        env = {**os.environ, "DEM_KERNEL_CACHE": cache}
        return [json.loads(subprocess.run([sys.executable, "-c", CHILD], env=env, check=True,
                                          capture_output=True, text=True).stdout.splitlines()[-1])
                for _ in range(2)]
