"""The cross-code campaign's design: its settings, its scenes' time step, and LIGGGHTS' run keys."""
import math

import numpy as np
import pytest

from dem.banana.presets import banana_screen
from dem.errors import StepTooLargeError
from dem.study import campaign, crosscode


def test_the_three_sweeps_give_18_distinct_settings_the_centre_first():
    conds = crosscode.conditions()
    swept = {(r.frequency_hz, r.amplitude_mm, r.angle_deg) for f in campaign.SWEEPS for r in campaign.single_factor(f)}
    assert len(conds) == len(set(conds)) == 18 and set(conds) == swept
    assert conds[0] == crosscode.CENTRE
    lg = crosscode.liggghts_runs()
    assert lg[0] == crosscode.LiggghtsRun(*crosscode.CENTRE, 0)
    assert sorted(r.seed for r in lg if (r.frequency_hz, r.amplitude_mm, r.angle_deg) == crosscode.CENTRE) == [0, 1, 2]
    assert len(crosscode.engine_runs()) == 18 * len(crosscode.ENGINE_SEEDS)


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


def test_the_facet_bracket_holds_what_the_wires_shape_decides_at_every_bracketed_setting():
    """The shipped runs: at every bracketed setting, E at both cut sizes (Eq. 10's numerator),
    the undersize share and each size class's passage of this engine (the mean over its seeds)
    lie between LIGGGHTS' circumscribed and inscribed 8-faced prisms, or outside by no more than
    the 2 noise units that mark a difference beyond noise in the cross-code table; except at
    ``FINER_AT``, where they lie beyond that and the 16-faced prisms (nearer the cylinders) hold
    them, each nearer this engine than the 8-faced: what the codes' wires part in is their
    faceting."""
    found, _ = _bracket_and_table()
    deck = _decided_by_the_deck(found)
    coarse, fine = deck[deck.facets == crosscode.FACETS], deck[deck.facets == crosscode.FINER_FACETS]
    assert coarse.condition.nunique() == len(crosscode.BRACKETED) and coarse.notna().all().all(), "shipped"
    missed = {c for c, rows in coarse.groupby("condition") if (rows.outside_in_noise > 2.0).any()}
    assert missed == {crosscode.label(c) for c in crosscode.FINER_AT}, coarse[coarse.outside_in_noise > 2.0]
    assert fine.condition.nunique() == len(crosscode.FINER_AT) and fine.notna().all().all(), "shipped"
    assert (fine.outside_in_noise <= 2.0).all(), fine
    for c, rows in fine.groupby("condition"):
        eight = coarse[coarse.condition == c]
        q = eight[eight.outside_in_noise > 2.0].quantity
        assert (_from_each_prism(rows).loc[q].min(axis=1) < _from_each_prism(eight).loc[q].min(axis=1)).all(), (c, q)


def test_where_this_engines_efficiency_leaves_the_facet_bracket_the_residence_time_moves_it():
    """η = E/t: at every bracketed setting this engine's η (both cut sizes) lies within 2 noise
    units of the 8-faced bracket, or it lies beyond, and then t is the cause: the setting is one
    of the friction check's (``FRICTION_AT``: LIGGGHTS' friction law keeps its beds longer on
    the deck), t lies more than 2 noise units outside the bracket, longer in LIGGGHTS on both
    prisms, and this engine's E over LIGGGHTS' t (the prisms' mean) lies within 2 noise units
    of the bracket."""
    found, tab = _bracket_and_table()
    found = found[found.facets == crosscode.FACETS]
    eta = found[found.quantity.str.startswith("eta_")]
    assert len(eta) == 2 * len(crosscode.BRACKETED) and eta.notna().all().all(), "the bracket's runs are shipped"
    for _, row in eta[eta.outside_in_noise > 2.0].iterrows():
        at = found[found.condition == row.condition].set_index("quantity")
        setting = next(c for c in crosscode.BRACKETED if crosscode.label(c) == row.condition)
        assert setting in crosscode.FRICTION_AT, row
        t = at.loc["residence_s"]
        assert t.outside_in_noise > 2.0 and (t[list(crosscode.PRISMS)] > t.engine).all(), t
        e = at.loc[row.quantity.replace("eta_", "E_")].engine / t[list(crosscode.PRISMS)].mean()
        unit = tab[(tab[["frequency_hz", "amplitude_mm", "angle_deg"]].apply(tuple, axis=1) == setting)
                   & (tab.quantity == row.quantity)].eval("sqrt(noise_engine ** 2 + noise_liggghts ** 2)").item()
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


def test_the_friction_check_puts_this_engine_between_liggghts_too_dissipative_and_not_enough():
    """At every setting of ``crosscode.FRICTION_AT`` (the lowest amplitude and every angle but
    45°, where the codes' residence times part beyond their noise), the spheres that peg on no
    wires stay longer on LIGGGHTS' deck than on this engine's, by more than 3 of this engine's
    seed sd (at 1.5 mm on both prisms, so no facet explains it). LIGGGHTS' residence falls with
    its law's dissipation: the default (friction impulse up to about twice Coulomb's at Table
    1's e) above ``tangential_damping off`` (friction nearer Coulomb's, e unchanged) above
    ``limitForce on`` (no pull at a contact's end: a restitution well above e), and both
    together lower still where they were run. This engine, whose law gives e and Coulomb's
    impulse (``tests/test_liggghts.py``), lies between the two that dissipate more than theory
    and the one that dissipates less, at every setting."""
    found = crosscode.friction_check(crosscode.shipped(crosscode.engine_runs()),
                                     crosscode.shipped(crosscode.campaign_runs()))
    assert found.condition.nunique() == len(crosscode.FRICTION_AT)
    for condition, rows in found.groupby("condition"):
        ours = rows[rows.code == "engine"]
        theirs = rows[rows.code != "engine"].set_index(["prism", "keywords"]).residence_s
        assert len(ours) == len(crosscode.ENGINE_SEEDS), condition
        assert set(crosscode.FRICTION_KEYWORDS) | {"(default)"} <= set(theirs.index.get_level_values("keywords")), condition
        assert (rows[rows.keywords == "(default)"].in_engine_sd > 3.0).all(), rows
        circ = lambda k: theirs["circumscribed", k]  # noqa: E731
        assert circ("(default)") > circ("tangential_damping off") > ours.residence_s.mean() > circ("limitForce on"), rows
        if crosscode.FRICTION_BOTH in theirs.index.get_level_values("keywords"):
            assert circ(crosscode.FRICTION_BOTH) < circ("limitForce on"), rows
    assert (found.keywords == crosscode.FRICTION_BOTH).sum() == len(crosscode.FRICTION_BOTH_AT)


def test_the_friction_check_is_run_wherever_the_codes_residence_times_part_beyond_noise():
    """The shipped runs: the settings of the cross-code table whose mean residence differs by
    more than 2 noise units (``crosscode.beyond_noise``) are exactly ``FRICTION_AT``, and at
    each LIGGGHTS' is the longer, so the friction check explains every one of them."""
    tab = crosscode.table(crosscode.shipped(crosscode.engine_runs()), crosscode.shipped(crosscode.liggghts_runs()))
    parted = crosscode.beyond_noise(tab)
    parted = parted[parted.quantity == "residence_s"]
    assert (parted.difference_in_noise > 0).all(), parted
    found = {tuple(float(x) for x in c) for c in parted[["frequency_hz", "amplitude_mm", "angle_deg"]].values}
    assert found == set(crosscode.FRICTION_AT), found
