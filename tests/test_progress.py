"""Progress wherever runs are computed: a campaign says how many runs and about how long before
it starts, then shows a bar; in a notebook (papermill's log included) a line per run beside
the widget bar; a terminal without a window size still gets a bar; a run's bar shows the
time left."""
import os
import pty
import re
import shutil
import subprocess
import sys

import nbformat

from dem.banana import screen_run
from dem.core import progress
from dem.study import campaign

#: tiny runs (a dozen particles, 0.25 s), a few seconds each
TINY = dict(count=12, rate=100.0, time_limit=0.25, dt_fraction=0.15)


def _in_a_pty_without_size(code: str) -> str:
    """What ``code`` writes on a pseudo-terminal that reports 0 × 0 (stdout and stderr)."""
    pid, fd = pty.fork()
    if pid == 0:                                   # the child: the pty is its terminal
        os.environ.pop("COLUMNS", None)
        os.execv(sys.executable, [sys.executable, "-c", code])
    out = b""
    while True:
        try:
            chunk = os.read(fd, 4096)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    os.waitpid(pid, 0)
    return out.decode(errors="replace")


def test_a_terminal_without_a_window_size_still_gets_a_bar():
    out = _in_a_pty_without_size(
        "import os; from dem.core.progress import bar\n"
        "print('size', tuple(os.get_terminal_size(2)))\n"
        "b = bar(3, None, unit='run', desc='campaign')\n"
        "for _ in range(3): b.update(1)\n"
        "b.close()")
    assert "size (0, 0)" in out
    assert re.search(r"campaign: 100%\|█+\| 3/3", out), out


def test_a_runs_bar_shows_the_time_left():
    bar = screen_run._progress(True)
    bar.update(50.0)
    assert re.search(r"\[\d\d:\d\d<\d\d:\d\d", str(bar)), str(bar)
    bar.close()


def test_lines_say_how_far_and_about_how_long_is_left(capsys):
    lines = progress.Lines(4, desc="campaign", unit="run")
    lines.update(1)
    lines.update(3)
    out = capsys.readouterr().out.splitlines()
    assert re.fullmatch(r"campaign: 1/4 runs, \d+ s, about \d+ s left", out[0]) and out[1].startswith("campaign: 4/4 runs")


def test_a_campaign_says_how_many_runs_and_about_how_long_from_the_cached_ones(tmp_path, capsys):
    shipped = campaign.spec(22.0, 2.2, 39.0, "quick", 0)
    (tmp_path / "quick").mkdir()
    shutil.copy(shipped.path(), tmp_path / "quick" / shipped.path().name)
    pending = [campaign.spec(20.0, 2.0, 45.0, "quick", s, **TINY) for s in range(4)]
    bar = campaign._bar(pending, True, tmp_path, 2)       # what ensure shows before its first run
    bar.close()
    err = capsys.readouterr().err
    cpu = float(campaign.load([shipped])[0].attrs["cpu_seconds"])
    assert f"campaign: computing 4 runs on 2 workers, about {progress.clock(2 * cpu)} (the median cached run " \
           f"at this fidelity took {progress.clock(cpu)} of CPU)" in err
    assert "0/4" in err


def test_a_notebook_cell_that_computes_runs_shows_them_in_papermills_log(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(
        "from dem.study import campaign\n"
        f"runs = [campaign.spec(20, 2, 45, 'quick', s, **{TINY!r}) for s in (0, 1)]\n"
        f"campaign.ensure(runs, root={str(tmp_path / 'runs')!r}, workers=1).summary()")]
    nbformat.write(nb, tmp_path / "computes.ipynb")
    done = subprocess.run([sys.executable, "-m", "papermill", "-k", "banana-dem", "--log-output",
                           "--no-progress-bar", "computes.ipynb", "out.ipynb"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "campaign: computing 2 runs on 1 worker, how long is known once the first has finished" in done.stderr
    assert re.search(r"campaign: 1/2 runs, \d+ s, about \d+ s left", done.stderr), done.stderr[-2000:]
    outputs = nbformat.read(tmp_path / "out.ipynb", as_version=4).cells[0].outputs
    assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in outputs)  # Lab's bar
