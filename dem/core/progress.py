"""Progress bars wherever runs are computed.

On a terminal: tqdm's text bar on stderr, 80 columns by 24 rows where the terminal reports no
size (a pseudo-terminal without a window size reports 0 × 0, and tqdm would draw nothing). In a
Jupyter kernel: tqdm's widget bar (JupyterLab draws it) and, where asked, a plain line per
step on stdout, which papermill's log shows (it does not see widgets). Elsewhere nothing,
unless asked.
"""
from __future__ import annotations

import os
import sys
import time

#: (columns, rows) of a terminal that reports no size
FALLBACK = (80, 24)


def in_kernel() -> bool:
    """Whether this runs in a Jupyter kernel (a notebook in Lab, or executed by papermill)."""
    shell = sys.modules.get("IPython") and sys.modules["IPython"].get_ipython()
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


def shown(show: bool | None) -> bool:
    """``show``, or where None: on a terminal (stderr) or in a kernel."""
    return show if show is not None else (sys.stderr.isatty() or in_kernel())


def screen(stream=None) -> tuple:
    """(columns, rows) for tqdm's bar on ``stream`` (stderr): ``FALLBACK``'s where a terminal
    reports 0, else (None, None): tqdm's own choice (a terminal's size; no trimming elsewhere)."""
    try:
        size = os.get_terminal_size((stream or sys.stderr).fileno())
    except (OSError, ValueError, AttributeError):      # not a terminal
        return None, None
    return (None, None) if size.columns and size.lines else FALLBACK


def clock(seconds: float) -> str:
    """A duration for a reader: "40 s", "3 min", "1.5 h"."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def say(line: str):
    """One line where the bar goes: stdout in a kernel (the notebook, papermill's log), else stderr."""
    print(line, file=sys.stdout if in_kernel() else sys.stderr, flush=True)


def bar(total: float, show: bool | None = None, lines: bool = False, **options):
    """A tqdm bar toward ``total`` (``options``: tqdm's), or None where not ``shown``. In a
    kernel it is the widget bar, with ``lines``: also a line per update (``Lines``)."""
    if not shown(show):
        return None
    if in_kernel():
        try:
            from tqdm.notebook import tqdm as widget
            drawn = widget(total=total, **options)
        except ImportError:                      # no ipywidgets: the lines alone
            drawn = None
        return Lines(total, drawn, **options) if lines or drawn is None else drawn
    from tqdm import tqdm
    ncols, nrows = screen()
    return tqdm(total=total, ncols=ncols, nrows=nrows, **options)


class Lines:
    """A bar's updates as plain lines on stdout ("campaign: 2/6 runs, 40 s, about 1 min left"),
    beside the widget ``drawn`` (or None); the ``update``/``close`` of a tqdm bar."""

    def __init__(self, total, drawn=None, desc: str = "", unit: str = "it", **_):
        self.total, self.drawn, self.desc, self.unit = total, drawn, desc, unit
        self.n, self.start = 0, time.perf_counter()

    def update(self, n: int = 1):
        self.n += n
        if self.drawn is not None:
            self.drawn.update(n)
        elapsed = time.perf_counter() - self.start
        left = f", about {clock(elapsed / self.n * (self.total - self.n))} left" if self.n < self.total else ""
        print(f"{self.desc}: {self.n}/{self.total} {self.unit}s, {clock(elapsed)}{left}", flush=True)

    def close(self):
        if self.drawn is not None:
            self.drawn.close()
