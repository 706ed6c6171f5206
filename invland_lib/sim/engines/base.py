"""What a physics engine does for :class:`~invland_lib.sim.simulator.LandingSim`.

The simulator keeps everything that is not physics: the motor commands and their lag time
constants (motors.py), the approach controller, the flip and the 90-degree cut, sensing, the
episode rules and the outcome. An engine owns the physical state and moves it: the robot's
bodies and joints, the hip springs, the ceiling, contacts, pinning a pad (the Velcro) and turning
rotor thrusts into forces. The two engines (MuJoCo, and ODE set up as the authors' Gazebo world,
docs/reference.md §11.2) build the same robot from the same :class:`RobotParams`.

The landing surface may be turned from the ceiling to any inclination (docs/reference.md §3.1,
:mod:`invland_lib.sim.surface`): the engine simulates in the world, gravity -z and the plane turned,
and reports the state in the surface frame S, in which the plane is the ceiling's z = h faced from
below. For the ceiling S is the world frame, and nothing is converted.

State is read through arrays the engine updates in place at every step, so that the simulator's
per-step rules cost a few scalar reads:

* ``qpos`` (7): the base frame's origin in S (m) and its orientation against S as a unit
  quaternion (w, x, y, z), the layout of a MuJoCo free joint;
* ``qvel`` (6): that origin's linear velocity (S axes, m/s) and the base's angular
  velocity in body axes (rad/s);
* ``touch`` (10): > 0 for each part that touched the ceiling in the last step, in the order of
  ``IMPACT_PARTS`` (the two boxes, the four pads, the four leg rods);
* ``thrust`` (4): each rotor's thrust now (the lag's state), N.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from invland_lib.sim.params import LEG_NAMES
from invland_lib.sim.surface import SurfaceFrame

# Touch order (the parts a first impact is named by): the boxes, the pads, the leg rods.
IMPACT_PARTS = ("body", "base", *(f"pad_{n}" for n in LEG_NAMES), *(f"leg_{n}" for n in LEG_NAMES))


@runtime_checkable
class Engine(Protocol):
    """The physics below :class:`LandingSim` (module docstring)."""

    name: str
    dt: float  # physics step, s
    surface: SurfaceFrame  # the landing surface (WorldParams.surface_angle_deg unless set_surface)
    qpos: np.ndarray
    qvel: np.ndarray
    touch: np.ndarray
    thrust: np.ndarray

    @property
    def time(self) -> float:
        """Simulated time since the reset, s (a sum of steps, as MuJoCo keeps it)."""
        ...

    def set_surface(self, frame: SurfaceFrame) -> None:
        """Land on the surface ``frame`` from the next reset on (the state of S follows)."""
        ...

    def reset(
        self, total_mass_kg: float, total_iyy: float, qpos: np.ndarray, lin_vel: np.ndarray, thrust_n: np.ndarray
    ) -> None:
        """Start over: the robot with these totals (the base absorbs the change, docs/reference.md
        §7), its legs at rest, the base at ``qpos`` moving at ``lin_vel`` (both in S) without rotation, no pad
        pinned, the rotors at ``thrust_n``, time 0."""
        ...

    def set_motor_command(self, command_n: np.ndarray, tau_s: np.ndarray) -> None:
        """Rotor thrust commands, held until the next call, and each lag's time constant for them."""
        ...

    def step(self) -> int:
        """One physics step; returns the number of contacts found in it (0: nothing touched)."""
        ...

    def rotation(self) -> np.ndarray:
        """The base's rotation matrix (S from body), 3x3."""
        ...

    def pin(self, pad: int) -> None:
        """Fix pad ``pad``'s centre to the surface where it is now, from the next step on."""
        ...

    def diverged(self) -> bool:
        """Whether the physics broke down since the reset (docs/reference.md §11.1)."""
        ...

    def hip_angles(self) -> np.ndarray:
        """Each leg's hip angles now, (4, 2): (splay, swing) in rad from the springs' rest, in
        ``LEG_NAMES`` order (zeros for rigid legs). Read-only: for traces (docs/reference.md §11.5)."""
        ...
