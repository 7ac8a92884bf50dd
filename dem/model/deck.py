"""The banana screen's deck: five plane panels of woven-wire mesh, joined end to end.

Frame of the screen at rest: x along the flow (feed end x = 0), y across (0..width), z up; the
discharge end of the last panel lies at z = 0. Wires are cylinders in the panel plane: one
family along the slope (spaced ``pitch`` across y), one across the width (spaced ``pitch``
along the slope). Contact with them is analytic: the nearest wires of the periodic pattern.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dem.errors import check_range
from dem.model.geometry import Vibration

PAPER_SLOPES_DEG = (25.0, 19.5, 14.0, 8.5, 3.0)
#: the slopes (°) a panel may have, both ends allowed
SLOPE_RANGE_DEG = (-60.0, 60.0)


@dataclass(frozen=True)
class Screen:
    """A multi-panel woven-wire deck. Lengths in m, angles in degrees.

    slopes_deg: panel slopes from the feed end; panel_length: horizontal projection of each,
    one for all or a tuple of one per panel; wire_diameter, aperture: the square mesh (pitch =
    wire + aperture); width across y; motion: the rigid vibration of the whole screen (or None)."""

    material: str
    slopes_deg: tuple = PAPER_SLOPES_DEG
    panel_length: float | tuple = 32e-3
    wire_diameter: float = 0.7e-3
    aperture: float = 0.7e-3
    width: float = 30e-3
    motion: Vibration | None = None

    def __post_init__(self):
        try:
            slopes = tuple(float(s) for s in self.slopes_deg)
        except (TypeError, ValueError):
            slopes = None
        if not slopes:
            raise ValueError(f"Screen.slopes_deg = {self.slopes_deg!r}: expected one slope (°) per panel, "
                             "from the feed end, at least one, e.g. (25, 17, 9, 3)")
        object.__setattr__(self, "slopes_deg", slopes)
        for k, s in enumerate(self.slopes_deg):
            check_range(f"Screen.slopes_deg[{k}]", s, *SLOPE_RANGE_DEG, "°", closed_low=True, closed_high=True)
        if isinstance(self.panel_length, (tuple, list, np.ndarray)):
            lengths = tuple(self.panel_length)
            if len(lengths) != len(slopes):
                raise ValueError(f"Screen.panel_length = {self.panel_length!r}: expected one length (m) for all "
                                 f"panels or one per panel ({len(slopes)}, as slopes_deg has)")
            object.__setattr__(self, "panel_length", tuple(
                check_range(f"Screen.panel_length[{k}]", x, 0.0, 10.0, "m") for k, x in enumerate(lengths)))
        else:
            check_range("Screen.panel_length", self.panel_length, 0.0, 10.0, "m")
        check_range("Screen.wire_diameter", self.wire_diameter, 0.0, 0.1, "m")
        check_range("Screen.aperture", self.aperture, 0.0, 0.1, "m")
        check_range("Screen.width", self.width, 0.0, 10.0, "m")

    @property
    def pitch(self) -> float:
        """Wire spacing (m): wire diameter + aperture."""
        return self.wire_diameter + self.aperture

    @property
    def n_panels(self) -> int:
        return len(self.slopes_deg)

    @property
    def panel_lengths(self) -> np.ndarray:
        """(n_panels,) m: each panel's horizontal projection."""
        return np.broadcast_to(np.asarray(self.panel_length, float), (self.n_panels,))

    def _ends_x(self) -> np.ndarray:
        """(n_panels + 1,) m: the x of the panels' ends, from the feed end (one length for all:
        k × length, as before per-panel lengths were)."""
        if isinstance(self.panel_length, tuple):
            return np.concatenate([[0.0], np.cumsum(self.panel_length)])
        return self.panel_length * np.arange(self.n_panels + 1)

    def vertices(self) -> np.ndarray:
        """(n_panels + 1, 3) m: panel end points in the x–z plane at rest (y = 0)."""
        x = self._ends_x()
        drops = self.panel_lengths * np.tan(np.radians(self.slopes_deg))
        z = np.concatenate([np.cumsum(drops[::-1])[::-1], [0.0]])
        return np.column_stack([x, np.zeros_like(x), z])

    def panels(self):
        """Arrays (origin (n, 3), tangent (n, 3), normal (n, 3), slope length (n,)) at rest.

        tangent points down the slope along the flow, normal up, out of the deck."""
        v = self.vertices()
        seg = v[1:] - v[:-1]
        length = np.linalg.norm(seg, axis=1)
        tangent = seg / length[:, None]
        normal = np.column_stack([np.sin(np.radians(self.slopes_deg)),
                                  np.zeros(self.n_panels), np.cos(np.radians(self.slopes_deg))])
        return v[:-1], tangent, normal, length

    @property
    def discharge_x(self) -> float:
        """x (m) of the discharge end at rest."""
        return float(self._ends_x()[-1])

    def surface_z(self, x) -> np.ndarray:
        """z (m) of the mesh plane at horizontal position x (m), at rest."""
        v = self.vertices()
        return np.interp(x, v[:, 0], v[:, 2])


def vibration_direction(angle_deg: float, reference_slope_deg: float) -> tuple:
    """Unit vector ê in the x–z plane at ``angle_deg`` from the reference deck, tilted forward
    (along the flow) and up: the reference deck slopes down by ``reference_slope_deg``."""
    a = math.radians(angle_deg - reference_slope_deg)
    return (math.cos(a), 0.0, math.sin(a))
