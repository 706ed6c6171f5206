"""The authors' approach controller (invland_lib/sim/controller.py, docs/reference.md §10.5)."""

from __future__ import annotations

import math

import pytest

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.envs.presets import preset_kwargs
from invland_lib.sim.controller import ApproachController
from invland_lib.sim.params import GRAVITY, MASS_PROPERTIES, GtcGains, RobotParams, WorldParams
from invland_lib.sim.simulator import LandingSim

GAINS = GtcGains()
M_CTRL = 0.0343


def test_on_the_commanded_velocity_at_the_origin_it_asks_for_its_own_weight():
    c = ApproachController(GAINS, M_CTRL)
    c.reset(2.0, 1.0)
    out = c.update(0.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.01)
    assert out.thrust_n == pytest.approx(M_CTRL * GRAVITY, rel=1e-12)
    assert out.theta_d_rad == 0.0 and out.tau_y_nm == 0.0


def test_the_integral_acts_in_velocity_mode_and_saturates_at_its_clamp():
    """Fz = m g - Ki_z clamp once the height has been integrated long enough: 0.025 N below m g."""
    c = ApproachController(GAINS, M_CTRL)
    c.reset(0.0, 0.0)
    for _ in range(100):  # 1 s at a height of 1 m: 1 m s, past the 0.25 clamp
        out = c.update(0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.01)
    assert c.e_int == [0.0, GAINS.i_limit_z]
    assert out.thrust_n == pytest.approx(M_CTRL * GRAVITY - 0.1 * 0.25, rel=1e-12)


def test_a_velocity_error_tilts_the_thrust_toward_it_and_the_attitude_law_turns_the_body():
    c = ApproachController(GAINS, M_CTRL)
    c.reset(1.0, 0.0)
    out = c.update(0.0, 0.0, 0.9, 0.0, 0.0, 0.0, 0.0)  # 0.1 m/s slow in x: F_x = +0.035 N
    assert out.theta_d_rad == pytest.approx(math.atan2(0.035, M_CTRL * GRAVITY), rel=1e-12)
    # nose-down wanted (theta_d > 0): a positive moment about +y, k_R sin(theta_d)
    assert out.tau_y_nm == pytest.approx(0.004 * math.sin(out.theta_d_rad), rel=1e-12)
    # a pitch rate alone is damped by k_Omega
    c.reset(0.0, 0.0)
    assert c.update(0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0).tau_y_nm == pytest.approx(-0.0017 * 2.0, rel=1e-12)


def test_in_the_simulator_the_sag_settles_at_the_deficit_plus_the_saturated_integral_over_the_gain():
    """A long vertical approach under the authors' robot: vz settles at
    ((m - m_ctrl) g + Ki_z * 0.25) / Kd_z below the command, 0.281 m/s (§10.5)."""
    robot = RobotParams(**MASS_PROPERTIES["authors_gazebo"])
    world = WorldParams(approach="gtc", max_time_before_trigger_s=2.0)
    sim = LandingSim(robot=robot, world=world)
    sim.launch(0.3, 90.0, d_ceil_m=1.0)  # about 1 m up: the z integral saturates within 0.25 s
    for _ in range(150):
        sim.step_decision()
    predicted = ((robot.total_mass_kg - M_CTRL) * GRAVITY + 0.1 * 0.25) / 0.35
    assert predicted == pytest.approx(0.2815, abs=5e-4)
    assert 0.3 - sim.velocity_mps[2] == pytest.approx(predicted, rel=0.01)
    assert abs(sim.velocity_mps[0]) < 1e-9 and abs(sim.pitch_deg) < 1e-9  # nothing in x at phi = 90


def test_authors_preset_approach_at_a_shallow_angle_sags_more_and_pulls_vx_back():
    """Under authors_gazebo (approach "gtc"), at the flip of a sweep launch (tau_0 = 0.5 s): the
    sag is larger at phi = 30 than at 90 (the authors' data: 0.24 and 0.14 m/s, §10.1), and the x
    integral pulls vx below V cos(phi) with the nose a fraction of a degree up."""
    offsets = {}
    for phi in (30.0, 90.0):
        env = InvertedLandingEnv(preset="authors_gazebo", tau0_s=0.5, domain_randomization=False, condition=(2.0, phi))
        env.reset(seed=0)
        sim = env.sim
        while not sim.done and sim.true_tau_s > 0.236:
            sim.step_decision()
        v = sim.velocity_mps
        offsets[phi] = (
            v[0] - 2.0 * math.cos(math.radians(phi)),
            v[2] - 2.0 * math.sin(math.radians(phi)),
            sim.pitch_deg,
        )
    assert preset_kwargs("authors_gazebo")["approach"] == "gtc"
    dvx30, dvz30, pitch30 = offsets[30.0]
    assert -0.30 < dvz30 < offsets[90.0][1] < -0.20
    assert -0.02 < dvx30 < 0.0 and 0.0 < pitch30 < 1.0
