"""The per-condition baselines: a two-number policy (trigger threshold tau, flip moment My) tuned
for each (V, phi) condition on its own, the authors' method before SAC (docs/reference.md §13), and
the rollouts that the efficiency claim counts against SAC's (§8.6).

:mod:`~invland_lib.learn.percondition.problem` holds what both methods share (the environment at one
condition, a rollout and its reward, the protocol and the run record);
:mod:`~invland_lib.learn.percondition.ephe` (EPHE, as the authors ran it) and
:mod:`~invland_lib.learn.percondition.pgpe` (PGPE, via evotorch) each import it and never each
other. :func:`run_condition` picks one by name.
"""

from __future__ import annotations

from typing import Any

from invland_lib.learn.percondition.ephe import run_ephe
from invland_lib.learn.percondition.pgpe import run_pgpe  # evotorch and torch load only when a run starts
from invland_lib.learn.percondition.problem import ConditionResult

_RUNNERS = {"ephe": run_ephe, "pgpe": run_pgpe}
#: The per-condition methods, by the names studies and notebooks use.
METHODS: tuple[str, ...] = tuple(_RUNNERS)


def run_condition(
    condition: tuple[float, float],
    method: str = "ephe",
    run: int = 0,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    **options: Any,
) -> ConditionResult:
    """One per-condition run with ``method`` "ephe" (:func:`~invland_lib.learn.percondition.ephe.run_ephe`)
    or "pgpe" (:func:`~invland_lib.learn.percondition.pgpe.run_pgpe`); ``options`` go to that function."""
    if method not in _RUNNERS:
        raise ValueError(f"unknown method {method!r}; choose one of {list(METHODS)}")
    return _RUNNERS[method](condition, run=run, seed=seed, env_kwargs=env_kwargs, **options)
