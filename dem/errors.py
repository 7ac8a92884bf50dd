"""Errors of the engine and the one range check every input goes through."""
from __future__ import annotations

import math


class InstabilityError(RuntimeError):
    """A run went numerically unstable; the message names the particle, the step and the cause."""


class StepTooLargeError(ValueError):
    """The requested time step is unsafe for the scene."""


def check_range(field: str, value, low: float, high: float, unit: str,
                closed_low: bool = False, closed_high: bool = False) -> float:
    """Return ``float(value)`` or raise ValueError naming ``field``, the value and the range."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected a number, got {value!r}") from None
    ok_low = v >= low if closed_low else v > low
    ok_high = v <= high if closed_high else v < high
    if not (math.isfinite(v) or (math.isinf(high) and v == high and closed_high)) or not (ok_low and ok_high):
        lo = "[" if closed_low else "("
        hi = "]" if closed_high else ")"
        u = f" {unit}" if unit else ""
        raise ValueError(f"{field} = {value!r} is outside the allowed range {lo}{low:g}, {high:g}{hi}{u}")
    return v
