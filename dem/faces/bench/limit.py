"""How far the pair loop is from what this machine allows.

The work of one contact (a listed pair that touches: its separation, the Hertz–Mindlin law
with friction and rolling, the spring's history and both bodies' sums) is counted from the
compiled kernel itself: the machine code of ``one_contact``, which inlines the step's own
``separation``, ``sphere_state``, ``pair_contact`` and ``add_to_body``, with both branches of
every test counted (an upper bound of what one contact executes); its bytes from the rows of
the engine's arrays it touches. This machine's
peaks are measured: a STREAM-like triad for memory bandwidth, and the throughput of
independent double-precision multiply-adds (scalar, and in a loop the compiler vectorises),
square roots and divisions. The floor of a contact is the larger of its arithmetic at those
rates and its bytes at that bandwidth.
"""
from __future__ import annotations

import re
import time

import numpy as np
from numba import njit

from dem.core.kernels import step

#: machine instructions counted in the kernel's own function, by kind (AVX scalar double forms;
#: a packed form counts its lanes)
_OPS = {"add/sub": r"v(?:add|sub)(sd|pd)", "mul": r"vmul(sd|pd)", "fma": r"vf[nm]*(?:add|sub)\d+(sd|pd)",
        "div": r"vdiv(sd|pd)", "sqrt": r"vsqrt(sd|pd)"}


@njit(error_model="numpy")
def one_contact(i, j, p, dt, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat, estar, gstar, damp, mu, mur,
                phist, bforce, btorque, broll):
    """One listed pair (i, j), slot p, as the pair loop handles it when it touches."""
    si = step.sphere_state(i, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat)
    dx, dy, dz, r2, rs = step.separation(si[0], si[1], si[2], si[3], sx[j, 0], sx[j, 1], sx[j, 2], srad[j], 1.0,
                                         1.0, 1.0, False, True, False)
    if r2 >= rs * rs:
        return
    sj = step.sphere_state(j, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat)
    mat = step.pair_material(si[4], sj[4], estar, gstar, damp, mu, mur)
    out = step.pair_contact(si, sj, dx, dy, dz, r2, dt, mat, phist[p, 0], phist[p, 1], phist[p, 2], phist[p, 3])
    phist[p, 0], phist[p, 1], phist[p, 2], phist[p, 3] = out[13], out[14], out[15], out[16]
    step.add_to_body(step.body_of(sbody, i), out[2], out[3], out[4], out[5], out[6], out[7], out[11],
                     bforce, btorque, broll)
    step.add_to_body(step.body_of(sbody, j), -out[2], -out[3], -out[4], -out[8], -out[9], -out[10], out[12],
                     bforce, btorque, broll)


def _arguments():
    """Two touching spheres of sand on a pair slot: arguments of ``one_contact``."""
    f8 = np.float64
    x = np.array([[0.0, 0.0, 0.0], [0.99e-3, 0.0, 0.0]])
    z3 = np.zeros((2, 3))
    mat = np.ones((1, 1))
    return (0, 1, 0, 1e-6, x.copy(), z3.copy(), z3.copy(), np.full(2, 1e-6), z3.copy(), x.copy(),
            np.full(2, 0.5e-3), np.arange(2, dtype=np.int64), np.zeros(2, np.int64), mat * 1e8, mat * 4e7,
            mat * 0.5, mat * 0.5, mat * 0.01, np.zeros((1, 4), f8), z3.copy(), z3.copy(), np.zeros(2))


def _kernel_asm() -> list:
    """The instructions of ``one_contact``'s own function (not its Python wrapper)."""
    one_contact(*_arguments())
    lines = next(iter(one_contact.inspect_asm().values())).splitlines()
    start = next(i for i, line in enumerate(lines) if re.match(r"^_ZN\w*one_contact\w*:$", line))
    end = next(i for i in range(start, len(lines)) if lines[i].startswith(".Lfunc_end"))
    return [line.split()[0] for line in lines[start:end] if line.startswith("\t") and not line.strip().startswith(".")]


def contact_flops() -> dict:
    """Floating-point instructions of one contact by kind, counted in the compiled kernel
    (``_OPS``; both branches of each test), and the flops they make (an FMA counts two)."""
    ops = _kernel_asm()
    counts = {}
    for kind, pattern in _OPS.items():
        found = [re.fullmatch(pattern, op) for op in ops]
        counts[kind] = sum((2 if m.group(1) == "pd" else 1) for m in found if m)
    counts["flops"] = sum(counts.values()) + counts["fma"]
    return counts


def contact_bytes(e) -> dict:
    """Bytes one contact moves in the engine ``e``'s arrays (its layout, rows as stored): the
    listed sphere's index, its position, radius, body and material, its body's velocity,
    angular velocity, mass and last force (read); the pair's spring and normal force (read
    and written); the second body's force, torque and rolling sums (read and written). The
    first sphere's own are read once for all its pairs and left out."""
    row = lambda a: int(a[0].nbytes) if a.ndim > 1 else int(a.itemsize)  # noqa: E731
    read = e.pj.itemsize + sum(row(a) for a in (e.sx, e.srad, e.sbody, e.smat, e.bv, e.bw, e.bmass, e.bprev))
    both = row(e.phist) + sum(row(a) for a in (e.bforce, e.btorque, e.broll))
    return {"read": read, "written": both, "bytes": read + 2 * both}


@njit(error_model="numpy")
def _madd(n, x):
    """16 independent chains of y = y·x + c, 32 n flops: enough chains to keep every
    multiply and add unit busy, and nothing a compiler can vectorise away."""
    a = np.ones(16)
    c = np.arange(1.0, 17.0) * 1e-9
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15 = a
    c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11, c12, c13, c14, c15 = c
    for _ in range(n):
        a0, a1, a2, a3 = a0 * x + c0, a1 * x + c1, a2 * x + c2, a3 * x + c3
        a4, a5, a6, a7 = a4 * x + c4, a5 * x + c5, a6 * x + c6, a7 * x + c7
        a8, a9, a10, a11 = a8 * x + c8, a9 * x + c9, a10 * x + c10, a11 * x + c11
        a12, a13, a14, a15 = a12 * x + c12, a13 * x + c13, a14 * x + c14, a15 * x + c15
    return a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + a8 + a9 + a10 + a11 + a12 + a13 + a14 + a15


@njit(error_model="numpy")
def _axpy(n, a, b):
    """b = b·0.999 + a over a cache-resident array, n times: 2 flops per element, vectorised."""
    for _ in range(n):
        for k in range(a.size):
            b[k] = b[k] * 0.999 + a[k]
    return b[0]


@njit(error_model="numpy")
def _sqrt_div(n, a, b, which):
    """b = √a (which 0) or b = 1/a (which 1) over a cache-resident array, n times."""
    for _ in range(n):
        if which == 0:
            for k in range(a.size):
                b[k] = np.sqrt(a[k])
        else:
            for k in range(a.size):
                b[k] = 1.0 / a[k]
    return b[0]


@njit(error_model="numpy")
def _triad(a, b, c, s):
    """STREAM's triad a = b + s·c, one core (a threaded loop cannot start in a forked child)."""
    for k in range(a.size):
        a[k] = b[k] + s * c[k]


def _best(f, *args, rounds: int = 5) -> float:
    """The shortest of ``rounds`` timed calls of f(*args) (s), after one untimed call."""
    f(*args)
    best = np.inf
    for _ in range(rounds):
        t = time.perf_counter()
        f(*args)
        best = min(best, time.perf_counter() - t)
    return best


def machine_peaks(n: int = 20_000_000, bytes_: int = 256 * 2 ** 20) -> dict:
    """This machine's measured peaks on one core: GFLOP/s of scalar multiply-adds and of a
    vectorised one, ns per square root and per division (vectorised loops over an array in
    the L1 cache), and the memory bandwidth of a triad (GB/s, 24 bytes per element) on one
    core."""
    small = np.linspace(1.0, 2.0, 512)
    out = np.empty_like(small)
    reps = max(1, n // small.size)
    big = bytes_ // 24
    a, b, c = np.zeros(big), np.ones(big), np.ones(big)
    return {"scalar_gflops": 32 * n / _best(_madd, n, 0.999999) / 1e9,
            "simd_gflops": 2 * reps * small.size / _best(_axpy, reps, small, out) / 1e9,
            "sqrt_ns": _best(_sqrt_div, reps, small, out, 0) / (reps * small.size) * 1e9,
            "div_ns": _best(_sqrt_div, reps, small, out, 1) / (reps * small.size) * 1e9,
            "bandwidth_gbs": 24 * big / _best(_triad, a, b, c, 0.5) / 1e9}


def contact_floor(work: dict, peaks: dict) -> dict:
    """``work``: ``contact_flops`` with ``contact_bytes``' "bytes"."""
    """The floor (ns) of one contact: its arithmetic at the scalar and at the vectorised rate
    (the additions and multiplications at the multiply-add rate, each square root and division
    at its own), its bytes at the triad's bandwidth, and the larger of arithmetic and memory."""
    plain = work["flops"] - work["div"] - work["sqrt"]
    slow = work["sqrt"] * peaks["sqrt_ns"] + work["div"] * peaks["div_ns"]
    scalar = plain / peaks["scalar_gflops"] + slow
    simd = plain / peaks["simd_gflops"] + slow
    memory = work["bytes"] / peaks["bandwidth_gbs"]
    return {"arithmetic_scalar_ns": scalar, "arithmetic_simd_ns": simd, "memory_ns": memory,
            "floor_scalar_ns": max(scalar, memory), "floor_simd_ns": max(simd, memory)}


def machine_peaks_on(cpu: int) -> dict:
    """``machine_peaks`` on core ``cpu`` alone."""
    import os
    os.sched_setaffinity(0, {cpu})
    return machine_peaks()
