"""Bad input gets a clear error naming the field, the value and the allowed range."""
import numpy as np
import pytest

import dem
from dem import campaign, scenes
from dem.screening import efficiency_parts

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
