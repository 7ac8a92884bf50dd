"""The digits every written number keeps: one rule for the tables (CSV, Markdown), the
README's generated blocks and the figures, which are drawn from the same rounded values.

A number keeps ``SIGNIFICANT`` significant digits. η's seed noise is 4-6 % of it
(figures/tableA1_seed_noise.md), so its first two digits are what that noise supports; two
more are kept so that the coefficients of Eqs. 11-13 (whose terms cancel) still give their
curve to about 1 %. The digits dropped are those in which the same runs give different
numbers on different CPU types (the fits, statsmodels and LAPACK take code paths chosen for
the CPU: the 7th-9th digit) or when η moves by 1e-9: those write the same bytes, save for a
value that lies within such a difference of a rounding boundary.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

SIGNIFICANT = 4


def _number(v):
    """One value: a float rounded to ``SIGNIFICANT`` digits (-0.0 as 0.0); anything else
    (ints, bools, text, NaN, inf) as it is."""
    if isinstance(v, (float, np.floating)) and math.isfinite(v):
        return float(f"{float(v):.{SIGNIFICANT - 1}e}") + 0.0
    return v


def rounded(values):
    """``values`` with every float rounded to ``SIGNIFICANT`` significant digits: a number,
    a numpy array, a pandas Series or DataFrame (its index and columns' labels included)."""
    import pandas as pd
    if isinstance(values, pd.DataFrame):
        out = values.apply(rounded)
        out.index = rounded(values.index)
        return out
    if isinstance(values, pd.MultiIndex):
        return values.set_levels([rounded(level) for level in values.levels])
    if isinstance(values, pd.Index):
        return values.map(_number) if values.dtype.kind in "fO" else values
    if isinstance(values, pd.Series):
        out = values.map(_number) if values.dtype.kind in "fO" else values.copy()
        out.index = rounded(values.index)
        return out.astype(values.dtype) if values.dtype.kind == "f" else out
    if isinstance(values, np.ndarray):
        return np.vectorize(_number, otypes=[values.dtype])(values) if values.dtype.kind == "f" else values
    if isinstance(values, numbers.Number):
        return _number(values)
    return values


def text(v) -> str:
    """A float as its rounded value in the fewest characters: 155.777 as "155.8", 12202.0 as
    "12200", 4.7e-12 as "4.7e-12"."""
    r = _number(v)
    s = repr(float(r))
    return s[:-2] if s.endswith(".0") else s
