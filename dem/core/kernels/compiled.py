"""The step compiled once per machine, not once per process, and each of its stages once per
set of the effects it reads, shared by every scene whose effects agree on them.

``make_advance(effects)`` writes a copy of ``dem.core.kernels.step`` with its effect switches
frozen (``copy_source``) to the kernel cache folder (``cache_folder``: ``$DEM_KERNEL_CACHE``,
else ``kernels/`` in the user's cache folder, ``dem.paths.user_cache``, shared by every clone),
named by a hash of the switches, of the source of every kernel module and of numba's version,
and imports it. Its ``advance`` calls the stages (``STAGES``: the step's functions compiled on
their own, not inlined), each taken from a copy keyed by the switches that stage reads
(``reads``; the others left at their template value), so a new set of effects compiles only
the stages whose own switches are new, and ``advance`` itself. numba caches each copy's
machine code beside it (``__pycache__``), so a later process with the same effects loads that
code instead of compiling it. A copy is written once (under a lock, then never touched again:
numba's cache is keyed on the file's time stamp), and each function is compiled by one process
at a time (under its own lock): processes that start together, such as the test suite's
workers, compile it once and the others load it."""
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
from numba.core.dispatcher import Dispatcher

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


def switches(effects, parallel: bool) -> dict:
    """The step's switches for ``effects`` (a ``dem.core.scene.Effects``), threaded or not:
    {name: bool}, PARALLEL included."""
    return {**{name: bool(getattr(effects, field)) for name, field in template.SWITCHES.items()},
            "PARALLEL": parallel}


def copy_path(values: dict, kind: str = "step", text: str = "") -> Path:
    """Where the copy of the step with switches ``values`` lives (``kind``: step, stage, ...;
    ``text``: the copy's own text where it is not the step's with these switches)."""
    h = hashlib.sha256(numba.__version__.encode())
    for f in sorted(KERNELS.glob("*.py")):
        h.update(f.name.encode() + f.read_bytes())
    h.update(repr(sorted(values.items())).encode() + text.encode())
    return CACHE / f"{kind}_{h.hexdigest()[:16]}.py"


def copy_source(values: dict) -> str:
    """The text of ``dem.core.kernels.step`` with each switch set from ``values``."""
    text = Path(template.__file__).read_text()
    for name, value in values.items():
        line = f"\n{name} = True\n"
        if text.count(line) != 1:
            raise RuntimeError(f"dem.core.kernels.step must set {name} = True on a line of its own, once")
        text = text.replace(line, f"\n{name} = {bool(value)}\n")
    return text


def _own_functions(module=template) -> dict:
    """The compiled functions defined in the step's module: {name: dispatcher}."""
    return {name: f for name, f in vars(module).items()
            if isinstance(f, Dispatcher) and f.py_func.__module__ == module.__name__}


@lru_cache(maxsize=None)
def _calls(name: str, module=template) -> frozenset:
    """The functions of the step copy ``module`` compiled on their own (not inlined there) that
    its ``name`` calls, itself or through the inlined helpers it calls."""
    own = _own_functions(module)
    found = set()
    for callee in set(own[name].py_func.__code__.co_names) & set(own) - {name}:
        inlined = own[callee].targetoptions.get("inline", "never") == "always"
        found |= _calls(callee, module) if inlined else {callee}
    return frozenset(found)


#: the stages of ``advance``: the step's functions compiled on their own that it calls
STAGES = tuple(name for name in _own_functions() if name in _calls("advance"))


@lru_cache(maxsize=None)
def reads(name: str) -> frozenset:
    """The switches the step's function ``name`` reads, itself or through the step's functions
    it calls (from their code's global names); PARALLEL for a function with parallel loops
    (its decorator is chosen by it)."""
    own = _own_functions()
    names = set(own[name].py_func.__code__.co_names)
    found = names & ({"PARALLEL"} | set(template.SWITCHES))
    if own[name].targetoptions.get("parallel"):
        found.add("PARALLEL")
    for callee in names & set(own) - {name}:
        found |= reads(callee)
    return frozenset(found)


def _key(name: str, values: dict) -> tuple:
    return tuple(sorted((k, v) for k, v in values.items() if k in reads(name)))


@lru_cache(maxsize=None)
def _bound(name: str, key: tuple):
    """The step's function ``name`` from the copy keyed by the switches it reads (``key``:
    (name, value) pairs), calling its own compiled callees from theirs, compiled (or loaded)
    under its own lock."""
    values = dict(key)
    path = copy_path(values, "stage")
    module = load_copy(path, copy_source(values))
    _bind_callees(module, name, values)
    f = getattr(module, name)
    _compile_alone(f, path.with_name(f".{path.stem}.{name}.lock"))
    return f


def _bind_callees(module, name: str, values: dict):
    for callee in _calls(name, module):
        setattr(module, callee, _bound(callee, _key(callee, values)))


@lru_cache(maxsize=None)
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
    return module


def with_stages(module, values: dict):
    """The ``advance`` of the step copy ``module`` (switches ``values``) calling each stage, and
    each stage each function of its own, from the copy keyed by the switches it reads; it
    compiles (or loads) under its copy's lock."""
    _bind_callees(module, "advance", values)
    _compile_alone(module.advance, Path(module.__file__).with_name(f".{Path(module.__file__).stem}.lock"))
    return module.advance


@contextmanager
def _locked(lock: Path):
    """Hold an exclusive POSIX lock on the file ``lock`` (made if missing)."""
    with open(lock, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        yield


def _compile_alone(dispatcher, lock: Path):
    """Make ``dispatcher`` compile under the file lock ``lock``, once (a second call leaves it
    as it is): a process that waits for it finds the machine code the first one cached and
    loads it (numba looks in its disk cache before compiling); a compile of ``advance`` that
    missed the cache is timed in ``LAST_COMPILE``."""
    if getattr(dispatcher, "_compiles_alone", False):
        return
    compile_ = dispatcher.compile

    def compile(sig):
        with _locked(lock):
            misses, t0 = sum(dispatcher.stats.cache_misses.values()), time.perf_counter()
            entry = compile_(sig)
            if dispatcher.__name__ == "advance" and sum(dispatcher.stats.cache_misses.values()) > misses:
                _note_compile(lock.parent, time.perf_counter() - t0)
            return entry

    dispatcher.compile = compile
    dispatcher._compiles_alone = True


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
    values = switches(effects, parallel)
    return with_stages(load_copy(copy_path(values), copy_source(values)), values)


def on_disk(effects, parallel: bool = False) -> bool:
    """Whether the machine code of the step for ``effects`` (threaded or not) is on disk."""
    path = copy_path(switches(effects, parallel))
    return any((path.parent / "__pycache__").glob(f"{path.stem}.advance-*.nbi"))
