"""``make bench``: throughput (sphere-steps per second) and memory of the engine, beside LIGGGHTS.

Tables: the settle scene, a shallow and a deep bed of 8 000 and 32 000 spheres; the same beds
on a plane vibrating at 20 Hz, 2 mm, 45°; the cost of each effect switched on and off; and,
when Debian's ``liggghts`` is installed, the settle scene run by LIGGGHTS on the same
particles, dt and skin, and the screen in both codes (the cross-code centre scene's first
``--screen-seconds``, one core each).
Numba compile time is reported apart from run time, and the step's compile in a new process
with an empty kernel cache (cold) and in a second one that loads it (warm).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import shutil
import tempfile
import time
from functools import partial

import numpy as np

from dem.core.engine import Engine
from dem.core.kernels.records import PAIR_COUNT
from dem.faces import plot
from dem.faces import readme
from dem.faces.figures import save_figure, save_text
from . import limit, liggghts
from .compile import compile_table, first_test_table
from .waiting import spin_rates
from .beds import BASE, DEEP, DT, LAYERS, SKIN, TABLE1, Interaction, bed_scene, settled_bed, shuffled

SETTLE_SPHERE_STEPS = 10_000_000   # sphere-steps of each code on the prepared bed before timing
LIMIT_SIZE = 8000                  # the bed of the limit table
TIMED_SPHERE_STEPS = 40_000_000    # sphere-steps timed per bed (fewer steps for a larger bed)


def steps_for(n: int, sphere_steps: int, least: int = 200) -> int:
    """Steps of a bed of n spheres for a budget of sphere-steps (at least ``least``)."""
    return max(least, sphere_steps // n)


def engine_bytes(e: Engine) -> int:
    """Bytes held in the engine's arrays."""
    return sum(v.nbytes for v in vars(e).values() if isinstance(v, np.ndarray))


def twin(e: Engine, threads: int) -> Engine:
    """An engine of e's scene in e's state, stepping on ``threads`` threads."""
    other = Engine(e.scene, effects=e.effects, threads=threads)
    other.restore(e.state())
    return other


ROUNDS = 5                         # timed rounds per engine; the fastest counts


def timed(*engines: Engine, steps: int, rounds: int = ROUNDS) -> list:
    """Sphere-steps per second of each engine over ``steps`` steps, timed in ``rounds`` rounds
    that take turns between the engines; each engine's fastest round counts (a virtual
    machine's neighbours slow some rounds, never speed one up)."""
    best = [0.0] * len(engines)
    per_round = max(1, steps // rounds)
    for _ in range(rounds):
        for k, e in enumerate(engines):
            t = time.perf_counter()
            e.advance(per_round)
            best[k] = max(best[k], e.srad.size * per_round / (time.perf_counter() - t))
    return best


def bed_rate(n: int, settle: int, steps: int, rounds: int = ROUNDS, cpu: int | None = None,
             deep: bool = False) -> float:
    """Sphere-steps per second of one settle bed of n spheres (``settled_bed``), serial (a
    process of ``machine_rate`` or ``one_core``), on the core ``cpu`` alone where given."""
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    d, p, lo, hi = settled_bed(n, deep=deep)
    e = Engine(bed_scene(d, p, lo, hi))
    e.advance(settle)
    return timed(e, steps=steps, rounds=rounds)[0]


def in_new_process(fn, *args):
    """fn(*args) in a new process (a core pinned there stays out of this one)."""
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(1) as pool:
        return pool.submit(fn, *args).result()


def machine() -> str:
    """This machine in words: the processor's model name (/proc/cpuinfo, where there is one),
    the CPU that numba compiles for (LLVM's name of the host) and the cores this process may use."""
    import platform

    from llvmlite import binding
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            model = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), model)
    except OSError:
        pass
    return f"{model} (compiled for {binding.get_host_cpu_name()}), {len(cores())} cores"


def cores() -> list:
    """The cores this process may use, ascending."""
    return sorted(os.sched_getaffinity(0))


def liggghts_rate(n: int, settle: int, steps: int, processes: int, rounds: int, cpu: int | None = None,
                  deep: bool = False) -> float:
    """LIGGGHTS' sphere-steps per second on the settle bed of n spheres (``settled_bed``;
    ``liggghts.run_settle`` in a scratch folder)."""
    d, p, lo, hi = settled_bed(n, deep=deep)
    work = tempfile.mkdtemp(prefix="liggghts-")
    try:
        return liggghts.run_settle(d, p, lo, (hi[0], hi[1], hi[2] + 0.02), DT, settle, steps, SKIN, work,
                                   processes=processes, rounds=rounds, cpu=cpu)["sphere_steps_per_s"]
    finally:
        shutil.rmtree(work, ignore_errors=True)


def one_core(n: int, settle: int, steps: int, with_liggghts: bool, cpu: int, deep: bool = False) -> dict:
    """Serial sphere-steps per second of the settle bed on core ``cpu`` alone: this engine
    and LIGGGHTS (one rank) taking turns, ROUNDS rounds of steps / ROUNDS each in new
    processes, each code's fastest round counting; so a neighbour that slows the core slows
    both codes alike."""
    best = {"engine": 0.0, "liggghts": 0.0}
    for _ in range(ROUNDS):
        best["engine"] = max(best["engine"], in_new_process(bed_rate, n, settle, steps // ROUNDS, 1, cpu, deep))
        if with_liggghts:
            best["liggghts"] = max(best["liggghts"], liggghts_rate(n, settle, steps // ROUNDS, 1, 1, cpu, deep))
    return best


def machine_rate(n: int, settle: int, steps: int, processes: int, deep: bool = False) -> float:
    """Sphere-steps per second of the machine: ``processes`` beds at once, one per process
    (how a campaign uses the cores), summed."""
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(processes) as pool:
        return sum(pool.map(partial(bed_rate, deep=deep), [n] * processes, [settle] * processes,
                            [steps] * processes))


def settle_table(beds, settle_budget, step_budget, with_liggghts):
    """A row per bed (n, deep) of ``settled_bed``: the engine serial, on 2 threads, on the
    vibrating plane, as 2 processes, on one core beside LIGGGHTS (one rank, two ranks)."""
    rows = []
    for n, deep in beds:
        settle, steps = steps_for(n, settle_budget), steps_for(n, step_budget)
        d, p, lo, hi = settled_bed(n, deep=deep)
        e = Engine(bed_scene(d, p, lo, hi))
        t = time.perf_counter()
        e.advance(1)
        compile_s = time.perf_counter() - t
        e.advance(settle - 1)
        ke_settled = e.kinetic_energy() / n
        threaded = twin(e, 2)
        threaded.advance(1)                      # compiles the threaded step
        settle_rate, threads_rate = timed(e, threaded, steps=steps)
        vib = Engine(bed_scene(d, e.bx.copy(), lo, hi, velocity=e.bv.copy(),
                               angular_velocity=e.bw.copy(), vibrating=True))
        vib.advance(1)
        vib_threaded = twin(vib, 2)
        vib_threaded.advance(1)
        vib_rate, vib_threads_rate = timed(vib, vib_threaded, steps=steps)
        row = dict(n=n, deep=deep, depth=float(np.max(e.bx[:, 2] + 0.5 * d)), steps=steps, compile_s=compile_s,
                   settle=settle_rate, threads_2=threads_rate, vibrating=vib_rate, vibrating_2=vib_threads_rate,
                   ke=ke_settled, mbytes=engine_bytes(e) / 1e6, pairs=int(e.counters[PAIR_COUNT]),
                   settle_2=machine_rate(n, settle, steps, 2, deep))
        core = one_core(n, settle, steps, with_liggghts, cores()[0], deep)
        row["core"] = core["engine"]
        if with_liggghts:
            row["liggghts"] = core["liggghts"]
            row["liggghts_2"] = liggghts_rate(n, settle, steps, 2, ROUNDS, deep=deep)
        rows.append(row)
        print_row(row, with_liggghts)
    return rows


def order_table(n: int, settle: int, steps: int, with_liggghts: bool) -> str:
    """The settle bed of n spheres stored in the lattice's (spatial) order and in a random one:
    this engine on 1 and 2 threads (taking turns, ``timed``), LIGGGHTS on 1 and 2 ranks (which
    sorts its atoms in space itself), and where the threaded step's time goes (``make
    profile``'s stages, µs per step). Markdown."""
    from .profile import profile
    d0, p0, lo, hi = settled_bed(n)
    lines = [f"The bed's storage order ({n} spheres settled, the same packing; {machine()}; M sphere-steps/s; "
             "the lattice stores a layer's rows one after the other, a random insertion or another "
             "code's file in no order)\n",
             "| order | 1 thread | 2 threads | ×2 threads | pair sides summed in slots | "
             "2 threads: pair_forces µs/step | body_forces µs/step |"
             + (" LIGGGHTS 1 rank | LIGGGHTS 2 ranks | ratio per core | ratio per machine |" if with_liggghts else ""),
             "|---|" + "---:|" * (6 + 4 * with_liggghts)]
    for name, (d, p) in (("lattice", (d0, p0)), ("random", shuffled(d0, p0))):
        e = Engine(bed_scene(d, p, lo, hi))
        e.advance(settle)
        threaded = twin(e, 2)
        threaded.advance(1)
        one, two = timed(e, threaded, steps=steps)
        stages = profile(threaded, max(200, steps // 10))["stages"]
        per_step = 1e6 / max(200, steps // 10)
        line = (f"| {name} | {one / 1e6:.2f} | {two / 1e6:.2f} | {two / one:.2f} | "
                f"{slotted_share(threaded):.0%} | {stages['pair_forces'] * per_step:.0f} | "
                f"{stages['body_forces'] * per_step:.0f} |")
        if with_liggghts:
            rates = []
            for ranks in (1, 2):
                work = tempfile.mkdtemp(prefix="liggghts-")
                try:
                    rates.append(liggghts.run_settle(d, p, lo, (hi[0], hi[1], hi[2] + 0.02), DT, settle, steps, SKIN,
                                                     work, processes=ranks, rounds=ROUNDS)["sphere_steps_per_s"])
                finally:
                    shutil.rmtree(work, ignore_errors=True)
            line += f" {rates[0] / 1e6:.2f} | {rates[1] / 1e6:.2f} | {one / rates[0]:.2f} | {two / rates[1]:.2f} |"
        lines.append(line)
    return "\n".join(lines)


def slotted_share(e: Engine) -> float:
    """The share of the pair sides of e's list that a step on e's threads sums through slots
    (``dem.core.kernels.step.split_pairs``: those of a body whose pairs span two chunks)."""
    from dem.core.kernels.step import split_pairs
    nb, cap = e.bstate.size, e.pj.size
    cfirst, low = np.empty(e.threads + 1, np.int64), np.empty(nb, np.int64)
    pside, pentry = np.empty(cap, np.uint8), np.empty((cap, 2), np.int64)
    bstart = np.empty(nb + 1, np.int64)
    split_pairs(e.sbody, e.pstart, e.pj, nb, e.threads, cfirst, low, pside, pentry, bstart)
    return bstart[-1] / (2 * e.pstart[-1])


LINES: list = []


def out(line: str = ""):
    """Print a line of the report and keep it for figures/bench.md."""
    print(line, flush=True)
    LINES.append(line)


def print_row(r, with_liggghts):
    line = (f"| {'deep' if r['deep'] else 'shallow'}, {r['depth'] * 1e3:.0f} mm | {r['n']:>6} | {r['steps']:>6} | "
            f"{r['ke']:.1e} | {r['settle'] / 1e6:8.2f} | "
            f"{r['threads_2'] / 1e6:8.2f} | {r['threads_2'] / r['settle']:5.2f} | "
            f"{r['vibrating'] / 1e6:8.2f} | {r['vibrating_2'] / 1e6:8.2f} | {r['vibrating_2'] / r['vibrating']:5.2f} | "
            f"{r['settle_2'] / 1e6:8.2f} | {r['mbytes']:7.1f} | {r['pairs']:>7} | {r['compile_s']:6.1f} | "
            f"{r['core'] / 1e6:8.2f} |")
    if with_liggghts:
        line += (f" {r['liggghts'] / 1e6:8.2f} | {r['liggghts_2'] / 1e6:8.2f} | {r['core'] / r['liggghts']:5.2f} | "
                 f"{r['threads_2'] / r['liggghts_2']:5.2f} | {r['settle_2'] / r['liggghts_2']:5.2f} |")
    out(line)


def core_table(n, settle_budget, step_budget):
    """The serial step on each of the first two cores alone, taking turns round by round: how far
    apart the cores of a virtual machine run, and what that leaves of two threads' ideal 2×."""
    pair = cores()[:2]
    if len(pair) < 2:
        return
    settle, steps = steps_for(n, settle_budget), steps_for(n, step_budget)
    best = dict.fromkeys(pair, 0.0)
    for _ in range(ROUNDS):
        for cpu in pair:
            best[cpu] = max(best[cpu], in_new_process(bed_rate, n, settle, steps // ROUNDS, 1, cpu))
    fast, slow = max(best.values()), min(best.values())
    out(f"\nEach core alone ({n} spheres settled, serial, M sphere-steps/s, {ROUNDS} rounds taking turns; "
        "two threads splitting the work in equal halves wait for the slower core)\n")
    out("| " + " | ".join(f"cpu {c}" for c in pair) + " | slower / faster | 2 threads at most, equal halves | "
        "2 threads at most, halves sized to the cores |")
    out("|" + "---:|" * (len(pair) + 3))
    out("| " + " | ".join(f"{best[c] / 1e6:.2f}" for c in pair) + f" | {slow / fast:.2f} | "
        f"{2 * slow / fast:.2f} | {1 + slow / fast:.2f} |")


def effect_rates(n: int, settle: int, steps: int, cpu: int) -> dict:
    """Serial sphere-steps per second of each variant of the bed of n spheres at rest (Table 1
    without sliding or rolling friction, without rolling friction, in full; an effect's code
    forced on where its physics is off), all from the same bed, on core ``cpu`` alone, taking
    turns round by round (``timed``): so a core's slow spell slows every variant alike."""
    os.sched_setaffinity(0, {cpu})
    d, p, lo, hi = settled_bed(n)
    base = Engine(bed_scene(d, p, lo, hi))
    base.advance(settle)
    x, v, w = base.bx.copy(), base.bv.copy(), base.bw.copy()
    no_roll = {k: Interaction(i.restitution, i.friction, 0.0) for k, i in TABLE1.items()}
    no_fric = {k: Interaction(i.restitution, 0.0, 0.0) for k, i in TABLE1.items()}
    variants = {"no friction": (no_fric, None), "friction code": (no_fric, {"friction": True}),
                "no rolling": (no_roll, None), "rolling code": (no_roll, {"rolling": True}),
                "Table 1": (TABLE1, None), "moving-wall code": (TABLE1, {"moving_walls": True}),
                "clump code": (TABLE1, {"clumps": True})}
    engines = {}
    for name, (interactions, force) in variants.items():
        sc = bed_scene(d, x, lo, hi, velocity=v, angular_velocity=w, interactions=interactions)
        engines[name] = Engine(sc, effects=dataclasses.replace(sc.effects, **force) if force else None)
        engines[name].advance(1)
    return dict(zip(engines, timed(*engines.values(), steps=steps)))


def effect_table(n, settle_budget, step_budget):
    """Each effect on and off in one scene, from the same bed at rest, the variants taking
    turns on one core (``effect_rates``, in a new process)."""
    settle, steps = steps_for(n, settle_budget), steps_for(n, step_budget)
    cpu = cores()[0]
    r = in_new_process(effect_rates, n, settle, steps, cpu)
    rows = [
        ("tangential friction (Table 1's μ_s)", r["friction code"], r["no rolling"]),
        ("tangential-friction code, μ_s = 0 (idle)", r["no friction"], r["friction code"]),
        ("rolling friction (Table 1's μ_r)", r["rolling code"], r["Table 1"]),
        ("rolling-friction code, μ_r = 0 (idle)", r["no rolling"], r["rolling code"]),
        ("moving-wall code, amplitude 0 (idle)", r["Table 1"], r["moving-wall code"]),
        ("clump code, every clump one sphere (idle)", r["Table 1"], r["clump code"]),
    ]
    out(f"\nCost of each effect ({n} spheres, {steps} steps, serial on cpu {cpu} alone, the variants taking "
        f"turns in {ROUNDS} rounds, M sphere-steps/s; cost = extra time; 'idle': the effect's code compiled "
        "in with the physics unchanged; friction and rolling each measured against the code that "
        "computes them with μ = 0)\n")
    out("| effect | off | on | cost |")
    out("|---|---:|---:|---:|")
    for name, off, on in rows:
        out(f"| {name} | {off / 1e6:.2f} | {on / 1e6:.2f} | {100 * (off / on - 1):+.0f} % |")
    return rows


def screen_run(fidelity: str):
    """Wall time and throughput of one screen run at the orthogonal optimum, on every core."""
    from dem.core.engine import thread_count
    from dem.banana.screen_run import run_screen
    from dem.banana.presets import banana_screen
    ds = run_screen(banana_screen(22.0, 2.2, 39.0, fidelity=fidelity), progress=False)
    eta = ", ".join(f"{v:.2f}" for v in ds["efficiency"].sel(reading="residence").values)
    out(f"| {fidelity} | {thread_count(None)} | {ds.attrs['wall_seconds']:.1f} | {ds.attrs['compile_seconds']:.1f} | "
        f"{ds.attrs['sphere_steps_per_second'] / 1e6:.2f} | {float(ds.sieving_time.sel(reading='residence')):.2f} | {eta} |")


def screen_scene(seconds: float):
    """The cross-code centre scene (``dem.study.crosscode``) over its first ``seconds`` s."""
    from dem.banana.presets import banana_screen
    from dem.study import crosscode
    return banana_screen(*crosscode.CENTRE, fidelity=crosscode.FIDELITY, seed=0, **crosscode.OVERRIDES,
                         time_limit=seconds)


def engine_screen_cost(seconds: float, cpu: int) -> dict:
    """This engine, one thread on core ``cpu``, on ``screen_scene(seconds)``: wall and CPU
    seconds (compile excluded) per simulated second."""
    from dem.banana.screen_run import run_screen
    os.sched_setaffinity(0, {cpu})
    ds = run_screen(screen_scene(seconds), progress=False, threads=1)
    simulated = float(ds["time"][-1])
    return dict(wall=(ds.attrs["wall_seconds"] - ds.attrs["compile_seconds"]) / simulated,
                cpu=ds.attrs["cpu_seconds"] / simulated, simulated=simulated)


def screen_codes(seconds: float, with_liggghts: bool):
    """The screen in both codes, the same scene in the same sitting, each on one core: wall and
    CPU seconds per simulated second (this engine in a new process, LIGGGHTS one rank)."""
    from dem.banana import liggghts as screen_liggghts
    from dem.study import crosscode
    cpu = cores()[0]
    rows = {"this engine (1 thread)": in_new_process(engine_screen_cost, seconds, cpu)}
    if with_liggghts:
        ds = screen_liggghts.run(screen_scene(seconds), cpu=cpu)
        simulated = float(ds["time"][-1])
        rows[f"{crosscode.CODE} (1 rank)"] = dict(wall=ds.attrs["wall_seconds"] / simulated,
                                                 cpu=ds.attrs["cpu_seconds"] / simulated, simulated=simulated)
    out(f"\nThe screen in both codes: the cross-code centre scene (20 Hz, 2 mm, 45°, standard, spheres), "
        f"its first {seconds:g} s, on cpu {cpu} (wall and CPU seconds per simulated second; this engine's "
        "without its compile)\n")
    out("| code | simulated s | wall s per simulated s | CPU s per simulated s |")
    out("|---|---:|---:|---:|")
    for name, r in rows.items():
        out(f"| {name} | {r['simulated']:.2f} | {r['wall']:.1f} | {r['cpu']:.1f} |")
    if len(rows) == 2:
        a, b = rows.values()
        out(f"\nLIGGGHTS / this engine per simulated second: wall {b['wall'] / a['wall']:.1f}×, "
            f"CPU {b['cpu'] / a['cpu']:.1f}×")


def limit_table(rows, n: int) -> str:
    """The pair loop against this machine's floor on the settled bed of ``n`` spheres (its row
    of the settle table): ns per listed pair and step of this engine and of LIGGGHTS on one
    core, the contacts' share of the listed pairs, and the floor (``limit.contact_floor`` of
    one contact times that share: the listed pairs apart cost it nothing, so it is a lower
    bound), scalar and vectorised; returns the table as markdown."""
    from scipy.spatial import cKDTree
    row = next(r for r in rows if r["n"] == n and not r.get("deep"))
    d, p, lo, hi = settled_bed(n)
    e = Engine(bed_scene(d, p, lo, hi))
    size = np.subtract(hi, lo)
    q = np.asarray(p) - lo
    q[:, :2] %= size[:2]                                  # periodic in x and y
    q[:, 2] -= q[:, 2].min()
    tree = cKDTree(q, boxsize=[size[0], size[1], 1e9])
    gap = tree.sparse_distance_matrix(tree, float(d.max()), output_type="ndarray")
    near = gap[gap["i"] < gap["j"]]
    touching = int(np.sum(near["v"] < 0.5 * (d[near["i"]] + d[near["j"]])))
    share = touching / row["pairs"]
    work = {**limit.contact_flops(), "bytes": limit.contact_bytes(e)["bytes"]}
    peaks = in_new_process(limit.machine_peaks_on, cores()[0])
    floor = limit.contact_floor(work, peaks)
    per_pair = lambda rate: 1e9 * n / (rate * row["pairs"])  # noqa: E731
    lines = [f"The pair loop against this machine's floor ({n} spheres settled, {row['pairs']} listed pairs, "
             f"{touching} of them touching: a share of {share:.2f}; one contact = {work['flops']} flops "
             f"({work['div']} divisions, {work['sqrt']} square roots; counted in the compiled kernel) and "
             f"{work['bytes']} bytes; this machine: {peaks['scalar_gflops']:.1f} GFLOP/s scalar, "
             f"{peaks['simd_gflops']:.1f} vectorised, {peaks['sqrt_ns']:.2f} ns a square root, "
             f"{peaks['div_ns']:.2f} ns a division, {peaks['bandwidth_gbs']:.1f} GB/s on one core; a code's time is "
             "its whole step's, one core, over this bed's listed pairs, the floor the pairs' work alone, so a lower "
             "bound)", "", "| code | ns per listed pair-step | × the scalar floor |", "|---|---:|---:|"]
    scalar, simd = share * floor["floor_scalar_ns"], share * floor["floor_simd_ns"]
    codes = {"this engine": per_pair(row["core"])}
    if "liggghts" in row:
        codes["LIGGGHTS"] = per_pair(row["liggghts"])
    lines += [f"| {name} | {ns:.1f} | {ns / scalar:.1f} |" for name, ns in codes.items()]
    lines += [f"| floor, scalar arithmetic or memory | {scalar:.1f} | 1.0 |",
              f"| floor, vectorised arithmetic or memory | {simd:.1f} | {simd / scalar:.2f} |"]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dem.faces.bench", description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[8000, 32000],
                    help=f"shallow beds of {BASE} × 4^k spheres")
    ap.add_argument("--deep-sizes", type=int, nargs="*", default=[8000, 32000],
                    help=f"deep beds of {DEEP * BASE} × 4^k spheres")
    ap.add_argument("--settle-sphere-steps", type=int, default=SETTLE_SPHERE_STEPS)
    ap.add_argument("--sphere-steps", type=int, default=TIMED_SPHERE_STEPS,
                    help="sphere-steps timed per bed (steps = this / N, at least 200)")
    ap.add_argument("--effects-size", type=int, default=2000)
    ap.add_argument("--spin-size", type=int, default=8000, help="bed of the idle-thread table")
    ap.add_argument("--no-liggghts", action="store_true")
    ap.add_argument("--screens", nargs="*", default=["quick", "standard", "paper"],
                    help="fidelities of the screen-run benchmark")
    ap.add_argument("--screen-seconds", type=float, default=2.0,
                    help="simulated seconds of the screen in both codes (0: leave it out)")
    ap.add_argument("--only-screen-codes", action="store_true",
                    help="only the screen in both codes (a check; writes no bench.md)")
    ap.add_argument("--only-limit", action="store_true",
                    help=f"only the limit table ({LIMIT_SIZE} spheres, one core; writes figures/limit.md)")
    ap.add_argument("--only-compile", action="store_true",
                    help="only the compile table (writes figures/compile.md)")
    ap.add_argument("--first-test", action="store_true",
                    help="with --only-compile: also the first make test on an empty kernel cache (about 10 min; "
                         "writes figures/first_test.md, which a plain run keeps)")
    ap.add_argument("--only-order", action="store_true",
                    help="only the storage-order table (8000 spheres; writes figures/order.md)")
    a = ap.parse_args(argv)
    if a.first_test and not a.only_compile:
        ap.error("--first-test goes with --only-compile (it writes figures/first_test.md, which a plain run keeps)")
    if a.only_order:
        n = LIMIT_SIZE
        text = order_table(n, steps_for(n, a.settle_sphere_steps), steps_for(n, a.sphere_steps),
                           not a.no_liggghts and shutil.which("liggghts") is not None)
        print(text)
        save_text(text, "order.md")
        readme.update(with_pictures=False)           # the README's and the speed page's blocks
        return
    if a.only_compile:
        text = compile_table()
        print(text)
        save_text(text, "compile.md")
        if a.first_test:
            text = first_test_table()
            print("\n" + text)
            save_text(text, "first_test.md")
        readme.update(with_pictures=False)
        return
    with_l = not a.no_liggghts and shutil.which("liggghts") is not None
    if a.only_screen_codes:
        screen_codes(a.screen_seconds, with_l)
        return
    if a.only_limit:
        n = LIMIT_SIZE
        settle, steps = steps_for(n, a.settle_sphere_steps), steps_for(n, a.sphere_steps)
        d, p, lo, hi = settled_bed(n)
        e = Engine(bed_scene(d, p, lo, hi))
        e.advance(settle)
        row = {"n": n, "pairs": int(e.counters[PAIR_COUNT]), **one_core(n, settle, steps, with_l, cores()[0])}
        row["core"] = row.pop("engine")
        if not with_l:
            row.pop("liggghts")
        text = limit_table([row], n)
        print(text)
        save_text(text, "limit.md")
        readme.update(with_pictures=False)
        return
    out(f"Machine: {machine()}.\n")
    out(f"Settle scene: polydisperse sand 0.4–1.2 mm on steel, periodic x, y, a bed at rest: shallow "
          f"(a ~{LAYERS}-layer lattice of {BASE} collapsed in a preparation run, tiled 2 x 2 for larger N) or deep "
          f"({DEEP} times the spheres and layers on the same square); "
          f"dt = {DT:g} s, skin = "
          f"{SKIN * 1e3:g} mm; each code runs {a.settle_sphere_steps:.0e} sphere-steps on it, then "
          f"{a.sphere_steps:.0e} timed sphere-steps in {ROUNDS} rounds, each code's fastest round "
          "counting (a virtual machine's neighbours slow some rounds). One core: numba serial, LIGGGHTS one MPI rank, "
          f"both on cpu {cores()[0]} alone, taking turns round by round in new processes (the ratio per core is theirs); "
          "the machine (2 cores): this engine's threaded step on 2 threads (how a single run uses "
          "the cores; the same results bit for bit), this engine as two beds in two processes at "
          "once (how a campaign runs), LIGGGHTS on two MPI ranks.\n")
    head = ("| bed | N | steps | KE/particle settled (J) | settle M/s | settle 2 threads M/s | ×2 threads | "
            "vibrating M/s | vibrating 2 threads M/s | ×2 threads | 2 processes M/s | MB arrays | pairs | compile s | "
            f"settle on cpu {cores()[0]} M/s |")
    if with_l:
        head += (f" LIGGGHTS on cpu {cores()[0]} M/s | LIGGGHTS 2 ranks M/s | ratio per core | ratio per machine, 2 threads | "
                 "ratio per machine, 2 processes |")
    out(head)
    out("|" + "|".join("---:" for _ in range(head.count("|") - 1)) + "|")
    beds = [(n, False) for n in a.sizes] + [(n, True) for n in a.deep_sizes]
    rows = settle_table(beds, a.settle_sphere_steps, a.sphere_steps, with_l)
    save_figure(plot.bench(rows), "bench")
    if any(r["n"] == LIMIT_SIZE and not r["deep"] for r in rows):
        text = limit_table(rows, LIMIT_SIZE)
        out("\n" + text)
        save_text(text, "limit.md")
    if shutil.which("liggghts") is None:
        out("\n(LIGGGHTS not installed: `apt-get install liggghts` adds the peer column)")
    effect_table(a.effects_size, a.settle_sphere_steps, a.sphere_steps)
    core_table(a.spin_size, a.settle_sphere_steps, a.sphere_steps)
    n = a.spin_size
    rates = spin_rates(n, steps_for(n, a.settle_sphere_steps), steps_for(n, a.sphere_steps))
    out(f"\nThe threaded step's idle threads ({n} spheres, 2 threads, M sphere-steps/s, each in a new process)\n")
    out("| GOMP_SPINCOUNT | idle thread | M sphere-steps/s |")
    out("|---:|---|---:|")
    for spins, rate in rates.items():
        out(f"| {spins} | {'sleeps at once' if spins == 0 else 'spins, then sleeps (default)'} | {rate / 1e6:.2f} |")
    save_text(compile_table(), "compile.md")     # its own page block (figures/speed.md)
    n = LIMIT_SIZE
    save_text(order_table(n, steps_for(n, a.settle_sphere_steps), steps_for(n, a.sphere_steps), with_l), "order.md")
    out("\nOne screen run at 22 Hz, 2.2 mm, 39° (wall time includes the compile)\n")
    out("| fidelity | threads | wall s | compile s | M sphere-steps/s | mean residence t (s) | η at 0.6, 0.7 mm (%/s) |")
    out("|---|---:|---:|---:|---:|---:|---|")
    for fid in a.screens:
        screen_run(fid)
    if a.screen_seconds > 0:
        screen_codes(a.screen_seconds, with_l)
    out(f"\npeak resident memory of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    save_text("\n".join(LINES), "bench.md")
    readme.update(with_pictures=False)


if __name__ == "__main__":
    main()
