"""The README's worked example of a screen of your own: a four-panel deck with 0.8 mm
apertures at the quick fidelity, its η at three frequencies.

``python -m dem.faces.own_screen`` runs ``EXAMPLE`` (its runs are cached in build/runs/, a few
CPU seconds each), writes it and its table as figures/own_screen.md and fills the README's
block "own-screen" from that file (``make reproduce`` refills it from there too).
"""
from __future__ import annotations

import os

import pandas as pd

from dem.faces import readme
from dem.faces.figures import FIGURES, save_table
from dem.paths import ROOT
from dem.study import campaign

NAME = "own_screen"
#: the example, run as written and shown as written (``main``)
EXAMPLE = '''\
import dem

deck = dict(slopes_deg=(25.0, 17.0, 9.0, 3.0),   # four panels (°, from the feed end)
            aperture=0.8e-3,                    # m; the pitch is 0.8 + 0.7 mm of wire
            width=3.0e-3,                       # m: the periodic slice, two pitches
            cut_sizes=(0.6e-3, 0.7e-3, 0.8e-3)) # m: η at the paper's cut sizes and the aperture
runs = [dem.campaign.spec(f, 2.0, 45.0, "quick", 0, **deck) for f in (15.0, 25.0, 35.0)]
dem.campaign.ensure(runs, root="build/runs")    # computed once, then read from build/runs/
for run, ds in zip(runs, dem.campaign.load(runs, root="build/runs")):
    eta = ds.efficiency.sel(reading="residence", cut_size=0.8e-3).item()
    print(f"{run.frequency_hz:g} Hz: η(0.8 mm) = {eta:.1f} %/s")
'''


def table(runs, datasets) -> pd.DataFrame:
    """η (%/s) at both cut sizes and the mean residence time (s) of each run, by frequency."""
    rows = {}
    for run, ds in zip(runs, datasets):
        eta = ds.efficiency.sel(reading="residence")
        rows[run.frequency_hz] = {
            **{f"η {c * 1e3:g} mm (%/s)": float(eta.sel(cut_size=c)) for c in eta.cut_size.values},
            "residence (s)": float(ds.sieving_time.sel(reading="residence"))}
    df = pd.DataFrame(rows).T
    df.index.name = "frequency (Hz)"
    return df


def main():
    """Run ``EXAMPLE`` from the project's root; write it and its table, then the README's block."""
    os.chdir(ROOT)                               # its build/runs is the project's
    scope: dict = {}
    exec(compile(EXAMPLE, "README: your own screen", "exec"), scope)
    df = table(scope["runs"], campaign.load(scope["runs"], root=ROOT / "build" / "runs"))
    save_table(df, NAME, FIGURES, caption=f"```python\n{EXAMPLE}```\n\nIts runs (a four-panel deck, 25°, 17°, "
                                          "9°, 3°, with 0.8 mm apertures, η also at 0.8 mm; quick fidelity, 2 mm, 45°, seed 0):")
    readme.update_block("own-screen", lambda: readme.file_block(f"{NAME}.md"))


if __name__ == "__main__":
    main()
