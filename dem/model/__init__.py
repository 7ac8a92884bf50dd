"""The model's parts, plain Python with no numba: materials and pair constants, clump shapes and their mass properties, particles, geometry (box, planes, vibration) and the woven-wire deck."""
