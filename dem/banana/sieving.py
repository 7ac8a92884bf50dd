"""Screening efficiency per unit time, Eq. 10 of the paper, and the readings of its t."""
from __future__ import annotations

import json
import warnings

import numpy as np

from dem.core.kernels.records import LOST, OVERSIZE, UNDERSIZE  # noqa: F401  (the fate codes of a screen run)

CUT_SIZES = (0.6e-3, 0.7e-3)   # m, the paper's two target sizes

#: the readings of t in Eq. 10, the default first
READINGS = ("residence", "process")


def check_cut_size(cut_size: float, diameter, hint: str = ""):
    """Raise ValueError unless ``cut_size`` (m) lies strictly inside the range of the feed's
    ``diameter`` (m), where Eq. 10 is defined; ``hint`` (what to change) ends the message."""
    lo, hi = np.min(diameter), np.max(diameter)
    if not lo < cut_size < hi:
        raise ValueError(f"cut_size = {cut_size * 1e3:.3g} mm is outside the feed's size range "
                         f"({lo * 1e3:.3g}, {hi * 1e3:.3g}) mm" + (f"; {hint}" if hint else ""))


def check_reading(reading: str):
    if reading not in READINGS:
        raise ValueError(f"reading = {reading!r} is not a reading of Eq. 10's t; allowed: {', '.join(READINGS)}")


def sieving_times(mass, release_time, landing_time, exit_time, end_time: float, finished: bool) -> dict:
    """t of Eq. 10 (s) under every reading, from per-particle ``mass`` (kg), ``release_time``,
    ``landing_time`` (first contact with the deck), ``exit_time`` (NaN: still on the screen)
    and the run's ``end_time`` (s); NaN under both for a run that is not ``finished``.

    - ``"residence"`` (the default): the mass-weighted mean over all fed particles of the
      time from first contact with the deck to leaving the screen. It is the screen's own
      sieving time, whatever the length of the feed: the paper's η of 42–69 %/s with a
      separation of at most 100 % needs t ≤ 2.4 s, shorter than its 6 s of feeding, so its
      t cannot span the whole process. The mass still on the screen when a finished run
      stops (at most 1 %, 10 % in the quick preset) counts to the end of the run (a lower
      bound for those particles).
    - ``"process"`` (the former reading): from the first release until the run's end rule
      (99 % of the fed mass off the screen) ends a finished run; with a long feed it is
      nearly the feed's duration in every run."""
    if not finished:
        return {r: float("nan") for r in READINGS}
    m = np.asarray(mass, float)
    residence = float(np.sum(m * residences(landing_time, exit_time, end_time)) / np.sum(m))
    return {"residence": residence, "process": float(end_time - np.min(release_time))}


def residences(landing_time, exit_time, end_time: float) -> np.ndarray:
    """Per particle, the time (s) from first contact with the deck (``landing_time``) to leaving
    the screen (``exit_time``); a particle still on the screen counts to ``end_time`` and one
    that never landed counts 0."""
    left = np.where(np.isfinite(exit_time), exit_time, end_time)
    return left - np.where(np.isfinite(landing_time), landing_time, left)


def sieving_time(run, reading: str = "residence") -> float:
    """t of Eq. 10 (s) of a screen run dataset under ``reading`` (see ``sieving_times``); NaN
    with a warning naming the run when it ended at its time limit with particles on the screen."""
    check_reading(reading)
    finished = bool(run.attrs["finished"])
    if not finished:
        warnings.warn(unfinished(run), stacklevel=2)
    return sieving_times(run["mass"].values, run["release_time"].values, run["landing_time"].values,
                         run["exit_time"].values, float(run["time"][-1]), finished)[reading]


def unfinished(run) -> str | None:
    """What an unfinished run (one that reached its time limit) means for η, naming the run and
    the particles still on the screen; None for a finished run."""
    if bool(run.attrs["finished"]):
        return None
    end = float(run["time"][-1])
    still = np.isnan(run["exit_time"].values) & (run["release_time"].values <= end)
    on, mass = int(still.sum()), run["mass"].values
    share = 100.0 * mass[still].sum() / mass.sum()
    return (f"{describe(run)} ended at its time limit of {end:g} s with "
            f"{on} of {run.sizes['particle']} particles ({share:.0f} % of the mass) still on the "
            "screen: where they would have gone is unknown, so it has no sieving time and η is NaN "
            "under every reading")


def describe(run) -> str:
    """'run f Hz, A mm, θ°, fidelity, seed s' of a screen run dataset (for messages)."""
    k = json.loads(run.attrs["scene"]).get("origin", {}).get("kwargs", {})
    if not k:
        return "the run"
    return (f"run {k['frequency_hz']:g} Hz, {k['amplitude_mm']:g} mm, {k['angle_deg']:g}°, "
            f"{k['fidelity']} fidelity, seed {k['seed']}")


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


def efficiency(run, cut_size: float, reading: str = "residence") -> float:
    """η (%/s) of a screen run dataset at ``cut_size`` (m), Eq. 10, with t under ``reading``
    (default: the mean residence time; see ``sieving_times``)."""
    return efficiency_parts(run["diameter"].values, run["mass"].values,
                            run["fate"].values == UNDERSIZE, sieving_time(run, reading),
                            cut_size)["eta"]
