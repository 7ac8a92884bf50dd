"""``make profile``: where the step's time goes, stage by stage, on the bench's beds and on the
screen.

A profiling copy of the step (``dem.core.kernels.step`` with the scene's effects frozen, as
the engine runs it) reads the processor's cycle counter before and after each stage call of
``advance`` and adds the difference to that stage's total; the copy lives in the kernel cache
(``profile_*.py``) and numba caches its machine code, like the engine's own. With threads, a
stage's time is its parallel loop's wall time. The two counter reads per stage add a few
nanoseconds a step; the stages' sum is reported beside the step's wall time.

    python -m dem.faces.bench.profile bed8000 screen-standard --steps 1000 --threads 1
"""
from __future__ import annotations

import argparse
import ast
import time

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from dem.core.engine import Engine
from dem.core.kernels import compiled
from dem.core.kernels.records import OK

#: the stages of dem.core.kernels.step: each statement of ``advance`` that calls one is timed
STAGES = compiled.STAGES


@intrinsic
def cycles(typingctx):
    """The processor's cycle counter (LLVM's readcyclecounter: the time-stamp counter on x86)."""
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.int64(), codegen


@numba.njit
def _now():
    return cycles()


class _TimeStages(ast.NodeTransformer):
    """Wrap each statement of ``advance`` that calls a stage in counter reads into prof[k]."""

    def generic_visit(self, node):
        super().generic_visit(node)
        for field in ("body", "orelse"):
            stmts = getattr(node, field, None)
            if not isinstance(stmts, list):
                continue
            new = []
            for st in stmts:
                call = getattr(st, "value", None)
                if isinstance(call, ast.BoolOp):          # changed = release(...) or changed
                    call = call.values[0]
                name = getattr(getattr(call, "func", None), "id", None) if isinstance(call, ast.Call) else None
                if name in STAGES and isinstance(st, (ast.Assign, ast.Expr)):
                    k = STAGES.index(name)
                    new += ast.parse("_c0 = cycles()").body + [st] + ast.parse(f"prof[{k}] += cycles() - _c0").body
                else:
                    new.append(st)
            setattr(node, field, new)
        return node


def profiled_advance(effects, parallel: bool):
    """The step's ``advance`` for ``effects`` with one more argument, prof (float64[len(STAGES)]),
    to which each stage call adds its cycles."""
    values = compiled.switches(effects, parallel)
    tree = ast.parse(compiled.copy_source(values))
    for f in tree.body:
        if isinstance(f, ast.FunctionDef) and f.name == "advance":
            f.args.args.append(ast.arg("prof"))
            _TimeStages().visit(f)
    text = "from dem.faces.bench.profile import cycles\n" + ast.unparse(tree)
    # named, as the step's copies, by every kernel module too: its machine code links theirs
    return compiled.with_stages(compiled.load_copy(compiled.copy_path(values, "profile", text), text), values)


def cycles_per_second() -> float:
    """The cycle counter's rate (Hz), against the wall clock over 0.2 s."""
    _now()
    t0, c0 = time.perf_counter(), _now()
    time.sleep(0.2)
    return (_now() - c0) / (time.perf_counter() - t0)


def engine_for(scene: str, threads: int) -> Engine:
    """An engine on ``scene``: bedN (the bench's shallow settle bed of N spheres at rest), deepN
    (its deep one), vibN (the shallow bed on the vibrating plane), screen-FIDELITY (the screen
    at 22 Hz, 2.2 mm, 39°, fed for 0.5 s)."""
    if scene.startswith("screen-"):
        from dem.banana.presets import banana_screen
        e = Engine(banana_screen(22.0, 2.2, 39.0, fidelity=scene[len("screen-"):]), threads=threads)
        e.advance(round(0.5 / e.dt))
        return e
    from .beds import bed_scene, settled_bed
    for kind in ("bed", "deep", "vib"):
        if scene.startswith(kind) and scene[len(kind):].isdigit():
            bed = settled_bed(int(scene[len(kind):]), deep=kind == "deep")
            e = Engine(bed_scene(*bed, vibrating=kind == "vib", duration=1.0), threads=threads)
            e.advance(300)
            return e
    raise ValueError(f"scene = {scene!r}; allowed: bedN, deepN, vibN (N spheres), screen-quick, screen-standard, "
                     "screen-paper")


def profile(e: Engine, steps: int) -> dict:
    """Advance e one step (compiling or loading the profiling copy), then ``steps`` timed steps
    through it, e's clock with them: the timed steps' wall time (s), the spheres active before
    them, and each stage's time (s), largest first."""
    advance = profiled_advance(e.effects, e.threads > 1)
    prof = np.zeros(len(STAGES))
    spheres = int(e.sactive.sum())
    args = (e.skin, e.scene.overlap_limit, e.threads, *e.records(), prof)
    outer = numba.get_num_threads()
    numba.set_num_threads(e.threads)
    try:
        advance(1, e.time, e.dt, False, *args)        # compiles or loads the copy
        prof[:] = 0.0
        t = time.perf_counter()
        status = advance(steps, e.time + e.dt, e.dt, False, *args)[0]
        wall = time.perf_counter() - t
    finally:
        numba.set_num_threads(outer)
    e.steps += 1 + steps
    e.sphere_steps += spheres * (1 + steps)
    e.time = e.steps * e.dt
    if status != OK:
        raise RuntimeError(f"the profiled run stopped with status {status} (dem.core.kernels.records)")
    rate = cycles_per_second()
    stages = {STAGES[k]: prof[k] / rate for k in np.argsort(-prof) if prof[k] > 0}
    return dict(wall=wall, spheres=spheres, stages=stages)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dem.faces.bench.profile", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*", default=["bed8000", "vib8000", "screen-standard"])
    ap.add_argument("--steps", type=int, default=1000, help="profiled steps per scene")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    for scene in a.scenes:
        r = profile(engine_for(scene, a.threads), a.steps)
        per_step = 1e6 / a.steps
        print(f"\n{scene}: {r['spheres']} spheres active, {a.threads} thread(s), {a.steps} steps, "
              f"{r['wall'] * per_step:.1f} µs/step wall, the stages {sum(r['stages'].values()) * per_step:.1f}\n")
        print("| stage | µs/step | share |")
        print("|---|---:|---:|")
        for name, s in r["stages"].items():
            print(f"| {name} | {s * per_step:.1f} | {100 * s / r['wall']:.1f} % |")


if __name__ == "__main__":
    main()
