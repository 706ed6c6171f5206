"""The statistics the rate tables are judged with: Wilson intervals for a rate, a cluster bootstrap
for a difference between two arms of training seeds (docs/reference.md §7.1), Spearman's rank
correlation over grid cells (§8.3), and the trailing-mean reward of a training log (§8.1)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

WILSON_Z = 1.959963984540054  # two-sided 95%


N_RESAMPLES = 2000  # bootstrap resamples: the 2.5 % and 97.5 % percentiles move by ~0.002 between generator seeds


CONFIDENCE = 0.95


def wilson_interval(successes: int, n: int, z: float = WILSON_Z) -> tuple[float, float]:
    """Wilson score interval for a binomial rate (stays inside [0, 1], sane at 0 and n)."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # min/max: at k = 0 or n rounding would otherwise put a bound 1e-17 on the wrong side of p.
    return max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half))


def check_count(name: str, value: Any, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def cluster_bootstrap(
    dr: np.ndarray,
    no_dr: np.ndarray,
    pooled: Sequence[bool] | np.ndarray,
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
    confidence: float = CONFIDENCE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """DR-minus-no-DR effect per level and pooled, with a cluster bootstrap percentile interval
    (docs/reference.md §7.1).

    ``dr`` and ``no_dr`` hold the outcomes (1 = four-leg landing) as ``(seeds, levels, approaches)``:
    every seed of both arms flew the same approaches, in the same order, at every level. The effect
    at a level is the mean over an arm's seeds of each seed's rate, DR minus no-DR; the pooled
    effect is the mean of the level effects where ``pooled`` is true (NaN where none is). Each of
    ``n_resamples`` resamples draws the seeds with replacement within each arm and, independently,
    the approaches with replacement, an approach keeping all its levels and policies (the
    cluster). Returns ``(effect, low, high)``, each of length ``levels + 1`` (the pooled value
    last); ``low``/``high`` are the ``(1 -+ confidence) / 2`` percentiles. Same inputs and ``seed``,
    same output.
    """
    arms = {}
    for name, arr in (("dr", dr), ("no_dr", no_dr)):
        a = np.asarray(arr, dtype=float)
        if a.ndim != 3:
            raise ValueError(f"{name} must be a (seeds, levels, approaches) array, got shape {a.shape}")
        if a.shape[0] == 0:
            raise ValueError(f"the {name} arm has no seeds")
        if a.shape[2] == 0:
            raise ValueError(f"the {name} arm has no approaches")
        if not np.isin(a, (0.0, 1.0)).all():
            raise ValueError(f"{name} must hold outcomes 0 or 1")
        arms[name] = a
    if arms["dr"].shape[1:] != arms["no_dr"].shape[1:]:
        raise ValueError(
            f"the arms flew different designs: (levels, approaches) {arms['dr'].shape[1:]} with DR, "
            f"{arms['no_dr'].shape[1:]} without; both must fly the same approaches at the same levels"
        )
    n_levels, n_app = arms["dr"].shape[1:]
    mask = np.asarray(pooled, dtype=bool)
    if mask.shape != (n_levels,):
        raise ValueError(f"pooled must hold one flag per level ({n_levels}), got shape {mask.shape}")
    n_resamples = check_count("n_resamples", n_resamples)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")

    def with_pooled(per_level: np.ndarray) -> np.ndarray:  # (..., levels) -> (..., levels + 1)
        pool = per_level[..., mask].mean(axis=-1) if mask.any() else np.full(per_level.shape[:-1], np.nan)
        return np.concatenate([per_level, pool[..., None]], axis=-1)

    effect = with_pooled(arms["dr"].mean(axis=(0, 2)) - arms["no_dr"].mean(axis=(0, 2)))
    rng = np.random.default_rng(seed)
    # Resampled approaches as counts (one row per resample), shared by both arms: the clusters.
    w_app = rng.multinomial(n_app, np.full(n_app, 1.0 / n_app), size=n_resamples) / n_app
    boot = np.zeros((n_resamples, n_levels))
    for sign, a in ((1.0, arms["dr"]), (-1.0, arms["no_dr"])):
        n_seeds = a.shape[0]
        w_seed = rng.multinomial(n_seeds, np.full(n_seeds, 1.0 / n_seeds), size=n_resamples) / n_seeds
        rates = np.einsum("sla,ba->bsl", a, w_app)  # each seed's rate at each level, per resample
        boot += sign * np.einsum("bs,bsl->bl", w_seed, rates)
    alpha = 1.0 - confidence
    low, high = np.quantile(with_pooled(boot), [alpha / 2, 1 - alpha / 2], axis=0)
    return effect, low, high


def is_finite_number(x: Any) -> bool:
    """True when ``x`` converts to a finite float (None, NaN, inf and non-numbers give False)."""
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def choose_window(logs: pd.DataFrame, window: int = 500) -> int:
    """The trailing-mean window: ``window``, or a quarter of the shortest run when runs are short.

    A run needs at least two windows for its curve to show anything; shorter runs get
    ``max(10, shortest // 4)`` (a 600-episode run gets 150, a 3000-episode run keeps 500).
    """
    if not isinstance(window, (int, np.integer)) or isinstance(window, bool) or window < 1:
        raise ValueError(f"window must be a positive integer, got {window!r}")
    if logs.empty:
        raise ValueError("the training log is empty")
    shortest = int(logs.groupby("seed")["episode"].size().min())
    if shortest >= 2 * window:
        return int(window)
    return int(max(1, min(window, max(10, shortest // 4))))


def trailing_mean_rewards(logs: pd.DataFrame, window: int, min_periods: int | None = None) -> pd.DataFrame:
    """Wide table: index = episode, one column per seed, the mean reward of the last ``window`` episodes.

    ``min_periods`` defaults to ``window`` (NaN until a full window exists, as
    :func:`invland_lib.learn.training.episodes_to_reach` counts).
    """
    missing = {"seed", "episode", "reward"} - set(logs.columns)
    if missing:
        raise ValueError(f"training log lacks column(s) {sorted(missing)}")
    min_periods = window if min_periods is None else min_periods
    out = {}
    for seed, grp in logs.sort_values(["seed", "episode"]).groupby("seed", sort=True):
        series = pd.Series(grp["reward"].to_numpy(dtype=float), index=grp["episode"].to_numpy())
        out[seed] = series.rolling(window, min_periods=min_periods).mean()
    wide = pd.DataFrame(out)
    wide.index.name = "episode"
    return wide


def spearman(x, y) -> float:
    """Spearman's rank correlation of two equal-length sequences (ties get their mean rank); NaN
    when either is constant."""
    a, b = pd.Series(np.asarray(x, float)).rank(), pd.Series(np.asarray(y, float)).rank()
    if len(a) != len(b):
        raise ValueError(f"spearman needs sequences of one length, got {len(a)} and {len(b)}")
    if len(a) < 2 or a.nunique() < 2 or b.nunique() < 2:
        return math.nan
    return float(np.corrcoef(a, b)[0, 1])
