"""The per-condition problem that EPHE and PGPE both solve: its environment, rollout, reward and record.

docs/reference.md §13: the authors tuned a two-number policy (a trigger threshold on tau and a flip
moment My) for each (V, phi) condition on its own. The policy is flown by the same environment as SAC
(:class:`~invland_lib.envs.landing_env.InvertedLandingEnv` with ``condition=(V, phi)``, domain
randomization on by default, docs/reference.md §7) through
:class:`~invland_lib.learn.policies.ScriptedPolicy`. The search samples My up to 10 N mm, but the
environment's moment range is [0, 8] N mm (docs/reference.md §2), so a sampled My above the range
is flown at its top (the motors cannot give more); the update uses the sampled value. The launch
distance is the environment's (tau_0 = 0.4 s in the paper preset, docs/reference.md §3; the authors'
EPHE flights started at 0.5 s, §13.1), so a threshold above tau_0 triggers at the first decision.
Rollouts are scored with EPHE's own reward (:func:`ephe_reward`), not the SAC reward of
docs/reference.md §6.

The protocol (:class:`EPHESettings`) is the authors' EPHE one; PGPE keeps its bounds, start,
stopping thresholds, final episodes and evaluation. A run starts at mean (tau_0, My_0), tau_0 in
{0.18, 0.22, 0.24} s (one run each, :func:`start_point`) and My_0 ~ U[3, 8] N mm, with std
(0.05 s, 1.5 N mm). :func:`finish_run` gives the record both methods return, a
:class:`ConditionResult`: rollouts to convergence, the final policy, and its four-leg rate over 20
evaluation landings with fresh seeds.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.learn.policies import ScriptedPolicy

# docs/reference.md §13: the three start thresholds, one per run of a cell.
TAU0_CHOICES_S: tuple[float, float, float] = (0.18, 0.22, 0.24)

# docs/reference.md §13: EPHE's reward.
_D_EPS_M = 1e-3  # added to d_min before inverting
_D_CLIP = 10.0  # clip of 1/|d_min + eps|, in 1/m
_PITCH_FULL_DEG = 90.0
_W_DISTANCE, _W_PITCH = 0.1, 0.3
_PAD_TERM = {  # (>= 3 pads, 2 pads) x (no body contact, body contact)
    (True, False): 0.6,
    (True, True): 0.3,
    (False, False): 0.2,
    (False, True): 0.1,
}


def ephe_reward(d_min_m: float, pitch_impact_deg: float, n_pads: int, body_contact: bool) -> float:
    """EPHE's rollout reward (docs/reference.md §13), in [0, 1].

    ``0.1 clip(1/|d_min + 0.001|, 0, 10) / 10 + 0.3 clip(|pitch| / 90, 0, 1) + pad term``, with the
    pad term 0.6 for >= 3 pads (0.3 with body contact), 0.2 for 2 pads (0.1 with body contact) and 0
    for 0-1 pads. ``d_min_m`` is the least ceiling distance of the rollout (``inf`` if unknown, giving
    0 for that term); ``pitch_impact_deg`` is the body pitch at first impact (NaN = no impact = 0).
    """
    if isinstance(n_pads, bool) or not isinstance(n_pads, (int, np.integer)) or not 0 <= n_pads <= 4:
        raise ValueError(f"n_pads must be an integer in 0..4, got {n_pads!r}")
    d = float(d_min_m)
    if math.isnan(d):
        raise ValueError("d_min_m must not be NaN")
    r_d = 0.0 if math.isinf(d) else min(max(1.0 / max(abs(d + _D_EPS_M), 1e-12), 0.0), _D_CLIP) / _D_CLIP
    pitch = float(pitch_impact_deg)
    r_pitch = 0.0 if math.isnan(pitch) else min(abs(pitch) / _PITCH_FULL_DEG, 1.0)
    r_pads = _PAD_TERM.get((n_pads >= 3, bool(body_contact)), 0.0) if n_pads >= 2 else 0.0
    return _W_DISTANCE * r_d + _W_PITCH * r_pitch + r_pads


def ephe_reward_from_info(info: dict[str, Any]) -> float:
    """:func:`ephe_reward` of the environment's final ``info`` record."""
    return ephe_reward(
        info["d_min_m"], info["pitch_impact_deg"], int(info["pads_attached"]), bool(info["body_contact"])
    )


@dataclass(frozen=True)
class EPHESettings:
    """The authors' EPHE protocol (docs/reference.md §13); every field has their value.

    EPHE uses every field; PGPE (:class:`~invland_lib.learn.percondition.pgpe.PGPESettings`) keeps
    the bounds, start, stopping thresholds, final episodes and evaluation and sets its own budget.
    """

    rollouts_per_episode: int = 6
    elite: int = 3
    max_episodes: int = 15
    final_episodes: int = 3
    low: tuple[float, float] = (0.0, 0.0)  # tau [s], My [N mm]
    high: tuple[float, float] = (0.6, 10.0)
    std0: tuple[float, float] = (0.05, 1.5)
    std_stop: tuple[float, float] = (0.005, 0.05)
    my0_range_nmm: tuple[float, float] = (3.0, 8.0)
    eval_landings: int = 20

    def __post_init__(self) -> None:
        for name in ("rollouts_per_episode", "elite", "max_episodes", "eval_landings"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if isinstance(self.final_episodes, bool) or not isinstance(self.final_episodes, int) or self.final_episodes < 0:
            raise ValueError(f"final_episodes must be a non-negative integer, got {self.final_episodes!r}")
        if self.elite > self.rollouts_per_episode:
            raise ValueError(f"elite ({self.elite}) must not exceed rollouts_per_episode ({self.rollouts_per_episode})")
        if not all(lo < hi for lo, hi in zip(self.low, self.high)):
            raise ValueError(f"low {self.low} must lie below high {self.high}")


def start_point(
    run: int, seed: int, my0_range_nmm: tuple[float, float], tau0_s: float | None = None
) -> tuple[np.random.Generator, float, float]:
    """A run's random stream and start mean (docs/reference.md §13): ``(rng, tau_0, My_0)``.

    ``run`` picks tau_0 = TAU0_CHOICES_S[run % 3] unless ``tau0_s`` is given; My_0 ~ U(``my0_range_nmm``)
    is the stream's first draw, and the caller draws every rollout seed from the same stream.
    """
    rng = np.random.default_rng([int(seed), 1])
    tau0 = float(TAU0_CHOICES_S[int(run) % len(TAU0_CHOICES_S)] if tau0_s is None else tau0_s)
    my0 = float(rng.uniform(*my0_range_nmm))
    return rng, tau0, my0


# ------------------------------------------------------------------------------------ flying
def make_condition_env(condition: tuple[float, float], env_kwargs: dict[str, Any] | None = None) -> InvertedLandingEnv:
    """The SAC environment fixed at one (V, phi); ``env_kwargs`` (e.g. a preset) pass through."""
    kwargs = dict(env_kwargs or {})
    kwargs.pop("condition", None)
    kwargs.setdefault("domain_randomization", True)
    return InvertedLandingEnv(condition=(float(condition[0]), float(condition[1])), **kwargs)


def fly(env: InvertedLandingEnv, tau_trigger_s: float, my_nmm: float, seed: int) -> dict[str, Any]:
    """One rollout of the two-number policy; returns the env's final info plus ``ephe_reward``.

    A threshold at or below 0 never triggers (it is flown as 1e-6 s); My is clipped to the env's range.
    """
    policy = ScriptedPolicy(
        tau_trigger_s=max(float(tau_trigger_s), 1e-6),
        my_nmm=min(max(float(my_nmm), 0.0), env.my_max_nmm),
        my_max_nmm=env.my_max_nmm,
    )
    obs, _ = env.reset(seed=int(seed))
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if terminated or truncated:
            break
    info = dict(info)
    info["ephe_reward"] = ephe_reward_from_info(info)
    return info


_ROLLOUT_COLUMNS = ["phase", "episode", "rollout", "seed", "tau_s", "my_nmm", "reward", "pads_attached", "four_leg"]


def rollout_row(phase: str, episode: int, k: int, seed: int, theta: np.ndarray, info: dict[str, Any]) -> dict:
    """One row of a run's rollout table: rollout ``k`` of ``episode`` in ``phase`` ("train", "final"
    or "eval"), flown with ``seed`` at ``theta`` = (tau [s], My [N mm]), and what :func:`fly` returned."""
    return {
        "phase": phase,
        "episode": episode,
        "rollout": k,
        "seed": seed,
        "tau_s": float(theta[0]),
        "my_nmm": float(theta[1]),
        "reward": float(info["ephe_reward"]),
        "pads_attached": int(info["pads_attached"]),
        "four_leg": bool(info["four_leg"]),
    }


@dataclass
class ConditionResult:
    """What one per-condition run records (the same fields for EPHE and PGPE).

    ``rollouts_to_convergence`` counts the rollouts flown until the stopping rule fired (or the
    episode cap); ``rollouts_total`` adds the final-distribution episodes. ``four_leg_rate`` is the
    final policy (the distribution's mean) over ``eval_landings`` landings with fresh seeds.
    """

    method: str
    v_mps: float
    phi_deg: float
    run: int
    seed: int
    tau0_s: float
    my0_nmm: float
    converged: bool
    episodes: int
    rollouts_to_convergence: int
    rollouts_total: int
    tau_final_s: float
    my_final_nmm: float
    tau_std_final_s: float
    my_std_final_nmm: float
    four_leg_rate: float
    eval_landings: int
    final_sample_four_leg_rate: float
    rollouts: pd.DataFrame = field(repr=False, default_factory=lambda: pd.DataFrame(columns=_ROLLOUT_COLUMNS))

    def summary(self) -> dict[str, Any]:
        """Every field but the rollout table."""
        out = asdict(self)
        out.pop("rollouts")
        return out


def evaluate(env: InvertedLandingEnv, theta: np.ndarray, landings: int, seed: int) -> tuple[float, list[dict]]:
    """Four-leg rate of the fixed policy ``theta`` = (tau, My) over ``landings`` seeded landings."""
    rng = np.random.default_rng([int(seed), 2])
    rows = []
    for k in range(landings):
        s = int(rng.integers(2**31 - 1))
        rows.append(rollout_row("eval", -1, k, s, theta, fly(env, theta[0], theta[1], s)))
    return float(np.mean([r["four_leg"] for r in rows])), rows


def finish_run(
    method: str,
    env: InvertedLandingEnv,
    condition: tuple[float, float],
    run: int,
    seed: int,
    tau0: float,
    my0: float,
    converged: bool,
    episodes: int,
    rows: list[dict],
    mean: np.ndarray,
    std: np.ndarray,
    eval_landings: int,
    rollouts_to_convergence: int,
    rollouts_total: int,
) -> ConditionResult:
    """The record of one finished per-condition run (EPHE or PGPE): evaluate the final mean
    ``(tau, My)`` over ``eval_landings`` landings, close ``env``, and gather the rollout table."""
    rate, eval_rows = evaluate(env, mean, eval_landings, seed)
    table = pd.DataFrame(rows + eval_rows, columns=_ROLLOUT_COLUMNS)
    final = table[table.phase == "final"]
    env.close()
    return ConditionResult(
        method=method,
        v_mps=float(condition[0]),
        phi_deg=float(condition[1]),
        run=int(run),
        seed=int(seed),
        tau0_s=tau0,
        my0_nmm=my0,
        converged=converged,
        episodes=episodes,
        rollouts_to_convergence=int(rollouts_to_convergence),
        rollouts_total=int(rollouts_total),
        tau_final_s=float(mean[0]),
        my_final_nmm=float(mean[1]),
        tau_std_final_s=float(std[0]),
        my_std_final_nmm=float(std[1]),
        four_leg_rate=rate,
        eval_landings=eval_landings,
        final_sample_four_leg_rate=float(final.four_leg.mean()) if len(final) else math.nan,
        rollouts=table,
    )
