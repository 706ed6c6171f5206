"""Physical parameters of the robot, its motors and the world, as data.

Every number comes from docs/reference.md §1 (the tables "Robot", "Motors" and "World and episode") or from the
paper. Values are SI inside the code; a field whose unit is not SI says so in its name.

The configs are frozen dataclasses, validated on construction, so that a bad value fails where it
is written and names itself.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from invland_lib.facts import AUTHORS_APPROACH_OFFSETS_MPS
from invland_lib.sim.surface import CEILING_ANGLE_DEG, check_surface_angle

GRAVITY = 9.8066  # m/s^2, docs/reference.md §3
G_PER_KG = 1000.0

LEG_NAMES = ("fl", "rl", "rr", "fr")  # front-left, rear-left, rear-right, front-right

# Whole-robot mass properties (mass kg, (Ixx, Iyy, Izz) kg m^2 about the CoM, CoM below the base
# origin m). "paper": the identified NL robot of docs/reference.md §1. "authors_gazebo": what the
# authors' simulator actually flew, because its randomization plugin wrote the whole-robot values
# onto the base link alone and the legs and pads came on top (docs/reference.md §10.2).
MASS_PROPERTIES: dict[str, dict[str, Any]] = {
    "paper": {"total_mass_kg": 0.0381, "total_inertia": (27.93e-6, 30.46e-6, 47.12e-6), "com_below_origin_m": 0.0},
    "authors_gazebo": {
        "total_mass_kg": 0.0418,
        "total_inertia": (39.9e-6, 42.4e-6, 55.4e-6),
        "com_below_origin_m": 0.0037,
    },
}
# The authors' approach controller (docs/reference.md §10.1): the mass it assumed for its thrust
# feed-forward (a parameter that was never set, so its 34.3 g default) and its z velocity gain.
APPROACH_CTRL_MASS_KG = 0.0343
APPROACH_VZ_GAIN_N_PER_MPS = 0.35


@dataclass(frozen=True)
class GtcGains:
    """Gains of the authors' geometric tracking controller as their simulation loaded them
    (docs/reference.md §10.5): the velocity (kd, N per m/s) and integral (ki, N per m s) gains and
    the integral's clamp (m s), in the plane (xy) and vertically (z); the attitude gains about
    the pitch axis (kr_y, N m per rad; komega_y, N m s per rad)."""

    kd_xy: float = 0.35
    kd_z: float = APPROACH_VZ_GAIN_N_PER_MPS
    ki_xy: float = 0.07
    ki_z: float = 0.1
    i_limit_xy: float = 0.3
    i_limit_z: float = 0.25
    kr_y: float = 0.004
    komega_y: float = 0.0017


# The approach pitch (docs/reference.md §10.3, inferred): the authors' robot reached the flip with
# vx above V cos(phi), +0.06 m/s at phi = 30 deg (§10.1), which a small nose-down tilt explains:
# its thrust's horizontal share, g tan(theta), builds that excess over the sweeps' launch-to-flip
# time at phi = 30 (APPROACH_TIME_AT_30_S, measured with experiments.approach.approach_offsets;
# tests/report/test_fidelity.py checks it, the excess it gives and that the pitch lies in the
# reference's "about 1-2 deg").
APPROACH_TIME_AT_30_S = 0.344
APPROACH_PITCH_AT_30_DEG = round(
    math.degrees(math.atan(AUTHORS_APPROACH_OFFSETS_MPS["vx_by_phi"][30.0] / (GRAVITY * APPROACH_TIME_AT_30_S))), 2
)
APPROACH_PITCH_MAX_DEG = 10.0  # a bound on the option, far above the reference's 1-2 deg

SENSING_FRAMES = ("world", "body")
APPROACH_MODES = ("constant_velocity", "velocity_hold", "gtc")
MOTOR_CUT_CLOCKS = ("step", "decision")


def _check_finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")


def _check_positive(name: str, value: float) -> None:
    _check_finite(name, value)
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")


def _check_nonnegative(name: str, value: float) -> None:
    _check_finite(name, value)
    if value < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")


def _check_choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")


def _check_clock_offset(name: str, value: Any, timestep_s: float, period_s: float) -> None:
    """``"random"`` or a time in [0, period) that is a whole number of physics steps."""
    if isinstance(value, str):
        if value != "random":
            raise ValueError(f"{name} must be 'random' or a time in seconds, got {value!r}")
        return
    _check_finite(name, value)
    steps = value / timestep_s
    if not 0.0 <= value < period_s - 1e-12 or abs(steps - round(steps)) > 1e-6:
        raise ValueError(
            f"{name} must be 'random' or a multiple of the {timestep_s:g} s physics step in "
            f"[0, {period_s:g}) s, got {value!r}"
        )


@dataclass(frozen=True)
class GearPreset:
    """Landing-gear geometry (docs/reference.md §1, from the authors' ICRA 2022 study).

    ``leg_angle_deg`` is the tilt of each leg outward from the body's -z axis along its diagonal;
    ``leg_length_m`` is hip to pad centre. Leg mass scales with length (uniform rod).
    """

    name: str
    leg_angle_deg: float
    leg_length_m: float

    def __post_init__(self) -> None:
        _check_finite("leg_angle_deg", self.leg_angle_deg)
        if not 0.0 <= self.leg_angle_deg < 90.0:
            raise ValueError(f"leg_angle_deg must be in [0, 90), got {self.leg_angle_deg!r}")
        _check_positive("leg_length_m", self.leg_length_m)


LONG_LEG_M = 0.075
SHORT_LEG_M = 0.0375  # "Short about half of Long"

GEAR_PRESETS: dict[str, GearPreset] = {
    "NL": GearPreset("NL", 30.0, LONG_LEG_M),  # Narrow-Long: the paper's design
    "NS": GearPreset("NS", 30.0, SHORT_LEG_M),
    "WL": GearPreset("WL", 60.0, LONG_LEG_M),
    "WS": GearPreset("WS", 60.0, SHORT_LEG_M),
    "XNL": GearPreset("XNL", 0.0, LONG_LEG_M),
    "XNS": GearPreset("XNS", 0.0, SHORT_LEG_M),
}


#: The continuous landing-gear design space of the leg search (docs/reference.md §1.1, which gives
#: the reasons): (low, high) of each design parameter. The six presets sit inside it.
LEG_DESIGN_BOUNDS: dict[str, tuple[float, float]] = {
    "leg_angle_deg": (0.0, 60.0),
    "leg_length_m": (SHORT_LEG_M, LONG_LEG_M),
    "hip_stiffness_nm_per_rad": (0.02, 0.32),
}


def leg_design(leg_angle_deg: float, leg_length_m: float, name: str = "design") -> GearPreset:
    """A gear anywhere in :data:`LEG_DESIGN_BOUNDS` (angle and length; the stiffness is a
    :class:`RobotParams` field). Outside the bounds is a ValueError naming the parameter."""
    check_leg_design({"leg_angle_deg": leg_angle_deg, "leg_length_m": leg_length_m})
    return GearPreset(name, float(leg_angle_deg), float(leg_length_m))


def check_leg_design(design: dict[str, float]) -> dict[str, float]:
    """``design`` (a subset of :data:`LEG_DESIGN_BOUNDS`' keys -> values) checked against the bounds."""
    out = {}
    for key, value in design.items():
        if key not in LEG_DESIGN_BOUNDS:
            raise ValueError(f"unknown leg design parameter {key!r}; known: {sorted(LEG_DESIGN_BOUNDS)}")
        lo, hi = LEG_DESIGN_BOUNDS[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
            raise ValueError(f"{key} must be a number in [{lo:g}, {hi:g}] (docs/reference.md §1.1), got {value!r}")
        out[key] = float(value)
    return out


def gear_preset(name: str) -> GearPreset:
    """Look up a gear preset by name (NL, NS, WL, WS, XNL, XNS)."""
    try:
        return GEAR_PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown gear preset {name!r}; choose one of {sorted(GEAR_PRESETS)}") from None


@dataclass(frozen=True)
class RobotParams:
    """Crazyflie 2.1 with landing gear (docs/reference.md §1).

    ``total_mass_kg`` and ``total_inertia`` are the whole-robot targets for the Narrow-Long gear:
    the base body absorbs whatever the legs and pads do not carry, so that an NL robot built from
    these parameters has exactly these totals about its centre of mass. Other gear presets keep
    the NL base and swap the legs, so their totals differ, as a real swap would.
    """

    total_mass_kg: float = MASS_PROPERTIES["paper"]["total_mass_kg"]
    total_inertia: tuple[float, float, float] = MASS_PROPERTIES["paper"]["total_inertia"]  # Ixx Iyy Izz, kg m^2
    # Where the whole robot's CoM sits below the base origin (the frame in which rotors, boxes,
    # sensor and hips are placed). 0: the paper's robot, CoM at the origin; the authors' simulated
    # robot had it about 3.7 mm below (docs/reference.md §10.2).
    com_below_origin_m: float = 0.0
    gear: GearPreset = field(default_factory=lambda: GEAR_PRESETS["NL"])
    # Rotors: X configuration, (+-32.5, +-32.5, +14) mm.
    rotor_arm_m: float = 0.0325
    rotor_height_m: float = 0.014
    # Collision shapes (half sizes and centre heights relative to the CoM).
    body_box_half_m: tuple[float, float, float] = (0.060, 0.060, 0.005)
    body_box_z_m: float = 0.010
    base_box_half_m: tuple[float, float, float] = (0.0375, 0.0375, 0.0025)
    base_box_z_m: float = -0.005
    sensor_height_m: float = 0.012  # the emulated sensor sits above the CoM
    # Legs: hips at (+-17, +-17, -5) mm; rods of 0.74 g per 75 mm, radius 1 mm.
    hip_xy_m: float = 0.017
    hip_z_m: float = -0.005
    leg_mass_per_m: float = 0.00074 / 0.075
    leg_radius_m: float = 0.001
    pad_mass_kg: float = 0.000159
    pad_radius_m: float = 0.002
    hip_stiffness_nm_per_rad: float = 0.08
    hip_damping_nms_per_rad: float = 6.788e-5
    # Weld the legs to the body instead of hinging them (a design-study option; it also makes
    # the robot one rigid body, the case in which pitch acceleration is exactly My / Iyy).
    rigid_legs: bool = False
    # A separate ball joint between leg tip and pad (docs/reference.md §1). Off by
    # default: once pinned, the Velcro connect constraint is itself a ball joint at the pad's
    # centre, and before that the sphere's spin changes no contact. The joint's 12 extra DOFs
    # slow a landing (benchmarks/bench_sim.py measures by how much) and change no outcome:
    # tests/sim/test_stepping.py compares 60 random landings with and without them.
    pad_ball_joints: bool = False
    # Frame of the velocities behind tau and theta_x: "world" (paper, docs/reference.md §4) or
    # "body" (the authors' sensor plugin, docs/reference.md §10.3).
    sensing_frame: str = "world"
    # Pad-ceiling friction: None = frictionless pads (they pin at first touch anyway); a number
    # gives the pads a frictional contact with that coefficient (the authors' effective 1,
    # docs/reference.md §11). MuJoCo takes the larger of two geoms' coefficients, so the
    # ceiling's own value (WorldParams.ceiling_friction) must not exceed it to take effect.
    pad_friction: float | None = None
    # One pad with a larger collision sphere (docs/reference.md §11: one of the authors' pads has
    # a 4 mm sphere, the others 2 mm): the leg's name (one of LEG_NAMES) or None. Its mass and
    # inertia stay those of a 2 mm pad.
    large_pad: str | None = None
    large_pad_radius_m: float = 0.004
    # Rotation of the second hip hinge about the first (the splay axis), rad. 0: the two hinges
    # are perpendicular to the leg; the authors' universal-joint frame was turned 0.786 rad,
    # which puts the second axis about 15 deg from body-vertical (docs/reference.md §11).
    hip_axis_rotation_rad: float = 0.0

    def __post_init__(self) -> None:
        _check_positive("total_mass_kg", self.total_mass_kg)
        if len(self.total_inertia) != 3:
            raise ValueError("total_inertia must be (Ixx, Iyy, Izz)")
        for axis, value in zip(("Ixx", "Iyy", "Izz"), self.total_inertia):
            _check_positive(f"total_inertia {axis}", value)
        for name in (
            "rotor_arm_m",
            "leg_radius_m",
            "pad_mass_kg",
            "pad_radius_m",
            "hip_stiffness_nm_per_rad",
            "leg_mass_per_m",
        ):
            _check_positive(name, getattr(self, name))
        _check_nonnegative("hip_damping_nms_per_rad", self.hip_damping_nms_per_rad)
        _check_finite("com_below_origin_m", self.com_below_origin_m)
        if abs(self.com_below_origin_m) > 0.02:
            raise ValueError(
                f"com_below_origin_m must be within +-0.02 m of the base origin, got {self.com_below_origin_m!r}"
            )
        _check_choice("sensing_frame", self.sensing_frame, SENSING_FRAMES)
        if self.pad_friction is not None:
            _check_positive("pad_friction", self.pad_friction)
        if self.large_pad is not None:
            _check_choice("large_pad", self.large_pad, LEG_NAMES)
        _check_positive("large_pad_radius_m", self.large_pad_radius_m)
        _check_finite("hip_axis_rotation_rad", self.hip_axis_rotation_rad)
        if abs(self.hip_axis_rotation_rad) > math.pi:
            raise ValueError(f"hip_axis_rotation_rad must be in [-pi, pi], got {self.hip_axis_rotation_rad!r}")

    def pad_collision_radius_m(self, leg: str) -> float:
        """Radius of the collision sphere of pad ``leg`` (``large_pad`` may differ)."""
        return self.large_pad_radius_m if leg == self.large_pad else self.pad_radius_m

    @property
    def com_m(self) -> tuple[float, float, float]:
        """The whole robot's CoM in the base frame."""
        return (0.0, 0.0, -self.com_below_origin_m)

    @property
    def leg_mass_kg(self) -> float:
        return self.leg_mass_per_m * self.gear.leg_length_m

    def with_gear(self, name: str) -> RobotParams:
        return replace(self, gear=gear_preset(name))


@dataclass(frozen=True)
class MotorParams:
    """Four brushed motors (docs/reference.md §2)."""

    max_thrust_n: float = 0.015 * GRAVITY  # 15 g per motor
    collective_limit_frac: float = 0.9  # collective command clamped to 90% of the max
    tau_rise_s: float = 0.05
    tau_fall_s: float = 0.15
    yaw_torque_per_n: float = 0.00618  # N m of reaction torque per N of thrust
    my_max_nmm: float = 8.0  # flip moment range [0, 8] N mm

    def __post_init__(self) -> None:
        for name in ("max_thrust_n", "tau_rise_s", "tau_fall_s", "my_max_nmm"):
            _check_positive(name, getattr(self, name))
        _check_nonnegative("yaw_torque_per_n", self.yaw_torque_per_n)
        _check_finite("collective_limit_frac", self.collective_limit_frac)
        if not 0 < self.collective_limit_frac <= 1:
            raise ValueError(f"collective_limit_frac must be in (0, 1], got {self.collective_limit_frac!r}")


# MuJoCo's own solver and contact settings (docs/reference.md §11.4): the values MuJoCo uses
# when a model does not set them, which the model leaves unwritten.
MUJOCO_SOLVERS = ("Newton", "CG", "PGS")
MUJOCO_CONES = ("pyramidal", "elliptic")
MUJOCO_DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class MujocoContact:
    """MuJoCo's solver and contact settings of the landing model (docs/reference.md §11.4).

    The defaults are the bundle's own choices (Newton, 10 iterations, pyramidal cones, impratio 1,
    solref (0.004, 1) everywhere, MuJoCo's default solimp, no noslip). ``solref_*`` and
    ``solimp_*`` apply to each robot part's contact with the ceiling ("pad", "box": either
    collision box, "leg": the leg rods), and ``solref_velcro`` to the pad's pin. The ODE engine
    ignores them: it has the authors' contact law.
    """

    solver: str = "Newton"
    iterations: int = 10
    cone: str = "pyramidal"
    impratio: float = 1.0
    noslip_iterations: int = 0
    solref_pad: tuple[float, float] = (0.004, 1.0)
    solref_box: tuple[float, float] = (0.004, 1.0)
    solref_leg: tuple[float, float] = (0.004, 1.0)
    solref_velcro: tuple[float, float] = (0.004, 1.0)
    solimp_pad: tuple[float, ...] = MUJOCO_DEFAULT_SOLIMP
    solimp_box: tuple[float, ...] = MUJOCO_DEFAULT_SOLIMP
    solimp_leg: tuple[float, ...] = MUJOCO_DEFAULT_SOLIMP

    def __post_init__(self) -> None:
        _check_choice("solver", self.solver, MUJOCO_SOLVERS)
        _check_choice("cone", self.cone, MUJOCO_CONES)
        for name in ("iterations", "noslip_iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (1 if name == "iterations" else 0):
                raise ValueError(f"{name} must be an int >= {1 if name == 'iterations' else 0}, got {value!r}")
        if not (math.isfinite(self.impratio) and self.impratio >= 1.0):
            raise ValueError(f"impratio must be a finite number >= 1, got {self.impratio!r}")
        for name in ("solref_pad", "solref_box", "solref_leg", "solref_velcro"):
            ref = tuple(getattr(self, name))
            if len(ref) != 2 or not all(math.isfinite(x) and x > 0 for x in ref):
                raise ValueError(f"{name} must be (time constant s, damping ratio), both > 0, got {ref!r}")
            object.__setattr__(self, name, tuple(float(x) for x in ref))
        for name in ("solimp_pad", "solimp_box", "solimp_leg"):
            imp = tuple(getattr(self, name))
            ok = len(imp) == 5 and 0 < imp[0] <= imp[1] < 1 and imp[2] > 0 and 0 < imp[3] < 1 and imp[4] >= 1
            if not ok:
                raise ValueError(
                    f"{name} must be (dmin, dmax, width m, midpoint, power) with 0 < dmin <= dmax < 1, "
                    f"width > 0, 0 < midpoint < 1, power >= 1; got {imp!r}"
                )
            object.__setattr__(self, name, tuple(float(x) for x in imp))


@dataclass(frozen=True)
class WorldParams:
    """The landing surface, step size and the episode rules (docs/reference.md §3, §3.1)."""

    ceiling_height_m: float = 2.1
    timestep_s: float = 0.001
    steps_per_decision: int = 10  # 100 Hz decisions
    ceiling_friction: float = 1.5
    tau0_s: float = 0.4  # launch at this time to contact
    max_time_before_trigger_s: float = 0.7
    max_time_after_trigger_total_s: float = 1.0  # episode total once triggered
    max_time_after_impact_s: float = 0.5
    fall_vz_mps: float = -0.5  # falling away: Vz <= this ...
    fall_height_m: float = 1.5  # ... while below this height
    # Decision clock (docs/reference.md §10.3). decision_phase: time from the launch to the first
    # 100 Hz decision, "random" (drawn per run, whole physics steps in [0, 10 ms)) or a fixed time
    # in s; 0 is the phase-locked clock of the paper's description (the bare simulator's default;
    # the environment defaults to "random"). observation_age: how old the sensor sample is that a
    # decision acts on, "random" (drawn per run the same way) or a fixed time in s; 0 = current.
    decision_phase: str | float = 0.0
    observation_age: str | float = 0.0
    # Approach (docs/reference.md §3, §10.1): "constant_velocity" (thrust exactly balances the
    # weight) or "velocity_hold" (a controller holding the launch velocity: thrust =
    # approach_ctrl_mass_kg * g + approach_vz_gain_n_per_mps * (Vz_launch - Vz), updated at each
    # 100 Hz decision; a controller mass below the real one leaves a steady sag of
    # (m - m_ctrl) g / gain) or "gtc" (the authors' geometric tracking controller in velocity mode:
    # the velocity loop in x and z, its position integral toward the origin, thrust along body z
    # steered by its attitude law, all with approach_ctrl_mass_kg and GtcGains; docs/reference.md §10.5).
    approach: str = "constant_velocity"
    approach_ctrl_mass_kg: float = APPROACH_CTRL_MASS_KG
    approach_vz_gain_n_per_mps: float = APPROACH_VZ_GAIN_N_PER_MPS
    # Nose-down pitch (deg) at which the robot is launched and which it holds until the trigger,
    # given for phi = 30 deg and scaled by cos(phi) / cos(30 deg) (:meth:`approach_pitch_rad`):
    # the vx excess it stands for is largest at shallow phi, and at phi = 90 there is no vx to
    # tilt toward. 0 = level (the paper, docs/reference.md §3); the authors' robot, inferred:
    # APPROACH_PITCH_AT_30_DEG (docs/reference.md §10.3). Symmetric thrust keeps the tilt: the
    # rotors' thrust has no moment about the CoM.
    approach_pitch_deg: float = 0.0
    # When the 90-degree motor cut is checked: every physics "step" or only at the 100 Hz
    # "decision" ticks (the authors' cut-off read the 100 Hz attitude, docs/reference.md §10.3).
    motor_cut_clock: str = "step"
    # Inclination of the landing plane, deg: 0 a floor, 90 a wall, 180 the paper's ceiling
    # (docs/reference.md §3.1, sim/surface.py). ceiling_height_m is then the height of the point the
    # ceiling is turned about, and every distance and rule above is read along the plane's normal.
    surface_angle_deg: float = CEILING_ANGLE_DEG
    # MuJoCo's solver and contact settings (MujocoContact; docs/reference.md §11.4).
    mujoco_contact: MujocoContact = field(default_factory=MujocoContact)

    def __post_init__(self) -> None:
        object.__setattr__(self, "surface_angle_deg", check_surface_angle(self.surface_angle_deg))
        for name in (
            "ceiling_height_m",
            "timestep_s",
            "tau0_s",
            "max_time_before_trigger_s",
            "max_time_after_trigger_total_s",
            "max_time_after_impact_s",
            "ceiling_friction",
        ):
            _check_positive(name, getattr(self, name))
        if not isinstance(self.steps_per_decision, int) or self.steps_per_decision < 1:
            raise ValueError(f"steps_per_decision must be a positive int, got {self.steps_per_decision!r}")
        for name in ("decision_phase", "observation_age"):
            _check_clock_offset(name, getattr(self, name), self.timestep_s, self.decision_dt_s)
        _check_choice("approach", self.approach, APPROACH_MODES)
        _check_positive("approach_ctrl_mass_kg", self.approach_ctrl_mass_kg)
        _check_positive("approach_vz_gain_n_per_mps", self.approach_vz_gain_n_per_mps)
        _check_finite("approach_pitch_deg", self.approach_pitch_deg)
        if abs(self.approach_pitch_deg) > APPROACH_PITCH_MAX_DEG:
            raise ValueError(
                f"approach_pitch_deg must be in [-{APPROACH_PITCH_MAX_DEG:g}, {APPROACH_PITCH_MAX_DEG:g}] deg "
                f"(nose-down positive), got {self.approach_pitch_deg!r}"
            )
        _check_choice("motor_cut_clock", self.motor_cut_clock, MOTOR_CUT_CLOCKS)
        if not isinstance(self.mujoco_contact, MujocoContact):
            raise ValueError(f"mujoco_contact must be a MujocoContact, got {self.mujoco_contact!r}")

    def clock_steps(self, name: str, rng: np.random.Generator | None) -> int:
        """``decision_phase`` or ``observation_age`` as whole physics steps; "random" draws from ``rng``."""
        value = getattr(self, name)
        if value == "random":
            if rng is None:
                raise ValueError(f"{name}='random' needs an rng (a seed) at launch")
            return int(rng.integers(0, self.steps_per_decision))
        return int(round(value / self.timestep_s))

    def approach_pitch_rad(self, phi_deg: float) -> float:
        """Nose-down approach pitch (rad) at flight angle ``phi_deg``: ``approach_pitch_deg`` scaled
        by cos(phi) / cos(30 deg), so the given value holds at phi = 30 and none is left at 90."""
        scale = math.cos(math.radians(phi_deg)) / math.cos(math.radians(30.0))
        return math.radians(self.approach_pitch_deg) * scale

    @property
    def decision_dt_s(self) -> float:
        return self.timestep_s * self.steps_per_decision


@dataclass(frozen=True)
class Randomization:
    """Domain randomization of total mass and total Iyy (docs/reference.md §7).

    Each episode draws mass ~ N(mean, std) and Iyy ~ N(mean, std); legs stay fixed and the base
    absorbs the change. Draws are clipped to +-4 std so that a tail draw stays physical.
    """

    enabled: bool = True
    mass_std_kg: float = 0.0005
    iyy_std: float = 1.5e-6
    clip_std: float = 4.0

    def __post_init__(self) -> None:
        _check_nonnegative("mass_std_kg", self.mass_std_kg)
        _check_nonnegative("iyy_std", self.iyy_std)
        _check_positive("clip_std", self.clip_std)


def to_dict(obj: Any) -> dict[str, Any]:
    """A plain-dict view of a config dataclass, for provenance records."""
    return asdict(obj)
