"""The two numba decorators of the kernels: no Python error model (no division checks), machine
code cached on disk (numba's cache, beside each module in __pycache__)."""
from functools import partial

from numba import njit

#: a compiled kernel
kernel = partial(njit, error_model="numpy", cache=True)
#: the compiled step of a multi-threaded run: its prange loops run on numba's threads
parallel_kernel = partial(njit, error_model="numpy", cache=True, parallel=True)
#: a small function inlined into its caller at compile time
inline = partial(njit, inline="always", error_model="numpy", cache=True)
