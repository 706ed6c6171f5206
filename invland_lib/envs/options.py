"""The environment's options as one typed model: :class:`EnvOptions` (pydantic).

:class:`~invland_lib.envs.landing_env.InvertedLandingEnv` takes ``preset=`` and these options as
keywords (``gym.make("invland/InvertedLanding-v0", preset="authors_gazebo", tau0_s=0.5)``); the
model checks them all at once, an unknown one with the nearest known name (``unknown option
'tau_gate'; did you mean 'tau_gate_s'?``). Its fields split in two:

* :class:`PresetOptions`, the *preset-able* ones: each is one difference between the paper's text
  and the authors' Gazebo simulator (docs/reference.md §9-§11). A preset
  (:mod:`invland_lib.envs.presets`) is a partial set of them, validated by this model; its
  defaults are the paper's (``presets.DEFAULTS``).
* the rest (ranges of the launch, noise, gear, parameter objects, engine...), which no preset sets.

What a value means is documented on the environment; checks that need the simulator's own tables
(an approach mode, a contact setting's name) stay with the simulator's parameter classes, which
refuse a bad value naming it when the environment builds them.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal

from pydantic import AfterValidator

from invland_lib.envs.reward import REWARD_VARIANTS
from invland_lib.schema import Config, Flag, Real, one_of, real
from invland_lib.sim.params import (
    APPROACH_CTRL_MASS_KG,
    APPROACH_VZ_GAIN_N_PER_MPS,
    MASS_PROPERTIES,
    MotorParams,
    Randomization,
    RobotParams,
    WorldParams,
)
from invland_lib.sim.sensing import SensorNoise
from invland_lib.sim.surface import SURFACE_ANGLE_RANGE_DEG

TRIGGER_THRESHOLD = math.tanh(1.5)  # authors: atanh(a_Trg) >= 1.5, i.e. a_Trg >= 0.905
V_RANGE_MPS = (1.5, 3.5)
PHI_RANGE_DEG = (30.0, 90.0)
# What the env accepts at all, the training ranges above included: V in (0, 10] m/s, phi in (0, 90] deg
# (a collision course with the ceiling). The one place these limits live; sweeps and the CLI use them.
V_LIMITS_MPS = (0.0, 10.0)
PHI_LIMITS_DEG = (0.0, 90.0)
LANDING_CLASSES = ("paper", "authors")
RENDER_MODES = ("rgb_array",)
_WORLD = WorldParams()


def check_range(name: str, rng: Any, low: float, high: float, low_open: bool) -> tuple[float, float]:
    """``rng`` as a finite ``(min, max)`` inside ``(low, high]`` (``[low, high]`` unless ``low_open``)."""
    try:
        a, b = (float(rng[0]), float(rng[1]))
    except (TypeError, ValueError, IndexError, KeyError):
        raise ValueError(f"{name} must be a (min, max) pair, got {rng!r}") from None
    if len(rng) != 2 or not (math.isfinite(a) and math.isfinite(b)) or a > b:
        raise ValueError(f"{name} must be a finite (min, max) with min <= max, got {rng!r}")
    if (a <= low if low_open else a < low) or b > high:
        bound = "(" if low_open else "["
        raise ValueError(f"{name} = {rng!r} is impossible: it must lie in {bound}{low}, {high}]")
    return a, b


def _pair(name: str, limits: tuple[float, float], low_open: bool) -> Any:
    """A (min, max) option within ``limits`` (YAML's lists taken as pairs); None stays None."""
    return Annotated[
        Any, AfterValidator(lambda rng: None if rng is None else check_range(name, rng, *limits, low_open=low_open))
    ]


def _condition(value: Any) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        v, phi = value
    except (TypeError, ValueError):
        raise ValueError(f"condition must be a (V, phi) pair, got {value!r}") from None
    check_range("condition V", (v, v), *V_LIMITS_MPS, low_open=True)
    check_range("condition phi", (phi, phi), *PHI_LIMITS_DEG, low_open=True)
    return float(v), float(phi)


class PresetOptions(Config):
    """The preset-able options (module docstring). The defaults are the paper's text."""

    key_word: ClassVar[str] = "preset-able option"

    reward_variant: Annotated[str, one_of(REWARD_VARIANTS)] = "paper"  # §6, Eq. (6)
    tau_gate_s: real(gt=0) | None = None  # trigger on a_Trg alone (docs/reference.md §5)
    tau0_s: Real = _WORLD.tau0_s  # 0.4 s (docs/reference.md §3)
    decision_phase: Literal["random"] | Real = "random"  # docs/reference.md §10.3
    observation_age: Literal["random"] | Real = 0.0  # the cue of the state now
    approach: str = "constant_velocity"  # docs/reference.md §3 (WorldParams checks the mode)
    approach_ctrl_mass_kg: Real = APPROACH_CTRL_MASS_KG  # used by approach="velocity_hold" and "gtc" only
    approach_vz_gain_n_per_mps: Real = APPROACH_VZ_GAIN_N_PER_MPS
    approach_pitch_deg: Real = 0.0  # level (docs/reference.md §3)
    motor_cut_clock: str = "step"  # the 90-degree cut seen at the physics step it happens
    # 38.1 g, Iyy 30.46e-6, CoM at the origin (docs/reference.md §1)
    mass_properties: Annotated[str, one_of(sorted(MASS_PROPERTIES))] = "paper"
    sensing_frame: str = "world"  # docs/reference.md §4
    # four-leg = 3-4 pads and no body contact (paper Sec. II-C)
    landing_class: Annotated[str, one_of(LANDING_CLASSES)] = "paper"
    ceiling_friction: Real = _WORLD.ceiling_friction  # high (docs/reference.md §3)
    pad_friction: Real | None = None  # frictionless pads, pinned at first touch
    large_pad: str | None = None  # all pads 2 mm (docs/reference.md §1)
    hip_axis_rotation_rad: Real = 0.0  # hip hinges perpendicular to the leg
    # MuJoCo's contact settings by name or as a mapping (invland_lib/sim/contacts.py, docs/reference.md §11.4)
    contact: str | dict[str, Any] | None = "default"
    surface_angle_deg: Real = _WORLD.surface_angle_deg  # 180: the ceiling (docs/reference.md §3.1)

    @classmethod
    def unknown_message(cls, keys: list[Any]) -> str:
        env_only = [k for k in keys if k in EnvOptions.model_fields]
        if cls is PresetOptions and env_only:  # a real option, but no preset sets it
            return f"option(s) {env_only} not preset-able; preset-able: {sorted(cls.model_fields)}"
        return super().unknown_message(keys)


class EnvOptions(PresetOptions):
    """Every option of :class:`~invland_lib.envs.landing_env.InvertedLandingEnv` but ``preset``.

    The environment's docstring says what each does; the parameter objects (``robot``, ``motors``,
    ``world``, ``randomization``) replace the simulator's defaults, and the preset-able options that
    map onto their fields keep the object's value unless a preset or the caller sets them.
    """

    key_word: ClassVar[str] = "option"

    v_range_mps: _pair("v_range_mps", V_LIMITS_MPS, True) = V_RANGE_MPS  # launch V ~ U[min, max]
    phi_range_deg: _pair("phi_range_deg", PHI_LIMITS_DEG, True) = PHI_RANGE_DEG  # launch phi ~ U[min, max]
    condition: Annotated[Any, AfterValidator(_condition)] = None  # one fixed (V, phi) instead
    domain_randomization: Flag = True
    trigger_threshold: real(gt=-1.0, lt=1.0) = TRIGGER_THRESHOLD
    obs_noise_std: Annotated[Any, AfterValidator(SensorNoise.from_sequence)] = None
    gear: str = "NL"  # a gear preset's name (invland_lib.sim.params.GEAR_PRESETS)
    c0: real(gt=0) = 15.0
    c1: real(gt=0) = 15.0
    robot: RobotParams | None = None
    motors: MotorParams | None = None
    world: WorldParams | None = None
    randomization: Randomization | None = None
    thrust_gain: Real = 1.0
    render_mode: Annotated[str, one_of(RENDER_MODES)] | None = None
    surface_angle_range_deg: _pair("surface_angle_range_deg", SURFACE_ANGLE_RANGE_DEG, False) = None
    engine: str = "mujoco"  # or "ode" (docs/reference.md §11.2); the simulator checks the name


PRESETABLE = tuple(PresetOptions.model_fields)
