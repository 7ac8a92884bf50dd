"""Particles: spheres or rigid clumps of glued spheres (shapes of ``dem.model.shapes``)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dem.model.shapes import SHAPE_NAMES, unit_shape


def _array(field: str, value, shape, default=0.0) -> np.ndarray:
    a = np.full(shape, default, float) if value is None else np.array(value, float)
    if a.shape != shape:
        raise ValueError(f"Particles.{field}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"Particles.{field}: values must be finite")
    return a


@dataclass(frozen=True, eq=False)
class Particles:
    """A group of particles of one ``material``.

    diameter (N,) m: the sphere diameter, or for a clump its virtual diameter (Eq. 9);
    position (N, 3) m: centres of mass; velocity (N, 3) m/s; angular_velocity (N, 3) rad/s;
    shape: None (spheres), one name or N names from ``dem.model.shapes.SHAPE_NAMES``;
    orientation (N, 4): unit quaternions (w, x, y, z) body → world, default identity;
    release_time (N,) s: when each particle enters the run (default 0)."""

    material: str
    diameter: object
    position: object
    velocity: object = None
    angular_velocity: object = None
    shape: object = None
    orientation: object = None
    release_time: object = None

    def __post_init__(self):
        d = np.atleast_1d(np.array(self.diameter, float))
        n = d.size
        if n == 0:
            raise ValueError("Particles.diameter: at least one particle is required")
        if not np.all(np.isfinite(d)) or np.any(d <= 0):
            raise ValueError(f"Particles.diameter: every diameter must be > 0 m, got min {d.min()!r}")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("diameter", d)
        set_("position", _array("position", self.position, (n, 3)))
        set_("velocity", _array("velocity", self.velocity, (n, 3)))
        set_("angular_velocity", _array("angular_velocity", self.angular_velocity, (n, 3)))
        shape = self.shape
        names = np.full(n, "sphere" if shape is None else shape, dtype=object) \
            if shape is None or isinstance(shape, str) else np.array(list(shape), dtype=object)
        if names.shape != (n,):
            raise ValueError(f"Particles.shape: expected one name or {n} names, got {names.shape[0]}")
        bad = sorted(set(names) - set(SHAPE_NAMES))
        if bad:
            raise ValueError(f"Particles.shape: unknown shape {bad[0]!r}; allowed: {', '.join(SHAPE_NAMES)}")
        set_("shape", names)
        q = _array("orientation", self.orientation, (n, 4))
        if self.orientation is None:
            q[:, 0] = 1.0
        norm = np.linalg.norm(q, axis=1)
        if np.any(norm < 1e-12):
            raise ValueError("Particles.orientation: quaternions must be non-zero")
        set_("orientation", q / norm[:, None])
        rt = _array("release_time", self.release_time, (n,))
        if np.any(rt < 0):
            raise ValueError("Particles.release_time: must be >= 0 s")
        set_("release_time", rt)

    def __len__(self) -> int:
        return self.diameter.size

    @property
    def is_sphere(self) -> np.ndarray:
        """(N,) bool: True where the particle is a single sphere."""
        return self.shape == "sphere"

    def sphere_radius(self) -> np.ndarray:
        """(N,) m: radius of the spheres each particle is glued from."""
        virtual = np.empty(self.diameter.shape)
        for name in np.unique(self.shape):
            virtual[self.shape == name] = unit_shape(name).virtual_diameter
        return self.diameter / virtual

    def to_dict(self) -> dict:
        """Plain lists, for the run's attrs."""
        return {k: (getattr(self, k).tolist() if k != "material" else self.material)
                for k in ("material", "diameter", "position", "velocity", "angular_velocity",
                          "shape", "orientation", "release_time")}
