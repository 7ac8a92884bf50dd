"""The figures of where the screen's optimum lies: contour slices of the fitted response surface
through its optimum (Figure A4) and every default-reading run against the throw number
(Figure A5)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from dem.faces.digits import rounded
from dem.faces.plot import finish

_AXES = {"frequency_hz": "frequency (Hz)", "amplitude_mm": "amplitude (mm)",
         "angle_deg": "vibration angle (° from the 14° deck)"}
#: the three slices: (x, y, the factor held at the optimum)
_SLICES = (("frequency_hz", "amplitude_mm", "angle_deg"), ("frequency_hz", "angle_deg", "amplitude_mm"),
           ("amplitude_mm", "angle_deg", "frequency_hz"))
_CHECK_MARKERS = ("s", "D", "^", "v")


def slices(surfaces: dict, checks: dict, note: str | None = None, points: int = 61):
    """Figure A4: per cut size (rows) three contour slices of the fitted η (%/s) through the
    fitted optimum, each holding the third factor at its optimum value: the design points
    (filled where they lie on the slice, hollow otherwise), the bootstrap optima (grey dots),
    the fitted optimum (star) and the ``checks`` (name → setting Hz, mm, °). ``surfaces``: cut
    size (m) → ``dem.study.surface.Surface``. Drawn from ``rounded`` values, as every figure
    is. Returns the figure."""
    from dem.study.surface import PARAMETERS
    fig = plt.figure(figsize=(12, 3.7 * len(surfaces)))
    grid = fig.subplots(len(surfaces), 3, squeeze=False)
    for row, (c, s) in zip(grid, surfaces.items()):
        best = rounded(pd.Series(s.design.natural(s.optimum)))
        lo = {p: s.design.centre[p] - s.design.reach[p] for p in PARAMETERS}
        hi = {p: s.design.centre[p] + s.design.reach[p] for p in PARAMETERS}
        boot = rounded(pd.DataFrame([s.design.natural(x) for x in s.optima]))
        design = s.design.points()
        for ax, (px, py, pz) in zip(row, _SLICES):
            xs, ys = np.linspace(lo[px], hi[px], points), np.linspace(lo[py], hi[py], points)
            gx, gy = np.meshgrid(xs, ys)
            frame = pd.DataFrame({px: gx.ravel(), py: gy.ravel(), pz: best[pz]})
            coded = s.design.code(frame)
            z = rounded(s.result.predict(pd.DataFrame(coded, columns=["x1", "x2", "x3"])).to_numpy()).reshape(gx.shape)
            filled = ax.contourf(gx, gy, z, levels=12, cmap="viridis")
            lines = ax.contour(gx, gy, z, levels=filled.levels, colors="white", linewidths=0.4)
            ax.clabel(lines, lines.levels[::2], fontsize=6, fmt="%.0f")
            ax.plot(boot[px], boot[py], ".", color="0.85", ms=1.5, alpha=0.5, label="bootstrap optima")
            on = np.isclose(design[pz], best[pz], atol=0.5 * s.design.step[pz])
            ax.plot(design[px][on], design[py][on], "o", color="k", ms=5, label="design point on the slice")
            ax.plot(design[px][~on], design[py][~on], "o", mfc="none", color="k", ms=5, label="design point off it")
            ax.plot(best[px], best[py], "*", color="tab:red", ms=14, mec="white", label="fitted optimum")
            for (name, setting), marker in zip(checks.items(), _CHECK_MARKERS):
                values = dict(zip(PARAMETERS, setting))
                ax.plot(values[px], values[py], marker, color="tab:orange", mec="k", ms=7, label=name)
            ax.set(xlabel=_AXES[px], ylabel=_AXES[py], xlim=(lo[px], hi[px]), ylim=(lo[py], hi[py]))
            held = f"{best[pz]:.3g}" + (" Hz" if pz == "frequency_hz" else " mm" if pz == "amplitude_mm" else "°")
            ax.set_title(f"{c * 1e3:.1f} mm: {pz.split('_')[0]} at {held}", fontsize=9)
        fig.colorbar(filled, ax=row[-1], label="fitted η (%/s)")
    handles, labels = grid[0][0].get_legend_handles_labels()
    return finish(fig, "Figure A4: the fitted response surface of η through its optimum", note,
                  (handles, labels), ncol=3)


def throw(data, fits: dict, note: str | None = None, angles=(30.0, 37.5, 45.0)):
    """Figure A5: η (%/s) of every default-reading run against the throw number D on the 14°
    deck (log axis), coloured by the vibration angle, one marker per run set, per cut size;
    with the "D, θ" model's η at ``angles``. ``data``: ``dem.study.throw.frame``; ``fits``:
    cut size (m) → the fitted "D, θ" model. Drawn from ``rounded`` values. Returns the figure."""
    from matplotlib.colors import Normalize

    from dem.study.tables import eta_column
    from dem.study.throw import SETS
    fig = plt.figure(figsize=(11, 4.2))
    axes = fig.subplots(1, len(fits), sharey=True, squeeze=False)[0]
    data = rounded(data)
    norm = Normalize(data.th.min(), data.th.max())
    markers = dict(zip(SETS, "o^sD"))
    for ax, (c, r) in zip(axes, fits.items()):
        col = eta_column(c)
        for name in SETS:
            part = data[data.set == name]
            sc = ax.scatter(part.D, part[col], c=part.th, cmap="plasma", norm=norm, marker=markers[name], s=16,
                            edgecolors="k", linewidths=0.3, label=name)
        dd = np.exp(np.linspace(np.log(data.D.min()), np.log(data.D.max()), 200))
        for th in angles:
            pred = rounded(r.predict(pd.DataFrame({"lnD": np.log(dd), "th": th})).to_numpy())
            ax.plot(dd, pred, "-", color=plt.get_cmap("plasma")(norm(th)), lw=1.5, label=f"D, θ model at {th:g}°")
        ax.set_xscale("log")
        ax.set_xticks([1, 1.5, 2, 3, 4, 6])
        ax.set_xticklabels(["1", "1.5", "2", "3", "4", "6"])
        ax.set(xlabel="throw number D = Aω² sin δ / (g cos α) on the 14° deck", title=f"cut size {c * 1e3:.1f} mm")
    axes[0].set_ylabel("η (%/s)")
    fig.colorbar(sc, ax=axes[-1], label="vibration angle (° from the 14° deck)")
    from matplotlib.lines import Line2D
    handles, labels = axes[0].get_legend_handles_labels()
    sets = [Line2D([], [], ls="", marker=markers[n], mfc="0.7", mec="k", mew=0.3, ms=5) for n in SETS]
    lines = [(h, lab) for h, lab in zip(handles, labels) if lab not in SETS]
    return finish(fig, "Figure A5: η against the throw number, every default-reading run", note,
                  (sets + [h for h, _ in lines], [f"{n} runs (colour: the angle)" for n in SETS] + [lab for _, lab in lines]),
                  ncol=4)
