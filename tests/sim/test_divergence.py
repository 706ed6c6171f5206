"""A run whose physics breaks down ends as "diverged", is no landing, and sweeps count it
(docs/reference.md §11.1)."""

import math

import numpy as np
import pytest

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.eval.sweep import landing_rates, sweep
from invland_lib.learn.policies import ScriptedPolicy
from invland_lib.sim.params import RobotParams
from invland_lib.sim.simulator import LandingSim, fly_scripted

# Hip springs a billion times too stiff for a 1 ms step: the leg modes blow up within a few steps.
ABSURD = RobotParams(hip_stiffness_nm_per_rad=1e9)


def _assert_diverged(out, before_s: float) -> None:
    assert out.end_reason == "diverged" and out.diverged
    assert not (out.four_leg or out.two_leg or out.four_leg_authors or out.two_leg_authors)
    assert 0.0 < out.t_end_s <= before_s, out.t_end_s
    assert out.as_dict()["diverged"] is True


def test_absurd_springs_diverge_in_the_approach():
    """MuJoCo warns of a huge acceleration and resets the state; the run ends there, within the
    first 100 Hz decision, instead of flying on from the reset pose (which would end as "fell"
    or time out at 0.7 s)."""
    sim = LandingSim(robot=ABSURD)
    out = fly_scripted(sim, 2.5, 60.0, tau_trigger_s=0.22, my_nmm=7.8, seed=0)
    _assert_diverged(out, before_s=0.011)
    assert sim.done and not out.triggered


def test_a_kick_after_the_trigger_diverges():
    """A sound run, kicked after the flip to a spin of 1e12 rad/s (a huge force), ends as diverged
    at the end of the stretch it happened in; the same run without the kick lands (on two pads)."""
    sim = LandingSim()
    clean = fly_scripted(sim, 2.5, 60.0, tau_trigger_s=0.22, my_nmm=7.8, seed=0)
    assert clean.end_reason == "settled" and clean.pads_attached >= 1
    sim.launch(2.5, 60.0, seed=0)
    while sim.true_tau_s > 0.22 + 1e-4:
        sim.step_decision()
    sim.flip(7.8)
    sim.advance(20)
    t_kick = sim.time_s
    sim.data.qvel[3:6] = 1e12  # MuJoCo calls a value above 1e10 huge
    out = sim.finish()
    _assert_diverged(out, before_s=t_kick + 0.05 + 1e-9)
    assert out.t_end_s > t_kick and out.triggered


def test_the_env_ends_a_diverged_episode_with_reward_zero():
    env = InvertedLandingEnv(robot=ABSURD, condition=(2.5, 60.0))
    env.reset(seed=3)
    terminated, steps = False, 0
    while not terminated:
        _, reward, terminated, truncated, info = env.step(np.array([-1.0, 0.0]))
        steps += 1
        assert not truncated and steps < 80
    assert info["diverged"] and info["end_reason"] == "diverged"
    assert reward == 0.0 and not info["four_leg"] and not info["two_leg"]
    assert steps == 1


def test_sweep_tables_count_diverged_trials():
    """Every trial of the absurd robot diverges: n_diverged = trials and diverged_rate 1 in each
    cell, and no landing rate; the sound robot's table shows zero."""
    policy = ScriptedPolicy(tau_trigger_s=0.22, my_nmm=7.8)
    kwargs = dict(v_values=[2.0, 3.0], phi_values=[60.0], trials=3, workers=1, progress=False)
    bad = landing_rates(sweep(policy, env_kwargs={"robot": ABSURD}, **kwargs))
    good = landing_rates(sweep(policy, **kwargs))
    assert bad["n_diverged"].tolist() == [3, 3] and bad["diverged_rate"].tolist() == [1.0, 1.0]
    assert bad["four_leg_rate"].tolist() == [0.0, 0.0] and bad["two_leg_rate"].tolist() == [0.0, 0.0]
    assert good["n_diverged"].tolist() == [0, 0] and good["diverged_rate"].tolist() == [0.0, 0.0]
    assert good["four_leg_rate"].sum() > 0
    assert math.isclose(float(good["n"].sum()), 6.0)


@pytest.mark.parametrize("kick", [math.nan, math.inf])
def test_a_non_finite_state_is_divergence(kick):
    sim = LandingSim()
    sim.launch(2.5, 60.0, seed=0)
    sim.data.qpos[0] = kick  # no MuJoCo warning before the next step: the finite check sees it
    assert sim._diverged()
