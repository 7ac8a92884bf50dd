"""Run the "settle" benchmark scene in LIGGGHTS (Debian's ``liggghts``, 3.8) as a peer benchmark.

Same scene as the numba engine: spheres of sand on a flat steel floor under gravity, periodic
in x and y, Hertz–Mindlin contacts with tangential history and constant-torque (CDT) rolling
friction. Everything is SI: metres, seconds, kg/m³, Pa. The LIGGGHTS process, its materials
and its log are ``dem.core.liggghts``'s.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from dem.banana.presets import DECK, PARTICLE, PARTICLE_DECK, PARTICLE_PARTICLE
from dem.core import liggghts

#: the ranks split the bed in x and y only (LIGGGHTS' default grid splits the longest side of the
#: box, the height above a deep bed, and leaves one rank all the spheres)
_SCRIPT = liggghts.HEADER + """\
processors      * * 1
read_data       {data}
neighbor        {skin!r} bin
neigh_modify    delay 0

{materials}
pair_style      gran {model}
pair_coeff      * *
timestep        {dt!r}

fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix floor all wall/gran {model} primitive type 2 zplane {z_floor!r}
fix integr all nve/sphere

thermo_style    custom step atoms ke
thermo          5000

run             {settle_steps}
{timed_runs}
"""


def _write_data(path: Path, diameter: np.ndarray, position: np.ndarray, box_lower, box_upper) -> None:
    """A ``read_data`` file for atom_style granular: ``id type diameter density x y z`` (SI)."""
    lines = ["LIGGGHTS data file: settle scene (SI units)", "",
             f"{len(diameter)} atoms", "2 atom types", ""]
    for lo, hi, ax in zip(box_lower, box_upper, "xyz"):
        lines.append(f"{float(lo)!r} {float(hi)!r} {ax}lo {ax}hi")
    lines += ["", "Atoms", ""]
    rho = PARTICLE["density"]
    lines += [f"{i + 1} 1 {d!r} {rho!r} {x!r} {y!r} {z!r}"
              for i, (d, (x, y, z)) in enumerate(zip(diameter.tolist(), position.tolist()))]
    path.write_text("\n".join(lines) + "\n")


def table1_materials() -> str:
    """LIGGGHTS' material fixes of the settle scene: Table 1's sand and steel, each coefficient
    as its (particle–particle, particle–deck) pair."""
    return liggghts.materials(PARTICLE, DECK, *((PARTICLE_PARTICLE[k], PARTICLE_DECK[k])
                                                for k in ("restitution", "friction", "rolling_friction")))


def run_settle(diameter, position, box_lower, box_upper, dt, settle_steps, timed_steps, skin,
               workdir, processes: int = 1, rounds: int = 1, cpu: int | None = None) -> dict:
    """Settle spheres onto the floor in LIGGGHTS and time what follows, in ``rounds`` runs of
    timed_steps / rounds steps each; the fastest counts (as ``dem.faces.bench``'s own rounds).

    ``diameter`` (N,) and ``position`` (N, 3) in m; ``box_lower``/``box_upper`` 3-tuples in m
    (periodic in x, y; fixed in z with the frictional floor at z = box_lower[2]); ``dt`` in s;
    ``settle_steps`` and ``timed_steps`` step counts of the untimed and timed runs; ``skin``
    the neighbour-list skin in m; ``workdir`` a folder for the data, input and log files;
    ``processes`` MPI ranks (more than one through Open MPI's ``mpirun``); one rank runs on core
    ``cpu`` alone where given (``taskset``).

    Returns dict(seconds=T wall time of the fastest timed run in s, steps, atoms,
    sphere_steps_per_s=atoms·steps/T, version, log=path of the log file).
    Raises RuntimeError with the log's tail if LIGGGHTS fails or loses atoms.
    """
    diameter = np.asarray(diameter, dtype=float)
    position = np.asarray(position, dtype=float)
    if diameter.ndim != 1 or position.shape != (len(diameter), 3):
        raise ValueError(f"diameter (N,) and position (N, 3) expected, got {diameter.shape} "
                         f"and {position.shape}")
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    _write_data(work / "settle.data", diameter, position, box_lower, box_upper)
    text = liggghts.run(_SCRIPT.format(
        boundary="p p f", data="settle.data", skin=float(skin), dt=float(dt), model=liggghts.MODEL,
        materials=table1_materials(),
        z_floor=float(box_lower[2]), settle_steps=int(settle_steps),
        timed_runs="\n".join([f"run             {max(1, int(timed_steps) // rounds)}"] * rounds)),
        work, name="in.settle", processes=processes, cpu=cpu)
    log = work / "log.liggghts"
    loops = liggghts.LOOP.findall(text)
    if len(loops) != 1 + rounds:
        raise liggghts.failure(f"ran {len(loops)} runs, not {1 + rounds}", text, log)
    seconds, _, steps, atoms = min(((float(t), n, int(s), int(a)) for t, n, s, a in loops[1:]))
    if atoms != len(diameter):
        raise liggghts.failure(f"lost atoms: {atoms} of {len(diameter)} left", text, log)
    version = liggghts.VERSION.search(text)
    return dict(seconds=seconds, steps=steps, atoms=atoms, sphere_steps_per_s=atoms * steps / seconds,
                version=version.group(1) if version else "unknown", log=str(log))
