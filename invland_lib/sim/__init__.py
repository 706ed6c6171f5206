"""Layer 1, physics: parameters, the MJCF model, motors, the simulator, sensing and rendering.

May import: ``invland_lib.facts`` and ``invland_lib.provenance`` only (never ``envs`` or anything
downstream; ``make lint`` checks it).

Offers: :class:`RobotParams`, :class:`MotorParams`, :class:`WorldParams`, :class:`Randomization`
(``params``), :func:`build_model` (``model``), :class:`Mixer` (``motors``), :class:`LandingSim`,
:func:`fly_scripted` and :class:`Outcome` (``simulator``), :class:`SurfaceFrame` (``surface``: a landing
plane at any inclination, docs/reference.md §3.1), :func:`cues` and :func:`observe`
(``sensing``), :func:`render_frame` and :func:`render_landing_clip` (``render``, needs a GL backend,
imported on demand); the physics engines below the simulator (``engines``: MuJoCo, and ODE as the
authors' Gazebo world, imported on demand).
"""

from invland_lib.sim.model import build_model
from invland_lib.sim.motors import Mixer
from invland_lib.sim.params import GRAVITY, MotorParams, Randomization, RobotParams, WorldParams, gear_preset
from invland_lib.sim.sensing import SensorNoise, cues, observe
from invland_lib.sim.simulator import LandingSim, Outcome, fly_scripted
from invland_lib.sim.surface import SurfaceFrame

__all__ = [
    "GRAVITY",
    "LandingSim",
    "Mixer",
    "MotorParams",
    "Outcome",
    "Randomization",
    "RobotParams",
    "SensorNoise",
    "SurfaceFrame",
    "WorldParams",
    "build_model",
    "cues",
    "fly_scripted",
    "gear_preset",
    "observe",
]
