"""Screening efficiency per unit time, Eq. 10 of the paper."""
from __future__ import annotations

import numpy as np

CUT_SIZES = (0.6e-3, 0.7e-3)   # m, the paper's two target sizes
UNDERSIZE, OVERSIZE, LOST = 1, 2, 3   # fate codes of a screen run


def check_cut_size(cut_size: float, diameter, hint: str = ""):
    """Raise ValueError unless ``cut_size`` (m) lies strictly inside the range of the feed's
    ``diameter`` (m), where Eq. 10 is defined; ``hint`` (what to change) ends the message."""
    lo, hi = np.min(diameter), np.max(diameter)
    if not lo < cut_size < hi:
        raise ValueError(f"cut_size = {cut_size * 1e3:.3g} mm is outside the feed's size range "
                         f"({lo * 1e3:.3g}, {hi * 1e3:.3g}) mm" + (f"; {hint}" if hint else ""))


def efficiency_parts(diameter, mass, undersize, duration, cut_size):
    """Eq. 10 and its parts from per-particle virtual ``diameter`` (m), ``mass`` (kg), an
    ``undersize`` mask and the sieving ``duration`` t (s).

    Returns dict(eta %/s, m_s1, m_s2, m_l1, m_l2 kg, t s): M_S1 fine mass in the undersize,
    M_S2 all fine mass, M_L1 coarse mass in the undersize, M_L2 all coarse mass."""
    d, m, u = np.asarray(diameter), np.asarray(mass), np.asarray(undersize, bool)
    check_cut_size(cut_size, d)
    fine = d < cut_size
    m_s1, m_s2 = m[fine & u].sum(), m[fine].sum()
    m_l1, m_l2 = m[~fine & u].sum(), m[~fine].sum()
    eta = (m_s1 / m_s2 - m_l1 / m_l2) * 100.0 / duration
    return dict(eta=float(eta), m_s1=float(m_s1), m_s2=float(m_s2), m_l1=float(m_l1),
                m_l2=float(m_l2), t=float(duration))


def efficiency(run, cut_size: float) -> float:
    """η (%/s) of a screen run dataset at ``cut_size`` (m), Eq. 10."""
    return efficiency_parts(run["diameter"].values, run["mass"].values,
                            run["fate"].values == UNDERSIZE, float(run.attrs["sieving_time"]),
                            cut_size)["eta"]
