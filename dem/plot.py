"""Pictures of a screen run: a snapshot (side and top view) and the product masses over time."""
from __future__ import annotations

import json

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.patches import Circle

from .screen import Screen


def screen_of(run) -> Screen:
    """The Screen of a run, rebuilt from its attrs."""
    d = json.loads(run.attrs["scene"])["screen"]
    d = {k: v for k, v in d.items() if k not in ("type", "motion")}
    return Screen(**d)


def _circles(ax, u, v, d, colors, norm):
    patches = [Circle((a, b), r) for a, b, r in zip(u, v, d / 2)]
    pc = PatchCollection(patches, cmap="viridis", norm=norm)
    pc.set_array(colors)
    ax.add_collection(pc)
    return pc


def snapshot(run, index: int = -1, fig=None):
    """Side view (x–z) and top view (x–y) of snapshot ``index``, particles coloured by
    virtual diameter, the five panels drawn. Returns the figure."""
    fig = fig or plt.figure(figsize=(10, 5.5))
    ax_side, ax_top = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1.3, 1]})
    scr = screen_of(run)
    pos = run["snapshot_position"].isel(snapshot=index).values * 1e3
    d = run["diameter"].values * 1e3
    on = np.isfinite(pos[:, 0])
    norm = plt.Normalize(d.min(), d.max())
    v = scr.vertices() * 1e3
    ax_side.plot(v[:, 0], v[:, 2], color="0.3", lw=2, label="mesh plane")
    for k in range(scr.n_panels):
        ax_side.text(v[k:k + 2, 0].mean(), v[k:k + 2, 2].mean() - 4, f"{scr.slopes_deg[k]:g}°",
                     ha="center", fontsize=8, color="0.3")
    pc = _circles(ax_side, pos[on, 0], pos[on, 2], d[on], d[on], norm)
    ax_side.set(aspect="equal", xlim=(-5, v[-1, 0] + 10), ylim=(-8, v[0, 2] + 20),
                xlabel="x along the flow (mm)", ylabel="z (mm)",
                title=f"t = {float(run['snapshot'][index]):.2f} s (side view)")
    ax_top.add_patch(plt.Rectangle((0, 0), v[-1, 0], scr.width * 1e3, fc="0.93", ec="0.5"))
    for x in v[1:-1, 0]:
        ax_top.axvline(x, color="0.6", lw=0.8)
    _circles(ax_top, pos[on, 0], pos[on, 1], d[on], d[on], norm)
    ax_top.set(aspect="equal", xlim=(-5, v[-1, 0] + 10), ylim=(-1, scr.width * 1e3 + 1),
               xlabel="x (mm)", ylabel="y (mm)", title="top view")
    fig.colorbar(pc, ax=[ax_side, ax_top], label="virtual diameter (mm)", shrink=0.8)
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


def sweep(eff, factor: str, results=None, peaks=None, ax=None, label: str = "DEM"):
    """η (%/s) against the swept ``factor`` from an ``efficiencies`` frame: every seed's run
    (small dots), the mean over seeds with ±1 sd of the seeds (bars, with several seeds), the
    fitted curves of ``results`` (cut size m → ``fits.FitResult``) and the peaks of
    ``peaks`` (cut size m → a row of ``study.peak_table``: the fitted peak and its
    bootstrap interval, drawn at the top). Returns the axes."""
    from .analysis import FACTOR_COLUMNS, FACTOR_LABELS, eta_column, sweep_table
    from .fits import EQUATIONS
    from .screening import CUT_SIZES
    ax = ax or plt.figure(figsize=(6, 4.2)).gca()
    table, col = sweep_table(eff, factor), FACTOR_COLUMNS[factor]
    x = table.index.values
    for c in CUT_SIZES:
        marker, color = _CUT_STYLE[c]
        e = eta_column(c)
        ax.plot(eff[col], eff[e], ".", color=color, alpha=0.35, ms=4)
        sd = table[f"{e}_sd"].values if table["seeds"].min() > 1 else None
        ax.errorbar(x, table[e], yerr=sd, fmt=marker, color=color, capsize=3,
                    label=f"{label}, {c * 1e3:.1f} mm" + (" (mean ± 1 sd)" if sd is not None else ""))
        if results is not None:
            xs = np.linspace(x.min(), x.max(), 200)
            ax.plot(xs, results[c].curve(xs), color=color, lw=1.2,
                    label=f"Eq. {EQUATIONS[factor].number} fit, RelE {results[c].rel_error:.2f} %")
        if peaks is not None:
            p = peaks[c]
            ax.axvline(p["peak"], color=color, ls=":", lw=1)
            if np.isfinite(p["lo"]):
                ax.axvspan(p["lo"], p["hi"], color=color, alpha=0.08)
    ax.set(xlabel=FACTOR_LABELS[factor], ylabel="η (%/s)")
    return ax


def readings(sweeps: dict, results: dict, peaks, fig=None):
    """Figure A2: Figures 4-6 under every reading of Eq. 10's t as small multiples (a row per
    reading, a column per factor), each panel a ``sweep`` with its fits (``results``: (reading,
    factor) → cut size → FitResult) and peaks (``peaks``: a ``study.peak_table``, whose
    dotted lines and shaded 95 % intervals mark the fitted peaks), the paper's single-factor
    optimum as a grey line. Returns the figure."""
    from .screening import CUT_SIZES
    rows = list(dict.fromkeys(r for r, _ in sweeps))
    cols = list(dict.fromkeys(f for _, f in sweeps))
    fig = fig or plt.figure(figsize=(4.2 * len(cols), 3.4 * len(rows)))
    axes = np.atleast_2d(fig.subplots(len(rows), len(cols), squeeze=False))
    for i, reading in enumerate(rows):
        for j, factor in enumerate(cols):
            ax = axes[i, j]
            pk = {c: peaks.loc[(reading, factor, round(c * 1e3, 3))] for c in CUT_SIZES}
            sweep(sweeps[reading, factor], factor, results[reading, factor], pk, ax=ax)
            ax.axvline(next(iter(pk.values()))["paper"], color="0.5", lw=2, alpha=0.5, label="paper's optimum")
            ax.set_title(f"t = {reading}: {factor}", fontsize=10)
            if j:
                ax.set_ylabel("")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def shapes(fig=None):
    """The six clump shapes (unit spheres, one radius apart), drawn in 3-D with their d_v."""
    from .shapes import SHAPE_NAMES, unit_shape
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


def accuracy_cost(verification, study, noise, fig=None):
    """Figure A1: (a) errors against Hertz theory and compute time per step fraction; (b) compute
    time against the error of η for every screen run of the study, with the Pareto front of
    the setups (the seed runs left out), the presets and the seed noise (``noise_band``)
    marked; an error of 0 (the reference) is drawn at 0.01 %."""
    from .accuracy import CONDITION, noise_band, pareto
    fig = fig or plt.figure(figsize=(12, 4.6))
    ax, bx = fig.subplots(1, 2)
    x = verification.index.values
    for col, name in _ERRORS.items():
        ax.loglog(x, 100 * verification[col].clip(lower=1e-6), "o-", label=name)
    ax.set(xlabel="time step dt / T_R", ylabel="relative error against theory (%)",
           title="(a) verification scenes, sand, 0.5 m/s impacts")
    tw = ax.twinx()
    tw.loglog(x, verification["compute_seconds"], "k:", marker="x", label="compute time of the gas run")
    tw.set_ylabel("compute time of the gas run (s, one core)")
    ax.set_xticks(x, [f"{v:g}" for v in x])
    ax.xaxis.set_minor_formatter(plt.NullFormatter())
    ax.legend(fontsize=7, loc="upper left")
    tw.legend(fontsize=7, loc="lower right")
    err, cost = study["error_pct"].clip(lower=1e-2), study["compute_seconds"]
    setups = (study["kind"] != "seed").values        # the seeds repeat the standard preset
    front = np.zeros(len(study), bool)
    front[setups] = pareto(cost[setups], err[setups])
    kinds = {"reference": ("*", "k"), "reduction": ("o", "tab:blue"), "preset": ("D", "tab:red"), "seed": ("s", "0.6")}
    for kind, (marker, color) in kinds.items():
        sel = (study["kind"] == kind).values
        bx.scatter(cost[sel], err[sel], marker=marker, color=color, s=50, label=kind, zorder=3)
    order = np.argsort(cost.values[front])
    bx.plot(cost.values[front][order], err.values[front][order], "g--", lw=1, label="Pareto front")
    for name, c, e in zip(study.index, cost, err):
        if study.loc[name, "kind"] != "seed":
            bx.annotate(name, (c, e), fontsize=7, xytext=(4, 3), textcoords="offset points")
    band = noise_band(noise)
    bx.axhspan(1e-2, band, color="0.85", zorder=0, label=f"within seed noise (2 sd of a difference: {band:.1f} %)")
    bx.set(xscale="log", yscale="log", xlabel="compute time of the run (s, one core)",
           ylabel="largest |η error| against the reference (%)",
           title="(b) screen at {:g} Hz, {:g} mm, {:g}°: cost against error".format(*CONDITION))
    bx.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig
