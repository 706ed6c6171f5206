"""The Gymnasium environment ``invland/InvertedLanding-v0``."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from invland_lib.envs.options import (
    LANDING_CLASSES,
    PHI_LIMITS_DEG,
    PHI_RANGE_DEG,
    RENDER_MODES,
    TRIGGER_THRESHOLD,
    V_LIMITS_MPS,
    V_RANGE_MPS,
    EnvOptions,
)
from invland_lib.envs.presets import DEFAULTS, PRESETS
from invland_lib.envs.reward import RewardTerms, episode_reward
from invland_lib.schema import validate
from invland_lib.sim.contacts import contact_record, mujoco_contact
from invland_lib.sim.params import MASS_PROPERTIES, MotorParams, Randomization, RobotParams, WorldParams, gear_preset
from invland_lib.sim.sensing import OBS_HIGH, OBS_LOW, SensorNoise, cues, observe
from invland_lib.sim.simulator import LandingSim
from invland_lib.sim.surface import check_surface_angle

__all__ = [
    "LANDING_CLASSES",
    "PHI_LIMITS_DEG",
    "PHI_RANGE_DEG",
    "TRIGGER_THRESHOLD",
    "V_LIMITS_MPS",
    "V_RANGE_MPS",
    "EnvOptions",
    "InvertedLandingEnv",
    "my_from_action",
]
# Preset-able keywords that set fields of WorldParams / RobotParams of the same name.
WORLD_KEYWORDS = (
    "tau0_s",
    "decision_phase",
    "observation_age",
    "approach",
    "approach_ctrl_mass_kg",
    "approach_vz_gain_n_per_mps",
    "approach_pitch_deg",
    "motor_cut_clock",
    "ceiling_friction",
    "surface_angle_deg",
)
ROBOT_KEYWORDS = ("sensing_frame", "pad_friction", "large_pad", "hip_axis_rotation_rad")


def my_from_action(a_my: float, my_max_nmm: float = MotorParams.my_max_nmm) -> float:
    """Map a_My in [-1, 1] to My in [0, my_max_nmm] N mm (paper, Sec. II-B)."""
    return (float(np.clip(a_my, -1.0, 1.0)) + 1.0) / 2.0 * my_max_nmm


class InvertedLandingEnv(gym.Env):
    """A Crazyflie 2.1 approaching a ceiling decides when to flip and how hard.

    One episode is one approach (docs/reference.md §3): the robot is launched level at (V, phi),
    V ~ U[1.5, 3.5] m/s and phi ~ U[30, 90] deg by default, ``tau0_s`` from contact. Each step is
    one 100 Hz decision.

    **Observation** (``Box(3,)``, float32; :mod:`invland_lib.sim.sensing`): time to contact tau
    [s], optical-flow cue theta_x = Vx / D_ceil [1/s], and ceiling distance D_ceil [m], with
    optional Gaussian noise per channel.

    **Action** (``Box([-1, 1]^2)``): ``(a_Trg, a_My)``. The flip triggers on the first step where
    ``a_Trg >= trigger_threshold`` (default tanh(1.5) = 0.905, the authors' value for SAC's
    squashed Gaussian) and, if a gate is set, tau <= ``tau_gate_s``. Then ``a_My`` maps linearly
    to My in [0, 8] N mm, and everything after the trigger (flip, motor cut at 90 deg, impact,
    Velcro, the end of the run) is simulated inside that one step (paper, Sec. II-B).

    **Reward** (:mod:`invland_lib.envs.reward`): zero on every step but the trigger step, which
    gets r = 0.05 r_d + 0.1 r_tau + 0.2 r_theta + 0.65 r_legs from the outcome (paper Eqs. (3)-(6)).
    ``reward_variant="authors_code"`` swaps in the authors' leg table. tau_trg in r_tau is the true
    time to contact at the trigger; theta_impact is the body pitch at first impact (0 if none).

    **Episode end**: always ``terminated`` (the rules end the episode; there is no time limit
    beyond them): after the trigger step; or, without a trigger, at 0.7 s, at any ceiling contact,
    or on falling away (reward 0 in all three). An episode whose physics diverges ends there,
    with ``info["diverged"]`` True, ``end_reason`` "diverged" and reward 0, before or after the
    trigger (docs/reference.md §11.1).

    **Options.** Every keyword but ``preset`` is a field of :class:`~invland_lib.envs.options.EnvOptions`
    (pydantic), which checks them all when the env is built: an unknown one is a ``ValueError`` with
    the nearest known name (``unknown option 'tau_gate'; did you mean 'tau_gate_s'?``). ``options=``
    takes an ``EnvOptions`` value instead of (or beneath) the keywords; ``env.options`` is the
    validated set.

    **Presets and the authors' simulator.** ``preset`` names a set of the keywords below
    (:mod:`invland_lib.envs.presets`: ``"paper"``, the default, or ``"authors_gazebo"``); a keyword
    passed explicitly overrides the preset's value, and one set by neither takes
    :data:`~invland_lib.envs.presets.DEFAULTS` (or, for keywords that map onto a ``robot`` /
    ``world`` passed in, that object's own value). Each keyword is one difference between the
    paper's text and the authors' Gazebo simulator (docs/reference.md §9-§11); a bad value is a
    ``ValueError`` naming it:

    * ``reward_variant``: ``"paper"`` | ``"authors_code"`` (docs/reference.md §6).
    * ``tau_gate_s``: None, or the firmware's extra trigger condition tau <= 0.4 s (§5, §9.1).
    * ``tau0_s``: launch distance as a time to contact, s: 0.4 in training, 0.5 in the authors'
      sweeps (§10.1).
    * ``decision_phase``: time from the launch to the first decision, ``"random"`` (default: whole
      1 ms steps in [0, 10 ms), drawn from the episode's seed) or fixed in s (0 = phase-locked)
      (§10.3). ``observation_age``: age of the sensor sample a decision acts on, 0 (default),
      ``"random"`` (0-9 ms, per episode) or fixed in s (§10.3).
    * ``approach``: ``"constant_velocity"`` (thrust = weight), ``"velocity_hold"``: a controller
      with feed-forward mass ``approach_ctrl_mass_kg`` (34.3 g) and z velocity gain
      ``approach_vz_gain_n_per_mps`` (0.35 N per m/s); a robot heavier than the controller thinks
      sags below its launch Vz by (m - m_ctrl) g / gain (§10.1), or ``"gtc"`` (``authors_gazebo``):
      the authors' geometric tracking controller with the same mass and gain, its x velocity loop,
      its position integral toward the origin and its attitude law (§10.5). ``approach_pitch_deg``:
      the nose-down pitch at the launch (held to the trigger by the velocity hold), in deg at phi = 30
      and scaled by cos(phi) / cos(30 deg); 0 (level) by default, ``APPROACH_PITCH_AT_30_DEG`` in the
      inferred option "approach pitch" (from the authors' vx excess, §10.3, §10.4). Thrust along the
      tilted body z builds a vx excess of about g tan(pitch) per second, and with
      ``sensing_frame="body"`` the pitch changes the cues.
    * ``motor_cut_clock``: ``"step"`` or ``"decision"`` (the 90-degree cut seen only at the 100 Hz
      ticks, §10.3).
    * ``mass_properties``: ``"paper"`` (38.1 g, Iyy 30.46e-6 kg m^2, CoM at the base origin, §1) or
      ``"authors_gazebo"`` (41.8 g; Ixx, Iyy, Izz 39.9, 42.4, 55.4e-6 kg m^2; CoM 3.7 mm below the
      base origin, §10.2). Domain randomization varies mass and Iyy around the chosen values (§7).
    * ``sensing_frame``: ``"world"`` or ``"body"`` velocities behind tau and theta_x (§4, §10.3).
    * ``landing_class``: which classes ``info["four_leg"]`` / ``info["two_leg"]`` report:
      ``"paper"`` (3-4 pads / 1-2 pads, each without body or base-box contact) or ``"authors"``
      (>= 3 pads / 1-2 pads whatever else touched, §9.2). Both are always in ``info`` as
      ``four_leg_paper``, ``two_leg_paper``, ``four_leg_authors``, ``two_leg_authors``; the
      authors' "body contact" (prop box only) is ``prop_contact``.
    * Contact (§11): ``ceiling_friction`` (1.5 by default; 1 in the authors' world as Gazebo saw
      it), ``pad_friction`` (None: frictionless pads; 1: the authors'), ``large_pad`` (None or a
      leg name, "fl" "rl" "rr" "fr": that pad's collision sphere has 4 mm radius) and
      ``hip_axis_rotation_rad`` (the second hip hinge turned about the first; 0.786 rad in the
      authors' model). ``contact``: MuJoCo's solver and contact settings, a name of
      :mod:`invland_lib.sim.contacts` (``"default"``; ``"ode_calibrated"``, chosen to agree with
      the ODE engine) or a mapping of :class:`~invland_lib.sim.params.MujocoContact` fields (§11.4).

    **Surface** (docs/reference.md §3.1): ``surface_angle_deg`` is the landing plane's inclination,
    0 a floor, 90 a wall, 180 the paper's ceiling (default); gravity stays world -z. V, phi and the
    cues are then relative to the plane (tau and D_ceil along its normal, theta_x along it), the
    reward and episode rules are the same, and the flip stays the nose-up My (the plane is turned
    toward the robot's nose). ``surface_angle_range_deg=(lo, hi)`` draws the angle per episode
    instead, uniform, after V and phi; ``reset(options={"surface_angle_deg": a})`` sets one episode's.
    The last step's ``info["surface_angle_deg"]`` reports it (and ``env.sim.surface_angle_deg``
    after the reset). ``sensing_frame="body"`` is refused off the ceiling.

    ``engine``: the physics, ``"mujoco"`` (default) or ``"ode"`` (stock ODE set up as the authors'
    Gazebo world, docs/reference.md §11.2); everything above is the same in both, except that the
    contact keywords (``ceiling_friction``, ``pad_friction``) are MuJoCo's: ODE takes the
    authors' surfaces.

    :meth:`options_record` returns all of them as resolved, for provenance.

    ``info`` on the last step holds the outcome record: pads attached, body contact, the
    observation (tau, theta_x, D_ceil) at the trigger, the true velocity there, My, impact pitch,
    the reward terms, V, phi, the drawn mass and inertia and the run's clock phase and
    observation age.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 25}

    def __init__(self, preset: str | None = None, options: EnvOptions | None = None, **overrides: Any):
        super().__init__()
        self.preset = "paper" if preset is None else preset
        if not isinstance(self.preset, str) or self.preset not in PRESETS:
            raise ValueError(f"unknown preset {preset!r}; known presets: {sorted(PRESETS)}")
        # The preset's values, then those of ``options`` the caller set, then the keywords.
        given = {} if options is None else validate(EnvOptions, options).given()
        o = validate(EnvOptions, {**PRESETS[self.preset], **given, **overrides})
        chosen = o.given()
        # Keywords that map onto a robot / world passed in keep that object's value unless set.
        opts = dict(chosen)
        for key, default in DEFAULTS.items():
            if key in opts:
                continue
            if (key in WORLD_KEYWORDS and o.world is not None) or (
                (key in ROBOT_KEYWORDS or key == "mass_properties") and o.robot is not None
            ):
                continue
            opts[key] = default
        self.options = o
        self.v_range_mps = o.v_range_mps
        self.phi_range_deg = o.phi_range_deg
        self.condition = o.condition
        self.reward_variant = opts["reward_variant"]
        self.trigger_threshold = float(o.trigger_threshold)
        self.tau_gate_s = opts["tau_gate_s"]
        self.landing_class = opts["landing_class"]
        self.noise = SensorNoise.from_sequence(o.obs_noise_std)
        self.c0, self.c1 = float(o.c0), float(o.c1)
        self.render_mode = o.render_mode

        robot = o.robot or RobotParams(gear=gear_preset(o.gear))
        robot_changes = {k: opts[k] for k in ROBOT_KEYWORDS if k in opts}
        self.mass_properties = opts.get("mass_properties", "custom")
        if "mass_properties" in opts:
            robot_changes.update(MASS_PROPERTIES[self.mass_properties])
        robot = replace(robot, **robot_changes)
        world = replace(o.world or WorldParams(), **{k: opts[k] for k in WORLD_KEYWORDS if k in opts})
        # The contact settings' name (a world passed in with its own keeps "custom", as mass_properties does).
        self.contact = opts.get("contact", "custom")
        if "contact" in opts:
            world = replace(world, mujoco_contact=mujoco_contact(opts["contact"]))
        randomization = o.randomization or Randomization(enabled=bool(o.domain_randomization))
        self.sim = LandingSim(robot, o.motors, world, randomization, thrust_gain=o.thrust_gain, engine=o.engine)
        self.surface_angle_range_deg = o.surface_angle_range_deg
        if self.sim.robot.sensing_frame == "body" and self.surface_angle_range_deg not in (None, (180.0, 180.0)):
            raise ValueError(
                f"surface_angle_range_deg={overrides.get('surface_angle_range_deg', self.surface_angle_range_deg)!r} "
                f"leaves the ceiling, where sensing_frame='body' (the authors' ceiling sensor) does not apply; "
                f"use sensing_frame='world'"
            )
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
        # The surface: the option, else a draw from the range (after V and phi), else the env's own.
        if "surface_angle_deg" in options:
            surface = check_surface_angle(options["surface_angle_deg"])
        elif self.surface_angle_range_deg is not None:
            surface = float(rng.uniform(*self.surface_angle_range_deg))
        else:
            surface = self.sim.world.surface_angle_deg
        self.sim.launch(
            float(v),
            float(phi),
            rng=rng,
            total_mass_kg=options.get("total_mass_kg"),
            total_iyy=options.get("total_iyy"),
            d_ceil_m=options.get("d_ceil_m"),
            surface_angle_deg=surface,
        )
        if self.sim.done and not self.sim.outcome.diverged:  # a divergence is an outcome: step() reports it
            self._refuse_finished_launch(float(v), float(phi), options.get("d_ceil_m"))
        self._steps = 0
        self._obs = self._observe()
        o = self.sim.outcome
        return self._obs.copy(), {
            "v_mps": float(v),
            "phi_deg": float(phi),
            "clock_phase_s": o.clock_phase_s,
            "obs_age_s": o.obs_age_s,
        }

    def step(self, action):
        if self.sim.done:
            if self._steps == 0:  # the run ended inside reset (its first clock phase): say so now
                self._steps = 1
                return self._obs.copy(), 0.0, True, False, self._info(self.sim.outcome, None, None)
            raise RuntimeError("step() called on a finished episode; call reset()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be 2 finite numbers (a_Trg, a_My), got {action!r}")
        a = np.minimum(np.maximum(a, -1.0), 1.0)  # np.clip, without its dispatch cost per decision
        self._steps += 1
        gate_open = self.tau_gate_s is None or self._obs[0] <= self.tau_gate_s
        if a[0] >= self.trigger_threshold and gate_open:
            my_nmm = my_from_action(a[1], self.my_max_nmm)
            obs_trg = self._obs.copy()
            self.sim.flip(my_nmm)
            outcome = self.sim.finish()
            # A run whose physics broke down earns nothing: its outcome is not a landing.
            terms = None if outcome.diverged else self._reward(outcome)
            info = self._info(outcome, terms, obs_trg)
            return self._obs.copy(), float(info["reward"]), True, False, info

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

    def options_record(self) -> dict[str, Any]:
        """Every simulator option of this env as resolved (for provenance; JSON-friendly)."""
        r, w = self.sim.robot, self.sim.world
        return {
            "preset": self.preset,
            "engine": self.sim.engine_name,
            "reward_variant": self.reward_variant,
            "tau_gate_s": self.tau_gate_s,
            "trigger_threshold": self.trigger_threshold,
            "landing_class": self.landing_class,
            "mass_properties": self.mass_properties,
            "total_mass_kg": r.total_mass_kg,
            "total_inertia": list(r.total_inertia),
            "com_below_origin_m": r.com_below_origin_m,
            "gear": r.gear.name,
            **{k: getattr(w, k) for k in WORLD_KEYWORDS},
            **{k: getattr(r, k) for k in ROBOT_KEYWORDS},
            "surface_angle_range_deg": None
            if self.surface_angle_range_deg is None
            else list(self.surface_angle_range_deg),
            "large_pad_radius_m": r.large_pad_radius_m,
            "contact": self.contact,
            "mujoco_contact": contact_record(w.mujoco_contact),
            "domain_randomization": self.sim.randomization.enabled,
            "mass_std_kg": self.sim.randomization.mass_std_kg,
            "iyy_std": self.sim.randomization.iyy_std,
            "obs_noise_std": self.noise.array.tolist(),
            "thrust_gain": self.sim.thrust_gain,
            "c0": self.c0,
            "c1": self.c1,
        }

    # ------------------------------------------------------------------------------ helpers
    def _refuse_finished_launch(self, v: float, phi: float, d_ceil_m: float | None) -> None:
        """A launch so close to the ceiling that the run ended before the first decision: an
        episode that is over before it starts is refused rather than handed back (the launch
        distance is tau0 * V sin(phi), docs/reference.md §3; tests/envs/test_env.py fuzzes where that happens)."""
        o = self.sim.outcome
        d = d_ceil_m if d_ceil_m is not None else self.sim.world.tau0_s * v * math.sin(math.radians(phi))
        raise ValueError(
            f"the launch at V = {v:.4g} m/s, phi = {phi:.4g} deg starts {d * 1e3:.1f} mm below the ceiling "
            f"(tau0 = {self.sim.world.tau0_s:g} s at Vz = {v * math.sin(math.radians(phi)):.3g} m/s), and the run "
            f"ended ({o.end_reason}) at t = {o.t_end_s * 1e3:.0f} ms, before the first decision; give a larger "
            f"V sin(phi)"
        )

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
            "prop_contact": outcome.prop_contact,
            "landing_class": self.landing_class,
            "four_leg": outcome.four_leg_authors if self.landing_class == "authors" else outcome.four_leg,
            "two_leg": outcome.two_leg_authors if self.landing_class == "authors" else outcome.two_leg,
            "four_leg_paper": outcome.four_leg,
            "two_leg_paper": outcome.two_leg,
            "four_leg_authors": outcome.four_leg_authors,
            "two_leg_authors": outcome.two_leg_authors,
            "vz_trg_mps": outcome.vz_trg_mps,
            "vx_trg_mps": outcome.vx_trg_mps,
            "clock_phase_s": outcome.clock_phase_s,
            "obs_age_s": outcome.obs_age_s,
            "surface_angle_deg": self.sim.surface_angle_deg,
            "my_nmm": outcome.my_nmm if outcome.triggered else math.nan,
            "pitch_impact_deg": outcome.pitch_first_impact_deg,
            "t_trigger_s": outcome.t_trigger_s,
            "t_first_impact_s": outcome.t_first_impact_s,
            "d_min_m": float(outcome.d_min_m),
            "end_reason": outcome.end_reason,
            "diverged": outcome.diverged,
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
