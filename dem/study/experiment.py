"""Measured efficiencies for the validation figures (Figures 9–11), read from data/experiment/."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from dem.paths import DATA

EXPERIMENT = DATA / "experiment"
COLUMNS = ("value", "cut_size_mm", "efficiency")


def load(factor: str, folder=EXPERIMENT) -> pd.DataFrame | None:
    """``<folder>/<factor>.csv`` (columns value, cut_size_mm, efficiency %/s), or None if absent."""
    path = Path(folder) / f"{factor}.csv"
    if not path.exists():
        return None
    df = pd.read_csv(path, comment="#")
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; expected {list(COLUMNS)}")
    return df
