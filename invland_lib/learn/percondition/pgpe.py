"""PGPE (policy gradients with parameter-based exploration) on the per-condition problem, via evotorch.

The problem is EPHE's (docs/reference.md §13, :mod:`invland_lib.learn.percondition.problem`): one (V, phi)
condition, a two-number policy (trigger threshold tau, moment My) flown by the SAC environment with
domain randomization, scored with EPHE's reward. Only the search differs: evotorch's
:class:`~evotorch.algorithms.PGPE` with symmetric (antithetic) sampling, centred-rank fitness
shaping and plain gradient ascent, 6 rollouts per generation (3 mirrored pairs) as EPHE's 6 per
episode. docs/reference.md §8.6 names PGPE as the family of the authors' earlier method; its
learning rates are not given there, so :class:`PGPESettings` holds this module's own choices.

Search space: (10 tau [s], My [N mm]), the authors' EPHE scaling (docs/reference.md §13.1), so that
both numbers have a spread of the same order (start std 0.5 and 1.5); samples outside tau in
[0, 0.6] s, My in [0, 10] N mm are clipped before flying.

**Stopping rule** (documented, not the authors'): stop when both stds are below EPHE's thresholds
(0.005 s and 0.05 N mm) or after ``max_generations`` generations (default 15, EPHE's episode cap,
i.e. a budget of 90 rollouts); then fly ``final_episodes`` generations from the final distribution
without updating it, as EPHE does. The record is EPHE's
(:class:`~invland_lib.learn.percondition.problem.ConditionResult`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from invland_lib.extras import require
from invland_lib.learn.percondition.problem import (
    ConditionResult,
    EPHESettings,
    finish_run,
    fly,
    make_condition_env,
    rollout_row,
    start_point,
)

_TAU_SCALE = 10.0  # search coordinate = 10 tau


@dataclass(frozen=True)
class PGPESettings:
    """PGPE's settings. Bounds, start, thresholds, final episodes and evaluation are EPHE's."""

    popsize: int = 6
    max_generations: int = 15
    center_learning_rate: float = 1.0
    stdev_learning_rate: float = 0.2
    stdev_max_change: float = 0.2  # at most a 20 % change of each std per generation (evotorch's default)
    protocol: EPHESettings = EPHESettings()

    def __post_init__(self) -> None:
        def positive_int(value: Any) -> bool:
            return isinstance(value, int) and not isinstance(value, bool) and value >= 1

        if not positive_int(self.popsize) or self.popsize % 2:
            raise ValueError(f"popsize must be an even integer >= 2 (symmetric sampling), got {self.popsize!r}")
        if not positive_int(self.max_generations):
            raise ValueError(f"max_generations must be a positive integer, got {self.max_generations!r}")
        for name in ("center_learning_rate", "stdev_learning_rate", "stdev_max_change"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value!r}")


def run_pgpe(
    condition: tuple[float, float],
    run: int = 0,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    settings: PGPESettings | None = None,
    tau0_s: float | None = None,
) -> ConditionResult:
    """One PGPE run at one condition; start, seeds and record as EPHE's
    (:func:`~invland_lib.learn.percondition.problem.start_point`,
    :func:`~invland_lib.learn.percondition.problem.finish_run`)."""
    import torch

    Problem = require("evotorch", "the PGPE baseline").Problem
    PGPE = require("evotorch.algorithms", "the PGPE baseline").PGPE

    logging.getLogger("evotorch").setLevel(logging.WARNING)  # it logs every Problem's dtype and device
    s = settings or PGPESettings()
    p = s.protocol
    rng, tau0, my0 = start_point(run, seed, p.my0_range_nmm, tau0_s)
    scale = np.array([_TAU_SCALE, 1.0])
    low, high = np.array(p.low) * scale, np.array(p.high) * scale
    env = make_condition_env(condition, env_kwargs)
    rows: list[dict] = []
    phase = {"name": "train", "episode": 0}

    def fitness(x: torch.Tensor) -> torch.Tensor:
        theta = np.clip(x.detach().cpu().numpy().astype(float), low, high) / scale
        seed_k = int(rng.integers(2**31 - 1))
        info = fly(env, theta[0], theta[1], seed_k)
        k = sum(1 for r in rows if r["phase"] == phase["name"] and r["episode"] == phase["episode"])
        rows.append(rollout_row(phase["name"], phase["episode"], k, seed_k, theta, info))
        return torch.as_tensor(info["ephe_reward"], dtype=torch.float64)

    problem = Problem(
        "max",
        fitness,
        solution_length=2,
        initial_bounds=(low.tolist(), high.tolist()),
        dtype=torch.float64,
        seed=int(np.random.default_rng([int(seed), 3]).integers(2**31 - 1)),
    )
    searcher = PGPE(
        problem,
        popsize=s.popsize,
        center_learning_rate=s.center_learning_rate,
        stdev_learning_rate=s.stdev_learning_rate,
        stdev_init=(np.array(p.std0) * scale).tolist(),
        center_init=[tau0 * _TAU_SCALE, my0],
        optimizer=None,
        ranking_method="centered",
        symmetric=True,
        stdev_max_change=s.stdev_max_change,
    )
    stop = np.array(p.std_stop) * scale
    converged, generations = False, 0
    for gen in range(s.max_generations):
        phase["episode"] = gen
        searcher.step()
        generations = gen + 1
        if np.all(searcher.status["stdev"].cpu().numpy() < stop):
            converged = True
            break
    center = np.clip(searcher.status["center"].cpu().numpy(), low, high)
    stdev = searcher.status["stdev"].cpu().numpy()
    final_rng = np.random.default_rng([int(seed), 4])
    for k_ep in range(p.final_episodes):
        phase.update(name="final", episode=generations + k_ep)
        for x in final_rng.normal(center, stdev, size=(s.popsize, 2)):
            fitness(torch.as_tensor(x))
    mean = center / scale
    return finish_run(
        "pgpe",
        env,
        condition,
        run,
        seed,
        tau0,
        my0,
        converged,
        generations,
        rows,
        mean,
        np.array([stdev[0] / _TAU_SCALE, stdev[1]]),
        p.eval_landings,
        rollouts_to_convergence=sum(r["phase"] == "train" for r in rows),
        rollouts_total=sum(r["phase"] in ("train", "final") for r in rows),
    )
