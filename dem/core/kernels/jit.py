"""The numba decorators of the kernels: no Python error model (no division checks), machine
code cached on disk (numba's cache, beside each module in __pycache__), the threading
layer of the threaded step, and how many run-time checks LLVM's loop vectoriser may make.

The threaded step runs on OpenMP (numba's ``omp`` layer, GNU libgomp; environment.txt names
it). Between its parallel loops (several per step) a thread spins GOMP_SPINCOUNT times, about
tens of microseconds, then sleeps (OMP_WAIT_POLICY passive): waking a sleeping thread for
every loop costs much of the threaded throughput (``make bench`` measures both), and a run
that shares its cores with other processes (a campaign's workers) still does not spin
against them for long. NUMBA_THREADING_LAYER, OMP_WAIT_POLICY and GOMP_SPINCOUNT, where set,
win."""
import os
from functools import partial

import llvmlite.binding as llvm
import numba
from numba import njit

#: numba's threading layer for the threaded step (tbb, then workqueue, where libgomp is missing)
THREADING_LAYER = "omp"
numba.config.THREADING_LAYER_PRIORITY = [THREADING_LAYER] + [
    layer for layer in numba.config.THREADING_LAYER_PRIORITY if layer != THREADING_LAYER]
#: spins of an idle thread before it sleeps (libgomp's GOMP_SPINCOUNT; 0 would sleep at once)
SPIN_COUNT = 20_000
os.environ.setdefault("OMP_WAIT_POLICY", "passive")   # read by libgomp when numba first loads it
os.environ.setdefault("GOMP_SPINCOUNT", str(SPIN_COUNT))
#: the run-time checks of its assumptions (no index wraps) that LLVM's loop vectoriser makes
#: before it gives a loop up (its default, 16): a clump's half kick reads its body's rows from
#: ten arrays at two strides and needs more; vectorised, a screen's step takes ~10 % less, the
#: same bits (no operation is reordered)
SCEV_CHECKS = 32
llvm.set_option("", f"-vectorize-scev-check-threshold={SCEV_CHECKS}")

#: a compiled kernel
kernel = partial(njit, error_model="numpy", cache=True)
#: a compiled kernel without reference counts, for one called at every step with the records:
#: numba would count a reference to each of their arrays at each call (tens of atomic
#: operations a call, where its pruning gives up on a large function); it allocates nothing
lean_kernel = partial(njit, error_model="numpy", cache=True, _nrt=False)
#: a stage of a multi-threaded run: its prange loops run on numba's threads; numba's other
#: parallel rewrites (array expressions, comprehensions, stencils, fusion) are left off: the
#: stages have none of them, and their passes cost compile time
parallel_kernel = partial(njit, error_model="numpy", cache=True,
                          parallel=dict(comprehension=False, setitem=False, numpy=False, stencil=False, fusion=False,
                                        inplace_binop=False))
#: a small function inlined into its caller at compile time
inline = partial(njit, inline="always", error_model="numpy", cache=True)
