"""The MuJoCo engine: the MJCF model of :mod:`invland_lib.sim.model`, stepped by ``mj_step``.

Contacts and the Velcro are MuJoCo's own (docs/reference.md §1): soft contacts with the solver
settings of model.py, one ``connect`` equality per pad switched on at its first touch, the hip
springs as joint stiffness and damping, and the thrust lag as each actuator's ``filterexact``
filter. The landing plane is turned to the surface (docs/reference.md §3.1); on a surface other
than the ceiling the state is reported in the surface frame (base.py), converted after each step.
"""

from __future__ import annotations

import mujoco
import numpy as np

from invland_lib.sim.model import (
    LEG_NAMES,
    build_model,
    gear_mass_properties,
    nominal_totals,
    set_base_inertial,
    set_surface_plane,
)
from invland_lib.sim.params import MotorParams, RobotParams, WorldParams
from invland_lib.sim.surface import SurfaceFrame

# MuJoCo's warnings of a state gone bad; each resets the state (unless autoreset is disabled).
_BAD_STATE_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
)


class MujocoEngine:
    """:class:`~invland_lib.sim.engines.base.Engine` on MuJoCo. ``model`` and ``data`` are open
    to MuJoCo-only callers (rendering, tests)."""

    name = "mujoco"

    def __init__(self, robot: RobotParams, motors: MotorParams, world: WorldParams, thrust_gain: float):
        self.robot = robot
        self.model = build_model(robot, motors, world)
        self.model.actuator_gainprm[:, 0] = thrust_gain
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        self._gear = gear_mass_properties(robot)
        self._nominal_inertia = nominal_totals(robot)[1]
        self._pad_bodies = [m.body(f"pad_{n}").id for n in LEG_NAMES]
        self._base_id = m.body("base").id
        self._velcro = [m.equality(f"velcro_{n}").id for n in LEG_NAMES]
        self.dt = m.opt.timestep
        self.touch = d.sensordata  # a view: the touch sensors of model.py
        self.thrust = d.act
        # qpos addresses of each hip's (splay, swing) hinges (none with rigid legs)
        self._hip_adr = (
            []
            if robot.rigid_legs
            else [[m.jnt_qposadr[m.joint(f"hip_{n}_{a}").id] for a in ("splay", "swing")] for n in LEG_NAMES]
        )
        self.set_surface(SurfaceFrame(world.surface_angle_deg, world.ceiling_height_m))

    def set_surface(self, frame: SurfaceFrame) -> None:
        self.surface = frame
        set_surface_plane(self.model, frame)
        d = self.data
        if frame.is_ceiling:
            # Views: read each step without re-wrapping (the surface frame is the world's).
            self.qpos, self.qvel = d.qpos[0:7], d.qvel[0:6]
            self.__dict__.pop("step", None)  # the class's step: nothing to convert
        else:
            self.qpos, self.qvel = np.zeros(7), np.zeros(6)  # in the surface frame, after each step
            self._from_world = frame.from_world
            self._world_state = (d.qpos[0:7], d.qvel[0:6], self.qpos, self.qvel)
            self.step = self._step_in_surface_frame

    @property
    def time(self) -> float:
        return self.data.time

    def reset(
        self, total_mass_kg: float, total_iyy: float, qpos: np.ndarray, lin_vel: np.ndarray, thrust_n: np.ndarray
    ) -> None:
        m, d = self.model, self.data
        set_base_inertial(m, self.robot, total_mass_kg, total_iyy, self._gear, self._nominal_inertia)
        mujoco.mj_resetData(m, d)
        mujoco.mj_setConst(m, d)
        if not self.surface.is_ceiling:
            qpos, lin_vel = self.surface.to_world(qpos, lin_vel)
        d.qpos[0:7] = qpos
        d.qvel[0:3] = lin_vel
        d.eq_active[:] = 0
        d.act[:] = thrust_n
        mujoco.mj_forward(m, d)
        self._to_surface()

    def set_motor_command(self, command_n: np.ndarray, tau_s: np.ndarray) -> None:
        self.model.actuator_dynprm[:, 0] = tau_s
        self.data.ctrl[:] = command_n

    def step(self) -> int:
        mujoco.mj_step(self.model, self.data)  # looked up per call: benchmarks/bench_sim.py records it
        return self.data.ncon

    def _step_in_surface_frame(self) -> int:
        """``step`` on a surface other than the ceiling: the state converted after the step."""
        mujoco.mj_step(self.model, self.data)
        self._from_world(*self._world_state)
        return self.data.ncon

    def _to_surface(self) -> None:
        """The state in the surface frame (the body-axes angular velocity is the same in both)."""
        if self.surface.is_ceiling:
            return
        self._from_world(*self._world_state)

    def rotation(self) -> np.ndarray:
        rot = self.data.xmat[self._base_id].reshape(3, 3)
        return rot if self.surface.is_ceiling else self.surface.rotation.T @ rot

    def pin(self, pad: int) -> None:
        """Velcro: fix the pad's centre where it is now (eq_data[3:6] is the anchor in the world)."""
        m, d = self.model, self.data
        eq = self._velcro[pad]
        m.eq_data[eq, 0:3] = 0.0
        m.eq_data[eq, 3:6] = d.xpos[self._pad_bodies[pad]]
        d.eq_active[eq] = 1

    def diverged(self) -> bool:
        """A bad-state warning since the reset (MuJoCo then resets the state itself), or a state
        that is not finite (before the next step's check would warn)."""
        w = self.data.warning
        if any(w[i].number for i in _BAD_STATE_WARNINGS):
            return True
        return not (np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all())

    def hip_angles(self) -> np.ndarray:
        if not self._hip_adr:
            return np.zeros((4, 2))
        return self.data.qpos[np.asarray(self._hip_adr)].copy()
