"""Extension points: a subclass of the env reaches training and sweeps by its entry point, and
training takes SB3's SAC, TD3 and PPO besides FastSAC."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from invland_lib.cli import main
from invland_lib.envs.factory import ENV_ENTRY_POINT, entry_point, env_class
from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.eval.sweep import sweep, sweep_tables
from invland_lib.learn.policies import ScriptedPolicy
from invland_lib.learn.training import ALGOS, ConfigError, TrainConfig, load_config, make_env, read_log, train
from invland_lib.provenance import read_parquet_provenance

BONUS = 10.0


class BonusEnv(InvertedLandingEnv):
    """Another reward: the paper's plus a constant BONUS on the trigger step."""

    def _reward(self, outcome):
        terms = super()._reward(outcome)
        return dataclasses.replace(terms, total=terms.total + BONUS)


BONUS_ENV = entry_point(BonusEnv)  # "test_extending:BonusEnv"


def test_entry_points_resolve_or_are_refused_by_name():
    assert env_class(None) is InvertedLandingEnv and env_class(ENV_ENTRY_POINT) is InvertedLandingEnv
    assert env_class(BONUS_ENV) is BonusEnv and env_class(BonusEnv) is BonusEnv
    for bad, message in [
        ("invland_lib.envs.landing_env", "must be an entry point"),
        ("invland_lib.envs.landing_env:Nope", "cannot be imported"),
        ("no_such_module:Env", "cannot be imported"),
        ("invland_lib.envs.landing_env:my_from_action", "not InvertedLandingEnv or a subclass"),
    ]:
        with pytest.raises(ValueError, match=message):
            env_class(bad)


def test_a_subclass_reaches_a_sweep_and_its_provenance(tmp_path):
    grid = dict(v_values=[2.5], phi_values=[60.0], trials=3, seed=0, workers=1, progress=False)
    plain = sweep(ScriptedPolicy(0.21), **grid)
    bonus = sweep(ScriptedPolicy(0.21), **grid, env_class=BONUS_ENV)
    assert plain.triggered.all() and np.allclose(bonus.reward, plain.reward + BONUS)
    rates, trials = tmp_path / "r.parquet", tmp_path / "t.parquet"
    sweep_tables("scripted", [2.5], [60.0], 2, 0, rates, trials, workers=1, env_class=BONUS_ENV)
    assert read_parquet_provenance(rates)["config"]["env_class"] == BONUS_ENV
    assert (pd.read_parquet(trials).reward > BONUS).all()


def test_a_subclass_reaches_training_by_its_config(tmp_path):
    cfg = TrainConfig(name="bonus", episodes=6, seeds=[0], checkpoint_every=3, env_class=BONUS_ENV)
    assert isinstance(make_env(cfg), BonusEnv)
    train(cfg, 0, tmp_path / "run", progress=False)
    log = read_log(tmp_path / "run")
    assert len(log) == 6 and (log[log.triggered].reward >= BONUS).all()
    assert json.loads((tmp_path / "run" / "config.json").read_text())["config"]["env_class"] == BONUS_ENV
    with pytest.raises(ConfigError, match="cannot be imported"):
        TrainConfig(env_class="no_such_module:Env")
    with pytest.raises(ConfigError, match="unknown env key"):
        TrainConfig(env={"bonus": 1.0}, env_class=BONUS_ENV)


def test_the_cli_sweeps_a_subclass(tmp_path, capsys):
    out = tmp_path / "rates.parquet"
    argv = ["sweep", "--policy", "scripted", "--out", str(out), "--n-v", "1", "--v-min", "2.5", "--v-max", "2.5"]
    argv += ["--n-phi", "1", "--phi-min", "60", "--phi-max", "60", "--trials", "2", "--workers", "1", "--no-progress"]
    assert main([*argv, "--env-class", BONUS_ENV, "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert (pd.read_parquet(record["trials"]).reward > BONUS).all()
    assert main(["fly", "--policy", "scripted", "--env-class", BONUS_ENV, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["reward"] > BONUS


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_sb3_algorithms_train_checkpoint_and_resume(algo, tmp_path):
    """Each of SB3's SAC, TD3 and PPO trains through the same run: log, checkpoint, resume, policy."""
    from invland_lib.learn.training import TrainingRun, _algo_class

    assert set(ALGOS) == {"fast_sac", "sac", "td3", "ppo"}
    path = tmp_path / f"{algo}.yaml"
    path.write_text(f"name: {algo}\nalgo: {algo}\nepisodes: 6\nseeds: [0]\ncheckpoint_every: 3\n")
    cfg = load_config(path)
    assert cfg.sac["gamma"] == 0.999 and cfg.sac["net_arch"] == [12, 12]  # the paper's settings
    assert ("buffer_size" in cfg.sac) == (algo != "ppo")  # ... as far as the algorithm takes them
    out = tmp_path / "run"
    TrainingRun(cfg, 0, out, progress=False, stop_after=3).run()  # interrupted after 3 episodes
    assert len(read_log(out)) == 3 and not (out / "policy.zip").exists()
    assert (out / "checkpoint" / "replay.pkl").exists() == (algo != "ppo")  # PPO keeps no buffer
    train(cfg, 0, out, progress=False)  # resumes to 6
    assert len(read_log(out)) == 6 and read_log(out).episode.tolist() == list(range(1, 7))
    model = _algo_class(algo).load(out / "policy.zip", device="cpu")
    assert type(model).__name__ == algo.upper()
    with pytest.raises(ConfigError, match="unknown sac key"):
        TrainConfig(algo="ppo", sac={"buffer_size": 10})
    with pytest.raises(ConfigError, match="algo must be one of"):
        TrainConfig(algo="a2c")


def test_a_sweep_takes_any_sb3_model(tmp_path):
    """A TD3 or PPO policy.zip sweeps like SAC's: make_policy wraps it (SB3Policy), workers load it."""
    from invland_lib.learn.policies import SB3Policy, make_policy, sb3_algo

    out = tmp_path / "td3"
    train(TrainConfig(name="td3", algo="td3", episodes=3, seeds=[0], checkpoint_every=3), 0, out, progress=False)
    policy = make_policy(out / "policy.zip")
    assert isinstance(policy, SB3Policy) and sb3_algo(out / "policy.zip") == "td3"
    one = sweep(policy, [2.5], [60.0], trials=2, seed=0, workers=1, progress=False)
    two = sweep(policy, [2.5, 3.0], [60.0], trials=2, seed=0, workers=2, progress=False)  # via worker processes
    pd.testing.assert_frame_equal(one, two[two.v_mps == 2.5].reset_index(drop=True), check_exact=True)
    with pytest.raises(ValueError, match="mean only"):
        make_policy(out / "policy.zip", stochastic=True)
    with pytest.raises(ValueError, match="policy_mode='sampled' needs a policy with Gaussian heads"):
        sweep(policy, [2.5], [60.0], trials=1, workers=1, progress=False, policy_mode="sampled")
