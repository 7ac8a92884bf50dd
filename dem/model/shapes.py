"""The six clump shapes (identical glued spheres) and their rigid-body mass properties.

A shape is a set of sphere centres in units of the sphere radius, neighbouring centres one
radius apart. Mass, centre of mass and inertia come from the volume of the *union* of the
spheres (overlaps counted once); the clump's size is its virtual diameter (Eq. 9).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

_H = np.sqrt(3.0) / 2.0
#: sphere centres of each shape, in sphere radii
SHAPES: dict[str, tuple[tuple[float, float, float], ...]] = {
    "sphere": ((0.0, 0.0, 0.0),),
    "dimer": ((-0.5, 0.0, 0.0), (0.5, 0.0, 0.0)),
    "trimer": ((-1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
    "triangle": ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.5, _H, 0.0)),
    "tetrahedron": ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.5, _H, 0.0),
                    (0.5, _H / 3.0, np.sqrt(2.0 / 3.0))),
    "quad": ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 1.0, 0.0)),
}
SHAPE_NAMES = tuple(SHAPES)


@dataclass(frozen=True)
class UnitShape:
    """Mass properties of a shape made of unit-radius spheres at unit density.

    ``offsets`` (k, 3): sphere centres relative to the centre of mass, in the principal
    frame; ``volume``; ``inertia`` (3,): principal moments of inertia (ρ = 1)."""

    name: str
    offsets: np.ndarray
    volume: float
    inertia: np.ndarray

    @property
    def virtual_diameter(self) -> float:
        """d_v = (6V/π)^(1/3) of the unit shape (Eq. 9)."""
        return virtual_diameter(self.volume)


def virtual_diameter(volume):
    """Eq. 9: diameter (m) of the sphere of equal ``volume`` (m³)."""
    return np.cbrt(6.0 * np.asarray(volume) / np.pi)


def union_moments(centres: np.ndarray, n: int = 600) -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, first moments (3,) and second moments (3, 3) of a union of unit spheres.

    Exact along z (union of chords per column), midpoint rule on an n × n grid in x, y."""
    c = np.asarray(centres, float)
    lo, hi = c[:, :2].min(0) - 1.0, c[:, :2].max(0) + 1.0
    hx, hy = (hi - lo) / n
    x = lo[0] + hx * (np.arange(n) + 0.5)
    y = lo[1] + hy * (np.arange(n) + 0.5)
    X, Y = (a.ravel() for a in np.meshgrid(x, y, indexing="ij"))
    rho2 = (X[:, None] - c[None, :, 0]) ** 2 + (Y[:, None] - c[None, :, 1]) ** 2
    half = np.sqrt(np.clip(1.0 - rho2, 0.0, None))
    inside = rho2 < 1.0
    far = 1e9
    a = np.where(inside, c[None, :, 2] - half, far)
    b = np.where(inside, c[None, :, 2] + half, far)
    order = np.argsort(a, axis=1)
    a, b = np.take_along_axis(a, order, 1), np.take_along_axis(b, order, 1)
    m = np.zeros((X.size, 3))   # ∫ z^p dz, p = 0, 1, 2, over the union of chords
    cur_a, cur_b = a[:, 0].copy(), b[:, 0].copy()

    def close(sel):
        for p in range(3):
            m[sel, p] += (cur_b[sel] ** (p + 1) - cur_a[sel] ** (p + 1)) / (p + 1)

    for k in range(1, c.shape[0]):
        gap = a[:, k] > cur_b
        close(gap)
        cur_a = np.where(gap, a[:, k], cur_a)
        cur_b = np.where(gap, b[:, k], np.maximum(cur_b, b[:, k]))
    close(np.ones(X.size, bool))
    w = hx * hy
    vol = w * m[:, 0].sum()
    first = w * np.array([(X * m[:, 0]).sum(), (Y * m[:, 0]).sum(), m[:, 1].sum()])
    second = w * np.array([
        [(X * X * m[:, 0]).sum(), (X * Y * m[:, 0]).sum(), (X * m[:, 1]).sum()],
        [0.0, (Y * Y * m[:, 0]).sum(), (Y * m[:, 1]).sum()],
        [0.0, 0.0, m[:, 2].sum()]])
    second = np.triu(second) + np.triu(second, 1).T
    return vol, first, second


@lru_cache(maxsize=None)
def unit_shape(name: str) -> UnitShape:
    """Mass properties of shape ``name`` (one of SHAPE_NAMES) built from unit spheres."""
    if name not in SHAPES:
        raise ValueError(f"shape = {name!r} is not a known shape; allowed: {', '.join(SHAPE_NAMES)}")
    c = np.array(SHAPES[name], float)
    if c.shape[0] == 1:
        return UnitShape(name, np.zeros((1, 3)), 4.0 / 3.0 * np.pi, np.full(3, 8.0 / 15.0 * np.pi))
    vol, first, second = union_moments(c)
    com = first / vol
    cov = second - vol * np.outer(com, com)          # ∫ r r^T about the centre of mass
    inertia_tensor = np.trace(cov) * np.eye(3) - cov
    moments, axes = np.linalg.eigh(inertia_tensor)
    offsets = (c - com) @ axes                          # into the principal frame
    offsets[np.abs(offsets) < 1e-12] = 0.0
    return UnitShape(name, offsets, float(vol), moments)


def constants_digest() -> str:
    """12 hex digits of the mass constants of every shape as this machine computes them.

    The grid sums and the eigen-decomposition above run on numpy's and LAPACK's code paths
    for the machine's CPU, so their last bits (and with them a run's trajectories, bit for
    bit) can differ between CPU types; machines with the same digest compute the same bits."""
    h = hashlib.sha256()
    for name in SHAPE_NAMES:
        u = unit_shape(name)
        h.update(name.encode() + np.float64(u.volume).tobytes() + u.inertia.tobytes() + u.offsets.tobytes())
    return h.hexdigest()[:12]
