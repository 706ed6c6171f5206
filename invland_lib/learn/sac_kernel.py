"""The one hand-differentiated SAC update, for K >= 1 independent seeds stacked on a leading axis.

:class:`~invland_lib.learn.fast_sac.FastSAC` runs it with K = 1 over views of its SB3 model's
parameters; :class:`~invland_lib.learn.batched_sac.BatchedSAC` with K seeds over stacked
copies. What the update computes (SB3's SAC step, term by term) is described in
:mod:`invland_lib.learn.fast_sac`.

Every array carries the seed axis first: parameters ``(K, out, in)``, the critics of one seed
a second axis ``(K, n_critics, out, in)``, minibatches ``(K, N, features)``. Each NumPy call
is made once for all K seeds; ``np.matmul`` over stacked operands makes, for every seed, the
BLAS call an unstacked product would make, elementwise maths is elementwise and the
reductions run over one seed's own contiguous values, so seed k computes the same bits
whatever K is (``tests/learn/test_batched_sac.py`` pins this, K = 1, 2, 5).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Layout", "Losses", "SACKernel", "StackedGroup"]

_F32 = np.float32
_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
_LOG_STD_MIN, _LOG_STD_MAX = -20.0, 2.0  # stable_baselines3.sac.policies


def _act_fwd(z: np.ndarray, act: str) -> None:
    if act == "relu":
        np.maximum(z, 0, out=z)
    else:
        np.tanh(z, out=z)


def _act_bwd(dh: np.ndarray, h: np.ndarray, act: str) -> np.ndarray:
    if act == "relu":
        return dh * (h > 0)
    return dh * (1 - h * h)


def _sum_last(x: np.ndarray) -> np.ndarray:
    """``x.sum(axis=-1)``; for a short last axis (the action's) added left to right.

    Below 8 terms NumPy adds left to right too, so the bits are the same; over an axis of 2
    the loop is about ten times faster than the reduction machinery.
    """
    if x.shape[-1] >= 8:  # NumPy's pairwise summation unrolls from 8 terms on
        return x.sum(axis=-1)
    out = x[..., 0].copy()
    for j in range(1, x.shape[-1]):
        out += x[..., j]
    return out


class StackedGroup:
    """One parameter group (actor / critic / target / log_ent_coef) of K seeds, back to back.

    ``p`` (and, with Adam, ``g``, ``m``, ``v``) are (K, size) float32 arrays; ``t`` holds the
    seeds' Adam step counts (a list: seeds may have taken different numbers of updates, e.g.
    after a resume). ``block_offsets`` are where the blocks (one stacked array each) start.
    Subclasses fill these in (views of a model's buffers, or stacked copies).
    """

    p: np.ndarray
    g: np.ndarray
    m: np.ndarray
    v: np.ndarray
    t: list[int]
    beta1: float
    beta2: float
    eps: float
    block_offsets: list[int]

    def view(self, arr: np.ndarray, block: int, shape: tuple[int, ...]) -> np.ndarray:
        """Block ``block`` of ``arr`` (one of p, g, m, v) as a (K, *shape) view."""
        o = self.block_offsets[block]
        n = int(np.prod(shape))
        out = arr[:, o : o + n].reshape((arr.shape[0], *shape))
        assert np.shares_memory(out, arr)  # a view: gradients written into it land in the buffer
        return out

    def adam_step(self, lr: float) -> None:
        """torch.optim.Adam (single-tensor, non-capturable) on every seed's buffer at once."""
        beta1, beta2, eps = self.beta1, self.beta2, self.eps
        g, m, v = self.g, self.m, self.v
        self.t = [t + 1 for t in self.t]
        t0 = self.t[0]
        # torch's step size and bias correction, in double precision, then rounded to float32
        if all(t == t0 for t in self.t):
            step: np.ndarray | np.float32 = _F32(-(lr / (1 - beta1**t0)))
            bc2: np.ndarray | np.float32 = _F32((1 - beta2**t0) ** 0.5)
        else:
            step = np.array([-(lr / (1 - beta1 ** float(t))) for t in self.t], dtype=_F32).reshape(-1, 1)
            bc2 = np.array([(1 - beta2 ** float(t)) ** 0.5 for t in self.t], dtype=_F32).reshape(-1, 1)
        # exp_avg.lerp_(grad, 1 - beta1)
        tmp = g - m
        tmp *= 1 - beta1
        m += tmp
        # exp_avg_sq.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
        v *= beta2
        tmp = g * (1 - beta2)
        tmp *= g
        v += tmp
        denom = np.sqrt(v)
        denom /= bc2
        denom += eps
        tmp = m / denom
        tmp *= step
        self.p += tmp


@dataclass(frozen=True)
class Layout:
    """The networks' shapes (the same for every seed of a kernel).

    ``actor``: the latent layers' (out, in, activation); ``head_in``: the width feeding the
    [mu; log_std] head; ``critic``: one q-network's layers (out, in, activation; None for the
    output layer).
    """

    obs_dim: int
    act_dim: int
    act_eps: np.float32  # SquashedDiagGaussianDistribution's epsilon
    actor: tuple[tuple[int, int, str], ...]
    head_in: int
    critic: tuple[tuple[int, int, str | None], ...]
    n_critics: int


@dataclass
class Losses:
    """One seed's ``train/*`` logger values of one gradient step (SB3's)."""

    ent_coef: float
    critic_loss: float
    actor_loss: float
    ent_coef_loss: float | None


class SACKernel:
    """SB3's SAC gradient step, hand-differentiated, for the K seeds stacked in the groups.

    :param ga, gc, gt, ge: actor, critic (Adam), target critic (no Adam) and log entropy
        coefficient (Adam; None for a fixed coefficient) groups. The actor's blocks are
        [W, b] per latent layer, then the [mu; log_std] head's W and b; the critic's [W, b]
        per layer, each block holding that layer of all q-networks.
    :param fixed_alpha: (K, 1) entropy coefficients when ``ge`` is None.
    """

    def __init__(
        self,
        layout: Layout,
        ga: StackedGroup,
        gc: StackedGroup,
        gt: StackedGroup,
        ge: StackedGroup | None,
        fixed_alpha: np.ndarray | None = None,
    ):
        self.layout = layout
        self.K = ga.p.shape[0]
        self.obs_dim, self.act_dim, self.act_eps = layout.obs_dim, layout.act_dim, layout.act_eps
        self.n_critics = C = layout.n_critics
        A = self.act_dim
        self.ga, self.gc, self.gt, self.ge = ga, gc, gt, ge
        if ge is None:
            if fixed_alpha is None:
                raise ValueError("SACKernel: a fixed entropy coefficient is needed when there is no ent_coef group")
            self.fixed_alpha = np.asarray(fixed_alpha, dtype=_F32).reshape(self.K, 1)
        self.groups = [g for g in (ga, gc, gt, ge) if g is not None]

        self.a_layers = []
        for i, (out_f, in_f, act) in enumerate(layout.actor):
            self.a_layers.append(
                (
                    ga.view(ga.p, 2 * i, (out_f, in_f)),
                    ga.view(ga.p, 2 * i + 1, (1, out_f)),
                    ga.view(ga.g, 2 * i, (out_f, in_f)),
                    ga.view(ga.g, 2 * i + 1, (1, out_f)),
                    act,
                )
            )
        j = 2 * len(layout.actor)
        self.head = (
            ga.view(ga.p, j, (2 * A, layout.head_in)),
            ga.view(ga.p, j + 1, (1, 2 * A)),
            ga.view(ga.g, j, (2 * A, layout.head_in)),
            ga.view(ga.g, j + 1, (1, 2 * A)),
        )
        self.c_layers, self.t_layers = [], []
        for i, (out_f, in_f, act) in enumerate(layout.critic):
            w_shape, b_shape = (C, out_f, in_f), (C, 1, out_f)
            self.c_layers.append(
                (
                    gc.view(gc.p, 2 * i, w_shape),
                    gc.view(gc.p, 2 * i + 1, b_shape),
                    gc.view(gc.g, 2 * i, w_shape),
                    gc.view(gc.g, 2 * i + 1, b_shape),
                    act,
                )
            )
            self.t_layers.append((gt.view(gt.p, 2 * i, w_shape), gt.view(gt.p, 2 * i + 1, b_shape), None, None, act))
        self._ones: dict[int, np.ndarray] = {}

    def ones(self, n: int) -> np.ndarray:
        o = self._ones.get(n)
        if o is None:
            o = self._ones[n] = np.ones((1, n), dtype=_F32)
        return o

    # ------------------------------------------------------------------ networks
    def actor_forward(self, x: np.ndarray, eps: np.ndarray, need_log_prob: bool, keep: bool):
        """SB3's ``Actor.action_log_prob`` (``forward`` when need_log_prob is False).

        (K, N, obs) -> squashed actions (K, N, A), log pi (K, N, 1); ``eps`` (K, N, A) is the
        standard normal noise of ``Normal(mean, std).rsample()``.
        """
        hs = [x]
        h = x
        for W, b, _, _, act in self.a_layers:
            z = np.matmul(h, W.transpose(0, 2, 1))
            z += b
            _act_fwd(z, act)
            hs.append(z)
            h = z
        Wh, bh, _, _ = self.head
        head = np.matmul(h, Wh.transpose(0, 2, 1))
        head += bh
        A = self.act_dim
        mean, ls_raw = head[..., :A], head[..., A:]
        log_std = np.minimum(np.maximum(ls_raw, _F32(_LOG_STD_MIN)), _F32(_LOG_STD_MAX))
        std = np.exp(log_std)
        g = mean + eps * std
        a = np.tanh(g)
        if not need_log_prob:
            return a, None, None
        # Normal.log_prob + SquashedDiagGaussianDistribution correction, term by term
        u = g - mean
        var = std * std
        num = -(u * u)
        den = var * 2
        lp = _sum_last(num / den - np.log(std) - _F32(_LOG_SQRT_2PI))
        sq = 1 - a * a + self.act_eps
        lp -= _sum_last(np.log(sq))
        cache = (hs, a, u, std, num, den, eps, sq, ls_raw) if keep else None
        return a, lp[..., None], cache

    def actor_backward(self, cache, da_crit: np.ndarray, cl: np.ndarray) -> None:
        """Gradient of ``mean(alpha * log_pi - minQ)`` into ``ga.g``.

        ``da_crit`` is d(-mean minQ)/da, ``cl`` = alpha / N (K, 1, 1) is d loss / d log_pi_i.
        The chain mirrors autograd's through the ops of :meth:`actor_forward`.
        """
        hs, a, u, std, num, den, eps, sq, ls_raw = cache
        # squash correction: log_pi -= sum log(1 - a^2 + eps)
        da = da_crit + (cl / sq) * (2 * a)
        dg = da * (1 - a * a)  # tanh
        # -(u^2) / (2 var)
        t1 = cl / den
        du = -t1 * (2 * u)
        dden = -cl * ((num / den) / den)
        dg = dg + du  # total d/dg (g = mean + eps * std, u = g - mean)
        dmean = dg - du  # d/dmean: through g, minus through u
        dstd = dg * eps + (dden * 2) * (2 * std) - cl / std  # via g, via var = std^2, via log(std)
        dls = dstd * std  # std = exp(log_std)
        dls *= (ls_raw >= _LOG_STD_MIN) & (ls_raw <= _LOG_STD_MAX)  # clamp
        dhead = np.concatenate([dmean, dls], axis=2)
        ones = self.ones(dhead.shape[1])
        Wh, _, gWh, gbh = self.head
        np.matmul(dhead.transpose(0, 2, 1), hs[-1], out=gWh)
        np.matmul(ones, dhead, out=gbh)
        n = len(self.a_layers)
        if n == 0:
            return
        dh = np.matmul(dhead, Wh)
        for i in range(n - 1, -1, -1):
            W, _, gW, gb, act = self.a_layers[i]
            dz = _act_bwd(dh, hs[i + 1], act)
            np.matmul(dz.transpose(0, 2, 1), hs[i], out=gW)
            np.matmul(ones, dz, out=gb)
            if i:
                dh = np.matmul(dz, W)

    @staticmethod
    def critic_forward(qin: np.ndarray, layers) -> tuple[np.ndarray, list[np.ndarray]]:
        """All q-networks of all seeds at once: (K, N, D) -> (K, n_critics, N, 1)."""
        h = qin[:, None]
        hs = [h]
        last = len(layers) - 1
        for i, (W, b, _, _, act) in enumerate(layers):
            z = np.matmul(h, W.transpose(0, 1, 3, 2))
            z += b
            if i < last:
                _act_fwd(z, act)
            hs.append(z)
            h = z
        return h, hs

    def critic_backward(self, dq: np.ndarray, hs: list[np.ndarray], weights: bool) -> np.ndarray | None:
        """Back-propagate dq (K, n_critics, N, 1). weights=True: parameter grads into gc.g;
        weights=False: return d/d(action inputs), summed over critics, (K, N, act_dim)."""
        layers = self.c_layers
        ones = self.ones(dq.shape[2])
        dz = dq
        for i in range(len(layers) - 1, -1, -1):
            W, _, gW, gb, _ = layers[i]
            if weights:
                np.matmul(dz.transpose(0, 1, 3, 2), hs[i], out=gW)
                np.matmul(ones, dz, out=gb)
                if i == 0:
                    return None
            if i == 0:
                dx = np.matmul(dz, W[:, :, :, self.obs_dim :])
                return dx.sum(axis=1) if dx.shape[1] > 1 else dx[:, 0]
            # the output layer's (N, 1) x (1, H) product has one term per entry: a broadcast
            # multiply gives the same bits without matmul's slow path for an inner size of 1
            dh = dz * W if W.shape[-2] == 1 else np.matmul(dz, W)
            dz = _act_bwd(dh, hs[i], layers[i - 1][4])
        return None

    # ------------------------------------------------------------------ one SAC step, all seeds
    def gradient_step(
        self,
        batch: Sequence[np.ndarray],
        eps1: np.ndarray,
        eps2: np.ndarray,
        lr: float,
        target_entropy: float,
        gamma: float | np.ndarray,
        tau: float,
        polyak: bool,
        losses: bool = False,
    ) -> list[Losses] | None:
        """One SAC update of every seed (the steps of :mod:`invland_lib.learn.fast_sac`).

        ``batch`` is (obs, actions, next_obs, dones, rewards), each (K, N, .) float32 (dones
        already ``done * (1 - timeout)``); ``eps1``/``eps2`` (K, N, A) the noise of the actions
        at s and at s'; ``gamma`` a float or (K, N, 1) discounts. ``losses``: also return each
        seed's logger values.
        """
        obs, actions, next_obs, dones, rewards = batch
        N = obs.shape[1]
        inv_n = _F32(1.0 / N)
        C = self.n_critics

        # action of the current actor for s (kept for the actor loss)
        a_pi, log_prob, cache = self.actor_forward(obs, eps1, True, True)

        # entropy coefficient (alpha taken before its update)
        ge = self.ge
        ent_loss = None
        if ge is not None:
            alpha = np.exp(ge.p)  # (K, 1)
            c_mean = (log_prob + target_entropy).sum(axis=1) / _F32(N)  # (K, 1): mean over the batch
            if losses:
                ent_loss = -(ge.p * c_mean)
            np.negative(c_mean, out=ge.g)
            ge.adam_step(lr)
        else:
            alpha = self.fixed_alpha
        alpha3 = alpha[:, None]  # (K, 1, 1)

        # target (no gradient)
        next_a, next_log_prob, _ = self.actor_forward(next_obs, eps2, True, False)
        nq, _ = self.critic_forward(np.concatenate([next_obs, next_a], axis=2), self.t_layers)
        nq = nq.min(axis=1) if C > 1 else nq[:, 0]
        nq = nq - alpha3 * next_log_prob
        target_q = rewards + (1 - dones) * gamma * nq

        # critic
        q, hs = self.critic_forward(np.concatenate([obs, actions], axis=2), self.c_layers)
        diff = q - target_q[:, None]
        if losses:
            critic_loss = [0.5 * float(np.dot(d.ravel(), d.ravel())) / N for d in diff]
        self.critic_backward(diff * inv_n, hs, weights=True)
        self.gc.adam_step(lr)

        # actor, against the updated critic
        qpi, hs = self.critic_forward(np.concatenate([obs, a_pi], axis=2), self.c_layers)
        # d(-mean min_k Q_k)/dQ_k: -1/N for the critic that is the minimum (first on ties,
        # like torch.min), 0 for the others
        if C == 2:
            sel0 = qpi[:, 0] <= qpi[:, 1]
            dq = np.stack([sel0, ~sel0], axis=1) * (-inv_n)
        elif C > 2:
            idx = qpi.argmin(axis=1)
            dq = (np.arange(C).reshape(1, C, 1, 1) == idx[:, None]) * (-inv_n)
        else:
            dq = np.full_like(qpi, -inv_n)
        if losses:
            actor_terms = alpha3 * log_prob - qpi.min(axis=1)
        da = self.critic_backward(dq.astype(_F32, copy=False), hs, weights=False)
        self.actor_backward(cache, da, alpha3 * inv_n)
        self.ga.adam_step(lr)

        if polyak:
            tp = self.gt.p
            tp *= 1 - tau
            tp += self.gc.p * tau
        if not losses:
            return None
        return [
            Losses(
                float(alpha[k, 0]),
                critic_loss[k],
                float(actor_terms[k].sum()) / N,
                None if ent_loss is None else float(ent_loss[k, 0]),
            )
            for k in range(self.K)
        ]

    def explore(self, obs: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """Squashed exploration actions (K, n, A) of observations (K, n, obs), noise ``eps`` (K, n, A)."""
        a, _, _ = self.actor_forward(obs, eps, False, False)
        return a
