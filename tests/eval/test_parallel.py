"""invland_lib.eval.parallel.parallel_map: job order, workers, the progress bar's weights."""

from __future__ import annotations

import os

import numpy as np
import pytest

from invland_lib.eval.parallel import check_workers, parallel_map


def _draws(job: tuple[int, int]) -> tuple[int, list[float]]:
    """A seeded job: the same job gives the same numbers in any process."""
    seed, n = job
    return os.getpid(), np.random.default_rng(seed).random(n).tolist()


def test_results_keep_job_order_and_do_not_depend_on_workers():
    jobs = [(s, 1 + s % 4) for s in range(9)]
    one = parallel_map(_draws, jobs, workers=1)
    two = parallel_map(_draws, jobs, workers=2)
    assert [r for _, r in one] == [r for _, r in two] == [np.random.default_rng(s).random(n).tolist() for s, n in jobs]
    assert {pid for pid, _ in one} == {os.getpid()}  # one worker: in this process
    assert os.getpid() not in {pid for pid, _ in two}  # two: in a process pool
    # One job runs here even when more workers are allowed; no jobs give no results.
    assert parallel_map(_draws, [(0, 2)], workers=2)[0][0] == os.getpid()
    assert parallel_map(_draws, [], workers=2) == []


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2", None])
def test_bad_workers_are_named(workers):
    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        parallel_map(_draws, [(0, 1)], workers=workers)
    assert check_workers(np.int64(3)) == 3


def test_the_bar_advances_by_each_jobs_weight(monkeypatch):
    events = []

    class FakeBar:
        def __init__(self, total, desc, unit, **kwargs):
            events.append(("open", total, desc, unit))

        def update(self, n):
            events.append(("update", n))

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            events.append(("close",))

    import tqdm.auto

    monkeypatch.setattr(tqdm.auto, "tqdm", FakeBar)
    jobs = [(0, 3), (1, 1), (2, 5)]
    out = parallel_map(_draws, jobs, workers=1, progress=True, desc="draws", unit="ep", weight=lambda job: job[1])
    assert [len(r) for _, r in out] == [3, 1, 5]
    assert events == [("open", 9, "draws", "ep"), ("update", 3), ("update", 1), ("update", 5), ("close",)]
    events.clear()
    parallel_map(_draws, jobs, workers=1, progress=True)  # default weight: 1 per job
    assert events == [("open", 3, None, "it"), ("update", 1), ("update", 1), ("update", 1), ("close",)]
    events.clear()
    parallel_map(_draws, jobs, workers=1, progress=False)
    assert events == []
    # A failing job propagates its error, and the bar is still closed.
    with pytest.raises(ValueError, match="negative"):
        parallel_map(_draws, [(0, 1), (1, -1)], workers=1, progress=True)
    assert events[-1] == ("close",) and ("update", 1) in events
