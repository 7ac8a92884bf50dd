"""The cross-code check: Table 1's three single-factor sweeps computed by this engine and by
LIGGGHTS on the same scenes, cached per run, and compared condition by condition.

The scenes: the ``standard`` preset with spheres for clumps (LIGGGHTS takes spheres) and one
time step for every condition, ``DT_FRACTION`` of the Rayleigh time (the preset's 0.2 is too
coarse for the spheres' fastest impact at every swept setting: the scene refuses it).
This engine's runs are ordinary campaign runs (``dem.study.campaign``, keyed by MODEL_VERSION,
cached in data/runs/standard/); LIGGGHTS' are cached as data/runs/liggghts/<key>.nc, the key
hashing the scene, the seed, LIGGGHTS' version, the deck's facets and prism and the model's
keywords (not MODEL_VERSION: LIGGGHTS' results do not change with it). A LIGGGHTS run is computed in
build/liggghts/<key>/ by the process holding the run's lock (``campaign``'s), written
atomically, and its folder removed: a killed campaign resumes with the runs not yet written.
The runs are declared in one table, ``RUN_SETS``: each set's purpose, conditions, variants
(this engine's wires, LIGGGHTS' prisms and model keywords) and seeds.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from dem.banana import liggghts as screen_liggghts
from dem.banana.presets import banana_screen
from dem.banana.sieving import CUT_SIZES, UNDERSIZE, efficiency, mean_residence
from dem.core import liggghts
from dem.core.io import write_run
from dem.core.kernels.records import ON_SCREEN
from dem.core.provenance import described, digest
from dem.paths import ROOT
from dem.study import campaign

#: the time step of every cross-code scene, as a fraction of the Rayleigh time
DT_FRACTION = 0.16
OVERRIDES = dict(spheres_only=True, dt_fraction=DT_FRACTION)
FIDELITY = "standard"
#: the centre of the sweeps (the one condition all three share), and the condition computed
#: right after it: the highest frequency, where the codes are most likely to part
CENTRE = (20.0, 2.0, 45.0)
NEXT = (40.0, 2.0, 45.0)
#: the LIGGGHTS that computes (and whose version keys) the shipped runs: Debian's package
VERSION = "LIGGGHTS-PUBLIC 3.8.0"
#: its name in figures and tables
CODE = "LIGGGHTS " + VERSION.split()[-1].rsplit(".", 1)[0]
LIGGGHTS_RUNS = campaign.RUNS / "liggghts"
#: the campaign's wires: LIGGGHTS' prisms' face count, and the two fits of the facet bracket
FACETS, PRISMS = screen_liggghts.FACETS, screen_liggghts.PRISMS
WORK = ROOT / "build" / "liggghts"
#: size classes (m) of the passage table: edges of d_v
SIZE_EDGES = (0.3e-3, 0.5e-3, 0.6e-3, 0.7e-3, 0.8e-3, 1.0e-3, 1.4e-3)


@dataclass(frozen=True)
class LiggghtsRun:
    """One LIGGGHTS run: a condition, a seed, the deck's prisms (``dem.banana.liggghts``) and
    the contact model's keywords (none: LIGGGHTS' defaults)."""

    frequency_hz: float
    amplitude_mm: float
    angle_deg: float
    seed: int = 0
    facets: int = FACETS
    prism: str = "circumscribed"
    version: str = VERSION
    keywords: str = ""

    def scene(self):
        return banana_screen(self.frequency_hz, self.amplitude_mm, self.angle_deg, fidelity=FIDELITY,
                             seed=self.seed, **OVERRIDES)

    @property
    def key(self) -> str:
        """sha256 over the scene, the seed, LIGGGHTS' version and the deck (first 16 hex)."""
        return _key_of(self)

    def path(self, root: Path = LIGGGHTS_RUNS) -> Path:
        return Path(root) / f"{self.key}.nc"


@lru_cache(maxsize=None)
def _key_of(run: LiggghtsRun) -> str:
    key = {"scene": described(run.scene().to_dict()), "seed": run.seed,
           "code": f"LIGGGHTS {run.version}", "facets": run.facets, "prism": run.prism}
    if run.keywords:                       # the default model's keys stay as they were
        key["keywords"] = run.keywords
    return digest(key)[:16]


@dataclass(frozen=True)
class Variant:
    """How a run set computes its conditions: ``code`` "engine" (this engine's round wires,
    ``prism`` "cylinder") or "liggghts" on ``facets``-faced prisms ``prism`` (circumscribed
    about the wires or inscribed in them) with the contact model's ``keywords`` (none: its
    defaults)."""

    code: str = "liggghts"
    facets: int | None = FACETS
    prism: str = "circumscribed"
    keywords: str = ""

    def run(self, c: tuple, seed: int):
        """The run of condition ``c`` (Hz, mm, °) with ``seed``: a campaign RunSpec or a LiggghtsRun."""
        if self.code == "engine":
            return campaign.spec(*c, FIDELITY, seed, **OVERRIDES)
        return LiggghtsRun(*c, seed, facets=self.facets, prism=self.prism, keywords=self.keywords)

    def __str__(self) -> str:
        if self.code == "engine":
            return "this engine's round wires"
        return f"{self.facets}-faced {self.prism} prisms" + (f", `{self.keywords}`" if self.keywords else "")


#: this engine's wires, and LIGGGHTS' campaign deck (its defaults) and the prisms inscribed in it
ROUND_WIRES = Variant("engine", None, "cylinder")
DECK, INSCRIBED = Variant(), Variant(prism="inscribed")


@dataclass(frozen=True)
class RunSet:
    """A set of cross-code runs: each of ``conditions`` (Hz, mm, °) in each of ``variants``
    with each of ``seeds``; ``purpose`` says why."""

    name: str
    purpose: str
    conditions: tuple
    variants: tuple
    seeds: tuple

    def runs(self, seeds=None) -> list:
        """Its runs (with ``seeds`` instead of its own), seed by seed, condition by condition,
        variant by variant."""
        return [v.run(c, s) for s in (self.seeds if seeds is None else seeds) for c in self.conditions
                for v in self.variants]


def _swept() -> tuple:
    """The 18 distinct (frequency Hz, amplitude mm, angle °) of the three sweeps, the centre
    first, then ``NEXT``."""
    found = []
    for factor, (levels, f, a, ang) in campaign.SWEEPS.items():
        for x in levels:
            vals = {"frequency": f, "amplitude": a, "angle": ang, factor: x}
            found.append((vals["frequency"], vals["amplitude"], vals["angle"]))
    found = list(dict.fromkeys(found))
    return tuple([CENTRE, NEXT] + [c for c in found if c not in (CENTRE, NEXT)])


#: every cross-code run, set by set (``run_set`` finds one by name). "bracket": every setting but
#: the lowest frequency, where this engine's runs peg (the centre, ``NEXT`` and the lowest
#: amplitude first, computed first). "replicated" and "finer": 4 mm, where with the centre's
#: pooled sd this engine's η at 0.7 mm lay 2.8 noise units outside the 8-faced bracket, and E
#: and a size class's passage lay beyond noise outside it. "friction": every setting where
#: LIGGGHTS' mean residence exceeds this engine's by more than 2 of their noise units with no
#: facet to explain it (the lowest amplitude and every angle but 45°), with each of the model
#: keywords that move its friction law across this engine's (``tests/test_liggghts.py``):
#: ``tangential_damping off`` (friction impulse nearer Coulomb's, e unchanged) and ``limitForce
#: on`` (no pull at a contact's end, so a restitution above e); "friction-both": the two where
#: the codes part most, the lowest amplitude and the flattest angle
RUN_SETS = (
    RunSet("engine", "Table 1's three sweeps, this engine", _swept(), (ROUND_WIRES,), (0, 1, 2)),
    RunSet("liggghts", "the same in LIGGGHTS", _swept(), (DECK,), (0,)),
    RunSet("centre", "LIGGGHTS' seed noise at the centre of the sweeps", (CENTRE,), (DECK,), (0, 1, 2)),
    RunSet("bracket", "the facet bracket: prisms inscribed in the wires and circumscribed about them "
           "bracket this engine's cylinders", tuple(dict.fromkeys(
               c for c in [CENTRE, NEXT, (20.0, 1.5, 45.0), *_swept()] if c[0] != 15.0)), (DECK, INSCRIBED), (0,)),
    RunSet("replicated", "the bracket's own noise where this engine lay outside it", ((20.0, 4.0, 45.0),),
           (DECK, INSCRIBED), (0, 1, 2)),
    RunSet("finer", "prisms nearer the cylinders there", ((20.0, 4.0, 45.0),),
           (Variant(facets=16), Variant(facets=16, prism="inscribed")), (0, 1, 2)),
    RunSet("friction", "LIGGGHTS' friction law where the codes' residence times part beyond noise",
           ((20.0, 1.5, 45.0), (20.0, 2.0, 25.0), (20.0, 2.0, 30.0), (20.0, 2.0, 35.0), (20.0, 2.0, 40.0),
            (20.0, 2.0, 50.0), (20.0, 2.0, 55.0)),
           (Variant(keywords="tangential_damping off"), Variant(keywords="limitForce on")), (0,)),
    RunSet("friction-both", "both keywords where the codes part most", ((20.0, 1.5, 45.0), (20.0, 2.0, 25.0)),
           (Variant(keywords="limitForce on tangential_damping off"),), (0,)),
)


def run_set(name: str) -> RunSet:
    """The run set of ``RUN_SETS`` named ``name``."""
    for found in RUN_SETS:
        if found.name == name:
            return found
    raise KeyError(f"no cross-code run set {name!r}; allowed: {', '.join(s.name for s in RUN_SETS)}")


def conditions() -> list:
    """The 18 distinct (frequency Hz, amplitude mm, angle °) of the three sweeps, the centre
    first, then ``NEXT``."""
    return list(run_set("engine").conditions)


def engine_runs(seeds=None) -> list:
    """This engine's campaign runs of every condition (with ``seeds`` instead of its set's)."""
    return run_set("engine").runs(seeds)


def seeds_of(c: tuple, variant: Variant) -> tuple:
    """Every seed the run sets compute condition ``c`` with in ``variant``."""
    return tuple(sorted({s for rs in RUN_SETS if c in rs.conditions and variant in rs.variants for s in rs.seeds}))


def liggghts_runs(seeds=None) -> list:
    """LIGGGHTS' runs on the campaign's deck: every run set's (the "liggghts" set with ``seeds``
    instead of its own); by seed, then in the order of ``conditions`` (the order they are
    computed in)."""
    order = {c: i for i, c in enumerate(conditions())}
    runs = {DECK.run(c, s) for rs in RUN_SETS if DECK in rs.variants for c in rs.conditions
            for s in (seeds if seeds is not None and rs.name == "liggghts" else rs.seeds)}
    return sorted(runs, key=lambda r: (r.seed, order[condition(r)]))


def bracket_decks() -> list:
    """The facet bracket: (condition, facets) wherever a run set computes inscribed prisms, in
    the table's order."""
    return list(dict.fromkeys((c, v.facets) for rs in RUN_SETS for v in rs.variants if v.prism == "inscribed"
                              for c in rs.conditions))


def bracket_seeds(c: tuple, facets: int) -> tuple:
    """The seeds LIGGGHTS computes at condition ``c`` on both ``facets``-faced prisms."""
    return tuple(sorted(set.intersection(*(set(seeds_of(c, Variant(facets=facets, prism=p))) for p in PRISMS))))


def bracket_runs() -> list:
    """The facet bracket's runs: at each of ``bracket_decks`` with its ``bracket_seeds``, on
    prisms circumscribed about the wires (the campaign's) and inscribed in them, which bracket
    this engine's analytic cylinders. Condition by condition, seed by seed."""
    return [LiggghtsRun(*c, s, facets=f, prism=p) for c, f in bracket_decks() for s in bracket_seeds(c, f)
            for p in PRISMS]


def _friction_sets() -> list:
    """The run sets that change LIGGGHTS' contact model (the friction check)."""
    return [rs for rs in RUN_SETS if any(v.keywords for v in rs.variants)]


def friction_runs() -> list:
    """The friction check's runs: LIGGGHTS with the model keywords of its run sets."""
    return [r for rs in _friction_sets() for r in rs.runs()]


def campaign_runs(seeds=None) -> list:
    """What ``make crosscode`` computes in LIGGGHTS, in order: ``bracket_runs``,
    ``friction_runs``, then the rest of ``liggghts_runs`` (``seeds``: the "liggghts" set's)."""
    first = bracket_runs() + friction_runs()
    return first + [r for r in liggghts_runs(seeds) if r not in first]


def ensure_liggghts(runs, root: Path = LIGGGHTS_RUNS, nice: int = 19, keep: bool = False,
                    progress=print) -> list:
    """Compute the LIGGGHTS runs not cached under ``root``, one at a time at niceness ``nice``,
    each written atomically once finished (its folder in build/liggghts/ removed unless
    ``keep``); a run another process holds is skipped. Returns the paths cached now."""
    done = []
    installed = liggghts.installed_version()
    for run in runs:
        if run.version != installed:
            raise RuntimeError(f"LiggghtsRun.version = {run.version!r}, but the installed LIGGGHTS is "
                               f"{installed!r}: its runs would be keyed as another version's")
        path = run.path(root)
        if _cached(path):
            done.append(path)
            continue
        fd = campaign.try_lock(path)
        if fd is None:
            continue
        try:
            if not _cached(path):
                work = WORK / run.key
                shutil.rmtree(work, ignore_errors=True)
                progress(f"LIGGGHTS {run}: computing in {work}")
                ds = screen_liggghts.run(run.scene(), work, run.facets, run.prism, nice=nice,
                                         keywords=run.keywords)
                write_run(ds, path)
                if not keep:
                    shutil.rmtree(work, ignore_errors=True)
                progress(f"LIGGGHTS {run}: {path} ({ds.attrs['wall_seconds']:.0f} s wall, "
                         f"{ds.attrs['cpu_seconds']:.0f} s CPU)")
            done.append(path)
        finally:
            campaign.unlock(path, fd)
    return done


def _cached(path: Path) -> bool:
    try:
        campaign.read_whole(path)
        return True
    except (FileNotFoundError, campaign.DamagedRunError):
        return False


def sweep_runs(factor: str, code: str) -> list:
    """The runs of Table 1's sweep of ``factor`` in ``code`` ("engine" or "liggghts"): every
    level with every seed the run sets give it on that code's wires (``ROUND_WIRES``, ``DECK``)."""
    levels, f, a, ang = campaign.SWEEPS[factor]
    wires = ROUND_WIRES if code == "engine" else DECK
    out = []
    for x in levels:
        vals = {"frequency": f, "amplitude": a, "angle": ang, factor: x}
        c = (vals["frequency"], vals["amplitude"], vals["angle"])
        out += [wires.run(c, s) for s in seeds_of(c, wires)]
    return out


def shipped(runs, root=None) -> dict:
    """{run: dataset} of the ``runs`` whose files are there (LiggghtsRun or campaign RunSpec)."""
    out = {}
    for run in runs:
        path = run.path(root) if root is not None else run.path()
        if _cached(path):
            out[run] = campaign.read_whole(path)
    return out


def summary(ds) -> dict:
    """What the cross-code table compares of one run: η (%/s) at both cut sizes, the mean
    residence time t (s), E = η t (%) at both cut sizes (Eq. 10's numerator: the fines' share
    in the undersize less the coarse's), the undersize share (% of the fed mass) and the
    passage (% of each size class's mass in the undersize)."""
    under = ds["fate"].values == UNDERSIZE
    mass, d = ds["mass"].values, ds["diameter"].values.astype(float)
    row = {f"eta_{c * 1e3:g}": efficiency(ds, c) for c in CUT_SIZES}
    row["residence_s"] = float(ds["sieving_time"].sel(reading="residence"))
    row.update({f"E_{c * 1e3:g}": row[f"eta_{c * 1e3:g}"] * row["residence_s"] for c in CUT_SIZES})
    row["undersize_pct"] = 100.0 * mass[under].sum() / mass.sum()
    for lo, hi in zip(SIZE_EDGES[:-1], SIZE_EDGES[1:]):
        cls = (d >= lo) & (d < hi)
        row[f"pass_{lo * 1e3:g}-{hi * 1e3:g}"] = 100.0 * mass[cls & under].sum() / mass[cls].sum() \
            if cls.any() else np.nan
    return row


def table(engine: dict, other: dict) -> pd.DataFrame:
    """Per condition and quantity: each code's mean over its seeds, seed sd and count, and the
    difference in units of the noise, (L − E) / √(sd_E² + sd_L²) with each sd the condition's
    own where it has two seeds or more, else the pooled sd of that code over all conditions,
    else (a code without any replicate yet) the other code's: the two codes simulate the same
    random feed, so their seed noise is alike."""
    rows = []
    for code, runs in (("engine", engine), ("liggghts", other)):
        for run, ds in runs.items():
            rows.append({"code": code, "frequency_hz": run.frequency_hz, "amplitude_mm": run.amplitude_mm,
                         "angle_deg": run.angle_deg, "seed": run.seed, **summary(ds)})
    cols = ["frequency_hz", "amplitude_mm", "angle_deg"]
    if not rows:
        return pd.DataFrame(columns=cols + ["quantity", "difference_in_noise"])
    long = pd.DataFrame(rows).melt(id_vars=["code", *cols, "seed"], var_name="quantity")
    stats = long.groupby(["code", *cols, "quantity"])["value"].agg(["mean", "std", "count"]).reset_index()
    pooled = stats.groupby(["code", "quantity"])["std"].apply(
        lambda s: float(np.sqrt(np.mean(s.dropna() ** 2))) if s.notna().any() else np.nan)
    wide = stats.pivot_table(index=[*cols, "quantity"], columns="code", values=["mean", "std", "count"])
    wide.columns = [f"{a}_{b}" for a, b in wide.columns]
    wide = wide.reset_index()
    codes = ("engine", "liggghts")
    for code in codes:
        for k in ("mean", "std", "count"):
            if f"{k}_{code}" not in wide:
                wide[f"{k}_{code}"] = np.nan
    for code, other_code in zip(codes, codes[::-1]):
        def noise(r):
            if r[f"count_{code}"] >= 2:
                return r[f"std_{code}"]
            own = pooled.get((code, r["quantity"]), np.nan)
            return own if np.isfinite(own) else pooled.get((other_code, r["quantity"]), np.nan)
        wide[f"noise_{code}"] = wide.apply(noise, axis=1)
    wide["difference_in_noise"] = (wide["mean_liggghts"] - wide["mean_engine"]) / np.sqrt(
        wide["noise_engine"] ** 2 + wide["noise_liggghts"] ** 2)
    order = {c: i for i, c in enumerate(conditions())}
    wide["_o"] = [order.get(tuple(x), 99) for x in wide[cols].itertuples(index=False)]
    return wide.sort_values(["_o", "quantity"]).drop(columns="_o").reset_index(drop=True)


def condition(run) -> tuple:
    """A run's (frequency Hz, amplitude mm, angle °), either code's."""
    return run.frequency_hz, run.amplitude_mm, run.angle_deg


def label(c: tuple) -> str:
    """The ``condition`` column of the bracket and friction tables for condition ``c``."""
    return "{:g} Hz, {:g} mm, {:g}°".format(*c)


def _from_centre(c: tuple) -> str:
    """Condition ``c`` in short: "the centre", else its settings that differ from the centre's
    (e.g. "4 mm")."""
    if c == CENTRE:
        return "the centre"
    return ", ".join(f"{x:g}{unit}" for x, x0, unit in zip(c, CENTRE, (" Hz", " mm", "°")) if x != x0)


def _conditions_text(cs: tuple) -> str:
    """A run set's conditions in words: the sweeps' settings, those but a few, or each one."""
    swept = conditions()
    rest = [c for c in swept if c not in cs]
    if set(cs) <= set(swept) and len(rest) < len(cs):
        return f"the sweeps' {len(swept)}" + (f" but {'; '.join(map(label, rest))}" if rest else "")
    return "; ".join(map(label, cs))


def run_sets_table() -> pd.DataFrame:
    """``RUN_SETS`` as a table, by name: purpose, conditions, variants, seeds and runs (their count)."""
    rows = {rs.name: {"purpose": rs.purpose, "conditions": _conditions_text(rs.conditions),
                      "variants": "; ".join(map(str, rs.variants)) if rs.variants[0].code == "engine"
                      else f"{CODE}: " + "; ".join(map(str, rs.variants)),
                      "seeds": " ".join(map(str, rs.seeds)), "runs": len(rs.runs())} for rs in RUN_SETS}
    return pd.DataFrame(rows).T.rename_axis("run set")


def bracket(engine: dict, other: dict, tab: pd.DataFrame | None = None) -> pd.DataFrame:
    """The facet bracket at each of ``bracket_decks``: per condition, facet count and quantity
    of ``summary``, this engine's cylinders (the mean over its shipped seeds) and LIGGGHTS'
    circumscribed and inscribed prisms (each the mean over the shipped runs of its
    ``bracket_seeds``; the fewer counted in ``liggghts_seeds``), and whether the engine lies
    between the two prisms (``inside``; NaN where a side is missing). With the cross-code ``tab`` (``table``), also
    ``outside_in_noise``: 0 inside, else how far the engine lies from the nearer prism in units
    of √(noise_E² + noise_P²), noise_E the engine's from ``tab`` and noise_P the sd over that
    prism's seeds where it has two or more, else LIGGGHTS' noise from ``tab``."""
    rows = []
    for c, facets in bracket_decks():
        ours = pd.DataFrame([summary(ds) for r, ds in engine.items() if condition(r) == c])
        prisms = {p: pd.DataFrame([summary(other[r]) for r in (LiggghtsRun(*c, s, facets, p) for s in bracket_seeds(c, facets))
                                   if r in other]) for p in PRISMS}
        if ours.empty and all(f.empty for f in prisms.values()):
            continue
        sides = {"engine": ours, **prisms}
        frame = pd.DataFrame({k: f.mean() for k, f in sides.items() if not f.empty}).reindex(columns=list(sides))
        lo, hi = frame[list(PRISMS)].min(axis=1), frame[list(PRISMS)].max(axis=1)
        inside = ((frame.engine >= lo) & (frame.engine <= hi)).astype(object)
        inside[frame.isna().any(axis=1)] = np.nan
        frame["inside"] = inside
        if tab is not None:
            row = tab[(tab.frequency_hz == c[0]) & (tab.amplitude_mm == c[1]) & (tab.angle_deg == c[2])]
            row = row.set_index("quantity").reindex(frame.index)
            own = {p: f.std() if len(f) >= 2 else row.noise_liggghts for p, f in prisms.items()}
            apart = pd.DataFrame({p: (frame.engine - frame[p]).abs() / np.sqrt(row.noise_engine ** 2 + own[p] ** 2)
                                  for p in PRISMS})
            frame["outside_in_noise"] = apart.min(axis=1, skipna=False).mask(frame.inside.eq(True), 0.0)
        frame.insert(0, "liggghts_seeds", min(len(f) for f in prisms.values()))
        frame.insert(0, "facets", facets)
        frame.insert(0, "engine_seeds", len(ours))
        frame.insert(0, "condition", label(c))
        rows.append(frame.rename_axis("quantity").reset_index())
    cols = ["condition", "facets", "quantity", "engine_seeds", "liggghts_seeds", "engine", "circumscribed", "inscribed",
            "inside"] + ["outside_in_noise"] * (tab is not None)
    return pd.concat(rows, ignore_index=True)[cols] if rows else pd.DataFrame(columns=cols)


def left_on_screen(engine: dict, other: dict) -> pd.DataFrame:
    """At each condition where a run of either code did not finish (it reached its time limit
    before 99 % of the fed mass was off the screen: pegged, or unfinished), what every shipped run
    there left on the screen at its end: per code and seed, their count, their share of the
    fed mass (%), their diameters (mm), the diameters (mm) that theory says peg on that code's
    wires (``dem.banana.liggghts.locking_diameters``: round wires here, circumscribed prisms
    there), how many of those left lie in that range (``pegging``) and their share of the fed
    mass (%, ``pegging_mass_pct``): above 1 − left_fraction of it, they alone keep the run
    from finishing."""
    stuck = {condition(r) for runs in (engine, other) for r, ds in runs.items() if not ds.attrs["finished"]}
    rows = []
    for code, runs, wires in (("engine", engine, "round"), ("liggghts", other, "circumscribed")):
        for run, ds in runs.items():
            if condition(run) not in stuck:
                continue
            left = ds["fate"].values == ON_SCREEN
            scene = run.scene()
            lo, hi = screen_liggghts.locking_diameters(scene.screen, scene.interaction("sand", "steel").friction, wires)
            d = ds["diameter"].values[left] * 1e3
            m = ds["mass"].values[left]
            in_range = (d > lo * 1e3) & (d < hi * 1e3)
            rows.append({"code": code, "frequency_hz": run.frequency_hz, "amplitude_mm": run.amplitude_mm,
                         "angle_deg": run.angle_deg, "seed": run.seed, "left": int(left.sum()),
                         "mass_pct": 100.0 * m.sum() / ds["mass"].values.sum(),
                         "d_min_mm": d.min() if d.size else np.nan, "d_max_mm": d.max() if d.size else np.nan,
                         "finished": bool(ds.attrs["finished"]), "pegging_d_mm": f"{lo * 1e3:.3g}–{hi * 1e3:.3g}",
                         "pegging": int(in_range.sum()),
                         "pegging_mass_pct": 100.0 * m[in_range].sum() / ds["mass"].values.sum()})
    return pd.DataFrame(rows)


def unpegged_residence(ds, pegging_max: float) -> float:
    """The mass-weighted mean time (s) from first contact with the deck to leaving the screen of
    a run's particles coarser than ``pegging_max`` (m), which peg on no wires; one still on the
    screen counts to the run's end."""
    return mean_residence(ds["mass"].values, ds["landing_time"].values, ds["exit_time"].values,
                          float(ds["time"][-1]), ds["diameter"].values.astype(float) > pegging_max)


def friction_check(engine: dict, other: dict) -> pd.DataFrame:
    """At each condition of the friction check's run sets (``friction_runs``), per shipped run there (this engine's seeds; LIGGGHTS' with its
    default model on the prisms it was run on and with the keywords of ``friction_runs``): the
    residence of the particles too coarse to peg on either code's wires
    (``unpegged_residence`` above the round wires' locking range, which holds the prisms'), in
    s and against this engine's mean there in units of its seed sd (``in_engine_sd``)."""
    frames = []
    keywords = [v.keywords for rs in _friction_sets() for v in rs.variants]
    for c in dict.fromkeys(c for rs in _friction_sets() for c in rs.conditions):
        scene = LiggghtsRun(*c).scene()
        cap = screen_liggghts.locking_diameters(scene.screen, scene.interaction("sand", "steel").friction, "round")[1]
        rows = [{"code": "engine", "prism": "cylinder", "keywords": "", "seed": r.seed,
                 "residence_s": unpegged_residence(ds, cap)} for r, ds in engine.items() if condition(r) == c]
        rows += [{"code": CODE, "prism": r.prism, "keywords": r.keywords or "(default)", "seed": r.seed,
                  "residence_s": unpegged_residence(ds, cap)} for r, ds in other.items() if condition(r) == c]
        frame = pd.DataFrame(rows, columns=["code", "prism", "keywords", "seed", "residence_s"])
        rank = {k: i for i, k in enumerate(["", "(default)", *keywords])}   # this engine first
        frame = (frame.assign(_r=frame.keywords.map(rank)).sort_values(["_r", "prism", "seed"], kind="stable")
                 .drop(columns="_r").reset_index(drop=True))
        ours = frame.residence_s[frame.code == "engine"]
        frame["in_engine_sd"] = (frame.residence_s - ours.mean()) / ours.std(ddof=1)
        frame.insert(0, "condition", label(c))
        frame.insert(5, "d_above_mm", cap * 1e3)
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def method_note(reading: str) -> str:
    """How the cross-code runs were made, for the line under a figure's title."""
    def seeds(ss):
        return ", ".join(map(str, ss))
    base = run_set("liggghts").seeds
    more = [f"{_from_centre(c)} {seeds(seeds_of(c, DECK))}" for c in conditions() if seeds_of(c, DECK) != base]
    return (f"{FIDELITY} fidelity, spheres, dt = {DT_FRACTION:g} T_R; this engine seeds {seeds(run_set('engine').seeds)}, "
            f"{CODE} seed {seeds(base)} ({'; '.join(more)}), its wires {FACETS}-faced "
            f"circumscribed prisms; t of Eq. 10: {reading}")


def beyond_noise(tab: pd.DataFrame, sigmas: float = 2.0) -> pd.DataFrame:
    """The rows of a ``table`` where the codes differ by more than ``sigmas`` noise units."""
    return tab[np.abs(tab["difference_in_noise"]) > sigmas]


def missing(engine: dict, other: dict) -> pd.DataFrame:
    """Per condition: the seeds each code has shipped and the ones still to compute."""
    want_e, want_l = engine_runs(), liggghts_runs()
    rows = []
    for c in conditions():
        has_e = sorted(r.seed for r in engine if condition(r) == c)
        has_l = sorted(r.seed for r in other if condition(r) == c)
        need_e = sorted(r.seed for r in want_e if condition(r) == c)
        need_l = sorted(r.seed for r in want_l if condition(r) == c)
        rows.append({"frequency_hz": c[0], "amplitude_mm": c[1], "angle_deg": c[2],
                     "engine seeds": " ".join(map(str, has_e)) or "none",
                     "engine to compute": " ".join(str(s) for s in need_e if s not in has_e) or "-",
                     "LIGGGHTS seeds": " ".join(map(str, has_l)) or "none",
                     "LIGGGHTS to compute": " ".join(str(s) for s in need_l if s not in has_l) or "-"})
    return pd.DataFrame(rows)


def bracket_band(brackets: pd.DataFrame, factor: str) -> pd.DataFrame:
    """Figures 9-11's facet bracket: per level of Table 1's sweep of ``factor`` that a
    ``bracket`` table holds (its ``FACETS``-faced prisms) and cut size, LIGGGHTS' η on the
    inscribed and on the circumscribed prisms (%/s) as the band's low and high ends."""
    levels, f, a, ang = campaign.SWEEPS[factor]
    rows = []
    for x in levels:
        vals = {"frequency": f, "amplitude": a, "angle": ang, factor: x}
        c = (vals["frequency"], vals["amplitude"], vals["angle"])
        here = brackets[(brackets.condition == label(c)) & (brackets.facets == FACETS)].set_index("quantity")
        for cut in CUT_SIZES:
            q = f"eta_{cut * 1e3:g}"
            if q in here.index and here.loc[q, list(PRISMS)].notna().all():
                ends = here.loc[q, list(PRISMS)].astype(float)
                rows.append({"level": float(x), "cut_size_mm": round(cut * 1e3, 3), "lo": ends.min(), "hi": ends.max()})
    return pd.DataFrame(rows, columns=["level", "cut_size_mm", "lo", "hi"])
