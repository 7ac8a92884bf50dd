"""A screen scene computed by LIGGGHTS: the same Scene written as a LIGGGHTS input, run as a
subprocess, and read back into the same run dataset as this engine's (``screen_run``).

The reading of each choice (README, "The screen against LIGGGHTS"):

- **Deck**: each wire a prism of ``facets`` flat faces (an STL of triangles, none longer than
  ``MAX_ELEMENT`` along a wire), ``circumscribed`` about the cylinder (its faces touch it) or
  ``inscribed`` in it (its edges lie on it); faces face up, down and sideways, so a
  circumscribed prism has the cylinder's height and aperture exactly and bulges only between.
- **Vibration**: the deck and the back wall at rest, the particles in the screen's frame with
  the inertial force m·Aω² sin(ωt) ê added (a translating frame: the same physics as a moving
  mesh, at a sixth of the cost); positions and velocities are turned back to the lab frame on
  reading. A particle released at rest in the lab starts with −u̇(t) in the screen's frame.
- **Materials**: E = 2G(1+ν) from each Material; restitution, friction and rolling friction
  from the scene's interactions; ``model hertz tangential history rolling_friction cdt``, with
  optional model ``keywords`` (``limitForce on tangential_damping off`` gives Coulomb's
  friction impulse, as this engine does: ``tests/test_liggghts.py``).
- **Feed**: the scene's own draw (diameters, spots, release times), each particle created at
  its step, in order, only where it overlaps no particle; a blocked release is retried every
  ``FEED_RETRY`` steps, as this engine does.
- **Products**: particle centres are written every ``DUMP_INTERVAL`` s of simulated time while
  near the deck; fates are this engine's rule (``dem.core.kernels.mesh.classify``) applied to
  them, the crossing time interpolated between two samples; the first contact with the deck
  (``landing_time``) is the middle of the first interval in which the deck's force on the
  particle was not zero (so to within half a ``DUMP_INTERVAL``).
"""
from __future__ import annotations

import math
import os
import re
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from dem.banana.screen_run import _left_fraction, screen_dataset
from dem.banana.sieving import LOST, OVERSIZE, UNDERSIZE
from dem.core import liggghts
from dem.core.kernels.mesh import classify
from dem.core.kernels.records import FEED_RETRY
from dem.core.provenance import run_attrs
from dem.errors import check_range

#: the deck's default prism: faces per wire, and its fit to the cylinder
FACETS = 8
PRISMS = ("circumscribed", "inscribed")
#: longest triangle edge along a wire (m); LIGGGHTS 3.8 aborted on elements of about 30 mm
MAX_ELEMENT = 10e-3
#: simulated time (s) between two samples of the particles near the deck
DUMP_INTERVAL = 1e-3
#: how far below a panel's mesh plane (beyond the largest particle and a wire) sampling goes (m)
SAMPLE_MARGIN = 2e-3


def locking_diameters(screen, mu: float, wires: str = "round") -> tuple:
    """(d_min, d_max) m: the spheres that self-lock (peg) in a square aperture of ``screen``
    with friction ``mu`` at the wires: a sphere resting on four wires is held by friction
    where its contact normals rise θ < arctan μ above the mesh plane. On ``"round"`` wires
    cos θ = (p/2)/(d/2 + w/2), so a < d < p√(1+μ²) − w; on 8-faced ``"circumscribed"`` prisms
    the sphere rests on the edges at 22.5° (whose normals span 0–45°), cos θ = a/d, so
    a < d < a√(1+μ²) (p pitch, w wire diameter, a aperture)."""
    grip = math.sqrt(1.0 + mu * mu)
    if wires == "round":
        return screen.aperture, screen.pitch * grip - screen.wire_diameter
    if wires == "circumscribed":
        return screen.aperture, screen.aperture * grip
    raise ValueError(f"wires = {wires!r}; allowed: round, circumscribed")


def prism_triangles(a, b, normal, radius: float, facets: int, prism: str) -> np.ndarray:
    """(2·facets, 3, 3) m: the side of a prism about the wire from ``a`` to ``b`` (m) of
    ``radius`` (m), ``normal`` a unit vector across the axis (the panel's normal); its faces
    centred at angles 2πk/facets from the in-plane direction, so with facets a multiple of 4
    faces look up, down and sideways; vertices at the radius (inscribed) or at
    radius / cos(π/facets) (circumscribed)."""
    a, b, n = (np.asarray(v, float) for v in (a, b, normal))
    axis = (b - a) / np.linalg.norm(b - a)
    q = np.cross(axis, n)
    q /= np.linalg.norm(q)
    n = np.cross(q, axis)
    rho = radius / math.cos(math.pi / facets) if prism == "circumscribed" else radius
    theta = math.pi / facets + 2.0 * math.pi * np.arange(facets) / facets
    ring = rho * (np.cos(theta)[:, None] * q + np.sin(theta)[:, None] * n)
    r0, r1 = a + ring, b + ring
    r0n, r1n = np.roll(r0, -1, axis=0), np.roll(r1, -1, axis=0)
    return np.concatenate([np.stack([r0, r1, r1n], axis=1), np.stack([r0, r1n, r0n], axis=1)])


def deck_triangles(screen, facets: int = FACETS, prism: str = "circumscribed") -> np.ndarray:
    """(n, 3, 3) m: the screen's wires at rest as prisms: along the slope at y = p/2 + i·p,
    across at s = p/2 + j·p along each panel, axes in the panel plane (as ``dem.model.deck``)."""
    check_range("facets", facets, 3, 64, "faces per wire", closed_low=True, closed_high=True)
    if prism not in PRISMS:
        raise ValueError(f"prism = {prism!r}: allowed {', '.join(PRISMS)}")
    org, tan, nrm, length = screen.panels()
    p, r, width = screen.pitch, 0.5 * screen.wire_diameter, screen.width
    across = np.array([0.0, 1.0, 0.0])
    tris = []
    for o, t, n, L in zip(org, tan, nrm, length):
        for y in np.arange(0.5 * p, width, p):
            cuts = np.linspace(0.0, L, max(1, math.ceil(L / MAX_ELEMENT)) + 1)
            tris += [prism_triangles(o + s0 * t + y * across, o + s1 * t + y * across, n, r, facets, prism)
                     for s0, s1 in zip(cuts[:-1], cuts[1:])]
        for s in np.arange(0.5 * p, L, p):
            cuts = np.linspace(0.0, width, max(1, math.ceil(width / MAX_ELEMENT)) + 1)
            tris += [prism_triangles(o + s * t + y0 * across, o + s * t + y1 * across, n, r, facets, prism)
                     for y0, y1 in zip(cuts[:-1], cuts[1:])]
    return np.concatenate(tris)


def write_stl(path, triangles) -> Path:
    """An ASCII STL of ``triangles`` (n, 3, 3) m (normals from the vertex order)."""
    lines = ["solid deck"]
    for tri in np.asarray(triangles, float):
        nv = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        nv /= np.linalg.norm(nv)
        lines += [f" facet normal {nv[0]:.9g} {nv[1]:.9g} {nv[2]:.9g}", "  outer loop"]
        lines += [f"   vertex {x:.12g} {y:.12g} {z:.12g}" for x, y, z in tri]
        lines += ["  endloop", " endfacet"]
    Path(path).write_text("\n".join(lines + ["endsolid deck"]) + "\n")
    return Path(path)


def _f(x) -> str:
    """A number as LIGGGHTS reads it, every digit kept."""
    return repr(float(x))


def _check_scene(scene):
    if scene.screen is None:
        raise ValueError("Scene.screen: a LIGGGHTS screen run needs a deck (dem.scenes.banana_screen)")
    if bool(np.any(scene.all_particles("shape") != "sphere")):
        raise ValueError("Particles.shape: LIGGGHTS screen runs take spheres only "
                         "(banana_screen(..., spheres_only=True))")
    if len(scene.materials) != 2 or len(scene.particles) != 1:
        raise ValueError("Scene.materials: a LIGGGHTS screen run takes one particle material and "
                         "one deck material")


def _frame(scene):
    """(A ê (m), ω (rad/s)) of the screen's vibration u(t) = A sin(ωt) ê (zero when at rest)."""
    m = scene.screen.motion
    if m is None or m.amplitude == 0.0:
        return np.zeros(3), 0.0
    return m.amplitude * np.asarray(m.direction), m.omega


def _regions(scene, margin: float, name: str) -> list:
    """LIGGGHTS region commands of ``name``: above each panel's mesh plane less ``margin`` (m),
    within the panel's x range (the last one up to the discharge end plus ``margin``)."""
    org, tan, nrm, length = scene.screen.panels()
    lines, parts = [], []
    for k, (o, t, n, L) in enumerate(zip(org, tan, nrm, length)):
        x0, x1 = (o[0], o[0] + L * t[0]) if k else (-1.0, o[0] + L * t[0])
        if k == len(org) - 1:
            x1 = scene.screen.discharge_x + (margin if name == "sampled" else 0.0)
        p = o - margin * n
        lines += [f"region {name}_p{k} plane {_f(p[0])} {_f(p[1])} {_f(p[2])} {_f(n[0])} {_f(n[1])} {_f(n[2])} units box",
                  f"region {name}_x{k} block {_f(x0)} {_f(x1)} INF INF INF INF units box",
                  f"region {name}_{k} intersect 2 {name}_p{k} {name}_x{k}"]
        parts.append(f"{name}_{k}")
    return lines + [f"region {name} union {len(parts)} {' '.join(parts)}"]


def _sample_steps(scene) -> int:
    """Steps between two samples of the particles near the deck (about ``DUMP_INTERVAL``)."""
    return max(1, int(round(DUMP_INTERVAL / scene.dt)))


def input_script(scene, deck: str = "deck.stl", keywords: str = "") -> str:
    """The LIGGGHTS input of a spheres-only screen scene (its deck in the STL file ``deck``):
    the feed as one block per particle, the run until the scene's end rule or time limit;
    ``keywords``: contact-model keywords after every contact model (pairs and walls)."""
    _check_scene(scene)
    sand = scene.particles[0].material
    steel = scene.screen.material
    pp, pw = scene.interaction(sand, sand), scene.interaction(sand, steel)
    mat = {m.name: dict(shear_modulus=m.shear_modulus, poisson=m.poisson) for m in scene.materials}
    box = scene.domain
    periodic = box.periodic if box is not None else (False, False, False)
    dt = scene.dt
    amp, omega = _frame(scene)
    g = np.asarray(scene.gravity)
    d = scene.all_particles("diameter")
    r_max = 0.5 * float(d.max())
    wire = scene.screen.wire_diameter
    width = box.upper[1] - box.lower[1]
    every = max(1, int(round(scene.output_interval / dt)))
    sample = _sample_steps(scene)
    lines = [liggghts.HEADER.format(boundary=" ".join("p" if p else "f" for p in periodic)).rstrip(),
             f"region box block {_f(box.lower[0])} {_f(box.upper[0])} {_f(box.lower[1])} {_f(box.upper[1])} "
             f"{_f(box.lower[2])} {_f(box.upper[2])} units box",
             "create_box 2 box",
             f"atom_modify sort 1000 {_f(2.0 * r_max)}",       # the box starts empty: a bin size of its own
             f"neighbor {float(scene.skin if scene.skin is not None else 0.5 * d.max()):.9g} bin",
             "neigh_modify delay 0",
             liggghts.materials(mat[sand], mat[steel], (pp.restitution, pw.restitution),
                                (pp.friction, pw.friction), (pp.rolling_friction, pw.rolling_friction)).rstrip(),
             f"pair_style gran {liggghts.MODEL} {keywords}".rstrip(), "pair_coeff * *", f"timestep {_f(dt)}",
             f"fix deck all mesh/surface file {deck} type 2",
             f"fix wdeck all wall/gran {liggghts.MODEL} mesh n_meshes 1 meshes deck store_force yes {keywords}".rstrip()]
    for k, wall in enumerate(scene.walls):
        n, p = np.asarray(wall.normal), np.asarray(wall.point)
        axis = int(np.argmax(np.abs(n)))
        if abs(abs(n[axis]) - 1.0) > 1e-12:
            raise ValueError(f"Scene.walls[{k}]: LIGGGHTS' primitive walls are planes x, y or z = const, "
                             f"not normal {tuple(n)}")
        lines.append(f"fix wall{k} all wall/gran {liggghts.MODEL} primitive type 2 {'xyz'[axis]}plane {_f(p[axis])} "
                     f"{keywords}".rstrip())
    gn = float(np.linalg.norm(g))
    if gn > 0:
        lines.append(f"fix grav all gravity {_f(gn)} vector {_f(g[0] / gn)} {_f(g[1] / gn)} {_f(g[2] / gn)}")
    if omega > 0:        # the screen's frame: inertial force −m ü = m A ω² sin(ωt) ê
        lines += [f"variable fi{c} atom mass*{_f(amp[c] * omega ** 2)}*sin({_f(omega)}*time)" for c in range(3)]
        lines.append("fix inertia all addforce v_fi0 v_fi1 v_fi2")
    lines += ["fix integr all nve/sphere",
              "variable fdeck atom sqrt(f_force_wdeck[1]^2+f_force_wdeck[2]^2+f_force_wdeck[3]^2)",
              f"fix touch all ave/atom 1 {sample} {sample} v_fdeck",
              *_regions(scene, r_max + wire, "onscreen"),
              *_regions(scene, 2.0 * r_max + wire + SAMPLE_MARGIN, "sampled"),
              f"dump trace all custom {sample} trace.txt id x y z vx vy vz f_touch",
              "dump_modify trace region sampled",
              "variable t equal time",
              "compute rad all property/atom radius",
              "variable px equal 0.0", "variable py equal 0.0", "variable pz equal 0.0", "variable pr equal 0.0",
              f"variable gap atom (x-v_px)^2+((y-v_py)-{_f(width)}*round((y-v_py)/{_f(width)}))^2"
              f"+(z-v_pz)^2-(c_rad+v_pr)^2" if periodic[1] else
              "variable gap atom (x-v_px)^2+(y-v_py)^2+(z-v_pz)^2-(c_rad+v_pr)^2",
              "compute gapmin all reduce min v_gap",
              "variable blocked equal c_gapmin<0",
              "variable retry equal " + f"{FEED_RETRY}-step%{FEED_RETRY}",
              "thermo_style custom step atoms c_gapmin", "thermo 100000000", "thermo_modify lost ignore norm no",
              "variable onmass equal mass(all,onscreen)"]
    spots = scene.all_particles("position")
    release = scene.all_particles("release_time")
    rho = scene.material(sand).density
    limit = math.ceil(scene.duration / dt - 1e-9)
    for k in np.argsort(release, kind="stable"):
        step = max(0, math.ceil(release[k] / dt - 1e-9))     # the step whose end time reaches it
        if step > limit:                                       # due after the time limit: never fed
            break
        x = spots[k]
        lines += [f"variable px equal {_f(x[0])}-{_f(amp[0])}*sin({_f(omega)}*time)",
                  f"variable py equal {_f(x[1])}-{_f(amp[1])}*sin({_f(omega)}*time)",
                  f"variable pz equal {_f(x[2])}-{_f(amp[2])}*sin({_f(omega)}*time)",
                  f"variable pr equal {_f(0.5 * d[k])}",
                  f"variable n equal ({step}-step)*(({step}-step)>0)",
                  "run ${n} post no",
                  f"label wait{k}",
                  f'if "${{blocked}} > 0" then "run ${{retry}} pre no post no" "jump SELF wait{k}"',
                  "create_atoms 1 single ${px} ${py} ${pz} units box",
                  f"set atom {k + 1} diameter {_f(d[k])}", f"set atom {k + 1} density {_f(rho)}",
                  *[f"variable v{c} equal {_f(-amp[c] * omega)}*cos({_f(omega)}*time)" for c in range(3)],
                  f"set atom {k + 1} vx ${{v0}} vy ${{v1}} vz ${{v2}}",
                  f'print "RELEASE {k + 1} ${{t}}"']
    threshold = (1.0 - _left_fraction(scene)) * float(np.sum(rho * math.pi / 6.0 * d ** 3))
    lines += ["label drain",
              f"variable n equal ({every}-step%{every})*(step<{limit})",
              'if "${n} == 0" then "jump SELF done"',
              "run ${n} pre no post no",
              f'if "${{onmass}} <= {_f(threshold)}" then "jump SELF done"',
              "jump SELF drain",
              "label done",
              'print "END ${t}"']
    return "\n".join(lines) + "\n"


def run(scene, workdir=None, facets: int = FACETS, prism: str = "circumscribed", nice: int = 0,
        cpu: int | None = None, keywords: str = ""):
    """Compute the screen scene in LIGGGHTS (in ``workdir``, else a temporary folder removed
    after) and read it into a run dataset (``read``). ``facets``, ``prism``: the deck's wires
    (``deck_triangles``); ``nice``, ``cpu``: the process's niceness and core
    (``dem.core.liggghts.run``); ``keywords``: contact-model keywords (``input_script``). Raises RuntimeError with the log's tail where LIGGGHTS fails."""
    if workdir is None:
        with tempfile.TemporaryDirectory(prefix="liggghts-screen-") as work:
            return run(scene, work, facets, prism, nice, cpu, keywords)
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    write_stl(work / "deck.stl", deck_triangles(scene.screen, facets, prism))
    wall, used = time.perf_counter(), _children_cpu()
    text = liggghts.run(input_script(scene, keywords=keywords), work, name="in.screen", nice=nice, cpu=cpu)
    attrs = dict(wall_seconds=time.perf_counter() - wall, cpu_seconds=_children_cpu() - used,
                 facets=int(facets), prism=prism, model=f"{liggghts.MODEL} {keywords}".rstrip())
    return read(scene, text, work / "trace.txt", attrs)


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes so far."""
    t = os.times()
    return t.children_user + t.children_system


_RELEASE = re.compile(r"^RELEASE (\d+) (\S+)$", re.M)
_END = re.compile(r"^END (\S+)$", re.M)
_SETTINGS = re.compile(r"^\s*(\d+) settings made for diameter", re.M)


def read(scene, log_text: str, trace, attrs: dict):
    """The run dataset of a LIGGGHTS screen run from its log's text and its trace (the
    particles near the deck every ``DUMP_INTERVAL``), the same variables as this engine's;
    ``attrs``: what the run's attributes add (its deck, model, wall and CPU seconds)."""
    n = scene.n_particles
    dt = scene.dt
    released = {int(i): float(t) for i, t in _RELEASE.findall(log_text)}
    made = [int(s) for s in _SETTINGS.findall(log_text)]
    end = _END.search(log_text)
    drawn = scene.all_particles("release_time")
    due = int(np.sum(np.ceil(drawn / dt - 1e-9) <= math.ceil(scene.duration / dt - 1e-9)))
    if sorted(released) != list(range(1, due + 1)) or made != [1] * due or end is None:
        raise liggghts.failure(f"released {len(released)} of the {due} particles due as numbered "
                               f"({made.count(1)} found by id) or did not end", log_text, trace)
    # the step LIGGGHTS created each particle at; one due after the time limit keeps its drawn time
    release = np.array([released.get(i + 1, drawn[i]) for i in range(n)])
    cols = ["id", "x", "y", "z", "vx", "vy", "vz", "touch"]
    rows = pd.read_csv(trace, sep=" ", header=None, names=cols + ["rest"], usecols=range(8),
                       dtype=str, keep_default_na=False, engine="c")
    step_rows = rows["id"].eq("ITEM:") & rows["x"].eq("TIMESTEP")
    steps = pd.to_numeric(rows["id"].shift(-1).where(step_rows), errors="coerce").ffill()
    atom = rows["touch"].ne("") & ~rows["id"].eq("ITEM:")
    data = rows[atom].astype(float).to_numpy()
    t_sample = steps[atom].to_numpy() * dt
    amp, omega = _frame(scene)
    return _products(scene, release, data, t_sample, amp, omega, float(end.group(1)), attrs)


def _products(scene, release, data, t_sample, amp, omega, t_end, attrs):
    """Fates, times and the time series from the samples (id, x, y, z, vx, vy, vz, touch) in
    the screen's frame at times ``t_sample`` (s)."""
    n = scene.n_particles
    d = scene.all_particles("diameter")
    rho = scene.material(scene.particles[0].material).density
    mass = rho * math.pi / 6.0 * d ** 3
    org, tan, nrm, length = scene.screen.panels()
    discharge, wire_r = scene.screen.discharge_x, 0.5 * scene.screen.wire_diameter
    land, exit_t = np.full(n, np.nan), np.full(n, np.nan)
    fate, panel = np.zeros(n, np.int8), np.full(n, -1, np.int8)
    exit_x = np.full((n, 3), np.nan)
    order = np.lexsort((t_sample, data[:, 0]))
    data, t_sample = data[order], t_sample[order]
    ids = data[:, 0].astype(int) - 1
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    bounds = np.r_[starts, len(ids)]
    shift = lambda t: np.multiply.outer(np.sin(omega * np.asarray(t)), amp)  # noqa: E731  u(t), m
    last_seen = np.full(n, np.nan)
    interval = _sample_steps(scene) * scene.dt
    for a, b in zip(bounds[:-1], bounds[1:]):
        i = ids[a]
        q, t, touch = data[a:b, 1:4], t_sample[a:b], data[a:b, 7]
        last_seen[i] = t[-1]
        # the deck's force averaged over the interval before each sample; a particle's first
        # sample (created within its interval) holds no average yet
        touched = np.flatnonzero((touch > 0) & (t - interval >= release[i] - 0.5 * scene.dt))
        if touched.size:
            land[i] = t[touched[0]] - 0.5 * interval
        prev = None
        for j in range(len(t)):
            f, k = classify(q[j, 0], q[j, 1], q[j, 2], 0.5 * d[i], org, tan, nrm, length, discharge, wire_r)
            if f == 0:
                prev = j
                continue
            frac = 1.0
            if prev is not None:
                if f == OVERSIZE:
                    before, after = q[prev, 0] - discharge, q[j, 0] - discharge
                else:
                    margin = lambda p: float(np.dot(p - org[k], nrm[k])) + 0.5 * d[i] + 2.0 * wire_r  # noqa: E731
                    before, after = margin(q[prev]), margin(q[j])
                frac = before / (before - after) if before != after else 1.0
                frac = min(max(frac, 0.0), 1.0)
            t0 = t[prev] if prev is not None else t[j]
            exit_t[i] = t0 + frac * (t[j] - t0)
            fate[i], panel[i] = f, k
            exit_x[i] = q[j] + shift(t[j])
            if np.isnan(land[i]) or land[i] > exit_t[i]:
                land[i] = exit_t[i]
            break
    # a particle that left the sampled region without a fate went out of the domain's sides
    gone = (fate == 0) & np.isfinite(last_seen) & (last_seen < t_end - DUMP_INTERVAL)
    fate[gone], exit_t[gone] = LOST, last_seen[gone] + 0.5 * interval
    every = max(1, int(round(scene.output_interval / scene.dt)))
    limit = math.ceil(scene.duration / scene.dt - 1e-9)
    grid = np.arange(every, limit + every, every)
    grid = np.minimum(grid, limit)[: np.searchsorted(np.minimum(grid, limit), limit) + 1] * scene.dt
    # LIGGGHTS ends a run by its own count of the mass on the screen, exact at its last step,
    # which can fall between samples: a run it ended before the time limit is finished there,
    # even where the samples miss a last crossing (that particle counts as on the screen)
    grid = grid[grid <= t_end + 0.5 * scene.dt]
    ended = t_end < limit * scene.dt - 0.5 * scene.dt
    fraction = _left_fraction(scene)
    done = [bool(np.all(release <= t) and mass[np.isfinite(exit_t) & (exit_t <= t)].sum() >= fraction * mass.sum())
            for t in grid]
    finished = any(done) or ended
    stop = grid[done.index(True)] if any(done) else grid[-1]
    grid = grid[grid <= stop + 1e-12]
    late = np.isfinite(exit_t) & (exit_t > stop)
    fate[late], panel[late], exit_t[late], exit_x[late] = 0, -1, np.nan, np.nan
    land[np.isfinite(land) & (land > stop)] = np.nan
    series = _series(grid, mass, release, exit_t, fate, panel, scene.screen.n_panels, data, ids, t_sample,
                     amp, omega)
    snaps = _snapshots(scene, grid, release, data, ids, t_sample, exit_t, shift)
    bodies = dict(mass=mass, release_time=release, landing_time=land, exit_time=exit_t, fate=fate,
                  exit_panel=panel, exit_position=exit_x)
    steps = int(round(stop / scene.dt))
    return screen_dataset(scene, bodies, series, snaps, stop, finished, {
        "dt": scene.dt, "steps": steps, **attrs,
        "compile_seconds": 0.0, "sphere_steps_per_second": float("nan"),
        "finished": int(finished), "time_limit": scene.duration, "resumed_at": 0.0,
        "end_rule": f"{fraction:.0%} of the fed mass has left the screen",
        **run_attrs(), "code": liggghts.installed_version(), "sample_interval": DUMP_INTERVAL,
        "liggghts_end_time": t_end})


def _series(grid, mass, release, exit_t, fate, panel, n_panels, data, ids, t_sample, amp, omega):
    """The time series at ``grid`` (s) from the per-particle events; the kinetic energy from the
    samples nearest each time (translational, in the lab frame; NaN where none)."""
    out = {k: [] for k in ("time", "under", "over", "on", "fed", "ke", "ratio", "n_under", "n_over",
                           "on_mass", "fed_mass", "lost")}
    times = np.unique(t_sample)
    for t in grid:
        left = np.isfinite(exit_t) & (exit_t <= t)
        fed = release <= t
        on = fed & ~left
        out["time"].append(float(t))
        out["under"].append(np.array([mass[left & (fate == UNDERSIZE) & (panel == k)].sum() for k in range(n_panels)]))
        out["over"].append(mass[left & (fate == OVERSIZE)].sum())
        out["on"].append(int(on.sum()))
        out["fed"].append(int(fed.sum()))
        out["n_under"].append(int((left & (fate == UNDERSIZE)).sum()))
        out["n_over"].append(int((left & (fate == OVERSIZE)).sum()))
        out["lost"].append(int((left & (fate == LOST)).sum()))
        out["on_mass"].append(mass[on].sum())
        out["fed_mass"].append(mass[fed].sum())
        ts = times[np.argmin(np.abs(times - t))] if times.size else np.nan
        rows = (t_sample == ts) & on[ids] if abs(ts - t) < 0.5 * DUMP_INTERVAL else np.zeros(len(ids), bool)
        v = data[rows, 4:7] + amp * omega * math.cos(omega * t)
        out["ke"].append(float(0.5 * np.sum(mass[ids[rows]] * np.sum(v * v, axis=1))) if rows.any() else np.nan)
        out["ratio"].append(np.nan)
    return out


def _snapshots(scene, grid, release, data, ids, t_sample, exit_t, shift):
    """Positions (lab frame) at the snapshot times this engine would take (NaN: off the screen)."""
    n = scene.n_particles
    n_snap = getattr(getattr(scene, "setup", None), "snapshots", 6)
    snap_every = max(1, int(np.ceil(release.max() / max(n_snap - 1, 1) / scene.output_interval)))
    snaps = {"time": [], "position": []}
    for k, t in enumerate(grid, start=1):
        if k % snap_every or len(snaps["time"]) >= n_snap:
            continue
        pos = np.full((n, 3), np.nan)
        rows = np.abs(t_sample - t) < 0.5 * DUMP_INTERVAL
        on = (release[ids[rows]] <= t) & ~(exit_t[ids[rows]] <= t)
        pos[ids[rows][on]] = data[rows, 1:4][on] + shift(t)
        snaps["time"].append(float(t))
        snaps["position"].append(pos)
    return snaps
