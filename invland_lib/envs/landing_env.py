"""The Gymnasium environment ``invland/InvertedLanding-v0``."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from invland_lib.envs.reward import REWARD_VARIANTS, RewardTerms, episode_reward
from invland_lib.sim.params import MotorParams, Randomization, RobotParams, WorldParams, gear_preset
from invland_lib.sim.sensing import OBS_HIGH, OBS_LOW, SensorNoise, cues, observe
from invland_lib.sim.simulator import LandingSim

TRIGGER_THRESHOLD = math.tanh(1.5)  # authors: atanh(a_Trg) >= 1.5, i.e. a_Trg >= 0.905
V_RANGE_MPS = (1.5, 3.5)
PHI_RANGE_DEG = (30.0, 90.0)


def my_from_action(a_my: float, my_max_nmm: float = 8.0) -> float:
    """Map a_My in [-1, 1] to My in [0, my_max_nmm] N mm (paper, Sec. II-B)."""
    return (float(np.clip(a_my, -1.0, 1.0)) + 1.0) / 2.0 * my_max_nmm


def _check_range(name: str, rng: tuple[float, float], low: float, high: float, low_open: bool) -> tuple[float, float]:
    try:
        a, b = (float(rng[0]), float(rng[1]))
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"{name} must be a (min, max) pair, got {rng!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)) or a > b:
        raise ValueError(f"{name} must be a finite (min, max) with min <= max, got {rng!r}")
    if (a <= low if low_open else a < low) or b > high:
        bound = "(" if low_open else "["
        raise ValueError(f"{name} = {rng!r} is impossible: it must lie in {bound}{low}, {high}]")
    return a, b


class InvertedLandingEnv(gym.Env):
    """A Crazyflie 2.1 approaching a ceiling decides when to flip and how hard.

    One episode is one approach (docs/reference.md §3: the robot is launched level at
    (V, phi), V ~ U[1.5, 3.5] m/s and phi ~ U[30, 90] deg by default, 0.4 s from contact, and
    flies at constant velocity. Each step is one 100 Hz decision.

    **Observation** (``Box(3,)``, float32; :mod:`invland_lib.sensing`): time to contact tau [s],
    optical-flow cue theta_x = Vx / D_ceil [1/s], and ceiling distance D_ceil [m], with optional
    Gaussian noise per channel.

    **Action** (``Box([-1, 1]^2)``): ``(a_Trg, a_My)``. The flip triggers on the first step where
    ``a_Trg >= trigger_threshold`` (default tanh(1.5) = 0.905, the authors' value for SAC's
    squashed Gaussian) and, if a gate is set, tau <= ``tau_gate_s``. Then ``a_My`` maps linearly
    to My in [0, 8] N mm, and everything after the trigger (flip, motor cut at 90 deg, impact,
    Velcro, the end of the run) is simulated inside that one step (paper, Sec. II-B).

    **Reward** (:mod:`invland_lib.reward`): zero on every step but the trigger step, which gets
    r = 0.05 r_d + 0.1 r_tau + 0.2 r_theta + 0.65 r_legs from the outcome (paper Eqs. r_d..r_legs).
    ``reward_variant="authors_code"`` swaps in the authors' leg table. tau_trg in r_tau is the true
    time to contact at the trigger; theta_impact is the body pitch at first impact (0 if none).

    **Episode end**: always ``terminated`` (the rules end the episode; there is no time limit
    beyond them): after the trigger step; or, without a trigger, at 0.7 s, at any ceiling contact,
    or on falling away (reward 0 in all three).

    ``info`` on the last step holds the outcome record: pads attached, body contact, the
    observation (tau, theta_x, D_ceil) at the trigger, My, impact pitch, the reward terms, V, phi,
    and the drawn mass and inertia.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        v_range_mps: tuple[float, float] = V_RANGE_MPS,
        phi_range_deg: tuple[float, float] = PHI_RANGE_DEG,
        condition: tuple[float, float] | None = None,
        domain_randomization: bool = True,
        reward_variant: str = "paper",
        trigger_threshold: float = TRIGGER_THRESHOLD,
        tau_gate_s: float | None = None,
        obs_noise_std: tuple[float, float, float] | SensorNoise | None = None,
        gear: str = "NL",
        c0: float = 15.0,
        c1: float = 15.0,
        robot: RobotParams | None = None,
        motors: MotorParams | None = None,
        world: WorldParams | None = None,
        randomization: Randomization | None = None,
        thrust_gain: float = 1.0,
        render_mode: str | None = None,
    ):
        super().__init__()
        self.v_range_mps = _check_range("v_range_mps", v_range_mps, 0.0, 10.0, low_open=True)
        self.phi_range_deg = _check_range("phi_range_deg", phi_range_deg, 0.0, 90.0, low_open=True)
        if condition is not None:
            v, phi = condition
            _check_range("condition V", (v, v), 0.0, 10.0, low_open=True)
            _check_range("condition phi", (phi, phi), 0.0, 90.0, low_open=True)
            condition = (float(v), float(phi))
        self.condition = condition
        if reward_variant not in REWARD_VARIANTS:
            raise ValueError(f"unknown reward_variant {reward_variant!r}; choose one of {list(REWARD_VARIANTS)}")
        self.reward_variant = reward_variant
        if not (isinstance(trigger_threshold, (int, float)) and -1.0 < trigger_threshold < 1.0):
            raise ValueError(f"trigger_threshold must be in (-1, 1), got {trigger_threshold!r}")
        self.trigger_threshold = float(trigger_threshold)
        if tau_gate_s is not None and not (math.isfinite(tau_gate_s) and tau_gate_s > 0):
            raise ValueError(f"tau_gate_s must be > 0 or None, got {tau_gate_s!r}")
        self.tau_gate_s = tau_gate_s
        self.noise = SensorNoise.from_sequence(obs_noise_std)
        for name, value in (("c0", c0), ("c1", c1)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        self.c0, self.c1 = float(c0), float(c1)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode

        robot = robot or RobotParams(gear=gear_preset(gear))
        randomization = randomization or Randomization(enabled=bool(domain_randomization))
        self.sim = LandingSim(robot, motors, world, randomization, thrust_gain=thrust_gain)
        self.my_max_nmm = self.sim.motor_params.my_max_nmm

        self.observation_space = spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._obs = np.zeros(3, dtype=np.float32)
        self._steps = 0

    # ---------------------------------------------------------------------------------- gym
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        rng = self.np_random
        if "condition" in options:
            v, phi = options["condition"]
        elif self.condition is not None:
            v, phi = self.condition
        else:
            v = rng.uniform(*self.v_range_mps)
            phi = rng.uniform(*self.phi_range_deg)
        self.sim.launch(
            float(v),
            float(phi),
            rng=rng,
            total_mass_kg=options.get("total_mass_kg"),
            total_iyy=options.get("total_iyy"),
            d_ceil_m=options.get("d_ceil_m"),
        )
        self._steps = 0
        self._obs = self._observe()
        return self._obs.copy(), {"v_mps": float(v), "phi_deg": float(phi)}

    def step(self, action):
        if self.sim.done:
            raise RuntimeError("step() called on a finished episode; call reset()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be 2 finite numbers (a_Trg, a_My), got {action!r}")
        a = np.clip(a, -1.0, 1.0)
        self._steps += 1
        gate_open = self.tau_gate_s is None or self._obs[0] <= self.tau_gate_s
        if a[0] >= self.trigger_threshold and gate_open:
            my_nmm = my_from_action(a[1], self.my_max_nmm)
            obs_trg = self._obs.copy()
            self.sim.flip(my_nmm)
            outcome = self.sim.finish()
            terms = self._reward(outcome)
            info = self._info(outcome, terms, obs_trg)
            return self._obs.copy(), float(terms.total), True, False, info

        self.sim.step_decision()
        self._obs = self._observe()
        if self.sim.done:  # the rules ended the approach before any trigger: reward 0
            return self._obs.copy(), 0.0, True, False, self._info(self.sim.outcome, None, None)
        return self._obs.copy(), 0.0, False, False, {}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from invland_lib.sim.render import render_frame  # lazy: rendering needs a GL backend

        return render_frame(self.sim)

    # ------------------------------------------------------------------------------ helpers
    def _observe(self) -> np.ndarray:
        """The observation of the current state (a subclass may model another sensor pipeline)."""
        return observe(self.sim, self.noise, self.np_random)

    def _reward(self, outcome) -> RewardTerms:
        tau_trg = outcome.d_ceil_trg_m / outcome.vz_trg_mps if outcome.vz_trg_mps > 0 else 10.0
        theta = outcome.pitch_first_impact_deg
        return episode_reward(
            d_min_m=float(outcome.d_min_m),
            tau_trg_s=float(min(tau_trg, 10.0)),
            theta_impact_deg=0.0 if math.isnan(theta) else float(theta),
            n_pads=int(outcome.pads_attached),
            body_contact=bool(outcome.body_contact),
            variant=self.reward_variant,
            c0=self.c0,
            c1=self.c1,
        )

    def _info(self, outcome, terms: RewardTerms | None, obs_trg: np.ndarray | None) -> dict[str, Any]:
        info: dict[str, Any] = {
            "v_mps": outcome.v_mps,
            "phi_deg": outcome.phi_deg,
            "total_mass_kg": outcome.total_mass_kg,
            "total_iyy": outcome.total_iyy,
            "triggered": outcome.triggered,
            "steps": self._steps,
            "pads_attached": outcome.pads_attached,
            "body_contact": outcome.body_contact,
            "four_leg": outcome.four_leg,
            "two_leg": outcome.two_leg,
            "my_nmm": outcome.my_nmm if outcome.triggered else math.nan,
            "pitch_impact_deg": outcome.pitch_first_impact_deg,
            "t_trigger_s": outcome.t_trigger_s,
            "t_first_impact_s": outcome.t_first_impact_s,
            "d_min_m": float(outcome.d_min_m),
            "end_reason": outcome.end_reason,
        }
        if obs_trg is not None:
            info["tau_trg_s"], info["theta_x_trg_per_s"], info["d_ceil_trg_m"] = (float(x) for x in obs_trg)
            true = cues(outcome.d_ceil_trg_m, outcome.vz_trg_mps, outcome.vx_trg_mps)
            info["tau_trg_true_s"] = float(true[0])
        else:
            info["tau_trg_s"] = info["theta_x_trg_per_s"] = info["d_ceil_trg_m"] = math.nan
            info["tau_trg_true_s"] = math.nan
        reward_terms = (
            terms.as_dict()
            if terms is not None
            else {"r_d": 0.0, "r_tau": 0.0, "r_theta": 0.0, "r_legs": 0.0, "total": 0.0}
        )
        info.update({k if k != "total" else "reward": v for k, v in reward_terms.items()})
        info["outcome"] = outcome.as_dict()
        return info
