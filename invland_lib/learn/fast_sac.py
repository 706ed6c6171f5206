"""FastSAC: Stable-Baselines3 SAC with the same update, computed with far less overhead.

``FastSAC`` is a drop-in subclass of :class:`stable_baselines3.SAC`. Constructor, ``learn``,
``predict``, ``save`` and ``load`` are SB3's. The policy is SB3's ``SACPolicy`` (no
subclass), so a file written by ``FastSAC.save`` loads with plain ``SAC.load`` too, and the
other way round.

What is the same as SB3 (the algorithm)
---------------------------------------
One gradient step per env step (``train_freq``, ``gradient_steps``, ``learning_starts``,
``batch_size`` are SB3's and are honoured as SB3 does). Each gradient step does the same
things in the same order:

* the same minibatch: ``np.random.randint`` is called exactly as ``ReplayBuffer.sample``
  calls it, so a given NumPy seed picks the same transitions;
* the same exploration and reparameterisation noise: the Gaussian noise is drawn from
  torch's global generator with the same calls and shapes as ``torch.distributions.Normal``;
* entropy coefficient: the same loss ``-(log_alpha * (log_pi + target_entropy)).mean()``
  and its own Adam step; ``alpha = exp(log_alpha)`` is taken *before* that step and used for
  the target and for the actor loss, as SB3 does;
* critic: clipped double-Q target ``r + (1 - done) * gamma * (min_k Q'_k(s', a') -
  alpha * log_pi(a'|s'))`` with ``a'`` sampled from the current actor, loss
  ``0.5 * sum_k mse(Q_k(s, a), target)``, one Adam step;
* actor: loss ``mean(alpha * log_pi(a~|s) - min_k Q_k(s, a~))`` with the *updated* critic
  and the ``a~, log_pi`` sampled once at the start of the step (as SB3); one Adam step;
  gradients flow into the actor only (SB3 also puts gradients into the critic here, but
  they are zeroed before they are ever used);
* Polyak update of the target critic, ``target = (1 - tau) * target + tau * critic``, under
  SB3's ``gradient_step % target_update_interval == 0`` rule;
* Adam with the optimizers' own hyper-parameters (lr from ``lr_schedule`` each call, betas,
  eps); its state lives in the torch optimizers' ``state`` (exp_avg, exp_avg_sq, step), so
  it is saved/loaded and SB3 can continue from it;
* the same logger keys and values (``train/*``) and the same rollout bookkeeping
  (callbacks, Monitor info buffer, ``_store_transition``, ``dump_logs``).

What differs (speed only)
-------------------------
* The update is hand-differentiated NumPy (float32) instead of torch autograd: the one SAC
  kernel of :mod:`invland_lib.learn.sac_kernel`, run with K = 1 seed (BatchedSAC runs it with
  K seeds). For 256x12 matrices the cost is per-call overhead, and a NumPy call costs a
  fraction of a torch op + autograd node + optimizer step. The two critics are evaluated as
  one stacked ``(n_critics, batch, features)`` matmul (same weights, same maths; SB3's
  separate modules are kept as views into the stacked arrays).
* All parameters, gradients and Adam moments of one optimizer live in one flat buffer; the
  SB3 modules' parameters and the torch optimizers' state tensors are *views* into these
  buffers (rebound automatically after ``load``/``set_parameters``), so Adam and Polyak are
  a handful of vector ops, and the SB3 objects always see the current values.
* Exploration actions during ``learn`` come from the same NumPy actor (no
  ``policy.predict`` / torch round trip); ``set_training_mode`` is only called when the
  mode would actually change (MLP policies have no dropout/batch-norm, so it is a no-op).
* ``torch.set_num_threads(torch_threads)`` (default 1) while ``learn`` runs; the previous
  setting is restored afterwards. On 2 cores, 2 torch threads made SB3 SAC *slower*.

Numerics: results agree with SB3 to float32 rounding (NumPy/OpenBLAS and torch/MKL sum in
different orders, and torch's Adam uses fused multiply-adds), not bit for bit. Over a long
run, as for any two float implementations, trajectories eventually diverge; the learning
algorithm is the same. Against itself FastSAC is exact: one seed gives the same bits run
after run on one machine, and the same bits as that seed in a BatchedSAC batch
(``tests/learn/test_batched_sac.py``, tolerance 0); ``tests/learn/test_sac_kernel.py`` pins the bits
against a record made on this machine.

Supported fast path: CPU, ``Box`` observations (not images) and actions, ``MlpPolicy`` with
``Linear`` + ``ReLU``/``Tanh`` layers, no gSDE, Adam without weight decay/amsgrad. Anything
else (or ``fast_train=False`` / ``fast_collect=False``) silently uses SB3's own code, so
FastSAC is always at least SB3. ``FastSAC.fast_path_reason()`` says why the fast path is off.

Equivalence is tested in ``tests/learn/test_fast_sac.py``: SAC and FastSAC start from identical
weights, optimizer states and replay buffer, are given the same NumPy/torch seeds (hence the
same minibatch indices and noise), run k gradient steps, and all actor, critic and target
parameters, Adam moments and ``log_ent_coef`` must agree within 1e-5 (they agree to ~1e-7);
a save -> ``SAC.load`` / ``FastSAC.load`` round trip must give identical predictions.
``benchmarks/bench_sac.py`` measures the speed. On this 2-core machine, authors' settings
([12, 12], batch 256, one update per env step): SB3 SAC about 140-240 env steps/s (its
``train`` about 3.5-7 ms), FastSAC about 650-1000 (``train`` about 0.5-0.7 ms), i.e. 4-5x;
the spread is other load on the machine.
"""

from __future__ import annotations

import contextlib
import copy
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import RolloutReturn, TrainFreq, TrainFrequencyUnit
from stable_baselines3.common.utils import should_collect_more_steps
from stable_baselines3.common.vec_env import VecEnv
from torch import nn

from invland_lib.learn.sac_kernel import Layout, SACKernel, StackedGroup

__all__ = ["FastSAC"]

_F32 = np.float32
_ACTIVATIONS = {nn.ReLU: "relu", nn.Tanh: "tanh"}


@contextlib.contextmanager
def _torch_threads(n: int | None):
    if n is None or n == th.get_num_threads():
        yield
        return
    old = th.get_num_threads()
    th.set_num_threads(n)
    try:
        yield
    finally:
        th.set_num_threads(old)


def _mlp_layers(seq: nn.Sequential, last_has_act: bool) -> list[tuple[nn.Linear, str | None]] | None:
    """[(Linear, activation name or None)] for a Sequential of Linear/activation, else None."""
    mods = list(seq)
    out: list[tuple[nn.Linear, str | None]] = []
    i = 0
    while i < len(mods):
        lin = mods[i]
        if type(lin) is not nn.Linear or lin.bias is None:
            return None
        act = None
        if i + 1 < len(mods):
            act = _ACTIVATIONS.get(type(mods[i + 1]))
            if act is None:
                return None
            i += 2
        else:
            i += 1
        out.append((lin, act))
    if out:
        if last_has_act and out[-1][1] is None:
            return None
        if not last_has_act and out[-1][1] is not None:
            return None
        if any(a is None for _, a in out[:-1]):
            return None
    elif not last_has_act:
        return None
    return out


def _adam_supported(opt: th.optim.Optimizer) -> bool:
    if type(opt) is not th.optim.Adam or len(opt.param_groups) != 1:
        return False
    g = opt.param_groups[0]
    return not (
        g.get("weight_decay", 0) != 0
        or g.get("amsgrad", False)
        or g.get("maximize", False)
        or g.get("capturable", False)
        or g.get("differentiable", False)
        or g.get("decoupled_weight_decay", False)
        or isinstance(g.get("lr"), th.Tensor)
    )


def unsupported_reason(model: SAC) -> str | None:
    """Why the NumPy kernel cannot run this model (None when it can)."""
    if model.device.type != "cpu":
        return "device is not CPU"
    if not isinstance(model.observation_space, spaces.Box) or is_image_space(model.observation_space):
        return "observation space is not a non-image Box"
    if not isinstance(model.action_space, spaces.Box):
        return "action space is not a Box"
    if model.use_sde:
        return "gSDE is not supported"
    pol = model.policy
    for name in ("actor", "critic", "critic_target"):
        if type(getattr(pol, name).features_extractor) is not FlattenExtractor:
            return f"{name} features extractor is not FlattenExtractor"
    actor = pol.actor
    if _mlp_layers(actor.latent_pi, last_has_act=True) is None:
        return "actor latent_pi is not Linear+ReLU/Tanh"
    if type(actor.mu) is not nn.Linear or type(actor.log_std) is not nn.Linear:
        return "actor heads are not Linear"
    if actor.mu.bias is None or actor.log_std.bias is None:
        return "actor heads have no bias"
    for name in ("critic", "critic_target"):
        nets = getattr(pol, name).q_networks
        layers = [_mlp_layers(q, last_has_act=False) for q in nets]
        if any(lay is None for lay in layers):
            return f"{name} q-networks are not Linear+ReLU/Tanh"
        shapes = {tuple((lin.weight.shape, act) for lin, act in lay) for lay in layers}  # type: ignore[union-attr]
        if len(shapes) != 1:
            return f"{name} q-networks differ in shape"
    opts = [actor.optimizer, pol.critic.optimizer]
    if model.ent_coef_optimizer is not None:
        opts.append(model.ent_coef_optimizer)
    if not all(_adam_supported(o) for o in opts):
        return "optimizer is not plain Adam"
    owned = [
        list(actor.latent_pi.parameters()) + list(actor.mu.parameters()) + list(actor.log_std.parameters()),
        [p for q in pol.critic.q_networks for p in q.parameters()],
    ]
    if model.ent_coef_optimizer is not None:
        owned.append([model.log_ent_coef])
    for opt, params in zip(opts, owned):
        if {id(p) for p in opt.param_groups[0]["params"]} != {id(p) for p in params}:
            return "an optimizer does not hold exactly its network's parameters"
    if any(p.dtype != th.float32 for p in pol.parameters()):
        return "parameters are not float32"
    return None


class _FlatGroup(StackedGroup):
    """One optimizer's parameters laid out back to back in one float32 buffer (plus grad and
    Adam moments): a :class:`StackedGroup` of K = 1 whose arrays are the SB3 model's own storage.

    ``blocks`` is a list of parameter lists; the parameters of one block are contiguous,
    in order, so a block can be viewed as one stacked array.
    """

    def __init__(self, blocks: list[list[th.Tensor]], optimizer: th.optim.Optimizer | None):
        self.params = [p for blk in blocks for p in blk]
        self.offsets: list[int] = []
        self.block_offsets: list[int] = []
        off = 0
        for blk in blocks:
            self.block_offsets.append(off)
            for p in blk:
                self.offsets.append(off)
                off += p.numel()
        self.size = off
        self.p_t = th.empty(off, dtype=th.float32)
        self.p = self.p_t.numpy().reshape(1, off)
        self.optimizer = optimizer
        # copy current values, then make the parameters views of the buffer
        with th.no_grad():
            for p, o in zip(self.params, self.offsets):
                self.p_t[o : o + p.numel()].copy_(p.detach().reshape(-1))
        for p, o in zip(self.params, self.offsets):
            p.data = self.p_t[o : o + p.numel()].view(p.shape)
        self.ptrs = [p.data_ptr() for p in self.params]
        if optimizer is None:
            return
        self.g = np.zeros((1, off), dtype=_F32)
        self.m_t = th.zeros(off, dtype=th.float32)
        self.v_t = th.zeros(off, dtype=th.float32)
        self.steps_t = th.zeros(len(self.params), dtype=th.float32)
        self.m, self.v = self.m_t.numpy().reshape(1, off), self.v_t.numpy().reshape(1, off)
        self.steps = self.steps_t.numpy()
        step_vals = set()
        for p, o in zip(self.params, self.offsets):
            st = optimizer.state.get(p)
            n = p.numel()
            if st:
                self.m_t[o : o + n].copy_(st["exp_avg"].detach().reshape(-1))
                self.v_t[o : o + n].copy_(st["exp_avg_sq"].detach().reshape(-1))
                step_vals.add(float(st["step"]))
            else:
                step_vals.add(0.0)
        if len(step_vals) != 1:
            raise ValueError("parameters of one optimizer have different Adam step counts")
        self.t = [int(step_vals.pop())]
        self.steps[:] = self.t[0]
        for i, (p, o) in enumerate(zip(self.params, self.offsets)):
            n = p.numel()
            optimizer.state[p] = {
                "step": self.steps_t[i],
                "exp_avg": self.m_t[o : o + n].view(p.shape),
                "exp_avg_sq": self.v_t[o : o + n].view(p.shape),
            }
        self.sentinel = (self.params[0], optimizer.state[self.params[0]]["exp_avg"])

    # the optimizer's hyper-parameters, read at each step as torch does
    @property
    def beta1(self) -> float:  # type: ignore[override]
        return self.optimizer.param_groups[0]["betas"][0]  # type: ignore[union-attr]

    @property
    def beta2(self) -> float:  # type: ignore[override]
        return self.optimizer.param_groups[0]["betas"][1]  # type: ignore[union-attr]

    @property
    def eps(self) -> float:  # type: ignore[override]
        return self.optimizer.param_groups[0]["eps"]  # type: ignore[union-attr]

    def bound(self, full: bool = False) -> bool:
        params = self.params if full else self.params[:1]
        if any(p.data_ptr() != ptr for p, ptr in zip(params, self.ptrs)):
            return False
        if self.optimizer is not None:
            p0, m0 = self.sentinel
            st = self.optimizer.state.get(p0)
            if st is None or st.get("exp_avg") is not m0:
                return False
            if full and any(self.optimizer.state.get(p, {}).get("step") is None for p in self.params):
                return False
        return True

    def adam_step(self, lr: float) -> None:
        self.steps += 1  # the torch optimizer's own step counters (saved with the model)
        super().adam_step(lr)


class _SB3Binding:
    """The SB3 model's parameters bound as a K = 1 :class:`SACKernel`, with SB3's minibatch
    sampling and torch's noise draws."""

    def __init__(self, model: SAC):
        self.model = model
        pol = model.policy
        actor, critic, target = pol.actor, pol.critic, pol.critic_target
        self.obs_dim = int(np.prod(model.observation_space.shape))
        self.act_dim = int(np.prod(model.action_space.shape))

        # ---- actor: latent layers, then [mu; log_std] stacked as one head
        a_layers = _mlp_layers(actor.latent_pi, last_has_act=True) or []
        blocks: list[list[th.Tensor]] = []
        for lin, _ in a_layers:
            blocks += [[lin.weight], [lin.bias]]
        blocks += [[actor.mu.weight, actor.log_std.weight], [actor.mu.bias, actor.log_std.bias]]
        self.ga = _FlatGroup(blocks, actor.optimizer)

        # ---- critic and target: layer l of all q-networks stacked as (n_critics, out, in)
        def critic_blocks(c: nn.Module) -> tuple[list[list[th.Tensor]], list]:
            nets = [_mlp_layers(q, last_has_act=False) for q in c.q_networks]
            blks: list[list[th.Tensor]] = []
            for layer in zip(*nets):
                blks += [[lin.weight for lin, _ in layer], [lin.bias for lin, _ in layer]]
            return blks, nets[0]  # type: ignore[return-value]

        c_blocks, c_proto = critic_blocks(critic)
        t_blocks, _ = critic_blocks(target)
        self.gc = _FlatGroup(c_blocks, critic.optimizer)
        self.gt = _FlatGroup(t_blocks, None)

        # ---- entropy coefficient
        self.ge: _FlatGroup | None = None
        self.fixed_alpha: np.ndarray | None = None
        if model.ent_coef_optimizer is not None:
            self.ge = _FlatGroup([[model.log_ent_coef]], model.ent_coef_optimizer)
        else:
            self.fixed_alpha = np.asarray(model.ent_coef_tensor.detach().cpu().numpy(), dtype=_F32).reshape(1, 1)
        self.groups = [g for g in (self.ga, self.gc, self.gt, self.ge) if g is not None]

        self.layout = Layout(
            obs_dim=self.obs_dim,
            act_dim=self.act_dim,
            act_eps=_F32(actor.action_dist.epsilon),
            actor=tuple((lin.out_features, lin.in_features, act) for lin, act in a_layers),
            head_in=actor.mu.in_features,
            critic=tuple((lin.out_features, lin.in_features, act) for lin, act in c_proto),
            n_critics=len(critic.q_networks),
        )
        self.maths = SACKernel(self.layout, self.ga, self.gc, self.gt, self.ge, self.fixed_alpha)
        self._rb_cache: tuple[Any, ...] | None = None

    def bound(self, full: bool = False) -> bool:
        return all(g.bound(full) for g in self.groups)

    def noise(self, n: int) -> np.ndarray:
        """Normal(mean, std).rsample()'s standard normal noise, from torch's global generator as torch draws it."""
        return th.empty((n, self.act_dim), dtype=th.float32).normal_().numpy()

    # ------------------------------------------------------------------ data
    def sample(self, batch_size: int):
        m = self.model
        rb = m.replay_buffer
        if type(rb) is ReplayBuffer and m._vec_normalize_env is None:
            # ReplayBuffer.sample / _get_samples, same RNG calls, direct indexing
            n_envs, size = rb.n_envs, rb.buffer_size
            if rb.optimize_memory_usage:
                if rb.full:
                    inds = (np.random.randint(1, size, size=batch_size) + rb.pos) % size
                else:
                    inds = np.random.randint(0, rb.pos, size=batch_size)
            else:
                inds = np.random.randint(0, size if rb.full else rb.pos, size=batch_size)
            if n_envs > 1:
                env_inds = np.random.randint(0, high=n_envs, size=(len(inds),))
                flat = inds * n_envs + env_inds
            else:  # randint(0, 1, ...) returns zeros without consuming the generator
                env_inds, flat = None, inds
            key = (id(rb), id(rb.observations), id(rb.actions))
            if self._rb_cache is None or self._rb_cache[0] != key:
                OBS = rb.observations.reshape(size * n_envs, -1)
                NO = None if rb.optimize_memory_usage else rb.next_observations.reshape(size * n_envs, -1)
                self._rb_cache = (
                    key, OBS, NO, rb.actions.reshape(size * n_envs, -1), rb.rewards.reshape(-1),
                    rb.dones.reshape(-1), rb.timeouts.reshape(-1),
                )  # fmt: skip
            _, OBS, NO, ACT, REW, DONE, TO = self._rb_cache
            obs = OBS.take(flat, axis=0)
            if NO is None:
                nflat = (inds + 1) % size if env_inds is None else ((inds + 1) % size) * n_envs + env_inds
                next_obs = OBS.take(nflat, axis=0)
            else:
                next_obs = NO.take(flat, axis=0)
            actions = ACT.take(flat, axis=0)
            dones = (DONE.take(flat) * (1 - TO.take(flat))).reshape(-1, 1)
            rewards = REW.take(flat).reshape(-1, 1)
            discounts: Any = m.gamma
        else:  # any other buffer: its own sample(), then NumPy
            data = rb.sample(batch_size, env=m._vec_normalize_env)  # type: ignore[union-attr]
            obs, actions, next_obs = (
                t.cpu().numpy() for t in (data.observations, data.actions, data.next_observations)
            )
            dones, rewards = data.dones.cpu().numpy(), data.rewards.cpu().numpy()
            obs, next_obs = obs.reshape(obs.shape[0], -1), next_obs.reshape(next_obs.shape[0], -1)
            discounts = m.gamma if data.discounts is None else data.discounts.cpu().numpy().astype(_F32)
        f = _F32
        return (
            obs.astype(f, copy=False), actions.astype(f, copy=False), next_obs.astype(f, copy=False),
            dones.astype(f, copy=False), rewards.astype(f, copy=False), discounts,
        )  # fmt: skip

    # ------------------------------------------------------------------ one SAC step
    def gradient_step(self, batch_size: int, lr: float, polyak: bool) -> tuple[float, float, float, float | None]:
        """One SAC update (K = 1); returns (ent_coef, critic_loss, actor_loss, ent_coef_loss)."""
        m = self.model
        obs, actions, next_obs, dones, rewards, discounts = self.sample(batch_size)
        N = obs.shape[0]
        # the noise of the actions at s, then at s' (the order SB3's train draws them in)
        eps1, eps2 = self.noise(N), self.noise(N)
        gamma = discounts.reshape(1, N, 1) if isinstance(discounts, np.ndarray) else discounts
        (out,) = self.maths.gradient_step(  # type: ignore[misc]
            tuple(x[None] for x in (obs, actions, next_obs, dones, rewards)), eps1[None], eps2[None], lr,
            m.target_entropy, gamma, m.tau, polyak, losses=True,
        )  # fmt: skip
        return out.ent_coef, out.critic_loss, out.actor_loss, out.ent_coef_loss

    # ------------------------------------------------------------------ acting
    def explore(self, obs: np.ndarray) -> np.ndarray:
        """``policy.predict(obs, deterministic=False)`` before unscaling: squashed actions."""
        x = np.asarray(obs).reshape(len(obs), -1).astype(_F32, copy=False)
        return self.maths.explore(x[None], self.noise(x.shape[0])[None])[0]


class FastSAC(SAC):
    """SB3 SAC with a much cheaper (same-maths) gradient step and rollout loop.

    Extra keyword arguments (all optional; everything else is ``SAC``'s):

    :param torch_threads: torch intra-op threads while ``learn`` runs (restored afterwards);
        ``None`` leaves torch alone. Default 1 (fastest for small networks here).
    :param fast_train: use the NumPy gradient step (else SB3's ``train``).
    :param fast_collect: use the NumPy actor for exploration actions during ``learn``.

    See the module docstring for what is and is not identical to SB3.
    """

    def __init__(
        self,
        *args: Any,
        torch_threads: int | None = 1,
        fast_train: bool = True,
        fast_collect: bool = True,
        **kwargs: Any,
    ):
        self.torch_threads = torch_threads
        self.fast_train = fast_train
        self.fast_collect = fast_collect
        self._fast_kernel: _SB3Binding | None = None
        self._fast_reason: str | None = "not set up"
        super().__init__(*args, **kwargs)

    # ---------------------------------------------------------------- set-up / binding
    def _setup_model(self) -> None:
        super()._setup_model()
        self._fast_kernel = None
        self._fast_reason = unsupported_reason(self)

    def _excluded_save_params(self) -> list[str]:
        return super()._excluded_save_params() + ["_fast_kernel", "_fast_reason"]  # noqa: RUF005

    def fast_path_reason(self) -> str | None:
        """None if the NumPy fast path is usable, else the reason it is not."""
        return self._fast_reason

    def _kernel(self, full_check: bool = False) -> _SB3Binding | None:
        if getattr(self, "_fast_reason", "x") is not None:
            return None
        k = self._fast_kernel
        if k is None or not k.bound(full_check):
            # (re)bind: copies the current parameter / optimizer values into flat buffers
            self._fast_reason = unsupported_reason(self)
            if self._fast_reason is not None:
                self._fast_kernel = None
                return None
            try:
                k = self._fast_kernel = _SB3Binding(self)
            except ValueError as e:  # e.g. Adam step counts differ between parameters
                self._fast_kernel, self._fast_reason = None, str(e)
                return None
        return k

    def set_parameters(self, *args: Any, **kwargs: Any) -> None:
        super().set_parameters(*args, **kwargs)
        self._fast_kernel = None  # rebinds lazily from the loaded values

    def __deepcopy__(self, memo: dict) -> FastSAC:
        # the kernel holds NumPy views of torch storage: do not copy it, rebuild it lazily
        cls = self.__class__
        new = cls.__new__(cls)
        memo[id(self)] = new
        for k, v in self.__dict__.items():
            setattr(new, k, None if k == "_fast_kernel" else copy.deepcopy(v, memo))
        return new

    # ---------------------------------------------------------------- learning
    def learn(self, total_timesteps: int, callback: Any = None, log_interval: int = 4, tb_log_name: str = "SAC",
              reset_num_timesteps: bool = True, progress_bar: bool = False) -> FastSAC:  # fmt: skip
        with _torch_threads(self.torch_threads):
            if self.fast_train or self.fast_collect:
                self._kernel(full_check=True)
            return super().learn(
                total_timesteps=total_timesteps,
                callback=callback,
                log_interval=log_interval,
                tb_log_name=tb_log_name,
                reset_num_timesteps=reset_num_timesteps,
                progress_bar=progress_bar,
            )

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        k = self._kernel() if self.fast_train else None
        if k is None:
            return super().train(gradient_steps, batch_size)
        # (no policy.set_training_mode(True): MLP-only fast path, the mode changes nothing)
        lr = self.lr_schedule(self._current_progress_remaining)
        self.logger.record("train/learning_rate", lr)
        opts = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            opts.append(self.ent_coef_optimizer)
        for opt in opts:
            for group in opt.param_groups:
                group["lr"] = lr

        ent_coef_losses, ent_coefs, actor_losses, critic_losses = [], [], [], []
        for gradient_step in range(gradient_steps):
            alpha, critic_loss, actor_loss, ent_loss = k.gradient_step(
                batch_size, lr, polyak=gradient_step % self.target_update_interval == 0
            )
            ent_coefs.append(alpha)
            critic_losses.append(critic_loss)
            actor_losses.append(actor_loss)
            if ent_loss is not None:
                ent_coef_losses.append(ent_loss)

        self._n_updates += gradient_steps
        rec = self.logger.record
        rec("train/n_updates", self._n_updates, exclude="tensorboard")
        # np.mean of a single float is np.float64(x): skip the reduction in the common case
        mean = (lambda xs: np.float64(xs[0])) if gradient_steps == 1 else np.mean
        rec("train/ent_coef", mean(ent_coefs))
        rec("train/actor_loss", mean(actor_losses))
        rec("train/critic_loss", mean(critic_losses))
        if ent_coef_losses:
            rec("train/ent_coef_loss", mean(ent_coef_losses))

    # ---------------------------------------------------------------- acting
    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        k = self._kernel() if self.fast_collect else None
        warmup = self.num_timesteps < learning_starts and not (self.use_sde and self.use_sde_at_warmup)
        if k is None or warmup or isinstance(self._last_obs, dict):
            return super()._sample_action(learning_starts, action_noise, n_envs)
        # == SB3: unscaled_action, _ = self.predict(self._last_obs, deterministic=False)
        squashed = k.explore(self._last_obs)  # type: ignore[arg-type]
        unscaled_action = self.policy.unscale_action(squashed.reshape((-1, *self.action_space.shape)))
        # == SB3 from here on
        scaled_action = self.policy.scale_action(unscaled_action)
        if action_noise is not None:
            scaled_action = np.clip(scaled_action + action_noise(), -1, 1)
        buffer_action = scaled_action
        action = self.policy.unscale_action(scaled_action)
        return action, buffer_action

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        train_freq: TrainFreq,
        replay_buffer: ReplayBuffer,
        action_noise: ActionNoise | None = None,
        learning_starts: int = 0,
        log_interval: int | None = None,
    ) -> RolloutReturn:
        """SB3's ``OffPolicyAlgorithm.collect_rollouts``, with ``set_training_mode(False)``
        only when the policy is not already in eval mode (the rest is the same code)."""
        if not (self.fast_collect and self._kernel() is not None):
            return super().collect_rollouts(
                env, callback, train_freq, replay_buffer, action_noise, learning_starts, log_interval
            )
        if self.policy.training:
            self.policy.set_training_mode(False)

        num_collected_steps, num_collected_episodes = 0, 0

        assert isinstance(env, VecEnv), "You must pass a VecEnv"
        assert train_freq.frequency > 0, "Should at least collect one step or episode."

        if env.num_envs > 1:
            assert train_freq.unit == TrainFrequencyUnit.STEP, "You must use only one env when doing episodic training."

        callback.on_rollout_start()
        continue_training = True
        while should_collect_more_steps(train_freq, num_collected_steps, num_collected_episodes):
            # Select action randomly or according to policy
            actions, buffer_actions = self._sample_action(learning_starts, action_noise, env.num_envs)

            # Rescale and perform action
            new_obs, rewards, dones, infos = env.step(actions)

            self.num_timesteps += env.num_envs
            num_collected_steps += 1

            # Give access to local variables
            callback.update_locals(locals())
            # Only stop training if return value is False, not when it is None.
            if not callback.on_step():
                return RolloutReturn(
                    num_collected_steps * env.num_envs, num_collected_episodes, continue_training=False
                )

            # Retrieve reward and episode length if using Monitor wrapper
            self._update_info_buffer(infos, dones)

            # Store data in replay buffer (normalized action and unnormalized observation)
            self._store_transition(replay_buffer, buffer_actions, new_obs, rewards, dones, infos)  # type: ignore[arg-type]

            self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)

            self._on_step()

            for idx, done in enumerate(dones):
                if done:
                    # Update stats
                    num_collected_episodes += 1
                    self._episode_num += 1

                    if action_noise is not None:
                        kwargs = dict(indices=[idx]) if env.num_envs > 1 else {}
                        action_noise.reset(**kwargs)

                    # Log training infos
                    if log_interval is not None and self._episode_num % log_interval == 0:
                        self.dump_logs()
        callback.on_rollout_end()

        return RolloutReturn(num_collected_steps * env.num_envs, num_collected_episodes, continue_training)
