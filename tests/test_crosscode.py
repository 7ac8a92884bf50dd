"""The cross-code campaign's design: its settings, its scenes' time step, and LIGGGHTS' run keys."""
import math

import numpy as np
import pytest
import xarray as xr
from scipy.stats import norm

from dem.banana.presets import banana_screen
from dem.errors import StepTooLargeError
from dem.banana.sieving import OVERSIZE, UNDERSIZE
from dem.study import campaign, crosscode

#: the family-wise level of the cross-code claims "within noise" over many comparisons
FAMILY_ALPHA = 0.05
#: the cross-code run sets the tests read (``crosscode.RUN_SETS``), and the keywords of the
#: friction check's runs with both
ENGINE, BRACKET, FINER, FRICTION = (crosscode.run_set(n) for n in ("engine", "bracket", "finer", "friction"))
BOTH = crosscode.run_set("friction-both").variants[0].keywords


def test_the_three_sweeps_give_18_distinct_settings_the_centre_first():
    conds = crosscode.conditions()
    swept = {(r.frequency_hz, r.amplitude_mm, r.angle_deg) for f in campaign.SWEEPS for r in campaign.single_factor(f)}
    assert len(conds) == len(set(conds)) == 18 and set(conds) == swept
    assert conds[0] == crosscode.CENTRE
    lg = crosscode.liggghts_runs()
    assert lg[0] == crosscode.LiggghtsRun(*crosscode.CENTRE, 0)
    assert sorted(r.seed for r in lg if (r.frequency_hz, r.amplitude_mm, r.angle_deg) == crosscode.CENTRE) == [0, 1, 2]
    assert len(crosscode.engine_runs()) == 18 * len(ENGINE.seeds)


def test_the_run_sets_declare_every_shipped_run_of_the_campaign_once():
    """Every run of every set of ``RUN_SETS`` is one of this engine's or of ``make crosscode``'s
    LIGGGHTS runs, and each of those is in a set; each one's file is shipped; a set is found by
    its name, and an unknown name is refused with the names allowed."""
    declared = {r for rs in crosscode.RUN_SETS for r in rs.runs()}
    ligg = crosscode.campaign_runs()
    assert len(ligg) == len(set(ligg)) and declared == set(crosscode.engine_runs()) | set(ligg)
    assert all(r.path().exists() for r in declared), [r for r in declared if not r.path().exists()][:2]
    assert [crosscode.run_set(rs.name) for rs in crosscode.RUN_SETS] == list(crosscode.RUN_SETS)
    with pytest.raises(KeyError, match="no cross-code run set 'fricton'; allowed: engine, liggghts, centre"):
        crosscode.run_set("fricton")


def test_the_cross_code_page_lists_the_run_sets_from_the_table():
    from dem.faces.figures import FIGURES, markdown
    page = (FIGURES / "crosscode.md").read_text()
    assert f"<!-- BEGIN crosscode-runs -->\n{markdown(crosscode.run_sets_table())}\n<!-- END" in page
    assert "| finer | prisms nearer the cylinders there | 20 Hz, 4 mm, 45° | LIGGGHTS 3.8: 16-faced" in page


def _rayleigh_step(scene, fraction):
    """``fraction`` of the Rayleigh time T_R = πR√(ρ/G)/(0.1631ν + 0.8766) of the scene's
    smallest sphere (the particles' material: the deck's steel is stiffer), from the formula."""
    sand = next(m for m in scene.materials if m.name == "sand")
    radius = 0.5 * min(float(np.min(p.diameter)) for p in scene.particles)
    return fraction * math.pi * radius * math.sqrt(sand.density / sand.shear_modulus) / (0.1631 * sand.poisson + 0.8766)


def test_every_cross_code_scene_takes_its_time_step_where_the_presets_is_refused():
    """Spheres for clumps lengthen the Rayleigh time but not the fastest impact: the preset's
    0.2 T_R is refused at the centre; at all 18 settings the step is DT_FRACTION of the
    Rayleigh time of the smallest sphere (the standard preset's G, a tenth of Table 1's),
    computed here from the formula, and the same at every setting (one feed, seed 0)."""
    with pytest.raises(StepTooLargeError, match="dt_fraction"):
        banana_screen(*crosscode.CENTRE, fidelity="standard", spheres_only=True)
    scenes = [banana_screen(*c, fidelity="standard", **crosscode.OVERRIDES) for c in crosscode.conditions()]
    for scene in scenes:
        assert scene.materials[0].shear_modulus == pytest.approx(0.1 * 23e6, rel=1e-15)
        assert scene.dt == pytest.approx(_rayleigh_step(scene, crosscode.DT_FRACTION), rel=1e-12)
    assert len({scene.dt for scene in scenes}) == 1, "one time step for every setting"


def test_a_liggghts_key_names_the_version_the_deck_and_the_keywords_not_the_model_version(monkeypatch):
    base = crosscode.LiggghtsRun(*crosscode.CENTRE, 0)
    others = [crosscode.LiggghtsRun(*crosscode.CENTRE, 0, facets=12), crosscode.LiggghtsRun(*crosscode.CENTRE, 0, prism="inscribed"),
              crosscode.LiggghtsRun(*crosscode.CENTRE, 0, version="LIGGGHTS-PUBLIC 3.7.0"),
              crosscode.LiggghtsRun(*crosscode.CENTRE, 1),
              crosscode.LiggghtsRun(*crosscode.CENTRE, 0, keywords="tangential_damping off")]
    assert len({base.key, *(r.key for r in others)}) == 6
    ours = crosscode.engine_runs((0,))[0]
    before = (base.key, ours.key)
    monkeypatch.setattr(campaign, "MODEL_VERSION", "next")
    crosscode._key_of.cache_clear()
    campaign._key_of.cache_clear()
    try:
        assert base.key == before[0] and ours.key != before[1]
    finally:
        crosscode._key_of.cache_clear()
        campaign._key_of.cache_clear()


def _bracket_and_table():
    ours = crosscode.shipped(crosscode.engine_runs())
    tab = crosscode.table(ours, crosscode.shipped(crosscode.liggghts_runs()))
    return crosscode.bracket(ours, crosscode.shipped(crosscode.bracket_runs()), tab), tab


def _from_each_prism(rows):
    """|prism − engine| per quantity and prism of a bracket table's rows at one condition."""
    rows = rows.set_index("quantity")
    return rows[list(crosscode.PRISMS)].sub(rows.engine, axis=0).abs()


def _decided_by_the_deck(found):
    """The rows of a bracket table whose quantity the deck's geometry decides: E at both cut
    sizes, the undersize share and each size class's passage."""
    return found[found.quantity.str.match(r"E_|undersize_pct|pass_")]


def _bonferroni(comparisons: int, alpha: float = FAMILY_ALPHA) -> float:
    """The noise units beyond which one of ``comparisons`` comparisons differs at family-wise
    level ``alpha`` whatever their dependence (Bonferroni, two-sided): z_(1 − alpha/(2n)). The
    table's noise unit is a seed sd, not the smaller sd of a mean: a conservative bound."""
    return float(norm.isf(alpha / (2.0 * comparisons)))


def test_the_facet_bracket_holds_what_the_wires_shape_decides_at_every_bracketed_setting():
    """The shipped runs: at every bracketed setting, E at both cut sizes (Eq. 10's numerator),
    the undersize share and each size class's passage of this engine (the mean over its seeds)
    lie between LIGGGHTS' circumscribed and inscribed 8-faced prisms or outside by no more than
    chance allows for so many comparisons: ``_bonferroni`` of their number (the distance to
    the nearer prism; family-wise 5 %, valid for correlated quantities). Where one
    lies more than 2 noise units outside, the 16-faced prisms (nearer the cylinders) were run
    (``FINER``) and hold every quantity within 2 noise units, each such one nearer this
    engine than the 8-faced, and all of them nearer in sum: what the codes' wires part in is
    their faceting."""
    found, _ = _bracket_and_table()
    deck = _decided_by_the_deck(found)
    coarse, fine = deck[deck.facets == crosscode.FACETS], deck[deck.facets == FINER.variants[0].facets]
    assert coarse.condition.nunique() == len(BRACKET.conditions) and coarse.notna().all().all(), "shipped"
    bound = _bonferroni(len(coarse))
    assert (coarse.outside_in_noise <= bound).all(), coarse[coarse.outside_in_noise > bound]
    missed = {c for c, rows in coarse.groupby("condition") if (rows.outside_in_noise > 2.0).any()}
    assert missed <= {crosscode.label(c) for c in FINER.conditions}, coarse[coarse.outside_in_noise > 2.0]
    assert fine.condition.nunique() == len(FINER.conditions) and fine.notna().all().all(), "shipped"
    assert (fine.outside_in_noise <= 2.0).all(), fine
    for c, rows in fine.groupby("condition"):
        eight = coarse[coarse.condition == c]
        q = eight[eight.outside_in_noise > 2.0].quantity
        assert (_from_each_prism(rows).loc[q].min(axis=1) < _from_each_prism(eight).loc[q].min(axis=1)).all(), (c, q)
        assert rows.outside_in_noise.sum() < eight.outside_in_noise.sum(), (c, rows, eight)


def _parted(tab, quantity, sigmas):
    """The settings (Hz, mm, °) of a cross-code table where ``quantity`` differs beyond
    ``sigmas`` noise units, with the sign of the difference (LIGGGHTS − this engine)."""
    rows = crosscode.beyond_noise(tab[tab.quantity == quantity], sigmas)
    return {tuple(float(x) for x in r[["frequency_hz", "amplitude_mm", "angle_deg"]]): np.sign(r.difference_in_noise)
            for _, r in rows.iterrows()}


def _rescaled_noise(tab, setting, quantity):
    """The noise (seed sd) of this engine's E over LIGGGHTS' t at ``setting``: (σ_E/E)² and
    (σ_t/t)² added (first order), times E/t; the means and noises from the cross-code table."""
    at = tab[(tab[["frequency_hz", "amplitude_mm", "angle_deg"]].apply(tuple, axis=1) == setting)].set_index("quantity")
    e, t = at.loc[quantity.replace("eta_", "E_")], at.loc["residence_s"]
    ratio = e.mean_engine / t.mean_liggghts
    return ratio * math.hypot(e.noise_engine / e.mean_engine, t.noise_liggghts / t.mean_liggghts), at.loc[quantity]


def test_where_this_engines_efficiency_leaves_the_facet_bracket_the_residence_time_moves_it():
    """η = E/t: at every bracketed setting this engine's η (both cut sizes) lies within the
    8-faced bracket or outside by no more than ``_bonferroni`` of the comparisons' number allows.
    Where it lies more than 2 noise units outside, t is the cause: t's difference between the
    codes is beyond noise there (the table's 2 units, LIGGGHTS the longer), t lies more than 2
    noise units outside the bracket, longer in LIGGGHTS on both prisms, and this engine's E over
    LIGGGHTS' t (the prisms' mean) lies within 2 noise units of the bracket, in the unit of that
    rescaled quantity (``_rescaled_noise``: E's and t's noise propagated) and the prisms' η."""
    found, tab = _bracket_and_table()
    found = found[found.facets == crosscode.FACETS]
    eta = found[found.quantity.str.startswith("eta_")]
    assert len(eta) == 2 * len(BRACKET.conditions) and eta.notna().all().all(), "the bracket's runs are shipped"
    assert (eta.outside_in_noise <= _bonferroni(len(eta))).all(), eta
    longer = {c for c, sign in _parted(tab, "residence_s", 2.0).items() if sign > 0}
    for _, row in eta[eta.outside_in_noise > 2.0].iterrows():
        at = found[found.condition == row.condition].set_index("quantity")
        setting = next(c for c in BRACKET.conditions if crosscode.label(c) == row.condition)
        assert setting in longer, row
        t = at.loc["residence_s"]
        assert t.outside_in_noise > 2.0 and (t[list(crosscode.PRISMS)] > t.engine).all(), t
        e = at.loc[row.quantity.replace("eta_", "E_")].engine / t[list(crosscode.PRISMS)].mean()
        noise, theirs = _rescaled_noise(tab, setting, row.quantity)
        unit = math.hypot(noise, theirs.noise_liggghts)
        lo, hi = sorted(at.loc[row.quantity, list(crosscode.PRISMS)])
        assert max(lo - e, e - hi, 0.0) / unit <= 2.0, (row.condition, row.quantity, e, lo, hi, unit)


def test_this_engines_unfinished_cross_code_runs_are_held_by_pegging():
    """Where a shipped run of this engine did not finish (η undefined: less than its
    left_fraction of the fed mass off the screen by its time limit), the spheres it left on
    the screen with a diameter that theory says pegs on round wires (a < d < p√(1+μ²) − w)
    alone hold more than 1 − left_fraction of the fed mass: near-mesh spheres wedged in the
    apertures keep the run from finishing, not a stalled flow."""
    ours = crosscode.shipped(crosscode.engine_runs())
    left = crosscode.left_on_screen(ours, crosscode.shipped(crosscode.liggghts_runs()))
    stuck = left[(left.code == "engine") & ~left.finished]
    assert len(stuck), "the shipped runs hold an unfinished one (the 15 Hz condition)"
    share = 100.0 * (1.0 - next(iter(ours)).scene().setup.left_fraction)
    assert (stuck.pegging_mass_pct > share).all(), stuck


def _pooled_engine_sd(found):
    """This engine's seed sd of the unpegged residence pooled over the friction check's
    settings (√ of the mean variance): the noise of one run of either code (the two simulate
    the same random feed), a steadier estimate than one setting's 3 seeds."""
    ours = found[found.code == "engine"]
    return float(np.sqrt(ours.groupby("condition").residence_s.var(ddof=1).mean()))


def test_the_friction_check_puts_this_engine_between_liggghts_too_dissipative_and_not_enough():
    """At every setting of ``FRICTION`` the spheres that peg on no wires stay
    longer on LIGGGHTS' deck (its default model) than on this engine's, by more than 3 of this
    engine's seed sd (at 1.5 mm on both prisms, so no facet explains it). LIGGGHTS' residence
    falls with its law's dissipation: the default (friction impulse up to about twice
    Coulomb's at Table 1's e) above ``tangential_damping off`` (friction nearer Coulomb's, e
    unchanged) above ``limitForce on`` (no pull at a contact's end: a restitution well above
    e), and both together lower still where they were run; this engine, whose law gives e and
    Coulomb's impulse (``tests/test_liggghts.py``), lies between tangential_damping off and
    limitForce on. Each step of that order is judged in the noise (σ, ``_pooled_engine_sd``):
    over the settings, the mean difference exceeds 2 of its noise units (σ√2/√n between two
    LIGGGHTS runs, σ√(1 + 1/3)/√n against this engine's 3-seed mean), and at no setting is a
    step reversed by more than 2 units of one setting (σ√2, σ√(4/3)); both keywords together
    lie below limitForce on by more than σ√2 × 2 at each setting where they were run."""
    found = crosscode.friction_check(crosscode.shipped(crosscode.engine_runs()),
                                     crosscode.shipped(crosscode.campaign_runs()))
    assert found.condition.nunique() == len(FRICTION.conditions)
    sigma = _pooled_engine_sd(found)
    steps = []
    for condition, rows in found.groupby("condition", sort=False):
        ours = rows[rows.code == "engine"]
        theirs = rows[rows.code != "engine"].set_index(["prism", "keywords"]).residence_s
        assert len(ours) == len(ENGINE.seeds), condition
        assert {v.keywords for v in FRICTION.variants} | {"(default)"} <= set(theirs.index.get_level_values("keywords")), condition
        assert (rows[rows.keywords == "(default)"].in_engine_sd > 3.0).all(), rows
        circ = lambda k: theirs["circumscribed", k]  # noqa: E731
        steps.append([circ("(default)") - circ("tangential_damping off"),
                      circ("tangential_damping off") - ours.residence_s.mean(),
                      ours.residence_s.mean() - circ("limitForce on")])
        if BOTH in theirs.index.get_level_values("keywords"):
            assert circ("limitForce on") - circ(BOTH) > 2.0 * sigma * math.sqrt(2.0), rows
    assert (found.keywords == BOTH).sum() == len(crosscode.run_set("friction-both").conditions)
    steps, unit = np.array(steps), sigma * np.array([math.sqrt(2.0), math.sqrt(4.0 / 3.0), math.sqrt(4.0 / 3.0)])
    assert (steps.mean(axis=0) > 2.0 * unit / math.sqrt(len(steps))).all(), (steps, unit)
    assert (steps > -2.0 * unit).all(), (steps, unit)


def test_the_friction_check_is_run_wherever_the_codes_residence_times_part_beyond_noise():
    """The shipped runs: every setting of the cross-code table whose mean residence differs by
    more than chance allows over its settings (``_bonferroni`` of their number) is
    one of ``FRICTION``, LIGGGHTS' the longer there, so the friction check explains every
    one of them; and every setting of ``FRICTION`` differs beyond the table's 2 noise units
    (``crosscode.beyond_noise``), LIGGGHTS' the longer."""
    tab = crosscode.table(crosscode.shipped(crosscode.engine_runs()), crosscode.shipped(crosscode.liggghts_runs()))
    t = tab[tab.quantity == "residence_s"].dropna(subset=["difference_in_noise"])
    beyond = _parted(tab, "residence_s", _bonferroni(len(t)))
    assert beyond and set(beyond) <= set(FRICTION.conditions) and set(beyond.values()) == {1.0}, beyond
    parted = _parted(tab, "residence_s", 2.0)
    assert all(parted.get(c) == 1.0 for c in FRICTION.conditions), parted


# ------------------------------------------------------------------ known answers on synthetic runs
#: four particles: d_v (mm), mass (kg), fate; each lands at 0 and leaves at ``scale`` × 1, 2, 3, 4 s
SIZES_MM, MASSES, FATES = (0.55, 0.65, 0.75, 1.2), (1.0, 2.0, 3.0, 4.0), (UNDERSIZE, UNDERSIZE, OVERSIZE, OVERSIZE)


def _run(scale: float) -> xr.Dataset:
    """A finished screen run dataset of the four particles (what ``summary`` and
    ``unpegged_residence`` read): by hand, residence t = Σ m (scale·k) / Σ m = 3·scale s; at
    0.6 mm the fines (0.55) all passed, of the coarse 2 of 9 kg: E = (1 − 2/9) 100 = 77.78 %;
    at 0.7 mm the fines (3 kg) passed and no coarse: E = 100 %; undersize 3 of 10 kg."""
    exit_time = scale * np.array([1.0, 2.0, 3.0, 4.0])
    return xr.Dataset(
        {"diameter": ("particle", np.array(SIZES_MM) * 1e-3), "mass": ("particle", np.array(MASSES)),
         "fate": ("particle", np.array(FATES)), "release_time": ("particle", np.zeros(4)),
         "landing_time": ("particle", np.zeros(4)), "exit_time": ("particle", exit_time),
         "sieving_time": ("reading", [3.0 * scale, 4.0 * scale])},
        coords={"time": [0.0, 4.0 * scale], "reading": ["residence", "process"]}, attrs={"finished": True})


def _engine(setting, scales):
    return {campaign.spec(*setting, crosscode.FIDELITY, s, **crosscode.OVERRIDES): _run(k) for s, k in enumerate(scales)}


def _liggghts(setting, scales, **deck):
    return {crosscode.LiggghtsRun(*setting, s, **deck): _run(k) for s, k in enumerate(scales)}


def test_summary_of_a_run_is_eq_10s_parts_worked_by_hand():
    got = crosscode.summary(_run(1.0))
    assert got["residence_s"] == 3.0
    assert got["E_0.6"] == pytest.approx(700.0 / 9.0, rel=1e-12) and got["E_0.7"] == pytest.approx(100.0, rel=1e-12)
    assert got["eta_0.6"] == pytest.approx(700.0 / 27.0, rel=1e-12) and got["eta_0.7"] == pytest.approx(100.0 / 3.0, rel=1e-12)
    assert got["undersize_pct"] == pytest.approx(30.0, rel=1e-12)
    passage = {k: v for k, v in got.items() if k.startswith("pass_")}
    assert passage == pytest.approx({"pass_0.3-0.5": np.nan, "pass_0.5-0.6": 100.0, "pass_0.6-0.7": 100.0,
                                     "pass_0.7-0.8": 0.0, "pass_0.8-1": np.nan, "pass_1-1.4": 0.0}, nan_ok=True)


def _row(tab, setting, quantity):
    return tab[(tab[["frequency_hz", "amplitude_mm", "angle_deg"]].apply(tuple, axis=1) == setting)
               & (tab.quantity == quantity)].iloc[0]


def test_table_pools_the_noise_and_divides_by_its_root_sum_of_squares_worked_by_hand():
    """Residence t (s) at the centre: this engine 3.0, 3.3, 3.6 (mean 3.3, sd 0.3), LIGGGHTS
    3.0, 3.6, 4.2 (3.6, 0.6): (3.6 − 3.3)/√(0.3² + 0.6²) = 0.4472; at ``NEXT`` this engine
    3.0, 3.6, 4.2 (3.6, 0.6) and LIGGGHTS one run, 6.0, its noise LIGGGHTS' pooled sd
    √(mean 0.6²) = 0.6: 2.4/√0.72 = 2.828. With one LIGGGHTS run at each, its noise is this
    engine's pooled sd √((0.3² + 0.6²)/2) = 0.4743: −0.3/√(0.09 + 0.225) = −0.5345 and
    2.4/√(0.36 + 0.225) = 3.138."""
    centre, other = crosscode.CENTRE, crosscode.NEXT
    ours = {**_engine(centre, (1.0, 1.1, 1.2)), **_engine(other, (1.0, 1.2, 1.4))}
    tab = crosscode.table(ours, {**_liggghts(centre, (1.0, 1.2, 1.4)), **_liggghts(other, (2.0,))})
    at, far = _row(tab, centre, "residence_s"), _row(tab, other, "residence_s")
    assert [at.mean_engine, at.std_engine, at.mean_liggghts, at.std_liggghts] == pytest.approx([3.3, 0.3, 3.6, 0.6], rel=1e-12)
    assert [at.count_engine, at.count_liggghts, far.count_liggghts] == [3, 3, 1]
    assert at.difference_in_noise == pytest.approx(0.3 / math.sqrt(0.45), rel=1e-9) == pytest.approx(0.4472, abs=1e-4)
    assert far.noise_liggghts == pytest.approx(0.6, rel=1e-12)
    assert far.difference_in_noise == pytest.approx(2.4 / math.sqrt(0.72), rel=1e-9) == pytest.approx(2.828, abs=1e-3)
    assert _row(tab, centre, "E_0.7").mean_engine == pytest.approx(100.0, rel=1e-12)
    alone = crosscode.table(ours, {**_liggghts(centre, (1.0,)), **_liggghts(other, (2.0,))})
    at, far = _row(alone, centre, "residence_s"), _row(alone, other, "residence_s")
    assert at.noise_liggghts == far.noise_liggghts == pytest.approx(math.sqrt(0.225), rel=1e-9)
    assert at.difference_in_noise == pytest.approx(-0.3 / math.sqrt(0.315), rel=1e-9) == pytest.approx(-0.5345, abs=1e-4)
    assert far.difference_in_noise == pytest.approx(2.4 / math.sqrt(0.585), rel=1e-9) == pytest.approx(3.138, abs=1e-3)


def test_bracket_puts_the_engine_between_the_prisms_or_measures_its_distance_worked_by_hand():
    """At the centre, this engine's t 3.0, 3.3, 3.6 s (mean 3.3, sd 0.3), the circumscribed
    prisms' 3.0 and the inscribed 3.15 (one seed each, their noise this engine's pooled sd,
    0.3): outside, (3.3 − 3.15)/√(0.3² + 0.3²) = 0.3536 from the nearer; E at 0.7 mm is 100 %
    everywhere: inside, 0; η at 0.7 mm (100/t) lies below both prisms' by the same rule."""
    centre = crosscode.CENTRE
    ours = _engine(centre, (1.0, 1.1, 1.2))
    prisms = {crosscode.LiggghtsRun(*centre, 0, prism="circumscribed"): _run(1.0),
              crosscode.LiggghtsRun(*centre, 0, prism="inscribed"): _run(1.05)}
    tab = crosscode.table(ours, {r: ds for r, ds in prisms.items() if r.prism == "circumscribed"})
    found = crosscode.bracket(ours, prisms, tab).set_index("quantity")
    assert set(found.condition) == {crosscode.label(centre)} and set(found.facets) == {crosscode.FACETS}
    assert set(found.engine_seeds) == {3} and set(found.liggghts_seeds) == {1}
    t = found.loc["residence_s"]
    assert [t.engine, t.circumscribed, t.inscribed] == pytest.approx([3.3, 3.0, 3.15], rel=1e-12)
    assert t.inside is False and t.outside_in_noise == pytest.approx(0.15 / math.sqrt(0.18), rel=1e-9)
    assert found.loc["E_0.7"].inside is True and found.loc["E_0.7"].outside_in_noise == 0.0
    etas = 100.0 / np.array([3.0, 3.3, 3.6])
    eta = found.loc["eta_0.7"]
    assert eta.inside is False and eta.engine == pytest.approx(etas.mean(), rel=1e-12)
    assert eta.outside_in_noise == pytest.approx((100.0 / 3.15 - etas.mean()) / (etas.std(ddof=1) * math.sqrt(2.0)), rel=1e-9)


def test_friction_check_measures_the_unpegged_residence_in_engine_sd_worked_by_hand():
    """At the first setting of ``FRICTION`` only the 1.2 mm particle is coarser than the round
    wires' locking range (p√(1 + μ²) − w = 1.4 √1.25 − 0.7 = 0.8652 mm): its residence 4 ×
    scale s. This engine 4.0, 4.4, 4.8 (mean 4.4, sd 0.4); LIGGGHTS' default 6.0 (+4.0 sd),
    tangential_damping off 5.2 (+2.0), limitForce on 4.0 (−1.0); this engine's first."""
    setting = FRICTION.conditions[0]
    theirs = {crosscode.LiggghtsRun(*setting, 0): _run(1.5),
              crosscode.LiggghtsRun(*setting, 0, keywords="tangential_damping off"): _run(1.3),
              crosscode.LiggghtsRun(*setting, 0, keywords="limitForce on"): _run(1.0)}
    found = crosscode.friction_check(_engine(setting, (1.0, 1.1, 1.2)), theirs)
    rows = found[found.condition == crosscode.label(setting)]
    assert rows.d_above_mm.iloc[0] == pytest.approx(1.4 * math.sqrt(1.25) - 0.7, rel=1e-9)
    assert list(rows.keywords) == ["", "", "", "(default)", "tangential_damping off", "limitForce on"]
    assert rows.residence_s.tolist() == pytest.approx([4.0, 4.4, 4.8, 6.0, 5.2, 4.0], rel=1e-12)
    assert rows.in_engine_sd.tolist() == pytest.approx([-1.0, 0.0, 1.0, 4.0, 2.0, -1.0], rel=1e-9)
    assert (found[found.condition != crosscode.label(setting)].code != "engine").all()
