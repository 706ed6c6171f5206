"""One way to run independent jobs on several cores with a progress bar.

:func:`parallel_map` is ``[fn(job) for job in jobs]``: the results come back in job order, so a
caller that seeds each job from its own arguments (as the landing sweep and the robustness studies
do) gets the same results for any number of workers. With one worker (or one job) everything runs
in this process; otherwise in a :class:`concurrent.futures.ProcessPoolExecutor`, so ``fn`` and the
jobs must be picklable (``fn`` a module-level function).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from typing import Any, TypeVar

import numpy as np

J = TypeVar("J")
R = TypeVar("R")


def check_workers(workers: Any) -> int:
    """``workers`` as an int >= 1, or a ValueError naming it."""
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    return int(workers)


def parallel_map(
    fn: Callable[[J], R],
    jobs: Iterable[J],
    workers: int = 1,
    progress: bool = False,
    desc: str | None = None,
    unit: str = "it",
    weight: Callable[[J], float] | None = None,
) -> list[R]:
    """``[fn(job) for job in jobs]`` on up to ``workers`` processes, in job order.

    ``progress`` shows a tqdm bar whose total is the sum of ``weight(job)`` over the jobs (1 per
    job by default) and which advances by a job's weight when that job's result arrives (in job
    order). ``desc`` and ``unit`` label the bar (e.g. ``unit="ep"`` with the episodes per job as the
    weight).
    """
    workers = check_workers(workers)
    jobs = list(jobs)
    weights = [weight(job) if weight is not None else 1 for job in jobs]
    results: list[R] = []
    with ExitStack() as stack:
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = stack.enter_context(
                tqdm(total=sum(weights), desc=desc, unit=unit, dynamic_ncols=True, mininterval=1.0)
            )
        if workers == 1 or len(jobs) <= 1:
            done: Iterable[R] = map(fn, jobs)
        else:
            done = stack.enter_context(ProcessPoolExecutor(max_workers=min(workers, len(jobs)))).map(fn, jobs)
        for w, result in zip(weights, done):
            results.append(result)
            if bar is not None:
                bar.update(w)
    return results
