"""Notebook parameters as papermill passes them: executed from another working directory, a
relative figures_dir is the project's; without one, a rerun at other parameters writes
build/figures/<label>/, says so on the terminal and leaves the shipped figures alone; list
values typed after -p parse; a misspelt name stops the notebook and names the notebook's
parameters. ``make reproduce``'s notebook runs show the cells' warnings on the terminal and no
kernel chatter, and a notebook whose kernel dies at its start (its port taken) starts again on
new ports. Real papermill runs in the project's kernel (the quick 22 Hz, 2.2 mm, 39° run
of seed 0 is shipped, so nothing is simulated). Each parameter names its type for papermill's
help."""
import ast
import shutil
import socket
import subprocess
import sys
import uuid
from pathlib import Path

import nbformat
import papermill

from dem.faces.parameters import BUILD, CHECKS, FIGURES, ROOT
from dem.faces.reproduce import QuietKernelManager, execute

PAPERMILL = [sys.executable, "-m", "papermill", "-k", "banana-dem", "--no-progress-bar"]
NOTEBOOK = str(ROOT / "notebooks" / "sieve_analysis.ipynb")


def _papermill(cwd, *params):
    return subprocess.run([*PAPERMILL, NOTEBOOK, "out.ipynb", *params], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def _outputs(nb_path) -> str:
    nb = nbformat.read(nb_path, as_version=4)
    return "\n".join(o.get("text", "") + "".join(o.get("data", {}).get("text/plain", ""))
                     + "".join(o.get("data", {}).get("text/markdown", ""))
                     + o.get("evalue", "") for c in nb.cells for o in c.get("outputs", []))


def test_relative_figures_dir_lands_in_the_project_and_lists_parse(tmp_path):
    rel = Path("build") / f"test_figures_{uuid.uuid4().hex[:8]}"
    try:
        done = _papermill(tmp_path, "-p", "fidelity", "quick", "-p", "seeds", "[0, 1]",
                          "-p", "figures_dir", str(rel))
        assert done.returncode == 0, done.stderr[-2000:]
        assert sorted(p.name for p in (ROOT / rel).iterdir()) == [
            "fig08_sieve_analysis.csv", "fig08_sieve_analysis.md", "fig08_sieve_analysis.pdf",
            "fig08_sieve_analysis.png"]
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out.ipynb"]   # nothing beside it
        assert f"figures and tables go to `{ROOT / rel}`" in _outputs(tmp_path / "out.ipynb")
    finally:
        shutil.rmtree(ROOT / rel, ignore_errors=True)


def test_a_misspelt_parameter_stops_the_notebook_with_the_allowed_names(tmp_path):
    done = _papermill(tmp_path, "-p", "fidelty", "quick", "-p", "seeds", "0,1")
    assert done.returncode != 0
    message = _outputs(tmp_path / "out.ipynb")
    assert ("unknown notebook parameter 'fidelty' (did you mean 'fidelity'?); this notebook's "
            "parameters: fidelity, seeds, figures_dir, scheduler") in message
    assert "fig08" not in " ".join(p.name for p in tmp_path.iterdir())


def test_a_rerun_at_other_parameters_leaves_the_shipped_figures_and_says_where_it_writes(tmp_path):
    """The usage page's papermill example (figures/usage.md), run from another folder without a
    figures_dir (and with papermill echoing the notebook's output): it says once where it
    writes, and the kernel does not warn of its plain TCP on the loopback."""
    shipped = {p.name: p.read_bytes() for p in FIGURES.glob("fig08_sieve_analysis.*")}
    folder = BUILD / "figures" / "quick_seeds-0-1"
    existed = folder.exists()
    try:
        done = _papermill(tmp_path, "-p", "fidelity", "quick", "-p", "seeds", "0,1", "--log-output")
        assert done.returncode == 0, done.stderr[-2000:]
        said = f"figures and tables go to {folder} (not figures/, which holds make reproduce's"
        assert done.stderr.count(said) == 1   # on the terminal once, the notebook's log included
        assert "figures and tables go to" not in done.stdout
        assert "without encryption" not in done.stderr       # the kernel listens on the loopback
        assert sorted(p.name for p in folder.glob("fig08_sieve_analysis.*")) == sorted(shipped)
        assert {p.name: p.read_bytes() for p in FIGURES.glob("fig08_sieve_analysis.*")} == shipped
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out.ipynb"]
    finally:
        if not existed:
            shutil.rmtree(folder, ignore_errors=True)


def test_make_reproduces_notebook_runs_show_the_cells_warnings_once_and_no_kernel_chatter(tmp_path):
    """A warning two notebooks give (twice in one of them) is said once at the end, with both
    notebooks' names, and without the source line Python prints under it."""
    notebook = tmp_path / "warns.ipynb"
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("import warnings\nfor k in range(2):\n"
                                          "    warnings.warn(f'run 7 did not finish: its η is NaN', stacklevel=1)")]
    nbformat.write(nb, notebook)
    run = ("import sys; from pathlib import Path; from dem.faces.reproduce import execute, warning_block; "
           "said = {n: execute(Path(sys.argv[1]), Path(sys.argv[2]) / n, {}) for n in ('a.ipynb', 'b.ipynb')}; "
           "print(warning_block(said), file=sys.stderr)")
    done = subprocess.run([sys.executable, "-c", run, str(notebook), str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "warnings (1, each once):\n- run 7 did not finish: its η is NaN [a.ipynb, b.ipynb]" in done.stderr
    assert done.stderr.count("run 7 did not finish") == 1 and "warnings.warn" not in done.stderr
    for chatter in ("without encryption", "KeyboardInterrupt"):
        assert chatter not in done.stderr + done.stdout
    plain = subprocess.run([*PAPERMILL, str(notebook), str(tmp_path / "plain.ipynb")], cwd=tmp_path,
                           capture_output=True, text=True, timeout=600)
    assert plain.returncode == 0, plain.stderr[-2000:]
    assert "without encryption" not in plain.stderr      # a plain papermill run: the kernel is on the loopback


class _FirstShellPortTaken(QuietKernelManager):
    """Fault injection: the first kernel it starts finds its shell port taken, by a socket bound
    here after jupyter_client picked the port and released it, as a kernel another process
    starts at the same moment can take it; that kernel dies before it answers."""
    starts, taken = [], []

    def write_connection_file(self, **kwargs):
        super().write_connection_file(**kwargs)
        _FirstShellPortTaken.starts.append(self.shell_port)
        if not _FirstShellPortTaken.taken:
            sock = socket.socket()
            sock.bind((self.ip, self.shell_port))
            sock.listen()
            _FirstShellPortTaken.taken.append(sock)


def test_a_notebook_whose_kernel_dies_at_its_start_on_a_taken_port_runs_on_new_ports(tmp_path):
    notebook, out = tmp_path / "one.ipynb", tmp_path / "out.ipynb"
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("print(6 * 7)")]
    nbformat.write(nb, notebook)
    try:
        execute(notebook, out, {}, manager=_FirstShellPortTaken)
    finally:
        for sock in _FirstShellPortTaken.taken:
            sock.close()
    starts = _FirstShellPortTaken.starts
    assert len(starts) == 2 and starts[1] != starts[0]         # died on the taken port, ran on another
    [cell] = nbformat.read(out, as_version=4).cells
    assert cell.outputs[0]["text"] == "42\n"


#: the type a parameter's comment names, as a check of its default value
TYPE_OF = {"str": lambda v: isinstance(v, str), "float": lambda v: isinstance(v, float),
           "list[int]": lambda v: isinstance(v, list) and all(isinstance(s, int) for s in v),
           "Optional[str]": lambda v: v is None or isinstance(v, str), "dict": lambda v: isinstance(v, dict)}


def test_every_notebook_parameter_names_its_type_for_papermill_help():
    """``papermill --help-notebook`` shows the type of each parameter (its ``# type:``
    comment), one that fits the default value, and each parameter is one ``check`` knows."""
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        params = papermill.inspect_notebook(str(path))
        assert params, path.name
        for name, p in params.items():
            assert p["inferred_type_name"] in TYPE_OF, f"{path.name}: {name} has type {p['inferred_type_name']}"
            default = ast.literal_eval(p["default"])
            assert TYPE_OF[p["inferred_type_name"]](default), f"{path.name}: {name} = {p['default']}"
            assert name in CHECKS and p["help"], f"{path.name}: {name}"


def test_make_reproduce_runs_notebooks_side_by_side_and_reports_them_in_the_plans_order(tmp_path):
    """Two notebooks on two workers: the first sleeps until the second has written its file (so
    it can finish only if they run at once) and both warnings come back in the plan's order."""
    from dem.faces import reproduce
    flag = tmp_path / "second_ran"
    for name, code in (("first", f"import pathlib, time, warnings\nfor _ in range(600):\n"
                                 f"    if pathlib.Path({str(flag)!r}).exists(): break\n    time.sleep(0.1)\n"
                                 f"warnings.warn('first saw the second: ' + str(pathlib.Path({str(flag)!r}).exists()))"),
                       ("second", f"import pathlib, warnings\npathlib.Path({str(flag)!r}).touch()\nwarnings.warn('second')")):
        nb = nbformat.v4.new_notebook()
        nb.cells = [nbformat.v4.new_code_cell(code)]
        nbformat.write(nb, tmp_path / f"{name}.ipynb")
    old = reproduce.NOTEBOOKS
    reproduce.NOTEBOOKS = tmp_path
    try:
        said = reproduce.execute_all([("first", {}, "a.ipynb"), ("second", {}, "b.ipynb")], tmp_path, {}, 2)
    finally:
        reproduce.NOTEBOOKS = old
    assert list(said) == ["a.ipynb", "b.ipynb"]
    assert "first saw the second: True" in said["a.ipynb"][0] and "second" in said["b.ipynb"][0]


def test_the_kernel_drops_the_plain_tcp_warning_on_the_loopback_only():
    import logging
    from types import SimpleNamespace

    from dem.faces.kernel import PLAIN_TCP, LoopbackTcp
    record = lambda msg: logging.LogRecord("IPKernelApp", logging.WARNING, "", 0, msg, (), None)  # noqa: E731
    for ip, kept in (("127.0.0.1", False), ("::1", False), ("localhost", False), ("10.0.0.1", True),
                     ("0.0.0.0", True), ("kernels.example", True)):
        assert LoopbackTcp(SimpleNamespace(ip=ip)).filter(record(PLAIN_TCP + ". All communication")) is kept, ip
    assert LoopbackTcp(SimpleNamespace(ip="127.0.0.1")).filter(record("Heartbeat failed"))
