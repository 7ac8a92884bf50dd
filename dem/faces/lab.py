"""``make lab``'s save hook: a notebook of notebooks/ saved in Lab is written as git tracks it.

The notebooks are papermill's inputs, committed without outputs (``make reproduce`` writes the
executed copies to build/ and the figures to figures/). Lab saves a notebook with its outputs,
execution counts and the kernel's whole ``language_info``, by hand or by its autosave, so a
notebook opened and run there would show as changed in ``git status``. ``strip`` (the server's
``ContentsManager.pre_save_hook``, set by ``make lab``) drops them from a notebook saved in
notebooks/ before it is written: the file keeps its code, its parameters and its cells' ids;
the open notebook keeps its outputs on screen. A notebook saved anywhere else is untouched.
"""
from __future__ import annotations

from pathlib import Path

from dem.paths import ROOT

NOTEBOOKS = ROOT / "notebooks"


def committed(nb: dict) -> dict:
    """Notebook ``nb`` (its JSON as a dict, changed in place) as it is committed: no outputs, no
    execution counts, no saved widget state, ``language_info`` reduced to its name."""
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code":
            cell["outputs"], cell["execution_count"] = [], None
    meta = nb.setdefault("metadata", {})
    meta.pop("widgets", None)
    meta["language_info"] = {"name": meta.get("language_info", {}).get("name", "python")}
    return nb


def strip(model: dict, path: str, contents_manager, **_):
    """Jupyter's pre-save hook: ``committed`` for a notebook saved in ``NOTEBOOKS``; ``path``
    is the API path, below the server's root."""
    if model.get("type") != "notebook" or not model.get("content"):
        return
    if Path(contents_manager.root_dir, path).resolve().parent == NOTEBOOKS.resolve():
        committed(model["content"])
