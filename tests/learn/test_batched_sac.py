"""BatchedSAC: seed k of a batch is the single-seed FastSAC run with seed k.

Pinned: after 300 env steps (200 gradient steps) every actor, critic and target parameter,
every Adam moment and step count and ``log_ent_coef`` of each member equals, bit for bit
(ATOL = 0), the single-seed run with that seed, and every
minibatch drew the same indices. On the landing env, ``train_many`` writes the same episode
logs (all but wall time) and the same policies as ``train`` one seed at a time, and an
interrupted batched run resumes every seed from its own checkpoint.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import torch as th
from sac_reference import AUTHORS, TinyEnv, all_tensors, max_abs_diff
from stable_baselines3 import SAC

from invland_lib.cli import main
from invland_lib.learn.batched_sac import BatchedSAC, Member, SeedStreams
from invland_lib.learn.fast_sac import FastSAC
from invland_lib.learn.policies import SACPolicy
from invland_lib.learn.training import ConfigError, TrainingRun, load_config, read_log, train, train_many

ATOL = 0.0  # seed k of a batch is the single-seed run bit for bit
STEPS = 300  # learning_starts = 100: 200 gradient steps


@pytest.fixture(scope="module", autouse=True)
def _one_thread(one_torch_thread):
    """Every test here on one torch thread (conftest.one_torch_thread)."""


def _single_seed(seed: int, monkeypatch, steps: int = STEPS, first: int = 0, **kwargs):
    """FastSAC(seed).learn(steps) (in two parts when ``first``), recording the minibatch indices."""
    drawn: list[np.ndarray] = []
    real = np.random.randint

    def recording_randint(low, high=None, *a, **k):
        out = real(low, high, *a, **k)
        if (high - low if high is not None else low) > 1:
            drawn.append(np.array(out))
        return out

    with monkeypatch.context() as mp:
        mp.setattr(np.random, "randint", recording_randint)
        model = FastSAC("MlpPolicy", TinyEnv(), seed=seed, **{**AUTHORS, **kwargs})
        if first:
            model.learn(first)
            model.learn(steps - first, reset_num_timesteps=False)
        else:
            model.learn(steps)
    return model, drawn


def _assert_same(ref, ref_idx, model, idx) -> float:
    assert len(idx) == len(ref_idx) == ref._n_updates == model._n_updates
    for a, b in zip(ref_idx, idx, strict=True):
        np.testing.assert_array_equal(a, b)
    diff, where = max_abs_diff(all_tensors(ref), all_tensors(model))
    assert diff <= ATOL, f"{where} differs by {diff:.3g}"
    assert model.num_timesteps == ref.num_timesteps and model._episode_num == ref._episode_num
    return diff


@pytest.mark.parametrize("k", [1, 2, 5])
def test_seed_k_of_a_batch_is_the_single_seed_run(k, monkeypatch):
    seeds = [10 + 7 * i for i in range(k)]
    refs = [_single_seed(s, monkeypatch) for s in seeds]
    members = []
    for s in seeds:
        model = FastSAC("MlpPolicy", TinyEnv(), seed=s, **AUTHORS)
        members.append(Member(model, SeedStreams.from_global()))
    engine = BatchedSAC(members, record_indices=True).learn(STEPS)
    for i, (ref, ref_idx) in enumerate(refs):
        _assert_same(ref, ref_idx, members[i].model, engine.indices[i])
        rb, rb_ref = members[i].model.replay_buffer, ref.replay_buffer
        assert rb.pos == rb_ref.pos == STEPS
        for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
            np.testing.assert_array_equal(getattr(rb, name)[:STEPS], getattr(rb_ref, name)[:STEPS])
    # the members' episodes ended at their own steps
    ends = [np.flatnonzero(m.model.replay_buffer.dones[:STEPS, 0]) for m in members]
    assert all(len(e) > 5 for e in ends)
    if k > 1:
        assert not all(np.array_equal(ends[0], e) for e in ends[1:])


@pytest.mark.parametrize(
    "kwargs",
    [{}, dict(ent_coef=0.1, tau=0.02, policy_kwargs=dict(net_arch=[16, 8], n_critics=3, activation_fn=th.nn.Tanh))],
    ids=["authors", "fixed-ent-coef-3-critics-tanh"],
)
def test_members_in_different_phases(kwargs, monkeypatch):
    """One member starts fresh (warm-up while the other trains), one continues from 150 steps
    (Adam at step 50) and stops half-way: the stacks are rebuilt, each stays its own run."""
    kw = {**AUTHORS, **kwargs}
    ref_a, idx_a = _single_seed(3, monkeypatch, **kwargs)
    ref_b, idx_b = _single_seed(4, monkeypatch, first=150, **kwargs)

    a = FastSAC("MlpPolicy", TinyEnv(), seed=3, **kw)
    mem_a = Member(a, SeedStreams.from_global())
    b, before_b = _single_seed(4, monkeypatch, steps=150, **kwargs)
    mem_b = Member(b, SeedStreams.from_global(), reset=False)
    stopped = []
    mem_b.on_stop = lambda: stopped.append(b.num_timesteps)
    engine = BatchedSAC([mem_a, mem_b], record_indices=True).learn(STEPS)
    assert stopped == [STEPS]
    _assert_same(ref_a, idx_a, a, engine.indices[0])
    _assert_same(ref_b, idx_b, b, before_b + engine.indices[1])


def test_a_member_saves_and_loads_as_sb3_sac(tmp_path):
    members = [Member(FastSAC("MlpPolicy", TinyEnv(), seed=s, **AUTHORS), SeedStreams.from_global()) for s in (1, 2)]
    BatchedSAC(members).learn(200)
    obs = np.random.default_rng(0).uniform(-1, 1, (32, 3)).astype(np.float32)
    for mem in members:
        path = tmp_path / "m.zip"
        mem.model.save(path)
        want, _ = mem.model.predict(obs, deterministic=True)
        for cls in (SAC, FastSAC):
            loaded = cls.load(path, env=TinyEnv())
            np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], want)
            assert max_abs_diff(all_tensors(mem.model), all_tensors(loaded))[0] == 0.0
        mem.model.save_replay_buffer(tmp_path / "rb.pkl")
        fresh = FastSAC("MlpPolicy", TinyEnv(), seed=0, **AUTHORS)
        fresh.load_replay_buffer(tmp_path / "rb.pkl")
        np.testing.assert_array_equal(fresh.replay_buffer.actions[:200], mem.model.replay_buffer.actions[:200])
        assert fresh.replay_buffer.pos == 200


def test_members_that_cannot_be_batched_are_refused():
    a = FastSAC("MlpPolicy", TinyEnv(), seed=0, **AUTHORS)
    b = FastSAC("MlpPolicy", TinyEnv(), seed=1, batch_size=128, **AUTHORS)
    with pytest.raises(ValueError, match="batch_size"):
        BatchedSAC([Member(a, SeedStreams.from_global()), Member(b, SeedStreams.from_global())])
    sde = FastSAC("MlpPolicy", TinyEnv(), seed=0, use_sde=True)
    with pytest.raises(ValueError, match="fast path"):
        BatchedSAC([Member(sde, SeedStreams.from_global())])
    with pytest.raises(ValueError, match="FastSAC models"):
        BatchedSAC([Member(SAC("MlpPolicy", TinyEnv(), seed=0), SeedStreams.from_global())])
    with pytest.raises(ValueError, match="at least one member"):
        BatchedSAC([])


# ------------------------------------------------------------------------------ on the landing env
@pytest.fixture(scope="module")
def tiny_config():
    return load_config("quick").replace(episodes=14, checkpoint_every=5)


def _same_logs(a, b) -> None:
    la, lb = read_log(a), read_log(b)
    cols = [c for c in la.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(la[cols], lb[cols])


def _same_policy(a, b) -> None:
    pa, pb = (SAC.load(d / "policy.zip").policy.state_dict() for d in (a, b))
    assert max((pa[k] - pb[k]).abs().max().item() for k in pa) == 0.0


@pytest.mark.slow  # trains on the landing env: the slow tier
def test_train_many_is_train_seed_by_seed(tmp_path, tiny_config):
    dirs = train_many(tiny_config, [3, 4], [tmp_path / "b3", tmp_path / "b4"], progress=False)
    assert dirs == [tmp_path / "b3", tmp_path / "b4"]
    for s, d in zip((3, 4), dirs):
        train(tiny_config, s, tmp_path / f"s{s}", progress=False)
        _same_logs(d, tmp_path / f"s{s}")
        _same_policy(d, tmp_path / f"s{s}")
        assert len(read_log(d)) == 14
        assert SACPolicy.load(d / "policy.zip").mean_action(np.array([0.3, 2.0, 0.5])).shape == (2,)
        prov = json.loads((d / "provenance.json").read_text())
        assert prov["seeds"] == [s] and prov["trainer"] == "batched_sac" and prov["batch_seeds"] == [3, 4]
    # the seeds ended at different env steps
    assert read_log(dirs[0])["total_steps"].iloc[-1] != read_log(dirs[1])["total_steps"].iloc[-1]
    # finished runs are skipped
    mtime = (dirs[0] / "policy.zip").stat().st_mtime_ns
    train_many(tiny_config, [3, 4], dirs, progress=False)
    assert (dirs[0] / "policy.zip").stat().st_mtime_ns == mtime


@pytest.mark.slow  # trains on the landing env: the slow tier
def test_runs_of_other_environments_batch_together_and_match_their_single_runs(tmp_path, tiny_config):
    """One config and episode count per seed: a paper run, a run without domain randomization
    (7 episodes) and an authors_gazebo run of the same seed, in one batch. Each is what train()
    writes for its own config, and its provenance names its own environment."""
    no_dr = tiny_config.replace(env={**tiny_config.env, "domain_randomization": False})
    authors = tiny_config.replace(preset="authors_gazebo")
    configs, episodes = [tiny_config, no_dr, authors], [None, 7, None]
    dirs = [tmp_path / n for n in ("paper", "no_dr", "authors")]
    train_many(configs, [3, 3, 3], dirs, episodes=episodes, progress=False)
    for cfg, n, d in zip(configs, episodes, dirs):
        ref = tmp_path / f"single_{d.name}"
        train(cfg, 3, ref, episodes=n, progress=False)
        _same_logs(d, ref)
        _same_policy(d, ref)
        prov = json.loads((d / "provenance.json").read_text())
        assert prov["config"]["preset"] == cfg.preset and prov["config"]["env"] == cfg.env
    assert [len(read_log(d)) for d in dirs] == [14, 7, 14]
    with pytest.raises(ConfigError, match="one per seed"):
        train_many(configs[:2], [3, 3, 3], [tmp_path / x for x in "abc"])
    with pytest.raises(ConfigError, match="one per seed"):
        train_many(tiny_config, [3, 4], [tmp_path / "a", tmp_path / "b"], episodes=[5])
    other = tiny_config.replace(sac={**tiny_config.sac, "gamma": 0.99})
    with pytest.raises(ConfigError, match="share their SAC settings"):
        train_many([tiny_config, other], [3, 4], [tmp_path / "a", tmp_path / "b"])


@pytest.mark.slow  # trains on the landing env: the slow tier
def test_an_interrupted_batched_run_resumes_every_seed(tmp_path, tiny_config):
    seeds, dirs = [1, 2], [tmp_path / "b1", tmp_path / "b2"]
    train_many(tiny_config, seeds, dirs, progress=False, stop_after=7)
    first = [read_log(d) for d in dirs]
    assert [len(f) for f in first] == [7, 7]
    assert not any((d / "policy.zip").exists() for d in dirs)
    train_many(tiny_config, seeds, dirs, progress=False)
    for d, f, s in zip(dirs, first, seeds):
        full = read_log(d)
        assert full["episode"].tolist() == list(range(1, 15))
        cols = [c for c in f.columns if c != "wall_s"]
        pd.testing.assert_frame_equal(full.iloc[:7][cols].reset_index(drop=True), f[cols])
        # and it is what train() does with the same interruption
        ref = tmp_path / f"s{s}"
        TrainingRun(tiny_config, s, ref, progress=False, stop_after=7).run()
        train(tiny_config, s, ref, progress=False)
        _same_logs(d, ref)
        _same_policy(d, ref)


@pytest.mark.slow  # trains on the landing env: the slow tier
def test_a_crash_loses_no_checkpointed_episode(tmp_path, tiny_config, monkeypatch):
    """A batched run killed at seed 2's 8th episode: every seed resumes from its last checkpoint."""
    seeds, dirs = [1, 2], [tmp_path / "b1", tmp_path / "b2"]
    real = TrainingRun.record_episode

    def crash(self, info, total_steps):
        if self.seed == 2 and self.episodes_done == 7:
            raise KeyboardInterrupt
        real(self, info, total_steps)

    with monkeypatch.context() as mp:
        mp.setattr(TrainingRun, "record_episode", crash)
        with pytest.raises(KeyboardInterrupt):
            train_many(tiny_config, seeds, dirs, progress=False)
    logged = [read_log(d) for d in dirs]
    assert len(logged[1]) == 5 and len(logged[0]) in (5, 10)  # their last checkpoints
    train_many(tiny_config, seeds, dirs, progress=False)
    uninterrupted = [tmp_path / "u1", tmp_path / "u2"]
    train_many(tiny_config, seeds, uninterrupted, progress=False)
    for d, u, x in zip(dirs, uninterrupted, logged):
        full = read_log(d)
        assert full["episode"].tolist() == list(range(1, 15))
        cols = [c for c in x.columns if c != "wall_s"]
        n = len(x)
        pd.testing.assert_frame_equal(full.iloc[:n][cols].reset_index(drop=True), x[cols])
        pd.testing.assert_frame_equal(read_log(u).iloc[:n][cols], x[cols])


def test_train_many_bad_input_is_named(tmp_path, tiny_config):
    with pytest.raises(ConfigError, match="one directory per seed"):
        train_many(tiny_config, [0, 1], [tmp_path / "a"])
    with pytest.raises(ConfigError, match="distinct"):
        train_many(tiny_config, [0, 1], [tmp_path / "a", tmp_path / "a"])
    with pytest.raises(ConfigError, match="seeds"):
        train_many(tiny_config, [], [])
    with pytest.raises(ConfigError, match="algo"):
        train_many(tiny_config.replace(algo="sac"), [0, 1], [tmp_path / "a", tmp_path / "b"])


def test_cli_trains_several_seeds_batched_or_not(tmp_path, capsys):
    args = ["train", "--config", "quick", "--episodes", "6", "--no-progress", "--seeds", "5", "6"]
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    assert main([*args, "--no-batch", "--out", str(tmp_path / "s")]) == 0
    for s in (5, 6):
        _same_logs(tmp_path / "b" / f"seed_{s}", tmp_path / "s" / f"seed_{s}")
        assert json.loads((tmp_path / "b" / f"seed_{s}" / "provenance.json").read_text())["trainer"] == "batched_sac"
    assert "seed 6: policy" in capsys.readouterr().out
    assert main(["train", "--seed", "1", "--seeds", "2", "3", "--out", str(tmp_path / "x")]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["train", "--seeds", "2", "2", "--out", str(tmp_path / "x")]) == 2
