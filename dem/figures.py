"""Writing figures and tables atomically into figures/ (nothing half-written is ever seen;
what a killed write left behind is removed by the next write of the same file)."""
from __future__ import annotations

from pathlib import Path

from .io import atomic_write

FIGURES = Path(__file__).resolve().parent.parent / "figures"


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
    """Write a pandas DataFrame as <folder>/<name>.csv (a figure's data beside it); returns the path."""
    csv = Path(folder) / f"{name}.csv"
    atomic_write(csv, lambda tmp: df.to_csv(tmp, index=index))
    return csv


def save_table(df, name: str, folder=FIGURES, floatfmt: str = ".3f") -> list:
    """Write a pandas DataFrame as <folder>/<name>.csv and .md; returns the paths."""
    md = Path(folder) / f"{name}.md"
    csv = save_csv(df, name, folder)
    atomic_write(md, lambda tmp: Path(tmp).write_text(markdown(df, floatfmt) + "\n"))
    return [csv, md]


def save_text(text: str, name: str, folder=FIGURES) -> Path:
    """Write ``text`` to <folder>/<name>; returns the path."""
    path = Path(folder) / name
    atomic_write(path, lambda tmp: Path(tmp).write_text(text + "\n"))
    return path


def markdown(df, floatfmt: str = ".3f") -> str:
    """A pipe table of ``df`` (index included) without extra dependencies."""
    cols = [df.index.name or ""] + [str(c) for c in df.columns]
    fmt = lambda v: format(v, floatfmt) if isinstance(v, float) else str(v)  # noqa: E731
    rows = [[str(i)] + [fmt(v) for v in row] for i, row in zip(df.index, df.itertuples(index=False))]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
