"""Training runs: configs, logs, checkpoints, resume, reproducibility and bad input."""

import json

import numpy as np
import pandas as pd
import pytest

from invland_lib.learn.training import (
    LOG_COLUMNS,
    ConfigError,
    TrainConfig,
    TrainingRun,
    episodes_to_reach,
    load_config,
    make_env,
    read_log,
    train,
    train_config_names,
)

# Small but real: the learner starts after 100 steps (docs/reference.md §7) and takes ~1 gradient step per step.
TINY = dict(episodes=24, checkpoint_every=8)


@pytest.fixture(scope="module")
def tiny_config():
    return load_config("quick").replace(**TINY)


def test_train_configs_load_with_the_authors_sac_settings():
    assert train_config_names() == ["no_dr", "paper", "quick", "sb3_defaults", "surfaces_quick"]
    for name in train_config_names():
        cfg = load_config(name)
        assert cfg.sac["gamma"] == 0.999
        assert cfg.sac["learning_rate"] == 0.002
        assert cfg.sac["net_arch"] == [12, 12]
        assert cfg.sac["batch_size"] == 256 and cfg.sac["learning_starts"] == 100
        assert cfg.sac["buffer_size"] == 1_000_000
    assert load_config("paper").seeds == [0, 1, 2, 3, 4]
    assert load_config("sb3_defaults").algo == "sac"
    assert load_config("no_dr").env["domain_randomization"] is False
    assert load_config("surfaces_quick").env["surface_angle_range_deg"] == [90.0, 180.0]


def test_unknown_keys_and_bad_values_are_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nepisodez: 10\n")
    with pytest.raises(ConfigError, match="episodez"):
        load_config(bad)
    bad.write_text("sac: {gama: 0.9}\n")
    with pytest.raises(ConfigError, match="gama"):
        load_config(bad)
    bad.write_text("env: {v_range: [1, 2]}\n")
    with pytest.raises(ConfigError, match="v_range"):
        load_config(bad)
    bad.write_text("episodes: -5\n")
    with pytest.raises(ConfigError, match="episodes"):
        load_config(bad)
    bad.write_text("algo: a2c\n")  # SAC, TD3 and PPO are accepted (tests/test_extending.py)
    with pytest.raises(ConfigError, match="algo"):
        load_config(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_config(bad)
    with pytest.raises(FileNotFoundError, match=r"train config not found: nonexistent \(train configs: \['no_dr'"):
        load_config("nonexistent")
    # An impossible range is refused when the environment is built.
    with pytest.raises(ValueError, match="phi_range_deg"):
        make_env(TrainConfig(env={"phi_range_deg": (30.0, 120.0)}))


def test_a_run_writes_log_policy_checkpoint_and_provenance(tmp_path, tiny_config):
    out = tmp_path / "run"
    policy = train(tiny_config, 3, out, progress=False)
    assert policy == out / "policy.zip" and policy.stat().st_size > 0
    log = read_log(out)
    assert len(log) == TINY["episodes"]
    assert list(log.columns) == ["episode", "seed"] + LOG_COLUMNS[1:]
    assert log["episode"].tolist() == list(range(1, TINY["episodes"] + 1))
    assert (log["seed"] == 3).all()
    assert log["reward"].between(0, 1).all()
    assert (log.loc[~log["triggered"], "reward"] == 0).all()
    trig = log[log["triggered"]]
    assert trig["my_nmm"].between(0, 8).all() and trig["tau_trg_s"].between(0, 10).all()
    assert log["total_steps"].iloc[-1] == log["steps"].sum()
    state = json.loads((out / "checkpoint" / "state.json").read_text())
    assert state["episodes"] == TINY["episodes"]
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["seeds"] == [3] and prov["config"]["sac"]["gamma"] == 0.999
    assert "git_commit" in prov and prov["versions"]["stable-baselines3"] == "2.9.2"
    # A finished run is skipped, not redone.
    mtime = policy.stat().st_mtime_ns
    train(tiny_config, 3, out, progress=False)
    assert policy.stat().st_mtime_ns == mtime


@pytest.mark.slow  # trains on the landing env: the slow tier
def test_same_seed_same_run(tmp_path, tiny_config):
    train(tiny_config, 5, tmp_path / "a", progress=False)
    train(tiny_config, 5, tmp_path / "b", progress=False)
    la, lb = read_log(tmp_path / "a"), read_log(tmp_path / "b")
    cols = [c for c in la.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(la[cols], lb[cols])
    train(tiny_config, 6, tmp_path / "c", progress=False)
    assert not read_log(tmp_path / "c")["v_mps"].equals(la["v_mps"])


def test_resume_after_an_interruption_loses_no_logged_episode(tmp_path, tiny_config):
    out = tmp_path / "run"
    TrainingRun(tiny_config, 1, out, progress=False, stop_after=12).run()
    first = read_log(out)
    assert len(first) == 12  # interrupted at 12: the checkpoint holds all 12
    assert not (out / "policy.zip").exists()
    train(tiny_config, 1, out, progress=False)
    full = read_log(out)
    assert len(full) == TINY["episodes"]
    assert full["episode"].tolist() == list(range(1, TINY["episodes"] + 1))
    cols = [c for c in first.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(full.iloc[:12][cols].reset_index(drop=True), first[cols])


def test_a_corrupt_checkpoint_is_an_error_and_nothing_is_overwritten(tmp_path, tiny_config):
    out = tmp_path / "run"
    TrainingRun(tiny_config, 2, out, progress=False, stop_after=8).run()
    before = (out / "episodes.parquet").read_bytes()
    (out / "checkpoint" / "model.zip").write_bytes(b"not a zip at all")
    with pytest.raises(ValueError, match="corrupt checkpoint"):
        train(tiny_config, 2, out, progress=False)
    assert (out / "episodes.parquet").read_bytes() == before
    (out / "checkpoint" / "state.json").write_text("{broken")
    with pytest.raises(ValueError, match="corrupt checkpoint"):
        train(tiny_config, 2, out, progress=False)


def test_a_different_config_in_the_same_directory_is_refused(tmp_path, tiny_config):
    out = tmp_path / "run"
    TrainingRun(tiny_config, 2, out, progress=False, stop_after=8).run()
    before = (out / "episodes.parquet").read_bytes()
    other = tiny_config.replace(sac={**tiny_config.sac, "learning_rate": 0.001})
    with pytest.raises(ConfigError, match="sac.learning_rate"):
        train(other, 2, out, progress=False)
    with pytest.raises(ConfigError, match="seed"):
        train(tiny_config, 9, out, progress=False)
    assert (out / "episodes.parquet").read_bytes() == before


def test_episodes_to_reach():
    r = np.r_[np.zeros(600), np.ones(1000)]
    # The trailing 500-episode mean reaches 0.8 once 400 of the last 500 are ones: episode 1000.
    assert episodes_to_reach(r, 0.8, 500) == 1000
    assert episodes_to_reach(np.full(2000, 0.5), 0.8, 500) is None
    assert episodes_to_reach(np.ones(100), 0.8, 500) is None


def test_tensorboard_logs_every_episode_of_the_parquet_log(tmp_path):
    """`invland train --tensorboard DIR`: one event per episode and tag, equal to the parquet log."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from invland_lib.cli import main
    from invland_lib.learn.training import TENSORBOARD_TAGS

    out, tb = tmp_path / "run", tmp_path / "tb"
    args = ["train", "--config", "quick", "--seed", "0", "--episodes", "20", "--out", str(out), "--no-progress"]
    assert main([*args, "--tensorboard", str(tb)]) == 0
    files = list((tb / "seed_0").glob("events.out.tfevents.*"))
    assert len(files) == 1
    acc = EventAccumulator(str(tb / "seed_0"))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    expected = {
        "episode/reward",
        "episode/r_d",
        "episode/r_tau",
        "episode/r_theta",
        "episode/r_legs",
        "episode/tau_trg_s",
        "episode/my_nmm",
    }
    assert expected <= tags and tags == set(TENSORBOARD_TAGS.values())
    log = read_log(out)
    reward = acc.Scalars("episode/reward")
    assert [e.step for e in reward] == log["episode"].tolist() == list(range(1, 21))
    assert np.allclose([e.value for e in reward], log["reward"], atol=1e-6)
    # tau and My only where the episode triggered
    trig = log[log["triggered"]]
    my = acc.Scalars("episode/my_nmm")
    assert [e.step for e in my] == trig["episode"].tolist()
    assert np.allclose([e.value for e in my], trig["my_nmm"], atol=1e-5)


def test_a_train_config_is_a_model_whose_misspelt_keys_get_a_suggestion(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nepisodez: 10\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: unknown key 'episodez'; did you mean 'episodes'\?$"):
        load_config(bad)
    with pytest.raises(ConfigError, match=r"^unknown env key 'tau_gate'; did you mean 'tau_gate_s'\?$"):
        TrainConfig(env={"tau_gate": 0.4})
    with pytest.raises(ConfigError, match=r"^unknown sac key 'gama'; did you mean 'gamma'\?$"):
        TrainConfig(sac={"gama": 0.9})
    # The env's options are checked with the config, before any run starts.
    with pytest.raises(ConfigError, match=r"^env.tau_gate_s must be a finite number > 0, got -1$"):
        TrainConfig(env={"tau_gate_s": -1})
    with pytest.raises(ConfigError, match=r"^seeds\[1\] must be an integer, got True$"):
        TrainConfig(seeds=[0, True])
    # The config records what it was given (its dict is the run's identity): ints stay ints.
    cfg = TrainConfig(env={"tau0_s": 1, "phi_range_deg": [30, 60]}, episodes=7)
    assert cfg.to_dict()["env"] == {"tau0_s": 1, "phi_range_deg": [30, 60]}
    assert cfg.replace(episodes=8).to_dict() == {**cfg.to_dict(), "episodes": 8}
    assert load_config("quick").to_dict() == TrainConfig(**load_config("quick").to_dict()).to_dict()
