"""Pictures of a screen run (a snapshot, the product masses over time), the study's figures
(the sweeps of Figures 4-6, this engine against LIGGGHTS in 9-11, Figure 12's factor levels,
Figure 8's sieve analysis, Figures A1 and A2) and what they say: a title naming what is plotted and the factors held
fixed (``sweep_title``, from ``dem.campaign.SWEEPS`` and ``TABLE2``), a smaller note with
the fidelity, the seeds and the reading of Eq. 10's t (``method_note``), and legends outside
the axes (``finish``), so that no text covers data."""
from __future__ import annotations

import json
import textwrap

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.patches import Circle, Ellipse
from matplotlib.ticker import FuncFormatter
from matplotlib.transforms import blended_transform_factory

from dem.faces.digits import rounded
from dem.model.deck import Screen

#: what each swept factor is, in a title
FACTOR_NAMES = {"frequency": "vibration frequency", "amplitude": "vibration amplitude",
                "angle": "vibration direction angle"}
_UNITS = {"frequency": "Hz", "amplitude": "mm", "angle": "°"}
_CONDITIONS = ("sweeps", "table2")


# ----------------------------------------------------------------------------- what a figure says
def value_text(factor: str, value: float) -> str:
    """A factor's value with its unit: "20 Hz", "2 mm", "45°"."""
    unit = _UNITS[factor]
    return f"{value:g}{unit}" if unit == "°" else f"{value:g} {unit}"


def setting_text(frequency_hz: float, amplitude_mm: float, angle_deg: float) -> str:
    """A vibration setting: "22 Hz, 2.2 mm, 39°"."""
    return ", ".join(value_text(f, v) for f, v in zip(_UNITS, (frequency_hz, amplitude_mm, angle_deg)))


def held_fixed(factor: str, conditions: str = "sweeps") -> str:
    """The two factors held fixed while ``factor`` is swept, with their values, read from
    ``dem.campaign.SWEEPS`` (conditions "sweeps": Table 1's sweeps, Figures 4-6) or ``TABLE2``
    ("table2": the validation groups, Figures 9-11): e.g. "amplitude 2 mm, angle 45°"."""
    from dem.study.campaign import SWEEPS, TABLE2
    if conditions not in _CONDITIONS:
        raise ValueError(f"conditions = {conditions!r}; allowed: {', '.join(_CONDITIONS)}")
    table = SWEEPS if conditions == "sweeps" else TABLE2
    if factor not in table:
        raise ValueError(f"factor = {factor!r} is not one of {', '.join(table)}")
    _, *fixed = table[factor]
    return ", ".join(f"{f} {value_text(f, v)}" for f, v in zip(_UNITS, fixed) if f != factor)


def figure_number(notebook: str, factor: str) -> int:
    """The paper's figure number of a sweep (``dem.study.tables.FIGURE_NAMES``: 4-6, 9-11)."""
    from dem.study.tables import FIGURE_NAMES
    return int(FIGURE_NAMES[notebook, factor][3:5])


def sweep_title(notebook: str, factor: str, measured: bool = False, code: str = "LIGGGHTS") -> str:
    """The title of a sweep figure: what is plotted against what, with the factors held fixed
    (notebook "single_factor": Figures 4-6; "validation": Figures 9-11, this engine against the
    independent ``code``, and measurements where ``measured``), e.g. "Figure 4: η against
    vibration frequency (amplitude 2 mm, angle 45°)"."""
    number = figure_number(notebook, factor)
    if notebook == "single_factor":
        return f"Figure {number}: η against {FACTOR_NAMES[factor]} ({held_fixed(factor, 'sweeps')})"
    what = f"this engine against {code}" + (" and measurements" if measured else "")
    return f"Figure {number}: {what}: η against {FACTOR_NAMES[factor]} ({held_fixed(factor, 'sweeps')})"


def method_note(fidelity: str, seeds, reading: str | None = None) -> str:
    """How a figure's numbers were made, for the line under its title: "DEM at the quick
    fidelity, seeds 0, 1; t of Eq. 10: residence"."""
    seeds = [int(s) for s in seeds]
    text = f"DEM at the {fidelity} fidelity, seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}"
    return text + (f"; t of Eq. 10: {reading}" if reading else "")


def _fig_box(fig, artists):
    """The union of the artists' window extents, in figure coordinates."""
    from matplotlib.transforms import Bbox
    r = fig.canvas.get_renderer()
    boxes = [a.get_tightbbox(r) for a in artists if a.get_visible()]
    return Bbox.union([b for b in boxes if b is not None]).transformed(fig.transFigure.inverted())


def _wrap(text: str, fig, fontsize: float) -> str:
    """``text`` wrapped to the figure's width; a line too long breaks first before its last
    parenthesis (a title's held factors go to a second line whole)."""
    width = max(40, int(fig.get_figwidth() * 72 / (0.55 * fontsize)))
    out = []
    for line in text.split("\n"):
        cut = line.rfind(" (")
        if len(line) > width and 0 < cut <= width and len(line) - cut <= width:
            out += [line[:cut], line[cut + 1:]]
        else:
            out.append(textwrap.fill(line, width))
    return "\n".join(out)


def legend_below(fig, handles, labels, axes=None, ncol: int = 2, fontsize: float = 7.5):
    """A legend under ``axes`` (default: all axes of ``fig``, laid out already), centred on
    them and below their tick labels, so that it covers no data."""
    box = _fig_box(fig, axes if axes is not None else fig.axes)
    return fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(box.x0 + box.width / 2, box.y0 - 0.01),
                      bbox_transform=fig.transFigure, ncol=ncol, fontsize=fontsize, frameon=False)


def finish(fig, title: str | None = None, note: str | None = None, legend=None, ncol: int = 2,
           layout: bool = True):
    """Lay out ``fig`` (tight_layout, unless not ``layout``), then put ``legend`` ((handles,
    labels), or None) under all its axes, ``note`` in small grey type above them and
    ``title`` above the note. All lie outside the axes, so none covers data;
    savefig(bbox_inches="tight") keeps them. Returns the figure."""
    import warnings
    if layout:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fig.tight_layout()
    box = _fig_box(fig, fig.axes)
    if legend is not None and legend[0]:
        legend_below(fig, *legend, ncol=ncol)
    centre, top = box.x0 + box.width / 2, box.y1 + 0.01
    if note:
        text = fig.text(centre, top, _wrap(note, fig, 8), ha="center", va="bottom", fontsize=8, color="0.3")
        top = _fig_box(fig, [text]).y1 + 0.005
    if title:
        fig.text(centre, top, _wrap(title, fig, 11), ha="center", va="bottom", fontsize=11)
    return fig


def screen_of(run) -> Screen:
    """The Screen of a run, rebuilt from its attrs."""
    d = json.loads(run.attrs["scene"])["screen"]
    d = {k: v for k, v in d.items() if k not in ("type", "motion")}
    return Screen(**d)


def _circles(ax, u, v, d, colors, norm, stretch: float = 1.0):
    """Discs of diameter d at (u, v), drawn round on an axes whose v is stretched × stretch."""
    patches = [Circle((a, b), r) if stretch == 1 else Ellipse((a, b), 2 * r, 2 * r / stretch)
               for a, b, r in zip(u, v, d / 2)]
    pc = PatchCollection(patches, cmap="viridis", norm=norm)
    pc.set_array(colors)
    ax.add_collection(pc)
    return pc


def snapshot(run, index: int = -1, fig=None, title: str | None = None, note: str | None = None):
    """Side view (x–z) and top view (x–y) of snapshot ``index``, particles coloured by
    virtual diameter, the five panels drawn; the top view of a narrow slice is stretched
    across (its title says by how much). ``title`` and ``note``: see ``finish``. Returns the
    figure."""
    fig = fig or plt.figure(figsize=(10, 5.5))
    ax_side, ax_top = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1.6, 1]})
    scr = screen_of(run)
    pos = run["snapshot_position"].isel(snapshot=index).values * 1e3
    d = run["diameter"].values * 1e3
    on = np.isfinite(pos[:, 0])
    norm = plt.Normalize(d.min(), d.max())
    v = scr.vertices() * 1e3
    ax_side.plot(v[:, 0], v[:, 2], color="0.3", lw=2, label="mesh plane")
    for k in range(scr.n_panels):
        ax_side.text(v[k:k + 2, 0].mean(), v[k:k + 2, 2].mean() - 4, f"{scr.slopes_deg[k]:g}°",
                     ha="center", va="top", fontsize=8, color="0.3")
    pc = _circles(ax_side, pos[on, 0], pos[on, 2], d[on], d[on], norm)
    ax_side.set(aspect="equal", xlim=(-5, v[-1, 0] + 10), ylim=(-8, v[0, 2] + 20),
                xlabel="x along the flow (mm)", ylabel="z (mm)",
                title=f"side view at t = {float(run['snapshot'][index]):.2f} s (panel slopes in °)")
    ax_side.title.set_fontsize(10)
    width = scr.width * 1e3
    stretch = max(1, int(round(20.0 / width)))          # a slice a few mm wide: at least 20 mm drawn
    ax_top.add_patch(plt.Rectangle((0, 0), v[-1, 0], width, fc="0.93", ec="0.5"))
    for x in v[1:-1, 0]:
        ax_top.axvline(x, color="0.6", lw=0.8)
    _circles(ax_top, pos[on, 0], pos[on, 1], d[on], d[on], norm, stretch)
    ax_top.set(aspect=stretch, xlim=(-5, v[-1, 0] + 10), ylim=(-0.05 * width, 1.05 * width),
               yticks=[0, width], xlabel="x (mm)", ylabel="y (mm)",
               title="top view" + (f" of the {width:g} mm wide slice (y stretched × {stretch}, particles drawn round)"
                                  if stretch > 1 else ""))
    ax_top.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
    ax_top.title.set_fontsize(10)
    fig.colorbar(pc, ax=[ax_side, ax_top], label="virtual diameter (mm)", shrink=0.8)
    if title or note:
        finish(fig, title, note, layout=False)
    return fig


def snapshot_data(run, index: int = -1):
    """The data of ``snapshot``: one row per particle on the screen at snapshot ``index``, its
    centre x, y, z (mm) and virtual diameter d_v (mm), with the snapshot's time (s)."""
    import pandas as pd
    pos = run["snapshot_position"].isel(snapshot=index).values * 1e3
    on = np.isfinite(pos[:, 0])
    return pd.DataFrame({"time_s": float(run["snapshot"][index]), "particle": np.flatnonzero(on),
                         "x_mm": pos[on, 0], "y_mm": pos[on, 1], "z_mm": pos[on, 2],
                         "diameter_mm": run["diameter"].values[on] * 1e3})


def products(run, ax=None):
    """Cumulative undersize mass per panel and oversize mass (g) over time. Returns the axes."""
    ax = ax or plt.figure(figsize=(7, 4)).gca()
    t = run["time"].values
    under = run["undersize_mass"].values * 1e3
    for k in range(under.shape[1]):
        ax.plot(t, under[:, k], label=f"undersize, panel {k + 1}")
    ax.plot(t, under.sum(1), "k", lw=2, label="undersize, all panels")
    ax.plot(t, run["oversize_mass"].values * 1e3, "r--", lw=2, label="oversize")
    ax.set(xlabel="time (s)", ylabel="cumulative mass (g)", title="products over time")
    ax.legend(fontsize=8)
    return ax


_CUT_STYLE = {0.6e-3: ("o", "tab:red"), 0.7e-3: ("s", "k")}
_PAPER_STYLE = dict(color="tab:blue", lw=1.5, ls="--", alpha=0.7)


def _cut_text(cut_size: float) -> str:
    return f"{cut_size * 1e3:.1f} mm"


def sweep(eff, factor: str, results=None, peaks=None, ax=None, label: str = "DEM", paper=None,
          hollow: bool = False, shift: float = 0.0, added=()):
    """η (%/s) against the swept ``factor`` from an ``efficiencies`` frame, drawn from the
    ``rounded`` values of its ``tables.figure_data`` (what the figure's CSV holds): every seed's run
    (small dots), the mean over seeds with ±1 sd of the seeds (bars, where a level has several
    seeds; ``hollow`` markers, all drawn ``shift`` to the right in the factor's unit), the
    fitted curves of ``results`` (cut size m → ``fits.FitResult``), the peaks of ``peaks``
    (cut size m → a row of ``findings.peak_table``: the fitted peak, dotted, and its bootstrap
    interval, shaded) and, with ``paper`` (True, or the legend's label), the paper's
    single-factor optimum as a dashed blue line. The levels in ``added`` (runs between Table
    1's levels) are drawn hollow and left without a tick label. No title, no legend (see
    ``sweep_legend``). Returns the axes."""
    from dem.study.tables import FACTOR_COLUMNS, FACTOR_LABELS, figure_data
    from dem.study.fits import EQUATIONS
    from dem.banana.sieving import CUT_SIZES
    ax = ax or plt.figure(figsize=(6.4, 4.2)).gca()
    col = FACTOR_COLUMNS[factor]
    curves = None if results is None else {c: r.curve for c, r in results.items()}
    data = rounded(figure_data(eff, factor, curves))      # what the figure's CSV holds
    for c in CUT_SIZES:
        marker, color = _CUT_STYLE[c]
        rows = data[data.cut_size_mm == round(c * 1e3, 3)]
        runs, mean, fit = (rows[rows.series.str.startswith("seed")], rows[rows.series == "mean"],
                           rows[rows.series == "fit"])
        x = mean[col].to_numpy()
        ax.plot(runs[col] + shift, runs.eta, ".", color=color, alpha=0.35, ms=4)
        sd = mean.sd.to_numpy() if mean.seeds.max() > 1 else None
        between = np.isin(x, np.asarray(added, float))
        main = f"{label}, {_cut_text(c)}" + (f": {seed_counts(factor, x, mean.with_eta.to_numpy())}"
                                             if sd is not None else "")
        for sel, open_marker, text in ((~between, hollow, main),
                                       (between, True, f"{label}, {_cut_text(c)}, levels added between the paper's")):
            if sel.any():
                ax.errorbar(x[sel] + shift, mean.eta.to_numpy()[sel], yerr=None if sd is None else sd[sel],
                            fmt=marker, color=color, capsize=3, mfc="white" if open_marker else color, label=text)
        if results is not None:
            step = "; degenerate: a step onto a plateau" if results[c].step else ""
            ax.plot(fit[col], fit.eta, color=color, lw=1.2, ls="--" if step else "-",
                    label=f"Eq. {EQUATIONS[factor].number} fit, {_cut_text(c)} (RelE {results[c].rel_error:.2f} %{step})")
        if peaks is not None:
            p = rounded(peaks[c])
            ax.axvline(p["peak"], color=color, ls=":", lw=1, label=f"fitted peak, {_cut_text(c)}")
            if np.isfinite(p["lo"]):
                ax.axvspan(p["lo"], p["hi"], color=color, alpha=0.08, label=f"95 % interval of the peak, {_cut_text(c)}")
    if paper:
        from dem.study import paper as published
        optimum = float(published.optima()["single_factor"][col])
        ax.axvline(optimum, **_PAPER_STYLE, zorder=0,
                   label=paper if isinstance(paper, str) else f"paper's optimum ({value_text(factor, optimum)})")
    ax.plot([], [], ".", color="0.45", ms=4, label="one seed's run (coloured by cut size)")
    ax.set_xticks(x[~np.isin(x, np.asarray(added, float))])
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.set(xlabel=FACTOR_LABELS[factor], ylabel="η (%/s)")
    return ax


def seed_counts(factor: str, levels, counts) -> str:
    """What each point of a sweep is, for a legend, from the seeds with an η at each level:
    "mean ± 1 sd of 3 seeds", "mean ± 1 sd of 3 seeds (6 at 20 Hz, 2 at 15 Hz)" where some
    levels have another count, "one seed (mean ± 1 sd of 3 at 20 Hz)" where most have one."""
    counts = np.asarray(counts, int)
    usual = int(np.bincount(counts).argmax())
    other = [f"{n} at {value_text(factor, v)}" for v, n in zip(levels, counts) if n != usual]
    if usual == 1:
        return "one seed" + (f" (mean ± 1 sd of {', '.join(other)})" if other else "")
    return f"mean ± 1 sd of {usual} seeds" + (f" ({', '.join(other)})" if other else "")


#: within a cut size, the order of a sweep's legend entries (by a word of their labels)
_LEGEND_ORDER = ("DEM", "measured", "fit", "peak", "interval", "seed", "paper")


def sweep_legend(ax, relabel=None):
    """The (handles, labels) of a ``sweep``'s axes grouped by cut size (each cut size's points,
    then its fit and peak), then the rest; ``relabel``: label → the label to show."""
    from dem.banana.sieving import CUT_SIZES
    handles, labels = ax.get_legend_handles_labels()
    group = lambda lab: next((k for k, c in enumerate(CUT_SIZES) if _cut_text(c) in lab), len(CUT_SIZES))  # noqa: E731
    kind = lambda lab: next((k for k, w in enumerate(_LEGEND_ORDER) if w in lab), len(_LEGEND_ORDER))  # noqa: E731
    order = sorted(range(len(labels)), key=lambda i: (group(labels[i]), kind(labels[i])))
    return [handles[i] for i in order], [(relabel or (lambda s: s))(labels[i]) for i in order]


def sweep_figure(eff, factor: str, notebook: str, note: str | None = None, results=None):
    """Figures 4-6: η against the swept ``factor`` with the fitted curves ``results`` and the
    paper's optimum, titled by ``sweep_title``, ``note`` under the title, the legend under the
    axes. Returns the figure."""
    fig = plt.figure(figsize=(6.4, 4.2))
    ax = sweep(eff, factor, results, ax=fig.gca(), paper=notebook == "single_factor")
    return finish(fig, sweep_title(notebook, factor), note, sweep_legend(ax), ncol=3)


def crosscode_figure(engine, other, factor: str, code: str, note: str | None = None, measured=None, band=None):
    """Figures 9-11 as the cross-code check: η against the swept ``factor`` of this engine
    (``engine``, an ``efficiencies`` frame, filled markers) and of the independent ``code``
    (``other``, hollow markers, drawn a little to the right), with ``measured`` efficiencies
    (a ``dem.study.experiment.load`` frame) where there are any, and ``code``'s facet bracket
    (``band``: a ``crosscode.bracket_band``, η on prisms inscribed in and circumscribed about
    the wires) as a bar at each level it covers; ``note`` under the title. Either frame may be
    empty (runs not computed yet): the note says so. Returns the figure."""
    from dem.banana.sieving import CUT_SIZES
    from dem.study.campaign import SWEEPS
    fig = plt.figure(figsize=(6.4, 4.4))
    ax = fig.gca()
    levels = np.asarray(SWEEPS[factor][0])
    step = float(np.min(np.diff(levels)))
    lacking, unfinished = [], []
    col = {"frequency": "frequency_hz", "amplitude": "amplitude_mm", "angle": "angle_deg"}[factor]
    for eff, label, hollow, shift in ((engine, "this engine", False, 0.0), (other, code, True, 0.15 * step)):
        if len(eff):
            sweep(eff, factor, ax=ax, label=label, hollow=hollow, shift=shift)
            unfinished += [f"{label} at {value_text(factor, getattr(r, col))}, seed {r.seed}"
                           for r in eff[~eff["finished"]].itertuples()]
        else:
            lacking.append(label)
    if band is not None and len(band):
        band = rounded(band)
        for c in CUT_SIZES:
            b = band[band.cut_size_mm == round(c * 1e3, 3)]
            ax.vlines(b.level, b.lo, b.hi, color=_CUT_STYLE[c][1], lw=7, alpha=0.22, zorder=0,
                      label=f"{code}'s facet bracket (inscribed to circumscribed prisms), {_cut_text(c)}")
    if measured is not None:
        for c in CUT_SIZES:
            m = measured[measured.cut_size_mm == round(c * 1e3, 1)]
            ax.plot(m.value, m.efficiency, "--", marker="x", color=_CUT_STYLE[c][1], label=f"measured, {_cut_text(c)}")
    ax.set_xticks(levels)
    extra = [f"{', '.join(lacking)}: no runs shipped yet (make crosscode)"] if lacking else []
    if unfinished:
        extra.append(f"no η (the run reached its time limit with particles on the screen): {'; '.join(unfinished)}")
    if measured is None:
        extra.append("no measured efficiencies in data/experiment (the paper printed them only as plotted points)")
    if len(other):
        extra.append(f"{code}'s points are drawn {0.15 * step:g} {_UNITS[factor]} right of their x")
    note = "\n".join(([note] if note else []) + extra)
    handles, labels = sweep_legend(ax)
    first = {lab: i for i, lab in reversed(list(enumerate(labels)))}     # each label once (both codes draw "one seed's run")
    keep = sorted(first.values())
    legend = ([handles[i] for i in keep], [labels[i] for i in keep])
    return finish(fig, sweep_title("validation", factor, measured is not None, code), note, legend, ncol=2)


def readings(sweeps: dict, results: dict, peaks, fig=None, note: str | None = None, added=None):
    """Figure A2: Figures 4-6 under every reading of Eq. 10's t as small multiples (a row per
    reading, a column per factor), each panel a ``sweep`` with its fits (``results``: (reading,
    factor) → cut size → FitResult) and peaks (``peaks``: a ``findings.peak_table``, whose
    dotted lines and shaded 95 % intervals mark the fitted peaks), the paper's single-factor
    optimum as a dashed blue line, the levels of ``added`` (factor → levels added between
    Table 1's) hollow; panel titles name the factors held fixed, ``note`` goes under the
    figure's title, one legend under the panels. Returns the figure."""
    from dem.banana.sieving import CUT_SIZES
    rows = list(dict.fromkeys(r for r, _ in sweeps))
    cols = list(dict.fromkeys(f for _, f in sweeps))
    fig = fig or plt.figure(figsize=(4.4 * len(cols), 3.4 * len(rows)))
    axes = np.atleast_2d(fig.subplots(len(rows), len(cols), squeeze=False))
    for i, reading in enumerate(rows):
        for j, factor in enumerate(cols):
            ax = axes[i, j]
            pk = {c: peaks.loc[(reading, factor, round(c * 1e3, 3))] for c in CUT_SIZES}
            sweep(sweeps[reading, factor], factor, results[reading, factor], pk, ax=ax,
                  paper="paper's single-factor optimum", added=(added or {}).get(factor, ()))
            ax.set_title(f"t = {reading}: {factor} ({held_fixed(factor)})", fontsize=9)
            ax.set_ylabel(f"η (%/s), t = {reading}" if j == 0 else "")
    return finish(fig, "Figure A2: Figures 4–6 under each reading of Eq. 10's t (the sieving time)", note,
                  sweep_legend(axes[0, 0], _any_fit), ncol=5)


def finer(table, factor: str, presets: tuple, note: str | None = None, fig=None):
    """Figure A3: η (%/s) against ``factor`` at the campaign's preset and a finer one
    (``presets`` = (campaign, finer); ``table``: a ``robustness.finer_table``, drawn from its
    ``rounded`` values), mean ± 1 sd of the seeds (the finer hollow, a little to the right),
    and below, per level, the ratio finer / campaign of the means with a band of ± 2 of its
    standard errors (from the seeds' coefficients of variation); a level where a preset
    has unfinished runs (η undefined) or pegged ones (η over the particles that left) says
    how many, and the largest pegged share of the fed mass, at the top of the ratio panel.
    Returns the figure."""
    from dem.banana.sieving import CUT_SIZES
    from dem.study.tables import FACTOR_COLUMNS, FACTOR_LABELS
    table = rounded(table)
    col = FACTOR_COLUMNS[factor]
    fig = fig or plt.figure(figsize=(6.4, 5.6))
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": (2.2, 1)})
    levels = np.sort(table[col].unique())
    shift = 0.08 * float(np.min(np.diff(levels))) if levels.size > 1 else 0.0
    for c in CUT_SIZES:
        marker, color = _CUT_STYLE[c]
        rows = table[table.cut_size_mm == round(c * 1e3, 3)].sort_values(col)
        for k, preset in enumerate(presets):
            top.errorbar(rows[col] + k * shift, rows[f"eta_{preset}"], yerr=rows[f"eta_sd_{preset}"],
                         fmt=marker + ("--" if k else "-"), color=color, capsize=3, mfc="white" if k else color,
                         label=f"{preset}, {_cut_text(c)}: mean ± 1 sd of the seeds")
        bottom.plot(rows[col], rows.ratio, marker + "-", color=color, label=f"{_cut_text(c)}")
        cv2 = sum((rows[f"eta_sd_{p}"] / rows[f"eta_{p}"]) ** 2 / rows[f"seeds_{p}"] for p in presets)
        band = 2.0 * rows.ratio * np.sqrt(cv2)
        bottom.fill_between(rows[col], rows.ratio - band, rows.ratio + band, color=color, alpha=0.12, lw=0,
                            label=f"± 2 standard errors of the ratio, {_cut_text(c)}")
    bottom.axhline(1.0, color="0.6", lw=0.8, zorder=0)
    at_tick = blended_transform_factory(bottom.transData, bottom.transAxes)
    for x, row in table.groupby(col).first().iterrows():
        runs = {p: row[f"unfinished_{p}"] + row[f"seeds_{p}"] for p in presets}
        text = "\n".join([f"{p}: {row[f'unfinished_{p}']:.0f} of {runs[p]:.0f} runs unfinished"
                           for p in presets if row[f"unfinished_{p}"] > 0] +
                          [f"{p}: {row[f'pegged_{p}']:.0f} of {runs[p]:.0f} pegged (up to {row[f'retained_pct_max_{p}']:.2g} %)"
                           for p in presets if row[f"pegged_{p}"] > 0])
        if text:
            bottom.text(x, 0.95, text, transform=at_tick, fontsize=7, ha="left", va="top")
    top.set(ylabel="η (%/s)")
    bottom.set(xlabel=FACTOR_LABELS[factor], ylabel=f"{presets[1]} / {presets[0]}")
    bottom.set_xticks(levels)
    bottom.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    return finish(fig, f"Figure A3: the {factor} sweep at the {presets[1]} fidelity beside the {presets[0]}", note,
                  top.get_legend_handles_labels(), ncol=2)


def _any_fit(label: str) -> str:
    """A fit's legend label without its equation number and RelE (one legend for many panels)."""
    if " fit, " not in label:
        return label
    return "Eq. 11–13 fit, " + label.split(" fit, ")[1].split(" (RelE")[0]


def levels(table, note: str | None = None, fig=None):
    """Figure 12: the mean η at each level of A, B and C (k of the range analysis) of this
    project's DEM, with ±1 sd of k over the seeds where ``table`` has it, and of the paper's
    Table 4, each divided by its own mean over the 16 runs (``table``: a
    ``findings.level_table``, drawn from its ``rounded`` values), so that both are read on
    one axis. Returns the figure."""
    from dem.study.orthogonal import FACTORS
    table = rounded(table)
    fig = fig or plt.figure(figsize=(11, 3.6))
    axes = fig.subplots(1, len(FACTORS), sharey=True)
    names = {"A": "frequency (Hz)", "B": "amplitude (mm)", "C": "vibration direction angle (°)"}
    spread = "dem_k_relative_sd" in table and table.dem_k_relative_sd.notna().any()
    for ax, f in zip(axes, FACTORS):
        rows = table[table.factor == f]
        ax.errorbar(rows.value, rows.dem_k_relative, yerr=rows.dem_k_relative_sd if spread else None,
                    fmt="o-", color="tab:red", capsize=3,
                    label="this DEM" + (": k of the seed means ± 1 sd of k over the seeds" if spread else ""))
        ax.plot(rows.value, rows.published_k_relative, "s--", color="tab:blue", label="paper's Table 4")
        ax.axhline(1.0, color="0.7", lw=0.8, zorder=0)
        ax.set_xticks(rows.value)
        ax.set(xlabel=f"{f}: {names[f]}")
    axes[0].set_ylabel("k / mean η of the 16 runs")
    means = table.groupby("factor")[["dem_k", "published_k"]].mean().iloc[0]
    scale = (f"each divided by its own mean over the 16 runs: this DEM {means.dem_k:.1f} %/s, "
             f"the paper's {means.published_k:.1f} %/s")
    if spread:
        scale += "; the sd over the seeds: of k computed from each seed's own 16 runs"
    return finish(fig, "Figure 12: η at each level of the three factors (k: mean over the 4 runs of the L16 "
                  "design at that level)", f"{note}\n{scale}" if note else scale,
                  axes[0].get_legend_handles_labels(), ncol=2)


def sieve_curves(table, title: str | None = None, note: str | None = None, ax=None):
    """Figure 8: the cumulative mass passing (%) each sieve aperture for the feed, the
    undersize and the oversize (``table``: a ``dem.study.tables.sieve_analysis``, drawn from
    its ``rounded`` values), the two cut sizes marked. Returns the figure."""
    from dem.banana.sieving import CUT_SIZES
    ax = ax or plt.figure(figsize=(6.4, 4.2)).gca()
    table = rounded(table)
    for name, style in (("feed", "k-o"), ("undersize", "b-s"), ("oversize", "r-^")):
        ax.plot(table.index, table[name], style, label=name)
    cuts = "cut sizes " + " and ".join(f"{c * 1e3:.1f}" for c in CUT_SIZES) + " mm"
    for k, c in enumerate(CUT_SIZES):
        ax.axvline(c * 1e3, color="0.6", ls=":", label=cuts if k == 0 else None)
    ax.set(xlabel="sieve aperture D (mm)", ylabel="cumulative mass passing (%)")
    return finish(ax.figure, title, note, ax.get_legend_handles_labels(), ncol=4)


def shapes(fig=None):
    """The six clump shapes (unit spheres, one radius apart), drawn in 3-D with their d_v."""
    from dem.model.shapes import SHAPE_NAMES, unit_shape
    fig = fig or plt.figure(figsize=(13, 3.2))
    u = np.linspace(0, 2 * np.pi, 24)
    v = np.linspace(0, np.pi, 12)
    sx, sy, sz = np.outer(np.cos(u), np.sin(v)), np.outer(np.sin(u), np.sin(v)), np.outer(np.ones_like(u), np.cos(v))
    for k, name in enumerate(SHAPE_NAMES):
        ax = fig.add_subplot(1, len(SHAPE_NAMES), k + 1, projection="3d")
        ax.view_init(elev=35, azim=-60)
        shp = unit_shape(name)
        for c in shp.offsets:
            ax.plot_surface(sx + c[0], sy + c[1], sz + c[2], color="tan", linewidth=0, shade=True)
        ax.set_box_aspect((1, 1, 1))
        lim = 1.6
        ax.set(xlim=(-lim, lim), ylim=(-lim, lim), zlim=(-lim, lim))
        ax.set_axis_off()
        ax.set_title(f"{name}: {len(shp.offsets)} sphere(s)\nd_v = {shp.virtual_diameter:.3f} r", fontsize=9)
    return fig


_ERRORS = {"restitution_error": "restitution e (phase mean)", "restitution_worst": "restitution e (worst phase)",
           "duration_error": "contact duration", "overlap_error": "peak overlap", "energy_drift": "energy drift (gas)"}


def accuracy_cost_data(verification, study):
    """The data of ``accuracy_cost`` in long form: panel "a" (one row per time step dt / T_R:
    each relative error against theory and the compute time, s) and panel "b" (one row per
    screen run of the study: kind, compute time s, largest |η error| %)."""
    import pandas as pd
    a = verification[list(_ERRORS) + ["compute_seconds"]].rename_axis("dt_fraction").reset_index()
    b = study[["kind", "compute_seconds", "error_pct"]].rename_axis("label").reset_index()
    return pd.concat([a.assign(panel="a"), b.assign(panel="b")], ignore_index=True)


#: offsets (points) tried in turn for a point's label: beside it first, then further out with a leader
_OFFSETS = [(5, 4), (5, -4), (-5, 4), (-5, -4), (0, 8), (0, -8), (14, 12), (14, -12), (-14, 12), (-14, -12),
            (0, 20), (0, -20), (28, 6), (-28, 6), (28, -6), (-28, -6), (0, 32), (0, -32)]


def _gap(box, point) -> float:
    """Distance (display units) from ``point`` to the rectangle ``box`` (0 inside it)."""
    dx = max(box.x0 - point[0], 0.0, point[0] - box.x1)
    dy = max(box.y0 - point[1], 0.0, point[1] - box.y1)
    return float(np.hypot(dx, dy))


def _plain_log(axis, subs=(1.0, 2.0, 3.0, 5.0)):
    """A log axis labelled ``subs`` × 10^k in plain numbers ("0.2", "50"), no minor labels."""
    from matplotlib.ticker import LogLocator, NullFormatter
    axis.set_major_locator(LogLocator(subs=subs))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


#: how much nearer its own point than any other a label should lie (points): a label
#: between two points is read as the nearer one's only when the other is clearly farther
LABEL_MARGIN = 12.0


def place_labels(ax, x, y, texts, fontsize: float = 7, avoid=None):
    """Label the points (x, y) of ``ax`` with ``texts`` so that no two labels overlap, none
    covers a point (``avoid``: more (x, y) points to keep clear), each lies nearer its own
    point than any other, by ``LABEL_MARGIN`` where it can, and all stay inside the axes:
    each label takes the first free offset of a fixed list (beside the point, then further
    out with a thin leader line) that keeps the margin, else the first free one nearest its
    own point, else the last one. Call it after the figure's layout is final. Returns the
    annotations."""
    from matplotlib.transforms import Bbox
    fig = ax.figure
    r = fig.canvas.get_renderer()
    pts = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    keep = pts if avoid is None else np.vstack([pts, np.asarray(avoid, float)])
    pad = 4 * fig.dpi / 72
    taken = [Bbox.from_extents(px - pad, py - pad, px + pad, py + pad) for px, py in ax.transData.transform(keep)]
    inside = ax.get_window_extent(r)
    screen = ax.transData.transform(keep)

    def label(i, dx, dy):
        far = abs(dx) > 6 or abs(dy) > 8
        return ax.annotate(texts[i], tuple(pts[i]), xytext=(dx, dy), textcoords="offset points", fontsize=fontsize,
                           ha="left" if dx > 0 else "right" if dx < 0 else "center", va="bottom" if dy > 0 else "top",
                           arrowprops=dict(arrowstyle="-", color="0.5", lw=0.5, shrinkA=0, shrinkB=3) if far else None)

    def fits(box, i, margin) -> bool:
        others = min((_gap(box, q) for j, q in enumerate(screen) if j != i), default=np.inf)
        return (inside.x0 <= box.x0 and box.x1 <= inside.x1 and inside.y0 <= box.y0 and box.y1 <= inside.y1
                and not any(box.overlaps(t) for t in taken) and _gap(box, screen[i]) + margin <= others)

    out = []
    for i in range(len(pts)):
        placed = None
        for margin in (LABEL_MARGIN * fig.dpi / 72, -0.5):
            for dx, dy in _OFFSETS:
                a = label(i, dx, dy)
                if fits(a.get_window_extent(r), i, margin):
                    placed = a
                    break
                a.remove()
            if placed is not None:
                break
        placed = placed if placed is not None else label(i, *_OFFSETS[-1])
        taken.append(placed.get_window_extent(r))
        out.append(placed)
    return out


def accuracy_cost(verification, study, noise, fig=None, note: str | None = None):
    """Figure A1: (a) errors against Hertz theory and compute time per step fraction; (b) compute
    time against the error of η for every screen run of the study, with the Pareto front of
    the setups (the seed runs left out), the presets and the seed noise (``noise_band``)
    marked. (b)'s error axis is symlog (linear below 1 %, logarithmic above), so that the
    reference's error of 0 is drawn at 0; the labels are placed by ``place_labels``. Drawn
    from the ``rounded`` values of the tables."""
    from dem.study.accuracy import CONDITION, noise_band, pareto
    verification, study, noise = rounded(verification), rounded(study), rounded(noise)
    fig = fig or plt.figure(figsize=(12, 4.8))
    ax, bx = fig.subplots(1, 2)
    x = verification.index.values
    for col, name in _ERRORS.items():
        ax.loglog(x, 100 * verification[col].clip(lower=1e-6), "o-", label=name)
    ax.set(xlabel="time step dt / T_R", ylabel="relative error against Hertz theory (%)",
           title="(a) verification scenes, sand, 0.5 m/s impacts")
    tw = ax.twinx()
    tw.loglog(x, verification["compute_seconds"], "k:", marker="x", label="compute time of the gas run (right axis)")
    tw.set_ylabel("compute time of the gas run (s, one core)")
    _plain_log(tw.yaxis)
    ax.set_xticks(x, [f"{v:g}" for v in x])
    ax.xaxis.set_minor_formatter(plt.NullFormatter())
    err, cost = study["error_pct"], study["compute_seconds"]
    setups = (study["kind"] != "seed").values        # the seeds repeat the standard preset
    front = np.zeros(len(study), bool)
    front[setups] = pareto(cost[setups], err[setups])
    kinds = {"reference": ("*", "k"), "reduction": ("o", "tab:blue"), "preset": ("D", "tab:red"),
             "seed": ("s", "0.6")}
    names = {"reference": "reference (error 0 by definition)", "reduction": "one reduction of the reference",
             "preset": "preset as it is", "seed": "preset, another seed"}
    for kind, (marker, color) in kinds.items():
        sel = (study["kind"] == kind).values
        if sel.any():
            bx.scatter(cost[sel], err[sel], marker=marker, color=color, s=50, label=names[kind], zorder=3)
    order = np.argsort(cost.values[front])
    bx.plot(cost.values[front][order], err.values[front][order], "g--", lw=1, label="Pareto front")
    band = rounded(noise_band(noise))
    bx.axhspan(0, band, color="0.88", zorder=0,
               label=f"within seed noise: below 2 sd of a difference of two seeds ({band:.1f} %)")
    bx.set_xscale("log")
    bx.set_yscale("symlog", linthresh=1.0, linscale=0.5)
    bx.set_ylim(-0.3, max(float(err.max()), band) * 1.6)       # 0 (the reference) inside, not on the edge
    bx.set_xlim(float(cost.min()) / 1.15, float(cost.max()) * 1.15)
    _plain_log(bx.xaxis, subs=(1.0, 2.0, 5.0))            # 2000 and 3000 would touch
    bx.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    bx.set(xlabel="compute time of the run (s, one core)",
           ylabel="largest |η error| against the reference (%)\nsymlog: linear below 1 %, so 0 is drawn at 0",
           title="(b) screen at {}: cost against error".format(setting_text(*CONDITION)))
    ax.title.set_fontsize(10)
    bx.title.set_fontsize(10)
    finish(fig, "Figure A1: what accuracy costs in compute time", note)
    handles, labels = ax.get_legend_handles_labels()
    more = tw.get_legend_handles_labels()
    legend_below(fig, handles + more[0], labels + more[1], axes=[ax, tw], ncol=2)
    legend_below(fig, *bx.get_legend_handles_labels(), axes=[bx], ncol=2)
    labelled = (study["kind"] != "seed").values
    place_labels(bx, cost.values[labelled], err.values[labelled], list(study.index[labelled]),
                 avoid=np.column_stack([cost.values[~labelled], err.values[~labelled]]))
    return fig


#: ``bench``'s series: (key of a bench row, legend label, colour, style)
BENCH_SERIES = (("core", "this engine, one run on one thread, one core", "C0", "-o"),
                ("threads_2", "this engine, one run on 2 threads", "C0", "-^"),
                ("settle_2", "this engine, 2 runs at once in 2 processes: their sum", "C0", "--s"),
                ("liggghts", "LIGGGHTS 3.8, one run on one MPI rank, one core", "C3", "-o"),
                ("liggghts_2", "LIGGGHTS 3.8, one run on 2 MPI ranks", "C3", "--s"))


def bench(rows):
    """``make bench``'s figure: the sphere-steps per second of a bed of sand at rest against
    its number of spheres N (a tick at each size measured), a panel per bed (shallow, deep:
    a row's ``deep``, shallow where it has none), this engine and LIGGGHTS, on one core (the
    same core, taking turns) and on the whole machine (one run on two threads or two MPI
    ranks; two runs at once, one per process, as a campaign runs them, summed)."""
    kinds = [k for k in (False, True) if any(r.get("deep", False) == k for r in rows)]
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.6 * len(kinds) + 1.8, 4.2), sharey=True, squeeze=False)
    for ax, deep in zip(axes[0], kinds):
        bed = [r for r in rows if r.get("deep", False) == deep]
        n = [r["n"] for r in bed]
        for key, label, color, style in BENCH_SERIES:
            if all(key in r for r in bed):
                ax.plot(n, [r[key] / 1e6 for r in bed], style, color=color, label=label)
        depth = [r["depth"] for r in bed if "depth" in r]
        name = "deep bed" if deep else "shallow bed"
        ax.set(xscale="log", xlabel="number of spheres N", title=f"{name}, {1e3 * np.mean(depth):.0f} mm" if depth
               else name)
        ax.set_xticks(n, [f"{v:,}".replace(",", " ") for v in n])
        ax.xaxis.set_minor_locator(plt.NullLocator())
        ax.set_xlim(min(n) / 1.6, max(n) * 1.6)
        ax.set_ylim(bottom=0)
    axes[0][0].set_ylabel("million sphere-steps per second")
    finish(fig, "Speed against size: a bed of sand grains at rest",
           "sand grains 0.4–1.2 mm come to rest on a steel floor, dt = 1 µs; sphere-steps per second: spheres × "
           "time steps / wall time; a single run uses the cores as threads (or ranks), a campaign as processes",
           legend=axes[0][0].get_legend_handles_labels(), ncol=2 if len(kinds) > 1 else 1)
    return fig
