"""The benchmark scenes: a polydisperse sand bed on a steel plane, periodic in x and y."""
from __future__ import annotations

import math

import numpy as np

from dem.core.engine import Engine
from dem.core.scene import Scene
from dem.model.geometry import Box, Plane, Vibration
from dem.model.materials import Interaction, Material
from dem.model.particles import Particles
from dem.paths import BUILD
from dem.version import MODEL_VERSION

SAND = Material("sand", density=2678, shear_modulus=23e6, poisson=0.3)
STEEL = Material("steel", density=7861, shear_modulus=79.98e9, poisson=0.29)
TABLE1 = {("sand", "sand"): Interaction(0.1, 0.545, 0.01), ("sand", "steel"): Interaction(0.2, 0.5, 0.01)}
D_MIN, D_MAX = 0.4e-3, 1.2e-3     # m
DT = 1e-6                         # s
SKIN = 3e-4                       # m
SPACING = 1.3e-3                  # m, lattice spacing of the initial packing
LAYERS = 10                       # lattice layers of the shallow bed (it settles about 4 mm deep)
DEEP = 4                          # a deep bed: DEEP times the spheres and layers on the same square
BASE = 2000                       # spheres of the prepared shallow bed
#: the preparation run (dt in s, steps) of the shallow and the deep bed: dt at the limit of its
#: fastest impact, time for the lattice to collapse into a bed at rest (80 ms; 240 ms for the
#: deep one, which falls about 50 mm)
PREPARE = {False: (1.6e-6, 50_000), True: (1.2e-6, 200_000)}
CACHE = BUILD / "bench"


def lattice(n: int, seed: int = 0, layers: int = LAYERS):
    """Diameters (n,) uniform in 0.4–1.2 mm on a square-base lattice of ~``layers`` layers,
    every other layer shifted by half a spacing (so the falling spheres do not land on each
    other in columns) and each sphere by up to 0.05 mm at random.

    Returns (diameter, position, box_lower, box_upper) in m; the floor is z = 0."""
    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(n / layers)))
    layers = int(math.ceil(n / side**2))
    k = np.arange(side**2 * layers)[:n]
    ix, iy, iz = k % side, (k // side) % side, k // side**2
    shift = 0.5 * (iz % 2) + rng.uniform(-0.05e-3, 0.05e-3, (2, k.size)) / SPACING
    pos = np.column_stack([(ix + 0.5 + shift[0]) * SPACING, (iy + 0.5 + shift[1]) * SPACING,
                           0.7e-3 + iz * SPACING])
    diam = rng.uniform(D_MIN, D_MAX, n)
    length = side * SPACING
    top = pos[:, 2].max() + 2 * SPACING
    return diam, pos, (0.0, 0.0, 0.0), (length, length, top)


def settled_bed(n: int, seed: int = 0, deep: bool = False):
    """A bed at rest of n = base · 4^k spheres: the ``lattice`` of base spheres collapsed
    under gravity in a preparation run (cached in build/bench/), tiled 2 × 2 k times in the
    periodic x–y plane. The shallow bed's base is BASE spheres in LAYERS layers; the deep
    one's, DEEP times as many in DEEP times the layers on the same square (its preparation
    runs on two threads: the same bits as on one).
    Returns (diameter, position, box_lower, box_upper) in m."""
    scale = DEEP if deep else 1
    base = BASE * scale
    tiles = int(round(math.log(n / base, 4))) if n >= base else -1
    if tiles < 0 or base * 4**tiles != n:
        raise ValueError(f"settled_bed: n = {n} must be {base} × 4^k for the {'deep' if deep else 'shallow'} bed")
    path = CACHE / f"settled_{base}_{seed}_v{MODEL_VERSION}.npz"
    d, p, lo, hi = lattice(base, seed, LAYERS * scale)
    if path.exists():
        p = np.load(path)["position"]
    else:
        dt, steps = PREPARE[deep]
        e = Engine(bed_scene(d, p, lo, hi, dt=dt), threads=2 if deep else 1)
        e.advance(steps)
        CACHE.mkdir(parents=True, exist_ok=True)
        p = e.bx.copy()
        np.savez(path, position=p)
    hi = np.array(hi, float)
    for _ in range(tiles):
        shifts = [(0, 0), (hi[0], 0), (0, hi[1]), (hi[0], hi[1])]
        p = np.concatenate([p + (sx, sy, 0.0) for sx, sy in shifts])
        d = np.tile(d, 4)
        hi[:2] *= 2
    return d, p, lo, tuple(hi)


def shuffled(diameter, position, seed: int = 0):
    """The same bed with its spheres stored in a random order, as a random insertion or another
    code's file leaves them (the lattice's order is spatial, a layer's rows one after the
    other): (diameter, position)."""
    order = np.random.default_rng(seed).permutation(len(diameter))
    return np.asarray(diameter)[order], np.asarray(position)[order]


def bed_scene(diameter, position, lower, upper, velocity=None, angular_velocity=None,
              vibrating=False, interactions=TABLE1, shape=None, duration=1e-3, dt=DT) -> Scene:
    """The settle scene (or, ``vibrating``, the same bed on a plane at 20 Hz, 2 mm, 45°)."""
    motion = Vibration(20.0, 2e-3, (math.sqrt(0.5), 0.0, math.sqrt(0.5))) if vibrating else None
    return Scene(
        materials=[SAND, STEEL], interactions=interactions,
        particles=Particles("sand", diameter, position, velocity=velocity,
                            angular_velocity=angular_velocity, shape=shape),
        walls=[Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "steel", motion=motion)],
        domain=Box(lower, (upper[0], upper[1], upper[2] + 0.02), periodic=(True, True, False)),
        duration=duration, dt=dt, skin=SKIN)
