"""The ODE engine pinned with numbers (docs/reference.md §11.2): free flight against MuJoCo, the
hip spring's frequency, the pinned pad as a pendulum's pivot, the rigid ceiling, the sticky pad."""

import math

import numpy as np
import pytest

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.envs.presets import preset_kwargs
from invland_lib.sim.model import leg_geometry, leg_inertials, swing_hinge_axis
from invland_lib.sim.params import GRAVITY, RobotParams
from invland_lib.sim.simulator import LandingSim, fly_scripted

ode_engine = pytest.importorskip("invland_lib.sim.engines.ode_engine", reason="the ODE engine needs libode")
ode = ode_engine.ode


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _quat(rot: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix (its angle below pi)."""
    w = math.sqrt(max(0.0, 1.0 + np.trace(rot))) / 2
    return np.array(
        [w, (rot[2, 1] - rot[1, 2]) / (4 * w), (rot[0, 2] - rot[2, 0]) / (4 * w), (rot[1, 0] - rot[0, 1]) / (4 * w)]
    )


def _zero_crossing_period(t: np.ndarray, x: np.ndarray) -> float:
    """Twice the mean time between the (linearly interpolated) zero crossings of ``x``."""
    i = np.nonzero(np.sign(x[:-1]) != np.sign(x[1:]))[0]
    times = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    assert len(times) >= 4, "fewer than one and a half periods"
    return float(2 * np.mean(np.diff(times)))


@pytest.mark.parametrize("preset", ["paper", "authors_gazebo"])
@pytest.mark.parametrize("v_mps, phi_deg", [(1.8, 75.0), (3.0, 60.0), (2.0, 40.0)])
def test_free_flight_agrees_with_mujoco(preset, v_mps, phi_deg):
    """Launch, approach (the authors' velocity hold under authors_gazebo) and flip (tau 0.22 s,
    My 7.8 N mm) in both engines: the base within 1 mm at the flip and at every step up to the
    first impact, the pitch within 2 deg (ODE's thrust lag is updated before the force is applied,
    as Gazebo's motor plugin does, MuJoCo's after), and the first impact in the same millisecond
    or the next."""
    kwargs = preset_kwargs(preset, domain_randomization=False, decision_phase=0.0)
    runs = {}
    for engine in ("mujoco", "ode"):
        sim = InvertedLandingEnv(**kwargs, engine=engine).sim
        sim.launch(v_mps, phi_deg, seed=1)
        while sim.true_tau_s > 0.22 + 1e-4:
            sim.step_decision()
        at_flip = sim.position_m
        sim.flip(7.8)
        path = []
        while not sim.done and math.isnan(sim.outcome.t_first_impact_s):
            sim.advance(1)
            path.append((*sim.position_m, sim.pitch_deg))
        runs[engine] = (at_flip, np.array(path[:-1]), sim.outcome.t_first_impact_s)
    (flip_mj, path_mj, impact_mj), (flip_ode, path_ode, impact_ode) = runs["mujoco"], runs["ode"]
    assert np.abs(flip_mj - flip_ode).max() < 1e-3
    n = min(len(path_mj), len(path_ode))
    assert n > 100
    assert np.abs(path_mj[:n, :3] - path_ode[:n, :3]).max() < 1e-3
    assert np.abs(path_mj[:n, 3] - path_ode[:n, 3]).max() < 2.0
    assert abs(impact_mj - impact_ode) <= 1e-3 + 1e-9


def _hanging_engine(robot: RobotParams):
    """An ODE engine with the robot at rest far below the ceiling, no gravity, motors off."""
    sim = LandingSim(robot=robot, engine="ode")
    eng = sim.engine
    eng.reset(
        sim.nominal_mass_kg, sim.nominal_iyy, np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.zeros(4)
    )
    eng.set_motor_command(np.zeros(4), np.full(4, 0.15))
    return sim, eng


@pytest.mark.parametrize("hinge", ["splay", "swing"])
def test_hip_spring_oscillates_at_sqrt_k_over_i(hinge):
    """The base held fixed, gravity off, one leg turned 0.05 rad about one hip hinge and let go:
    it oscillates at sqrt(k / I), I the leg's (rod and pad) inertia about that hinge through the
    hip, to within 2 % in period (the damping, zeta 0.08, moves it by 0.3 %)."""
    robot = RobotParams()
    sim, eng = _hanging_engine(robot)
    ode.dWorldSetGravity(eng._world, 0.0, 0.0, 0.0)
    hold = ode.dJointCreateFixed(eng._world, 0)
    ode.dJointAttach(hold, eng._base.id, 0)
    ode.dJointSetFixed(hold)
    leg, body = leg_geometry(robot)[0], eng._leg_bodies[0]
    axis_leg = np.array([1.0, 0.0, 0.0]) if hinge == "splay" else swing_hinge_axis(robot)
    axis = leg.frame @ axis_leg  # world = base frame at this pose
    hip = np.array([0.0, 0.0, 1.0]) + leg.hip
    turn = _rot(axis, 0.05)
    ode.dBodySetPosition(body.id, *map(float, hip + turn @ (body.pos - hip)))
    rot = turn @ body.rot[:, :3]
    ode.dBodySetRotation(body.id, ode.dMatrix3(*[float(x) for row in rot for x in (*row, 0.0)]))
    read = ode.dJointGetUniversalAngle2 if hinge == "splay" else ode.dJointGetUniversalAngle1
    t, angle = [], []
    for _ in range(200):
        eng.step()
        t.append(eng.time)
        angle.append(read(eng._hips[0]))
    angle = np.array(angle)
    assert 0.04 < np.abs(angle).max() < 0.06  # the hinge turned, and the other did not take it
    rod, pad = leg_inertials(robot)
    inertia = rod.diag_inertia[0] + rod.mass_kg * rod.along_m**2 + pad.diag_inertia[0] + pad.mass_kg * pad.along_m**2
    expected = 2 * math.pi / math.sqrt(robot.hip_stiffness_nm_per_rad / inertia)
    assert _zero_crossing_period(np.array(t), angle) == pytest.approx(expected, rel=0.02)


def test_pinned_pad_swings_as_the_pendulum():
    """A rigid robot (legs welded), pinned at one pad's centre in mid-air and tilted 0.05 rad out
    of its hanging rest along a normal mode, swings with the period of the linearised pendulum
    about that point (a rigid body on a ball joint: K v = w^2 I_pivot v) to within 2 %."""
    robot = RobotParams(rigid_legs=True)
    leg = leg_geometry(robot)[0]
    pad_body = leg.hip + leg.axis * robot.gear.leg_length_m  # pad centre, base frame
    com = np.array(robot.com_m)
    m = robot.total_mass_kg
    r = com - pad_body  # pivot to CoM, base frame
    d = np.linalg.norm(r)
    # Hang: turn the robot so that the CoM lies straight below the pivot.
    down = np.array([0.0, 0.0, -1.0])
    u = r / d
    hang = _rot(np.cross(u, down), math.acos(float(u @ down)))
    i_pivot = hang @ (np.diag(robot.total_inertia) + m * (d * d * np.eye(3) - np.outer(r, r))) @ hang.T
    stiffness = m * GRAVITY * d * np.diag([1.0, 1.0, 0.0])
    w2, modes = np.linalg.eig(np.linalg.solve(i_pivot, stiffness))
    k = int(np.argmax(w2.real))
    mode = modes[:, k].real / np.linalg.norm(modes[:, k].real)
    expected = 2 * math.pi / math.sqrt(w2[k].real)
    rot = _rot(mode, 0.05) @ hang
    pivot = np.array([0.0, 0.0, 1.0])
    origin = pivot - rot @ pad_body
    sim = LandingSim(robot=robot, engine="ode")
    eng = sim.engine
    eng.reset(m, robot.total_inertia[1], np.array([*origin, *_quat(rot)]), np.zeros(3), np.zeros(4))
    eng.set_motor_command(np.zeros(4), np.full(4, 0.15))
    eng.pin(0)
    horizontal = np.cross([0.0, 0.0, 1.0], mode)  # the CoM swings along this
    t, x, drift = [], [], 0.0
    for _ in range(int(2.5 * expected / eng.dt)):
        eng.step()
        base_rot = eng.rotation()
        c = eng.qpos[0:3] + base_rot @ com
        p = eng.qpos[0:3] + base_rot @ pad_body
        drift = max(drift, float(np.linalg.norm(p - pivot)))
        t.append(eng.time)
        x.append(float((c - p) @ horizontal))
    # The pad stays at its pin. Not exactly: the authors' 50 solver iterations leave the chain of
    # joints (the pin and the four welds) about 0.5 mm of give, and the period 1.6 % long; with
    # 500 iterations it is 0.03 mm and 0.06 %.
    assert drift < 1e-3
    assert _zero_crossing_period(np.array(t), np.array(x)) == pytest.approx(expected, rel=0.02)


def test_body_pressed_into_the_ceiling_neither_sinks_nor_rebounds():
    """A level robot rising at 0.4 m/s into the ceiling with all four rotors at full thrust (a net
    0.2 N up): the body box's top never goes past the ceiling by more than the surface layer (0)
    plus 0.5 mm, keeps touching once it touched, and never moves down faster than 1 mm/s
    (restitution 0, no separating velocity from the correction)."""
    robot = RobotParams()
    sim = LandingSim(robot=robot, engine="ode")
    eng, h = sim.engine, sim.world.ceiling_height_m
    top = robot.body_box_z_m + robot.body_box_half_m[2]  # above the base origin, level
    full = np.full(4, sim.motor_params.max_thrust_n)
    eng.reset(
        sim.nominal_mass_kg,
        sim.nominal_iyy,
        np.array([0.0, 0.0, h - top - 0.004, 1.0, 0.0, 0.0, 0.0]),
        np.array([0.0, 0.0, 0.4]),
        full,
    )
    eng.set_motor_command(full, np.full(4, sim.motor_params.tau_rise_s))
    assert full.sum() > sim.nominal_mass_kg * GRAVITY + 0.15
    sink, touched, gaps, vz_after = [], False, [], []
    for _ in range(300):
        n = eng.step()
        z_top = eng.qpos[2] + top
        sink.append(z_top - h)
        touched = touched or eng.touch[0] > 0
        if touched:
            gaps.append(h - z_top)
            vz_after.append(eng.qvel[2])
    assert touched and len(gaps) > 250
    assert max(sink) <= ode_engine.SURFACE_LAYER_M + 5e-4
    assert max(gaps) < 1e-4  # stays on the ceiling: no bounce
    assert min(vz_after) > -1e-3
    assert n > 0  # still in contact at the end


def test_a_pad_pins_on_its_first_contact():
    """Scripted landings in ODE: each pad is pinned at the step of its first touch (its attach
    time is that step's start), every pad that touched is pinned, and a pinned pad stays within
    0.5 mm of where it was pinned."""
    sim = LandingSim(engine="ode")
    eng = sim.engine
    step, first_touch, anchor, drift = eng.step, {}, {}, [0.0]

    def recording_step() -> int:
        t0 = eng.time
        n = step()
        for i in range(4):
            if eng.touch[2 + i] > 0 and i not in first_touch:
                first_touch[i] = t0
            if i in anchor:
                body = eng._leg_bodies[i]
                drift[0] = max(
                    drift[0], float(np.linalg.norm(body.pos + body.rot[:, :3] @ eng._pad_offset - anchor[i]))
                )
        return n

    pin = eng.pin

    def recording_pin(i: int) -> None:
        pin(i)
        body = eng._leg_bodies[i]
        anchor[i] = body.pos + body.rot[:, :3] @ eng._pad_offset

    eng.step, eng.pin = recording_step, recording_pin
    pinned = 0
    for v, phi in ((2.5, 60.0), (3.0, 45.0), (2.0, 80.0)):
        first_touch.clear()
        anchor.clear()
        out = fly_scripted(sim, v, phi, tau_trigger_s=0.22, my_nmm=7.8, seed=0)
        assert out.pads_attached == len(first_touch)
        for i, t in first_touch.items():
            assert out.pad_attach_times_s[i] == pytest.approx(t, abs=1e-9)
        pinned += out.pads_attached
    assert pinned >= 6
    assert drift[0] < 5e-4


def test_a_sweep_runs_on_ode_through_the_usual_path():
    """sweep() and landing_rates() with engine="ode" in env_kwargs, in worker processes: the
    engine is recorded in the env's options, the trials are seeded as in MuJoCo's sweeps (the
    same masses), and none diverges."""
    from invland_lib.eval.sweep import landing_rates, sweep
    from invland_lib.learn.policies import ScriptedPolicy

    policy = ScriptedPolicy(tau_trigger_s=0.22, my_nmm=7.8)
    kwargs = dict(v_values=[2.0, 3.0], phi_values=[60.0], trials=2, progress=False, preset="authors_gazebo")
    trials = sweep(policy, workers=2, env_kwargs={"engine": "ode"}, **kwargs)
    mujoco = sweep(policy, workers=1, **kwargs)
    rates = landing_rates(trials)
    assert rates["n"].tolist() == [2, 2] and rates["n_diverged"].tolist() == [0, 0]
    assert trials["total_mass_kg"].tolist() == mujoco["total_mass_kg"].tolist()
    assert InvertedLandingEnv(engine="ode").options_record()["engine"] == "ode"


def test_absurd_springs_diverge_in_ode_too():
    """ODE has no warning; its state goes non-finite (or huge), and the run ends as diverged."""
    out = fly_scripted(LandingSim(robot=RobotParams(hip_stiffness_nm_per_rad=1e9), engine="ode"), 2.5, 60.0, seed=0)
    assert out.end_reason == "diverged" and not out.four_leg and out.t_end_s < 0.1


def test_ode_runs_are_reproducible_and_independent_of_stretches():
    """Seeded ODE landings (domain randomization on): the same run twice in one simulator, in a
    fresh one, and with the full checks after every step (max_chunk_steps=1) give the same
    outcome record, bit for bit (ODE's row-reordering generator is seeded at every reset)."""
    from invland_lib.sim.params import Randomization

    def sim(**kw) -> LandingSim:
        return LandingSim(randomization=Randomization(enabled=True), engine="ode", **kw)

    a, b, one_step = sim(), sim(), sim(max_chunk_steps=1)
    for v, phi, seed in ((2.5, 60.0, 3), (1.8, 75.0, 4)):
        first = fly_scripted(a, v, phi, 0.22, 7.8, seed=seed).as_dict()
        fly_scripted(a, 3.0, 45.0, 0.22, 7.8, seed=9)  # something else in between
        assert fly_scripted(a, v, phi, 0.22, 7.8, seed=seed).as_dict() == first
        assert fly_scripted(b, v, phi, 0.22, 7.8, seed=seed).as_dict() == first
        assert fly_scripted(one_step, v, phi, 0.22, 7.8, seed=seed).as_dict() == first


def test_two_ode_simulators_in_one_process_do_not_share_a_generator():
    """ODE's row-reordering generator is global; each engine keeps its own seed, so a landing
    stepped in alternation with another simulator's gives the record it gives alone."""
    alone = fly_scripted(LandingSim(engine="ode"), 3.0, 60.0, 0.22, 7.8, seed=0).as_dict()
    a, b = LandingSim(engine="ode"), LandingSim(engine="ode")
    a.launch(3.0, 60.0, seed=0)
    b.launch(2.0, 40.0, seed=1)
    while not (a.done and b.done):
        for sim in (a, b):
            if not sim.done:
                if not sim.triggered and sim.true_tau_s <= 0.22 + 1e-4:
                    sim.flip(7.8)
                sim.advance(sim.world.steps_per_decision)
    assert a.outcome.as_dict() == alone


def test_pad_ball_joints_the_authors_layout():
    """With pad_ball_joints the pads are bodies on ball joints and the sticky pad is a fixed joint
    to the ceiling (the authors' layout): five scripted landings end in the same classes as with
    the pads on the legs, and a pinned pad stays within 2 mm of where it was pinned (measured:
    0.9 mm; a 0.16 g pad jointed to a 1520 kg ceiling is a hard case for 50 solver iterations)."""
    conditions = ((2.5, 60.0), (3.0, 45.0), (2.0, 80.0), (1.8, 75.0), (3.2, 35.0))
    plain = LandingSim(engine="ode")
    balls = LandingSim(robot=RobotParams(pad_ball_joints=True), engine="ode")
    eng = balls.engine
    pin, anchors, drift = eng.pin, {}, [0.0]

    def recording_pin(i: int) -> None:
        pin(i)
        anchors[i] = eng._pad_bodies[i].pos.copy()

    step = eng.step

    def recording_step() -> int:
        n = step()
        for i, a in anchors.items():
            drift[0] = max(drift[0], float(np.linalg.norm(eng._pad_bodies[i].pos - a)))
        return n

    eng.pin, eng.step = recording_pin, recording_step
    for v, phi in conditions:
        anchors.clear()
        a = fly_scripted(plain, v, phi, 0.22, 7.8, seed=0)
        b = fly_scripted(balls, v, phi, 0.22, 7.8, seed=0)
        assert (b.pads_attached, b.body_contact, b.end_reason) == (a.pads_attached, a.body_contact, a.end_reason)
        assert len(eng._pad_bodies) == 4 and len(anchors) == b.pads_attached
    assert 0.0 < drift[0] < 2e-3
