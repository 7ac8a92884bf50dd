"""Ready-made scenes. ``banana_screen``: the paper's five-panel screen under one vibration."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from dem.banana.feed import Feed, SizeDistribution
from dem.banana.sieving import CUT_SIZES, check_cut_size
from dem.core.scene import Scene
from dem.errors import StepTooLargeError, check_range
from dem.model.deck import PAPER_SLOPES_DEG, SLOPE_RANGE_DEG, Screen, vibration_direction
from dem.model.geometry import Box, Plane, Vibration
from dem.model.materials import Interaction, Material
from dem.model.particles import Particles
from dem.model.shapes import SHAPE_NAMES

#: Table 1 of the paper
PARTICLE = dict(density=2678.0, shear_modulus=23e6, poisson=0.3)
DECK = dict(density=7861.0, shear_modulus=79.98e9, poisson=0.29)
PARTICLE_PARTICLE = dict(restitution=0.1, friction=0.545, rolling_friction=0.01)
PARTICLE_DECK = dict(restitution=0.2, friction=0.5, rolling_friction=0.01)
PAPER_COUNT, PAPER_RATE, PAPER_WIDTH = 10_000, 1666.0, 30e-3
#: below this peak screen acceleration (in g) a scene refuses a vibration that lifts nothing
#: (unless told ``allow_weak_vibration=True``)
LIFT_WARNING = 0.5
#: the feed's release box spans these heights (m) above the deck built under it
FEED_DROP = (4e-3, 14e-3)
#: the knobs of a screen of your own (the README's "Your own screen", ``python -m dem run
#: --help``): ScreenSetup field → (unit, what it sets)
KNOBS = {
    "slopes_deg": ("°", "each panel's slope, from the feed end; their count is the panel count"),
    "panel_length": ("m", "each panel's horizontal length: one for all panels, or one per panel"),
    "aperture": ("m", "the square mesh's aperture"),
    "wire_diameter": ("m", "the mesh's wire diameter"),
    "reference_slope_deg": ("°", "the slope of the deck the vibration angle is measured from (0: the horizontal)"),
    "width": ("m", "of the screen, or of its periodic slice (then a whole number of the pitch)"),
    "periodic": ("", "a periodic slice across the width, else the full width between side walls"),
    "count": ("", "particles fed in all"),
    "rate": ("1/s", "particles fed per second"),
    "size_means": ("m", "the means of the feed's equal-count size populations"),
    "size_sd": ("m", "the standard deviation of each size population"),
    "cut_sizes": ("m", "the cut sizes of Eq. 10 the run's η is computed at (its dataset's cut_size)"),
}


@dataclass(frozen=True)
class ScreenSetup:
    """Every knob of the screen scene; a fidelity preset is one ScreenSetup. Each is checked
    where the scene is built, a bad one refused by its name with the range allowed.

    width (m, (0, 10)) of the screen or of its periodic slice; count of particles (a whole
    number >= 1) and rate (particles/s, (0, 1e7), the first released before time_limit), by
    default the paper's 10 000 and 1666/s scaled by width / 30 mm (the same feed per unit
    width and the same 6 s of feeding); shear_modulus_scale multiplies the particle's G;
    spheres_only replaces the clumps by spheres of the same d_v; rolling: keep rolling
    friction; time_limit (s); output_interval (s) of the time series; reference_slope_deg (°,
    [-60, 60]): the slope of the deck the vibration angle is measured from (the paper's 14°,
    its middle panel; 0: from the horizontal); size_means (m, each [0.3e-3, 0.1)): the means of
    the feed's equal-count size populations (one mean: a feed of that one only); size_sd (m,
    [0, 0.1)): the standard deviation of each population, truncated at 3 sd; cut_sizes (m,
    increasing, each in (0, 0.1) and inside the drawn feed's size range): the target sizes of
    Eq. 10 the run's dataset computes η at (its ``cut_size`` coordinate); left_fraction ([0.5,
    1]): the run ends when this share of the fed mass has left the screen. The deck:
    slopes_deg (°, each [-60, 60]) of its panels from the feed end (their count, at least
    one, is the panel count), panel_length (m, (0, 10)) of each in horizontal projection, one
    for all or a tuple of one per panel, aperture and wire_diameter (m, each (0, 0.1)) of its
    square mesh; a periodic width must be a whole number of the pitch, aperture +
    wire_diameter. The feed is released ``FEED_DROP`` above the deck built."""

    width: float = PAPER_WIDTH
    periodic: bool = False
    count: int | None = None
    rate: float | None = None
    shear_modulus_scale: float = 1.0
    dt_fraction: float = 0.2
    spheres_only: bool = False
    rolling: bool = True
    time_limit: float = 12.0
    output_interval: float = 0.01
    snapshots: int = 6
    reference_slope_deg: float = 14.0
    size_means: tuple = SizeDistribution.means
    size_sd: float = SizeDistribution.sd
    left_fraction: float = 0.99
    cut_sizes: tuple = CUT_SIZES
    slopes_deg: tuple = PAPER_SLOPES_DEG
    panel_length: float | tuple = Screen.panel_length
    aperture: float = Screen.aperture
    wire_diameter: float = Screen.wire_diameter

    @property
    def feed_rate(self) -> float:
        """Particles per second."""
        return self.rate if self.rate is not None else PAPER_RATE * self.width / PAPER_WIDTH

    @property
    def feed_count(self) -> int:
        """Particles fed in all."""
        return self.count if self.count is not None else round(PAPER_COUNT * self.width / PAPER_WIDTH)


FIDELITY = {
    "paper": ScreenSetup(),
    "standard": ScreenSetup(width=4.2e-3, periodic=True, shear_modulus_scale=0.1),
    "quick": ScreenSetup(width=2.8e-3, periodic=True, count=150, shear_modulus_scale=0.1,
                         time_limit=8.0, left_fraction=0.9),
}


def setup_for(fidelity: str, **overrides) -> ScreenSetup:
    """The preset ``fidelity`` with ``overrides`` (names of ScreenSetup fields) applied."""
    if fidelity not in FIDELITY:
        raise ValueError(f"fidelity = {fidelity!r} is not a preset; allowed: {', '.join(FIDELITY)}")
    names = {f.name for f in fields(ScreenSetup)}
    bad = sorted(set(overrides) - names)
    if bad:
        raise ValueError(f"banana_screen: unknown override {bad[0]!r}; allowed: {', '.join(sorted(names))}")
    return replace(FIDELITY[fidelity], **overrides)


def banana_screen(frequency_hz: float, amplitude_mm: float, angle_deg: float,
                  fidelity: str = "standard", seed: int = 0, allow_weak_vibration: bool = False,
                  **overrides) -> Scene:
    """The banana screen vibrating at ``frequency_hz`` (Hz), ``amplitude_mm`` (mm) and
    ``angle_deg`` (° from the reference deck), fed by the factory of Table 1, as a Scene.

    A vibration whose peak deck acceleration Γ = Aω²/g is below ``LIFT_WARNING`` cannot lift a
    particle (an amplitude typed in metres, say): it is refused with ValueError, unless
    ``allow_weak_vibration`` says it is meant (a screen at rest included). ``overrides``:
    fields of ``ScreenSetup``."""
    check_range("frequency_hz", frequency_hz, 0.0, 100.0, "Hz", closed_low=True, closed_high=True)
    check_range("amplitude_mm", amplitude_mm, 0.0, 10.0, "mm", closed_low=True, closed_high=True)
    check_range("angle_deg", angle_deg, 0.0, 90.0, "°", closed_low=True, closed_high=True)
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed = {seed!r}: expected a whole number >= 0")
    if not allow_weak_vibration:
        _refuse_without_lift(frequency_hz, amplitude_mm)
    s = setup_for(fidelity, **overrides)
    _check_knobs(s)
    sand = Material("sand", density=PARTICLE["density"], poisson=PARTICLE["poisson"],
                    shear_modulus=PARTICLE["shear_modulus"] * s.shear_modulus_scale)
    steel = Material("steel", **DECK)
    roll = (lambda d: d) if s.rolling else (lambda d: {**d, "rolling_friction": 0.0})
    interactions = {("sand", "sand"): Interaction(**roll(PARTICLE_PARTICLE)),
                    ("sand", "steel"): Interaction(**roll(PARTICLE_DECK))}
    motion = Vibration(frequency_hz, amplitude_mm * 1e-3,
                       vibration_direction(angle_deg, s.reference_slope_deg))
    sizes = _in_setup_words(lambda: SizeDistribution(means=s.size_means, sd=s.size_sd))
    screen = _deck(s, motion, sizes)
    walls = [Plane((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), "steel", motion=motion)]       # back wall
    if not s.periodic:
        walls += [Plane((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), "steel", motion=motion),
                  Plane((0.0, s.width, 0.0), (0.0, -1.0, 0.0), "steel", motion=motion)]
    r_max = 0.5 * sizes.range[1] * 1.3
    y_lo, y_hi = (0.0, s.width) if s.periodic else (r_max, s.width - r_max)
    x_lo = motion.amplitude * abs(motion.direction[0]) + r_max + 1e-3   # clear of the back wall's stroke
    x_hi = min(x_lo + 20e-3, screen.discharge_x - r_max)
    top = _feed_base(screen, x_lo, x_hi)
    feed = _in_setup_words(lambda: Feed(s.feed_count, s.feed_rate, lower=(x_lo, y_lo, top + FEED_DROP[0]),
                                        upper=(x_hi, y_hi, top + FEED_DROP[1]), sizes=sizes,
                                        shapes=("sphere",) if s.spheres_only else SHAPE_NAMES))
    check_range("left_fraction", s.left_fraction, 0.5, 1.0, "", closed_low=True, closed_high=True)
    _check_feed_time(s)
    rng = np.random.default_rng(seed)
    drawn = feed.draw(rng)
    _check_feed_sizes(drawn["diameter"], sizes, s, seed)
    margin = 5e-3
    heights = screen.vertices()[:, 2]
    domain = Box((-margin, 0.0 if s.periodic else -margin, min(heights.min(), 0.0) - 0.03),
                 (screen.discharge_x + 0.03, s.width if s.periodic else s.width + margin,
                  max(heights.max(), top) + 0.03),
                 periodic=(False, s.periodic, False))
    parts = dict(
        materials=[sand, steel], interactions=interactions,
        particles=Particles("sand", drawn["diameter"], drawn["position"], shape=drawn["shape"],
                            orientation=drawn["orientation"], release_time=drawn["release_time"]),
        walls=walls, domain=domain, screen=screen, gravity=(0.0, 0.0, -9.81),
        impact_speed=math.sqrt(2 * 9.81 * (feed.upper[2] - top)) + motion.peak_speed,
        duration=s.time_limit, output_interval=s.output_interval, dt_fraction=s.dt_fraction,
        origin={"function": "dem.scenes.banana_screen",
                "kwargs": dict(frequency_hz=float(frequency_hz), amplitude_mm=float(amplitude_mm),
                               angle_deg=float(angle_deg), fidelity=fidelity, seed=int(seed),
                               **({"allow_weak_vibration": True} if allow_weak_vibration else {}),
                               **overrides)},
    )
    try:
        scene = Scene(**parts)
    except StepTooLargeError as err:
        raise StepTooLargeError(
            f"banana_screen: dt_fraction = {s.dt_fraction:g} is too coarse for this scene (the screen "
            f"moves at up to {motion.peak_speed:.3g} m/s at frequency_hz = {frequency_hz:g}, amplitude_mm = "
            f"{amplitude_mm:g}): {err}") from None
    object.__setattr__(scene, "setup", s)
    return scene


def _deck(s: ScreenSetup, motion: Vibration, sizes: SizeDistribution) -> Screen:
    """The woven-wire deck of ``s``; a periodic width that is not a whole number of the mesh's
    pitch is refused here, in the setup's own words, with the nearest widths allowed (wider
    than twice the largest particle of ``sizes``, as a periodic slice must be)."""
    screen = _in_setup_words(lambda: Screen("steel", s.slopes_deg, panel_length=s.panel_length,
                                            wire_diameter=s.wire_diameter, aperture=s.aperture,
                                            width=s.width, motion=motion))
    n = s.width / screen.pitch
    if s.periodic and (abs(n - round(n)) > 1e-6 or round(n) < 1):
        p, d_max = screen.pitch, sizes.range[1]
        k_min = math.floor(2.0 * d_max / p) + 1
        k = max(k_min, math.floor(n))
        raise ValueError(
            f"banana_screen: width = {s.width * 1e3:.4g} mm is not a whole number of the mesh's pitch "
            f"{p * 1e3:.4g} mm (aperture {s.aperture * 1e3:.4g} + wire_diameter {s.wire_diameter * 1e3:.4g} mm), "
            f"which the periodic slice needs; allowed: width = k × {p * 1e3:.4g} mm with k >= {k_min} (wider "
            f"than twice the largest particle's {d_max * 1e3:.3g} mm), the nearest {k * p * 1e3:.4g} or "
            f"{(k + 1) * p * 1e3:.4g} mm")
    return screen


#: the names of the setup's parts' fields in its own (ScreenSetup's) words
SETUP_WORDS = {"Screen.": "", "Feed.": "", "SizeDistribution.means": "size_means", "SizeDistribution.sd": "size_sd"}


def _in_setup_words(build):
    """``build()``; a ValueError from it raised again in ScreenSetup's words (``SETUP_WORDS``)."""
    try:
        return build()
    except ValueError as err:
        message = str(err)
        for part, field in SETUP_WORDS.items():
            message = message.replace(part, field)
        raise ValueError(f"banana_screen: {message}") from None


def _check_knobs(s: ScreenSetup):
    """Refuse a reference slope or cut sizes out of their ranges, by the knob's name."""
    def check():
        check_range("reference_slope_deg", s.reference_slope_deg, *SLOPE_RANGE_DEG, "°", closed_low=True,
                    closed_high=True)
        cuts = tuple(s.cut_sizes) if isinstance(s.cut_sizes, (tuple, list)) else ()
        for k, cut in enumerate(cuts):
            check_range(f"cut_sizes[{k}]", cut, 0.0, 0.1, "m")
        if not cuts or any(b <= a for a, b in zip(cuts, cuts[1:])):
            raise ValueError(f"cut_sizes = {s.cut_sizes!r}: expected one cut size (m) or more, increasing, "
                             "e.g. (0.6e-3, 0.7e-3)")
    _in_setup_words(check)


def _feed_base(screen: Screen, x_lo: float, x_hi: float) -> float:
    """Height (m) the feed's release box stands on: the deck's feed end, or its highest point
    under the box (x_lo–x_hi, m) where a panel there rises. The fall from it sets the scene's
    impact speed."""
    v = screen.vertices()
    inside = v[(v[:, 0] > x_lo) & (v[:, 0] < x_hi), 2]
    return max(v[0, 2], *screen.surface_z([x_lo, x_hi]), *inside)


def _refuse_without_lift(frequency_hz: float, amplitude_mm: float):
    """Refuse a Γ = Aω²/g well below 1: the deck cannot throw a particle, the material only
    creeps (the paper's settings have Γ = 1.4–7.3), and the run would last its time limit."""
    gamma = amplitude_mm * 1e-3 * (2.0 * math.pi * frequency_hz) ** 2 / 9.81
    if gamma >= LIFT_WARNING:
        return
    slip = (" amplitude_mm is in millimetres: was it given in metres?" if 0.0 < amplitude_mm < 0.1
            else " frequency_hz is in Hz: was it given in kHz?" if 0.0 < frequency_hz < 1.0 else "")
    raise ValueError(f"banana_screen: frequency_hz = {frequency_hz:g} Hz and amplitude_mm = {amplitude_mm:g} mm "
                     f"give a peak deck acceleration Γ = Aω²/g = {gamma:.3g}, well below 1: the vibration "
                     f"cannot lift a particle off the deck.{slip} If it is meant, say so: "
                     "allow_weak_vibration=True (--allow-weak-vibration on the command line).")


def _check_feed_sizes(diameter, sizes: SizeDistribution, s: ScreenSetup, seed: int):
    """Refuse a drawn feed (diameters in m) without particles on both sides of a cut size."""
    cuts = ", ".join(f"{c * 1e3:g}" for c in s.cut_sizes)
    for cut in s.cut_sizes:
        check_cut_size(cut, diameter, f"Eq. 10 needs particles finer and coarser than every cut size "
                       f"(cut_sizes: {cuts} mm): change cut_sizes, size_means = {sizes.means} m, "
                       f"size_sd = {sizes.sd:g} m or count = {s.feed_count} (seed = {seed})")


def _check_feed_time(s: ScreenSetup):
    """Refuse a feed whose first particle would come after the time limit (no sieving time)."""
    first = 1.0 / s.feed_rate
    if first >= s.time_limit:
        raise ValueError(f"rate = {s.feed_rate:g} particles/s releases the first particle at {first:g} s, "
                         f"not before time_limit = {s.time_limit:g} s; allowed: rate > "
                         f"{1.0 / s.time_limit:g} particles/s (or a longer time_limit)")


def describe(fidelity: str) -> dict:
    """A preset's knobs as a plain dict (README tables)."""
    return asdict(FIDELITY[fidelity])


