"""The Gymnasium environment: spaces, sensing, trigger, reward, seeding and bad input."""

import math

import gymnasium as gym
import numpy as np
import pytest

import invland_lib  # noqa: F401  (registers the environment)
from invland_lib.envs.landing_env import TRIGGER_THRESHOLD, InvertedLandingEnv, my_from_action
from invland_lib.envs.options import EnvOptions
from invland_lib.envs.presets import inferred_option
from invland_lib.eval.sweep import run_episode
from invland_lib.learn.policies import ScriptedPolicy


def test_registered_and_passes_both_env_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("invland/InvertedLanding-v0")
    assert isinstance(env.unwrapped, InvertedLandingEnv)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(InvertedLandingEnv(), warn=True)


def test_spaces_and_first_observation():
    env = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False, decision_phase=0.0)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (3,)
    assert env.action_space.shape == (2,)
    vz, vx = 2.5 * math.sin(math.radians(60)), 2.5 * 0.5
    d = 0.4 * vz
    assert obs[0] == pytest.approx(d / (vz + 1e-3), rel=1e-5)  # tau, with the authors' 1e-3
    assert obs[1] == pytest.approx(vx / d, rel=1e-5)  # theta_x = Vx / D_ceil
    assert obs[2] == pytest.approx(d, rel=1e-5)
    assert info == {"v_mps": 2.5, "phi_deg": 60.0, "clock_phase_s": 0.0, "obs_age_s": 0.0}


def test_no_trigger_ends_with_zero_reward_at_contact():
    env = InvertedLandingEnv(condition=(2.0, 90.0))
    env.reset(seed=1)
    rewards, steps = [], 0
    while True:
        obs, r, term, trunc, info = env.step(np.array([-1.0, 0.0]))
        rewards.append(r)
        steps += 1
        if term:
            break
    assert set(rewards) == {0.0}
    assert info["end_reason"] == "contact_before_trigger" and not info["triggered"]
    assert steps == 40  # the prop box meets the ceiling just before tau = 0
    assert math.isnan(info["tau_trg_s"]) and info["reward"] == 0.0


def test_threshold_is_the_authors_tanh_1_5():
    assert TRIGGER_THRESHOLD == pytest.approx(0.9051482536)
    env = InvertedLandingEnv(condition=(2.5, 60.0))
    env.reset(seed=0)
    _, r, term, _, _ = env.step(np.array([0.905, 1.0]))
    assert not term and r == 0.0
    _, r, term, _, info = env.step(np.array([0.906, 1.0]))
    assert term and info["triggered"] and info["steps"] == 2


def test_my_mapping():
    assert my_from_action(-1.0) == 0.0
    assert my_from_action(0.0) == 4.0
    assert my_from_action(1.0) == 8.0
    assert my_from_action(5.0) == 8.0  # clipped


def test_trigger_step_simulates_the_rest_and_pays_the_paper_reward():
    env = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False, decision_phase=0.0)
    info, traj = run_episode(env, ScriptedPolicy(tau_trigger_s=0.21), seed=0, record=True)
    assert info["triggered"] and info["four_leg"] and info["pads_attached"] == 4
    assert info["steps"] == 20 and len(traj) == 20 and traj["triggered_here"].iloc[-1]
    assert info["tau_trg_s"] == pytest.approx(0.21, abs=2e-3)
    assert info["my_nmm"] == pytest.approx(8.0)
    terms = 0.05 * info["r_d"] + 0.1 * info["r_tau"] + 0.2 * info["r_theta"] + 0.65 * info["r_legs"]
    assert info["reward"] == pytest.approx(terms)
    assert info["r_legs"] == 1.0 and info["r_tau"] == 1.0  # |0.21 - 0.2| < 1/15
    assert info["r_theta"] == pytest.approx(info["pitch_impact_deg"] / 120.0)
    assert 0.9 < info["reward"] <= 1.0


def test_authors_code_variant_changes_the_leg_table():
    paper = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False)
    authors = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False, reward_variant="authors_code")
    a, _ = run_episode(paper, ScriptedPolicy(tau_trigger_s=0.22), seed=0)
    b, _ = run_episode(authors, ScriptedPolicy(tau_trigger_s=0.22), seed=0)
    assert a["pads_attached"] == b["pads_attached"] == 2
    assert a["r_legs"] == 0.5 and b["r_legs"] == pytest.approx(0.4 / 0.65)


def test_tau_gate_blocks_an_early_trigger():
    env = InvertedLandingEnv(condition=(2.5, 60.0), tau_gate_s=0.3, decision_phase=0.0)
    env.reset(seed=0)
    for _ in range(10):  # tau goes 0.40, 0.39, ..., 0.31: all above the gate
        _, _, term, _, _ = env.step(np.array([1.0, 1.0]))
        assert not term
    _, _, term, _, info = env.step(np.array([1.0, 1.0]))
    assert term and info["tau_trg_s"] == pytest.approx(0.30, abs=2e-3)


def test_seeded_reset_is_reproducible():
    def episode(seed):
        env = InvertedLandingEnv(obs_noise_std=(0.01, 0.1, 0.01))
        obs0, _ = env.reset(seed=seed)
        info, traj = run_episode(env, ScriptedPolicy(0.21), seed=seed, record=True)
        return obs0, info, traj

    a, b, c = episode(7), episode(7), episode(8)
    assert np.array_equal(a[0], b[0])
    assert a[1]["reward"] == b[1]["reward"] and a[1]["total_mass_kg"] == b[1]["total_mass_kg"]
    assert a[2].equals(b[2])
    assert a[1]["v_mps"] != c[1]["v_mps"]


def test_ranges_and_randomization_are_honoured():
    env = InvertedLandingEnv(v_range_mps=(2.0, 2.2), phi_range_deg=(40.0, 45.0))
    masses = []
    for seed in range(30):
        _, info = env.reset(seed=seed)
        assert 2.0 <= info["v_mps"] <= 2.2 and 40.0 <= info["phi_deg"] <= 45.0
        masses.append(env.sim.outcome.total_mass_kg)
    assert np.std(masses) == pytest.approx(0.0005, rel=0.4)
    env = InvertedLandingEnv(domain_randomization=False)
    env.reset(seed=3)
    assert env.sim.outcome.total_mass_kg == pytest.approx(0.0381)


def test_observation_noise_has_the_requested_std():
    env = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False, obs_noise_std=(0.02, 0.0, 0.0))
    clean = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False)
    diffs = []
    for seed in range(300):
        diffs.append(env.reset(seed=seed)[0] - clean.reset(seed=seed)[0])
    diffs = np.array(diffs)
    assert diffs[:, 0].std() == pytest.approx(0.02, rel=0.15)
    assert np.all(diffs[:, 1:] == 0.0)


def test_gear_option_swaps_the_legs():
    env = InvertedLandingEnv(gear="WS", domain_randomization=False)
    env.reset(seed=0)
    assert env.sim.outcome.total_mass_kg == pytest.approx(0.0381 - 4 * 0.37e-3)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(reward_variant="bonus"), "reward_variant"),
        (dict(v_range_mps=(3.0, 1.5)), "v_range_mps"),
        (dict(v_range_mps=(0.0, 1.5)), "v_range_mps"),
        (dict(phi_range_deg=(30.0, 120.0)), "phi_range_deg"),
        (dict(condition=(2.0, 100.0)), "phi"),
        (dict(obs_noise_std=(0.1, 0.1)), "obs_noise_std"),
        (dict(obs_noise_std=(-0.1, 0.0, 0.0)), "tau_std_s"),
        (dict(trigger_threshold=1.5), "trigger_threshold"),
        (dict(tau_gate_s=-1.0), "tau_gate_s"),
        (dict(gear="XXL"), "gear preset"),
    ],
)
def test_bad_options_name_themselves(kwargs, name):
    with pytest.raises(ValueError, match=name):
        InvertedLandingEnv(**kwargs)


def test_bad_actions_and_order():
    env = InvertedLandingEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0]))
    env.step(np.array([1.0, 1.0]))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([1.0, 1.0]))


# ------------------------------------------------------------------- reset never hands back a finished run
ISSUE_CONDITION = (0.087, 6.7)  # authors_gazebo: Vz 10.2 mm/s, launched 4.1 mm below the ceiling (tau0 0.4 s)


def test_a_launch_within_reach_of_the_ceiling_is_refused_by_name():
    # The latest first decision (9 ms after the launch): the prop box reaches the ceiling before it
    # (as the issue found it, with the approach pitch on: the nose-down tilt lifts the box's edge).
    env = InvertedLandingEnv(preset="authors_gazebo", decision_phase=0.009, **inferred_option("approach pitch"))
    with pytest.raises(ValueError, match=r"V = 0.087 m/s, phi = 6.7 deg starts 4.1 mm below the ceiling"):
        env.reset(seed=0, options={"condition": ISSUE_CONDITION})
    # ... and the env is still usable: the next reset at a sound condition flies normally.
    obs, _ = env.reset(seed=0, options={"condition": (2.5, 60.0)})
    assert not env.sim.done and obs[2] == pytest.approx(0.4 * 2.5 * math.sin(math.radians(60)), abs=0.02)


def test_reset_at_the_issue_condition_raises_or_gives_a_live_episode():
    """Over the random decision phase, every reset either refuses the launch or can be stepped."""
    env = InvertedLandingEnv(preset="authors_gazebo", condition=ISSUE_CONDITION, **inferred_option("approach pitch"))
    refused = 0
    for seed in range(20):
        try:
            env.reset(seed=seed)
        except ValueError as err:
            assert "before the first decision" in str(err)
            refused += 1
            continue
        assert not env.sim.done
        env.step(np.array([-1.0, 0.0]))
    assert 0 < refused < 20  # late phases are refused, early ones leave the robot a decision


@pytest.mark.parametrize("preset", ["paper", "authors_gazebo"])
def test_fuzz_reset_and_step_over_random_conditions(preset):
    """200 random conditions over everything the env accepts (a third of them with Vz < 0.05 m/s, the
    region where a launch can start at the ceiling), flown with random actions to the end: a reset
    either refuses the launch (only ever at Vz < 0.02 m/s) or hands back an episode that steps to
    its end without "called on a finished episode"."""
    rng = np.random.default_rng(25)
    env = InvertedLandingEnv(preset=preset)
    refused = flown = 0
    for k in range(200):
        phi = float(rng.uniform(0.5, 90.0))
        if k % 3 == 0:
            v = float(rng.uniform(0.001, 0.05)) / math.sin(math.radians(phi))
        else:
            v = float(rng.uniform(0.01, 10.0))
        v = min(v, 10.0)
        try:
            env.reset(seed=k, options={"condition": (v, phi)})
        except ValueError as err:
            assert "below the ceiling" in str(err)
            assert v * math.sin(math.radians(phi)) < 0.02
            refused += 1
            continue
        assert not env.sim.done
        for _ in range(80):  # 0.7 s at 100 Hz bounds an untriggered run
            _, _, term, trunc, info = env.step(rng.uniform(-1.0, 1.0, size=2))
            if term or trunc:
                break
        assert term and info["end_reason"]
        flown += 1
    assert refused > 0 and flown > 160


def test_options_are_one_model_and_a_misspelt_one_is_named_with_a_suggestion():
    with pytest.raises(ValueError, match=r"^unknown option 'tau_gate'; did you mean 'tau_gate_s'\?$"):
        InvertedLandingEnv(tau_gate=0.3)
    with pytest.raises(ValueError, match=r"unknown option 'tau_gate'; did you mean 'tau_gate_s'\?"):
        gym.make("invland/InvertedLanding-v0", preset="authors_gazebo", tau_gate=0.3)
    with pytest.raises(ValueError, match=r"^decision_phase must be 'random' or a finite number, got True$"):
        InvertedLandingEnv(decision_phase=True)
    # gym.make with a preset and overrides; options= gives the same keywords as one value.
    made = gym.make("invland/InvertedLanding-v0", preset="authors_gazebo", tau0_s=0.5, gear="WL").unwrapped
    opts = EnvOptions(tau0_s=0.5, gear="WL")
    by_value = InvertedLandingEnv(preset="authors_gazebo", options=opts)
    assert made.options_record() == by_value.options_record()
    assert made.sim.world.tau0_s == 0.5 and made.tau_gate_s == 0.4 and made.sim.robot.gear.name == "WL"
    # a keyword wins over options=, which wins over the preset
    env = InvertedLandingEnv(preset="authors_gazebo", options=EnvOptions(tau_gate_s=0.3), tau_gate_s=0.2)
    assert env.tau_gate_s == 0.2 and env.options.tau_gate_s == 0.2
    assert InvertedLandingEnv(preset="authors_gazebo", options=EnvOptions(tau_gate_s=0.3)).tau_gate_s == 0.3
    with pytest.raises(ValueError, match=r"tau_gate_s\s+Value error, must be a finite number > 0, got -1"):
        EnvOptions(tau_gate_s=-1)  # the model alone: pydantic's own report, naming the field
