"""The numba decorators of the kernels: no Python error model (no division checks), compiled
code cached on disk (see ``dem.kernels.assemble`` for the step)."""
from functools import partial

from numba import njit

#: a compiled kernel
kernel = partial(njit, error_model="numpy", cache=True)
#: a compiled kernel whose ``prange`` loops run on every thread numba is given
parallel_kernel = partial(njit, error_model="numpy", cache=True, parallel=True)
#: a small function inlined into its caller at compile time
inline = partial(njit, inline="always", error_model="numpy")
