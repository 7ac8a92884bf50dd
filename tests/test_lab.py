"""Opening and running a notebook in ``make lab`` leaves git's tree clean: Lab's save (by hand
or autosave) goes through ``dem.faces.lab.strip``, which writes a notebook of notebooks/
without its outputs, byte for byte as it is committed; a notebook elsewhere keeps them."""
import re
import subprocess

import nbformat
import pytest
from jupyter_server.services.contents.filemanager import FileContentsManager
from traitlets.config import Config

from dem.faces import lab
from dem.paths import ROOT


def _hook_of_make_lab() -> str:
    """The pre-save hook ``make lab`` gives the server (its command line, from ``make -n``)."""
    line = subprocess.run(["make", "-n", "lab"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return re.search(r"--ContentsManager\.pre_save_hook=(\S+)", line).group(1)


def _executed() -> dict:
    """single_factor.ipynb as Lab sends it to be saved after Run All: outputs, execution counts,
    the kernel's whole language_info."""
    nb = nbformat.read(ROOT / "notebooks" / "single_factor.ipynb", as_version=4)
    for k, cell in enumerate(c for c in nb.cells if c.cell_type == "code"):
        cell.execution_count = k + 1
        cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=f"cell {k}\n")]
    nb.metadata.language_info = {"name": "python", "version": "3.11.7", "mimetype": "text/x-python"}
    return nb


def test_a_notebook_saved_in_notebooks_is_written_as_committed_and_one_elsewhere_as_it_is(tmp_path, monkeypatch):
    monkeypatch.setattr(lab, "NOTEBOOKS", tmp_path / "notebooks")
    config = Config()
    config.ContentsManager.pre_save_hook = _hook_of_make_lab()
    manager = FileContentsManager(root_dir=str(tmp_path), config=config)
    for folder in ("notebooks", "elsewhere"):
        (tmp_path / folder).mkdir()
        manager.save({"type": "notebook", "content": _executed()}, f"{folder}/single_factor.ipynb")
    written = (tmp_path / "notebooks" / "single_factor.ipynb").read_text()
    assert written == (ROOT / "notebooks" / "single_factor.ipynb").read_text()
    kept = nbformat.read(tmp_path / "elsewhere" / "single_factor.ipynb", as_version=4)
    assert [c.outputs[0].text for c in kept.cells if c.cell_type == "code"][:2] == ["cell 0\n", "cell 1\n"]


@pytest.mark.parametrize("path", sorted((ROOT / "notebooks").glob("*.ipynb")), ids=lambda p: p.name)
def test_every_committed_notebook_is_what_lab_writes_once_stripped(path):
    text = path.read_text()
    assert nbformat.writes(lab.committed(nbformat.reads(text, as_version=4))) + "\n" == text
