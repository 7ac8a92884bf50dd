"""A campaign's seeds: a set of distinct whole numbers >= 0, kept in the order given. A seed
repeated would count one feed twice (its sd shrinks toward 0), so it is refused by name; as
typed on a command line or after papermill's ``-p``, "0,1,2", "0 1 2" and "[0, 1, 2]" are
read, and an empty item ("0,1,,2") is an error, never skipped."""
from __future__ import annotations

import ast
import math
import numbers
import re

ALLOWED = 'allowed: a non-empty list of distinct whole numbers >= 0, e.g. [0, 1, 2], "[0, 1]" or "0,1"'


def distinct(seeds, name: str = "seeds") -> tuple:
    """``seeds`` (a non-empty sequence of whole numbers >= 0, each once) as a tuple of ints;
    ValueError naming ``name``, the value and the seed at fault."""
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__len__") or len(seeds) == 0:
        raise ValueError(f"{name} = {seeds!r} is not a list of seeds; {ALLOWED}")
    seen = set()
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, numbers.Real) or not math.isfinite(s) \
                or s != int(s) or s < 0:
            raise ValueError(f"{name} = {seeds!r}: {s!r} is not a whole number >= 0; {ALLOWED}")
        if int(s) in seen:
            raise ValueError(f"{name} = {seeds!r}: seed {int(s)} is repeated (each seed is one "
                             f"feed, counted once); {ALLOWED}")
        seen.add(int(s))
    return tuple(int(s) for s in seeds)


def parse(text: str, name: str = "seeds") -> list:
    """The numbers written in ``text`` ("[0, 1]", "0,1", "0, 1" or "0 1"), unchecked; an item
    that is empty or not a number is a ValueError naming ``name``."""
    body = text.strip()
    if body.startswith("[") and body.endswith("]"):
        body = body[1:-1].strip()
    items = re.split(r"\s*,\s*|\s+", body) if body else []
    out = []
    for k, item in enumerate(items, 1):
        if not item:
            raise ValueError(f"{name} = {text!r}: item {k} is empty; {ALLOWED}")
        try:
            value = ast.literal_eval(item)
        except (ValueError, SyntaxError):
            value = item
        if not isinstance(value, numbers.Real) or re.fullmatch(r"[-+\d.eE]+", item) is None:
            raise ValueError(f"{name} = {text!r}: {item!r} is not a whole number >= 0; {ALLOWED}")
        out.append(value)
    if not out:
        raise ValueError(f"{name} = {text!r} is not a list of seeds; {ALLOWED}")
    return out


def option(words, name: str) -> list:
    """The seeds of a command-line option (``nargs="+"``): its words read as one text
    (``--seeds 0 1 2`` or ``--seeds 0,1,2``), checked ``distinct``, as a list."""
    return list(distinct(parse(" ".join(words), name), name))
