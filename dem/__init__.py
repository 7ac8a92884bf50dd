"""A compact numba DEM engine and the banana-screen study built on it."""
from .errors import InstabilityError, StepTooLargeError
from .geometry import Box, Plane, Vibration
from .materials import Interaction, Material
from .particles import Particles
from .runner import run
from .scene import Scene
from .version import MODEL_VERSION
from . import scenes, screening  # noqa: E402  (dem.scenes.banana_screen, dem.screening.efficiency)

__all__ = ["Box", "Interaction", "InstabilityError", "MODEL_VERSION", "Material", "Particles",
           "Plane", "Scene", "StepTooLargeError", "Vibration", "run", "scenes", "screening"]
