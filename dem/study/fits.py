"""The empirical curves of Section 3.4 (Eqs. 11-13), screening efficiency per unit time y (%/s)
against one vibration parameter x, and their least-squares fits."""
from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.optimize

_SEARCH = np.linspace(-30.0, 30.0, 601)   # grid of q * max|u(x)|, the largest exponent q u(x)


@dataclass(frozen=True)
class Equation:
    """y = basis(x, q) @ theta: linear in the coefficients theta once the one nonlinear
    coefficient q is fixed; q enters the exponent as exp(-q u(x))."""
    number: int                                          # Eq. N of the paper
    variable: str                                        # what x is, with its unit
    names: tuple[str, ...]                               # coefficients in the paper's order
    nonlinear: str                                       # the name of q
    exponent: Callable[[np.ndarray], np.ndarray]         # u(x)
    basis: Callable[[np.ndarray, float], np.ndarray]     # (n, len(linear)) columns; q of shape
                                                         # (m, 1) gives a stack (m, n, len(linear))

    @property
    def linear(self) -> tuple[str, ...]:
        """The coefficients theta, in basis column order."""
        return tuple(n for n in self.names if n != self.nonlinear)

    def __call__(self, x, **coefficients: float) -> np.ndarray:
        """y (%/s) at x with the named coefficients."""
        x = np.asarray(x, dtype=float)
        theta = np.array([coefficients[n] for n in self.linear])
        return (self.basis(x.ravel(), coefficients[self.nonlinear]) @ theta).reshape(x.shape)


def _eq12_basis(x, b):
    """Eq. 12's basis columns [x^-3 exp(-b / x^3), 1]. A trial b far below 0 overflows the
    exponential to inf, which the fit then rejects: that is expected, not warned about."""
    with np.errstate(over="ignore"):
        return np.stack(np.broadcast_arrays(x ** -3.0 * np.exp(-b / x ** 3), 1.0), axis=-1)


EQUATIONS = {
    # Eq. 11: y = (a + b x + c x^2 + d x^3) exp(-p x)
    "frequency": Equation(11, "frequency (Hz)", ("a", "b", "c", "d", "p"), "p",
                          lambda x: x,
                          lambda x, p: np.vander(x, 4, increasing=True) * np.exp(-p * x)[..., None]),
    # Eq. 12: y = a / x^3 exp(-b / x^3) + c
    "amplitude": Equation(12, "amplitude (mm)", ("a", "b", "c"), "b",
                          lambda x: x ** -3.0,
                          _eq12_basis),
    # Eq. 13: y = (a + b / x^2) exp(-c / x)
    "angle": Equation(13, "vibration direction angle (deg)", ("a", "b", "c"), "c",
                      lambda x: 1.0 / x,
                      lambda x, c: np.exp(-c / x)[..., None] * np.stack([np.ones_like(x), x ** -2.0],
                                                                        axis=-1)),
}


@dataclass(frozen=True)
class FitResult:
    """A fitted curve: ``curve(x)`` gives y (%/s); ``rel_error`` is RelE (%) at the data;
    ``step``: the fit degenerated to a step onto a plateau (``is_step``)."""
    factor: str
    names: tuple[str, ...]
    coefficients: dict[str, float]
    rel_error: float
    curve: Callable[..., np.ndarray]
    step: bool = False


#: fitted values at every data point but one end that agree to this share are a plateau: 0.1 %,
#: far below the seeds' noise of η (2-5 %), so such a fit follows no variation of the data there
STEP = 1e-3


def is_step(x, y_fit) -> bool:
    """Whether fitted values ``y_fit`` at the data's ``x`` are one constant at every distinct x
    but the lowest or the highest (to ``STEP`` of their size): the curve jumps onto a plateau
    between two data points and follows nothing else of the data (the fit is degenerate)."""
    x, y_fit = np.asarray(x, float), np.asarray(y_fit, float)
    levels = np.unique(x)
    at = np.array([y_fit[x == v][0] for v in levels])
    flat = lambda v: np.ptp(v) <= STEP * np.max(np.abs(v))  # noqa: E731
    return bool(levels.size > 2 and (flat(at[1:]) or flat(at[:-1])))


def relative_error(y, y_fit) -> float:
    """RelE (%) = mean over the data points of |y_fit - y| / |y| x 100 %."""
    y, y_fit = np.asarray(y, dtype=float), np.asarray(y_fit, dtype=float)
    return float(np.mean(np.abs(y_fit - y) / np.abs(y)) * 100.0)


def _linear_solve(equation: Equation, x, y, q) -> tuple[np.ndarray, float]:
    """Least-squares theta at fixed q (columns scaled to unit norm) and the residual sum of
    squares."""
    basis = equation.basis(x, q)
    norms = np.linalg.norm(basis, axis=0)
    norms[norms == 0] = 1.0
    scaled, *_ = np.linalg.lstsq(basis / norms, y, rcond=None)
    theta = scaled / norms
    return theta, float(np.sum((basis @ theta - y) ** 2))


def _grid_rss(equation: Equation, x, y, qs) -> np.ndarray:
    """Residual sum of squares of the linear least-squares fit at each q of ``qs``, all at
    once (one QR factorisation per q of the stacked, column-scaled bases)."""
    basis = equation.basis(x, np.asarray(qs, dtype=float)[:, None])
    norms = np.linalg.norm(basis, axis=1, keepdims=True)
    q_factor, _ = np.linalg.qr(basis / np.where(norms == 0, 1.0, norms))
    residual = y - np.einsum("mnk,mk->mn", q_factor, np.einsum("mnk,n->mk", q_factor, y))
    return np.sum(residual ** 2, axis=1)


def _check(factor: str, x, y) -> tuple[Equation, np.ndarray, np.ndarray]:
    """Validated (equation, x, y)."""
    if factor not in EQUATIONS:
        raise ValueError(f"factor = {factor!r} is unknown; allowed: {', '.join(EQUATIONS)}")
    equation = EQUATIONS[factor]
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise ValueError(f"x and y must be 1-D of equal length, got shapes {x.shape} and {y.shape}")
    if np.unique(x).size < len(equation.names):
        raise ValueError(f"x has {np.unique(x).size} distinct points; Eq. {equation.number} has "
                         f"{len(equation.names)} coefficients, so at least that many are needed")
    if not (np.all(np.isfinite(x)) and np.all(x > 0)):
        raise ValueError(f"x, the {equation.variable}, must be finite and > 0")
    if not (np.all(np.isfinite(y)) and np.all(y != 0)):
        raise ValueError("y, the efficiency (%/s), must be finite and nonzero (RelE divides by y)")
    return equation, x, y


def fit(factor: str, x, y) -> FitResult:
    """Least-squares fit of the equation for ``factor`` ("frequency": Eq. 11, x in Hz;
    "amplitude": Eq. 12, x in mm; "angle": Eq. 13, x in degrees) to efficiencies y (%/s).

    Variable projection: a grid search and a bounded 1-D minimisation over the nonlinear
    coefficient, with linear least squares for the others inside, give the starting values
    of a joint ``curve_fit``, whose result is kept only where it lowers the residual.
    ``rel_error`` is RelE = mean over the data points of |y_fit - y| / |y| x 100 %."""
    equation, x, y = _check(factor, x, y)
    scale = np.max(np.abs(equation.exponent(x)))
    rss = _grid_rss(equation, x, y, _SEARCH / scale)
    i = int(np.argmin(rss))
    best = scipy.optimize.minimize_scalar(
        lambda s: _linear_solve(equation, x, y, s / scale)[1], method="bounded",
        bounds=(_SEARCH[max(i - 1, 0)], _SEARCH[min(i + 1, _SEARCH.size - 1)]),
        options={"xatol": 1e-12})
    q = best.x / scale
    theta, start_rss = _linear_solve(equation, x, y, q)
    solved = dict(zip(equation.linear, theta)) | {equation.nonlinear: q}
    start = {n: float(solved[n]) for n in equation.names}
    coefficients = _polish(equation, x, y, start, start_rss)
    curve = functools.partial(equation, **coefficients)
    return FitResult(factor, equation.names, coefficients, relative_error(y, curve(x)), curve, is_step(x, curve(x)))


def _polish(equation: Equation, x, y, start: dict, start_rss: float) -> dict:
    """Joint curve_fit of all coefficients from ``start``; the start where it does no better."""
    def model(x, *values):
        return equation(x, **dict(zip(equation.names, values)))

    with warnings.catch_warnings():
        # The covariance is not used; it is undefined when the points just determine the curve.
        warnings.simplefilter("ignore", scipy.optimize.OptimizeWarning)
        try:
            values, _ = scipy.optimize.curve_fit(model, x, y,
                                                 p0=[start[n] for n in equation.names])
        except RuntimeError:
            return start
    if np.sum((model(x, *values) - y) ** 2) >= start_rss:
        return start
    return {n: float(v) for n, v in zip(equation.names, values)}


@dataclass(frozen=True)
class Peak:
    """The maximum of a fitted curve over a range: location ``x`` (unit of the factor: Hz, mm
    or °), value ``y`` (%/s) and whether it lies inside the range (``interior``: False when the
    curve is highest at an end, i.e. it rises or falls over the whole range)."""
    x: float
    y: float
    interior: bool


#: the relative excess over the higher end below which a curve's maximum is a plateau's rounding
PLATEAU = 1e-9


def peak(curve: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, points: int = 1001) -> Peak:
    """Location and value of the maximum of ``curve`` (y in %/s of x) over [lo, hi]: the best
    of ``points`` evenly spaced x, refined by a bounded 1-D search between its neighbours. A
    curve whose best exceeds its higher end by no more than ``PLATEAU`` of its value (it
    rises to a plateau: the excess is rounding) is highest at that end: no interior peak."""
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(f"range [lo, hi] = [{lo!r}, {hi!r}]: allowed: finite lo < hi")
    if points < 3:
        raise ValueError(f"points = {points!r}: allowed: 3 or more")
    xs = np.linspace(lo, hi, points)
    ys = curve(xs)
    if not np.all(np.isfinite(ys)):
        raise ValueError(f"the curve is not finite everywhere on [{lo:g}, {hi:g}]")
    i = int(np.argmax(ys))
    end = 0 if ys[0] >= ys[-1] else points - 1
    if i in (0, points - 1) or ys[i] - ys[end] <= PLATEAU * abs(ys[i]):
        return Peak(float(xs[end]), float(ys[end]), False)
    best = scipy.optimize.minimize_scalar(lambda v: -float(curve(np.array([v]))[0]), method="bounded",
                                          bounds=(xs[i - 1], xs[i + 1]), options={"xatol": 1e-9 * (hi - lo)})
    if -best.fun < ys[i]:
        return Peak(float(xs[i]), float(ys[i]), True)
    return Peak(float(best.x), float(-best.fun), True)
