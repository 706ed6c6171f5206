"""FastSAC computes SB3 SAC's update (to float32 rounding) and saves/loads as SB3 SAC.

The pinned numbers: from identical weights, Adam states, entropy coefficient and replay
buffer, and with the same NumPy/torch seeds (so the same minibatch indices, which is
asserted, and the same Gaussian noise), k = 5 gradient steps of ``SAC.train`` and
``FastSAC.train`` leave every actor, critic and target parameter, every Adam moment and
``log_ent_coef`` within ATOL = 1e-5 of each other (measured: about 3e-8).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch as th
from sac_reference import AUTHORS, TinyEnv, all_tensors, max_abs_diff
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure

from invland_lib.learn.fast_sac import FastSAC

ATOL = 1e-5
K_STEPS = 5


def _twin(sac: SAC, fresh_optimizers: bool, **kwargs) -> tuple[SAC, FastSAC]:
    """A SAC and a FastSAC with identical weights, optimizer state, log_ent_coef and buffer."""
    fast = FastSAC("MlpPolicy", TinyEnv(), seed=0, **kwargs)
    if fresh_optimizers:  # same weights, Adam at step 0
        ref = SAC("MlpPolicy", TinyEnv(), seed=0, **kwargs)
        ref.policy.load_state_dict(copy.deepcopy(sac.policy.state_dict()))
    else:
        ref = copy.deepcopy(sac)
    # deepcopy: get_parameters() hands out the optimizer's own state tensors
    fast.set_parameters(copy.deepcopy(ref.get_parameters()))
    if ref.log_ent_coef is not None:
        with th.no_grad():
            fast.log_ent_coef.copy_(ref.log_ent_coef)
    ref.replay_buffer = copy.deepcopy(sac.replay_buffer)
    fast.replay_buffer = copy.deepcopy(sac.replay_buffer)
    fast._n_updates = ref._n_updates
    for m in (ref, fast):
        m._current_progress_remaining = 0.5
        m.set_logger(configure(None, [""]))
    return ref, fast


def _train_recording_indices(model, monkeypatch, seed: int) -> list[np.ndarray]:
    """model.train(K_STEPS) from a fixed seed; returns the minibatch indices drawn.

    (SB3 also draws env indices with ``randint(0, n_envs=1)``, which returns zeros without
    touching the generator; FastSAC skips that call, so only ranges > 1 are recorded.)
    """
    drawn: list[np.ndarray] = []
    real = np.random.randint

    def recording_randint(low, high=None, *a, **k):
        out = real(low, high, *a, **k)
        if (high - low if high is not None else low) > 1:
            drawn.append(np.array(out))
        return out

    np.random.seed(seed)
    th.manual_seed(seed)
    with monkeypatch.context() as mp:
        mp.setattr(np.random, "randint", recording_randint)
        model.train(gradient_steps=K_STEPS, batch_size=model.batch_size)
    return drawn


@pytest.fixture(scope="module", autouse=True)
def _one_thread(one_torch_thread):
    """Every test here on one torch thread (conftest.one_torch_thread)."""


@pytest.fixture(scope="module")
def trained_sac(one_torch_thread) -> SAC:
    """Plain SB3 SAC after 300 env steps (200 updates): a non-trivial buffer and Adam state."""
    th.manual_seed(0)
    model = SAC("MlpPolicy", TinyEnv(), seed=0, **AUTHORS)
    model.learn(300)
    return model


@pytest.mark.parametrize("fresh_optimizers", [False, True], ids=["mid-training", "fresh-adam"])
def test_k_gradient_steps_match_sb3(trained_sac, monkeypatch, fresh_optimizers):
    ref, fast = _twin(trained_sac, fresh_optimizers, **AUTHORS)
    assert fast.fast_path_reason() is None
    before = all_tensors(ref)
    assert max_abs_diff(before, all_tensors(fast))[0] == 0.0

    idx_ref = _train_recording_indices(ref, monkeypatch, seed=123)
    idx_fast = _train_recording_indices(fast, monkeypatch, seed=123)
    assert len(idx_ref) == len(idx_fast) == K_STEPS  # one minibatch per step
    for a, b in zip(idx_ref, idx_fast, strict=True):
        np.testing.assert_array_equal(a, b)

    after_ref, after_fast = all_tensors(ref), all_tensors(fast)
    moved = max((after_ref[k] - before[k]).abs().max().item() for k in before if ".opt." not in k)
    assert moved > 1e-3  # the steps did something
    diff, where = max_abs_diff(after_ref, after_fast)
    assert diff < ATOL, f"{where} differs by {diff:.3g}"
    assert fast._n_updates == ref._n_updates
    for key in ("train/actor_loss", "train/critic_loss", "train/ent_coef", "train/ent_coef_loss"):
        assert fast.logger.name_to_value[key] == pytest.approx(ref.logger.name_to_value[key], rel=1e-4, abs=1e-6)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(ent_coef=0.1, policy_kwargs=dict(net_arch=[12, 12])),
        dict(policy_kwargs=dict(net_arch=[16, 8, 8], n_critics=3, activation_fn=th.nn.Tanh), tau=0.02),
    ],
    ids=["fixed-ent-coef", "3-critics-tanh"],
)
def test_k_gradient_steps_match_sb3_other_settings(monkeypatch, kwargs):
    kw = {**AUTHORS, **kwargs}
    sac = SAC("MlpPolicy", TinyEnv(), seed=1, learning_starts=100, **kw)
    sac.learn(200)
    ref, fast = _twin(sac, fresh_optimizers=False, **kw)
    assert fast.fast_path_reason() is None
    _train_recording_indices(ref, monkeypatch, seed=7)
    _train_recording_indices(fast, monkeypatch, seed=7)
    diff, where = max_abs_diff(all_tensors(ref), all_tensors(fast))
    assert diff < ATOL, f"{where} differs by {diff:.3g}"


def test_learn_matches_sb3_from_same_seed():
    """The whole loop (warm-up, exploration noise, storage, 50 updates) from one seed."""
    steps = 150
    ref = SAC("MlpPolicy", TinyEnv(), seed=5, **AUTHORS).learn(steps)
    fast = FastSAC("MlpPolicy", TinyEnv(), seed=5, **AUTHORS).learn(steps)
    rb_r, rb_f = ref.replay_buffer, fast.replay_buffer
    assert rb_f.pos == rb_r.pos == steps
    np.testing.assert_allclose(rb_f.actions[:steps], rb_r.actions[:steps], atol=ATOL)
    np.testing.assert_allclose(rb_f.observations[:steps], rb_r.observations[:steps], atol=ATOL)
    np.testing.assert_array_equal(rb_f.dones[:steps], rb_r.dones[:steps])
    assert fast._n_updates == ref._n_updates == steps - ref.learning_starts
    assert fast._episode_num == ref._episode_num
    diff, where = max_abs_diff(all_tensors(ref), all_tensors(fast))
    assert diff < ATOL, f"{where} differs by {diff:.3g}"
    # and FastSAC itself is bit-for-bit reproducible from a seed
    again = FastSAC("MlpPolicy", TinyEnv(), seed=5, **AUTHORS).learn(steps)
    assert max_abs_diff(all_tensors(fast), all_tensors(again))[0] == 0.0
    np.testing.assert_array_equal(again.replay_buffer.actions, rb_f.actions)


def test_save_load_round_trip(tmp_path):
    model = FastSAC("MlpPolicy", TinyEnv(), seed=2, **AUTHORS).learn(200)
    path = tmp_path / "fast_sac.zip"
    model.save(path)
    obs = np.random.default_rng(0).uniform(-1, 1, (64, 3)).astype(np.float32)
    want, _ = model.predict(obs, deterministic=True)
    th.manual_seed(9)
    want_sto, _ = model.predict(obs, deterministic=False)
    state = all_tensors(model)

    for cls in (SAC, FastSAC):
        loaded = cls.load(path, env=TinyEnv())
        assert type(loaded) is cls
        assert type(loaded.policy) is type(model.policy)  # a plain SB3 SACPolicy
        got, _ = loaded.predict(obs, deterministic=True)
        np.testing.assert_array_equal(got, want)
        th.manual_seed(9)
        got_sto, _ = loaded.predict(obs, deterministic=False)
        np.testing.assert_array_equal(got_sto, want_sto)
        assert max_abs_diff(state, all_tensors(loaded))[0] == 0.0  # weights, Adam state, log_ent_coef
        loaded.learn(20, reset_num_timesteps=False)  # and it trains on from there

    # an SB3-saved model loads into FastSAC and trains with the fast path
    sb3_path = tmp_path / "sac.zip"
    SAC("MlpPolicy", TinyEnv(), seed=3, **AUTHORS).learn(150).save(sb3_path)
    fast = FastSAC.load(sb3_path, env=TinyEnv())
    fast.learn(20, reset_num_timesteps=False)
    assert fast.fast_path_reason() is None


def test_unsupported_settings_fall_back_to_sb3():
    model = FastSAC("MlpPolicy", TinyEnv(), seed=0, use_sde=True, learning_starts=10, batch_size=16)
    assert model.fast_path_reason() is not None
    model.learn(30)
    assert model._n_updates == 20
