"""One compiled step per set of effects, compiled once per machine, not once per process.

``make_advance(effects)`` writes a copy of ``dem.core.kernels.step`` with its effect switches
frozen to the kernel cache folder (``cache_folder``: ``$DEM_KERNEL_CACHE``, else ``kernels/`` in
the user's cache folder, ``dem.paths.user_cache``, shared by every clone), named by a hash of the
effects, of the source of every kernel module and of numba's version, and imports it; numba
caches the copy's machine code beside it (``__pycache__``), so a later process with the same
effects loads that code instead of compiling it. A copy is written once (under a lock, then
never touched again: numba's cache is keyed on the file's time stamp), and compiled by one
process at a time (under the copy's own lock): processes that start together, such as the
test suite's workers, compile it once and the others load it."""
from __future__ import annotations

import fcntl
import hashlib
import importlib.util
import os
import sys
import time
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

import numba

from dem.paths import user_cache

from . import step as template

KERNELS = Path(__file__).resolve().parent
#: what a compile of the step is said to take before one has been timed in the cache folder (s)
COMPILE_GUESS = 60.0
#: the file in the cache folder that keeps the wall time (s) of the last compile there
LAST_COMPILE = "last_compile_seconds"


def cache_folder(env=os.environ) -> Path:
    """The kernel cache: ``$DEM_KERNEL_CACHE``, else ``kernels/`` in the user's cache folder."""
    return Path(env["DEM_KERNEL_CACHE"]) if env.get("DEM_KERNEL_CACHE") else user_cache(env) / "kernels"


CACHE = cache_folder()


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
    with _locked(path.parent / ".lock"):           # one writer; readers wait for a whole file
        if not path.exists():
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(f"dem_kernels_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    _compile_alone(module.advance, path)
    return module


@contextmanager
def _locked(lock: Path):
    """Hold an exclusive POSIX lock on the file ``lock`` (made if missing)."""
    with open(lock, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        yield


def _compile_alone(dispatcher, path: Path):
    """Make ``dispatcher`` compile under the lock of its copy at ``path``: a process that waits
    for it finds the machine code the first one cached and loads it (numba looks in its disk
    cache before compiling); a compile that missed the cache is timed in ``LAST_COMPILE``."""
    compile_ = dispatcher.compile

    def compile(sig):
        with _locked(path.with_name(f".{path.stem}.lock")):
            misses, t0 = sum(dispatcher.stats.cache_misses.values()), time.perf_counter()
            entry = compile_(sig)
            if sum(dispatcher.stats.cache_misses.values()) > misses:
                _note_compile(path.parent, time.perf_counter() - t0)
            return entry

    dispatcher.compile = compile


def _note_compile(folder: Path, seconds: float):
    tmp = folder / f".{LAST_COMPILE}.{os.getpid()}.tmp"
    tmp.write_text(f"{seconds:.1f}\n")
    os.replace(tmp, folder / LAST_COMPILE)


def compile_estimate() -> float:
    """About how long (s) a compile of the step takes here: the last one timed in the cache
    folder, else ``COMPILE_GUESS``."""
    try:
        return float((CACHE / LAST_COMPILE).read_text())
    except (OSError, ValueError):
        return COMPILE_GUESS


@lru_cache(maxsize=None)
def make_advance(effects, parallel: bool = False):
    """The compiled ``advance`` of the step for ``effects``, threaded (``parallel``) or serial
    (compiled, or loaded from the disk cache, at its first call)."""
    return load_copy(copy_path(effects, parallel), copy_source(effects, parallel)).advance


def on_disk(effects, parallel: bool = False) -> bool:
    """Whether the machine code of the step for ``effects`` (threaded or not) is on disk."""
    path = copy_path(effects, parallel)
    return any((path.parent / "__pycache__").glob(f"{path.stem}.advance-*.nbi"))
