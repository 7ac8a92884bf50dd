"""The two numba decorators of the kernels: no Python error model (no division checks)."""
from functools import partial

from numba import njit

#: a compiled kernel
kernel = partial(njit, error_model="numpy")
#: a small function inlined into its caller at compile time
inline = partial(njit, inline="always", error_model="numpy")
