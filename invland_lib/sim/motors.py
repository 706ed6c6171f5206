"""Motor model: the mixer and the first-order thrust lag (docs/reference.md §2).

Rotor order and geometry follow :mod:`invland_lib.model`: rotors on the diagonals
(fl, rl, rr, fr) at (+-32.5, +-32.5, +14) mm, with alternating spin. Body moments are about the
body axes (x forward, y left, z up), in N m. A nose-up flip moment ``My`` (docs/reference.md §2: the positive flip
moment) is a *negative* torque about +y, made by the front rotor pair.

The lag itself runs inside MuJoCo (each actuator is a ``filterexact`` filter on its thrust); this
module picks each filter's time constant: the rising one while a motor spins up, the falling one
while it spins down. Between command changes each motor approaches its command monotonically, so
one time constant per interval is the exact asymmetric first-order lag.
"""

from __future__ import annotations

import math

import numpy as np

from invland_lib.sim.model import DIAGONALS, ROTOR_SPIN
from invland_lib.sim.params import MotorParams, RobotParams


def allocation_matrix(robot: RobotParams, motors: MotorParams) -> np.ndarray:
    """Map rotor thrusts f (N) to (collective N, tau_x, tau_y, tau_z in N m).

    Thrust f_i along +z at (x_i, y_i) gives tau = r x F = (y_i f_i, -x_i f_i, 0); the rotor's
    reaction torque adds spin_i * k * f_i about z.
    """
    x = DIAGONALS[:, 0] * robot.rotor_arm_m
    y = DIAGONALS[:, 1] * robot.rotor_arm_m
    return np.vstack([np.ones(4), y, -x, ROTOR_SPIN * motors.yaw_torque_per_n])


class Mixer:
    """(collective thrust, body moments) -> four rotor thrusts, with clipping.

    When a moment asks for a negative rotor thrust, every rotor is raised by the same amount:
    equal thrust on all four adds no moment (the spins cancel), so the moments survive and only
    the collective grows. A pure flip moment with zero collective thus comes out as one rotor
    pair pushing and the other off (docs/reference.md §2). Thrusts are then clipped to
    [0, max_thrust_n].
    """

    def __init__(self, robot: RobotParams | None = None, motors: MotorParams | None = None):
        self.robot = robot or RobotParams()
        self.motors = motors or MotorParams()
        self.matrix = allocation_matrix(self.robot, self.motors)
        self.inverse = np.linalg.inv(self.matrix)

    def mix(self, thrust_n: float, tau_x_nm: float = 0.0, tau_y_nm: float = 0.0, tau_z_nm: float = 0.0) -> np.ndarray:
        for name, value in (
            ("thrust_n", thrust_n),
            ("tau_x_nm", tau_x_nm),
            ("tau_y_nm", tau_y_nm),
            ("tau_z_nm", tau_z_nm),
        ):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if thrust_n < 0:
            raise ValueError(f"thrust_n must be >= 0, got {thrust_n!r}")
        limit = self.motors.collective_limit_frac * 4 * self.motors.max_thrust_n
        thrust = min(thrust_n, limit)
        f = self.inverse @ np.array([thrust, tau_x_nm, tau_y_nm, tau_z_nm])
        low = f.min()
        if low < 0:
            f = f - low
        return np.clip(f, 0.0, self.motors.max_thrust_n)

    def flip(self, my_nmm: float) -> np.ndarray:
        """Rotor thrusts for a nose-up flip moment of ``my_nmm`` (N mm), collective zero."""
        if not math.isfinite(my_nmm) or not 0.0 <= my_nmm <= self.max_flip_moment_nmm():
            raise ValueError(f"my_nmm must be in [0, {self.max_flip_moment_nmm():.2f}] N mm, got {my_nmm!r}")
        return self.mix(0.0, 0.0, -my_nmm * 1e-3, 0.0)

    def moments(self, f: np.ndarray) -> np.ndarray:
        """(collective, tau_x, tau_y, tau_z) produced by rotor thrusts ``f``."""
        return self.matrix @ np.asarray(f, dtype=float)

    def max_flip_moment_nmm(self) -> float:
        """One rotor pair at full thrust: 2 * f_max * arm (about 9.6 N mm, docs/reference.md §2)."""
        return 2 * self.motors.max_thrust_n * self.robot.rotor_arm_m * 1e3


def lag_time_constants(command_n: np.ndarray, thrust_n: np.ndarray, motors: MotorParams) -> np.ndarray:
    """Per-motor time constant for the next constant-command interval: rise or fall."""
    return np.where(np.asarray(command_n) >= np.asarray(thrust_n), motors.tau_rise_s, motors.tau_fall_s)
