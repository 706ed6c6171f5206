"""EPHE, the authors' earlier per-condition method (docs/reference.md §13).

Before SAC, the authors tuned a two-number policy (a trigger threshold on tau and a flip moment My)
for each (V, phi) condition on its own (the problem: :mod:`invland_lib.learn.percondition.problem`),
with EPHE (EM-based policy hyperparameter exploration). One EPHE *episode* samples 6 policies from a
truncated normal (tau in [0, 0.6] s, My in [0, 10] N mm), flies one rollout each, keeps the best 3
and sets the new mean and standard deviation to their reward-weighted statistics, with the reward
sum + 1e-3 in the denominator. The spread is measured about the mean *before* the update
(docs/reference.md §13.1). A run starts at mean (tau_0, My_0), tau_0 in {0.18, 0.22, 0.24} s (one
run each) and My_0 ~ U[3, 8] N mm, with std (0.05 s, 1.5 N mm); it stops when both stds are below
(0.005 s, 0.05 N mm) or after 15 episodes, and then flies 3 more episodes of 6 rollouts with the
final distribution. :func:`run_ephe` returns the problem's
:class:`~invland_lib.learn.percondition.problem.ConditionResult`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from invland_lib.learn.percondition.problem import (
    ConditionResult,
    EPHESettings,
    finish_run,
    fly,
    make_condition_env,
    rollout_row,
    start_point,
)


def sample_truncated_normal(
    rng: np.random.Generator, mean: np.ndarray, std: np.ndarray, low: np.ndarray, high: np.ndarray, size: int
) -> np.ndarray:
    """``size`` draws (rows) from independent normals N(mean_i, std_i^2) truncated to [low_i, high_i].

    Exact rejection sampling: out-of-range draws are redrawn. A zero std gives the mean itself. The
    mean must lie inside the bounds (EPHE's weighted mean of in-range samples always does).
    """
    mean, std = np.asarray(mean, float), np.asarray(std, float)
    low, high = np.asarray(low, float), np.asarray(high, float)
    if np.any(std < 0) or not np.all(np.isfinite(std)):
        raise ValueError(f"std must be finite and >= 0, got {std.tolist()}")
    if np.any(mean < low) or np.any(mean > high):
        raise ValueError(f"mean {mean.tolist()} must lie within [{low.tolist()}, {high.tolist()}]")
    out = np.empty((size, mean.size))
    for i in range(mean.size):
        if std[i] == 0.0:
            out[:, i] = mean[i]
            continue
        filled = 0
        for _ in range(10_000):  # the mean is in range, so each draw is kept with probability >= ~0.5
            draw = rng.normal(mean[i], std[i], size)
            keep = draw[(draw >= low[i]) & (draw <= high[i])][: size - filled]
            out[filled : filled + keep.size, i] = keep
            filled += keep.size
            if filled == size:
                break
        else:  # pragma: no cover - unreachable for an in-range mean
            raise RuntimeError("truncated-normal sampling did not finish")
    return out


def ephe_update(
    theta: np.ndarray, rewards: np.ndarray, mean: np.ndarray, elite: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """One EPHE update (docs/reference.md §13, §13.1): the new (mean, std) from one episode's rollouts.

    ``theta`` is (n, d) sampled parameters, ``rewards`` their n rewards, ``mean`` the distribution's
    mean when they were sampled. The ``elite`` best rollouts, with weights w = their rewards, give
    mean' = sum(w theta) / (sum(w) + 1e-3) and std' = sqrt(sum(w (theta - mean)^2) / (sum(w) + 1e-3)).
    """
    theta = np.asarray(theta, float)
    rewards = np.asarray(rewards, float).reshape(-1)
    if theta.ndim != 2 or theta.shape[0] != rewards.size:
        raise ValueError(f"theta must be (n, d) with n = len(rewards) = {rewards.size}, got {theta.shape}")
    if not 1 <= elite <= rewards.size:
        raise ValueError(f"elite must be in 1..{rewards.size}, got {elite}")
    if not np.all(np.isfinite(rewards)) or np.any(rewards < 0):
        raise ValueError(f"rewards must be finite and >= 0 (they are weights), got {rewards.tolist()}")
    best = np.argsort(-rewards, kind="stable")[:elite]
    w, th = rewards[best], theta[best]
    denom = w.sum() + 1e-3
    new_mean = (w[:, None] * th).sum(axis=0) / denom
    new_std = np.sqrt((w[:, None] * (th - np.asarray(mean, float)) ** 2).sum(axis=0) / denom)
    return new_mean, new_std


def run_ephe(
    condition: tuple[float, float],
    run: int = 0,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    settings: EPHESettings | None = None,
    tau0_s: float | None = None,
) -> ConditionResult:
    """One EPHE run at one condition (docs/reference.md §13).

    ``run`` picks the start threshold tau_0 = TAU0_CHOICES_S[run % 3] unless ``tau0_s`` is given;
    My_0 ~ U[3, 8] N mm and every rollout seed come from ``seed``.
    """
    s = settings or EPHESettings()
    rng, tau0, my0 = start_point(run, seed, s.my0_range_nmm, tau0_s)
    mean, std = np.array([tau0, my0]), np.array(s.std0, float)
    low, high, stop = np.array(s.low), np.array(s.high), np.array(s.std_stop)
    env = make_condition_env(condition, env_kwargs)
    rows: list[dict] = []

    def episode(phase: str, k_ep: int) -> tuple[np.ndarray, np.ndarray]:
        theta = sample_truncated_normal(rng, mean, std, low, high, s.rollouts_per_episode)
        rewards = np.empty(len(theta))
        for k, th in enumerate(theta):
            seed_k = int(rng.integers(2**31 - 1))
            info = fly(env, th[0], th[1], seed_k)
            rewards[k] = info["ephe_reward"]
            rows.append(rollout_row(phase, k_ep, k, seed_k, th, info))
        return theta, rewards

    converged, episodes = False, 0
    for k_ep in range(s.max_episodes):
        theta, rewards = episode("train", k_ep)
        mean, std = ephe_update(theta, rewards, mean, s.elite)
        mean = np.clip(mean, low, high)
        episodes = k_ep + 1
        if np.all(std < stop):
            converged = True
            break
    for k in range(s.final_episodes):
        episode("final", episodes + k)
    return finish_run(
        "ephe",
        env,
        condition,
        run,
        seed,
        tau0,
        my0,
        converged,
        episodes,
        rows,
        mean,
        std,
        s.eval_landings,
        rollouts_to_convergence=episodes * s.rollouts_per_episode,
        rollouts_total=(episodes + s.final_episodes) * s.rollouts_per_episode,
    )
