"""Where the simulated screen's efficiency is largest: a response-surface study over the three
vibration factors.

The design is a rotatable central composite design (CCD) in (f, A, θ): the 2³ factorial cube
at coded ±1, six axial points at ±α = 2^(3/4) (rotatable: the prediction variance depends only
on the distance from the centre) and the centre, every point at the campaign's seeds and the
centre at twice as many (its replicates give pure error in the middle of the region). A CCD
rather than a Box–Behnken: its axial points reach past the cube to the ends of the range
(16 and 26 Hz, 1.5 and 2.8 mm, 30 and 45°, where the single-factor peaks lie) with five levels
per factor, and its cube corners cover the L16 box's corners, which a Box–Behnken leaves out.

Coded x = (value − centre) / step with step = reach / α; the natural values are rounded to
``DIGITS`` decimals and the fit takes the rounded values as they were run.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd

from dem.study import campaign, seedset

#: the three factors, as RunSpec fields (Hz, mm, °)
PARAMETERS = ("frequency_hz", "amplitude_mm", "angle_deg")
#: the centre of the design and the half-range its axial points reach (Hz, mm, °)
CENTRE = {"frequency_hz": 21.0, "amplitude_mm": 2.15, "angle_deg": 37.5}
REACH = {"frequency_hz": 5.0, "amplitude_mm": 0.65, "angle_deg": 7.5}
#: decimals of each natural value as run
DIGITS = {"frequency_hz": 2, "amplitude_mm": 3, "angle_deg": 2}
#: the axial distance of a rotatable CCD with a 2³ factorial part: (2³)^(1/4)
ALPHA = 2.0 ** 0.75


@dataclass(frozen=True)
class Design:
    """A CCD in natural units: ``centre`` and ``reach`` (Hz, mm, °: the axial points lie at
    centre ± reach), ``alpha`` the axial distance in coded units."""

    centre: dict
    reach: dict
    alpha: float = ALPHA

    @property
    def step(self) -> dict:
        """One coded unit in natural units (Hz, mm, °)."""
        return {p: self.reach[p] / self.alpha for p in PARAMETERS}

    def coded_points(self) -> np.ndarray:
        """(15, 3) coded points: the cube, the axial points, then the centre."""
        cube = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
        axial = np.vstack([s * self.alpha * np.eye(3)[j] for j in range(3) for s in (-1.0, 1.0)])
        return np.vstack([cube, axial, np.zeros((1, 3))])

    def points(self) -> pd.DataFrame:
        """The design's points in natural units (rounded to ``DIGITS``), with their kind
        (cube, axial, centre)."""
        coded = self.coded_points()
        out = pd.DataFrame({p: np.round(self.centre[p] + coded[:, j] * self.step[p], DIGITS[p])
                            for j, p in enumerate(PARAMETERS)})
        out["kind"] = ["cube"] * 8 + ["axial"] * 6 + ["centre"]
        return out

    def code(self, frame: pd.DataFrame) -> np.ndarray:
        """(n, 3) coded values of the natural columns ``PARAMETERS`` of ``frame``."""
        return np.column_stack([(frame[p].to_numpy(float) - self.centre[p]) / self.step[p] for p in PARAMETERS])

    def natural(self, coded) -> dict:
        """Natural values (Hz, mm, °) of a coded point (3,)."""
        coded = np.asarray(coded, float)
        return {p: float(self.centre[p] + coded[j] * self.step[p]) for j, p in enumerate(PARAMETERS)}


DESIGN = Design(CENTRE, REACH)


def runs(fidelity: str = "standard", seeds=campaign.DEFAULT_SEEDS, design: Design = DESIGN) -> list:
    """The design's runs: every point at ``seeds``, the centre at ``campaign.replicated_seeds``."""
    seeds = seedset.distinct(seeds)
    out = []
    for row in design.points().itertuples(index=False):
        for s in (campaign.replicated_seeds(seeds) if row.kind == "centre" else seeds):
            out.append(campaign.spec(row.frequency_hz, row.amplitude_mm, row.angle_deg, fidelity, s))
    return out
