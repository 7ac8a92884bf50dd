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


#: a run that reached its time limit has stopped leaving (only particles wedged in the
#: apertures remain, pegged) when every particle was released and none has left the screen in
#: its last STALL_SECONDS of simulated time (s): at least 15 vibration periods at 15 Hz, while a
#: screen still working passes a particle every few ms (a shipped pegged run's remnant stayed
#: put for 2.7-5 s)
STALL_SECONDS = 1.0
#: how a screen run ended: the end rule's share of the mass left ("finished"), only pegged
#: particles left ("pegged"), or the time limit with particles still leaving ("unfinished")
OUTCOMES = ("finished", "pegged", "unfinished")


def outcome_of(release_time, exit_time, end_time: float, finished: bool) -> str:
    """How a run ended (one of ``OUTCOMES``) from per-particle ``release_time`` and
    ``exit_time`` (s, NaN: still on the screen), its ``end_time`` (s) and whether its end rule
    ``finished`` it; see ``STALL_SECONDS``."""
    if finished:
        return "finished"
    exit_time = np.asarray(exit_time, float)
    released = np.all(np.asarray(release_time, float) <= end_time)
    left = exit_time[np.isfinite(exit_time)]
    if released and left.size and end_time - left.max() >= STALL_SECONDS:
        return "pegged"
    return "unfinished"


def sieving_times(mass, release_time, landing_time, exit_time, end_time: float, outcome: str) -> dict:
    """t of Eq. 10 (s) under every reading, from per-particle ``mass`` (kg), ``release_time``,
    ``landing_time`` (first contact with the deck), ``exit_time`` (NaN: still on the screen),
    the run's ``end_time`` (s) and its ``outcome`` (``outcome_of``); NaN under both for an
    "unfinished" run.

    - ``"residence"`` (the default): the mass-weighted mean of the time from first contact
      with the deck to leaving the screen. It is the screen's own sieving time, whatever the
      length of the feed: the paper's η of 42–69 %/s with a separation of at most 100 % needs
      t ≤ 2.4 s, shorter than its 6 s of feeding, so its t cannot span the whole process. In a
      finished run the mass still on the screen at its end (at most 1 %, 10 % in the quick
      preset) counts to the end (a lower bound for those particles); in a pegged run the
      mean is over the particles that left (the pegged ones never leave).
    - ``"process"`` (the former reading): from the first release until the end rule (99 % of
      the fed mass off the screen) ends a finished run, or until the last particle left a
      pegged one; with a long feed it is nearly the feed's duration in every run."""
    if outcome == "unfinished":
        return {r: float("nan") for r in READINGS}
    exit_time = np.asarray(exit_time, float)
    if outcome == "pegged":
        left = np.isfinite(exit_time)
        return {"residence": mean_residence(mass, landing_time, exit_time, end_time, left),
                "process": float(exit_time[left].max() - np.min(release_time))}
    return {"residence": mean_residence(mass, landing_time, exit_time, end_time),
            "process": float(end_time - np.min(release_time))}


def retained_share(mass, exit_time) -> float:
    """The share (%) of the fed ``mass`` (kg) still on the screen at a run's end (``exit_time``
    NaN): the pegged mass of a pegged run; what the end rule leaves of a finished one."""
    m = np.asarray(mass, float)
    return float(100.0 * m[~np.isfinite(np.asarray(exit_time, float))].sum() / m.sum())


def residences(landing_time, exit_time, end_time: float) -> np.ndarray:
    """Per particle, the time (s) from first contact with the deck (``landing_time``) to leaving
    the screen (``exit_time``); a particle still on the screen counts to ``end_time`` and one
    that never landed counts 0."""
    left = np.where(np.isfinite(exit_time), exit_time, end_time)
    return left - np.where(np.isfinite(landing_time), landing_time, left)


def mean_residence(mass, landing_time, exit_time, end_time: float, among=None) -> float:
    """The mass-weighted mean (s) of the per-particle ``residences`` (``mass`` in kg), over the
    particles of the mask ``among`` (None: all)."""
    m, each = np.asarray(mass, float), residences(landing_time, exit_time, end_time)
    if among is not None:
        m, each = m[among], each[among]
    return float(np.sum(m * each) / np.sum(m))


def outcome(run) -> str:
    """How a screen run dataset ended (one of ``OUTCOMES``; see ``outcome_of``)."""
    if "outcome" in run.attrs:
        return str(run.attrs["outcome"])
    return outcome_of(run["release_time"].values, run["exit_time"].values, float(run["time"][-1]),
                      bool(run.attrs["finished"]))


def with_outcome(run):
    """A screen run dataset (in place) with its ``outcome`` attr and ``retained_share``, and,
    for a pegged run written before they were recorded, its sieving times and η under the
    end rule's reading of pegging (``sieving_times``). Returns the dataset."""
    if "outcome" in run.attrs:
        return run
    end = outcome(run)
    run.attrs["outcome"] = end
    run["retained_share"] = ((), retained_share(run["mass"].values, run["exit_time"].values), RETAINED_ATTRS)
    if end == "pegged":
        times = sieving_times(run["mass"].values, run["release_time"].values, run["landing_time"].values,
                              run["exit_time"].values, float(run["time"][-1]), end)
        under = run["fate"].values == UNDERSIZE
        run["sieving_time"].values[:] = [times[r] for r in run["reading"].values]
        run["efficiency"].values[:] = [[efficiency_parts(run["diameter"].values, run["mass"].values, under,
                                                         times[r], c)["eta"] for c in run["cut_size"].values]
                                       for r in run["reading"].values]
    return run


#: the attrs of a run dataset's ``retained_share``
RETAINED_ATTRS = {"units": "%", "long_name": "share of the fed mass still on the screen at the end "
                                             "(pegged, in a pegged run)"}


def sieving_time(run, reading: str = "residence") -> float:
    """t of Eq. 10 (s) of a screen run dataset under ``reading`` (see ``sieving_times``); NaN
    with a warning naming the run when it ended at its time limit with particles still leaving."""
    check_reading(reading)
    end = outcome(run)
    if end == "unfinished":
        warnings.warn(unfinished(run), stacklevel=2)
    return sieving_times(run["mass"].values, run["release_time"].values, run["landing_time"].values,
                         run["exit_time"].values, float(run["time"][-1]), end)[reading]


def unfinished(run) -> str | None:
    """What an unfinished run (one that reached its time limit with particles still leaving)
    means for η, naming the run and the particles still on the screen; None for a run with an η."""
    if outcome(run) != "unfinished":
        return None
    end = float(run["time"][-1])
    still = np.isnan(run["exit_time"].values) & (run["release_time"].values <= end)
    on, mass = int(still.sum()), run["mass"].values
    share = 100.0 * mass[still].sum() / mass.sum()
    return (f"{describe(run)} ended at its time limit of {end:g} s with "
            f"{on} of {run.sizes['particle']} particles ({share:.0f} % of the mass) still on the "
            f"screen and leaving (one left less than {STALL_SECONDS:g} s before the end): where they "
            "would have gone is unknown, so it has no sieving time and η is NaN under every reading")


def describe(run) -> str:
    """'run f Hz, A mm, θ°, fidelity, seed s' of a screen run dataset (for messages), with the
    builder's overrides where it had any (e.g. "(spheres_only=True)"), so that no two runs
    read alike."""
    k = json.loads(run.attrs.get("scene", "{}")).get("origin", {}).get("kwargs", {})
    if not k:
        return "the run"
    base = ("frequency_hz", "amplitude_mm", "angle_deg", "fidelity", "seed")
    extra = ", ".join(f"{name}={value!r}" for name, value in sorted(k.items()) if name not in base)
    return (f"run {k['frequency_hz']:g} Hz, {k['amplitude_mm']:g} mm, {k['angle_deg']:g}°, "
            f"{k['fidelity']} fidelity, seed {k['seed']}" + (f" ({extra})" if extra else ""))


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


#: gravity (m/s²) in the screening groups
G = 9.81


def throw_number(frequency_hz, amplitude_mm, angle_deg, slope_deg=14.0, reference_slope_deg=14.0):
    """The throw number D = A ω² sin δ / (g cos α) of a deck of slope α = ``slope_deg`` (°)
    under the vibration ``frequency_hz`` (Hz), ``amplitude_mm`` (mm), ``angle_deg`` (° from
    the deck of slope ``reference_slope_deg``): δ = angle − reference + α is the vibration's
    angle against that deck. D > 1 throws a particle off the deck once per period (screening
    practice quotes D ≈ 2.5–3.3 for linear screens). Arrays broadcast."""
    omega, delta = _against_deck(frequency_hz, angle_deg, slope_deg, reference_slope_deg)
    return np.asarray(amplitude_mm, float) * 1e-3 * omega ** 2 * np.sin(delta) / (G * np.cos(np.radians(slope_deg)))


def deck_speed(frequency_hz, amplitude_mm, angle_deg, slope_deg=14.0, reference_slope_deg=14.0):
    """The peak speed (m/s) of the deck of slope ``slope_deg`` along itself, A ω cos δ (δ as in
    ``throw_number``): the scale of the transport speed down the deck, which the vibration
    angle splits from the throw the other way. Arrays broadcast."""
    omega, delta = _against_deck(frequency_hz, angle_deg, slope_deg, reference_slope_deg)
    return np.asarray(amplitude_mm, float) * 1e-3 * omega * np.cos(delta)


def _against_deck(frequency_hz, angle_deg, slope_deg, reference_slope_deg):
    """ω (rad/s) and δ (rad), the vibration's angle against the deck of slope ``slope_deg``."""
    return (2.0 * np.pi * np.asarray(frequency_hz, float),
            np.radians(np.asarray(angle_deg, float) - reference_slope_deg + slope_deg))


def panel_throw_numbers(scene) -> np.ndarray:
    """D of each panel of a screen scene (``throw_number`` with the scene's vibration and the
    panels' slopes), from the feed end."""
    v = scene.screen.motion
    ex, ez = v.direction[0], v.direction[2]
    slopes = np.array(scene.screen.slopes_deg)
    above = np.degrees(np.arctan2(ez, ex))                  # the vibration's angle above the horizontal
    return throw_number(v.frequency, v.amplitude * 1e3, above, slopes, reference_slope_deg=0.0)
