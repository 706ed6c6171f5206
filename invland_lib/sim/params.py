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

GRAVITY = 9.8066  # m/s^2, docs/reference.md §3
G_PER_KG = 1000.0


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

    total_mass_kg: float = 0.0381
    total_inertia: tuple[float, float, float] = (27.93e-6, 30.46e-6, 47.12e-6)  # Ixx Iyy Izz, kg m^2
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
    # tests/test_stepping.py compares 60 random landings with and without them.
    pad_ball_joints: bool = False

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


@dataclass(frozen=True)
class WorldParams:
    """Ceiling, step size and the episode rules (docs/reference.md §3)."""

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

    def __post_init__(self) -> None:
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
