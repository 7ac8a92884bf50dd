"""Golden runs: two small scenes whose datasets are committed with the MODEL_VERSION that made
them, and recomputed by the suite bit for bit (``test_golden.py``).

Regenerate them only together with a raised ``dem.MODEL_VERSION``, or when a golden scene itself
changes (the screen uses the quick preset): ``.venv/bin/python tests/_golden.py``.

Each golden file stores, in its attribute ``constants_digest``, the digest of the clump shapes'
mass constants (``dem.model.shapes.constants_digest``) of the machine that made it: machines
with the same digest compute the same bits, so the suite recomputes a golden run bit for bit
wherever the digests agree and skips only where they say another CPU type. The reference runs
were made on the compendium's machine (digest 438f921942dd); another CPU type may have golden
runs of its own, ``<name>.<digest>.nc``, made by the same model version with
``.venv/bin/python tests/_golden.py --platform``.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

import dem
from dem.banana import presets as scenes
from dem.core.io import write_run
from dem.model.shapes import constants_digest

HERE = Path(__file__).resolve().parent / "golden"
#: the attribute of a golden file that holds its machine's ``constants_digest``
DIGEST = "constants_digest"


def screen_scene():
    """The screen at the paper's optimum, quick preset cut to 30 particles: clumps, friction,
    rolling friction, the moving mesh, the back wall, a periodic width and the feed."""
    return scenes.banana_screen(22.0, 2.2, 39.0, fidelity="quick", seed=3, count=30, time_limit=1.5)


def box_scene():
    """24 clumps of every shape dropped into a closed box on a vibrating floor: pairs,
    friction, rolling friction, clumps, moving walls and removal through closed sides."""
    rng = np.random.default_rng(7)
    sand = dem.Material("sand", density=2678, shear_modulus=23e6, poisson=0.3)
    steel = dem.Material("steel", density=7861, shear_modulus=79.98e9, poisson=0.29)
    n = 24
    k = np.arange(n)
    pos = np.column_stack([0.8e-3 + 1.6e-3 * (k % 4), 0.8e-3 + 1.6e-3 * ((k // 4) % 2),
                           1.0e-3 + 1.6e-3 * (k // 8)]) + rng.uniform(-1e-4, 1e-4, (n, 3))
    shapes = ["sphere", "dimer", "trimer", "triangle", "tetrahedron", "quad"]
    s2 = math.sqrt(0.5)
    return dem.Scene(
        materials=[sand, steel],
        interactions={("sand", "sand"): dem.Interaction(0.1, 0.545, 0.01),
                      ("sand", "steel"): dem.Interaction(0.2, 0.5, 0.01)},
        particles=dem.Particles("sand", rng.uniform(0.6e-3, 0.9e-3, n), pos,
                                velocity=rng.normal(0, 0.05, (n, 3)), shape=[shapes[i % 6] for i in k]),
        walls=[dem.Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "steel",
                         motion=dem.Vibration(40.0, 0.5e-3, (s2, 0.0, s2)))],
        domain=dem.Box((-2e-3, -1e-3, -1e-3), (6.4e-3, 4.2e-3, 8e-3), periodic=(False, False, False)),
        duration=0.02, output_interval=2e-3)


GOLDEN = {"screen": screen_scene, "box": box_scene}


def path_of(name: str, platform: str | None = None) -> Path:
    """The golden run ``name``: the reference, or the one of the shape constants ``platform``."""
    return HERE / (f"{name}.nc" if platform is None else f"{name}.{platform}.nc")


def golden_path(name: str) -> Path:
    """The golden run of ``name`` for this machine: its own where there is one, else the reference."""
    own = path_of(name, constants_digest())
    return own if own.exists() else path_of(name)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--platform", action="store_true",
                    help="write this machine's golden runs (<name>.<digest>.nc), not the reference")
    platform = constants_digest() if ap.parse_args(argv).platform else None
    for name, make in GOLDEN.items():
        ds = dem.run(make())
        ds.attrs[DIGEST] = constants_digest()
        write_run(ds, path_of(name, platform))
        print(f"{path_of(name, platform)}: MODEL_VERSION {ds.attrs['model_version']}, {ds.attrs['steps']} steps")


if __name__ == "__main__":
    sys.exit(main())
