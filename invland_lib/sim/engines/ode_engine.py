"""The ODE engine: stock ODE 0.16 (Debian's libode, through the ``odepy`` ctypes binding) set up
as the authors' Gazebo 11 world (docs/reference.md §11.2).

The robot is built from the same :class:`RobotParams` and the same geometry and mass functions as
the MuJoCo model (model.py): a base body carrying the two collision boxes and the rotors, four
legs on universal joints at the hips (the splay axis fixed in the base, the swing axis in the
leg), each leg's rod capsule and pad sphere on one body (or, with ``pad_ball_joints``, the pad
on a ball joint of its own, the authors' layout), and the ceiling as a 10 x 2 x 0.01 m box on a
heavy body fixed to the world. One step (docs/reference.md §11.2, in the order of Gazebo's
World::Update):

1. the thrust lag, then each rotor's force along the body z and its yaw torque;
2. the hip springs and dampers as explicit torques, and the gyroscopic torques, explicitly;
3. contacts with the ceiling: at most 10 per geom pair (Gazebo's choice of which), each with the
   authors' surface (kp 1e13, kd 1 on both sides -> soft ERP and CFM; mu 1; no bounce);
4. the quick-step solver (50 iterations, SOR 1.3, ERP 0.2, CFM 0), twice when there are
   contacts: once with no correcting velocity for the velocities, once with an unlimited one for
   the positions (the fork's split correction with ``contact_max_correcting_vel`` 0);
5. which parts touched (the simulator pins a pad at its first touch; the joint acts from the
   next step, as the authors' sticky-pad plugin's did).

Where stock ODE differs from Gazebo's fork, the code says ``FORK:``.

A surface other than the ceiling (docs/reference.md §3.1) turns the ceiling's box about the point
(0, 0, h) with gravity left at world -z; the state is then reported in the surface frame (base.py).
"""

from __future__ import annotations

import ctypes
import math
from ctypes import POINTER, byref, sizeof

import numpy as np

from invland_lib.sim.engines.base import IMPACT_PARTS
from invland_lib.sim.model import (
    DIAGONALS,
    ROTOR_SPIN,
    gear_mass_properties,
    leg_geometry,
    leg_inertials,
    leg_rod_length_m,
    nominal_totals,
    randomized_base,
    swing_hinge_axis,
)
from invland_lib.sim.params import GRAVITY, LEG_NAMES, MotorParams, RobotParams, WorldParams
from invland_lib.sim.surface import SurfaceFrame

try:
    import odepy as ode
except Exception as err:  # odepy raises its own error when libode is missing
    raise ImportError(
        "the ODE engine needs the system library libode (Debian: apt-get install libode-dev, "
        f"as scripts/system-deps.sh does) and the Python package ode-python: {err}"
    ) from err

# -- The authors' world (docs/reference.md §11.2) ---------------------------------------------
QUICKSTEP_ITERATIONS = 50
QUICKSTEP_SOR = 1.3
WORLD_ERP = 0.2
WORLD_CFM = 0.0
# FORK: the fork's per-body min_depth 0 overrides the world's 0.001; stock ODE takes the world's.
SURFACE_LAYER_M = 0.0
SURFACE_KP = 1e13  # N/m, every robot collision and the ceiling
SURFACE_KD = 1.0  # N s/m
ROBOT_MU = 1.0
CEILING_MU = 1e5  # Gazebo takes the smaller of the two: 1 in effect
MAX_CONTACTS_PER_PAIR = 10
COLLIDE_CONTACTS = 250  # what Gazebo asks dCollide for before keeping 10
CEILING_MASS_KG = 1520.0
CEILING_SIZE_M = (10.0, 2.0, 0.01)
# dContactMu2 | Bounce | SoftERP | SoftCFM | Slip1 | Slip2 | Approx1 in stock ODE's bits (Gazebo's
# flags; the fork's Approx1 and Approx3 bits differ from stock's, §11.2).
CONTACT_MODE = 0x331D
# The divergence check (docs/reference.md §11.1). ODE has no warning of its own, and a blown-up
# ODE state can stay finite for a while, so the bounds are physical: far beyond anything this
# robot can do (approaches below 10 m/s, flips below 100 rad/s) and far below where it explodes.
MAX_SOUND_POSITION_M = 1e3
MAX_SOUND_SPEED_MPS = 1e3
MAX_SOUND_RATE_RADPS = 1e5

_kp = 1.0 / (1.0 / SURFACE_KP + 1.0 / SURFACE_KP)  # Gazebo: springs in series
_kd = SURFACE_KD + SURFACE_KD  # Gazebo: dampers summed


def soft_erp_cfm(dt: float) -> tuple[float, float]:
    """Gazebo's soft ERP and CFM of a contact for step ``dt`` (docs/reference.md §11.2)."""
    return dt * _kp / (dt * _kp + _kd), 1.0 / (dt * _kp + _kd)


# -- Fast handles for the per-step calls (odepy's wrappers build a new function per call) -------
_R = ode.dReal
_attach = ode.loadOde("dJointAttach", None, ode.dJointID, ode.dBodyID, ode.dBodyID)
_create_ball = ode.loadOde("dJointCreateBall", ode.dJointID, ode.dWorldID, ode.dJointGroupID)
_create_fixed = ode.loadOde("dJointCreateFixed", ode.dJointID, ode.dWorldID, ode.dJointGroupID)
_create_universal = ode.loadOde("dJointCreateUniversal", ode.dJointID, ode.dWorldID, ode.dJointGroupID)
_simple_space = ode.loadOde("dSimpleSpaceCreate", ode.dSpaceID, ode.dSpaceID)
_space_aabb = ode.loadOde("dGeomGetAABB", None, ode.dSpaceID, POINTER(_R))  # a space is a geom
_initialised = False


def _init_ode() -> None:
    global _initialised
    if not _initialised:
        ode.dInitODE2(0)
        _initialised = True


def _view(ptr, n: int) -> np.ndarray:
    """A numpy view of ``n`` dReals at an ODE pointer (body state lives as long as the body)."""
    return np.ctypeslib.as_array(ctypes.cast(ptr, POINTER(_R)), shape=(n,))


class _Body:
    """One ODE body, with numpy views of its state (no call needed to read or restore it)."""

    def __init__(self, world, mass_kg: float, diag: np.ndarray, pos: np.ndarray, rot: np.ndarray):
        self.id = ode.dBodyCreate(world)
        m = ode.dMass()
        ode.dMassSetParameters(byref(m), mass_kg, 0.0, 0.0, 0.0, *map(float, diag), 0.0, 0.0, 0.0)
        ode.dBodySetMass(self.id, byref(m))
        ode.dBodySetPosition(self.id, *map(float, pos))
        r = ode.dMatrix3(*[float(x) for row in rot for x in (*row, 0.0)])
        ode.dBodySetRotation(self.id, r)
        # FORK: the fork adds the gyroscopic torque explicitly; stock ODE's is implicit. So it is off
        # here and added as an explicit torque each step (in OdeEngine.step).
        ode.dBodySetGyroscopicMode(self.id, 0)
        self.diag_f = tuple(float(x) for x in diag)
        self.pos = _view(ode.dBodyGetPosition(self.id), 3)
        self.quat = _view(ode.dBodyGetQuaternion(self.id), 4)
        self.rot = _view(ode.dBodyGetRotation(self.id), 12).reshape(3, 4)
        self.lvel = _view(ode.dBodyGetLinearVel(self.id), 3)
        self.avel = _view(ode.dBodyGetAngularVel(self.id), 3)
        self.force = _view(ode.dBodyGetForce(self.id), 3)
        self.torque = _view(ode.dBodyGetTorque(self.id), 3)
        # pos, quat, R, velocities and the force accumulators: what the split step saves and restores.
        # ODE keeps them in one run of 36 dReals (pos 4, R 12, q 4, lvel, avel, force, torque 4
        # each); where the layout says so, one view of the run saves and restores them at once.
        start = ctypes.cast(ode.dBodyGetPosition(self.id), ctypes.c_void_p).value
        end = ctypes.cast(ode.dBodyGetTorque(self.id), ctypes.c_void_p).value
        if end - start == 32 * sizeof(_R):
            self.state = (_view(ode.dBodyGetPosition(self.id), 36),)
        else:
            self.state = (self.pos, self.quat, self.rot, self.lvel, self.avel, self.force, self.torque)


class OdeEngine:
    """:class:`~invland_lib.sim.engines.base.Engine` on stock ODE, as the authors' Gazebo world."""

    name = "ode"

    def __init__(self, robot: RobotParams, motors: MotorParams, world: WorldParams, thrust_gain: float):
        _init_ode()
        self.robot, self.motors, self.world = robot, motors, world
        self.thrust_gain = float(thrust_gain)
        self.dt = world.timestep_s
        self._h = world.ceiling_height_m
        self._gear = gear_mass_properties(robot)
        self._nominal_inertia = nominal_totals(robot)[1]
        self._legs = leg_geometry(robot)
        self._rod, self._pad = leg_inertials(robot)
        self._soft_erp, self._soft_cfm = soft_erp_cfm(self.dt)
        # The rotors, in the base frame: thrust along +z at each, yaw torque spin * k * thrust.
        self._rotor_xy = DIAGONALS * robot.rotor_arm_m
        self._yaw = ROTOR_SPIN * motors.yaw_torque_per_n
        self._arm_f: tuple = ()  # rotor thrusts -> base torque about its CoM (set at each build)
        self.qpos, self.qvel = np.zeros(7), np.zeros(6)
        self.touch = np.zeros(len(IMPACT_PARTS))
        self.thrust = np.zeros(4)
        self._command_f, self._alpha_f = [0.0] * 4, [1.0] * 4
        self._world = None
        self._contact_buf = (ode.dContactGeom * COLLIDE_CONTACTS)()
        self._contact = ode.dContact()
        s = self._contact.surface
        s.mode, s.mu, s.mu2 = CONTACT_MODE, min(ROBOT_MU, CEILING_MU), min(ROBOT_MU, CEILING_MU)
        s.bounce, s.bounce_vel = 0.0, 1e6
        s.soft_erp, s.soft_cfm = self._soft_erp, self._soft_cfm
        self._time = 0.0
        self.set_surface(SurfaceFrame(world.surface_angle_deg, world.ceiling_height_m))

    def set_surface(self, frame: SurfaceFrame) -> None:
        """The landing surface of the next reset (each reset builds a new world)."""
        self.surface = frame
        # The contact pre-check: the robot's bounding box reaches the plane when its support along
        # the normal into the surface (nx >= 0, nz) reaches the plane's offset h cos(alpha).
        c, s = frame.cos_sin
        self._normal_f = (s, c)
        self._plane_offset = frame.height_m * c

    # --------------------------------------------------------------------------------- building
    def _build(self, total_mass_kg: float, total_iyy: float, qpos: np.ndarray, lin_vel: np.ndarray) -> None:
        """A new world with the robot at ``qpos`` (legs at rest) and the ceiling."""
        if self._world is not None:
            self._destroy()
        if not self.surface.is_ceiling:  # the launch is given in the surface frame
            qpos, lin_vel = self.surface.to_world(qpos, lin_vel)
        r = self.robot
        w = self._world = ode.dWorldCreate()
        ode.dWorldSetGravity(w, 0.0, 0.0, -GRAVITY)
        ode.dWorldSetERP(w, WORLD_ERP)
        ode.dWorldSetCFM(w, WORLD_CFM)
        ode.dWorldSetQuickStepNumIterations(w, QUICKSTEP_ITERATIONS)
        # FORK: the fork's friction-only extra iterations, friction SOR, lambda smoothing, fixed row
        # order and warm start have no stock counterpart; stock reorders rows at random (seeded).
        ode.dWorldSetQuickStepW(w, QUICKSTEP_SOR)
        ode.dWorldSetContactSurfaceLayer(w, SURFACE_LAYER_M)
        ode.dWorldSetAutoDisableFlag(w, 0)
        ode.dWorldSetDamping(w, 0.0, 0.0)
        self._rand_seed = 0  # the row reordering's generator: every run the same (see step)
        self._contacts = ode.dJointGroupCreate(0)
        self._space = _simple_space(None)  # the robot's geoms only: no pair within the robot
        base = randomized_base(r, total_mass_kg, total_iyy, self._gear, self._nominal_inertia)
        self._com = base.com_m  # base CoM in the base frame: the ODE body's origin
        self._com_f = tuple(float(x) for x in self._com)
        rx, ry = self._rotor_xy[:, 0] - self._com[0], self._rotor_xy[:, 1] - self._com[1]
        # r x (0, 0, f) = (y f, -x f, 0), and the yaw: one row of four per torque component
        self._arm_f = tuple(tuple(float(x) for x in row) for row in (ry, -rx, self._yaw))
        rot = _quat_to_rot(qpos[3:7])
        origin = np.asarray(qpos[0:3], float)
        self._base = _Body(w, base.mass_kg, base.diag_inertia, origin + rot @ self._com, rot)
        self._geoms: list = []
        for half, z in ((r.body_box_half_m, r.body_box_z_m), (r.base_box_half_m, r.base_box_z_m)):
            g = ode.dCreateBox(self._space, *(2.0 * x for x in half))
            ode.dGeomSetBody(g, self._base.id)
            ode.dGeomSetOffsetPosition(g, *map(float, np.array([0.0, 0.0, z]) - self._com))
            self._geoms.append(g)
        # Legs: rod and pad on one body whose origin is their joint CoM, on the leg's axis; with
        # pad_ball_joints, the pad is a body of its own on a ball joint at its centre (the
        # authors' layout).
        rod, pad = self._rod, self._pad
        balls = r.pad_ball_joints
        leg_mass = rod.mass_kg + (0.0 if balls else pad.mass_kg)
        c = rod.along_m if balls else (rod.mass_kg * rod.along_m + pad.mass_kg * pad.along_m) / leg_mass
        diag = np.array(rod.diag_inertia) + (0.0 if balls else np.array(pad.diag_inertia))
        diag[:2] += rod.mass_kg * (rod.along_m - c) ** 2 + (0.0 if balls else pad.mass_kg * (pad.along_m - c) ** 2)
        self._pad_offset = np.array([0.0, 0.0, pad.along_m - c])  # pad centre, leg body frame
        rod_end = leg_rod_length_m(r)
        self._leg_bodies, self._pad_bodies, self._hips, pads = [], [], [], []
        swing = swing_hinge_axis(r)
        for name, leg in zip(LEG_NAMES, self._legs):
            leg_rot = rot @ leg.frame
            hip = origin + rot @ leg.hip
            body = _Body(w, leg_mass, diag, hip + leg_rot @ np.array([0.0, 0.0, c]), leg_rot)
            cap = ode.dCreateCapsule(self._space, r.leg_radius_m, rod_end)
            ode.dGeomSetBody(cap, body.id)
            ode.dGeomSetOffsetPosition(cap, 0.0, 0.0, rod_end / 2 - c)
            sphere = ode.dCreateSphere(self._space, r.pad_collision_radius_m(name))
            if balls:
                centre = body.pos + leg_rot @ self._pad_offset
                pad_body = _Body(w, pad.mass_kg, np.array(pad.diag_inertia), centre, leg_rot)
                ode.dGeomSetBody(sphere, pad_body.id)
                ball = _create_ball(w, None)
                _attach(ball, pad_body.id, body.id)
                ode.dJointSetBallAnchor(ball, *map(float, centre))
                self._pad_bodies.append(pad_body)
            else:
                ode.dGeomSetBody(sphere, body.id)
                ode.dGeomSetOffsetPosition(sphere, *map(float, self._pad_offset))
            pads.append(sphere)
            self._geoms.append(cap)
            self._leg_bodies.append(body)
            if r.rigid_legs:  # welded to the base (a design-study option)
                j = _create_fixed(w, None)
                _attach(j, body.id, self._base.id)
                ode.dJointSetFixed(j)
                continue
            # The hip: a universal joint attached (leg, base), as Gazebo does: axis 1 (the swing
            # hinge) turns with the leg, axis 2 (the splay hinge) with the base. Angles are zero
            # in this pose, the springs' rest.
            j = _create_universal(w, None)
            _attach(j, body.id, self._base.id)
            ode.dJointSetUniversalAnchor(j, *map(float, hip))
            ode.dJointSetUniversalAxis1(j, *map(float, leg_rot @ swing))
            ode.dJointSetUniversalAxis2(j, *map(float, leg_rot @ np.array([1.0, 0.0, 0.0])))
            self._hips.append(j)
        # Touch order of IMPACT_PARTS: body box, base box, the pads, the leg rods.
        self._geoms = self._geoms[:2] + pads + self._geoms[2:]
        pad_holders = self._pad_bodies if balls else self._leg_bodies
        self._part_body = [self._base.id] * 2 + [b.id for b in pad_holders] + [b.id for b in self._leg_bodies]
        self._bodies = [self._base, *self._leg_bodies, *self._pad_bodies]
        for b in self._bodies:
            ode.dBodySetLinearVel(b.id, *map(float, lin_vel))
        # The ceiling: a heavy body without gravity, fixed to the world (the authors' world).
        sx, sy, sz = CEILING_SIZE_M
        # On another surface, the same box turned about (0, 0, h), its underside the plane.
        turn = self.surface.rotation
        self._ceiling = _Body(
            w,
            CEILING_MASS_KG,
            CEILING_MASS_KG / 12.0 * np.array([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2]),
            np.array([0.0, 0.0, self._h]) + turn @ np.array([0.0, 0.0, sz / 2]),
            turn,
        )
        ode.dBodySetGravityMode(self._ceiling.id, 0)
        self._ceiling_geom = ode.dCreateBox(None, sx, sy, sz)
        ode.dGeomSetBody(self._ceiling_geom, self._ceiling.id)
        fix = _create_fixed(w, None)
        _attach(fix, self._ceiling.id, None)
        ode.dJointSetFixed(fix)
        self._all_bodies = [*self._bodies, self._ceiling]
        self._pinned = [False] * 4
        self._aabb = (_R * 6)()

    def _destroy(self) -> None:
        ode.dJointGroupDestroy(self._contacts)
        ode.dGeomDestroy(self._ceiling_geom)
        ode.dSpaceDestroy(self._space)  # and its geoms (cleanup is on by default)
        ode.dWorldDestroy(self._world)  # and its bodies and joints
        self._world = None

    def __del__(self):
        if getattr(self, "_world", None) is not None:
            try:
                self._destroy()
            except Exception:  # at interpreter shutdown the binding may be gone first: nothing to free
                pass

    # ------------------------------------------------------------------------------- interface
    @property
    def time(self) -> float:
        return self._time

    def reset(
        self, total_mass_kg: float, total_iyy: float, qpos: np.ndarray, lin_vel: np.ndarray, thrust_n: np.ndarray
    ) -> None:
        self._build(total_mass_kg, total_iyy, qpos, lin_vel)
        self.thrust[:] = thrust_n
        self._command_f = [float(x) for x in thrust_n]
        self._time = 0.0
        self.touch[:] = 0.0
        self._read_state()

    def set_motor_command(self, command_n: np.ndarray, tau_s: np.ndarray) -> None:
        self._command_f = [float(x) for x in command_n]
        self._alpha_f = [math.exp(-self.dt / float(t)) for t in tau_s]

    def rotation(self) -> np.ndarray:
        rot = self._base.rot[:, :3].copy()
        return rot if self.surface.is_ceiling else self.surface.rotation.T @ rot

    def pin(self, pad: int) -> None:
        """The sticky pad, made now and so acting from the next step: with pad ball joints, as
        the authors' plugin made it, a fixed joint between the pad and the ceiling that keeps
        their relative pose as it is; without, a ball joint between the leg and the ceiling at
        the pad's centre, which is what that fixed joint amounts to. The pad-ceiling pair
        collides no more (Gazebo skips jointed pairs); the leg rod still does."""
        if self._pad_bodies:
            j = _create_fixed(self._world, None)
            _attach(j, self._ceiling.id, self._pad_bodies[pad].id)  # (other, pad), as Gazebo does
            ode.dJointSetFixed(j)
        else:
            body = self._leg_bodies[pad]
            centre = body.pos + body.rot[:, :3] @ self._pad_offset
            j = _create_ball(self._world, None)
            _attach(j, body.id, self._ceiling.id)
            ode.dJointSetBallAnchor(j, *map(float, centre))
        self._pinned[pad] = True

    def diverged(self) -> bool:
        """ODE has no bad-state warning: a state that is not finite, or beyond the physical bounds
        above, is its sign (a broken ODE state stays broken, so looking when asked suffices)."""
        q, v = np.abs(self.qpos), np.abs(self.qvel)
        return not (  # NaN fails every comparison
            q[0:3].max() < MAX_SOUND_POSITION_M
            and v[0:3].max() < MAX_SOUND_SPEED_MPS
            and v[3:6].max() < MAX_SOUND_RATE_RADPS
        )

    def hip_angles(self) -> np.ndarray:
        """Axis 2 of each universal joint is the splay hinge, axis 1 the swing hinge (see _build)."""
        if not self._hips:
            return np.zeros((4, 2))
        return np.array(
            [(ode.dJointGetUniversalAngle2(j), ode.dJointGetUniversalAngle1(j)) for j in self._hips], dtype=float
        )

    def step(self) -> int:
        dt = self.dt
        # 1. The thrust lag (Gazebo's motor plugin updates the filter, then applies the force).
        # Python floats throughout: on 4- and 3-vectors they cost less than numpy's calls.
        thrust = [a * t + (1.0 - a) * c for a, t, c in zip(self._alpha_f, self.thrust.tolist(), self._command_f)]
        self.thrust[:] = thrust
        g = self.thrust_gain
        f = [g * t for t in thrust]
        base = self._base
        ax, ay, az = self._arm_f  # sum of r x (0, 0, f), plus the yaw torques
        ode.dBodyAddRelForce(base.id, 0.0, 0.0, f[0] + f[1] + f[2] + f[3])
        ode.dBodyAddRelTorque(
            base.id,
            ax[0] * f[0] + ax[1] * f[1] + ax[2] * f[2] + ax[3] * f[3],
            ay[0] * f[0] + ay[1] * f[1] + ay[2] * f[2] + ay[3] * f[3],
            az[0] * f[0] + az[1] * f[1] + az[2] * f[2] + az[3] * f[3],
        )
        # 2. Hip springs and dampers, explicit (Gazebo's default), then the gyroscopic torques.
        k, d = self.robot.hip_stiffness_nm_per_rad, self.robot.hip_damping_nms_per_rad
        for j in self._hips:
            t1 = -k * ode.dJointGetUniversalAngle1(j) - d * ode.dJointGetUniversalAngle1Rate(j)
            t2 = -k * ode.dJointGetUniversalAngle2(j) - d * ode.dJointGetUniversalAngle2Rate(j)
            ode.dJointAddUniversalTorques(j, t1, t2)
        for b in self._bodies:
            (r00, r01, r02, _), (r10, r11, r12, _), (r20, r21, r22, _) = b.rot.tolist()
            wx, wy, wz = b.avel.tolist()
            ix, iy, iz = b.diag_f
            bx = ix * (r00 * wx + r10 * wy + r20 * wz)  # I w in body axes
            by = iy * (r01 * wx + r11 * wy + r21 * wz)
            bz = iz * (r02 * wx + r12 * wy + r22 * wz)
            lx = r00 * bx + r01 * by + r02 * bz  # ... and in world axes
            ly = r10 * bx + r11 * by + r12 * bz
            lz = r20 * bx + r21 * by + r22 * bz
            ode.dBodyAddTorque(b.id, -(wy * lz - wz * ly), -(wz * lx - wx * lz), -(wx * ly - wy * lx))
        # 3. Contacts with the ceiling, only when the robot's bounding box reaches it.
        self.touch[:] = 0.0
        ncon = 0
        ode.dJointGroupEmpty(self._contacts)
        _space_aabb(self._space, self._aabb)
        if self.surface.is_ceiling:
            reach = self._aabb[5] >= self._h
        else:
            nx, nz = self._normal_f
            a = self._aabb
            reach = nx * a[1] + nz * (a[5] if nz >= 0 else a[4]) >= self._plane_offset
        if reach:
            ncon = self._collide()
        # 4. The solver: once, or twice to split the contact correction. ODE's generator is global:
        # each engine carries its own seed across steps, so two engines in one process stay
        # independent of how their steps interleave.
        w = self._world
        ode.dRandSetSeed(self._rand_seed)
        if ncon:
            self._split_step()
        else:
            ode.dWorldQuickStep(w, dt)
        self._rand_seed = ode.dRandGetSeed()
        self._time += dt
        self._read_state()
        return ncon

    # ------------------------------------------------------------------------------ internals
    def _collide(self) -> int:
        buf, c, size = self._contact_buf, self._contact, sizeof(ode.dContactGeom)
        ceiling, cbody = self._ceiling_geom, self._ceiling.id
        total = 0
        for part, g in enumerate(self._geoms):
            if 2 <= part < 6 and self._pinned[part - 2]:
                continue  # a pinned pad is jointed to the ceiling: Gazebo skips the pair
            n = ode.dCollide(g, ceiling, COLLIDE_CONTACTS, buf, size)
            if n <= 0:
                continue
            keep = range(n)
            if n > MAX_CONTACTS_PER_PAIR:  # Gazebo keeps the first 9 and the deepest of the rest
                rest = max(range(MAX_CONTACTS_PER_PAIR - 1, n), key=lambda i: buf[i].depth)
                keep = [*range(MAX_CONTACTS_PER_PAIR - 1), rest]
            body = self._part_body[part]
            for i in keep:
                c.geom = buf[i]
                j = ode.dJointCreateContact(self._world, self._contacts, byref(c))
                _attach(j, body, cbody)
            self.touch[part] = float(len(keep))
            total += len(keep)
        return total

    def _split_step(self) -> None:
        """FORK: the fork solves for the velocities without any correcting velocity (its
        contact_max_correcting_vel is 0) and for the positions with the full soft-ERP correction,
        in one sweep. Stock ODE has one correcting-velocity cap for both, so: save the state, solve
        with the cap 0 and keep the velocities; restore, solve uncapped and keep the positions.
        Joint rows are corrected in both solves (the fork's cap of their drift correction cannot
        be split this way, docs/reference.md §11.2)."""
        w, dt = self._world, self.dt
        saved = [tuple(a.copy() for a in b.state) for b in self._all_bodies]
        ode.dWorldSetContactMaxCorrectingVel(w, 0.0)
        ode.dWorldQuickStep(w, dt)
        velocities = [(b.lvel.copy(), b.avel.copy()) for b in self._all_bodies]
        for b, values in zip(self._all_bodies, saved):
            for view, value in zip(b.state, values):
                view[...] = value
        ode.dWorldSetContactMaxCorrectingVel(w, math.inf)
        ode.dWorldQuickStep(w, dt)
        for b, (lv, av) in zip(self._all_bodies, velocities):
            b.lvel[:] = lv
            b.avel[:] = av

    def _read_state(self) -> None:
        """qpos and qvel of the base frame's origin (the ODE body sits at the base's CoM)."""
        b = self._base
        (r00, r01, r02, _), (r10, r11, r12, _), (r20, r21, r22, _) = b.rot.tolist()
        cx, cy, cz = self._com_f
        ox, oy, oz = r00 * cx + r01 * cy + r02 * cz, r10 * cx + r11 * cy + r12 * cz, r20 * cx + r21 * cy + r22 * cz
        px, py, pz = b.pos.tolist()
        wx, wy, wz = b.avel.tolist()
        vx, vy, vz = b.lvel.tolist()
        self.qpos[:] = (px - ox, py - oy, pz - oz, *b.quat.tolist())
        self.qvel[:] = (
            vx - (wy * oz - wz * oy),
            vy - (wz * ox - wx * oz),
            vz - (wx * oy - wy * ox),
            r00 * wx + r10 * wy + r20 * wz,
            r01 * wx + r11 * wy + r21 * wz,
            r02 * wx + r12 * wy + r22 * wz,
        )
        if not self.surface.is_ceiling:
            self.surface.from_world(self.qpos, self.qvel, self.qpos, self.qvel)


def _quat_to_rot(q) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


__all__ = ["OdeEngine", "soft_erp_cfm"]
