"""Cold and warm compile times of the step: a new process with an empty kernel cache compiles
it; a second new process with the same cache loads it (``dem.core.kernels.compiled``)."""
from __future__ import annotations

import tempfile

from .child import child_result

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
        return [child_result(CHILD, DEM_KERNEL_CACHE=cache) for _ in range(2)]
