"""``make timings``: how long the README's two commands take on this machine, measured.

Runs ``make test``, then ``make reproduce`` with every run cached (the default standard
campaign; it must compute nothing, or nothing is recorded), each timed from outside: wall
time and the CPU time of the whole process tree, with the machine's load average when it
started (other work on the machine stretches the wall time). Writes ``figures/timings.md``
(atomically) and the README's block of it; rerun it on a quiet machine to refresh them.
"""
from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import time
from datetime import datetime, timezone

import pandas as pd

from dem.faces import readme
from dem.faces.figures import save_table
from dem.paths import DATA, ROOT

NAME = "timings"
#: (the README's command, the make goal that runs it)
COMMANDS = (("make test", ["make", "test"]), ("make reproduce, every run cached", ["make", "reproduce"]))
#: pytest's closing line ("276 passed, 1 xfailed in 1417.2s"), without the time
CLOSING = re.compile(r"=* ?(\d+ passed.*?) in [\d.]+s")


def timed(argv: list) -> dict:
    """Run ``argv`` in the project's root (its output passed on); its wall and CPU seconds
    (the process tree's user + system time) and the text it printed."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    for line in proc.stdout:
        sys.stdout.write(line)
        lines.append(line)
    if proc.wait() != 0:
        sys.exit(f"{' '.join(argv)} exited {proc.returncode}: nothing recorded")
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall": wall, "cpu": cpu, "output": "".join(lines)}


def run_files() -> dict:
    """Every cached run file: path → (size, mtime); a reproduce that computed a run changes it."""
    return {p: (p.stat().st_size, p.stat().st_mtime_ns) for p in (DATA / "runs").rglob("*.nc")}


def measure() -> pd.DataFrame:
    """Both commands timed, one row each."""
    rows = {}
    for label, argv in COMMANDS:
        runs, load = run_files(), os.getloadavg()[0]
        t = timed(argv)
        if argv[-1] == "reproduce" and run_files() != runs:
            sys.exit("make reproduce computed runs: not the cached time; run `make timings` again")
        closing = CLOSING.search(t["output"])
        rows[label] = {"wall (s)": f"{t['wall']:.0f}", "CPU (s)": f"{t['cpu']:.0f}",
                       "what": closing.group(1) if closing else "the notebooks, figures and tables",
                       "cores": os.cpu_count(), "load average at the start": f"{load:.1f}",
                       "measured": datetime.now(timezone.utc).strftime("%Y-%m-%d")}
    df = pd.DataFrame(rows).T
    df.index.name = "command"
    return df


def main():
    save_table(measure(), NAME)
    readme.update(with_pictures=False)


if __name__ == "__main__":
    main()
