"""A landing surface at any inclination (docs/reference.md §3.1, issue 26 items 1-2): the frame, the
cues along the normal, the approach's arrival time, the velocity hold and the Velcro on a tilted plane.

The paper's ceiling (180 deg) staying bit-identical is tests/sim/test_engine_parity.py's record."""

import math

import mujoco
import numpy as np
import pytest

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.sim.model import build_mjcf, leg_geometry, leg_rod_length_m
from invland_lib.sim.params import GRAVITY, LEG_NAMES, RobotParams, WorldParams
from invland_lib.sim.sensing import TAU_DENOM_EPS, sensed_cues
from invland_lib.sim.simulator import LandingSim, fly_scripted
from invland_lib.sim.surface import SurfaceFrame

try:  # the ODE engine needs the system library libode (scripts/system-deps.sh)
    from invland_lib.sim.engines import ode_engine as _ode_engine  # noqa: F401

    ENGINES = ("mujoco", "ode")
except ImportError:
    ENGINES = ("mujoco",)

ANGLES = (0.0, 90.0, 135.0, 180.0)


def _sim(angle: float, engine: str = "mujoco", **world) -> LandingSim:
    return LandingSim(world=WorldParams(surface_angle_deg=angle, **world), engine=engine)


# ------------------------------------------------------------------------------------- the frame
def test_surface_frame_directions_and_round_trip():
    """Into the surface is up on the ceiling, +x at the wall, down on the floor, (1, 0, 1)/sqrt 2 at
    135 deg; S -> world -> S returns the pose to 1e-15."""
    expect = {180.0: (0, 0, 1), 90.0: (1, 0, 0), 0.0: (0, 0, -1), 135.0: (2**-0.5, 0, 2**-0.5)}
    for angle, n in expect.items():
        assert np.allclose(SurfaceFrame(angle).normal_world, n, atol=1e-15)
    assert SurfaceFrame(90.0).normal_world.tolist() == [1.0, 0.0, 0.0]  # exact at multiples of 90
    rng = np.random.default_rng(3)
    for angle in (0.0, 37.0, 90.0, 135.0):
        frame = SurfaceFrame(angle)
        q = rng.standard_normal(4)
        qpos = np.concatenate([rng.standard_normal(3), q / np.linalg.norm(q)])
        vel = rng.standard_normal(6)  # linear (turned) and body-axes angular (kept)
        qw, vw = frame.to_world(qpos, vel[0:3])
        back_q, back_v = np.zeros(7), np.zeros(6)
        frame.from_world(qw, np.concatenate([vw, vel[3:6]]), back_q, back_v)
        assert np.allclose(back_q, qpos, atol=1e-14) and np.allclose(back_v, vel, atol=1e-14)


def test_bad_surface_angles_are_refused():
    for bad in (-1.0, 180.5, math.nan, "90", True):
        with pytest.raises(ValueError, match="surface_angle_deg"):
            WorldParams(surface_angle_deg=bad)
    with pytest.raises(ValueError, match="surface_angle_deg"):
        InvertedLandingEnv(surface_angle_deg=200.0)
    # body-frame cues are the authors' ceiling sensor: refused on any other surface, by name
    with pytest.raises(ValueError, match="sensing_frame='body'"):
        InvertedLandingEnv(surface_angle_deg=135.0, sensing_frame="body")
    InvertedLandingEnv(preset="authors_gazebo")  # the ceiling: fine


def test_the_default_is_the_papers_ceiling():
    assert WorldParams().surface_angle_deg == 180.0
    assert InvertedLandingEnv().options_record()["surface_angle_deg"] == 180.0
    assert InvertedLandingEnv(surface_angle_deg=90).options_record()["surface_angle_deg"] == 90.0
    plane = next(line for line in build_mjcf().splitlines() if 'name="ceiling" type="plane"' in line)
    assert 'pos="0 0 2.1" quat="0 1 0 0"' in plane


# ---------------------------------------------------------------------------------------- the cues
def _world_truth(sim: LandingSim) -> tuple[float, float, float]:
    """(distance along the normal, normal speed, along-plane speed) of the sensor, from the engine's
    own world state and plane, not from the surface frame's bookkeeping."""
    if sim.engine_name == "mujoco":
        d, m = sim.data, sim.model
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, d.qpos[3:7])  # site_xpos is the step's start: read the state itself
        sensor = d.qpos[0:3] + rot.reshape(3, 3) @ np.array([0.0, 0.0, sim.robot.sensor_height_m])
        g = m.geom("ceiling").id
        plane_point, into = d.geom_xpos[g], -d.geom_xmat[g].reshape(3, 3)[:, 2]  # the plane faces along its +z
        along = d.geom_xmat[g].reshape(3, 3)[:, 0]  # the ceiling's x, turned with it
        v = d.qvel[0:3]
    else:
        eng = sim.engine
        b = eng._base
        rot = b.rot[:, :3]
        origin = b.pos - rot @ eng._com
        sensor = origin + rot @ np.array([0.0, 0.0, sim.robot.sensor_height_m])
        box = eng._ceiling  # the ceiling's body, its box's centre and axes
        plane_rot = box.rot[:, :3]
        into, along = plane_rot[:, 2], plane_rot[:, 0]
        plane_point = box.pos - into * 0.005  # the box's underside is the plane
        v = b.lvel - np.cross(b.avel, rot @ eng._com)  # the base origin's velocity (ODE's is the CoM's)
    return float((plane_point - sensor) @ into), float(v @ into), float(v @ along)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("angle", (135.0, 90.0, 45.0))
def test_tau_is_distance_over_normal_speed_on_a_tilted_plane(angle, engine):
    """tau = D / V_n, D and V_n read off the engine's world state and its turned plane (to 1e-9
    relative); the sensed cue is D / (V_n + 1e-3), theta_x = V_along / D. The velocity hold makes the
    speed change as the robot flies, and the launch sits at tau0 = 0.4 s."""
    sim = _sim(angle, engine, approach="velocity_hold")
    sim.launch(2.5, 55.0, seed=0)
    assert sim.true_tau_s == pytest.approx(0.4, rel=1e-9)
    checked = 0
    while not sim.done and sim.ceiling_distance_m > 0.1:
        d, vn, va = _world_truth(sim)
        assert sim.ceiling_distance_m == pytest.approx(d, rel=1e-9)
        assert sim.true_tau_s == pytest.approx(d / vn, rel=1e-9)
        tau, theta_x, d_cue = sensed_cues(sim)
        assert tau == pytest.approx(d / (vn + TAU_DENOM_EPS), rel=1e-9)
        assert theta_x == pytest.approx(va / d, rel=1e-9)
        assert d_cue == pytest.approx(d, rel=1e-9)
        checked += 1
        sim.step_decision()
    assert checked >= 25


# ---------------------------------------------------------------------------------- the approach
def _top_of_robot_m(robot: RobotParams, pitch_rad: float) -> float:
    """How far the robot's collision shapes reach toward the surface (S +z) from the CoM, with the
    body at ``pitch_rad`` nose-up against the surface and the legs at rest."""
    c, s = math.cos(pitch_rad), math.sin(pitch_rad)

    def up(p):  # S z of a body-frame point: a nose-up pitch raises body x and turns body z toward -x
        return s * p[0] + c * p[2]

    tops = []
    for half, z in ((robot.body_box_half_m, robot.body_box_z_m), (robot.base_box_half_m, robot.base_box_z_m)):
        corners = [(sx * half[0], 0.0, z + sz * half[2]) for sx in (-1, 1) for sz in (-1, 1)]
        tops.append(max(up(p) for p in corners))
    for name, leg in zip(LEG_NAMES, leg_geometry(robot)):
        pad = leg.hip + leg.axis * robot.gear.leg_length_m
        tops.append(up(pad) + robot.pad_collision_radius_m(name))
        tip = leg.hip + leg.axis * leg_rod_length_m(robot)
        tops.append(max(up(leg.hip), up(tip)) + robot.leg_radius_m)
    return max(tops)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("angle", ANGLES)
def test_a_scripted_approach_reaches_the_surface_at_the_predicted_time(angle, engine):
    """Level in the world, thrust equal to the weight: the robot flies straight at the launch
    velocity and first touches when its nearest part has covered its gap along the normal, at
    (D0 + z_sensor cos(alpha) - top) / V_n (within 1.5 ms, the 1 ms step plus the legs' sag).
    The part is the body box on the ceiling and the wall, a pad on the floor."""
    sim = _sim(angle, engine)
    v, phi = 2.5, 60.0
    sim.launch(v, phi, seed=0)
    v0 = sim.velocity_mps
    alpha = math.radians(180.0 - angle)
    vn = v * math.sin(math.radians(phi))
    gap = sim.ceiling_distance_m + sim.robot.sensor_height_m * math.cos(alpha) - _top_of_robot_m(sim.robot, alpha)
    predicted = gap / vn
    while not sim.done:
        before = sim.velocity_mps
        sim.step_decision()
    o = sim.outcome
    assert o.end_reason == "contact_before_trigger"
    assert o.t_first_impact_s == pytest.approx(predicted, abs=1.5e-3), (o.t_first_impact_s, predicted)
    assert o.first_impact_part == ("body" if angle >= 90 else "pad_fl")
    assert np.abs(before - v0).max() < 2e-3  # straight at the launch velocity up to the last decision


def test_the_velocity_hold_holds_world_vz_on_a_wall():
    """The approach controller holds the world Vz against gravity on any surface: launched
    horizontally at a wall (phi = 90), the normal speed stays at V and world Vz sags exactly as the
    vertical climb to the ceiling sags below its launch Vz ((m - m_ctrl) g / gain at steady state,
    docs/reference.md §10.1): the same deviation, decision by decision, to 1e-9 m/s."""
    wall, ceiling = _sim(90.0, approach="velocity_hold"), _sim(180.0, approach="velocity_hold")
    wall.launch(2.0, 90.0, seed=0)
    ceiling.launch(2.0, 90.0, seed=0)
    sags = []
    for _ in range(30):
        wall.step_decision()
        ceiling.step_decision()
        world_vz_wall = -wall.velocity_mps[0]  # S x runs down the wall
        sag_ceiling = ceiling.velocity_mps[2] - 2.0
        assert world_vz_wall == pytest.approx(sag_ceiling, abs=1e-9)
        assert wall.velocity_mps[2] == pytest.approx(2.0, abs=1e-6)  # nothing pushes along the normal
        sags.append(world_vz_wall)
    m = wall.mass_kg
    steady = -(m - wall.world.approach_ctrl_mass_kg) * GRAVITY / wall.world.approach_vz_gain_n_per_mps
    assert sags[-1] < 0.5 * steady < 0  # well on its way to the steady sag of -0.107 m/s
    assert steady == pytest.approx(-0.1065, abs=1e-3)


@pytest.mark.parametrize("angle", (180.0, 135.0, 90.0))
def test_the_motor_cut_reads_the_worlds_level(angle):
    """The robot starts level in the world, at a pitch of 180 deg - angle against the surface, and
    its motors are cut once it has turned 90 deg from the world's level (the body z axis below the
    horizon), whatever the surface: at a surface pitch of 270 - angle, within the 1 ms step's turn.
    The flip is triggered at the launch, 0.4 s out, so that nothing touches first."""
    sim = _sim(angle)
    sim.launch(2.0, 80.0, seed=0)
    assert sim.pitch_deg == pytest.approx(180.0 - angle, abs=1e-9)
    sim.flip(8.0)
    while math.isnan(sim.outcome.t_motor_cut_s) and not sim.done:
        sim.advance(1)
    assert math.isnan(sim.outcome.t_first_impact_s)
    step_turn_deg = math.degrees(abs(sim.engine.qvel[4]) * sim.world.timestep_s)
    assert 0.0 <= sim.pitch_deg - (270.0 - angle) <= step_turn_deg + 1e-9


# ------------------------------------------------------------------------------------- the Velcro
def _pad_centres_world(sim: LandingSim) -> np.ndarray:
    if sim.engine_name == "mujoco":
        return np.array([sim.data.xpos[sim.model.body(f"pad_{n}").id] for n in LEG_NAMES])
    eng = sim.engine
    return np.array([b.pos + b.rot[:, :3] @ eng._pad_offset for b in eng._leg_bodies])


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("angle", (135.0, 90.0))
def test_the_velcro_pins_on_contact_with_a_tilted_plane(angle, engine):
    """A scripted flip onto a tilted plane: each pad is pinned at its first touch and holds where it
    was pinned as it does on the ceiling while the robot swings onto the others and comes to rest
    hanging: MuJoCo's soft connect gives up to 5 mm under the impact (2.7-3.0 mm on the ceiling)
    and 1.5 mm at rest, ODE's joint 0.5 mm and 0.1 mm. Each pad sits on the plane (its centre one
    pad radius from it or pressed in by at most the 1 ms step of its first touch)."""
    peak_m, rest_m = {"mujoco": (5e-3, 1.5e-3), "ode": (0.5e-3, 0.1e-3)}[engine]
    sim = _sim(angle, engine)
    sim.launch(2.5, 70.0, seed=1)
    while sim.true_tau_s > 0.18 + 1e-4:
        sim.step_decision()
    sim.flip(8.0)
    frame = sim.surface
    into, point = frame.normal_world, frame.pivot_m
    pinned_at: dict[int, np.ndarray] = {}
    drift = np.zeros(4)
    while not sim.done:
        sim.advance(1)
        pads = _pad_centres_world(sim)
        for i in range(4):
            if math.isfinite(sim.outcome.pad_attach_times_s[i]) and i not in pinned_at:
                pinned_at[i] = pads[i].copy()
            if i in pinned_at:
                drift[i] = max(drift[i], float(np.linalg.norm(pads[i] - pinned_at[i])))
    o = sim.outcome
    assert o.pads_attached == 4 and not o.body_contact and o.end_reason == "settled", o
    assert np.all(np.isfinite(o.pad_attach_times_s))
    assert drift.max() < peak_m, drift
    pads = _pad_centres_world(sim)
    assert max(np.linalg.norm(pads[i] - pinned_at[i]) for i in range(4)) < rest_m
    gaps = (point - pads) @ into
    r = sim.robot.pad_radius_m  # touching, pressed in by at most the step it was pinned in (3 mm)
    assert np.all(gaps < r + 2e-4) and np.all(gaps > r - 3e-3), gaps
    assert sim.ceiling_distance_m > 0.03  # hanging on its legs, the body off the plane


@pytest.mark.parametrize("engine", ENGINES)
def test_a_surface_per_launch_is_the_surface_built_in(engine):
    """``launch(surface_angle_deg=...)`` moves the plane of an existing simulator: the outcome is
    the one of a simulator built for that surface, and back at 180 the ceiling's, bit for bit."""
    built = fly_scripted(_sim(135.0, engine), 2.5, 70.0, 0.18, 8.0, seed=1).as_dict()
    sim = _sim(180.0, engine)
    ceiling = fly_scripted(sim, 2.5, 70.0, 0.18, 8.0, seed=1).as_dict()
    assert fly_scripted(sim, 2.5, 70.0, 0.18, 8.0, seed=1, surface_angle_deg=135.0).as_dict() == built
    assert fly_scripted(sim, 2.5, 70.0, 0.18, 8.0, seed=1, surface_angle_deg=180.0).as_dict() == ceiling
    assert built != ceiling


def test_the_mujoco_plane_is_turned_in_the_world():
    """The compiled plane's normal (its +z faces the free side) is minus the frame's normal."""
    for angle in ANGLES:
        sim = _sim(angle)
        sim.launch(2.0, 60.0, seed=0)
        g = sim.model.geom("ceiling").id
        face = sim.data.geom_xmat[g].reshape(3, 3)[:, 2]
        assert np.allclose(face, -SurfaceFrame(angle).normal_world, atol=1e-12)
        assert mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, "ceiling") == g


# ------------------------------------------------------------------------------- the environment
def test_the_env_draws_a_surface_per_episode_from_a_range():
    """``surface_angle_range_deg`` draws the angle per episode, uniform in the range, seeded; an
    option sets one episode's; the record and ``info`` report them. Without a range the draws
    (V, phi and the clock) are those of the ceiling env, so its episodes are unchanged."""
    env = InvertedLandingEnv(surface_angle_range_deg=(90.0, 180.0))
    angles = []
    for s in range(40):
        env.reset(seed=s)
        angles.append(env.sim.surface_angle_deg)
    assert all(90.0 <= a <= 180.0 for a in angles) and len(set(angles)) == 40
    assert 120.0 < float(np.mean(angles)) < 150.0  # uniform: mean 135, sd of the mean 4.1 deg
    env.reset(seed=7)
    assert env.sim.surface_angle_deg == angles[7]  # seeded
    env.reset(seed=7, options={"surface_angle_deg": 100.0})
    assert env.sim.surface_angle_deg == 100.0
    rec = env.options_record()
    assert rec["surface_angle_range_deg"] == [90.0, 180.0] and rec["surface_angle_deg"] == 180.0
    # a whole episode on the drawn surface: the outcome's info carries it
    env.reset(seed=3)
    done = False
    while not done:
        _, _, done, _, last = env.step(np.array([-1.0, 0.0]))
    assert last["surface_angle_deg"] == angles[3]
    # the ceiling env draws the same V and phi as one given the range
    plain = InvertedLandingEnv()
    assert [plain.reset(seed=s)[1]["v_mps"] for s in range(5)] == [env.reset(seed=s)[1]["v_mps"] for s in range(5)]
    assert InvertedLandingEnv().options_record()["surface_angle_range_deg"] is None


def test_bad_surface_ranges_are_refused():
    for bad in ((100.0, 200.0), (-5.0, 90.0), (150.0, 120.0), "wall"):
        with pytest.raises(ValueError, match="surface_angle_range_deg"):
            InvertedLandingEnv(surface_angle_range_deg=bad)
    with pytest.raises(ValueError, match="sensing_frame='body'"):
        InvertedLandingEnv(preset="authors_gazebo", surface_angle_range_deg=(90.0, 180.0))
    with pytest.raises(ValueError, match="surface_angle_deg"):
        InvertedLandingEnv().reset(seed=0, options={"surface_angle_deg": 181.0})


def test_a_train_config_samples_the_surface_from_a_range():
    """Issue 26 item 3's library support: a train config's ``env.surface_angle_range_deg`` (a YAML
    list) reaches the training env, which then lands on a new surface each episode."""
    from invland_lib.learn.training import ConfigError, TrainConfig, make_env

    env = make_env(TrainConfig(episodes=10, seeds=[0], env={"surface_angle_range_deg": [90, 180]}))
    angles = set()
    for s in range(5):
        env.reset(seed=s)
        angles.add(env.sim.surface_angle_deg)
    assert len(angles) == 5 and all(90.0 <= a <= 180.0 for a in angles)
    assert env.options_record()["surface_angle_range_deg"] == [90.0, 180.0]
    with pytest.raises(ConfigError, match="surface_angle_rnage_deg"):
        TrainConfig(env={"surface_angle_rnage_deg": [90, 180]})  # a misspelt key names itself
