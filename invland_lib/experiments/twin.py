"""A *hardware twin*: a simulated stand-in for the real Crazyflie flights of the paper's one-shot transfer.

**It flies no real robot**: every twin trial is a MuJoCo simulation, and none of its numbers is a
measurement of hardware. **It is not the training simulator either.** It is the same MuJoCo robot
deliberately made to differ from what the policy was trained on, in the ways the real test flights (paper Sec. III-B,
docs/reference.md §8.4 differ from the simulation, so that a trained policy
can be flown on it exactly once, with no further training, as the authors flew theirs:

* **Observations from a motion-capture pipeline** (the paper emulated the cues from Vicon data
  streamed at 100 Hz). Each 10 ms the pipeline measures the robot's height and velocity with
  Gaussian noise (``position_noise_std_m`` on the height, ``velocity_noise_std_mps`` on Vx and Vz,
  independent per sample) and computes tau, theta_x and D_ceil from those with
  :func:`invland_lib.sim.sensing.cues`; the policy sees the cue of ``latency_s`` ago (default 10 ms,
  one decision period: mocap processing and the radio link). The real latency is not known, so
  :func:`latency_sweep` flies the twin at each of :data:`LATENCY_SWEEP_S` (0-30 ms on the mocap's
  10 ms grid) and :func:`latency_table` gives, per latency, the four-leg rate and the share of
  failures with body contact, which the paper's flights did not show (paper Sec. III-B). The
  training env instead sees clean cues of the current state.
* **Motors off by plausible amounts**: the first-order lag's time constants scaled by
  ``tau_rise_scale`` / ``tau_fall_scale`` and a ``thrust_gain`` < 1 (a flip command yields that
  fraction of the moment asked for; the approach still holds its velocity on feedback).
* **Mass and pitch inertia outside the training randomization**: training draws
  mass ~ N(38.1 g, 0.5 g) and Iyy ~ N(30.46e-6, 1.5e-6) kg m^2; the twin draws each with an offset
  of 2-3 of those standard deviations (uniform magnitude, random sign, independently per
  parameter and per trial), i.e. a robot whose identification is off by more than training
  ever showed it.
* **An acceleration-limited approach**: the real robot starts from hover in a room with a floor
  (z = 0) and a ceiling (2.1 m), accelerates along the flight direction at at most
  ``max_accel_mps2`` and must then fly tau_0 = 0.4 s at constant velocity before the policy runs
  (the training launch state). Conditions whose start would lie below ``floor_clearance_m`` are
  infeasible (:func:`feasible`); this is why "only a sub-region of the trained velocity and
  flight angle conditions could be tested" (paper Sec. III-B). The arrival velocity carries a
  small tracking error (``speed_error_frac``, ``angle_error_deg``).

Why ``max_accel_mps2 = 3``: with the collective clamped to 90% of 4 x 15 g, the NL robot (38.1 g)
has a thrust-to-weight of 1.42, so straight up it can accelerate at most 0.42 g = 4.1 m/s^2;
a trajectory tracker keeps roughly a quarter of that in reserve for attitude and position
control, which leaves about 3 m/s^2. With it the paper's three named trials (2.25 m/s at 70 deg,
2.75 and 2.50 m/s at 40 deg) are feasible, (3.5 m/s, 90 deg) is not, and at most about 2.3 m/s
is reachable straight up: a sub-region, as in the paper's Fig. 4b.

Usage::

    env = HardwareTwinEnv(TwinConfig())            # same spaces and step() as InvertedLandingEnv
    trials = twin_trials(policy, None, 5, seed=0)  # the feasible cells of a coarse grid, 5 trials each
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.eval.regions import ROBUST_LOW_PHI_MAX_DEG, ROBUST_STEEP_PHI_MIN_DEG
from invland_lib.eval.sweep import run_episode, trial_seed
from invland_lib.hardware.trials import outcome as trial_outcome
from invland_lib.learn.policies import Policy
from invland_lib.sim.params import MotorParams, Randomization, RobotParams, WorldParams
from invland_lib.sim.sensing import OBS_HIGH, OBS_LOW, TAU_MAX_S, cues

MOCAP_PERIOD_S = 0.01  # the paper's Vicon stream: 100 Hz
# Training's domain randomization (docs/reference.md §1; Randomization/RobotParams defaults): the twin's
# offsets are measured in these standard deviations.
TRAINING_MASS_KG = RobotParams().total_mass_kg
TRAINING_IYY = RobotParams().total_inertia[1]
TRAINING_MASS_STD_KG = Randomization().mass_std_kg
TRAINING_IYY_STD = Randomization().iyy_std
#: The latencies :func:`latency_sweep` flies by default: 0-30 ms, every mocap period (a latency is a
#: whole number of 10 ms samples, :class:`TwinConfig`).
LATENCY_SWEEP_S = (0.0, 0.01, 0.02, 0.03)
# Default conditions of twin_trials: a coarse version of the paper's Fig. 4a grid.
COARSE_V_GRID = tuple(np.round(np.arange(1.5, 3.5 + 1e-9, 0.25), 3))
COARSE_PHI_GRID = tuple(np.round(np.arange(30.0, 90.0 + 1e-9, 10.0), 3))


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class TwinConfig:
    """How the hardware twin differs from the training simulator. Defaults: module docstring."""

    # Observation pipeline (motion capture at 100 Hz).
    latency_s: float = 0.010
    """Age of the state behind each observation, s; a multiple of the 10 ms mocap period."""
    position_noise_std_m: float = 0.001
    """Std of the Gaussian error on the measured height, m (Vicon: about 1 mm)."""
    velocity_noise_std_mps: float = 0.03
    """Std of the Gaussian error on each measured velocity component Vx, Vz, m/s."""
    # Motors.
    tau_rise_scale: float = 1.1
    """Factor on the motor lag's rising time constant (training: 0.05 s)."""
    tau_fall_scale: float = 1.1
    """Factor on the motor lag's falling time constant (training: 0.15 s)."""
    thrust_gain: float = 0.97
    """Real thrust per commanded thrust, dimensionless (training: 1)."""
    # Mass properties, as |offset| ranges in training standard deviations (0.5 g, 1.5e-6 kg m^2).
    mass_offset_std: tuple[float, float] = (2.0, 3.0)
    """(min, max) of |mass - 38.1 g| in training std (0.5 g); sign random per trial."""
    iyy_offset_std: tuple[float, float] = (2.0, 3.0)
    """(min, max) of |Iyy - 30.46e-6| in training std (1.5e-6 kg m^2); sign random per trial."""
    # Approach.
    max_accel_mps2: float = 3.0
    """Largest acceleration along the flight direction during the run-up, m/s^2."""
    floor_clearance_m: float = 0.3
    """Lowest hover height of the CoM at the start of the run-up (floor at z = 0), m."""
    speed_error_frac: float = 0.02
    """Std of the relative error of the arrival speed, dimensionless (0.02 = 2%)."""
    angle_error_deg: float = 1.0
    """Std of the error of the arrival flight angle, deg (clipped to <= 90 deg)."""

    def __post_init__(self) -> None:
        for name in (
            "latency_s",
            "position_noise_std_m",
            "velocity_noise_std_mps",
            "floor_clearance_m",
            "speed_error_frac",
            "angle_error_deg",
        ):
            if _finite(name, getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        periods = self.latency_s / MOCAP_PERIOD_S
        if abs(periods - round(periods)) > 1e-6:
            raise ValueError(
                f"latency_s must be a multiple of the {MOCAP_PERIOD_S * 1e3:g} ms mocap period, got {self.latency_s!r}"
            )
        for name in ("tau_rise_scale", "tau_fall_scale", "max_accel_mps2"):
            if _finite(name, getattr(self, name)) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.2 <= _finite("thrust_gain", self.thrust_gain) <= 2.0:
            raise ValueError(f"thrust_gain must be in [0.2, 2], got {self.thrust_gain!r}")
        if self.speed_error_frac >= 0.5:
            raise ValueError(
                f"speed_error_frac must be < 0.5 (a tracking error, not a different speed), "
                f"got {self.speed_error_frac!r}"
            )
        for name in ("mass_offset_std", "iyy_offset_std"):
            pair = getattr(self, name)
            try:
                lo, hi = (_finite(name, pair[0]), _finite(name, pair[1]))
            except (TypeError, IndexError):
                raise ValueError(f"{name} must be a (min, max) pair, got {pair!r}") from None
            if len(pair) != 2 or not 0 <= lo <= hi:
                raise ValueError(f"{name} must be a (min, max) pair with 0 <= min <= max, got {pair!r}")
            object.__setattr__(self, name, (lo, hi))  # normalise lists from YAML/JSON to tuples
        # A mass offset of 4+ std would make the robot lighter than its parts (legs, pads): refuse
        # nonsense early rather than in set_base_inertial.
        if self.mass_offset_std[1] * TRAINING_MASS_STD_KG >= 0.5 * TRAINING_MASS_KG:
            raise ValueError(f"mass_offset_std {self.mass_offset_std!r} exceeds half the robot's mass")
        if self.iyy_offset_std[1] * TRAINING_IYY_STD >= 0.5 * TRAINING_IYY:
            raise ValueError(f"iyy_offset_std {self.iyy_offset_std!r} exceeds half the robot's Iyy")

    @property
    def latency_steps(self) -> int:
        """Latency in 10 ms mocap samples (= decision periods)."""
        return int(round(self.latency_s / MOCAP_PERIOD_S))

    def motors(self, base: MotorParams | None = None) -> MotorParams:
        """The twin's motors: ``base`` (training's by default) with the lags scaled."""
        base = base or MotorParams()
        return replace(
            base, tau_rise_s=base.tau_rise_s * self.tau_rise_scale, tau_fall_s=base.tau_fall_s * self.tau_fall_scale
        )

    def draw_mass_properties(self, rng: np.random.Generator) -> tuple[float, float]:
        """(total mass kg, total Iyy kg m^2) for one trial: each 2-3 training std off, random sign."""
        k = rng.uniform(*self.mass_offset_std) * rng.choice((-1.0, 1.0))
        j = rng.uniform(*self.iyy_offset_std) * rng.choice((-1.0, 1.0))
        return TRAINING_MASS_KG + k * TRAINING_MASS_STD_KG, TRAINING_IYY + j * TRAINING_IYY_STD

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


# ------------------------------------------------------------------------------ feasibility
@dataclass(frozen=True)
class ApproachPlan:
    """The run-up to one condition: hover start, full acceleration, tau_0 of constant velocity."""

    v_mps: float
    phi_deg: float
    accel_time_s: float  # V / a
    accel_distance_m: float  # V^2 / (2 a), along the flight direction
    climb_m: float  # sensor's climb from the hover start to the ceiling (run-up + tau_0 cruise)
    start_height_m: float  # CoM height at the hover start (floor at 0)
    floor_clearance_m: float

    @property
    def feasible(self) -> bool:
        return self.start_height_m >= self.floor_clearance_m - 1e-12

    @property
    def margin_m(self) -> float:
        """Start height above the required clearance (negative: infeasible)."""
        return self.start_height_m - self.floor_clearance_m


def approach_plan(
    v_mps: float,
    phi_deg: float,
    cfg: TwinConfig | None = None,
    world: WorldParams | None = None,
    robot: RobotParams | None = None,
) -> ApproachPlan:
    """Where the run-up to (V, phi) must start so that the robot arrives at tau_0 at speed V."""
    cfg, world, robot = cfg or TwinConfig(), world or WorldParams(), robot or RobotParams()
    v, phi = _finite("v_mps", v_mps), _finite("phi_deg", phi_deg)
    if v <= 0 or not 0 < phi <= 90:
        raise ValueError(
            f"condition (V={v_mps!r} m/s, phi={phi_deg!r} deg) is impossible: V must be > 0 and phi in (0, 90] deg"
        )
    s = math.sin(math.radians(phi))
    a = cfg.max_accel_mps2
    accel_distance = v * v / (2.0 * a)
    # Run-up along the flight line, then tau_0 at constant Vz: the launch state of the training sim.
    climb = s * accel_distance + world.tau0_s * v * s
    start = world.ceiling_height_m - robot.sensor_height_m - climb
    return ApproachPlan(v, phi, v / a, accel_distance, climb, start, cfg.floor_clearance_m)


def feasible(v_mps: float, phi_deg: float, cfg: TwinConfig | None = None, world: WorldParams | None = None) -> bool:
    """Can the acceleration-limited robot reach (V, phi) with tau_0 of constant velocity left?"""
    return approach_plan(v_mps, phi_deg, cfg, world).feasible


def max_speed_mps(
    phi_deg: float, cfg: TwinConfig | None = None, world: WorldParams | None = None, robot: RobotParams | None = None
) -> float:
    """The fastest feasible approach at flight angle ``phi_deg`` (closed form of :func:`feasible`)."""
    cfg, world, robot = cfg or TwinConfig(), world or WorldParams(), robot or RobotParams()
    s = math.sin(math.radians(_finite("phi_deg", phi_deg)))
    height = world.ceiling_height_m - robot.sensor_height_m - cfg.floor_clearance_m
    a, t0 = cfg.max_accel_mps2, world.tau0_s
    # s (V^2 / 2a + t0 V) = height  ->  V = a (-t0 + sqrt(t0^2 + 2 height / (a s)))
    return a * (-t0 + math.sqrt(t0 * t0 + 2.0 * height / (a * s)))


def feasible_region(
    v_values: Iterable[float] = COARSE_V_GRID,
    phi_values: Iterable[float] = COARSE_PHI_GRID,
    cfg: TwinConfig | None = None,
    world: WorldParams | None = None,
) -> pd.DataFrame:
    """One row per (V, phi) cell: ``v_mps, phi_deg, feasible, start_height_m, margin_m``."""
    rows = []
    for v in v_values:
        for phi in phi_values:
            plan = approach_plan(float(v), float(phi), cfg, world)
            rows.append(
                {
                    "v_mps": float(v),
                    "phi_deg": float(phi),
                    "feasible": plan.feasible,
                    "start_height_m": plan.start_height_m,
                    "margin_m": plan.margin_m,
                }
            )
    return pd.DataFrame(rows, columns=["v_mps", "phi_deg", "feasible", "start_height_m", "margin_m"])


def _require_feasible(v: float, phi: float, cfg: TwinConfig, world: WorldParams) -> None:
    plan = approach_plan(v, phi, cfg, world)
    if not plan.feasible:
        raise ValueError(
            f"condition (V={v:g} m/s, phi={phi:g} deg) is infeasible on the hardware twin: reaching it at "
            f"{cfg.max_accel_mps2:g} m/s^2 with {world.tau0_s:g} s of constant velocity left needs a start "
            f"{plan.start_height_m:.3f} m above the floor (minimum {cfg.floor_clearance_m:g} m); the fastest "
            f"feasible speed at {phi:g} deg is {max_speed_mps(phi, cfg, world):.2f} m/s"
        )


# ------------------------------------------------------------------------------ the env
class HardwareTwinEnv(InvertedLandingEnv):
    """:class:`InvertedLandingEnv` with the twin's robot, motors, observations and approach.

    Same spaces and step semantics. Differences (see :class:`TwinConfig`): observations are
    delayed noisy mocap cues; the motors are slower and weaker; mass and Iyy are drawn outside
    the training randomization (``reset`` options ``total_mass_kg`` / ``total_iyy`` override the
    draw); the condition must be feasible for the acceleration-limited run-up (ValueError naming
    it otherwise) and is flown with a small tracking error. With no condition, one is drawn
    uniformly from the feasible part of ``v_range_mps`` x ``phi_range_deg``.

    ``info`` holds the commanded condition (``v_cmd_mps``, ``phi_cmd_deg``) besides the flown one
    (``v_mps``, ``phi_deg``). Constructor options of the training env that the twin defines itself
    (``obs_noise_std``, ``domain_randomization``, ``randomization``) are refused.
    """

    def __init__(self, cfg: TwinConfig | None = None, **kwargs: Any):
        for key in ("obs_noise_std", "domain_randomization", "randomization", "thrust_gain"):
            if kwargs.get(key) is not None:
                raise ValueError(f"HardwareTwinEnv sets {key} itself (see TwinConfig); do not pass it")
        self.twin = cfg or TwinConfig()
        # The twin's motors are the training motors made slower and weaker; masses come from
        # the twin's own out-of-distribution draw, not from domain randomization.
        kwargs["motors"] = self.twin.motors(kwargs.get("motors") or MotorParams())
        # The twin's mocap and run-up model count from a launch on a decision tick (its own timeline).
        kwargs.setdefault("decision_phase", 0.0)
        super().__init__(domain_randomization=False, thrust_gain=self.twin.thrust_gain, **kwargs)
        if abs(self.sim.world.decision_dt_s - MOCAP_PERIOD_S) > 1e-12:
            raise ValueError(
                f"the twin's mocap runs at the decision rate (100 Hz); world.decision_dt_s is "
                f"{self.sim.world.decision_dt_s!r}"
            )
        if self.condition is not None:
            _require_feasible(*self.condition, self.twin, self.sim.world)
        else:
            self._check_range_has_feasible()
        self._history: deque[np.ndarray] = deque(maxlen=self.twin.latency_steps + 1)
        self._cmd: tuple[float, float] = (math.nan, math.nan)

    def _check_range_has_feasible(self) -> None:
        v_lo, _ = self.v_range_mps
        phi_lo, _ = self.phi_range_deg
        # The slowest, shallowest corner needs the least height: if it fails, everything does.
        if not feasible(v_lo, phi_lo, self.twin, self.sim.world):
            raise ValueError(
                f"no condition in V {self.v_range_mps} m/s x phi {self.phi_range_deg} deg is "
                "feasible on the hardware twin"
            )

    def _draw_condition(self, rng: np.random.Generator) -> tuple[float, float]:
        for _ in range(10_000):
            v, phi = rng.uniform(*self.v_range_mps), rng.uniform(*self.phi_range_deg)
            if feasible(v, phi, self.twin, self.sim.world):
                return float(v), float(phi)
        raise RuntimeError("could not draw a feasible condition in 10000 tries")

    # ---------------------------------------------------------------------------------- gym
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        gym.Env.reset(self, seed=seed)  # seed np_random here; the base reset below must not reseed
        options = dict(options or {})
        rng = self.np_random
        if "condition" in options:
            v, phi = (float(x) for x in options["condition"])
        elif self.condition is not None:
            v, phi = self.condition
        else:
            v, phi = self._draw_condition(rng)
        _require_feasible(v, phi, self.twin, self.sim.world)
        self._cmd = (v, phi)
        cfg = self.twin
        # Tracking error of the run-up controller on arrival; the sim launches forward only.
        v_act = v * (1.0 + cfg.speed_error_frac * rng.standard_normal())
        phi_act = min(phi + cfg.angle_error_deg * rng.standard_normal(), 90.0)
        mass, iyy = cfg.draw_mass_properties(rng)
        if options.get("total_mass_kg") is not None:
            mass = float(options["total_mass_kg"])
        if options.get("total_iyy") is not None:
            iyy = float(options["total_iyy"])
        # The run-up steers to the planned point (tau_0 of the commanded speed); the velocity is off.
        w = self.sim.world
        planned_d = w.tau0_s * v * math.sin(math.radians(phi))
        self._history.clear()  # _observe refills it with the run-up's last samples
        super().reset(
            seed=None,
            options={"condition": (v_act, phi_act), "total_mass_kg": mass, "total_iyy": iyy, "d_ceil_m": planned_d},
        )
        return self._obs.copy(), {
            "v_mps": v_act,
            "phi_deg": phi_act,
            "v_cmd_mps": v,
            "phi_cmd_deg": phi,
            "total_mass_kg": mass,
            "total_iyy": iyy,
        }

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        if terminated or truncated:
            info.update(v_cmd_mps=self._cmd[0], phi_cmd_deg=self._cmd[1], latency_s=self.twin.latency_s)
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------------------ helpers
    def _observe(self) -> np.ndarray:
        """Mocap: take this decision's noisy sample; the policy gets the cues of ``latency`` ago."""
        if not self._history:
            self._history.extend(self._pre_launch_samples())
        else:
            self._history.append(self._noisy(self._true_sample()))  # the deque drops the oldest
        d, vx, vz = self._history[0]
        return np.clip(cues(float(d), float(vz), float(vx)), OBS_LOW, OBS_HIGH).astype(np.float32)

    def _true_sample(self) -> np.ndarray:
        """(D_ceil, Vx, Vz) of the state now, without noise."""
        v = self.sim.engine.qvel
        return np.array([self.sim.ceiling_distance_m, float(v[0]), float(v[2])])

    def _noisy(self, sample: np.ndarray) -> np.ndarray:
        """What mocap reports for one true sample: noisy height (so D_ceil) and velocity."""
        cfg = self.twin
        n = self.np_random.standard_normal(3)
        return sample + np.array([cfg.position_noise_std_m, cfg.velocity_noise_std_mps, cfg.velocity_noise_std_mps]) * n

    def _pre_launch_samples(self) -> list[np.ndarray]:
        """Mocap samples of the last ``latency`` periods of the run-up, oldest first, then now.

        Before launch the robot was still accelerating at ``max_accel_mps2`` along its velocity:
        at s seconds before launch, v(s) = v0 - a s e and the position is v0 s - a s^2 / 2 back.
        """
        d0, vx0, vz0 = self._true_sample()
        speed = math.hypot(vx0, vz0)
        ex, ez = vx0 / speed, vz0 / speed
        a = self.twin.max_accel_mps2
        out = []
        for k in range(self.twin.latency_steps, 0, -1):
            s = min(k * MOCAP_PERIOD_S, speed / a)  # never earlier than the hover start
            back = speed * s - 0.5 * a * s * s
            out.append(self._noisy(np.array([d0 + back * ez, vx0 - a * s * ex, vz0 - a * s * ez])))
        out.append(self._noisy(np.array([d0, vx0, vz0])))
        return out


# ------------------------------------------------------------------------------ trials
TWIN_SEED_STREAM = 17  # twin trials draw seeds apart from the simulated sweep's


def default_conditions(cfg: TwinConfig | None = None) -> list[tuple[float, float]]:
    """The feasible cells of the coarse grid (V 1.5..3.5 m/s by 0.25, phi 30..90 deg by 10)."""
    region = feasible_region(COARSE_V_GRID, COARSE_PHI_GRID, cfg)
    return [(float(r.v_mps), float(r.phi_deg)) for r in region[region.feasible].itertuples()]


def twin_trials(
    policy: Policy,
    conditions: Sequence[tuple[float, float]] | None = None,
    trials_per_condition: int = 5,
    seed: int = 0,
    cfg: TwinConfig | None = None,
    progress: bool = False,
) -> pd.DataFrame:
    """Fly ``policy`` once per trial on the hardware twin; a table in the trial-log schema.

    Columns: ``trial_id, V_mps, phi_deg`` (the commanded condition), ``pads_attached,
    body_contact, tau_trg_s`` (the tau the policy saw when it triggered, NaN without a trigger),
    ``my_nmm, source, notes`` (flown speed and angle, mass, Iyy, true tau at the trigger, end
    reason) and ``outcome`` (:func:`invland_lib.hardware.trials.outcome`). It round-trips through
    :func:`invland_lib.hardware.trials.write_trials` / :func:`~invland_lib.hardware.trials.load_trials`.

    ``conditions`` defaults to :func:`default_conditions`; every one must be feasible (ValueError
    naming the first that is not). Trial seeds depend only on ``seed``, the condition's index and
    the trial number.
    """
    if (
        isinstance(trials_per_condition, bool)
        or not isinstance(trials_per_condition, (int, np.integer))
        or trials_per_condition < 1
    ):
        raise ValueError(f"trials_per_condition must be a positive integer, got {trials_per_condition!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    cfg = cfg or TwinConfig()
    if conditions is None:
        conditions = default_conditions(cfg)
    conds = []
    for c in conditions:
        try:
            v, phi = (float(c[0]), float(c[1]))
        except (TypeError, ValueError, IndexError):
            raise ValueError(f"each condition must be a (V m/s, phi deg) pair, got {c!r}") from None
        if len(c) != 2:
            raise ValueError(f"each condition must be a (V m/s, phi deg) pair, got {c!r}")
        _require_feasible(v, phi, cfg, WorldParams())
        conds.append((v, phi))
    if not conds:
        raise ValueError("conditions is empty")
    env = HardwareTwinEnv(cfg)
    source = f"hardware twin (invland_lib.twin, seed {int(seed)}; not a real flight)"
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(conds) * trials_per_condition, desc="twin trials", unit="trial", mininterval=1.0)
    rows = []
    try:
        for ci, (v, phi) in enumerate(conds):
            for k in range(int(trials_per_condition)):
                info, _ = run_episode(env, policy, (v, phi), seed=trial_seed(seed, ci, k, stream=TWIN_SEED_STREAM))
                rows.append(_trial_row(info, ci, k, v, phi, source))
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        env.close()
    df = pd.DataFrame(rows)
    df["outcome"] = [trial_outcome(int(p), bool(b)) for p, b in zip(df.pads_attached, df.body_contact)]
    return df


def _trial_row(info: dict[str, Any], ci: int, k: int, v: float, phi: float, source: str) -> dict[str, Any]:
    triggered = bool(info["triggered"])
    tau = float(np.clip(info["tau_trg_s"], 0.0, TAU_MAX_S)) if triggered else math.nan
    notes = (
        f"flown V={info['v_mps']:.4f} m/s phi={info['phi_deg']:.3f} deg; "
        f"mass={info['total_mass_kg'] * 1e3:.3f} g; Iyy={info['total_iyy'] * 1e6:.3f}e-6 kg m^2; "
        f"true tau at trigger={info['tau_trg_true_s']:.4f} s; end={info['end_reason']}"
    )
    return {
        "trial_id": f"twin_c{ci:03d}_V{v:.2f}_phi{phi:g}_t{k:02d}",
        "V_mps": v,
        "phi_deg": phi,
        "pads_attached": int(info["pads_attached"]),
        "body_contact": bool(info["body_contact"]),
        "tau_trg_s": tau,
        "my_nmm": float(info["my_nmm"]) if triggered else math.nan,
        "source": source,
        "notes": notes,
    }


# ------------------------------------------------------------------------------ twin vs simulation
PER_CONDITION_COLUMNS = ["V_mps", "phi_deg", "n_trials", "twin_four_leg_rate", "outcome"]


def twin_per_condition(trials: pd.DataFrame) -> pd.DataFrame:
    """One row per commanded condition of a :func:`twin_trials` table.

    Columns :data:`PER_CONDITION_COLUMNS`: the condition, its number of trials, the fraction that
    landed on four legs and its most common ``outcome`` (ties go to the outcome flown first), sorted
    by (V, phi). The table has the ``V_mps, phi_deg, outcome`` columns of a trial log, so it can be
    drawn and matched like one.
    """
    missing = [c for c in ("V_mps", "phi_deg", "outcome") if c not in trials.columns]
    if missing:
        raise ValueError(f"trials lacks column(s) {missing}")
    if trials.empty:
        raise ValueError("trials is empty")
    rows = []
    for (v, phi), grp in trials.groupby(["V_mps", "phi_deg"], sort=True):
        outcomes = list(grp["outcome"])
        counts = {o: outcomes.count(o) for o in dict.fromkeys(outcomes)}  # first-flown order
        rows.append(
            {
                "V_mps": float(v),
                "phi_deg": float(phi),
                "n_trials": len(outcomes),
                "twin_four_leg_rate": counts.get("four_leg", 0) / len(outcomes),
                "outcome": max(counts, key=counts.get),
            }
        )
    return pd.DataFrame(rows, columns=PER_CONDITION_COLUMNS)


def twin_vs_sim(per_condition: pd.DataFrame, rates: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, float]]:
    """Each twin condition beside the simulated rates of its nearest cell, and summary numbers.

    ``per_condition`` comes from :func:`twin_per_condition`, ``rates`` from
    :func:`invland_lib.eval.sweep.landing_rates`. The table is
    :func:`invland_lib.report.summary.nearest_cell_rates` plus ``twin_four_leg_rate`` and
    ``n_trials``. The summary: ``n_trials``, ``n_conditions``, ``twin_four_leg_rate`` (over all
    trials), ``sim_four_leg_rate`` (mean over the matched conditions inside the grid) and
    ``correlation`` (Pearson, over conditions inside the grid; NaN when either side is constant or
    fewer than two conditions match).
    """
    from invland_lib.eval.sweep import nearest_cell_rates

    for col in ("n_trials", "twin_four_leg_rate"):
        if col not in per_condition.columns:
            raise ValueError(f"per_condition lacks column {col!r} (make it with twin_per_condition)")
    matched = nearest_cell_rates(rates, per_condition)
    matched["n_trials"] = per_condition["n_trials"].to_numpy()
    matched["twin_four_leg_rate"] = per_condition["twin_four_leg_rate"].to_numpy()
    n = int(matched["n_trials"].sum())
    twin_rate = float((matched["twin_four_leg_rate"] * matched["n_trials"]).sum() / n) if n else math.nan
    summary = {
        "n_trials": n,
        "n_conditions": len(matched),
        "twin_four_leg_rate": twin_rate,
        "sim_four_leg_rate": float(matched["sim_four_leg_rate"].mean()),
        "correlation": float(matched["twin_four_leg_rate"].corr(matched["sim_four_leg_rate"])),
    }
    return matched, summary


# ------------------------------------------------------------------------------ latency sweep
#: Flight angles that count as low and as steep in :func:`latency_table` (deg): the bounds of the
#: claims' "low angles most robust" rule (docs/reference.md §8.8), so the twin is read as the map is.
LOW_PHI_MAX_DEG = ROBUST_LOW_PHI_MAX_DEG
STEEP_PHI_MIN_DEG = ROBUST_STEEP_PHI_MIN_DEG
LATENCY_COLUMNS = [
    "latency_ms",
    "default",
    "n_trials",
    "n_conditions",
    "four_leg_rate",
    "sim_four_leg_rate",
    "correlation",
    "n_failures",
    "two_leg_share_of_failures",
    "body_contact_share_of_failures",
    "low_phi_four_leg_rate",
    "steep_phi_four_leg_rate",
]


def latency_sweep(
    policy: Policy,
    latencies_s: Iterable[float] = LATENCY_SWEEP_S,
    conditions: Sequence[tuple[float, float]] | None = None,
    trials_per_condition: int = 3,
    seed: int = 0,
    cfg: TwinConfig | None = None,
    progress: bool = False,
) -> pd.DataFrame:
    """:func:`twin_trials` at each latency of ``latencies_s`` (s), the rest of ``cfg`` unchanged.

    Every latency flies the same conditions with the same trial seeds, so the latencies differ in
    the observation's age alone. Returns the trial tables stacked, with a ``latency_s`` column.
    """
    cfg = cfg or TwinConfig()
    lats = [float(x) for x in latencies_s]
    if not lats:
        raise ValueError("latencies_s is empty")
    if len(set(lats)) != len(lats):
        raise ValueError(f"latencies_s repeats a value: {lats}")
    tables = []
    for lat in lats:
        one = replace(cfg, latency_s=lat)  # TwinConfig checks the value (>= 0, a whole mocap period)
        trials = twin_trials(policy, conditions, trials_per_condition, seed=seed, cfg=one, progress=progress)
        tables.append(trials.assign(latency_s=lat))
    return pd.concat(tables, ignore_index=True)


def latency_table(trials: pd.DataFrame, rates: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per latency of a :func:`latency_sweep` table: the twin's outcomes against the paper's flights.

    Columns :data:`LATENCY_COLUMNS`: ``latency_ms``, ``default`` (the :class:`TwinConfig` default),
    the trials and conditions, the ``four_leg_rate``, the failures (trials not on four legs) and the
    shares of them that were two-leg landings (paper Sec. III-B: the quadrotor "still managed to
    achieve a two-leg contact without body or propeller collisions") and that had body contact, and
    the four-leg rates at low (phi <= :data:`LOW_PHI_MAX_DEG`) and steep (phi >=
    :data:`STEEP_PHI_MIN_DEG`) angles (Sec. III-B: "low flight angles result in reliable four-leg
    landings"). With ``rates`` (a simulated landing-rate map), ``sim_four_leg_rate`` and the
    per-condition ``correlation`` of :func:`twin_vs_sim` (Sec. III-B: high simulated rates go with
    four-leg landings); NaN without.
    """
    missing = [c for c in ("latency_s", "V_mps", "phi_deg", "outcome", "body_contact") if c not in trials.columns]
    if missing:
        raise ValueError(f"trials lacks column(s) {missing}; pass the table latency_sweep returns")
    if trials.empty:
        raise ValueError("trials is empty")
    default_s = TwinConfig().latency_s
    rows = []
    for lat, grp in trials.groupby("latency_s", sort=True):
        four = grp["outcome"].eq("four_leg")
        fail = grp[~four]
        low, steep = grp[grp["phi_deg"] <= LOW_PHI_MAX_DEG], grp[grp["phi_deg"] >= STEEP_PHI_MIN_DEG]
        row = {
            "latency_ms": round(float(lat) * 1e3, 6),
            "default": bool(math.isclose(float(lat), default_s, abs_tol=1e-9)),
            "n_trials": len(grp),
            "n_conditions": int(grp.groupby(["V_mps", "phi_deg"]).ngroups),
            "four_leg_rate": float(four.mean()),
            "sim_four_leg_rate": math.nan,
            "correlation": math.nan,
            "n_failures": len(fail),
            "two_leg_share_of_failures": float(fail["outcome"].eq("two_leg").mean()) if len(fail) else math.nan,
            "body_contact_share_of_failures": float(fail["body_contact"].astype(bool).mean())
            if len(fail)
            else math.nan,
            "low_phi_four_leg_rate": float(low["outcome"].eq("four_leg").mean()) if len(low) else math.nan,
            "steep_phi_four_leg_rate": float(steep["outcome"].eq("four_leg").mean()) if len(steep) else math.nan,
        }
        if rates is not None:
            _, summary = twin_vs_sim(twin_per_condition(grp), rates)
            row["sim_four_leg_rate"], row["correlation"] = summary["sim_four_leg_rate"], summary["correlation"]
        rows.append(row)
    return pd.DataFrame(rows, columns=LATENCY_COLUMNS)
