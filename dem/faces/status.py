"""``make status``: the run files under data/runs/, shipped or computed here.

A run file git tracks is shipped (every clone has it); one it does not track was computed on
this machine (a rerun at other seeds, a run of your own screen, a study's new runs): it is
not shipped, and a fresh clone computes it again. Listed by folder, each local one with its
setting.
"""
from __future__ import annotations

import json
import subprocess
from collections import Counter
from pathlib import Path

from dem.paths import ROOT
from dem.study.campaign import RUNS


def _git_files(*args) -> list[Path] | None:
    """The files ``git ls-files <args> -- <RUNS>`` names (None: no git repository here)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", *args, "--", str(RUNS)], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return [ROOT / name for name in out.split("\0") if name.endswith(".nc")]


def local_runs() -> list[Path] | None:
    """Run files under data/runs/ that git does not track (computed here), sorted; None
    without a git repository."""
    found = _git_files("--others", "--exclude-standard")
    return None if found is None else sorted(found)


def setting(path: Path) -> str:
    """A run file's setting from its attrs: "20 Hz, 2 mm, 45°, seed 3, slopes_deg=…"."""
    import netCDF4
    try:
        with netCDF4.Dataset(path) as nc:
            origin = json.loads(nc.getncattr("scene")).get("origin") or {}
    except (OSError, AttributeError, ValueError):
        return "(cannot be read)"
    k = dict(origin.get("kwargs", {}))
    if not {"frequency_hz", "amplitude_mm", "angle_deg"} <= set(k):
        return "(not a screen run of the campaign)"
    head = f"{k.pop('frequency_hz'):g} Hz, {k.pop('amplitude_mm'):g} mm, {k.pop('angle_deg'):g}°, seed {k.pop('seed', 0)}"
    k.pop("fidelity", None)
    return ", ".join([head, *(f"{name}={value}" for name, value in sorted(k.items()))])


def report() -> str:
    """Shipped and local run files per folder of data/runs/, then each local one."""
    shipped, local = _git_files(), local_runs()
    if shipped is None:
        return "data/runs/: not a git checkout, so shipped and local runs cannot be told apart"
    count = Counter(p.parent.name for p in shipped)
    here = Counter(p.parent.name for p in local)
    lines = [f"data/runs/{name}/: {count[name]} shipped, {here[name]} computed here (not shipped)"
             for name in sorted(set(count) | set(here))]
    lines += [f"  not shipped: {p.relative_to(ROOT)}  {setting(p)}" for p in local]
    return "\n".join(lines)


def main():
    print(report())


if __name__ == "__main__":
    main()
