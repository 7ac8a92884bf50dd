"""The generic DEM: the scene and its effects, the numba kernels, the engine that turns a scene into arrays and one compiled step, the run loop of trajectories, run files and their provenance."""
