"""Bad input gets a clear error naming the field, the value and the allowed range."""
import sys

import numpy as np
import pytest

import dem
from dem.banana import presets as scenes
from dem.banana.sieving import efficiency_parts
from dem.faces import parameters
from dem.study import campaign

SAND = dem.Material("sand", 2678, 23e6, 0.3)
STEEL = dem.Material("steel", 7861, 79.98e9, 0.29)
PAIR = {("sand", "sand"): dem.Interaction(0.1, 0.5, 0.01), ("sand", "steel"): dem.Interaction(0.2, 0.5, 0.01)}


def scene(**kw):
    args = dict(materials=[SAND, STEEL], interactions=PAIR,
                particles=dem.Particles("sand", [5e-4, 5e-4], [[0, 0, 1e-3], [2e-3, 0, 1e-3]]),
                walls=[dem.Plane((0, 0, 0), (0, 0, 1), "steel")], duration=1e-4)
    args.update(kw)
    return dem.Scene(**args)


@pytest.mark.parametrize("field,kwargs,pattern", [
    ("density", dict(density=-1.0, shear_modulus=1e6, poisson=0.3), r"density = -1.0 is outside the allowed range \(0, inf\)"),
    ("shear_modulus", dict(density=1.0, shear_modulus=0.0, poisson=0.3), r"shear_modulus = 0.0 is outside"),
    ("poisson", dict(density=1.0, shear_modulus=1e6, poisson=0.5), r"poisson = 0.5 is outside the allowed range \(-1, 0.5\)"),
    ("poisson", dict(density=1.0, shear_modulus=1e6, poisson=-1.0), r"poisson = -1.0 is outside"),
])
def test_material_ranges(field, kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        dem.Material("m", **kwargs)


@pytest.mark.parametrize("kwargs,pattern", [
    (dict(restitution=0.0), r"restitution = 0.0 is outside the allowed range \(0, 1\]"),
    (dict(restitution=1.2), r"restitution = 1.2"),
    (dict(restitution=0.5, friction=-0.1), r"friction = -0.1 is outside the allowed range \[0, inf\)"),
    (dict(restitution=0.5, rolling_friction=-1e-3), r"rolling_friction = -0.001"),
])
def test_interaction_ranges(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        dem.Interaction(**kwargs)


def test_interactions_must_name_known_materials_and_cover_every_pair():
    with pytest.raises(ValueError, match=r"material 'glass' in \('sand', 'glass'\) is not one of"):
        scene(interactions={**PAIR, ("sand", "glass"): dem.Interaction(0.5)})
    with pytest.raises(ValueError, match=r"missing interaction for material pair \('sand', 'steel'\)"):
        scene(interactions={("sand", "sand"): PAIR[("sand", "sand")]})


def test_start_overlaps_are_refused():
    with pytest.raises(ValueError, match="particles 0 and 1 overlap"):
        scene(particles=dem.Particles("sand", [5e-4, 5e-4], [[0, 0, 1e-3], [3e-4, 0, 1e-3]]))
    with pytest.raises(ValueError, match="particle 0 overlaps wall 0"):
        scene(particles=dem.Particles("sand", [5e-4], [[0, 0, 1e-4]]))


def test_particle_larger_than_periodic_box():
    with pytest.raises(ValueError, match="smaller than half the periodic Box along axis 0"):
        scene(domain=dem.Box((-1e-3, -5e-3, -1e-3), (1e-3, 5e-3, 5e-3), periodic=(True, False, False)),
              particles=dem.Particles("sand", [1.2e-3], [[0, 0, 2e-3]]))


def test_time_step_must_be_positive_and_stable():
    with pytest.raises(ValueError, match=r"Scene.dt = 0.0 is outside the allowed range \(0, inf\)"):
        scene(dt=0.0)
    with pytest.raises(ValueError, match=r"Scene.dt = -1e-06"):
        scene(dt=-1e-6)
    with pytest.raises(dem.StepTooLargeError, match="exceeds the stability limit"):
        scene(dt=1e-3)


def test_impact_step_guard_range_and_effect():
    """impact_step_fraction must lie in (0, 1]; a step the default guard refuses (dt above 0.1
    of the impact's contact time) is accepted once the guard is widened to 1, and the guard
    stays out of the scene's description (and so out of run keys) at its default."""
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match=rf"impact_step_fraction = {bad} is outside the allowed range \(0, 1\]"):
            scene(impact_step_fraction=bad)
    fast = dict(particles=dem.Particles("sand", [5e-4], [[0, 0, 1e-3]], [[0, 0, -0.5]]), dt_fraction=0.5)
    with pytest.raises(dem.StepTooLargeError, match="is unsafe"):
        scene(**fast)
    assert scene(**fast, impact_step_fraction=1.0).to_dict()["impact_step_fraction"] == 1.0
    assert "impact_step_fraction" not in scene().to_dict()


def test_unknown_names():
    with pytest.raises(ValueError, match="unknown shape 'cube'; allowed: sphere, dimer"):
        dem.Particles("sand", [5e-4], [[0, 0, 0]], shape="cube")
    with pytest.raises(ValueError, match="fidelity = 'fine' is not a preset; allowed: paper, standard, quick"):
        scenes.banana_screen(20, 2, 45, fidelity="fine")
    with pytest.raises(ValueError, match="factor = 'speed' is not one of frequency, amplitude, angle"):
        campaign.single_factor("speed")


@pytest.mark.parametrize("args,pattern", [
    ((150.0, 2.0, 45.0), r"frequency_hz = 150.0 is outside the allowed range \[0, 100\] Hz"),
    ((20.0, -1.0, 45.0), r"amplitude_mm = -1.0 is outside the allowed range \[0, 10\] mm"),
    ((20.0, 2.0, 120.0), r"angle_deg = 120.0 is outside the allowed range \[0, 90\] °"),
])
def test_vibration_ranges(args, pattern):
    with pytest.raises(ValueError, match=pattern):
        scenes.banana_screen(*args)


def test_cut_size_outside_the_feed():
    d = np.array([0.4e-3, 0.9e-3])
    with pytest.raises(ValueError, match=r"cut_size = 0.3 mm is outside the feed's size range"):
        efficiency_parts(d, np.ones(2), np.ones(2, bool), 1.0, 0.3e-3)


@pytest.mark.parametrize("args,pattern", [
    ((-1.0, 2.0, 45.0), r"frequency_hz = -1.0 is outside the allowed range \[0, 100\] Hz"),
    ((20.0, 10.5, 45.0), r"amplitude_mm = 10.5 is outside the allowed range \[0, 10\] mm"),
    ((20.0, 2.0, -5.0), r"angle_deg = -5.0 is outside the allowed range \[0, 90\] °"),
    ((float("nan"), 2.0, 45.0), r"frequency_hz = nan is outside"),
])
def test_vibration_ranges_other_ends(args, pattern):
    with pytest.raises(ValueError, match=pattern):
        scenes.banana_screen(*args)


def test_periodic_screen_width_must_hold_whole_wire_pitches():
    with pytest.raises(ValueError, match=r"banana_screen: width = 3 mm is not a whole number of the mesh's "
                                         r"pitch 1.4 mm .*; allowed: width = k × 1.4 mm with k >= 2 .*, the "
                                         r"nearest 2.8 or 4.2 mm"):
        scenes.banana_screen(20, 2, 45, fidelity="quick", width=3.0e-3)
    with pytest.raises(ValueError, match=r"largest particle \(0.00126 m\) must be smaller than half the "
                                         r"periodic Box along axis 1 \(0.0014 m\)"):
        scenes.banana_screen(20, 2, 45, fidelity="quick", width=1.4e-3)


@pytest.mark.parametrize("overrides,pattern", [
    (dict(size_means=(0.1e-3,)), r"banana_screen: size_means\[0\] = 0.0001 is outside the allowed range "
                                 r"\[0.0003, 0.1\) m"),
    (dict(size_means=()), r"banana_screen: size_means: expected at least one mean"),
    (dict(rate=0.1, time_limit=4.0), r"rate = 0.1 particles/s releases the first particle at 10 s, not before "
                     r"time_limit = 4 s; allowed: rate > 0.25 particles/s"),
    (dict(rate=1e7), r"banana_screen: rate = 10000000.0 is outside the allowed range \(0, 1e\+07\) particles/s"),
    (dict(count=1), r"cut_size = 0.6 mm is outside the feed's size range \(0.513, 0.513\) mm; Eq. 10 needs"),
    (dict(count=0), r"banana_screen: count = 0: expected a whole number >= 1"),
    (dict(time_limit=0.008), r"Scene.output_interval = 0.01 is outside the allowed range \(0, 0.008\] s"),
])
def test_feed_and_run_overrides(overrides, pattern):
    with pytest.raises(ValueError, match=pattern):
        scenes.banana_screen(20, 2, 45, fidelity="quick", **overrides)


# ----------------------------------------------------------------------------- notebook parameters
GOOD = dict(fidelity="quick", seeds=[0, np.int64(2), 3.0], scheduler="tcp://10.0.0.1:8786",
            factor="angle", cut_size_mm=0.6)


def test_good_notebook_parameters_come_back_normalised(tmp_path):
    out = parameters.check(figures_dir=tmp_path / "new" / "figures", **GOOD)
    assert out["seeds"] == [0, 2, 3] and all(type(s) is int for s in out["seeds"])
    assert out["figures_dir"] == tmp_path / "new" / "figures" and not out["figures_dir"].exists()
    # a relative folder is the project's, not the working directory's
    assert parameters.check(figures_dir="figures")["figures_dir"] == parameters.ROOT / "figures"


def test_without_a_folder_only_make_reproduces_defaults_write_the_shipped_figures():
    """figures/ is what ``make reproduce`` writes at its defaults; other parameters go to
    build/figures/<label>/, the label naming what differs; a folder given is used as it is."""
    assert parameters.check(figures_dir=None)["figures_dir"] == parameters.FIGURES
    assert parameters.check(fidelity="standard", seeds="0,1,2", reading="residence", cut_size_mm=0.7,
                            figures_dir=None, factor="angle", scheduler="local")["figures_dir"] == parameters.FIGURES
    build = parameters.BUILD / "figures"
    for changed, label in ((dict(fidelity="quick", seeds="0,1"), "quick_seeds-0-1"), (dict(seeds=[3]), "seeds-3"),
                           (dict(reading="process"), "t-process"), (dict(cut_size_mm=0.6), "cut-0.6mm"),
                           (dict(fidelity="paper", reading="process"), "paper_t-process")):
        assert parameters.check(figures_dir=None, **changed)["figures_dir"] == build / label
    assert parameters.check(figures_dir="figures", fidelity="quick")["figures_dir"] == parameters.FIGURES


def test_the_notebooks_defaults_are_make_reproduces():
    """Each notebook's parameters cell sets the defaults ``parameters.DEFAULTS`` names (what
    decides whether it writes the shipped figures) and no folder."""
    import ast
    import nbformat
    for path in sorted((parameters.ROOT / "notebooks").glob("*.ipynb")):
        cell = next(c for c in nbformat.read(path, as_version=4).cells if "parameters" in c.metadata.get("tags", []))
        values = {t.id: ast.literal_eval(node.value) for node in ast.parse(cell.source).body
                  for t in node.targets}
        assert values["figures_dir"] is None, path.name
        for name, default in parameters.DEFAULTS.items():
            if name in values:
                assert values[name] == default, (path.name, name)


@pytest.mark.parametrize("typed", ["[0, 1]", "[0,1]", "0,1", "0, 1", "0 1", [0, 1], (0, 1)])
def test_seeds_parse_as_typed_after_p(typed):
    """``papermill -p seeds "[0, 1]"`` and ``-p seeds 0,1`` pass text; -y YAML passes a list."""
    assert parameters.check(seeds=typed) == {"seeds": [0, 1]}


def test_your_own_screen_as_a_notebook_parameter_and_its_folder():
    """``-p screen "{'aperture': 0.8e-3, ...}"`` arrives as text; its runs' figures go to a
    folder of their own, never figures/."""
    typed = "{'aperture': 0.8e-3, 'width': 3e-3, 'slopes_deg': [25, 17, 9, 3]}"
    got = parameters.check(screen=typed, figures_dir=None)
    assert got["screen"] == {"aperture": 0.8e-3, "slopes_deg": (25, 17, 9, 3), "width": 3e-3}
    assert got["figures_dir"] == parameters.BUILD / "figures" / "screen-aperture=0.0008-slopes_deg=25,17,9,3-width=0.003"
    assert parameters.check(screen={}, figures_dir=None) == {"screen": {}, "figures_dir": parameters.FIGURES}
    assert len(campaign.single_factor("angle", "quick", [0], **got["screen"])) == 7


def test_a_single_seed_number_is_a_list_of_one():
    assert parameters.check(seeds=3) == {"seeds": [3]} and parameters.check(seeds="3") == {"seeds": [3]}
    assert parameters.check(scheduler=None) == {"scheduler": None}
    assert parameters.check(scheduler="local", cut_size_mm=0.7) == {"scheduler": "local", "cut_size_mm": 0.7}


ALLOWED_SEEDS = r"allowed: a non-empty list of distinct whole numbers >= 0"
ALLOWED_SCHEDULER = r'allowed: None, "local" or "tcp://host:port" \(port 1–65535\)'


@pytest.mark.parametrize("name,value,pattern", [
    ("fidelity", "fast", r"fidelity = 'fast' is not a preset; allowed: paper, standard, quick"),
    ("fidelity", None, r"fidelity = None is not a preset"),
    ("seeds", [], r"seeds = \[\] is not a list of seeds; " + ALLOWED_SEEDS),
    ("seeds", 0.5, r"seeds = 0.5 is not a list of seeds"),
    ("seeds", "zero", r"seeds = 'zero': 'zero' is not a whole number >= 0"),
    ("seeds", "0,x", r"seeds = '0,x': 'x' is not a whole number >= 0; " + ALLOWED_SEEDS),
    ("seeds", "0,1,,2", r"seeds = '0,1,,2': item 3 is empty; " + ALLOWED_SEEDS),
    ("seeds", "0,1,", r"seeds = '0,1,': item 3 is empty"),
    ("seeds", "[]", r"seeds = '\[\]' is not a list of seeds"),
    ("seeds", "0,0", r"seeds = \[0, 0\]: seed 0 is repeated \(each seed is one feed, counted once\); " + ALLOWED_SEEDS),
    ("seeds", [1, 2, 1], r"seeds = \[1, 2, 1\]: seed 1 is repeated"),
    ("seeds", "True", r"seeds = 'True': 'True' is not a whole number"),
    ("seeds", "[0, -1]", r"seeds = \[0, -1\]: -1 is not a whole number >= 0"),
    ("seeds", [0, -1], r"seeds = \[0, -1\]: -1 is not a whole number >= 0; " + ALLOWED_SEEDS),
    ("seeds", [1.5], r"seeds = \[1.5\]: 1.5 is not a whole number"),
    ("seeds", [True], r"seeds = \[True\]: True is not a whole number"),
    ("seeds", [float("nan")], r"nan is not a whole number"),
    ("scheduler", "remote", r"scheduler = 'remote' is not a scheduler address; " + ALLOWED_SCHEDULER),
    ("scheduler", "tcp://host", r"scheduler = 'tcp://host' is not a scheduler address"),
    ("scheduler", "tcp://host:0", r"scheduler = 'tcp://host:0' is not"),
    ("scheduler", "tcp://host:99999", r"scheduler = 'tcp://host:99999' is not"),
    ("scheduler", 8786, r"scheduler = 8786 is not"),
    ("factor", "speed", r"factor = 'speed' is not one of frequency, amplitude, angle"),
    ("factor", "freqency", r"factor = 'freqency' is not one of frequency, amplitude, angle \(did you mean 'frequency'\?\)$"),
    ("fidelity", "quik", r"fidelity = 'quik' is not a preset; allowed: paper, standard, quick \(did you mean 'quick'\?\)$"),
    ("factor", ["angle"], r"factor = \['angle'\] is not one of"),
    ("cut_size_mm", 0.65, r"cut_size_mm = 0.65 is not a cut size of the paper; allowed: 0.6 or 0.7 mm"),
    ("cut_size_mm", 0.7e-3, r"cut_size_mm = 0.0007 is not a cut size"),
    ("cut_size_mm", -1, r"cut_size_mm = -1 is outside the allowed range \(0, inf\) mm"),
    ("cut_size_mm", "0.7mm", r"cut_size_mm: expected a number, got '0.7mm'"),
    ("screen", "{'apperture': 0.8e-3}", r"screen: 'apperture' is not a knob of the screen \(did you mean "
                                         r"'aperture'\?\); allowed: a dict of ScreenSetup fields \(width, "),
    ("screen", "aperture=0.8e-3", r"screen = 'aperture=0.8e-3' is not a dict of screen knobs"),
    ("screen", [("aperture", 1)], r"screen = \[\('aperture', 1\)\] is not a dict"),
    ("figures_dir", "", r"figures_dir = '': expected a folder path"),
    ("figures_dir", 3, r"figures_dir = 3: expected a folder path"),
    ("fidelty", "quick", r"unknown notebook parameter 'fidelty' \(did you mean 'fidelity'\?\); "
                         r"allowed: fidelity, seeds"),
])
def test_bad_notebook_parameters(name, value, pattern):
    with pytest.raises(ValueError, match=pattern):
        parameters.check(**{name: value})


def test_figures_dir_must_be_a_writable_folder(tmp_path):
    a_file = tmp_path / "figures.png"
    a_file.write_text("")
    with pytest.raises(ValueError, match=r"figures_dir = '.*figures.png' is a file, not a folder"):
        parameters.check(figures_dir=str(a_file))
    with pytest.raises(ValueError, match=r"is not writable \(.*figures.png: Not a directory\); "
                                         r"allowed: a writable folder"):
        parameters.check(figures_dir=str(a_file / "sub"))
    if sys.platform.startswith("linux"):          # procfs refuses new files, even to root
        with pytest.raises(ValueError, match=r"figures_dir = '/proc/figures' is not writable"):
            parameters.check(figures_dir="/proc/figures")
    assert list(tmp_path.iterdir()) == [a_file]   # the check leaves nothing behind
