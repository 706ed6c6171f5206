"""The simulator's physics and bookkeeping, pinned with numbers."""

import math

import mujoco
import numpy as np
import pytest

from invland_lib.sim.model import total_mass_properties
from invland_lib.sim.params import GRAVITY, Randomization, RobotParams
from invland_lib.sim.simulator import LandingSim, fly_scripted


@pytest.fixture(scope="module")
def sim():
    return LandingSim()


def test_hover_holds_height():
    sim = LandingSim()
    sim.launch(2.0, 90.0)
    d = sim.data
    d.qvel[:] = 0.0  # hover in place instead of climbing
    z0 = d.qpos[2]
    sim.advance(300)  # before the 0.7 s rule ends the run
    assert not sim.done
    mujoco.mj_step(sim.model, d, 1000)
    assert abs(d.qpos[2] - z0) < 1e-4  # 0.1 mm over 1.3 s
    assert abs(d.qvel[2]) < 1e-4
    assert sim.pitch_deg == pytest.approx(0.0, abs=1e-6)


def test_motor_step_response_reaches_63_percent_at_its_time_constant():
    for rising in (True, False):
        sim = LandingSim()
        sim.launch(2.0, 90.0)
        d = sim.data
        start = 0.02 if rising else 0.14
        target = 0.14 if rising else 0.02
        d.act[:] = start
        sim._command(np.full(4, target))
        tau = 0.05 if rising else 0.15
        mujoco.mj_step(sim.model, d, int(round(tau / 0.001)))
        frac = (d.act[0] - start) / (target - start)
        assert frac == pytest.approx(1 - math.exp(-1), abs=0.005)


def test_initial_pitch_acceleration_is_my_over_iyy():
    """A rigid robot (legs welded) with the flip thrusts applied: alpha = My / Iyy."""
    sim = LandingSim(robot=RobotParams(rigid_legs=True))
    sim.launch(2.0, 90.0)
    d = sim.data
    f = sim.mixer.flip(8.0)
    d.act[:] = f
    d.ctrl[:] = f
    mujoco.mj_forward(sim.model, d)
    assert -d.qacc[4] == pytest.approx(8e-3 / 30.46e-6, rel=0.01)  # 262.6 rad/s^2 nose-up


def test_sprung_legs_change_the_early_response_but_not_the_moment():
    """With free hips the base spins up faster at first, yet d(angular momentum)/dt is My."""
    sim = LandingSim()
    sim.launch(2.0, 90.0)
    d, m = sim.data, sim.model
    f = sim.mixer.flip(8.0)
    d.act[:] = f
    d.ctrl[:] = f
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    assert -d.qacc[4] > 1.2 * 8e-3 / 30.46e-6
    root = m.body("base").id
    mujoco.mj_subtreeVel(m, d)
    l0 = d.subtree_angmom[root][1]
    mujoco.mj_step(m, d, 5)
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    rate = (d.subtree_angmom[root][1] - l0) / 0.005
    assert rate == pytest.approx(-8e-3, rel=0.03)


@pytest.mark.parametrize("v, phi", [(1.5, 90.0), (2.5, 60.0), (3.5, 30.0)])
def test_time_to_reach_the_ceiling_matches_d_over_vz(v, phi):
    sim = LandingSim()
    sim.launch(v, phi)
    vz = v * math.sin(math.radians(phi))
    # The top of the prop box is 15 mm above the CoM, the sensor 12 mm: it is 3 mm closer.
    expected = (0.4 * vz - 0.003) / vz
    out = sim.finish()
    assert out.end_reason == "contact_before_trigger"
    assert out.first_impact_part == "body"
    assert out.t_first_impact_s == pytest.approx(expected, abs=0.001)  # one 1 ms step
    assert out.pads_attached == 0  # a level robot meets the ceiling with its prop box


def test_launch_geometry():
    sim = LandingSim()
    sim.launch(2.5, 60.0)
    assert sim.true_tau_s == pytest.approx(0.4)
    assert sim.ceiling_distance_m == pytest.approx(0.4 * 2.5 * math.sin(math.radians(60)))
    assert sim.velocity_mps == pytest.approx([2.5 * 0.5, 0.0, 2.5 * math.sin(math.radians(60))])
    sim.advance(100)
    assert sim.true_tau_s == pytest.approx(0.3, abs=1e-4)  # constant velocity: tau falls 1 s/s


def test_scripted_flip_at_tau_0_2_lands_on_four_pads_but_grazes_the_props():
    """With the motor lags of docs/reference.md §2 the flip at tau = 0.20 s meets the ceiling at ~104 deg of pitch:
    the fore pads touch first and all four hold, but the prop box's front edge, only ~2 mm below
    the pads at that pitch, touches too. One 100 Hz decision earlier the landing is clean (next)."""
    out = fly_scripted(LandingSim(), 2.5, 60.0, tau_trigger_s=0.20, my_nmm=8.0)
    assert out.t_trigger_s == pytest.approx(0.20, abs=1e-9)
    assert out.pads_attached == 4 and out.body_contact
    assert out.first_impact_part.startswith("pad_f")
    assert out.pitch_first_impact_deg == pytest.approx(104.0, abs=3.0)


def test_scripted_flip_lands_and_stays_attached():
    """Trigger at tau = 0.21 s with My = 8 N mm, at 2.5 m/s and 60 deg."""
    sim = LandingSim()
    out = fly_scripted(sim, 2.5, 60.0, tau_trigger_s=0.21, my_nmm=8.0)
    assert out.triggered and out.t_trigger_s == pytest.approx(0.19, abs=1e-9)
    assert out.pads_attached >= 3
    assert not out.body_contact
    assert out.four_leg
    assert out.t_motor_cut_s > out.t_trigger_s
    assert out.pitch_first_impact_deg > 110.0
    assert out.first_impact_part.startswith("pad_f")  # fore legs first
    assert 0.0 < out.d_min_m < 0.08
    # Hang for 30 s more: no slipping, no creeping.
    m, d = sim.model, sim.data
    pads = [m.body(f"pad_{n}").id for n in ("fl", "rl", "rr", "fr")]
    attached = [i for i in range(4) if not math.isnan(out.pad_attach_times_s[i])]
    mujoco.mj_step(m, d, 2000)
    early_pads = d.xpos[pads].copy()
    early_com = d.qpos[:3].copy()
    mujoco.mj_step(m, d, 30000)
    assert np.abs(d.xpos[pads][attached] - early_pads[attached]).max() < 1e-4
    assert np.abs(d.qpos[:3] - early_com).max() < 1e-4
    assert abs(sim.pitch_deg) > 170.0  # hanging inverted
    assert d.xpos[pads][attached][:, 2] == pytest.approx(2.1 - 0.002, abs=2e-3)


def test_early_flip_hits_the_body_late_flip_misses(sim):
    """The paper's reward shape has a reason: at tau 0.15 s the flip comes too late."""
    late = fly_scripted(sim, 2.5, 60.0, tau_trigger_s=0.15)
    assert late.body_contact and late.pitch_first_impact_deg < 60
    none = fly_scripted(sim, 1.5, 60.0, tau_trigger_s=0.35)
    assert math.isnan(none.t_first_impact_s) and none.pads_attached == 0
    assert none.end_reason == "fell"


def test_a_pad_that_never_touched_never_holds(sim):
    out = fly_scripted(sim, 2.5, 60.0, tau_trigger_s=0.22)  # a two-leg landing
    assert out.pads_attached == 2 and not out.body_contact
    touched = [not math.isnan(t) for t in out.pad_attach_times_s]
    assert list(sim.data.eq_active) == [int(t) for t in touched]
    m, d = sim.model, sim.data
    for i, name in enumerate(("fl", "rl", "rr", "fr")):
        z = d.xpos[m.body(f"pad_{name}").id][2]
        if touched[i]:
            assert z == pytest.approx(2.098, abs=3e-3)
        else:
            assert z < 2.09
    # A fresh launch clears every pin.
    sim.launch(2.0, 60.0)
    assert not sim.data.eq_active.any()


def test_bookkeeping_is_read_from_the_simulation(sim):
    out = fly_scripted(sim, 3.0, 45.0, tau_trigger_s=0.24)
    times = [t for t in out.pad_attach_times_s if not math.isnan(t)]
    assert min(times) == pytest.approx(out.t_first_impact_s)
    assert out.t_end_s <= out.t_first_impact_s + 0.5 + 1e-9
    assert out.t_end_s <= 1.0 + 1e-9
    record = out.as_dict()
    for key in (
        "pads_attached",
        "body_contact",
        "t_first_impact_s",
        "pitch_first_impact_deg",
        "d_min_m",
        "pad_attach_times_s",
        "end_reason",
        "my_nmm",
        "t_trigger_s",
    ):
        assert key in record


def test_runs_are_deterministic(sim):
    a = fly_scripted(sim, 2.2, 50.0, tau_trigger_s=0.23).as_dict()
    b = fly_scripted(sim, 2.2, 50.0, tau_trigger_s=0.23).as_dict()
    assert a == b


def test_domain_randomization_draws_match_spec():
    sim = LandingSim(randomization=Randomization(enabled=True))
    rng = np.random.default_rng(1)
    draws = np.array([sim.draw_inertia(rng) for _ in range(4000)])
    assert draws[:, 0].mean() == pytest.approx(0.0381, abs=3e-5)
    assert draws[:, 0].std() == pytest.approx(0.0005, rel=0.05)
    assert draws[:, 1].mean() == pytest.approx(30.46e-6, abs=1e-7)
    assert draws[:, 1].std() == pytest.approx(1.5e-6, rel=0.05)
    sim.launch(2.0, 60.0, seed=5)
    mass, _, inertia = total_mass_properties(sim.model, sim.data)
    assert mass == pytest.approx(sim.outcome.total_mass_kg)
    assert inertia[1, 1] == pytest.approx(sim.outcome.total_iyy, rel=1e-6)
    assert mass != pytest.approx(0.0381, abs=1e-7)
    # Hover thrust follows the drawn mass: still a constant-velocity approach.
    assert sim.data.act.sum() == pytest.approx(mass * GRAVITY)


@pytest.mark.parametrize(
    "v, phi, name",
    [
        (0.0, 45.0, "v_mps"),
        (-1.0, 45.0, "v_mps"),
        (float("nan"), 45.0, "v_mps"),
        (2.0, 0.0, "phi_deg"),
        (2.0, 95.0, "phi_deg"),
        (2.0, -10.0, "phi_deg"),
        (2.0, float("nan"), "phi_deg"),
    ],
)
def test_bad_launch_parameters_name_themselves(sim, v, phi, name):
    with pytest.raises(ValueError, match=name):
        sim.launch(v, phi)


def test_bad_flip_and_order(sim):
    sim.launch(2.0, 60.0)
    with pytest.raises(ValueError, match="my_nmm"):
        sim.flip(float("nan"))
    sim.flip(8.0)
    with pytest.raises(RuntimeError, match="twice"):
        sim.flip(8.0)
