"""One compiled step per set of effects, compiled once per machine, not once per process.

``make_advance(effects)`` writes a copy of ``dem.core.kernels.step`` with its effect switches
frozen to the kernel cache folder (``build/kernels/`` in the project, or ``$DEM_KERNEL_CACHE``),
named by a hash of the effects, of the source of every kernel module and of numba's version,
and imports it; numba caches the copy's machine code beside it (``__pycache__``), so a later
process with the same effects loads that code instead of compiling it. A copy is written once
(under a lock, then never touched again: numba's cache is keyed on the file's time stamp)."""
from __future__ import annotations

import fcntl
import hashlib
import importlib.util
import os
import sys
from functools import lru_cache
from pathlib import Path

import numba

from dem.paths import BUILD

from . import step as template

KERNELS = Path(__file__).resolve().parent
CACHE = Path(os.environ.get("DEM_KERNEL_CACHE", BUILD / "kernels"))


def copy_path(effects, parallel: bool) -> Path:
    """Where the step copy of ``effects`` (a ``dem.core.scene.Effects``), threaded or not, lives."""
    h = hashlib.sha256(numba.__version__.encode())
    for f in sorted(KERNELS.glob("*.py")):
        h.update(f.name.encode() + f.read_bytes())
    h.update(repr([bool(getattr(effects, field)) for field in template.SWITCHES.values()] + [parallel]).encode())
    return CACHE / f"step_{h.hexdigest()[:16]}.py"


def copy_source(effects, parallel: bool) -> str:
    """The text of ``dem.core.kernels.step`` with each switch set from ``effects`` and PARALLEL."""
    text = Path(template.__file__).read_text()
    values = {name: bool(getattr(effects, field)) for name, field in template.SWITCHES.items()}
    for name, value in {**values, "PARALLEL": parallel}.items():
        line = f"\n{name} = True\n"
        if text.count(line) != 1:
            raise RuntimeError(f"dem.core.kernels.step must set {name} = True on a line of its own, once")
        text = text.replace(line, f"\n{name} = {value}\n")
    return text


def load_copy(path: Path, text: str):
    """Write ``text`` to ``path`` unless it is there (under a lock, whole or not at all; never
    rewritten after: numba's cache is keyed on the file's time stamp) and import it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / ".lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)           # one writer; readers wait for a whole file
        if not path.exists():
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(f"dem_kernels_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@lru_cache(maxsize=None)
def make_advance(effects, parallel: bool = False):
    """The compiled ``advance`` of the step for ``effects``, threaded (``parallel``) or serial
    (compiled, or loaded from the disk cache, at its first call)."""
    return load_copy(copy_path(effects, parallel), copy_source(effects, parallel)).advance


def on_disk(effects, parallel: bool = False) -> bool:
    """Whether the machine code of the step for ``effects`` (threaded or not) is on disk."""
    path = copy_path(effects, parallel)
    return any((path.parent / "__pycache__").glob(f"{path.stem}.advance-*.nbi"))
