"""The README's cost estimate of a campaign: a run's work scales with its spheres and with one
over its time step; its measured times of the two commands (``make timings``); its generated
blocks are filled whether empty or not; its pages are linked from it, and every link resolves."""
import re
import sys

import pytest

from dem.faces.figures import FIGURES
from dem.faces.readme import PAGES, README, fill_block, run_work
from dem.faces.timings import CLOSING, timed
from dem.study import campaign


def test_a_run_with_a_tenth_of_the_time_step_or_twice_the_particles_is_that_much_more_work():
    base = campaign.spec(22, 2.2, 39, fidelity="quick", count=150)
    finer = campaign.spec(22, 2.2, 39, fidelity="quick", count=150, dt_fraction=0.1)
    more = campaign.spec(22, 2.2, 39, fidelity="quick", count=300)
    ratio_dt = base.scene().dt / finer.scene().dt
    assert run_work(finer) / run_work(base) == pytest.approx(ratio_dt, rel=1e-12)
    assert run_work(more) / run_work(base) == pytest.approx(2.0, rel=0.1)   # the same size mix


def test_make_timings_counts_the_cpu_of_the_whole_process_tree_and_reads_pytests_closing_line():
    """``make timings`` times a command from outside: a grandchild's CPU counts; a command that
    fails records nothing."""
    burn = "import time; t = time.process_time(); exec('while time.process_time() - t < 0.6: pass')"
    child = f"import subprocess, sys; subprocess.run([sys.executable, '-c', {burn!r}], check=True)"
    t = timed([sys.executable, "-c", child])
    assert t["cpu"] >= 0.6 and t["wall"] >= 0.6
    assert CLOSING.search("\n276 passed, 1 xfailed in 1417.25s (0:23:37)\n").group(1) == "276 passed, 1 xfailed"
    with pytest.raises(SystemExit, match="exited 3: nothing recorded"):
        timed([sys.executable, "-c", "import sys; sys.exit(3)"])


@pytest.mark.parametrize("inside", ["", "old line\nand another\n"])
def test_a_generated_block_is_filled_whether_empty_or_not(inside):
    text = f"before\n<!-- BEGIN x -->\n{inside}<!-- END x -->\nafter\n"
    assert fill_block(text, "x", lambda: "new") == "before\n<!-- BEGIN x -->\nnew\n<!-- END x -->\nafter\n"
    assert fill_block(text, "y", lambda: "new") == text


def _anchor(heading: str) -> str:
    """A heading's anchor as GitHub writes it: lower case, punctuation dropped, spaces as hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_every_page_is_linked_from_the_readme_and_every_relative_link_resolves():
    """Each page of ``PAGES`` opens with its line back to the README and is linked from the
    README's "More, a page each"; a relative link of the README or of a page names a file that
    is there, and a heading of it where it names one."""
    readme = README.read_text()
    more = readme.split("## More, a page each\n", 1)[1].split("\n## ", 1)[0]
    for name in PAGES:
        page = (FIGURES / name).read_text()
        assert page.split("\n")[2].startswith("*A page of the banana-screen DEM compendium ([README](../README.md))")
        assert f"](figures/{name})" in more
    for path in (README, *(FIGURES / name for name in PAGES)):
        for target, anchor in re.findall(r"\]\(([^)#\s]*)(?:#([^)\s]*))?\)", path.read_text()):
            if "://" in target:
                continue
            linked = (path.parent / target).resolve() if target else path
            assert linked.exists(), f"{path.name} links to {target}, which is not there"
            if anchor:
                headings = re.findall(r"^#+ (.+)$", linked.read_text(), flags=re.M)
                assert anchor in {_anchor(h) for h in headings}, f"{path.name} links to {target}#{anchor}"
