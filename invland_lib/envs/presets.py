"""Named presets: sets of environment keywords that stand for one way of running the simulator.

Where the paper's text and the authors' Gazebo simulator differ (docs/reference.md, the table at
the top, and §9-§11), each difference is its own keyword of
:class:`~invland_lib.envs.landing_env.InvertedLandingEnv`. A preset names one combination:

* ``paper``: the paper's text (docs/reference.md §1-§7), the bundle's default. It is
  :data:`DEFAULTS` as they are, which includes a random phase of the 100 Hz decision clock against
  the launch (docs/reference.md §10.3: nothing in the paper locks the clock to the launch, and a
  locked clock makes every run of one condition trigger at the same tau).
* ``authors_gazebo``: what the authors' simulator did. It holds only values read from the authors'
  code or data (docs/reference.md marks each item read or inferred), plus the contact settings
  matched to their engine (§11), which come from the engine, not from any result. Each value below
  names its section.

A value this bundle inferred rather than read is an option of its own in :data:`INFERRED_OPTIONS`,
off in every preset, and is reported as a sensitivity (``invland_lib.experiments.ablation``): the
approach pitch, fitted to the authors' vx excess with a time measured in this simulator and scaled
by cos(phi), a choice of this bundle (docs/reference.md §10.4), flown with the plain velocity hold
it was fitted with in place of the authors' controller (§10.5).

A preset is data: a dict of environment keywords, a partial set of
:class:`~invland_lib.envs.options.PresetOptions` that the model validates when this module loads (a bad
value names its preset). :func:`preset_kwargs` resolves a name and applies overrides on top; the
environment's ``preset=`` keyword does the same, with any keyword passed explicitly taking
precedence over the preset's value.

Evaluation differs from training in two ways the environment cannot express, so sweeps take them
from :data:`SWEEP_PRESETS`: the policy mode (the authors' firmware sampled both action heads at
every decision, docs/reference.md §9.1) and the sweeps' launch distance tau_0 = 0.5 s (training:
0.4 s, docs/reference.md §10.1), plus the trials per cell (20 in the authors' data, §9.2).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, get_args

from pydantic import Field, field_validator

from invland_lib.envs.options import EnvOptions, PresetOptions
from invland_lib.schema import Config, validate
from invland_lib.sim.params import APPROACH_PITCH_AT_30_DEG

# The value of every preset-able keyword when neither the caller nor the preset sets it: the
# defaults of :class:`~invland_lib.envs.options.PresetOptions`, where each names its source.
DEFAULTS: dict[str, Any] = {name: f.default for name, f in PresetOptions.model_fields.items()}

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "authors_gazebo": {
        "reward_variant": "authors_code",  # their leg table (docs/reference.md §6)
        "tau_gate_s": 0.4,  # the firmware's gate on tau (docs/reference.md §5, §9.1)
        "observation_age": "random",  # 0-10 ms old sensor sample (docs/reference.md §10.3)
        # Their geometric tracking controller in velocity mode, with the gains their simulation
        # loaded and its integral term (§10.5), and its 34.3 g mass default; that it ran with the
        # default (the sag's cause) is the inferred part (§10.1).
        "approach": "gtc",
        "motor_cut_clock": "decision",  # the cut-off read the 100 Hz attitude (§10.3)
        "mass_properties": "authors_gazebo",  # about 41.8 g, Iyy 42.4e-6, CoM 3.7 mm low (§10.2)
        "sensing_frame": "body",  # the sensor plugin's body-frame velocities (§10.3)
        "landing_class": "authors",  # >= 3 pads is four-leg; only the prop box is body (§9.2)
        # Contact (docs/reference.md §11): Gazebo used the smaller of two surfaces' friction, so
        # every robot-ceiling contact had the robot's coefficient, 1; MuJoCo takes the larger,
        # so the ceiling is set to 1 as well.
        "ceiling_friction": 1.0,
        "pad_friction": 1.0,
        # One pad's collision sphere has a 4 mm radius: pad 1, the front-left one (+x, +y) (§11.3).
        "large_pad": "fl",
        "hip_axis_rotation_rad": 0.786,  # the turned universal-joint frame (§11)
        # MuJoCo's contact settings chosen to agree landing by landing with the ODE engine set up as
        # their Gazebo world (§11.4; the search's objective is agreement with ODE, never a result).
        "contact": "ode_calibrated",
    },
}
DEFAULT_PRESET = "paper"

#: Values this bundle inferred, not read (module docstring): option name -> environment keywords.
#: None is in any preset; each is a sensitivity of its own (docs/reference.md §10.4).
INFERRED_OPTIONS: dict[str, dict[str, Any]] = {
    # The earlier model of the approach (§10.4): the velocity hold without the controller's integral
    # and attitude law, launched nose-down by 1.02 deg at phi = 30 times cos(phi) / cos(30 deg).
    "approach pitch": {"approach": "velocity_hold", "approach_pitch_deg": APPROACH_PITCH_AT_30_DEG},
}

# Evaluation settings per preset (module docstring): the policy mode of sweeps, environment
# keywords that apply to sweeps only, and the default number of trials per cell.
SWEEP_PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"policy_mode": "mean", "env": {}, "trials": 30},  # paper Sec. III-A
    "authors_gazebo": {"policy_mode": "sampled", "env": {"tau0_s": 0.5}, "trials": 20},  # §9.1, §9.2, §10.1
}
PolicyMode = Literal["mean", "sampled"]
POLICY_MODES: tuple[str, ...] = get_args(PolicyMode)


class SweepSettings(Config):
    """How sweeps under one preset evaluate (:data:`SWEEP_PRESETS`)."""

    policy_mode: PolicyMode = "mean"
    env: dict[str, Any] = Field(default_factory=dict)  # preset-able options that apply to sweeps only
    trials: Annotated[int, Field(ge=1)] = 30

    @field_validator("env")
    @classmethod
    def _preset_able(cls, env: dict[str, Any]) -> dict[str, Any]:
        validate(PresetOptions, env)
        return env


def check_preset(options: dict[str, Any], where: str = "") -> dict[str, Any]:
    """``options`` if they are preset-able options with good values (:class:`PresetOptions`), else a ValueError."""
    validate(PresetOptions, options, where)
    return options


def _check_name(name: str) -> None:
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; known presets: {sorted(PRESETS)}")


def preset_kwargs(name: str = DEFAULT_PRESET, **overrides: Any) -> dict[str, Any]:
    """The environment keywords of preset ``name``, with ``overrides`` (any :class:`EnvOptions`) on top.

    An unknown name is a ``ValueError`` that lists the known presets; an unknown option, one naming it.
    """
    _check_name(name)
    validate(EnvOptions, overrides)
    return {**PRESETS[name], **overrides}


def resolved_options(name: str = DEFAULT_PRESET, **overrides: Any) -> dict[str, Any]:
    """Every preset-able keyword's value under preset ``name`` with ``overrides``: DEFAULTS, then
    the preset, then the overrides."""
    check_preset(overrides)
    return {**DEFAULTS, **preset_kwargs(name, **overrides)}


def inferred_option(name: str) -> dict[str, Any]:
    """The environment keywords of inferred option ``name`` (:data:`INFERRED_OPTIONS`), to pass as overrides."""
    if name not in INFERRED_OPTIONS:
        raise ValueError(f"unknown inferred option {name!r}; known: {sorted(INFERRED_OPTIONS)}")
    return dict(INFERRED_OPTIONS[name])


def sweep_preset(name: str = DEFAULT_PRESET) -> dict[str, Any]:
    """The evaluation settings of preset ``name``: ``policy_mode``, ``env`` (sweep-only keywords), ``trials``."""
    _check_name(name)
    s = SWEEP_PRESETS[name]
    return {"policy_mode": s["policy_mode"], "env": dict(s["env"]), "trials": s["trials"]}


def register_preset(
    name: str,
    options: dict[str, Any],
    policy_mode: str = "mean",
    sweep_env: dict[str, Any] | None = None,
    trials: int = 30,
) -> None:
    """Add a preset of your own (docs/extending.md): its environment ``options`` (preset-able keywords,
    checked here), and the sweep settings every sweep under it uses (:func:`sweep_preset`). A name
    already taken is refused, so a bundled preset is never redefined."""
    if name in PRESETS:
        raise ValueError(f"preset {name!r} exists already; choose another name")
    check_preset(options)  # unknown keywords fail here, naming themselves
    sweep = validate(SweepSettings, {"policy_mode": policy_mode, "env": dict(sweep_env or {}), "trials": trials})
    PRESETS[name] = dict(options)
    SWEEP_PRESETS[name] = {"policy_mode": sweep.policy_mode, "env": dict(sweep.env), "trials": sweep.trials}


# The tables above are plain data; they are checked here, once, so that a bad value names its preset.
for _name in PRESETS:
    check_preset(PRESETS[_name], f"PRESETS[{_name!r}]")
    validate(SweepSettings, SWEEP_PRESETS[_name], f"SWEEP_PRESETS[{_name!r}]")
for _name, _options in INFERRED_OPTIONS.items():
    check_preset(_options, f"INFERRED_OPTIONS[{_name!r}]")
