"""The scene: materials, interactions, particles, walls, domain, and which effects it calls for."""
from __future__ import annotations

import importlib
import itertools
import math
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.spatial import cKDTree

from dem.errors import StepTooLargeError, check_range
from dem.model.deck import Screen
from dem.model.geometry import Box, Plane, Vibration
from dem.model.materials import Interaction, Material, effective_youngs, hertz_contact_time, rayleigh_time
from dem.model.particles import Particles

#: initial overlaps up to this fraction of the smaller radius are tolerated
START_OVERLAP_TOLERANCE = 0.05
#: a step longer than this fraction of the fastest impact's Hertz contact time is refused
IMPACT_STEP_FRACTION = 0.1


@dataclass(frozen=True)
class Effects:
    """The physics a scene calls for; each switch is a compile-time constant of the step."""

    gravity: bool
    pairs: bool          # particle–particle contacts (neighbour grid)
    walls: bool          # particle–wall contacts
    friction: bool       # tangential springs (contact history)
    rolling: bool        # rolling-friction torque
    clumps: bool         # orientation and rigid-body rotation
    moving_walls: bool
    periodic: bool
    closed: bool         # removal through closed box sides
    feed: bool           # particles released after t = 0
    mesh: bool           # a woven-wire screen deck, with undersize / oversize products


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything a run needs. Times in s, lengths in m.

    interactions: {(material_a, material_b): Interaction}, unordered pairs; every pair of
    materials that can touch needs one. dt None: ``dt_fraction`` × the Rayleigh time of the
    smallest sphere. output_interval None: only the final state is recorded.
    overlap_limit: largest overlap / smaller radius before the run is declared unstable.
    skin: neighbour-list skin (m), default a quarter of the largest sphere diameter.
    screen: a woven-wire deck (``dem.model.deck.Screen``); origin: the builder call that made
    the scene (stored with the run instead of the particle arrays). impact_speed (m/s): the
    fastest normal impact to expect, if the builder knows it better than the general bound.
    impact_step_fraction: the largest dt as a fraction of that impact's Hertz contact time;
    raise it (up to 1) only to study what coarser steps cost (``dem.study.verification``)."""

    materials: list
    interactions: dict
    particles: object
    walls: list = field(default_factory=list)
    domain: Box | None = None
    gravity: tuple = (0.0, 0.0, -9.81)
    duration: float = 1e-3
    output_interval: float | None = None
    dt: float | None = None
    dt_fraction: float = 0.2
    overlap_limit: float = 0.5
    skin: float | None = None
    screen: Screen | None = None
    origin: dict | None = None
    impact_speed: float | None = None
    impact_step_fraction: float = IMPACT_STEP_FRACTION

    def __post_init__(self):
        mats = list(self.materials)
        names = [m.name for m in mats]
        if not mats or not all(isinstance(m, Material) for m in mats):
            raise ValueError("Scene.materials: expected a non-empty list of dem.Material")
        if len(set(names)) != len(names):
            raise ValueError(f"Scene.materials: duplicate material names in {names}")
        groups = [self.particles] if isinstance(self.particles, Particles) else list(self.particles)
        if not groups or not all(isinstance(g, Particles) for g in groups):
            raise ValueError("Scene.particles: expected dem.Particles or a list of them")
        walls = list(self.walls)
        if self.screen is not None and not isinstance(self.screen, Screen):
            raise ValueError("Scene.screen: expected None or dem.model.deck.Screen")
        for w in walls:
            if not isinstance(w, Plane):
                raise ValueError(f"Scene.walls: expected dem.Plane objects, got {type(w).__name__}")
        inter = {}
        for key, value in dict(self.interactions).items():
            if not (isinstance(key, tuple) and len(key) == 2):
                raise ValueError(f"Scene.interactions: key {key!r} must be a pair of material names")
            for name in key:
                if name not in names:
                    raise ValueError(f"Scene.interactions: material {name!r} in {key!r} is not one "
                                     f"of Scene.materials {names}")
            if not isinstance(value, Interaction):
                raise ValueError(f"Scene.interactions[{key!r}]: expected dem.Interaction")
            inter[tuple(sorted(key))] = value
        surfaces = walls + ([self.screen] if self.screen is not None else [])
        for obj, what in [(g, "Particles") for g in groups] + [(w, type(w).__name__) for w in surfaces]:
            if obj.material not in names:
                raise ValueError(f"{what}.material = {obj.material!r} is not one of Scene.materials {names}")
        pmats = sorted({g.material for g in groups})
        needed = set(itertools.combinations_with_replacement(pmats, 2))
        needed |= {tuple(sorted((p, w.material))) for p in pmats for w in surfaces}
        for pair in sorted(needed):
            if pair not in inter:
                raise ValueError(f"Scene.interactions: missing interaction for material pair {pair}")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("materials", mats)
        set_("interactions", inter)
        set_("particles", groups)
        set_("walls", walls)
        g = np.asarray(self.gravity, float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"Scene.gravity = {self.gravity!r}: expected a finite 3-vector (m/s²)")
        set_("gravity", tuple(float(x) for x in g))
        check_range("Scene.duration", self.duration, 0.0, math.inf, "s")
        if self.output_interval is not None:
            check_range("Scene.output_interval", self.output_interval, 0.0, self.duration, "s",
                        closed_high=True)
        check_range("Scene.dt_fraction", self.dt_fraction, 0.0, 1.0, "of the Rayleigh time",
                    closed_high=True)
        check_range("Scene.overlap_limit", self.overlap_limit, 0.0, 1.0, "of the smaller radius",
                    closed_high=True)
        if self.domain is not None and not isinstance(self.domain, Box):
            raise ValueError("Scene.domain: expected None or dem.Box")
        self._check_periodic_mesh()
        check_range("Scene.impact_step_fraction", self.impact_step_fraction, 0.0, 1.0,
                    "of the impact contact time", closed_high=True)
        if self.skin is not None:
            check_range("Scene.skin", self.skin, 0.0, math.inf, "m")
        self._check_start()
        set_("dt", self._checked_dt())

    # ----------------------------------------------------------------- derived facts
    def material(self, name: str) -> Material:
        return next(m for m in self.materials if m.name == name)

    def interaction(self, a: str, b: str) -> Interaction:
        return self.interactions[tuple(sorted((a, b)))]

    @property
    def n_particles(self) -> int:
        return sum(len(g) for g in self.particles)

    def all_particles(self, attr: str) -> np.ndarray:
        """Concatenate one attribute over all particle groups."""
        return np.concatenate([getattr(g, attr) for g in self.particles])

    def sphere_radius(self) -> np.ndarray:
        """(N,) m: radius of the spheres each particle is made of."""
        return np.concatenate([g.sphere_radius() for g in self.particles])

    def particle_material(self) -> list:
        return [g.material for g in self.particles for _ in range(len(g))]

    @property
    def effects(self) -> Effects:
        """Which physics this scene needs (a switched-off effect is compiled away)."""
        pairs_used = {tuple(sorted(p)) for p in itertools.combinations_with_replacement(
            sorted({g.material for g in self.particles}), 2)} if self.n_particles > 1 else set()
        pairs_used |= {tuple(sorted((g.material, w.material))) for g in self.particles
                       for w in self.walls + ([self.screen] if self.screen else [])}
        used = [self.interactions[p] for p in pairs_used]
        box = self.domain
        return Effects(
            gravity=any(x != 0.0 for x in self.gravity),
            pairs=self.n_particles > 1,
            walls=bool(self.walls),
            friction=any(i.friction > 0 for i in used),
            rolling=any(i.rolling_friction > 0 for i in used),
            clumps=bool(np.any(self.all_particles("shape") != "sphere")),
            moving_walls=any(w.motion is not None and w.motion.amplitude > 0 for w in self.walls),
            mesh=self.screen is not None,
            periodic=box is not None and any(box.periodic),
            closed=box is not None and not all(box.periodic),
            feed=bool(np.any(self.all_particles("release_time") > 0)),
        )

    def rayleigh_step(self) -> float:
        """Rayleigh time (s) of the smallest sphere, over all particle groups."""
        return min(rayleigh_time(g.sphere_radius().min(), self.material(g.material))
                   for g in self.particles)

    def fastest_impact(self) -> float:
        """Conservative bound (m/s) on the normal speed of any impact in this run."""
        if self.impact_speed is not None:
            return self.impact_speed
        v = self.all_particles("velocity")
        w = self.all_particles("angular_velocity")
        r = 0.5 * self.all_particles("diameter")
        own = np.max(np.linalg.norm(v, axis=1) + np.linalg.norm(w, axis=1) * r)
        g = np.asarray(self.gravity)
        gn = np.linalg.norm(g)
        fall = 0.0
        if gn > 0:
            down = g / gn
            if self.domain is not None:
                corners = np.array(list(itertools.product(*zip(self.domain.lower, self.domain.upper))))
                pts = corners @ down
            else:
                pts = np.concatenate([self.all_particles("position") @ down,
                                      [np.dot(wl.point, down) for wl in self.walls]])
            fall = math.sqrt(2.0 * gn * max(pts.max() - pts.min(), 0.0))
        moving = self.walls + ([self.screen] if self.screen is not None else [])
        wall = max([wl.motion.peak_speed for wl in moving if wl.motion is not None], default=0.0)
        return 2.0 * own + fall + wall

    def impact_contact_time(self) -> float:
        """Hertz contact time (s) of the fastest impact on the smallest particle."""
        d = self.all_particles("diameter")
        k = int(np.argmin(d))
        mats = self.particle_material()
        mat = self.material(mats[k])
        mass = mat.density * math.pi / 6.0 * d[k] ** 3
        radius = self.sphere_radius()[k]
        others = [self.material(m) for m in {*mats, *(wl.material for wl in self.walls),
                                             *([self.screen.material] if self.screen else [])}]
        e_star = max(effective_youngs(mat, o) for o in others)
        return hertz_contact_time(0.5 * mass, 0.5 * radius, e_star, max(self.fastest_impact(), 1e-3))

    def _check_periodic_mesh(self):
        """A periodic width across a screen must hold a whole number of wire pitches, or the
        wires would jump under a particle that crosses the periodic boundary."""
        box = self.domain
        if self.screen is None or box is None or not box.periodic[1]:
            return
        width, pitch = box.upper[1] - box.lower[1], self.screen.pitch
        n = width / pitch
        if abs(n - round(n)) > 1e-6 or round(n) < 1:
            lo = max(1, math.floor(n))
            raise ValueError(
                f"Scene.domain: periodic width {width * 1e3:.4g} mm is not a whole number of wire "
                f"pitches ({pitch * 1e3:.4g} mm); allowed: k × {pitch * 1e3:.4g} mm, e.g. "
                f"{lo * pitch * 1e3:.4g} or {(lo + 1) * pitch * 1e3:.4g} mm")

    def _checked_dt(self) -> float:
        t_r = self.rayleigh_step()
        if self.dt is None:
            dt = self.dt_fraction * t_r
        else:
            dt = check_range("Scene.dt", self.dt, 0.0, math.inf, "s")
        if dt > t_r:
            raise StepTooLargeError(
                f"Scene.dt = {dt:.3e} s exceeds the stability limit, the Rayleigh time {t_r:.3e} s "
                f"of the smallest sphere; allowed range (0, {t_r:.3e}] s")
        t_c = self.impact_contact_time()
        limit = self.impact_step_fraction * t_c
        if dt > limit:
            raise StepTooLargeError(
                f"Scene.dt = {dt:.3e} s is unsafe: the fastest expected impact "
                f"({self.fastest_impact():.3g} m/s) lasts {t_c:.3e} s and needs dt <= "
                f"{limit:.3e} s; allowed range (0, {limit:.3e}] s, i.e. dt_fraction <= {limit / t_r:.3g}")
        return dt

    def _check_start(self):
        x = self.all_particles("position")
        r = 0.5 * self.all_particles("diameter")
        rel = self.all_particles("release_time")
        box = self.domain
        if box is not None:
            for k in range(3):
                if box.periodic[k] and 2.0 * (r.max() * 2) >= box.size[k]:
                    raise ValueError(f"Particles.diameter: the largest particle ({2 * r.max():.3g} m) "
                                     f"must be smaller than half the periodic Box along axis {k} "
                                     f"({box.size[k]:.3g} m)")
        start = rel == 0
        xs, rs = x[start], r[start]
        if xs.shape[0] > 1:
            tree = cKDTree(xs)
            pairs = tree.query_pairs(2.0 * rs.max(), output_type="ndarray")
            if pairs.size:
                dist = np.linalg.norm(xs[pairs[:, 0]] - xs[pairs[:, 1]], axis=1)
                over = rs[pairs[:, 0]] + rs[pairs[:, 1]] - dist
                ratio = over / np.minimum(rs[pairs[:, 0]], rs[pairs[:, 1]])
                k = int(np.argmax(ratio))
                if ratio[k] > START_OVERLAP_TOLERANCE:
                    i, j = np.flatnonzero(start)[pairs[k]]
                    raise ValueError(f"Particles.position: particles {i} and {j} overlap by "
                                     f"{ratio[k]:.3g} of the smaller radius at the start; allowed "
                                     f"up to {START_OVERLAP_TOLERANCE}")
        for w, wall in enumerate(self.walls):
            dist = (xs - np.asarray(wall.point)) @ np.asarray(wall.normal)
            over = (rs - dist) / rs
            near = dist > -rs
            if np.any(near & (over > START_OVERLAP_TOLERANCE)):
                i = np.flatnonzero(start)[np.flatnonzero(near & (over > START_OVERLAP_TOLERANCE))[0]]
                raise ValueError(f"Particles.position: particle {i} overlaps wall {w} at the start "
                                 f"beyond {START_OVERLAP_TOLERANCE} of its radius")

    # ----------------------------------------------------------------- serialisation
    def to_dict(self) -> dict:
        """A JSON-able description from which ``Scene.from_dict`` rebuilds the scene."""
        def plain(o):
            if isinstance(o, (Material, Interaction, Box, Plane, Vibration, Screen)):
                return {"type": type(o).__name__, **{f.name: plain(getattr(o, f.name)) for f in fields(o)}}
            if isinstance(o, (tuple, list)):
                return [plain(v) for v in o]
            return o
        return {
            "origin": self.origin,
            "materials": plain(self.materials),
            "interactions": [[list(k), plain(v)] for k, v in self.interactions.items()],
            "particles": [g.to_dict() for g in self.particles] if self.origin is None else "from origin",
            "walls": plain(self.walls),
            "domain": plain(self.domain),
            "screen": plain(self.screen),
            **{k: plain(getattr(self, k)) for k in ("gravity", "duration", "output_interval", "dt",
                                                    "dt_fraction", "overlap_limit", "skin",
                                                    "impact_speed")},
            # written only when changed, so that the keys of runs made before it stay valid
            **({"impact_step_fraction": self.impact_step_fraction}
               if self.impact_step_fraction != IMPACT_STEP_FRACTION else {}),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Scene":
        if d.get("origin"):
            module, name = d["origin"]["function"].rsplit(".", 1)   # a builder's stable name
            fn = getattr(importlib.import_module(module), name)
            return fn(**d["origin"]["kwargs"])
        types = {c.__name__: c for c in (Material, Interaction, Box, Plane, Vibration, Screen)}

        def build(o):
            if isinstance(o, dict) and "type" in o:
                return types[o["type"]](**{k: build(v) for k, v in o.items() if k != "type"})
            if isinstance(o, list):
                return [build(v) for v in o]
            return o
        kw = {k: v for k, v in d.items()
              if k not in ("materials", "interactions", "particles", "walls", "domain", "screen", "origin")}
        return cls(materials=build(d["materials"]),
                   interactions={tuple(k): build(v) for k, v in d["interactions"]},
                   particles=[Particles(**p) for p in d["particles"]],
                   walls=build(d["walls"]), domain=build(d["domain"]),
                   screen=build(d.get("screen")), **kw)
