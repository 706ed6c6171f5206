"""The toy environment and comparison helpers the SAC kernel tests share (test_fast_sac, test_batched_sac)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces

AUTHORS = dict(learning_rate=2e-3, gamma=0.999, policy_kwargs=dict(net_arch=[12, 12]))


class TinyEnv(gym.Env):
    """Box(3) obs, Box([-1, 1]^2) actions; ends when a[0] > 0.905 (reward in [0, 1]) or at 40 steps."""

    def __init__(self):
        self.observation_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._x = np.zeros(3)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        self._x = self.np_random.uniform(-1.0, 1.0, 3)
        return self._x.astype(np.float32), {}

    def step(self, action):
        self._t += 1
        self._x = 0.95 * self._x + 0.05 * np.array([np.sin(self._t), action[1], 1.0])
        terminated = bool(action[0] > 0.905)
        truncated = not terminated and self._t >= 40
        reward = float(np.clip(1.0 - abs(self._x[0] - action[1]), 0.0, 1.0)) if terminated else 0.0
        return self._x.astype(np.float32), reward, terminated, truncated, {}


def all_tensors(model) -> dict[str, th.Tensor]:
    out = {}
    for name in ("actor", "critic", "critic_target"):
        for k, p in getattr(model, name).named_parameters():
            out[f"{name}.{k}"] = p.detach().clone()
    if model.log_ent_coef is not None:
        out["log_ent_coef"] = model.log_ent_coef.detach().clone()
    opts = {"actor.opt": model.actor.optimizer, "critic.opt": model.critic.optimizer}
    if model.ent_coef_optimizer is not None:
        opts["ent.opt"] = model.ent_coef_optimizer
    for oname, opt in opts.items():
        for i, p in enumerate(opt.param_groups[0]["params"]):
            st = opt.state.get(p, {})
            for key in ("exp_avg", "exp_avg_sq", "step"):
                if key in st:
                    out[f"{oname}.{i}.{key}"] = st[key].detach().clone().reshape(-1).float()
    return out


def max_abs_diff(a: dict[str, th.Tensor], b: dict[str, th.Tensor]) -> tuple[float, str]:
    assert a.keys() == b.keys()
    worst = max(a, key=lambda k: (a[k] - b[k]).abs().max().item())
    return (a[worst] - b[worst]).abs().max().item(), worst
