"""``make profile``'s copy of the step (dem.faces.bench.profile): the same step, its stages timed."""
import numpy as np

from dem.core.engine import Engine
from dem.faces.bench.profile import engine_for, profile


def test_the_profiled_step_gives_the_steps_bits_and_its_stages_fill_the_step():
    """201 steps of the bench's 2 000-sphere bed through the profiling copy (one to compile, 200
    timed) leave the state (all but the compile timings) the same bits as the engine's own
    step; pair forces, the moves and the per-body forces are timed, and the stages' sum is
    no more than the step's wall time."""
    e = engine_for("bed2000", 1)
    twin = Engine(e.scene, effects=e.effects, threads=1)
    twin.restore(e.state())
    r = profile(e, 200)
    twin.advance(201)
    a, b = e.state(), twin.state()
    for k, v in a.items():
        if k.startswith("compile"):            # timing
            continue
        assert np.asarray(v).tobytes() == np.asarray(b[k]).tobytes(), k
    assert {"pair_forces", "move", "body_forces"} <= set(r["stages"])
    assert 0.0 < sum(r["stages"].values()) <= r["wall"]
