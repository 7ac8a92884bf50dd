"""One compiled step per set of effects, compiled once and cached on disk.

``step_module(effects)`` writes a copy of the template ``dem.kernels.step`` with each effect
switch set to the scene's value (``PAIRS = True`` …) into the kernel cache folder, named by a
hash of the switches, of every kernel module's source and of the numba version, imports it,
and returns the module. Numba treats the switches as compile-time constants, so a
switched-off effect is compiled away, and caches the copy's compiled code beside it: a second
process starting the same kind of scene loads the machine code instead of compiling it. A
lock file per copy lets one process compile while the others wait and then load.

The folder is ``$DEM_KERNEL_CACHE`` or ``build/kernels`` in the project.
"""
from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import importlib.util
import os
import re
import sys
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

import numba

HERE = Path(__file__).resolve().parent
TEMPLATE = HERE / "step.py"
SWITCHES = re.compile(r"# ---- effects:.*?\n(.*?)# ---- end of effects\n", re.S)
#: the template's effect switches and the ``dem.scene.Effects`` fields they stand for
NAMES = {"PAIRS": "pairs", "WALLS": "walls", "FRICTION": "friction", "ROLLING": "rolling",
         "CLUMPS": "clumps", "MOVING": "moving_walls", "PERIODIC": "periodic", "CLOSED": "closed",
         "FEED": "feed", "MESH": "mesh"}


def cache_folder() -> Path:
    """Where the specialised copies and numba's cache of them live."""
    return Path(os.environ.get("DEM_KERNEL_CACHE", HERE.parent.parent / "build" / "kernels"))


def source_digest() -> str:
    """sha256 of every kernel module's source and of the numba version (16 hex)."""
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(HERE.glob("*.py")):
        h.update(path.name.encode() + path.read_bytes())
    return h.hexdigest()[:16]


def specialised_source(effects) -> str:
    """The template with its switch line replaced by one line per effect."""
    values = dataclasses.asdict(effects)
    lines = "".join(f"{name} = {bool(values[field])}\n" for name, field in NAMES.items())
    text = TEMPLATE.read_text()
    if not SWITCHES.search(text):
        raise RuntimeError(f"{TEMPLATE}: the effect switches' markers are missing")
    return SWITCHES.sub(lambda m: m.group(0).replace(m.group(1), lines), text, count=1)


@lru_cache(maxsize=None)
def step_module(effects):
    """The imported specialised step module for ``effects`` (a ``dem.scene.Effects``)."""
    values = dataclasses.asdict(effects)
    tag = "".join("1" if values[f] else "0" for f in NAMES.values())
    name = f"dem_step_{tag}_{source_digest()}"
    folder = cache_folder()
    path = folder / f"{name}.py"
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{name}.{os.getpid()}.tmp"
        tmp.write_text(specialised_source(effects))
        os.replace(tmp, path)          # concurrent writers write the same text
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module         # numba's cache finds the module again by this name
    spec.loader.exec_module(module)
    return module


@contextmanager
def compile_lock(module):
    """Hold an exclusive lock on the module's lock file (one compiler at a time)."""
    with open(Path(module.__file__).with_suffix(".lock"), "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
