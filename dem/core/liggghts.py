"""Running Debian's LIGGGHTS (3.8) as a separate process: its materials, contact model and log.

LIGGGHTS runs as a subprocess only (importing its shared library into the process that has
imported ``dem`` crashed its STL reader). Everything is SI: metres, seconds, kg/m³, Pa. Atom
type 1 is the particles' material, type 2 the walls' and the deck's.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

#: the closest LIGGGHTS equivalent of this engine's contact law (Hertz–Mindlin with tangential
#: history, constant directional-torque rolling friction), for pairs and walls alike
MODEL = "model hertz tangential history rolling_friction cdt"

LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.M)
VERSION = re.compile(r"^LIGGGHTS \(Version ([^,)]*)", re.M)

#: the lines every input starts with: SI units, spheres, neighbours of ghost atoms' velocities,
#: and the steel modulus (above LIGGGHTS' default limit for "soft" particles)
HEADER = """\
units           si
atom_style      granular
atom_modify     map array
boundary        {boundary}
newton          off
communicate     single vel yes
hard_particles  yes
"""

#: the material fixes: Young's modulus and Poisson ratio per atom type, restitution, friction
#: and rolling friction per type pair
MATERIALS = """\
fix m1 all property/global youngsModulus peratomtype {E_1!r} {E_2!r}
fix m2 all property/global poissonsRatio peratomtype {nu_1!r} {nu_2!r}
fix m3 all property/global coefficientRestitution peratomtypepair 2 {pair_e}
fix m4 all property/global coefficientFriction peratomtypepair 2 {pair_mu}
fix m5 all property/global coefficientRollingFriction peratomtypepair 2 {pair_mur}
"""


def youngs(shear_modulus: float, poisson: float) -> float:
    """E = 2G(1+ν) in Pa, from the shear modulus G (Pa) and Poisson's ratio ν."""
    return float(2.0 * shear_modulus * (1.0 + poisson))


def pair_matrix(particle_particle: float, particle_wall: float) -> str:
    """The 2×2 type-pair matrix (11 12 21 22) of a coefficient; LIGGGHTS wants a wall–wall
    entry too, which never acts, so it repeats particle–wall."""
    a, b = float(particle_particle), float(particle_wall)
    return f"{a!r} {b!r} {b!r} {b!r}"


def materials(particle: dict, wall: dict, restitution: tuple, friction: tuple, rolling: tuple) -> str:
    """The material fixes of a two-type scene. ``particle`` and ``wall``: dicts with
    shear_modulus (Pa) and poisson; each coefficient a (particle–particle, particle–wall) pair."""
    return MATERIALS.format(
        E_1=youngs(particle["shear_modulus"], particle["poisson"]),
        E_2=youngs(wall["shear_modulus"], wall["poisson"]),
        nu_1=float(particle["poisson"]), nu_2=float(wall["poisson"]),
        pair_e=pair_matrix(*restitution), pair_mu=pair_matrix(*friction), pair_mur=pair_matrix(*rolling))


def executable() -> str:
    """The path of ``liggghts``; RuntimeError where it is not installed."""
    exe = shutil.which("liggghts")
    if exe is None:
        raise RuntimeError("liggghts not found on PATH (Debian: apt-get install liggghts)")
    return exe


@lru_cache(maxsize=None)
def installed_version() -> str:
    """The installed LIGGGHTS' version ('LIGGGHTS-PUBLIC 3.8.0'), read from an empty run."""
    with tempfile.TemporaryDirectory(prefix="liggghts-version-") as work:
        (Path(work) / "in.empty").write_text("\n")
        proc = subprocess.run([executable(), "-in", "in.empty", "-log", "none"], cwd=work,
                              stdin=subprocess.DEVNULL, capture_output=True, text=True)
    found = VERSION.search(proc.stdout)
    if found is None:
        raise RuntimeError(f"liggghts printed no version:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return found.group(1).strip()


def run(script: str, workdir, name: str = "in.liggghts", processes: int = 1, cpu: int | None = None,
        nice: int = 0) -> str:
    """Run the input ``script`` in LIGGGHTS in ``workdir`` (files it reads must be there; its
    log goes to log.liggghts, its screen output to screen.txt);
    ``processes`` MPI ranks (Open MPI's ``mpirun`` for more than one), one rank pinned to core
    ``cpu`` where given (``taskset``), at niceness ``nice``. Returns the log's text; raises
    RuntimeError with the log's tail where LIGGGHTS fails."""
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    (work / name).write_text(script)
    log = work / "log.liggghts"
    launch = [] if processes == 1 else [shutil.which("mpirun") or "mpirun", "-np", str(processes),
                                        "--allow-run-as-root", "--bind-to", "core"]
    if processes == 1 and cpu is not None:
        launch = ["taskset", "-c", str(cpu)]
    if nice:
        launch = ["nice", "-n", str(int(nice))] + launch
    # the screen output goes to a file: LIGGGHTS' STL reader crashes writing to "-screen none"
    with open(work / "screen.txt", "w") as screen:
        proc = subprocess.run(launch + [executable(), "-in", name, "-log", log.name], cwd=work,
                              stdin=subprocess.DEVNULL, stdout=screen, stderr=subprocess.PIPE, text=True)
    text = log.read_text(errors="replace") if log.exists() else ""
    if proc.returncode != 0 or "ERROR" in text:
        raise failure(f"failed with exit code {proc.returncode}", text + proc.stderr, log)
    return text


def failure(why: str, text: str, log) -> RuntimeError:
    """A RuntimeError saying ``why``, with the last 30 lines of the log ``text``."""
    tail = "\n".join(text.splitlines()[-30:])
    return RuntimeError(f"LIGGGHTS {why} (log {log}):\n{tail}")
