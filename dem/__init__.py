"""A compact numba DEM engine and the banana-screen study built on it.

Layers, each importing only those below it (and ``dem.errors``, ``dem.paths``, ``dem.version``):
``dem.model`` (materials, shapes, particles, geometry, the woven-wire deck), ``dem.core`` (the
scene, the kernels, the engine, the generic run loop, run files), ``dem.banana`` (the banana
screen: feed, presets, its run loop, Eq. 10), ``dem.study`` (the paper, the campaign, the
analyses) and ``dem.faces`` (command line, plots, notebooks' parameters, reproduce, README,
bench). The names below are the stable interface; ``dem.scenes``, ``dem.screening`` and
``dem.campaign`` are the stable names of ``dem.banana.presets``, ``dem.banana.sieving`` and
``dem.study.campaign``."""
import importlib
import importlib.abc
import importlib.util
import sys

from dem.core.scene import Scene
from dem.errors import InstabilityError, StepTooLargeError
from dem.model.geometry import Box, Plane, Vibration
from dem.model.materials import Interaction, Material
from dem.model.particles import Particles
from dem.version import MODEL_VERSION

#: the stable module names of the public interface → where each module lives
STABLE_NAMES = {"dem.scenes": "dem.banana.presets", "dem.screening": "dem.banana.sieving",
                "dem.campaign": "dem.study.campaign"}


class _StableNames(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports ``dem.scenes`` (and the other STABLE_NAMES) as the module it names, loaded once."""

    def find_spec(self, name, path=None, target=None):
        return importlib.util.spec_from_loader(name, self) if name in STABLE_NAMES else None

    def create_module(self, spec):
        module = importlib.import_module(STABLE_NAMES[spec.name])
        spec.loader_state = module.__spec__                # the import system replaces it
        return module

    def exec_module(self, module):
        module.__spec__ = module.__spec__.loader_state


sys.meta_path.insert(0, _StableNames())


def __getattr__(name):
    """``dem.scenes``, ``dem.screening``, ``dem.campaign`` without importing them first."""
    if f"dem.{name}" in STABLE_NAMES:
        return importlib.import_module(f"dem.{name}")
    raise AttributeError(f"module 'dem' has no attribute {name!r}")


def run(scene: Scene, threads: int | None = None):
    """Simulate ``scene`` and return its xarray.Dataset: a scene with a screen deck gives the
    screen's dataset (``dem.banana.screen_run.run_screen``: per-particle fate, products,
    η), any other the trajectories (``dem.core.trajectory.run``). ``threads``: of the step
    (None: every core numba may use); the results are the same for any count."""
    if scene.screen is not None:
        from dem.banana.screen_run import run_screen
        return run_screen(scene, threads=threads)
    from dem.core.trajectory import run as run_trajectories
    return run_trajectories(scene, threads=threads)


__all__ = ["Box", "Interaction", "InstabilityError", "MODEL_VERSION", "Material", "Particles",
           "Plane", "Scene", "StepTooLargeError", "Vibration", "run", "campaign", "scenes", "screening"]
