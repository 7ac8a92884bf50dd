"""The notebooks' parameters, checked before any work: ``check(fidelity=..., seeds=..., ...)``.

Values come as a notebook's parameters cell sets them, as papermill's ``-p`` passes them
(``-p seeds "[0, 1]"`` and ``-p seeds 0,1`` arrive as text) or as ``-y`` YAML gives them.
Relative folders are taken from the project's root, wherever the notebook runs. Without a
folder (``figures_dir = None``) a notebook writes figures/ only at ``make reproduce``'s
defaults (``DEFAULTS``), else build/figures/<label>/ (``folder``), so a rerun with other
parameters never overwrites the shipped figures."""
from __future__ import annotations

import ast
import difflib
import math
import numbers
import os
import re
import sys
import tempfile
from dataclasses import fields
from pathlib import Path

from dem.banana.presets import FIDELITY, ScreenSetup
from dem.banana.sieving import CUT_SIZES, READINGS
from dem.errors import check_range
from dem.paths import BUILD, FIGURES, ROOT
from dem.study import seedset
from dem.study.campaign import DEFAULT_SEEDS, SWEEPS
from dem.study.findings import ORTHOGONAL_CUT_SIZE

_TCP = re.compile(r"tcp://[^\s:/]+:(\d+)")
#: the first line of the cell in which papermill injects the parameters it is given
INJECTED = "# Parameters"


def fidelity(value) -> str:
    """One of the presets (quick | standard | paper)."""
    if not isinstance(value, str) or value not in FIDELITY:
        raise ValueError(f"fidelity = {value!r} is not a preset; allowed: {', '.join(FIDELITY)}"
                         + _did_you_mean(value, FIDELITY))
    return value


def seeds(value) -> list:
    """A non-empty list of distinct whole numbers >= 0 (``dem.study.seedset``); text as typed
    after ``-p seeds`` ("[0, 1]", "0,1", "0 1") and a single whole number are read as that list."""
    if isinstance(value, str):
        value = seedset.parse(value)
    elif isinstance(value, numbers.Integral) and not isinstance(value, bool):
        value = [value]
    return list(seedset.distinct(value))


def screen(value) -> dict:
    """Your own screen: ScreenSetup overrides by field name, in SI units (``{}``: the paper's
    screen), as a dict or as its text ("{'aperture': 0.8e-3, 'width': 3e-3}"); a list value
    becomes a tuple. The values are checked where the first scene is built; here only that
    ``cut_sizes``, if given, holds the paper's, at which the notebooks draw η."""
    allowed = f"allowed: a dict of ScreenSetup fields ({', '.join(f.name for f in fields(ScreenSetup))})"
    if isinstance(value, str):
        try:
            value = ast.literal_eval(value.strip() or "{}")
        except (ValueError, SyntaxError):
            pass
    if value is None:
        value = {}
    if not isinstance(value, dict):
        raise ValueError(f"screen = {value!r} is not a dict of screen knobs; {allowed}")
    names = [f.name for f in fields(ScreenSetup)]
    for name in value:
        if name not in names:
            raise ValueError(f"screen: {name!r} is not a knob of the screen{_did_you_mean(name, names)}; {allowed}")
    value = {k: tuple(v) if isinstance(v, list) else v for k, v in sorted(value.items())}
    cuts = value.get("cut_sizes", CUT_SIZES)
    if not (isinstance(cuts, tuple) and set(CUT_SIZES) <= set(cuts)):
        paper = ", ".join(f"{c!r}" for c in CUT_SIZES)
        raise ValueError(f"screen: cut_sizes = {cuts!r} lacks the paper's cut sizes, at which the notebooks draw "
                         f"η; allowed: a tuple (m) that holds {paper}, e.g. ({paper}, 0.0008)")
    return value


#: the parameters that change what a notebook writes, at ``make reproduce``'s defaults: the
#: figures of a run with these (or without them) are the shipped ones, in figures/
DEFAULTS = {"fidelity": "standard", "seeds": DEFAULT_SEEDS, "reading": READINGS[0],
            "cut_size_mm": round(ORTHOGONAL_CUT_SIZE * 1e3, 6), "screen": {}}


def label(**params) -> str:
    """The name of a run of notebooks from the parameters (checked values) that differ from
    ``DEFAULTS``, e.g. "quick_seeds-0-1", "t-process", "cut-0.6mm",
    "screen-aperture=0.0008-width=0.003"; "" where none differs."""
    words = {"fidelity": str, "seeds": lambda v: "seeds-" + "-".join(map(str, v)),
             "reading": lambda v: f"t-{v}", "cut_size_mm": lambda v: f"cut-{v:g}mm",
             "screen": lambda v: "screen-" + "-".join(f"{k}={_knob(x)}" for k, x in v.items())}
    return "_".join(words[k](params[k]) for k in DEFAULTS if k in params and params[k] != DEFAULTS[k])


def _knob(value) -> str:
    """A screen knob's value in a folder's name: numbers as %g, a tuple's joined by commas."""
    if isinstance(value, tuple):
        return ",".join(_knob(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def folder(**params) -> Path:
    """Where the notebooks write when no folder is given, for the parameters ``params``
    (checked values; one not given is at its default): figures/ at ``DEFAULTS``, else
    build/figures/<``label``>/."""
    name = label(**params)
    return BUILD / "figures" / name if name else FIGURES


def figures_dir(value) -> Path | None:
    """A folder that exists and is writable, or that can be made in a writable folder;
    a relative path is taken from the project's root (returned absolute). None: the
    notebook's ``folder``, chosen by ``check``."""
    if value is None:
        return None
    if not isinstance(value, (str, os.PathLike)) or str(value) == "":
        raise ValueError(f"figures_dir = {value!r}: expected a folder path")
    path = Path(value)
    path = path if path.is_absolute() else ROOT / path
    if path.exists() and not path.is_dir():
        raise ValueError(f"figures_dir = {value!r} is a file, not a folder; allowed: a writable folder")
    parent = next(p for p in [path, *path.absolute().parents] if p.exists())
    try:
        tempfile.NamedTemporaryFile(dir=parent).close()
    except OSError as err:
        raise ValueError(f"figures_dir = {value!r} is not writable ({parent}: {err.strerror}); "
                         "allowed: a writable folder") from None
    return path


def scheduler(value):
    """None (local processes), "local" (a dask LocalCluster) or "tcp://host:port"."""
    allowed = 'allowed: None, "local" or "tcp://host:port" (port 1–65535)'
    if value is None or value == "local":
        return value
    match = _TCP.fullmatch(value) if isinstance(value, str) else None
    if match is None or not 1 <= int(match.group(1)) <= 65535:
        raise ValueError(f"scheduler = {value!r} is not a scheduler address; {allowed}")
    return value


def factor(value) -> str:
    """A swept factor: frequency | amplitude | angle."""
    if not isinstance(value, str) or value not in SWEEPS:
        raise ValueError(f"factor = {value!r} is not one of {', '.join(SWEEPS)}" + _did_you_mean(value, SWEEPS))
    return value


def cut_size_mm(value) -> float:
    """One of the paper's cut sizes (mm): 0.6 or 0.7."""
    allowed = [round(c * 1e3, 6) for c in CUT_SIZES]
    v = check_range("cut_size_mm", value, 0.0, math.inf, "mm")
    if round(v, 6) not in allowed:
        raise ValueError(f"cut_size_mm = {value!r} is not a cut size of the paper; allowed: "
                         f"{' or '.join(f'{c:g}' for c in allowed)} mm")
    return v


def reading(value) -> str:
    """A reading of Eq. 10's t (dem.screening.READINGS: residence | process)."""
    if not isinstance(value, str) or value not in READINGS:
        raise ValueError(f"reading = {value!r} is not a reading of Eq. 10's t; allowed: {', '.join(READINGS)}"
                         + _did_you_mean(value, READINGS))
    return value


CHECKS = {f.__name__: f for f in (fidelity, seeds, figures_dir, scheduler, factor, cut_size_mm, reading, screen)}


def check(**params) -> dict:
    """Check each notebook parameter given (name=value); return them normalised (seeds as ints,
    figures_dir as an absolute Path, cut_size_mm as a float) or raise ValueError naming the
    parameter, its value and what is allowed.

    In a notebook executed by papermill, a parameter it injected (``-p name value``) that is
    not among ``params`` (a misspelt or foreign name) is an error naming the notebook's
    parameters. A ``figures_dir`` of None becomes ``folder(**params)``. The folder is printed,
    so a rerun says where it writes: in the notebook, and, where the folder was chosen here,
    also on the terminal that runs papermill (the kernel's own stderr)."""
    wrong = sorted(set(params) - set(CHECKS))
    if wrong:
        raise ValueError(_unknown(wrong[0], CHECKS, "allowed"))
    injected = _injected()
    foreign = sorted(set(injected or ()) - set(params))
    if foreign:
        raise ValueError(_unknown(foreign[0], params, "this notebook's parameters"))
    out = {name: CHECKS[name](value) for name, value in params.items()}
    chosen = "figures_dir" in out and out["figures_dir"] is None
    if chosen:
        out["figures_dir"] = folder(**out)
    if "figures_dir" in out and injected is not None:
        _say_where(out["figures_dir"], chosen)
    return out


def _say_where(folder: Path, chosen: bool):
    """Say once where a notebook writes: in the notebook as Markdown alone (which papermill's
    ``--log-output`` does not echo) and, where the folder was chosen here, on the terminal
    that runs the kernel."""
    from IPython.display import display
    why = "" if not chosen or folder == FIGURES else \
        " (not figures/, which holds make reproduce's: these parameters differ from its defaults; " \
        "figures_dir = a folder writes there instead)"
    display({"text/markdown": f"figures and tables go to `{folder}`{why}"}, raw=True)
    if chosen:
        _on_terminal(f"figures and tables go to {folder}{why}")


def _on_terminal(line: str):
    """Write ``line`` to the kernel's own stderr, not into the notebook: where ipykernel
    captures file descriptor 2, its stderr's fileno() is the terminal's copy; else fd 2 is it."""
    try:
        fd = sys.stderr.fileno()
    except (OSError, ValueError, AttributeError):
        fd = sys.__stderr__.fileno() if sys.__stderr__ is not None else None
    if fd is not None:
        os.write(fd, f"{line}\n".encode())


def _unknown(name, allowed, what) -> str:
    close = difflib.get_close_matches(name, list(allowed), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown notebook parameter {name!r}{hint}; {what}: {', '.join(allowed)}"


def _did_you_mean(value, allowed) -> str:
    """ " (did you mean 'frequency'?)" for a misspelt text ``value`` close to one of ``allowed``; "" else."""
    close = difflib.get_close_matches(value, list(allowed), n=1) if isinstance(value, str) else []
    return f" (did you mean {close[0]!r}?)" if close else ""


def _injected():
    """Names papermill injected into the running IPython kernel (None outside IPython)."""
    try:
        from IPython import get_ipython
    except ImportError:
        return None
    shell = get_ipython()
    if shell is None:
        return None
    names = []
    for source in shell.user_ns.get("In", []):
        if source.lstrip().startswith(INJECTED):
            names += [t.id for node in ast.parse(source).body if isinstance(node, ast.Assign)
                      for t in node.targets if isinstance(t, ast.Name)]
    return names
