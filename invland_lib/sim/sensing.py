"""Emulated onboard sensing: (tau, theta_x, D_ceil) from the simulator's true state.

docs/reference.md §4 (the paper emulated these cues from motion capture at 100 Hz):

* ``tau = D_ceil / (Vz + 1e-3)``, clamped to [0, 10] s: time to contact with the ceiling;
* ``theta_x = Vx / D_ceil`` (1/s): the fore/aft optical-flow cue. The authors' code logged it with
  the opposite sign ("OFy"); here it is positive when flying forward, toward +x;
* ``D_ceil``: ceiling height minus the sensor's height (12 mm above the CoM), m.

On a surface other than the ceiling (docs/reference.md §3.1) the same formulas hold in its frame:
D_ceil along the plane's normal, Vz the speed along it, Vx the speed along the plane.

Two details of the authors' simulator are options of the robot and world (docs/reference.md §10.3):

* ``RobotParams.sensing_frame``: the velocities behind tau and theta_x are world-frame ("world",
  the paper) or body-frame ("body", the authors' sensor plugin). In body axes Vz is the speed
  along the body z axis, so a pitch theta with no Vx divides tau's denominator by cos(theta).
  D_ceil is the sensor's world-vertical distance to the ceiling in both.
* ``WorldParams.observation_age``: the cue comes from the last 100 Hz sensor sample, up to 10 ms
  before the decision (:meth:`~invland_lib.sim.simulator.LandingSim.sensor_reading`).

Noise is optional, Gaussian, one standard deviation per channel, added after the clean values are
computed (a noisy D does not feed into tau: each channel is its own sensor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from invland_lib.sim.simulator import LandingSim

TAU_MAX_S = 10.0
TAU_DENOM_EPS = 1e-3  # m/s, keeps tau finite at the top of a climb (authors' code)
THETA_X_LIMIT = 50.0  # 1/s: beyond any approach in the training range, keeps the Box finite
D_CEIL_RANGE_M = (-0.5, 5.0)
D_CEIL_FLOOR_M = 1e-3  # theta_x divides by D

OBS_LOW = np.array([0.0, -THETA_X_LIMIT, D_CEIL_RANGE_M[0]], dtype=np.float32)
OBS_HIGH = np.array([TAU_MAX_S, THETA_X_LIMIT, D_CEIL_RANGE_M[1]], dtype=np.float32)
OBS_NAMES = ("tau_s", "theta_x_per_s", "d_ceil_m")


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviation of additive Gaussian noise on each channel (0 = clean)."""

    tau_std_s: float = 0.0
    theta_x_std_per_s: float = 0.0
    d_ceil_std_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("tau_std_s", "theta_x_std_per_s", "d_ceil_std_m"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")

    @classmethod
    def from_sequence(cls, std: SensorNoise | tuple[float, float, float] | list[float] | None) -> SensorNoise:
        if std is None:
            return cls()
        if isinstance(std, SensorNoise):
            return std
        values = list(std)
        if len(values) != 3:
            raise ValueError(f"obs_noise_std needs one std per channel (tau, theta_x, D_ceil), got {std!r}")
        return cls(*[float(v) for v in values])

    @property
    def array(self) -> np.ndarray:
        return np.array([self.tau_std_s, self.theta_x_std_per_s, self.d_ceil_std_m])

    @property
    def enabled(self) -> bool:
        # read at every decision: the fields, not a new array (each is >= 0, so "any" is "> 0")
        return self.tau_std_s > 0 or self.theta_x_std_per_s > 0 or self.d_ceil_std_m > 0


def cues(d_ceil_m: float, vz_mps: float, vx_mps: float) -> np.ndarray:
    """Clean (tau, theta_x, D_ceil) from a ceiling distance and a velocity (docs/reference.md §4)."""
    tau = min(max(d_ceil_m / (vz_mps + TAU_DENOM_EPS), 0.0), TAU_MAX_S)
    theta_x = vx_mps / max(d_ceil_m, D_CEIL_FLOOR_M)
    theta_x = min(max(theta_x, -THETA_X_LIMIT), THETA_X_LIMIT)
    return np.array([tau, theta_x, d_ceil_m], dtype=np.float64)


def sensed_cues(sim: LandingSim) -> np.ndarray:
    """Clean (tau, theta_x, D_ceil) of the sensor sample the current decision acts on, in the
    robot's ``sensing_frame`` (docs/reference.md §4, §10.3)."""
    d_ceil, v = sim.sensor_reading(sim.robot.sensing_frame)
    return cues(d_ceil, float(v[2]), float(v[0]))


def observe(sim: LandingSim, noise: SensorNoise | None = None, rng: np.random.Generator | None = None) -> np.ndarray:
    """The policy's observation now, as float32, with optional noise, clipped to the Box."""
    obs = sensed_cues(sim)
    if noise is not None and noise.enabled:
        if rng is None:
            raise ValueError("observe() needs an rng when noise is enabled")
        obs = obs + noise.array * rng.standard_normal(3)
    # np.clip to the Box, without its dispatch cost per decision (the same values, NaN included)
    return np.minimum(np.maximum(obs, OBS_LOW), OBS_HIGH).astype(np.float32)
