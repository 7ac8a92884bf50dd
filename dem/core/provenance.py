"""Facts about the software that made a run: package versions and the git commit."""
from __future__ import annotations

import hashlib
import json
import subprocess
from functools import lru_cache
from importlib import metadata

from dem.paths import ROOT
from dem.version import MODEL_VERSION

PACKAGES = ("numpy", "numba", "scipy", "xarray", "netCDF4")
#: attrs of a run dataset that describe the session that made it, not its results
SESSION_ATTRS = frozenset({"wall_seconds", "cpu_seconds", "compile_seconds", "sphere_steps_per_second",
                           "git_commit", "resumed_at"})


@lru_cache(maxsize=None)
def package_versions() -> str:
    """'name==version' of the packages a run depends on, comma separated."""
    return ", ".join(f"{p}=={metadata.version(p)}" for p in PACKAGES)


@lru_cache(maxsize=None)
def git_commit() -> str:
    """The project's git commit (with '+dirty' for local changes), or 'unknown'."""
    root = ROOT
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True).stdout.strip()
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


#: significant digits of the numbers a run key hashes: enough to tell any two settings apart,
#: few enough that a derived number's last bits do not change the key (the time step derives
#: from the particles' masses, which numpy and LAPACK compute on CPU-specific code paths)
KEY_DIGITS = 12


def described(obj):
    """``obj`` (a scene's ``to_dict`` or any JSON-like value) with every float rounded to
    KEY_DIGITS significant digits, so that runs of one description share a key on every CPU."""
    if isinstance(obj, float):
        return float(f"{obj:.{KEY_DIGITS}g}")
    if isinstance(obj, dict):
        return {k: described(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [described(v) for v in obj]
    return obj


def digest(obj) -> str:
    """sha256 (hex) of ``obj`` as canonical JSON: the identity of a run's description."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def run_attrs() -> dict:
    """attrs every run dataset carries about its software."""
    return {"model_version": MODEL_VERSION, "packages": package_versions(), "git_commit": git_commit()}


def result_attrs(ds) -> dict:
    """The attrs of run dataset ``ds`` that two runs of the same scene and seed must share (an
    array's as a list, so that two such dicts compare with ==)."""
    return {k: v.tolist() if hasattr(v, "tolist") else v for k, v in ds.attrs.items() if k not in SESSION_ATTRS}
