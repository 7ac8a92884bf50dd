"""The optimum study's answer in words (the README's verdict): where the fitted optimum lies,
how the paper's optima compare, the throw-number rule and where each reading's L16 optimum
goes; every number to the digits of ``dem.faces.digits``."""
from __future__ import annotations

import pandas as pd

from dem.faces.digits import text
from dem.study.surface import OPTIMUM, PARAMETERS


def rule_text(row: dict) -> str:
    """A design rule in words, e.g. "at 0.6 mm η is largest at D ≈ 2.1 and θ ≈ 40° (within one
    seed sd of it: D 1.8–2.5, θ 35–45°), whichever f and A give that D"."""
    return (f"at {row['cut_size_mm']:g} mm η is largest at D ≈ {text(row['D'])} and θ ≈ {row['theta']:.0f}° "
            f"(within one seed sd, {text(row['seed_sd'])} %/s, of it: D {text(row['D_lo'])}–{text(row['D_hi'])}, "
            f"θ {row['theta_lo']:.0f}–{row['theta_hi']:.0f}°), whichever f and A give that D")


def readings_text(readings: pd.DataFrame) -> str:
    """``readings_check`` in words, one line per reading and cut size: where the reading's
    L16 optimum lies in D on the 14° deck, and whether the D, θ model puts it there."""
    lines = []
    for (name, c), row in readings.iterrows():
        model = "as the D, θ model predicts" if row.same else \
            f"the D, θ model predicts {row.predicted_optimum} (D {text(row.predicted_D)})"
        lines.append(f"- {name}, {c:g} mm: the L16 optimum {row.optimum} lies at D {text(row.optimum_D)} "
                     f"on the 14° deck; {model}.")
    return "\n".join(lines)


def path_text(path: pd.DataFrame) -> str:
    """``dem.study.surface.path_table`` of one cut size in words: the measured η along the
    ridge path, from the design's optimum outward."""
    steps = [f"{text(row.measured)} at {text(row.frequency_hz)} Hz, {text(row.amplitude_mm)} mm, "
             f"{text(row.angle_deg)}° (radius {r:.3g}, D {text(row.throw_number)})" for r, row in path.iterrows()]
    return "; ".join(steps)


def models_text(models: pd.DataFrame) -> str:
    """``dem.study.throw.comparison`` in words, a line per cut size: whether f and A act
    through D alone (the nested F-test of the deck speed), and which model AIC prefers."""
    lines = []
    for c in models.index.get_level_values(0).unique():
        m = models.loc[c]
        d, v, full = m.loc["D, θ"], m.loc["D, θ + deck speed"], m.loc["f, A, θ"]
        alone = "no" if v.p_vs_smaller < 0.05 else "yes, within the noise"
        lines.append(f"- Do f and A act through D alone at {c:g} mm? {alone}: the deck speed's two terms take "
                     f"AIC from {text(d.aic)} to {text(v.aic)} (F = {text(v.F_vs_smaller)}, p = {text(v.p_vs_smaller)}); "
                     f"the full quadratic in f, A, θ has {text(full.aic)}, so AIC prefers "
                     f"\"{m.aic.idxmin()}\".")
    return "\n".join(lines)


def verdict(summary: pd.DataFrame, checks: pd.DataFrame, path: pd.DataFrame, rules: list,
            readings: pd.DataFrame, models: pd.DataFrame) -> str:
    """The answer in a few sentences, per cut size: where the fitted optimum lies with its
    region, the surface's nature, η measured there and along the ridge path beyond the design
    (``path``: ``dem.study.surface.path_table``), whether each checked setting lies in the
    region and by how many seed sd its measured η falls short of the optimum's; then the throw-number rules
    (``rule_text`` of each of ``rules``, ``dem.study.throw.rule``), whether f and A act through D
    alone (``models_text`` of ``models``, ``dem.study.throw.comparison``) and where each reading's L16
    optimum goes (``readings_text`` of ``dem.study.throw.readings_check``)."""
    lines = []
    for c, row in summary.iterrows():
        where = ", ".join(f"{text(row[f'optimum_{p}'])} [{text(row[f'optimum_{p}_lo'])}, {text(row[f'optimum_{p}_hi'])}]{u}"
                          for p, u in zip(PARAMETERS, (" Hz", " mm", "°")))
        edge = " on the design's boundary" if row.optimum_on_boundary else ""
        lines.append(f"- At {c:g} mm the fitted η is largest at {where}{edge} (95 % bootstrap bounds), "
                     f"predicted {text(row.optimum_eta)} %/s; the surface is a {row.nature} "
                     f"(eigenvalues {text(row.eigenvalue_1)}, {text(row.eigenvalue_2)}, {text(row.eigenvalue_3)}), "
                     f"lack of fit p = {text(row.lack_of_fit_p)}.")
        for name, check in checks.loc[c].iterrows():
            if name.startswith(OPTIMUM) and name != f"{OPTIMUM}, {c:.1f} mm":
                continue                                 # the other cut size's optimum
            if name.startswith(OPTIMUM):
                lines.append(f"  Measured there: {text(check.measured)} %/s "
                             f"[{text(check.measured_lo)}, {text(check.measured_hi)}] over {check.seeds} seeds.")
                if c in path.index.get_level_values(0) and len(path.loc[c]) > 1:
                    lines.append(f"  Along the ridge beyond the design, η measured (%/s): {path_text(path.loc[c])}.")
                continue
            lines.append(f"  {name} ({text(check.frequency_hz)} Hz, {text(check.amplitude_mm)} mm, "
                         f"{text(check.angle_deg)}°, D {text(check.throw_number)}): "
                         f"{'inside' if check.in_region else 'outside'} the region; measured {text(check.measured)} %/s "
                         f"[{text(check.measured_lo)}, {text(check.measured_hi)}], {text(abs(check.shortfall_sd))} seed sd "
                         f"{'below' if check.shortfall_sd >= 0 else 'above'} the measured optimum.")
    lines += [f"- Throw number: {rule_text(r)}." for r in rules]
    lines.append(models_text(models))
    return "\n".join(lines) + "\n" + readings_text(readings)
