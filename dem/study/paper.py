"""The paper's published values (data/paper/) and comparison at their printed precision."""
from __future__ import annotations

import json
import re

import pandas as pd

from dem import paths

DATA = paths.DATA / "paper"
_NUMBER = re.compile(r"[+-]?\d+(\.\d*)?")


def tables() -> tuple[str, ...]:
    """Names of the published tables, e.g. "table4_design"."""
    return tuple(sorted(p.stem for p in DATA.glob("*.csv")))


def load(name: str, printed: bool = False) -> pd.DataFrame:
    """Published table ``name`` (file stem in data/paper/). With ``printed`` every cell is the
    string as printed ("58.390" keeps its trailing zero; blank cells are "")."""
    if name not in tables():
        raise ValueError(f"name = {name!r} is not a published table; "
                         f"allowed: {', '.join(tables())}")
    if printed:
        return pd.read_csv(DATA / f"{name}.csv", dtype=str, keep_default_na=False)
    return pd.read_csv(DATA / f"{name}.csv")


def optima() -> dict:
    """The stated optima: order of importance, orthogonal code, single-factor and orthogonal
    settings (frequency_hz Hz, amplitude_mm mm, angle_deg °)."""
    return json.loads((DATA / "optima.json").read_text())


def printed_decimals(text: str) -> int:
    """Number of digits after the decimal point of a printed number ("7.420" -> 3, "6" -> 0)."""
    if not _NUMBER.fullmatch(text.strip()):
        raise ValueError(f"text = {text!r} is not a printed decimal number (digits, optional "
                         "sign and decimal point)")
    _, _, fraction = text.strip().partition(".")
    return len(fraction)


def matches_printed(value: float, text: str) -> bool:
    """Whether ``value`` rounds to the printed ``text``: |value - printed| <= half a unit in the
    last printed place (so either rounding of an exact tie is accepted)."""
    half_unit = 0.5 * 10.0 ** -printed_decimals(text)
    return abs(value - float(text)) <= half_unit + 1e-9 * max(1.0, abs(value))
