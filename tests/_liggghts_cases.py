"""Few-sphere scenes run in LIGGGHTS (as a subprocess, ``dem.core.liggghts``) for the
cross-code tests: the spheres' final state after a number of steps. SI units."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from dem.core import liggghts


def _f(x) -> str:
    return repr(float(x))


def run_spheres(diameter, position, velocity, omega, density, particle, wall, e, mu, mur, dt, steps,
                box, gravity=0.0, floor=None, deck=None, extra=(), keywords=""):
    """Final (position (n, 3), velocity (n, 3), omega (n, 3)) of spheres of one material after
    ``steps`` steps of ``dt`` s. ``particle``, ``wall``: dicts of shear_modulus (Pa) and
    poisson; e, mu, mur: (particle–particle, particle–wall) pairs; box: (lower, upper) m, all
    sides fixed; gravity (m/s², along −z); floor: z (m) of a steel plane; deck: triangles
    (n, 3, 3) m of a steel mesh (``dem.banana.liggghts``); extra: input lines before the run;
    keywords: contact-model keywords (``limitForce on``, ``tangential_damping off``) for the pairs
    and every wall, after the model."""
    from dem.banana.liggghts import write_stl

    d = np.atleast_1d(np.asarray(diameter, float))
    x, v, w = (np.asarray(a, float).reshape(-1, 3) for a in (position, velocity, omega))
    lo, hi = box
    lo, hi = box
    data = ["LIGGGHTS data file: a few spheres (SI units)", "", f"{len(d)} atoms", "2 atom types", ""]
    data += [f"{_f(lo[k])} {_f(hi[k])} {ax}lo {ax}hi" for k, ax in enumerate("xyz")]
    data += ["", "Atoms", ""] + [f"{k} 1 {_f(dk)} {_f(density)} {_f(xk[0])} {_f(xk[1])} {_f(xk[2])}"
                                 for k, (dk, xk) in enumerate(zip(d, x), start=1)]
    data += ["", "Velocities", ""] + [f"{k} " + " ".join(_f(c) for c in (*vk, *wk))
                                      for k, (vk, wk) in enumerate(zip(v, w), start=1)]
    lines = [liggghts.HEADER.format(boundary="f f f").rstrip(), "read_data spheres.data",
             f"neighbor {_f(0.25 * d.max())} bin", "neigh_modify delay 0",
             liggghts.materials(particle, wall, e, mu, mur).rstrip(),
             f"pair_style gran {liggghts.MODEL} {keywords}".rstrip(), "pair_coeff * *", f"timestep {_f(dt)}"]
    if floor is not None:
        lines.append(f"fix floor all wall/gran {liggghts.MODEL} primitive type 2 zplane {_f(floor)} {keywords}".rstrip())
    if deck is not None:
        lines += ["fix deck all mesh/surface file deck.stl type 2",
                  f"fix wdeck all wall/gran {liggghts.MODEL} mesh n_meshes 1 meshes deck {keywords}".rstrip()]
    if gravity:
        lines.append(f"fix grav all gravity {_f(gravity)} vector 0.0 0.0 -1.0")
    lines += ["fix integr all nve/sphere", *extra,
              f"dump final all custom {int(steps)} final.txt id x y z vx vy vz omegax omegay omegaz",
              "dump_modify final sort id", f"run {int(steps)}"]
    with tempfile.TemporaryDirectory(prefix="liggghts-case-") as work:
        Path(work, "spheres.data").write_text("\n".join(data) + "\n")
        if deck is not None:
            write_stl(Path(work) / "deck.stl", deck)
        liggghts.run("\n".join(lines) + "\n", work, name="in.case")
        rows = Path(work, "final.txt").read_text().split("ITEM: ATOMS")[-1].splitlines()[1:]
    table = np.array([[float(c) for c in r.split()] for r in rows if r.strip()])
    return table[:, 1:4], table[:, 4:7], table[:, 7:10]
