"""Run the "settle" benchmark scene in LIGGGHTS (Debian's ``liggghts``, 3.8) as a peer benchmark.

Same scene as the numba engine: spheres of sand on a flat steel floor under gravity, periodic
in x and y, Hertz–Mindlin contacts with tangential history and constant-torque (CDT) rolling
friction. Everything is SI: metres, seconds, kg/m³, Pa.
"""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

# Table 1 of the paper. Atom type 1 = sand (the particles), 2 = steel (the floor).
_SAND = dict(density=2678.0, shear_modulus=23e6, poisson=0.3)
_STEEL = dict(density=7861.0, shear_modulus=79.98e9, poisson=0.29)  # density unused: the wall is fixed
# (sand–sand, sand–steel): restitution, static friction, rolling friction (dimensionless).
_RESTITUTION = (0.1, 0.2)
_FRICTION = (0.545, 0.5)
_ROLLING = (0.01, 0.01)

_MODEL = "model hertz tangential history rolling_friction cdt"

_SCRIPT = """\
units           si
atom_style      granular
atom_modify     map array
boundary        p p f
newton          off
communicate     single vel yes
hard_particles  yes
read_data       {data}
neighbor        {skin!r} bin
neigh_modify    delay 0

fix m1 all property/global youngsModulus peratomtype {E_sand!r} {E_steel!r}
fix m2 all property/global poissonsRatio peratomtype {nu_sand!r} {nu_steel!r}
fix m3 all property/global coefficientRestitution peratomtypepair 2 {pair_e}
fix m4 all property/global coefficientFriction peratomtypepair 2 {pair_mu}
fix m5 all property/global coefficientRollingFriction peratomtypepair 2 {pair_mur}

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

_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.M)
_VERSION = re.compile(r"^LIGGGHTS \(Version ([^,)]*)", re.M)


def _youngs(m: dict) -> float:
    """E = 2G(1+ν) in Pa."""
    return 2.0 * m["shear_modulus"] * (1.0 + m["poisson"])


def _pair_matrix(c: tuple) -> str:
    """The 2×2 type-pair matrix (11 12 21 22) of a (sand–sand, sand–steel) coefficient.

    LIGGGHTS wants a steel–steel entry too; the floor never touches itself, so it repeats
    sand–steel."""
    return f"{c[0]!r} {c[1]!r} {c[1]!r} {c[1]!r}"


def _write_data(path: Path, diameter: np.ndarray, position: np.ndarray, box_lower, box_upper) -> None:
    """A ``read_data`` file for atom_style granular: ``id type diameter density x y z`` (SI)."""
    lines = ["LIGGGHTS data file: settle scene (SI units)", "",
             f"{len(diameter)} atoms", "2 atom types", ""]
    for lo, hi, ax in zip(box_lower, box_upper, "xyz"):
        lines.append(f"{float(lo)!r} {float(hi)!r} {ax}lo {ax}hi")
    lines += ["", "Atoms", ""]
    rho = _SAND["density"]
    lines += [f"{i + 1} 1 {d!r} {rho!r} {x!r} {y!r} {z!r}"
              for i, (d, (x, y, z)) in enumerate(zip(diameter.tolist(), position.tolist()))]
    path.write_text("\n".join(lines) + "\n")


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
    exe = shutil.which("liggghts")
    if exe is None:
        raise RuntimeError("liggghts not found on PATH (apt-get install liggghts)")
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    data, script, log = work / "settle.data", work / "in.settle", work / "log.liggghts"
    _write_data(data, diameter, position, box_lower, box_upper)
    script.write_text(_SCRIPT.format(
        data=data.name, skin=float(skin), dt=float(dt), model=_MODEL,
        E_sand=_youngs(_SAND), E_steel=_youngs(_STEEL),
        nu_sand=_SAND["poisson"], nu_steel=_STEEL["poisson"],
        pair_e=_pair_matrix(_RESTITUTION), pair_mu=_pair_matrix(_FRICTION),
        pair_mur=_pair_matrix(_ROLLING), z_floor=float(box_lower[2]),
        settle_steps=int(settle_steps),
        timed_runs="\n".join([f"run             {max(1, int(timed_steps) // rounds)}"] * rounds)))
    launch = [] if processes == 1 else [shutil.which("mpirun") or "mpirun", "-np", str(processes),
                                        "--allow-run-as-root", "--bind-to", "core"]
    if processes == 1 and cpu is not None:
        launch = ["taskset", "-c", str(cpu)]
    proc = subprocess.run(launch + [exe, "-in", script.name, "-log", log.name, "-screen", "none"],
                          cwd=work, stdin=subprocess.DEVNULL, capture_output=True, text=True)
    text = log.read_text(errors="replace") if log.exists() else ""

    def fail(why: str):
        tail = "\n".join((text + proc.stdout + proc.stderr).splitlines()[-30:])
        return RuntimeError(f"LIGGGHTS {why} (log {log}):\n{tail}")

    loops = _LOOP.findall(text)
    if proc.returncode != 0 or len(loops) != 1 + rounds:
        raise fail(f"failed with exit code {proc.returncode}")
    seconds, _, steps, atoms = min(((float(t), n, int(s), int(a)) for t, n, s, a in loops[1:]))
    if atoms != len(diameter):
        raise fail(f"lost atoms: {atoms} of {len(diameter)} left")
    version = _VERSION.search(text)
    return dict(seconds=seconds, steps=steps, atoms=atoms, sphere_steps_per_s=atoms * steps / seconds,
                version=version.group(1) if version else "unknown", log=str(log))
