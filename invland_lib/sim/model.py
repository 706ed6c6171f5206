"""A parametric MJCF model of a Crazyflie 2.1 with spring-loaded legs and Velcro pads.

The model is generated from :class:`~invland_lib.sim.params.RobotParams`, so leg angle, leg length,
masses and inertia are parameters rather than hand-edited XML (docs/reference.md §1).

Frames: world z up, the ceiling is a plane at ``ceiling_height_m`` facing down (or that plane
turned to ``WorldParams.surface_angle_deg``, docs/reference.md §3.1). The robot's body
frame is x forward, y left, z up through the props, with its origin at the centre of mass of the
whole robot (or ``RobotParams.com_below_origin_m`` above it: the authors' simulated robot had its
CoM 3.7 mm below the base origin, docs/reference.md §10.2). A nose-up pitch is a rotation about -y.

Bodies::

    base (free joint)          inertia chosen so the robot's totals match docs/reference.md §1
      geoms body_box, base_box collision shapes; ceiling contact with either is "body contact"
      sites rotor_0..3, sensor
      leg_i (2 hinges: splay and swing, spring-damped)   rigid rod, hip to pad
        pad_i (ball joint, optional) 2 mm sphere carrying the Velcro

Velcro is modelled as one inactive ``connect`` equality per pad; the simulator switches it on,
anchored where the pad is, at the pad's first touch of the ceiling (the authors made a fixed joint
on contact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from invland_lib.sim.params import GRAVITY, LEG_NAMES, MotorParams, MujocoContact, RobotParams, WorldParams
from invland_lib.sim.surface import SurfaceFrame, quat_mul

__all__ = ["LEG_NAMES", "build_mjcf", "build_model", "set_base_inertial", "total_mass_properties"]
# Diagonal directions (x, y) of the legs and rotors, in the order of LEG_NAMES.
DIAGONALS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
# Propeller spin: diagonal rotors share a direction in an X quadrotor; +1 gives +z reaction torque.
ROTOR_SPIN = np.array([-1.0, 1.0, -1.0, 1.0])

# Contact bits: robot geoms collide with the ceiling only, never with each other.
_ROBOT_CONTYPE, _CEILING_CONAFFINITY = 2, 2
# Stiff but stable contact and Velcro constraint (time constant >= 2 physics steps): the defaults
# of MujocoContact (params.py), which a world's mujoco_contact may change per part.
CONTACT_SOLREF = MujocoContact().solref_pad
# Tiny armature on the pad ball joint: the sphere's own inertia (~2.5e-10 kg m^2) is too small for
# a 1 ms step; its rotation does not change the contact, so the value does not matter physically.
PAD_ARMATURE = 1e-8
PAD_DAMPING = 1e-6
# Newton converges in a few iterations on this small model; a 1e-6 tolerance is far below what
# changes an outcome (checked: the same landings as 1e-8) and makes hanging steps cheaper.
SOLVER_TOLERANCE = 1e-6


def _contact_options(mc: MujocoContact, default: MujocoContact) -> str:
    """The <option> attributes of ``mc`` that differ from MuJoCo's defaults (docs/reference.md
    §11.4); none for the defaults, so that the default model's XML is unchanged."""
    out = ""
    if mc.solver != default.solver:
        out += f' solver="{mc.solver}"'
    if mc.cone != default.cone:
        out += f' cone="{mc.cone}"'
    if mc.impratio != default.impratio:
        out += f' impratio="{mc.impratio:.9g}"'
    if mc.noslip_iterations != default.noslip_iterations:
        out += f' noslip_iterations="{mc.noslip_iterations}"'
    return out


def _part_solver(mc: MujocoContact, default: MujocoContact, part: str) -> str:
    """A robot part's solref/solimp attributes where ``mc`` differs from the defaults."""
    out = ""
    ref, imp = getattr(mc, f"solref_{part}"), getattr(mc, f"solimp_{part}")
    if ref != getattr(default, f"solref_{part}"):
        out += f' solref="{_vec(ref)}"'
    if imp != getattr(default, f"solimp_{part}"):
        out += f' solimp="{_vec(imp)}"'
    return out


@dataclass(frozen=True)
class LegGeometry:
    """Where one leg sits, in the body frame."""

    hip: np.ndarray  # hip position, m
    axis: np.ndarray  # unit vector hip -> pad
    splay_axis: np.ndarray  # hinge that tilts the leg outward/inward
    swing_axis: np.ndarray  # hinge that swings it sideways

    @property
    def frame(self) -> np.ndarray:
        """Rotation matrix whose columns are the leg frame's (x, y, z) = (splay, swing, axis)."""
        return np.column_stack([self.splay_axis, self.swing_axis, self.axis])


def swing_hinge_axis(params: RobotParams) -> np.ndarray:
    """The second hip hinge's axis in the leg frame: the swing axis turned about the splay axis.

    ``hip_axis_rotation_rad`` = 0 gives (0, 1, 0), perpendicular to the leg. The sign is chosen so
    that a positive rotation tilts the axis toward body-vertical: the authors' 0.786 rad puts it
    about 15 deg from vertical (docs/reference.md §11).
    """
    a = params.hip_axis_rotation_rad
    return np.array([0.0, math.cos(a), math.sin(a)])


def leg_geometry(params: RobotParams) -> list[LegGeometry]:
    """Hip positions and leg directions for the four legs (docs/reference.md §1, "leg")."""
    angle = np.deg2rad(params.gear.leg_angle_deg)
    legs = []
    for dx, dy in DIAGONALS:
        outward = np.array([dx, dy, 0.0]) / np.sqrt(2.0)
        axis = np.cos(angle) * np.array([0.0, 0.0, -1.0]) + np.sin(angle) * outward
        splay = np.cross(axis, outward)
        splay /= np.linalg.norm(splay)
        swing = np.cross(axis, splay)
        hip = np.array([dx * params.hip_xy_m, dy * params.hip_xy_m, params.hip_z_m])
        legs.append(LegGeometry(hip=hip, axis=axis, splay_axis=splay, swing_axis=swing))
    return legs


@dataclass(frozen=True)
class PartInertial:
    """A rigid part of a leg: its mass, where its centre sits along the leg from the hip, and its
    diagonal inertia about that centre in the leg frame (x splay, y swing, z along the leg)."""

    mass_kg: float
    along_m: float
    diag_inertia: tuple[float, float, float]


def leg_inertials(params: RobotParams) -> tuple[PartInertial, PartInertial]:
    """The rod (a solid cylinder, hip to pad centre) and the pad (a solid 2 mm sphere at its end)
    of one leg (docs/reference.md §1); every engine builds its legs from these."""
    length = params.gear.leg_length_m
    rod_i = params.leg_mass_kg * (3 * params.leg_radius_m**2 + length**2) / 12.0
    rod_a = params.leg_mass_kg * params.leg_radius_m**2 / 2.0
    pad_i = 0.4 * params.pad_mass_kg * params.pad_radius_m**2
    return (
        PartInertial(params.leg_mass_kg, length / 2, (rod_i, rod_i, rod_a)),
        PartInertial(params.pad_mass_kg, length, (pad_i, pad_i, pad_i)),
    )


def leg_rod_length_m(params: RobotParams) -> float:
    """The leg's collision capsule runs from the hip to this far along the leg: up to the pad
    sphere's centre less the pad's radius (the capsule's end cap then stays inside the pad)."""
    return params.gear.leg_length_m - params.pad_radius_m


def _rod_inertia(mass: float, length: float, radius: float, axis: np.ndarray) -> np.ndarray:
    """Inertia tensor of a solid cylinder about its own centre, in the frame of ``axis``'s coords."""
    perp = mass * (3 * radius**2 + length**2) / 12.0
    along = mass * radius**2 / 2.0
    uu = np.outer(axis, axis)
    return perp * (np.eye(3) - uu) + along * uu


def _point_shift(mass: float, r: np.ndarray) -> np.ndarray:
    """Parallel-axis term m (|r|^2 I - r r^T)."""
    return mass * (np.dot(r, r) * np.eye(3) - np.outer(r, r))


@dataclass(frozen=True)
class MassProperties:
    """Mass split between the base and the gear, about the robot's CoM (body frame)."""

    gear_mass_kg: float
    gear_first_moment: np.ndarray  # sum m_i r_i of legs and pads about the body origin, kg m
    gear_inertia: np.ndarray  # 3x3 about the body origin


def gear_mass_properties(params: RobotParams) -> MassProperties:
    """Legs and pads, which stay fixed under domain randomization."""
    length = params.gear.leg_length_m
    mass, first, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
    for leg in leg_geometry(params):
        rod_c = leg.hip + leg.axis * length / 2
        pad_c = leg.hip + leg.axis * length
        inertia += _rod_inertia(params.leg_mass_kg, length, params.leg_radius_m, leg.axis)
        inertia += _point_shift(params.leg_mass_kg, rod_c)
        inertia += (2.0 / 5.0) * params.pad_mass_kg * params.pad_radius_m**2 * np.eye(3)
        inertia += _point_shift(params.pad_mass_kg, pad_c)
        mass += params.leg_mass_kg + params.pad_mass_kg
        first += params.leg_mass_kg * rod_c + params.pad_mass_kg * pad_c
    return MassProperties(mass, first, inertia)


@dataclass(frozen=True)
class BaseInertial:
    """The base body's inertial element: what makes the totals come out right."""

    mass_kg: float
    com_m: np.ndarray  # base CoM in the body frame, chosen so the robot's CoM is the origin
    diag_inertia: np.ndarray  # about the base CoM


def base_inertial(
    gear: MassProperties,
    total_mass_kg: float,
    total_inertia: tuple[float, float, float],
    com_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> BaseInertial:
    """Solve for the base so that base + gear has the given totals about the CoM ``com_m``.

    ``com_m`` is the whole robot's CoM in the base frame (the origin unless the robot's CoM is
    meant to sit elsewhere, docs/reference.md §10.2). The gear is symmetric on the diagonals and
    the CoM on the z axis, so every tensor here is diagonal.
    """
    base_mass = total_mass_kg - gear.gear_mass_kg
    if base_mass <= 0:
        raise ValueError(f"total_mass_kg={total_mass_kg!r} is less than the legs and pads ({gear.gear_mass_kg:.6f} kg)")
    c = np.asarray(com_m, dtype=float)
    com = (total_mass_kg * c - gear.gear_first_moment) / base_mass
    about_origin = np.diag(total_inertia) + _point_shift(total_mass_kg, c) - gear.gear_inertia
    diag = np.diag(about_origin - _point_shift(base_mass, com)).copy()
    if np.any(diag <= 0):
        raise ValueError(f"total_inertia={total_inertia!r} is smaller than the legs and pads alone")
    return BaseInertial(base_mass, com, diag)


def nominal_totals(robot: RobotParams) -> tuple[float, tuple[float, float, float]]:
    """Total mass and (Ixx, Iyy, Izz) of a robot with this gear, about its CoM.

    NL gives the totals of docs/reference.md §1 by construction. Other gears keep the NL base (mass and inertia
    about its own CoM) and swap the legs, as a real gear swap would.
    """
    nl = robot.with_gear("NL")
    c = np.asarray(robot.com_m)
    base = base_inertial(gear_mass_properties(nl), robot.total_mass_kg, robot.total_inertia, robot.com_m)
    if robot.gear.name == "NL":
        return robot.total_mass_kg, tuple(robot.total_inertia)
    gear = gear_mass_properties(robot)
    mass = base.mass_kg + gear.gear_mass_kg
    com = (mass * c - gear.gear_first_moment) / base.mass_kg  # re-centre: the robot's CoM stays at com_m
    total = np.diag(base.diag_inertia) + _point_shift(base.mass_kg, com) + gear.gear_inertia - _point_shift(mass, c)
    return mass, tuple(float(x) for x in np.diag(total))


def _vec(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def build_mjcf(
    robot: RobotParams | None = None, motors: MotorParams | None = None, world: WorldParams | None = None
) -> str:
    """The MJCF text of the robot, its four motors, the Velcro constraints and the ceiling."""
    robot = robot or RobotParams()
    motors = motors or MotorParams()
    world = world or WorldParams()
    mass, inertia = nominal_totals(robot)
    base = base_inertial(gear_mass_properties(robot), mass, inertia, robot.com_m)
    # The totals of docs/reference.md §1 cannot come from a physical base with these legs: Ixx + Iyy - Izz of the
    # whole robot (2 * sum m z^2 = 11.3e-6 kg m^2) is less than the legs and pads alone give
    # (16.6e-6), so the base would break the triangle inequality that MuJoCo checks when
    # compiling. The dynamics need only a positive inertia, so compile with a balanced
    # placeholder and set the exact values afterwards (build_model -> set_base_inertial).
    placeholder = np.full(3, base.diag_inertia.max())

    legs = leg_geometry(robot)
    length = robot.gear.leg_length_m
    solref = _vec(CONTACT_SOLREF)
    mc = world.mujoco_contact
    default = MujocoContact()
    box_sol, leg_sol, pad_sol = (_part_solver(mc, default, part) for part in ("box", "leg", "pad"))
    # solmix 0 on the ceiling: a contact takes the robot part's solref and solimp as they are
    # (MuJoCo mixes two geoms' by their solmix weights); unwritten for the defaults.
    ceiling_mix = ' solmix="0"' if (box_sol or leg_sol or pad_sol) else ""
    parts: list[str] = []
    add = parts.append
    add(f'<mujoco model="crazyflie21_{robot.gear.name}">')
    add('  <compiler angle="radian" autolimits="true"/>')
    add(
        f'  <option timestep="{world.timestep_s:.9g}" gravity="0 0 {-GRAVITY:.9g}" integrator="implicitfast" '
        f'iterations="{mc.iterations}" ls_iterations="{mc.iterations}" tolerance="{SOLVER_TOLERANCE:g}"'
        f"{_contact_options(mc, default)}/>"
    )
    add('  <visual><global offwidth="640" offheight="480"/></visual>')
    add("  <default>")
    add(f'    <geom contype="{_ROBOT_CONTYPE}" conaffinity="0" condim="3" solref="{solref}" rgba="0.2 0.2 0.25 1"/>')
    add("  </default>")
    add("  <asset>")
    add(
        '    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.8 0.8 0.8" rgb2="0.65 0.65 0.7"/>'
    )
    add('    <material name="ceiling" texture="grid" texrepeat="20 20" rgba="1 1 1 1"/>')
    add("  </asset>")
    add("  <worldbody>")
    add('    <light name="top" pos="0 -1.5 1" dir="0 1 0.4" diffuse="0.8 0.8 0.8"/>')
    # A plane's collision side is its +z; flip it to face down (the ceiling), then turn it with the
    # surface (sim/surface.py): its pose is the surface frame's.
    pos, quat = surface_plane_pose(SurfaceFrame(world.surface_angle_deg, world.ceiling_height_m))
    add(
        f'    <geom name="ceiling" type="plane" size="6 6 0.01" pos="{_vec(pos)}" '
        f'quat="{_vec(quat)}" contype="0" conaffinity="{_CEILING_CONAFFINITY}"{ceiling_mix} rgba="1 1 1 1" '
        f'friction="{world.ceiling_friction:.9g} 0.005 0.0001" material="ceiling"/>'
    )
    add('    <body name="base" pos="0 0 1">')
    add('      <freejoint name="root"/>')
    add(f'      <inertial pos="{_vec(base.com_m)}" mass="{base.mass_kg:.9g}" diaginertia="{_vec(placeholder)}"/>')
    bx, by, bz = robot.body_box_half_m
    add(
        f'      <geom name="body_box" type="box" size="{bx:.9g} {by:.9g} {bz:.9g}" pos="0 0 {robot.body_box_z_m:.9g}"{box_sol} rgba="0.3 0.3 0.35 0.35"/>'
    )
    lx, ly, lz = robot.base_box_half_m
    add(
        f'      <geom name="base_box" type="box" size="{lx:.9g} {ly:.9g} {lz:.9g}" pos="0 0 {robot.base_box_z_m:.9g}"{box_sol} rgba="0.1 0.5 0.2 1"/>'
    )
    # Touch sensors read contact force inside their site: the cheap way to see contacts each step.
    add(
        f'      <site name="touch_body" type="box" size="{bx + 1e-3:.9g} {by + 1e-3:.9g} {bz + 1e-3:.9g}" pos="0 0 {robot.body_box_z_m:.9g}" rgba="0 0 0 0"/>'
    )
    add(
        f'      <site name="touch_base" type="box" size="{lx + 1e-3:.9g} {ly + 1e-3:.9g} {lz + 1e-3:.9g}" pos="0 0 {robot.base_box_z_m:.9g}" rgba="0 0 0 0"/>'
    )
    add(f'      <site name="sensor" pos="0 0 {robot.sensor_height_m:.9g}" size="0.003" rgba="1 0.5 0 1"/>')
    for i, (dx, dy) in enumerate(DIAGONALS):
        pos = (dx * robot.rotor_arm_m, dy * robot.rotor_arm_m, robot.rotor_height_m)
        add(
            f'      <site name="rotor_{i}" type="cylinder" size="0.023 0.001" pos="{_vec(pos)}" rgba="0.8 0.2 0.2 0.5"/>'
        )
    rod, pad = leg_inertials(robot)
    rod_i, _, rod_a = rod.diag_inertia
    pad_i = pad.diag_inertia[0]
    rod_end = leg_rod_length_m(robot)
    for name, leg in zip(LEG_NAMES, legs):
        frame = leg.frame
        xyaxes = _vec(np.concatenate([frame[:, 0], frame[:, 1]]))
        stiff, damp = robot.hip_stiffness_nm_per_rad, robot.hip_damping_nms_per_rad
        add(f'      <body name="leg_{name}" pos="{_vec(leg.hip)}" xyaxes="{xyaxes}">')
        if not robot.rigid_legs:
            add(
                f'        <joint name="hip_{name}_splay" type="hinge" axis="1 0 0" stiffness="{stiff:.9g}" damping="{damp:.9g}"/>'
            )
            add(
                f'        <joint name="hip_{name}_swing" type="hinge" axis="{_vec(swing_hinge_axis(robot))}" stiffness="{stiff:.9g}" damping="{damp:.9g}"/>'
            )
        add(
            f'        <inertial pos="0 0 {rod.along_m:.9g}" mass="{rod.mass_kg:.9g}" diaginertia="{rod_i:.9g} {rod_i:.9g} {rod_a:.9g}"/>'
        )
        add(
            f'        <geom name="leg_{name}" type="capsule" fromto="0 0 0 0 0 {rod_end:.9g}" size="{robot.leg_radius_m:.9g}" mass="0"{leg_sol} rgba="0.15 0.15 0.15 1"/>'
        )
        add(
            f'        <site name="touch_leg_{name}" type="capsule" fromto="0 0 0 0 0 {rod_end:.9g}" size="{robot.leg_radius_m + 1e-3:.9g}" rgba="0 0 0 0"/>'
        )
        add(f'        <body name="pad_{name}" pos="0 0 {length:.9g}">')
        if robot.pad_ball_joints:
            add(
                f'          <joint name="pad_{name}_ball" type="ball" armature="{PAD_ARMATURE:.9g}" damping="{PAD_DAMPING:.9g}"/>'
            )
        add(
            f'          <inertial pos="0 0 0" mass="{pad.mass_kg:.9g}" diaginertia="{pad_i:.9g} {pad_i:.9g} {pad_i:.9g}"/>'
        )
        pad_r = robot.pad_collision_radius_m(name)
        # Frictionless pads by default; with pad_friction a frictional contact (docs/reference.md §11).
        contact = (
            'condim="1"'
            if robot.pad_friction is None
            else f'condim="3" friction="{robot.pad_friction:.9g} 0.005 0.0001"'
        )
        add(
            f'          <geom name="pad_{name}" type="sphere" size="{pad_r:.9g}" mass="0" {contact}{pad_sol} rgba="0.9 0.75 0.2 1"/>'
        )
        add(f'          <site name="touch_pad_{name}" type="sphere" size="{pad_r + 1e-3:.9g}" rgba="0 0 0 0"/>')
        add("        </body>")
        add("      </body>")
    add("    </body>")
    add("  </worldbody>")
    add("  <equality>")
    for name in LEG_NAMES:
        add(
            f'    <connect name="velcro_{name}" body1="pad_{name}" anchor="0 0 0" active="false" solref="{_vec(mc.solref_velcro)}"/>'
        )
    add("  </equality>")
    # Thrust along each rotor's z, with its reaction torque about the same axis. The thrust lag is
    # a first-order filter whose time constant the simulator sets to rise or fall (motors.py).
    add("  <actuator>")
    for i, spin in enumerate(ROTOR_SPIN):
        gear = f"0 0 1 0 0 {spin * motors.yaw_torque_per_n:.9g}"
        add(
            f'    <general name="motor_{i}" site="rotor_{i}" gear="{gear}" dyntype="filterexact" '
            f'dynprm="{motors.tau_rise_s:.9g}" ctrlrange="0 {motors.max_thrust_n:.9g}" actrange="0 {motors.max_thrust_n:.9g}"/>'
        )
    add("  </actuator>")
    add("  <sensor>")
    add('    <touch name="touch_body" site="touch_body"/>')
    add('    <touch name="touch_base" site="touch_base"/>')
    for name in LEG_NAMES:
        add(f'    <touch name="touch_pad_{name}" site="touch_pad_{name}"/>')
    for name in LEG_NAMES:
        add(f'    <touch name="touch_leg_{name}" site="touch_leg_{name}"/>')
    add("  </sensor>")
    add("</mujoco>")
    return "\n".join(parts)


def surface_plane_pose(frame: SurfaceFrame) -> tuple[np.ndarray, np.ndarray]:
    """Position and (w, x, y, z) quaternion of the landing plane: the downward-facing ceiling turned
    by the surface frame (docs/reference.md §3.1); the paper's ceiling is (0, 0, h), (0, 1, 0, 0)."""
    return frame.pivot_m, quat_mul(frame.quat, (0.0, 1.0, 0.0, 0.0))


def set_surface_plane(model: mujoco.MjModel, frame: SurfaceFrame) -> None:
    """Move the compiled model's landing plane to ``frame`` (a new surface without a rebuild)."""
    gid = model.geom("ceiling").id
    model.geom_pos[gid], model.geom_quat[gid] = surface_plane_pose(frame)


def build_model(
    robot: RobotParams | None = None, motors: MotorParams | None = None, world: WorldParams | None = None
) -> mujoco.MjModel:
    """Compile the MJCF of :func:`build_mjcf` and give it the robot's nominal totals."""
    robot = robot or RobotParams()
    model = mujoco.MjModel.from_xml_string(build_mjcf(robot, motors, world))
    mass, inertia = nominal_totals(robot)
    set_base_inertial(model, robot, mass, inertia[1])
    return model


def randomized_base(
    robot: RobotParams,
    total_mass_kg: float,
    total_iyy: float,
    gear: MassProperties | None = None,
    nominal_inertia: tuple[float, float, float] | None = None,
) -> BaseInertial:
    """The base of a robot with these totals (docs/reference.md §7): Ixx and Izz stay nominal,
    the legs and pads as they are, the robot's CoM at ``robot.com_m`` (see :func:`set_base_inertial`)."""
    ixx, _, izz = nominal_inertia or nominal_totals(robot)[1]
    gear = gear or gear_mass_properties(robot)
    return base_inertial(gear, total_mass_kg, (ixx, total_iyy, izz), robot.com_m)


def set_base_inertial(
    model: mujoco.MjModel,
    robot: RobotParams,
    total_mass_kg: float,
    total_iyy: float,
    gear: MassProperties | None = None,
    nominal_inertia: tuple[float, float, float] | None = None,
) -> BaseInertial:
    """Give the robot new totals (domain randomization, docs/reference.md §7): the base absorbs the change.

    Ixx and Izz stay at their nominal totals; the legs and pads are untouched. The base CoM offset
    is re-solved so the robot's CoM stays at ``robot.com_m`` (the body origin unless the robot is
    meant to have its CoM below it). ``gear`` and ``nominal_inertia`` may be passed in precomputed
    (they depend only on ``robot``).
    """
    base = randomized_base(robot, total_mass_kg, total_iyy, gear, nominal_inertia)
    bid = model.body("base").id
    model.body_mass[bid] = base.mass_kg
    model.body_ipos[bid] = base.com_m
    model.body_inertia[bid] = base.diag_inertia
    return base


def total_mass_properties(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, CoM (world) and 3x3 inertia about the CoM (body axes), read back from MuJoCo.

    The rotational block of the free joint's mass matrix is the composite inertia about the free
    body's origin in its own frame; the parallel-axis term of the CoM's offset from that origin
    turns it into the inertia about the CoM (no change when the CoM is at the origin).
    """
    mujoco.mj_setConst(model, data)  # refresh subtree masses after set_base_inertial
    mujoco.mj_forward(model, data)
    root = model.body("base").id
    mass = float(model.body_mass[1:].sum())  # subtreemass is only refreshed by mj_setConst
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    com = data.subtree_com[root].copy()
    rot = data.xmat[root].reshape(3, 3)
    offset = rot.T @ (com - data.xpos[root])  # CoM in the base frame
    return mass, com, full[3:6, 3:6] - _point_shift(mass, offset)
