"""The feed: sizes (the two-population reading of Table 1), shapes, release times and spots."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dem.errors import check_range
from dem.model.shapes import SHAPE_NAMES


@dataclass(frozen=True)
class SizeDistribution:
    """Equal-count normal populations of virtual diameter (m), each truncated at ±``cap_sd``
    standard deviations and at ``minimum`` (the README's reading of "Mean 0.5 and 1.0 mm")."""

    means: tuple = (0.5e-3, 1.0e-3)
    sd: float = 0.1e-3
    cap_sd: float = 3.0
    minimum: float = 0.3e-3

    def __post_init__(self):
        check_range("SizeDistribution.minimum", self.minimum, 0.0, 0.1, "m")
        check_range("SizeDistribution.sd", self.sd, 0.0, 0.1, "m", closed_low=True)
        check_range("SizeDistribution.cap_sd", self.cap_sd, 0.0, math.inf, "")
        object.__setattr__(self, "means", tuple(np.atleast_1d(self.means).ravel().tolist()))
        if not self.means:
            raise ValueError("SizeDistribution.means: expected at least one mean (m)")
        for k, m in enumerate(self.means):     # a mean below the minimum would be redrawn forever
            check_range(f"SizeDistribution.means[{k}]", m, self.minimum, 0.1, "m", closed_low=True)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n diameters (m), population k = i mod len(means), shuffled."""
        pop = rng.permutation(np.arange(n) % len(self.means))
        mean = np.asarray(self.means)[pop]
        d = mean + self.sd * rng.standard_normal(n)
        while True:
            bad = (np.abs(d - mean) > self.cap_sd * self.sd) | (d < self.minimum)
            if not bad.any():
                return d
            d[bad] = mean[bad] + self.sd * rng.standard_normal(int(bad.sum()))

    @property
    def range(self) -> tuple:
        """(smallest, largest) diameter (m) the distribution can produce."""
        return (max(self.minimum, min(self.means) - self.cap_sd * self.sd),
                max(self.means) + self.cap_sd * self.sd)


@dataclass(frozen=True)
class Feed:
    """A particle factory: ``count`` particles at ``rate`` per second, shapes in equal shares,
    released at rest at random spots in the box ``lower``–``upper`` (m) with random
    orientations. The engine waits while a spot is occupied, so no release overlaps."""

    count: int
    rate: float
    lower: tuple
    upper: tuple
    sizes: SizeDistribution = SizeDistribution()
    shapes: tuple = SHAPE_NAMES

    def __post_init__(self):
        if int(self.count) != self.count or self.count < 1:
            raise ValueError(f"Feed.count = {self.count!r}: expected a whole number >= 1")
        check_range("Feed.rate", self.rate, 0.0, 1e7, "particles/s")

    def draw(self, rng: np.random.Generator) -> dict:
        """Per particle: diameter, shape, position, orientation, release_time."""
        n = int(self.count)
        d = self.sizes.sample(n, rng)
        shape = rng.permutation(np.array([self.shapes[k % len(self.shapes)] for k in range(n)], dtype=object))
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        pos = lo + (hi - lo) * rng.random((n, 3))
        q = rng.standard_normal((n, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        release = (np.arange(n) + 1) / self.rate
        return dict(diameter=d, shape=shape, position=pos, orientation=q, release_time=release)
