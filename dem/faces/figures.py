"""Writing figures and tables atomically into figures/ (nothing half-written is ever seen;
what a killed write left behind is removed by the next write of the same file). Every float
of a table is written to ``dem.faces.digits.SIGNIFICANT`` significant digits; a figure file
carries no date or software version, so the same figure gives the same bytes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from dem.core.io import atomic_write
from dem.faces.digits import rounded, text
from dem.paths import FIGURES



def save_figure(fig, name: str, folder=FIGURES) -> list:
    """Write ``fig`` as <folder>/<name>.png and .pdf (without creation dates, so the same
    figure gives the same bytes); returns the paths."""
    out = []
    stamps = {"png": {"Software": None}, "pdf": {"CreationDate": None, "Producer": None}}
    for ext in ("png", "pdf"):
        path = Path(folder) / f"{name}.{ext}"
        atomic_write(path, lambda tmp, ext=ext: fig.savefig(tmp, format=ext, dpi=150, bbox_inches="tight",
                                                       metadata=stamps[ext]))
        out.append(path)
    return out


def save_csv(df, name: str, folder=FIGURES, index: bool = True) -> Path:
    """Write a pandas DataFrame as <folder>/<name>.csv (a figure's data beside it), its floats
    ``rounded``; returns the path."""
    csv = Path(folder) / f"{name}.csv"
    atomic_write(csv, lambda tmp: rounded(df).to_csv(tmp, index=index))
    return csv


def save_table(df, name: str, folder=FIGURES, caption: str | None = None) -> list:
    """Write a pandas DataFrame as <folder>/<name>.csv and .md (``caption``, if given, as a
    paragraph above the table: what it shows, e.g. its cut size); returns the paths."""
    md = Path(folder) / f"{name}.md"
    csv = save_csv(df, name, folder)
    atomic_write(md, lambda tmp: Path(tmp).write_text(markdown(df, caption) + "\n"))
    return [csv, md]


def save_text(text: str, name: str, folder=FIGURES) -> Path:
    """Write ``text`` to <folder>/<name>; returns the path."""
    path = Path(folder) / name
    atomic_write(path, lambda tmp: Path(tmp).write_text(text + "\n"))
    return path


def _missing(v) -> bool:
    """Whether the cell ``v`` is missing: None, NaN (float or numpy), pd.NA or NaT."""
    if v is None:
        return True
    import pandas as pd
    try:
        return bool(np.ndim(v) == 0 and pd.isna(v))
    except (TypeError, ValueError):
        return False


def cell(v) -> str:
    """One cell of a ``markdown`` table: blank where missing (None, NaN, pd.NA, NaT), floats
    (Python or numpy) rounded (``dem.faces.digits.text``), anything else as str."""
    if _missing(v):
        return ""
    if isinstance(v, (float, np.floating)):
        return text(v)
    return str(v)


def markdown(df, caption: str | None = None) -> str:
    """A pipe table of ``df`` (index included) without extra dependencies; missing cells
    (None, NaN, pd.NA) are blank, the index cells like the others. ``caption``, if given, is a
    paragraph above the table."""
    cols = [df.index.name or ""] + [str(c) for c in df.columns]
    rows = [[cell(i)] + [cell(v) for v in row]
            for i, row in zip(df.index, df.itertuples(index=False))]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    table = "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    return f"{caption}\n\n{table}" if caption else table
