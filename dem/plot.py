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
