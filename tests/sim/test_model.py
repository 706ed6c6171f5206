"""The model's mass properties, gear presets, motors and bad parameters, pinned with numbers."""

import mujoco
import numpy as np
import pytest

from invland_lib.sim.model import (
    build_model,
    gear_mass_properties,
    leg_geometry,
    nominal_totals,
    set_base_inertial,
    total_mass_properties,
)
from invland_lib.sim.motors import Mixer
from invland_lib.sim.params import GEAR_PRESETS, GRAVITY, MotorParams, RobotParams, gear_preset


def test_nl_totals_match_spec_within_1_percent():
    model = build_model()
    mass, com, inertia = total_mass_properties(model, mujoco.MjData(model))
    assert mass == pytest.approx(0.0381, rel=0.01)
    assert np.diag(inertia) == pytest.approx([27.93e-6, 30.46e-6, 47.12e-6], rel=0.01)
    # In fact they are exact, about a CoM at the body origin, with no products of inertia.
    assert mass == pytest.approx(0.0381, rel=1e-9)
    assert np.diag(inertia) == pytest.approx([27.93e-6, 30.46e-6, 47.12e-6], rel=1e-6)
    assert np.abs(inertia - np.diag(np.diag(inertia))).max() < 1e-12
    assert com == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)  # the base is placed at z = 1 m


def test_legs_and_pads_carry_the_spec_masses():
    gear = gear_mass_properties(RobotParams())
    assert gear.gear_mass_kg == pytest.approx(4 * (0.74e-3 + 0.159e-3))
    model = build_model()
    assert model.body("leg_fl").mass[0] == pytest.approx(0.74e-3)
    assert model.body("pad_fl").mass[0] == pytest.approx(0.159e-3)
    assert model.body("base").mass[0] == pytest.approx(0.0381 - 3.596e-3)


def test_pads_end_where_spec_says():
    """NL pads near (+-43.5, +-43.5, -69.9) mm."""
    robot = RobotParams()
    pads = [leg.hip + leg.axis * robot.gear.leg_length_m for leg in leg_geometry(robot)]
    for pad in pads:
        assert np.abs(pad[:2]) * 1e3 == pytest.approx([43.5, 43.5], abs=0.1)
        assert pad[2] * 1e3 == pytest.approx(-69.9, abs=0.1)
    # Extra-Narrow legs hang straight down from the hips.
    xnl = RobotParams(gear=gear_preset("XNL"))
    pad = leg_geometry(xnl)[0].hip + leg_geometry(xnl)[0].axis * 0.075
    assert pad * 1e3 == pytest.approx([17.0, 17.0, -80.0], abs=1e-6)


def test_gear_presets_keep_the_nl_base():
    assert set(GEAR_PRESETS) == {"NL", "NS", "WL", "WS", "XNL", "XNS"}
    assert RobotParams().gear.name == "NL"
    short = RobotParams().with_gear("NS")
    mass, inertia = nominal_totals(short)
    # Short legs weigh half as much: the total drops by 4 * 0.37 g.
    assert mass == pytest.approx(0.0381 - 4 * 0.37e-3, rel=1e-9)
    assert inertia[1] < 30.46e-6
    model = build_model(short)
    got_mass, _, got_inertia = total_mass_properties(model, mujoco.MjData(model))
    assert got_mass == pytest.approx(mass)
    assert np.diag(got_inertia) == pytest.approx(inertia, rel=1e-6)
    with pytest.raises(ValueError, match="unknown gear preset 'XL'"):
        gear_preset("XL")


def test_randomized_totals_are_absorbed_by_the_base():
    robot = RobotParams()
    model = build_model(robot)
    data = mujoco.MjData(model)
    leg_mass = model.body("leg_rr").mass[0]
    set_base_inertial(model, robot, total_mass_kg=0.0390, total_iyy=32.0e-6)
    mass, com, inertia = total_mass_properties(model, data)
    assert mass == pytest.approx(0.0390)
    assert inertia[1, 1] == pytest.approx(32.0e-6, rel=1e-6)
    assert inertia[0, 0] == pytest.approx(27.93e-6, rel=1e-6)  # Ixx, Izz stay fixed
    assert inertia[2, 2] == pytest.approx(47.12e-6, rel=1e-6)
    assert com == pytest.approx([0, 0, 1.0], abs=1e-9)
    assert model.body("leg_rr").mass[0] == leg_mass


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(total_mass_kg=-0.01), "total_mass_kg"),
        (dict(total_mass_kg=float("nan")), "total_mass_kg"),
        (dict(total_inertia=(27.93e-6, -1.0, 47.12e-6)), "Iyy"),
        (dict(pad_mass_kg=0.0), "pad_mass_kg"),
        (dict(hip_stiffness_nm_per_rad=float("inf")), "hip_stiffness_nm_per_rad"),
    ],
)
def test_bad_robot_parameters_name_themselves(kwargs, name):
    with pytest.raises(ValueError, match=name):
        RobotParams(**kwargs)


def test_mass_below_the_legs_is_refused():
    with pytest.raises(ValueError, match="total_mass_kg"):
        set_base_inertial(build_model(), RobotParams(), total_mass_kg=0.003, total_iyy=30e-6)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(tau_rise_s=0.0), "tau_rise_s"),
        (dict(max_thrust_n=-1.0), "max_thrust_n"),
        (dict(collective_limit_frac=1.5), "collective_limit_frac"),
    ],
)
def test_bad_motor_parameters_name_themselves(kwargs, name):
    with pytest.raises(ValueError, match=name):
        MotorParams(**kwargs)


# ----------------------------------------------------------------------------------- mixer
def test_mixer_hover_splits_the_weight_evenly():
    f = Mixer().mix(0.0381 * GRAVITY)
    assert f == pytest.approx(np.full(4, 0.0381 * GRAVITY / 4), rel=1e-9)


def test_flip_uses_the_front_pair_only_and_makes_my():
    mixer = Mixer()
    f = mixer.flip(8.0)
    assert f[[0, 3]] == pytest.approx([8e-3 / 0.0325 / 2] * 2)  # front-left, front-right
    assert f[[1, 2]] == pytest.approx([0.0, 0.0], abs=1e-12)
    collective, tx, ty, tz = mixer.moments(f)
    assert ty == pytest.approx(-8e-3)  # nose-up is a negative moment about +y
    assert tx == pytest.approx(0.0, abs=1e-12) and tz == pytest.approx(0.0, abs=1e-12)
    # One pair at full thrust: about 9.6 N mm (docs/reference.md §2).
    assert mixer.max_flip_moment_nmm() == pytest.approx(2 * 0.015 * GRAVITY * 32.5, rel=1e-9)
    assert mixer.max_flip_moment_nmm() == pytest.approx(9.56, abs=0.01)
    with pytest.raises(ValueError, match="my_nmm"):
        mixer.flip(12.0)


def test_mixer_clips_collective_and_yaw_torque():
    mixer = Mixer()
    f = mixer.mix(10.0)  # far above the 90% collective limit
    assert f.sum() == pytest.approx(0.9 * 4 * 0.015 * GRAVITY)
    f = mixer.mix(0.3, tau_z_nm=1e-4)
    assert mixer.moments(f)[3] == pytest.approx(1e-4)
    assert np.all((f >= 0) & (f <= 0.015 * GRAVITY))
    with pytest.raises(ValueError, match="thrust_n"):
        mixer.mix(float("nan"))


def test_yaw_reaction_torque_in_the_model():
    model = build_model()
    gear = model.actuator_gear
    assert np.abs(gear[:, 5]) == pytest.approx(np.full(4, 0.00618))
    assert gear[:, 5].sum() == pytest.approx(0.0)  # spins alternate
