"""numba kernels: they know arrays and numbers only, never a scene object."""
