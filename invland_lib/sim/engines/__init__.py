"""Physics engines below :class:`~invland_lib.sim.simulator.LandingSim` (``base.Engine``).

``"mujoco"`` (the default, :mod:`.mujoco_engine`) and ``"ode"`` (stock ODE 0.16 set up as the
authors' Gazebo world, :mod:`.ode_engine`, docs/reference.md §11.2; imported only when asked for,
since it needs the system library libode).
"""

from __future__ import annotations

from invland_lib.sim.engines.base import IMPACT_PARTS, Engine
from invland_lib.sim.params import MotorParams, RobotParams, WorldParams

ENGINES = ("mujoco", "ode")

__all__ = ["ENGINES", "IMPACT_PARTS", "Engine", "make_engine"]


def make_engine(name: str, robot: RobotParams, motors: MotorParams, world: WorldParams, thrust_gain: float) -> Engine:
    """The engine called ``name`` (one of :data:`ENGINES`) for this robot, its motors and world."""
    if name == "mujoco":
        from invland_lib.sim.engines.mujoco_engine import MujocoEngine

        return MujocoEngine(robot, motors, world, thrust_gain)
    if name == "ode":
        from invland_lib.sim.engines.ode_engine import OdeEngine

        return OdeEngine(robot, motors, world, thrust_gain)
    raise ValueError(f"unknown engine {name!r}; choose one of {list(ENGINES)}")
