"""Study results recomputed for the tests with numpy and pandas alone, not with ``dem.study``:
the L16 range analysis (group-bys and argmax) and the peak of an Eq. 11 least-squares fit."""
from __future__ import annotations

import numpy as np
import pandas as pd

SETTING = ["frequency_hz", "amplitude_mm", "angle_deg"]


def l16(frame: pd.DataFrame, eta: str) -> dict:
    """The L16 result of ``frame`` (one row per run: its setting in SETTING's columns and η in
    column ``eta``): the seed mean per setting, then per factor (A, B, C) the mean over the 4
    settings at each of its values (Table 3's levels 1-4, ascending), the optimum their argmax,
    the order by their range (max − min), the setting of the optimum and η's range over the 16."""
    assert np.isfinite(frame[eta]).all(), "every L16 run finished"
    means = frame.groupby(SETTING)[eta].mean()
    assert len(means) == 16
    levels, ranges, best = [], {}, []
    for letter, column in zip("ABC", SETTING):
        k = means.groupby(level=column).mean().sort_index()
        levels.append(f"{letter}{int(np.argmax(k.to_numpy())) + 1}")
        ranges[letter] = k.max() - k.min()
        best.append(k.idxmax())
    return {"seeds": len(frame) // 16, "optimum": "".join(levels),
            "order": " > ".join(sorted(ranges, key=ranges.get, reverse=True)),
            "setting": "{:g} Hz, {:g} mm, {:g}°".format(*best), "eta_min": means.min(), "eta_max": means.max()}


def eq11_peak(x, y, p_step: float = 5e-6, x_step: float = 1e-4) -> float:
    """The x of the highest point of y = (a + b x + c x² + d x³) e^(−p x) fitted to (x, y) by
    least squares: every p on a grid of ``p_step`` up to 1 (the cubic's coefficients by
    ``numpy.linalg.lstsq`` at each), the p of the least residual, its curve's maximum on a grid
    of ``x_step`` over the swept range; the grids' steps bound the error."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ps = np.arange(p_step, 1.0, p_step)
    basis = np.vander(x, 4, increasing=True)[None] * np.exp(-ps[:, None] * x)[..., None]
    q, _ = np.linalg.qr(basis)
    rss = np.sum((y - np.einsum("mnk,mk->mn", q, np.einsum("mnk,n->mk", q, y))) ** 2, axis=1)
    p = ps[int(np.argmin(rss))]
    theta = np.linalg.lstsq(np.vander(x, 4, increasing=True) * np.exp(-p * x)[:, None], y, rcond=None)[0]
    xs = np.arange(x.min(), x.max() + x_step / 2, x_step)
    return float(xs[np.argmax((np.vander(xs, 4, increasing=True) * np.exp(-p * xs)[:, None]) @ theta)])
