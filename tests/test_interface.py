"""The public interface (``dem.Material``, ..., ``dem.run`` and the datasets it gives), used as
a user would, and the VTK export."""
import numpy as np

import dem
from dem.core.io import write_vtk


def test_design_interface_runs_as_written():
    sand = dem.Material("sand", density=2678, shear_modulus=23e6, poisson=0.3)
    steel = dem.Material("steel", density=7861, shear_modulus=79.98e9, poisson=0.29)
    scene = dem.Scene(
        materials=[sand, steel],
        interactions={("sand", "sand"): dem.Interaction(restitution=0.1, friction=0.545, rolling_friction=0.01),
                      ("sand", "steel"): dem.Interaction(restitution=0.2, friction=0.5, rolling_friction=0.01)},
        particles=dem.Particles(material="sand", diameter=[5e-4, 5e-4],
                                position=[[-3e-4, 0, 0], [3e-4, 0, 0]],
                                velocity=[[0.5, 0, 0], [-0.5, 0, 0]]),   # optional: angular_velocity, shape
        walls=[dem.Plane(point=(0, 0, -1e-3), normal=(0, 0, 1), material="steel",
                         motion=dem.Vibration(frequency=20.0, amplitude=2e-3, direction=(0.7071, 0, 0.7071)))],
        domain=dem.Box(lower=(-2e-3, -2e-3, -2e-3), upper=(2e-3, 2e-3, 2e-3),
                       periodic=(False, False, False)),   # optional; a particle leaving a closed side is removed and counted
        gravity=(0, 0, 0), duration=2e-4, output_interval=1e-6)   # dt=None: automatic
    ds = dem.run(scene)            # xarray.Dataset: position/velocity/angular_velocity (time, particle, xyz)
    assert ds.position.dims == ("time", "particle", "xyz") and ds.sizes["particle"] == 2
    for name in ("position", "velocity", "angular_velocity"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"]
    # head-on, equal masses: momentum is conserved and the spheres have turned back
    v = ds.velocity.values
    np.testing.assert_allclose(v[-1].sum(axis=0), v[0].sum(axis=0), atol=1e-12)
    assert v[-1, 0, 0] < 0 < v[-1, 1, 0]
    screen_scene = dem.scenes.banana_screen(frequency_hz=22.0, amplitude_mm=2.2, angle_deg=39.0,
                                            fidelity="quick", seed=0)
    # The run itself on the same scene a few particles large: the same call with an override
    # of dem.scenes.ScreenSetup (the 150-particle quick feed would add about 40 s of stepping
    # to the compile); everything but the feed (and the step, which follows the smallest
    # particle drawn) is the quick scene's.
    screen_scene_small = dem.scenes.banana_screen(frequency_hz=22.0, amplitude_mm=2.2, angle_deg=39.0,
                                                  fidelity="quick", seed=0, count=12)
    assert screen_scene_small.n_particles == 12 < screen_scene.n_particles
    assert screen_scene_small.effects == screen_scene.effects   # the same compiled step
    run = dem.run(screen_scene_small)    # per-particle fate, product masses, efficiency by cut size
    eta = dem.screening.efficiency(run, cut_size=0.7e-3)   # %/s
    assert eta == float(run.efficiency.sel(reading="residence", cut_size=0.7e-3))
    assert 0 < eta < 100 / dem.screening.sieving_time(run)
    for key in ("scene", "seed", "dt", "steps", "wall_seconds", "sphere_steps_per_second", "packages", "git_commit"):
        assert key in run.attrs
    rebuilt = dem.Scene.from_dict(__import__("json").loads(run.attrs["scene"]))
    np.testing.assert_array_equal(rebuilt.all_particles("diameter"), screen_scene_small.all_particles("diameter"))


def test_vtk_snapshot_lists_every_sphere(tmp_path):
    pos = np.array([[0.0, 0.0, 0.0], [1e-3, 2e-3, 3e-3], [4e-3, 0.0, 1e-3]])
    path = write_vtk(tmp_path / "snap.vtk", pos, [1e-4, 2e-4, 3e-4], {"fate": [0, 1, 2]})
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# vtk DataFile") and "POINTS 3 double" in lines
    i = lines.index("POINTS 3 double")
    np.testing.assert_allclose(np.loadtxt(lines[i + 1:i + 4]), pos)
    assert "SCALARS radius double 1" in lines and "SCALARS fate double 1" in lines
    assert not list(tmp_path.glob("*.tmp"))
