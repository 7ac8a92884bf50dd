"""The numba decorators of the kernels: no Python error model (no division checks), machine
code cached on disk (numba's cache, beside each module in __pycache__), and the threading
layer of the threaded step.

The threaded step runs on OpenMP (numba's ``omp`` layer, GNU libgomp; environment.txt names
it), whose threads wait passively between parallel loops: on a quiet machine it splits a step
best of numba's layers, and a threaded run that shares its cores with other processes (a
campaign's workers) does not spin against them. NUMBA_THREADING_LAYER and OMP_WAIT_POLICY,
where set, win."""
import os
from functools import partial

import numba
from numba import njit

#: numba's threading layer for the threaded step (tbb, then workqueue, where libgomp is missing)
THREADING_LAYER = "omp"
numba.config.THREADING_LAYER_PRIORITY = [THREADING_LAYER] + [
    layer for layer in numba.config.THREADING_LAYER_PRIORITY if layer != THREADING_LAYER]
os.environ.setdefault("OMP_WAIT_POLICY", "passive")   # read by libgomp when numba first loads it

#: a compiled kernel
kernel = partial(njit, error_model="numpy", cache=True)
#: the compiled step of a multi-threaded run: its prange loops run on numba's threads
parallel_kernel = partial(njit, error_model="numpy", cache=True, parallel=True)
#: a small function inlined into its caller at compile time
inline = partial(njit, inline="always", error_model="numpy", cache=True)
