"""Policies and sweeps: one interface, numpy actor equal to SB3's, reproducible parallel sweeps."""

import math

import numpy as np
import pytest

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.eval.sweep import landing_rates, plan_sweep, run_episode, run_sweeps, summarize_rates, sweep
from invland_lib.learn.policies import RandomPolicy, SACPolicy, ScriptedPolicy, make_policy


@pytest.fixture(scope="module")
def sac_zip(untrained_sac):
    """An untrained [12, 12] SAC whose weights are scaled up so its outputs are not all ~0."""
    return untrained_sac("quick", seed=0, scale=3.0)


def test_numpy_actor_matches_sb3(sac_zip):
    path, model = sac_zip
    policy = SACPolicy.load(path)
    obs = np.random.default_rng(0).uniform([0, -5, 0], [1, 15, 2], size=(500, 3)).astype(np.float32)
    sb3, _ = model.predict(obs, deterministic=True)
    assert np.abs(policy.mean_action(obs) - sb3).max() < 1e-5
    assert np.abs(policy.act(obs[0]) - sb3[0]).max() < 1e-5


def test_trigger_probability_is_consistent_with_the_mean(sac_zip):
    policy = SACPolicy.load(sac_zip[0])
    obs = np.random.default_rng(1).uniform([0, -5, 0], [1, 15, 2], size=(2000, 3))
    p = policy.trigger_probability(obs)
    assert np.all((p >= 0) & (p <= 1))
    mean_fires = policy.mean_action(obs)[:, 0] >= policy.trigger_threshold
    # The squashed Gaussian's median is tanh(mu): above the threshold exactly when p >= 0.5.
    assert np.array_equal(mean_fires, p >= 0.5)


def test_the_firmware_sampler_gives_its_own_trigger_probability(sac_zip):
    """With the firmware's normal (sum of 12 uniforms minus 6), the trigger probability is the
    Irwin-Hall tail: it matches the sampled actions' trigger frequency and, 3 sigma out, is about
    0.101 % where a Gaussian's is 0.135 %."""
    from dataclasses import replace

    from invland_lib.learn.policies import FIRMWARE_NOISE, upper_tail

    assert upper_tail(np.array([3.0]), FIRMWARE_NOISE)[0] == pytest.approx(0.001007, abs=1e-6)
    assert upper_tail(np.array([3.0]))[0] == pytest.approx(0.0013499, abs=1e-7)
    assert upper_tail(np.array([6.0, 0.0, -6.0]), FIRMWARE_NOISE).tolist() == [0.0, 0.5, 1.0]
    z = np.linspace(-4, 4, 33)
    assert np.allclose(upper_tail(z, FIRMWARE_NOISE) + upper_tail(-z, FIRMWARE_NOISE), 1.0)  # symmetric
    policy = replace(SACPolicy.load(sac_zip[0], stochastic=True), noise=FIRMWARE_NOISE)
    obs = np.random.default_rng(2).uniform([0, -5, 0], [1, 15, 2], size=(40, 3))
    p = policy.trigger_probability(obs)
    assert np.mean((p > 0.05) & (p < 0.95)) > 0.5  # most observations trigger now and then, not always or never
    rng = np.random.default_rng(5)
    draws = 4000
    fired = np.mean([policy.act(obs, rng)[:, 0] >= policy.trigger_threshold for _ in range(draws)], axis=0)
    assert np.abs(fired - p).max() < 4 * np.sqrt(0.25 / draws)  # within 4 binomial standard errors
    with pytest.raises(ValueError, match="noise must be one of"):
        upper_tail(np.zeros(1), "uniform")


def test_stochastic_actions_are_seeded(sac_zip):
    policy = SACPolicy.load(sac_zip[0], stochastic=True)
    obs = np.array([0.3, 2.0, 0.5])
    a = policy.act(obs, np.random.default_rng(3))
    b = policy.act(obs, np.random.default_rng(3))
    assert np.array_equal(a, b) and not np.array_equal(a, policy.mean_action(obs).astype(np.float32))


def test_baselines_share_the_interface():
    env = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False, decision_phase=0.0)
    info, _ = run_episode(env, ScriptedPolicy(0.2, 8.0), seed=0)
    assert info["my_nmm"] == pytest.approx(8.0) and info["tau_trg_s"] == pytest.approx(0.2, abs=2e-3)
    # Uniform random actions trigger with probability (1 - 0.905) / 2 = 4.7% a step.
    env = InvertedLandingEnv()
    steps = [run_episode(env, RandomPolicy(), seed=k)[0]["steps"] for k in range(300)]
    assert np.mean(steps) == pytest.approx(1 / 0.0474, rel=0.25)
    with pytest.raises(ValueError, match="my_nmm"):
        ScriptedPolicy(0.2, 9.0)
    with pytest.raises(FileNotFoundError, match="policy not found"):
        make_policy("/no/such/policy.zip")


def test_sweep_is_reproducible_and_independent_of_workers():
    kw = dict(v_values=[1.8, 2.6, 3.4], phi_values=[35.0, 60.0, 85.0], trials=3, seed=4, progress=False)
    one = sweep(ScriptedPolicy(0.21), workers=1, **kw)
    two = sweep(ScriptedPolicy(0.21), workers=2, **kw)
    assert len(one) == 27
    assert one.equals(two)
    other = sweep(ScriptedPolicy(0.21), workers=2, **{**kw, "seed": 5})
    assert not other["total_mass_kg"].equals(one["total_mass_kg"])  # domain randomization draws differ


def test_sweeps_in_one_pool_are_the_sweeps_one_by_one():
    """Two plans (another grid, preset and seed) flown in one pool give each plan's own table."""
    a = dict(v_values=[1.8, 3.4], phi_values=[35.0, 85.0], trials=2, seed=4)
    b = dict(v_values=[2.6], phi_values=[60.0, 90.0], trials=3, seed=1, preset="authors_gazebo")
    plans = [plan_sweep(ScriptedPolicy(0.21), workers=2, **a), plan_sweep(ScriptedPolicy(0.21), workers=2, **b)]
    both = run_sweeps(plans, workers=2, progress=False)
    alone = [sweep(ScriptedPolicy(0.21), workers=1, progress=False, **kw) for kw in (a, b)]
    assert [len(t) for t in both] == [8, 6]
    assert both[0].equals(alone[0]) and both[1].equals(alone[1])
    assert not both[0][["v_mps", "phi_deg"]].isin({"v_mps": [2.6]}).any().any()  # no cell of the other plan
    assert run_sweeps([], workers=2) == []
    with pytest.raises(ValueError, match="unknown preset"):
        plan_sweep(ScriptedPolicy(0.21), preset="no_such_preset")  # checked before anything flies


def test_landing_rates_table():
    trials = sweep(ScriptedPolicy(0.21), [2.5, 3.5], [40.0, 60.0], trials=4, seed=0, workers=1, progress=False)
    rates = landing_rates(trials)
    assert list(rates[["v_mps", "phi_deg"]].itertuples(index=False, name=None)) == [
        (2.5, 40.0),
        (2.5, 60.0),
        (3.5, 40.0),
        (3.5, 60.0),
    ]
    assert (rates["n"] == 4).all()
    assert rates["four_leg_rate"].between(0, 1).all()
    assert rates["mean_my_nmm"].tolist() == pytest.approx([8.0] * 4)
    summary = summarize_rates(rates)
    assert summary["mean_four_leg_rate"] == pytest.approx(rates["four_leg_rate"].mean())
    assert not math.isnan(summary["fast_mean"])


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(trials=0), "trials"),
        (dict(trials=-3), "trials"),
        (dict(trials=2.5), "trials"),
        (dict(v_values=[]), "v_values"),
        (dict(phi_values=[30.0, 95.0]), "phi_values"),
    ],
)
def test_bad_sweep_input(kwargs, name):
    args = dict(v_values=[2.0], phi_values=[45.0], trials=1, progress=False)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        sweep(ScriptedPolicy(), **args)
