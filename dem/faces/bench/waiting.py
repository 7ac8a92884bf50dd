"""The threaded step's idle threads: spinning before they sleep (the default) against sleeping
at once, each in a new process (libgomp reads GOMP_SPINCOUNT when it loads)."""
from __future__ import annotations

from dem.core.kernels.jit import SPIN_COUNT

from .child import child_result

CHILD = """
import json, sys
from dem.faces.bench.__main__ import timed, twin
from dem.faces.bench.beds import bed_scene, settled_bed
from dem.core.engine import Engine
n, settle, steps = (int(a) for a in sys.argv[1:4])
d, p, lo, hi = settled_bed(n)
e = Engine(bed_scene(d, p, lo, hi))
e.advance(settle)
threaded = twin(e, 2)
threaded.advance(1)
print(json.dumps(timed(threaded, steps=steps)[0]))
"""


def spin_rates(n: int, settle: int, steps: int) -> dict:
    """Sphere-steps per second of the settle bed of n spheres on 2 threads, per GOMP_SPINCOUNT
    (0: an idle thread sleeps at once; SPIN_COUNT: this project's default)."""
    return {spins: child_result(CHILD, n, settle, steps, GOMP_SPINCOUNT=str(spins))
            for spins in (0, SPIN_COUNT)}
