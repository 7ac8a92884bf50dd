"""How robust the reproduction's findings are: runs in the gaps of the single-factor sweeps
around each peak, the frequency sweep at a finer fidelity, and the L16 optimum under the
readings the paper leaves open.

A study belongs to the fidelity of the campaign it backs (``STUDIES``). Its runs are
ordinary campaign runs (``dem.study.campaign``: cached, keyed by MODEL_VERSION), so that
``make reproduce`` computes them with the rest and the notebooks only read them.
"""
from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from dem.banana.sieving import CUT_SIZES, READINGS as T_READINGS
from dem.study import campaign, findings, tables

#: levels added between the paper's, around each peak (Hz, mm, °): with them a peak's
#: interval rests on runs on both of its sides
GAPS = {"frequency": (17.5, 22.5), "amplitude": (1.75, 2.25), "angle": (32.5, 37.5)}
#: the gaps as sweeps (``campaign.SWEEPS``' form: levels, then the fixed frequency, amplitude, angle)
GAP_SWEEPS = {f: (GAPS[f], *campaign.SWEEPS[f][1:]) for f in GAPS}


@dataclass(frozen=True)
class Study:
    """fidelity: the campaign's preset; finer: the preset of the sweep of ``finer_factor``
    beside it, with ``finer_seeds``; readings: name → preset overrides of each reading of the
    L16 design (the first the default, {}), computed with ``reading_seeds``."""

    fidelity: str
    finer: str
    finer_seeds: tuple
    readings: dict
    reading_seeds: tuple = (0,)
    finer_factor: str = "frequency"


#: the readings of what the paper leaves open, beside the default: the vibration angle's
#: reference deck (14°, the third panel) as the horizontal or the feed panel (25°), and each
#: size population's sd (0.1 mm) as 0.055 mm (Table 1's "SD: 0.55" with a dropped zero)
READINGS = {"default": {}, "angle from the horizontal": {"reference_slope_deg": 0.0},
            "angle from the feed panel (25°)": {"reference_slope_deg": 25.0},
            "size sd 0.055 mm": {"size_sd": 0.055e-3}}
#: the readings' table's last row where the campaign's seeds are not the readings': the
#: default reading with the campaign's seeds
CAMPAIGN_ROW = "default, the campaign's seeds"
STUDIES = {"standard": Study("standard", "paper", (0, 1), READINGS, reading_seeds=(0, 1, 2)),
           "quick": Study("quick", "standard", (0, 1), READINGS)}


def study(fidelity: str) -> Study:
    """The robustness study of the campaign at ``fidelity`` (a clear error where it has none)."""
    if fidelity not in STUDIES:
        raise ValueError(f"fidelity = {fidelity!r} has no robustness study; allowed: {', '.join(STUDIES)}")
    return STUDIES[fidelity]


def gaps(factor: str, fidelity: str = "standard", seeds=(0,), **overrides) -> list:
    """The runs of ``GAPS[factor]`` at the fixed values of Table 1's sweep of ``factor``."""
    return campaign.sweep(GAP_SWEEPS, factor, fidelity, seeds, overrides)


def every_level(factor: str, fidelity: str = "standard", seeds=(0,)) -> list:
    """The sweep of ``factor`` on both grids, Table 1's levels and ``GAPS``, by level (Table 1's
    alone for a fidelity without a study)."""
    runs = campaign.single_factor(factor, fidelity, seeds)
    runs += gaps(factor, fidelity, seeds) if fidelity in STUDIES else []
    column = tables.FACTOR_COLUMNS[factor]
    return sorted(runs, key=lambda r: (getattr(r, column), r.seed))


def finer_runs(fidelity: str) -> list:
    """The sweep of the study's ``finer_factor`` at its ``finer`` preset and seeds."""
    s = study(fidelity)
    return campaign.single_factor(s.finer_factor, s.finer, s.finer_seeds)


def reading_runs(fidelity: str) -> dict:
    """name → the L16 design's runs under that reading (``Study.reading_seeds``)."""
    s = study(fidelity)
    return {name: campaign.orthogonal(fidelity, s.reading_seeds, **ov) for name, ov in s.readings.items()}


def runs(fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> list:
    """Every run of the study (the gaps with the campaign's ``seeds``), without repeats;
    none for a fidelity without a study."""
    if fidelity not in STUDIES:
        return []
    out = [r for f in GAPS for r in gaps(f, fidelity, seeds)] + finer_runs(fidelity)
    out += [r for rs in reading_runs(fidelity).values() for r in rs]
    return list(dict.fromkeys(out))


def sweeps(fidelity: str, seeds) -> dict:
    """(reading of t, factor) → ``tables.efficiencies`` of ``every_level``'s sweep (cached runs)."""
    found = {}
    for f in GAPS:
        rs = every_level(f, fidelity, seeds)
        data = campaign.load(rs)
        for reading in T_READINGS:
            found[reading, f] = tables.efficiencies(rs, data, reading)
    return found


def finer_table(fidelity: str, seeds, reading: str = T_READINGS[0]) -> pd.DataFrame:
    """Figure A3's data: per level of the finer sweep and cut size, η's mean and sd (%/s)
    over the seeds with an η (``seeds``) at the campaign's preset and at the finer one, how
    many runs did not finish at each (η undefined), how many ended pegged (η over the
    particles that left) and the largest pegged share of the fed mass (%), the ratio finer /
    campaign of the means and their difference in its standard error (finer − campaign over
    √(sd²/n + sd²/n) of the two presets' seeds with an η)."""
    s = study(fidelity)
    rows = []
    for preset, rs in ((fidelity, campaign.single_factor(s.finer_factor, fidelity, seeds)),
                       (s.finer, finer_runs(fidelity))):
        table = tables.sweep_table(tables.efficiencies(rs, campaign.load(rs), reading), s.finer_factor)
        for c in CUT_SIZES:
            e = tables.eta_column(c)
            rows += [{"preset": preset, "level": float(x), "cut_size_mm": round(c * 1e3, 3), "eta": row[e],
                      "eta_sd": row[f"{e}_sd"], "seeds": int(row.seeds - row.unfinished),
                      "unfinished": int(row.unfinished), "pegged": int(row.pegged),
                      "retained_pct_max": row.retained_pct_max} for x, row in table.iterrows()]
    wide = pd.DataFrame(rows).pivot(index=["level", "cut_size_mm"], columns="preset")
    wide.columns = [f"{a}_{b}" for a, b in wide.columns]
    wide["ratio"] = wide[f"eta_{s.finer}"] / wide[f"eta_{fidelity}"]
    se = sum(wide[f"eta_sd_{p}"] ** 2 / wide[f"seeds_{p}"] for p in (s.finer, fidelity)) ** 0.5
    wide["difference_se"] = (wide[f"eta_{s.finer}"] - wide[f"eta_{fidelity}"]) / se
    return wide.reset_index().rename(columns={"level": tables.FACTOR_COLUMNS[s.finer_factor]})


def finer_peaks(fidelity: str, seeds, reading: str = T_READINGS[0]) -> pd.DataFrame:
    """The finer sweep's peak beside the campaign's (``findings.peak_row`` on Table 1's grid
    of the finer factor at each preset), indexed by preset and cut size (mm)."""
    s = study(fidelity)
    rows = []
    for preset, rs in ((fidelity, campaign.single_factor(s.finer_factor, fidelity, seeds)),
                       (s.finer, finer_runs(fidelity))):
        eff = tables.efficiencies(rs, campaign.load(rs), reading)
        rows += [{"preset": preset, **findings.peak_row(s.finer_factor, eff, c)} for c in CUT_SIZES]
    return pd.DataFrame(rows).set_index(["preset", "cut_size_mm"])


def campaign_row_needed(fidelity: str, seeds) -> bool:
    """Whether the readings' table ends with ``CAMPAIGN_ROW``: the campaign's ``seeds`` are
    not the study's ``reading_seeds``."""
    return tuple(seeds) != tuple(study(fidelity).reading_seeds)


def readings_caption(fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> str:
    """What ``readings_table(fidelity, seeds)`` holds, in a sentence."""
    names = lambda ss: ", ".join(map(str, ss))  # noqa: E731
    s = study(fidelity)
    text = f"The L16 design at the {fidelity} fidelity under each reading, seeds {names(s.reading_seeds)}"
    if campaign_row_needed(fidelity, seeds):
        text += f", and last the default reading with the campaign's seeds {names(seeds)} (Table 4's design)"
    return text + "; t of Eq. 10: residence"


def readings_table(fidelity: str, seeds=campaign.DEFAULT_SEEDS, reading: str = T_READINGS[0]) -> pd.DataFrame:
    """Per reading of ``Study.readings`` and cut size: the L16 optimum, its setting and the
    factor order (``findings.orthogonal_summary`` over ``Study.reading_seeds``, with the
    shares of bootstrap resamples that agree where they are several) and whether each
    matches the default reading's; where the campaign's ``seeds`` are others, then the
    default reading with those (``CAMPAIGN_ROW``), which shows how far the reading seeds'
    optimum is from the campaign's. From the shipped runs."""
    rows = []
    designs = dict(reading_runs(fidelity))
    if campaign_row_needed(fidelity, seeds):
        designs[CAMPAIGN_ROW] = campaign.orthogonal(fidelity, seeds)
    for name, rs in designs.items():
        eff = tables.efficiencies(rs, campaign.load(rs), reading)
        rows += [{"reading": name, **findings.orthogonal_summary(eff, c)} for c in CUT_SIZES]
    out = pd.DataFrame(rows)
    default = out[out.reading == next(iter(study(fidelity).readings))].set_index("cut_size_mm")
    out["same_optimum"] = out.optimum.to_numpy() == default.optimum.reindex(out.cut_size_mm).to_numpy()
    out["same_order"] = out.order.to_numpy() == default.order.reindex(out.cut_size_mm).to_numpy()
    keep = ["reading", "cut_size_mm", "seeds", "optimum", "setting", "order", "eta_min", "eta_max",
            "same_optimum", "same_order", "optimum_share_pct", "order_share_pct"]
    return out[keep].set_index(["reading", "cut_size_mm"])
