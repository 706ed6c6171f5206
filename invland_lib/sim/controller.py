"""The authors' approach controller: the translational law of their geometric tracking controller.

Up to the trigger, the authors' robot was flown by a geometric tracking controller (GTC) in
velocity mode, with the gains their simulation loaded (docs/reference.md §10.5):

    F = -Kd (v - v_d) - Ki e_I + m_ctrl g e3,      e_I = integral of (p - p_d) dt, clamped per axis

with the position term switched off (velocity mode) but the integral term left on, and the home
point p_d at the world origin, so e_I integrates the robot's own position from the launch on.
The body's z axis is steered toward F (b3_d = F / |F|) by the attitude law
M = -kR e_R - kOmega Omega, and the rotors give the thrust F . b3 along the body's z axis.

The robot flies in the world's x-z plane, so the attitude is a single turn ``theta`` about +y
(nose-down positive: it takes body z toward +x) and e_R reduces to sin(theta - theta_d). This
module is pure arithmetic, no physics: :class:`~invland_lib.sim.simulator.LandingSim` reads the
state, calls :meth:`ApproachController.update` at each 100 Hz tick and mixes its output into rotor
commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from invland_lib.sim.params import GRAVITY, GtcGains


@dataclass(frozen=True)
class ControlOutput:
    """What the controller asks for: thrust along body z (N) and the moment about +y (N m, nose-down +)."""

    thrust_n: float
    tau_y_nm: float
    theta_d_rad: float  # the attitude it steers toward (turn about +y)


class ApproachController:
    """The GTC's translational law in velocity mode, with its integral term (module docstring)."""

    def __init__(self, gains: GtcGains, ctrl_mass_kg: float):
        self.gains = gains
        self.ctrl_mass_kg = float(ctrl_mass_kg)
        self.vel_d = (0.0, 0.0)
        self.e_int = [0.0, 0.0]  # (x, z), m s

    def reset(self, vel_d_x: float, vel_d_z: float) -> None:
        """A new approach at the commanded world velocity; the integral starts at zero (§10.5)."""
        self.vel_d = (float(vel_d_x), float(vel_d_z))
        self.e_int = [0.0, 0.0]

    def update(
        self, x: float, z: float, vx: float, vz: float, theta: float, omega_y: float, dt: float
    ) -> ControlOutput:
        """One control update from the world position (m) and velocity (m/s), the turn ``theta``
        about +y (rad, nose-down +) and its rate (rad/s); ``dt`` is the time since the last update (s)."""
        g = self.gains
        # e_I integrates the position error against the home point at the origin, clamped per axis.
        ix = min(max(self.e_int[0] + x * dt, -g.i_limit_xy), g.i_limit_xy)
        iz = min(max(self.e_int[1] + z * dt, -g.i_limit_z), g.i_limit_z)
        self.e_int = [ix, iz]
        fx = -g.kd_xy * (vx - self.vel_d[0]) - g.ki_xy * ix
        fz = -g.kd_z * (vz - self.vel_d[1]) - g.ki_z * iz + self.ctrl_mass_kg * GRAVITY
        theta_d = math.atan2(fx, fz)
        thrust = fx * math.sin(theta) + fz * math.cos(theta)  # F . b3
        tau_y = -g.kr_y * math.sin(theta - theta_d) - g.komega_y * omega_y
        return ControlOutput(max(thrust, 0.0), tau_y, theta_d)
