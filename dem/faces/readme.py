"""Fill the generated blocks of README.md (numbers printed by the code, never typed).

A block is the text between ``<!-- BEGIN name -->`` and ``<!-- END name -->``; ``make
reproduce`` and ``make bench`` call this after they have written figures/.
"""
from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

import pandas as pd

from dem.banana.presets import FEED_DROP, FIDELITY, KNOBS, PAPER_WIDTH, describe
from dem.core.io import atomic_write
from dem.faces import plot
from dem.faces.figures import FIGURES, markdown, save_figure
from dem.paths import ROOT
from dem.study import accuracy, campaign, crosscode, reproduction, robustness

README = ROOT / "README.md"


def presets_block() -> str:
    rows = {}
    for name in FIDELITY:
        d = describe(name)
        s = FIDELITY[name]
        rows[name] = {
            "width (mm)": f"{d['width'] * 1e3:g}" + (" periodic" if d["periodic"] else " walls"),
            "particles": s.feed_count, "feed (1/s)": f"{s.feed_rate:.0f}",
            "G scale": f"{d['shear_modulus_scale']:g}", "dt / T_R": f"{d['dt_fraction']:g}",
            "shapes": "spheres" if d["spheres_only"] else "6 clumps",
            "rolling friction": "on" if d["rolling"] else "off", "time limit (s)": f"{d['time_limit']:g}"}
    df = pd.DataFrame(rows).T
    df.index.name = "preset"
    return markdown(df) + f"\n\n(The paper's screen is {PAPER_WIDTH * 1e3:g} mm wide.)"


def screen_knobs_block() -> str:
    """The knobs of a screen of your own (``KNOBS``): unit, what each sets, its value in each
    preset; and the feed's drop (``FEED_DROP``)."""
    def shown(s, field):
        value = {"count": s.feed_count, "rate": round(s.feed_rate)}.get(field, getattr(s, field))
        if isinstance(value, bool):
            return "yes" if value else "no"
        return ", ".join(f"{v:g}" for v in value) if isinstance(value, tuple) else f"{value:g}"
    rows = {f"`{field}`": {"unit": unit, "what": what, **{name: shown(s, field) for name, s in FIDELITY.items()}}
            for field, (unit, what) in KNOBS.items()}
    lo, hi = (x * 1e3 for x in FEED_DROP)
    return (markdown(pd.DataFrame(rows).T.rename_axis("knob")) + f"\n\nThe feed is released {lo:g}–{hi:g} mm "
            "above the deck built under it, and the time step's impact speed is that fall's.")


def accuracy_block() -> str:
    """The preset table of the accuracy study with its reference and seed noise."""
    missing = [r for r in accuracy.runs("standard") if not r.path().exists()]
    if missing:
        return (f"(the standard accuracy study is not computed yet: {len(missing)} of its "
                f"{len(accuracy.runs('standard'))} runs are missing; `make reproduce` computes them)")
    s = accuracy.study("standard")
    noise = accuracy.seed_noise("standard")
    within = accuracy.within_noise(accuracy.table("standard"), noise)
    return "\n\n".join([
        file_block("tableA1_presets.md"),
        f"Reference: the standard preset with {accuracy.label(s.reference)}, at "
        "{:g} Hz, {:g} mm, {:g}°, seed 0. Seed noise of the standard preset there "
        "({} seeds):".format(*accuracy.CONDITION, len(s.seeds)),
        markdown(noise),
        f"Seed noise alone makes two runs differ by up to {accuracy.noise_band(noise):.1f} % (2 sd). "
        f"Within that of the reference: {', '.join(within[within].index)}; beyond it: "
        f"{', '.join(within[~within].index)}."])


@lru_cache(maxsize=None)
def run_work(run) -> float:
    """The scale of a run's cost: its spheres over its time step (sphere-steps per simulated
    second; the runs of a campaign simulate about the same time)."""
    from dem.model.shapes import unit_shape
    scene = run.scene()
    spheres = sum(len(unit_shape(name).offsets) for name in scene.all_particles("shape"))
    return spheres / scene.dt


def timings_block() -> str:
    """What computing each campaign from scratch costs: ``make reproduce``'s runs at the
    default seeds (quick: CI's seeds 0 and 1), how many are shipped, the CPU seconds the
    shipped ones recorded (compile excluded), and the whole campaign on 2 cores: the shipped
    runs' CPU plus each missing run's ``run_work`` at the shipped runs' median CPU per work."""
    import netCDF4
    import numpy as np
    rows = {}
    for fidelity, seeds in (("quick", [0, 1]), ("standard", campaign.DEFAULT_SEEDS)):
        runs = reproduction.runs(fidelity, seeds)
        cpu, per_work, missing = [], [], 0.0
        for run in runs:
            if run.path().exists():
                with netCDF4.Dataset(run.path()) as nc:      # the attrs alone, not the data
                    cpu.append(float(nc.getncattr("cpu_seconds")))
                per_work.append(cpu[-1] / run_work(run))
            else:
                missing += run_work(run)
        if cpu:
            total = sum(cpu) + np.median(per_work) * missing
            rows[fidelity] = {"runs": len(runs), "shipped": len(cpu),
                              "CPU hours of the shipped": f"{sum(cpu) / 3600:.1f}",
                              "median run (CPU s)": f"{np.median(cpu):.0f}",
                              "all runs on 2 cores (h, estimated)": f"{total / 2 / 3600:.1f}"}
    df = pd.DataFrame(rows).T
    df.index.name = "campaign"
    return markdown(df)


def headline_block() -> str:
    """figures/headline.md, once ``make reproduce`` has run on the whole standard campaign at
    its seeds (else how much of the campaign and of its accuracy and robustness studies is
    computed)."""
    parts = {"the replicated standard campaign": campaign.paper_campaign("standard", campaign.DEFAULT_SEEDS),
             "its accuracy study": accuracy.runs("standard"),
             "its robustness study": robustness.runs("standard", campaign.DEFAULT_SEEDS)}
    done = {name: sum(r.path().exists() for r in runs) for name, runs in parts.items()}
    if any(done[n] < len(r) for n, r in parts.items()) or not (FIGURES / "headline.md").exists():
        counts = ", ".join(f"{n} {done[n]} of {len(r)}" for n, r in parts.items())
        return (f"({counts} runs computed under this model version; the table appears when "
                "`make reproduce` has completed them all, and until then the figures below are "
                "those of the last complete campaign)")
    return file_block("headline.md")


def file_block(name: str) -> str:
    path = FIGURES / name
    return path.read_text().strip() if path.exists() else f"(run the make target that writes figures/{name})"


def pictures():
    """The README's pictures: the clump shapes and one quick run (snapshot, products)."""
    save_figure(plot.shapes(), "readme_shapes")
    run = campaign.spec(22.0, 2.2, 39.0, "quick", 0)
    campaign.ensure([run], progress=False)
    ds = campaign.load([run])[0]
    save_figure(plot.snapshot(ds, index=len(ds.snapshot) // 2), "readme_snapshot")
    save_figure(plot.products(ds).figure, "readme_products")


#: the pages the README links to, each a long section kept beside its figures: their prose
#: is written there, their generated blocks by ``update``
PAGES = ("usage.md", "model.md", "accuracy.md", "robustness.md", "crosscode.md", "versions.md", "speed.md")


def update(path=README, with_pictures: bool = True, pages=tuple(FIGURES / p for p in PAGES)):
    """Rewrite every generated block of the README and of its ``pages`` in place."""
    if with_pictures:
        pictures()
    blocks = {"presets": presets_block, "screen-knobs": screen_knobs_block, "headline": headline_block, "accuracy": accuracy_block,
              "timings": timings_block, "bench": lambda: file_block("bench.md"), "limit": lambda: file_block("limit.md"),
              "compile": lambda: file_block("compile.md"), "first-test": lambda: file_block("first_test.md"),
              "order": lambda: file_block("order.md"),
              "crosscode": lambda: file_block("crosscode_summary.md"),
              "crosscode-runs": lambda: markdown(crosscode.run_sets_table()),
              "robustness": lambda: file_block("robustness_summary.md"),
              "optimum": lambda: file_block("optimum_summary.md"), "throw": lambda: file_block("throw_models.md"),
              "versions": lambda: file_block("versions_summary.md"),
              "commands": lambda: file_block("timings.md"), "own-screen": lambda: file_block("own_screen.md")}
    for target in (path, *pages):
        text = Path(target).read_text()
        for name, make in blocks.items():
            text = fill_block(text, name, make)
        atomic_write(target, lambda tmp, text=text: Path(tmp).write_text(text))


def update_block(name: str, make, path=README):
    """Rewrite the README's block ``name`` alone, with ``make()``."""
    text = fill_block(Path(path).read_text(), name, make)
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def fill_block(text: str, name: str, make) -> str:
    """``text`` with what lies between the lines <!-- BEGIN name --> and <!-- END name -->
    (nothing, or lines) replaced by ``make()``; unchanged where the markers are not there."""
    return re.sub(rf"(<!-- BEGIN {name} -->\n)(?:.*?\n)?(<!-- END {name} -->)",
                  lambda m: m.group(1) + make() + "\n" + m.group(2), text, flags=re.S)


if __name__ == "__main__":
    update()
