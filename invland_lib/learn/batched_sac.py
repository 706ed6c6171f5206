"""BatchedSAC: K independent FastSAC seeds trained in lockstep, one batched update per env step.

The networks of the authors' SAC are tiny ([12, 12], docs/reference.md §7), so one FastSAC
gradient step is almost all per-call overhead (a few dozen NumPy calls on 256 x 12 arrays).
``BatchedSAC`` keeps K seeds' actors, critics, target critics, entropy coefficients, Adam
moments and replay buffers stacked along a leading axis and runs each NumPy call once for
all K: the SAC kernel of :mod:`invland_lib.learn.sac_kernel`, which FastSAC runs with K = 1
(``np.matmul`` over ``(K, n, in) x (K, in, out)``; the critics of one seed are a further
axis). The environments are stepped one after the other in a plain loop (each seed its own
env, episode boundaries, counters and logs); the update is batched.

Exactness. Seed k of a batch computes what a single-seed :class:`FastSAC` run with that seed
computes, bit for bit (``tests/learn/test_batched_sac.py`` asserts a difference of exactly 0 in
every parameter and Adam moment, K = 1, 2, 5; ``train_many`` and ``train`` write the same
logs and policies):

* every member is a real FastSAC model (built, seeded and saved as usual); its parameters
  and Adam state are copied into the stacks and written back (``sync``) before anything
  reads the model (checkpoints, ``save``);
* FastSAC draws from NumPy's and torch's *global* generators; here each member owns a
  ``np.random.RandomState`` and a ``torch.Generator`` started from the global states right
  after the model was built (or re-seeded), :meth:`SeedStreams.from_global`, and makes the
  same calls on them in the same order: ``randint(0, n, size=batch)`` for the minibatch,
  ``normal_`` of shape (batch, act_dim) twice per update (action at s, action at s') and of
  shape (1, act_dim) per exploration step; warm-up actions come from the model's own
  ``action_space.sample()``;
* both run the one kernel, in which a seed's numbers never depend on K (see
  :mod:`invland_lib.learn.sac_kernel`); the per-seed Adam bias corrections (seeds may have
  taken different numbers of updates, e.g. after a resume) are computed per seed;
* the rollout mirrors SB3's ``DummyVecEnv`` + ``OffPolicyAlgorithm.collect_rollouts`` +
  ``_store_transition`` for one env: terminal observation stored as next observation,
  ``TimeLimit.truncated`` as timeout, float32 buffers, the same action scale/unscale round
  trip, train once ``num_timesteps > learning_starts``.

Members whose phase differs (one still in warm-up, one finished) are handled by rebuilding
the stacks over the members that currently act with the policy; this happens only when the
set changes. The replay buffers stay stacked over all K members; each member's SB3
``ReplayBuffer`` arrays are views into the stacks, so ``save_replay_buffer`` writes the
member's own buffer.

Supported: what FastSAC's fast path supports, with one env per model, ``train_freq`` of one
step, no action noise, a plain ``ReplayBuffer`` (not ``optimize_memory_usage``), and the
same hyper-parameters for every member. Anything else is a ``ValueError`` naming it.
The environment is stepped directly (the model's Monitor wrapper is bypassed, so infos carry
no ``"episode"`` entry), and SB3's logger is not fed (no ``train/*`` losses are computed).

Speed: the update's NumPy calls are made once for K seeds, but their arithmetic (the same
per-seed BLAS calls and elementwise work, which exactness requires) still grows with K, and
each seed's env step costs what it costs; ``benchmarks/bench_sac.py`` measures the result.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.type_aliases import TrainFrequencyUnit
from stable_baselines3.common.vec_env import DummyVecEnv

from invland_lib.learn.fast_sac import FastSAC
from invland_lib.learn.sac_kernel import SACKernel, StackedGroup

__all__ = ["BatchedSAC", "Member", "SeedStreams"]


@dataclass
class SeedStreams:
    """One seed's random streams: what FastSAC draws from NumPy's and torch's global generators."""

    np_rng: np.random.RandomState
    th_rng: th.Generator

    @classmethod
    def from_global(cls) -> SeedStreams:
        """Copies of the current global NumPy and torch (CPU) generator states.

        Call it right after building (or re-seeding) the model, where a single-seed run would
        start ``learn``: from there the member draws exactly what that run would draw.
        """
        rs = np.random.RandomState()
        rs.set_state(np.random.get_state())
        g = th.Generator()
        g.set_state(th.get_rng_state())
        return cls(rs, g)


@dataclass
class Member:
    """One seed of a batch: its FastSAC model, its random streams and its callbacks.

    :param model: a FastSAC model whose env is a one-env ``DummyVecEnv`` (SB3 wraps a plain env
        so); the innermost env below SB3's ``Monitor`` is stepped.
    :param streams: the model's random streams (:meth:`SeedStreams.from_global` right after the
        model was built or re-seeded).
    :param on_episode: called as ``on_episode(info, num_timesteps)`` when an episode ends, before
        the transition is stored (as an SB3 callback's ``on_step``); returning False stops this
        member without storing that transition or training on it.
    :param on_stop: called once when the member stops (after :meth:`BatchedSAC.sync`).
    :param reset: reset the env first (SB3 ``learn(reset_num_timesteps=True)``); False continues
        from ``model._last_obs`` when it has one (``reset_num_timesteps=False``).
    """

    model: FastSAC
    streams: SeedStreams
    on_episode: Callable[[dict[str, Any], int], bool] | None = None
    on_stop: Callable[[], None] | None = None
    reset: bool = True
    # filled in by BatchedSAC
    env: gym.Env | None = field(default=None, repr=False)
    active: bool = True


def _inner_env(model: FastSAC) -> gym.Env:
    venv = model.get_env()
    if not isinstance(venv, DummyVecEnv) or venv.num_envs != 1:
        raise ValueError("BatchedSAC: each model needs exactly one env (a one-env DummyVecEnv)")
    env = venv.envs[0]
    return env.env if isinstance(env, Monitor) else env


def _settings(model: FastSAC) -> dict[str, Any]:
    """What must agree between members (and what the batched path supports)."""
    if not isinstance(model, FastSAC):
        raise ValueError(f"BatchedSAC members must be FastSAC models, got {type(model).__name__}")
    reason = model.fast_path_reason()
    if reason is not None:
        raise ValueError(f"BatchedSAC needs FastSAC's fast path; this model cannot use it: {reason}")
    if model.action_noise is not None:
        raise ValueError("BatchedSAC: action_noise is not supported")
    tf = model.train_freq
    if tf.frequency != 1 or tf.unit != TrainFrequencyUnit.STEP:
        raise ValueError(f"BatchedSAC: train_freq must be one step, got {tf}")
    if model.gradient_steps == 0:
        raise ValueError("BatchedSAC: gradient_steps must not be 0")
    rb = model.replay_buffer
    if type(rb) is not ReplayBuffer or rb.optimize_memory_usage or rb.n_envs != 1:
        raise ValueError("BatchedSAC: the replay buffer must be a plain one-env ReplayBuffer")
    if model._vec_normalize_env is not None:
        raise ValueError("BatchedSAC: VecNormalize is not supported")
    lr = model.learning_rate
    if callable(lr):
        raise ValueError("BatchedSAC: learning_rate must be a constant, not a schedule")
    pol = model.policy
    shapes = tuple((n, tuple(p.shape)) for n, p in pol.named_parameters())
    return {
        "parameter shapes": shapes,
        "observation space": (model.observation_space.shape, model.observation_space.dtype),
        "action space": (tuple(model.action_space.low), tuple(model.action_space.high)),
        "learning_rate": float(lr),
        "buffer_size": rb.buffer_size,
        "handle_timeout_termination": rb.handle_timeout_termination,
        "batch_size": model.batch_size,
        "learning_starts": model.learning_starts,
        "gradient_steps": model.gradient_steps,
        "target_update_interval": model.target_update_interval,
        "gamma": model.gamma,
        "tau": model.tau,
        "ent_coef": "auto" if model.ent_coef_optimizer is not None else float(model.ent_coef_tensor),
        "target_entropy": float(model.target_entropy),
        "adam": tuple(
            (o.param_groups[0]["betas"], o.param_groups[0]["eps"])
            for o in [pol.actor.optimizer, pol.critic.optimizer]
            + ([model.ent_coef_optimizer] if model.ent_coef_optimizer is not None else [])
        ),
    }


class _Group(StackedGroup):
    """One parameter group of several members, copied into (K, size) stacks.

    Built from, and written back to, the members' FastSAC flat groups.
    """

    def __init__(self, flats: list, adam: bool):
        self.flats = flats
        self.p = np.concatenate([f.p for f in flats])
        self.adam = adam
        if adam:
            self.g = np.zeros_like(self.p)
            self.m = np.concatenate([f.m for f in flats])
            self.v = np.concatenate([f.v for f in flats])
            self.t = [f.t[0] for f in flats]
            grp = flats[0].optimizer.param_groups[0]
            self.beta1, self.beta2 = grp["betas"]
            self.eps = grp["eps"]
        self.block_offsets = flats[0].block_offsets

    def write_back(self, i: int) -> None:
        f = self.flats[i]
        f.p[0] = self.p[i]
        if self.adam:
            f.m[0] = self.m[i]
            f.v[0] = self.v[i]
            f.t[0] = self.t[i]
            f.steps[:] = self.t[i]


class _StackedKernel(SACKernel):
    """The SAC kernel over stacked copies of the parameters of the members ``rows``."""

    def __init__(self, members: list[Member], rows: list[int]):
        self.rows = rows
        self.idx = np.asarray(rows, dtype=np.int64)
        kerns = [members[i].model._kernel(full_check=True) for i in rows]
        if any(k is None for k in kerns):
            raise ValueError("BatchedSAC: a member lost FastSAC's fast path")
        k0 = kerns[0]
        ge = _Group([k.ge for k in kerns], adam=True) if k0.ge is not None else None
        super().__init__(
            k0.layout,
            _Group([k.ga for k in kerns], adam=True),
            _Group([k.gc for k in kerns], adam=True),
            _Group([k.gt for k in kerns], adam=False),
            ge,
            None if ge is not None else np.concatenate([k.fixed_alpha for k in kerns]),
        )

    def write_back(self, i: int | None = None) -> None:
        """Copy row ``i`` (all rows when None) into its member's FastSAC buffers."""
        for r in range(self.K) if i is None else [i]:
            for g in self.groups:
                g.write_back(r)


class BatchedSAC:
    """Train several FastSAC members in lockstep with one batched update per env step.

    ``learn(total_timesteps)`` runs until every member has stopped: reached
    ``total_timesteps`` (its own ``num_timesteps``; None for no limit) or been stopped by its
    ``on_episode`` callback. Afterwards (and inside callbacks, after :meth:`sync`) each
    member's model holds its current state and saves / loads as any FastSAC model.

    :param members: the seeds; hyper-parameters, spaces and network shapes must agree.
    :param record_indices: keep every minibatch's indices per member in ``indices[k]`` (tests).
    """

    def __init__(self, members: Sequence[Member], record_indices: bool = False):
        if not members:
            raise ValueError("BatchedSAC needs at least one member")
        self.members = list(members)
        ref = _settings(self.members[0].model)
        for i, mem in enumerate(self.members[1:], start=1):
            s = _settings(mem.model)
            bad = [k for k in ref if s[k] != ref[k]]
            if bad:
                raise ValueError(f"BatchedSAC: member {i} differs from member 0 in {', '.join(bad)}")
        self.K = K = len(self.members)
        m0 = self.members[0].model
        self.batch_size = int(m0.batch_size)
        self.learning_starts = int(m0.learning_starts)
        self.gradient_steps = int(m0.gradient_steps) if m0.gradient_steps > 0 else 1  # -1: one per env step
        self.target_update_interval = int(m0.target_update_interval)
        self.lr = float(m0.learning_rate)
        self.gamma, self.tau = float(m0.gamma), float(m0.tau)
        self.target_entropy = float(m0.target_entropy)
        self.policy = m0.policy  # for scale_action / unscale_action (same action space for all)
        self.act_dim = int(np.prod(m0.action_space.shape))
        self.record_indices = record_indices
        self.indices: list[list[np.ndarray]] = [[] for _ in range(K)]

        # ---- replay buffers: stacked over all members; each model's buffer views its slice
        size = self.size = int(m0.replay_buffer.buffer_size)
        D = self.obs_dim = int(np.prod(m0.observation_space.shape))
        A = self.act_dim
        self.OBS = np.zeros((K, size, D), dtype=m0.replay_buffer.observations.dtype)
        self.NOBS = np.zeros_like(self.OBS)
        self.ACT = np.zeros((K, size, A), dtype=m0.replay_buffer.actions.dtype)
        self.REW = np.zeros((K, size), dtype=np.float32)
        self.DONE = np.zeros((K, size), dtype=np.float32)
        self.TO = np.zeros((K, size), dtype=np.float32)
        self.pos = np.zeros(K, dtype=np.int64)
        self.full = np.zeros(K, dtype=bool)
        for k, mem in enumerate(self.members):
            rb = mem.model.replay_buffer
            n = size if rb.full else rb.pos
            for name, arr in (
                ("observations", self.OBS), ("next_observations", self.NOBS), ("actions", self.ACT),
                ("rewards", self.REW), ("dones", self.DONE), ("timeouts", self.TO),
            ):  # fmt: skip
                old = getattr(rb, name)
                arr[k, :n] = old[:n].reshape(arr[k, :n].shape)
                setattr(rb, name, arr[k].reshape(old.shape))
            self.pos[k], self.full[k] = rb.pos, rb.full
        self._flat = [a.reshape(K * size, -1) for a in (self.OBS, self.NOBS, self.ACT)] + [
            a.reshape(-1) for a in (self.REW, self.DONE, self.TO)
        ]

        # ---- envs, counters, current observations
        self.num_timesteps = np.array([int(m.model.num_timesteps) for m in self.members], dtype=np.int64)
        self.n_updates = [int(m.model._n_updates) for m in self.members]
        self.episode_num = [int(m.model._episode_num) for m in self.members]
        self.last_obs = np.zeros((K, D), dtype=self.OBS.dtype)
        for k, mem in enumerate(self.members):
            mem.env = _inner_env(mem.model)
            mem.active = True
            last = mem.model._last_obs
            if mem.reset or last is None:
                last = mem.model.get_env().reset()  # SB3's _setup_learn: seeds and options of env.seed()
            self.last_obs[k] = np.asarray(last).reshape(D)
        self.kernel: _StackedKernel | None = None
        self._noise1 = th.empty(0)

    # ------------------------------------------------------------------ state
    def _set_kernel(self, rows: list[int]) -> None:
        if self.kernel is not None and self.kernel.rows == rows:
            return
        if self.kernel is not None:
            self.kernel.write_back()
        self.kernel = _StackedKernel(self.members, rows) if rows else None

    def sync(self, k: int) -> FastSAC:
        """Write member ``k``'s current state into its model (parameters, Adam, counters, buffer)."""
        mem = self.members[k]
        m = mem.model
        if self.kernel is not None and k in self.kernel.rows:
            self.kernel.write_back(self.kernel.rows.index(k))
        m.num_timesteps = int(self.num_timesteps[k])
        m._n_updates = self.n_updates[k]
        m._episode_num = self.episode_num[k]
        m._last_obs = self.last_obs[k : k + 1].copy()
        m.replay_buffer.pos = int(self.pos[k])
        m.replay_buffer.full = bool(self.full[k])
        return m

    def sync_all(self) -> None:
        for k in range(self.K):
            self.sync(k)

    def _stop(self, k: int) -> None:
        mem = self.members[k]
        mem.active = False
        self.sync(k)
        if mem.on_stop is not None:
            mem.on_stop()

    # ------------------------------------------------------------------ the loop
    def _sample(self, kern: _StackedKernel):
        N = self.batch_size
        flat = np.empty((kern.K, N), dtype=np.int64)
        for r, k in enumerate(kern.rows):
            high = self.size if self.full[k] else int(self.pos[k])
            inds = self.members[k].streams.np_rng.randint(0, high, size=N)
            if self.record_indices:
                self.indices[k].append(inds.copy())
            flat[r] = inds
            flat[r] += k * self.size
        f = flat.reshape(-1)
        OBS, NOBS, ACT, REW, DONE, TO = self._flat
        Kr = kern.K
        obs = OBS.take(f, axis=0).reshape(Kr, N, -1)
        next_obs = NOBS.take(f, axis=0).reshape(Kr, N, -1)
        actions = ACT.take(f, axis=0).reshape(Kr, N, -1)
        dones = (DONE.take(f) * (1 - TO.take(f))).reshape(Kr, N, 1)
        rewards = REW.take(f).reshape(Kr, N, 1)
        return obs, actions, next_obs, dones, rewards

    def _train(self) -> None:
        kern = self.kernel
        if kern is None:
            return
        N, A = self.batch_size, self.act_dim
        for j in range(self.gradient_steps):
            batch = self._sample(kern)
            noise = th.empty((kern.K, 2, N, A), dtype=th.float32)
            for r, k in enumerate(kern.rows):
                g = self.members[k].streams.th_rng
                noise[r, 0].normal_(generator=g)
                noise[r, 1].normal_(generator=g)
            eps = noise.numpy()
            kern.gradient_step(
                batch, eps[:, 0], eps[:, 1], self.lr, self.target_entropy, self.gamma, self.tau,
                polyak=j % self.target_update_interval == 0,
            )  # fmt: skip
        for k in kern.rows:
            self.n_updates[k] += self.gradient_steps

    def learn(self, total_timesteps: int | None = None) -> BatchedSAC:
        """Step all active members until each has stopped (see the class docstring)."""
        K, ls, A = self.K, self.learning_starts, self.act_dim
        pol = self.policy
        limit = math.inf if total_timesteps is None else int(total_timesteps)
        for k, mem in enumerate(self.members):
            if mem.active and self.num_timesteps[k] >= limit:
                self._stop(k)
        while True:
            live = [k for k in range(K) if self.members[k].active]
            if not live:
                break
            # members acting with the policy (and training after this step); rebuilt on change
            self._set_kernel([k for k in live if self.num_timesteps[k] >= ls])
            kern = self.kernel
            unscaled = np.empty((K, A), dtype=np.float32)
            if kern is not None:
                noise = th.empty((kern.K, 1, A), dtype=th.float32)
                for r, k in enumerate(kern.rows):
                    noise[r].normal_(generator=self.members[k].streams.th_rng)
                squashed = kern.explore(self.last_obs[kern.idx][:, None], noise.numpy())[:, 0]
                unscaled[kern.idx] = pol.unscale_action(squashed)
            for k in live:
                if self.num_timesteps[k] < ls:
                    unscaled[k] = self.members[k].model.action_space.sample()
            buffer_actions = pol.scale_action(unscaled)
            actions = pol.unscale_action(buffer_actions)

            store, stopped = [], []
            next_obs = np.empty_like(self.last_obs)
            new_obs = np.empty_like(self.last_obs)
            rewards = np.zeros(K, dtype=np.float32)
            dones = np.zeros(K, dtype=np.float32)
            timeouts = np.zeros(K, dtype=np.float32)
            for k in live:
                mem = self.members[k]
                obs, reward, terminated, truncated, info = mem.env.step(actions[k])
                done = terminated or truncated
                self.num_timesteps[k] += 1
                rewards[k], dones[k], timeouts[k] = reward, done, truncated and not terminated
                next_obs[k] = obs
                if done:
                    info["TimeLimit.truncated"] = truncated and not terminated
                    info["terminal_observation"] = obs
                    obs, _ = mem.env.reset()
                new_obs[k] = obs
                keep_going = True
                if done and mem.on_episode is not None:
                    keep_going = bool(mem.on_episode(info, int(self.num_timesteps[k])))
                if not keep_going:
                    stopped.append(k)
                    continue
                store.append(k)
                if done:
                    self.episode_num[k] += 1
            if store:
                s = np.asarray(store)
                p = self.pos[s]
                self.OBS[s, p] = self.last_obs[s]
                self.NOBS[s, p] = next_obs[s]
                self.ACT[s, p] = buffer_actions[s]
                self.REW[s, p] = rewards[s]
                self.DONE[s, p] = dones[s]
                if self.members[s[0]].model.replay_buffer.handle_timeout_termination:
                    self.TO[s, p] = timeouts[s]
                self.last_obs[s] = new_obs[s]
                p += 1
                wrap = p == self.size
                self.full[s[wrap]] = True
                p[wrap] = 0
                self.pos[s] = p
            for k in stopped:
                self._stop(k)
            if stopped and kern is not None:
                self._set_kernel([k for k in kern.rows if self.members[k].active])
            if self.kernel is not None:
                self._train()  # every kernel member now has num_timesteps > learning_starts
            for k in store:
                if self.members[k].active and self.num_timesteps[k] >= limit:
                    self._stop(k)
        self._set_kernel([])
        return self
