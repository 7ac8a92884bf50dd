"""Walls, their motions and the domain box (SI units)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dem.errors import check_range


def _unit(field: str, v) -> tuple[float, float, float]:
    a = np.asarray(v, float)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) == 0.0:
        raise ValueError(f"{field} = {v!r}: expected a non-zero 3-vector")
    return tuple(float(x) for x in a / np.linalg.norm(a))


def _vec(field: str, v) -> tuple[float, float, float]:
    a = np.asarray(v, float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{field} = {v!r}: expected a finite 3-vector")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class Vibration:
    """Rigid linear harmonic motion u(t) = A sin(2π f t) ê: ``frequency`` f (Hz),
    ``amplitude`` A (m), ``direction`` ê (normalised on construction)."""

    frequency: float
    amplitude: float
    direction: tuple = (0.0, 0.0, 1.0)

    def __post_init__(self):
        check_range("Vibration.frequency", self.frequency, 0.0, 1e4, "Hz", closed_low=True)
        check_range("Vibration.amplitude", self.amplitude, 0.0, 0.1, "m", closed_low=True)
        object.__setattr__(self, "direction", _unit("Vibration.direction", self.direction))

    @property
    def omega(self) -> float:
        """Angular frequency 2πf in rad/s."""
        return 2.0 * math.pi * self.frequency

    @property
    def peak_speed(self) -> float:
        """A ω in m/s."""
        return self.amplitude * self.omega

    def displacement(self, t):
        """u(t) in m, shape (..., 3)."""
        return np.multiply.outer(self.amplitude * np.sin(self.omega * np.asarray(t)), self.direction)

    def velocity(self, t):
        """du/dt in m/s, shape (..., 3)."""
        return np.multiply.outer(self.peak_speed * np.cos(self.omega * np.asarray(t)), self.direction)


@dataclass(frozen=True)
class Plane:
    """An infinite one-sided wall through ``point`` (m) pushing along its unit ``normal``;
    a particle touches it from the side the normal points to. ``motion``: None or Vibration."""

    point: tuple
    normal: tuple
    material: str
    motion: Vibration | None = None

    def __post_init__(self):
        object.__setattr__(self, "point", _vec("Plane.point", self.point))
        object.__setattr__(self, "normal", _unit("Plane.normal", self.normal))
        if self.motion is not None and not isinstance(self.motion, Vibration):
            raise ValueError(f"Plane.motion: expected None or dem.Vibration, got {self.motion!r}")


@dataclass(frozen=True)
class Box:
    """The domain: ``lower``/``upper`` corners (m) and, per axis, ``periodic`` or closed.
    A particle whose centre leaves a closed side is removed from the run and counted."""

    lower: tuple
    upper: tuple
    periodic: tuple = (False, False, False)

    def __post_init__(self):
        lo, hi = _vec("Box.lower", self.lower), _vec("Box.upper", self.upper)
        for k in range(3):
            if not hi[k] > lo[k]:
                raise ValueError(f"Box.upper[{k}] = {hi[k]} must exceed Box.lower[{k}] = {lo[k]}")
        per = tuple(bool(p) for p in self.periodic)
        if len(per) != 3:
            raise ValueError(f"Box.periodic = {self.periodic!r}: expected three booleans")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "periodic", per)

    @property
    def size(self) -> np.ndarray:
        """Edge lengths (m)."""
        return np.subtract(self.upper, self.lower)
