"""Rollout counts of the per-condition methods (EPHE, PGPE) against SAC's (docs/reference.md §8.6).

The paper says deep RL needed about 14 % of the rollouts of the earlier per-condition method to
cover similar conditions, without saying how many conditions or runs per condition went into that
count (docs/reference.md §8.6, §13). These functions make the count explicit for any choice:

* :func:`per_condition_rollouts`: the per-condition method's total over a grid of ``n_cells`` cells
  with ``runs_per_cell`` runs each, from measured runs (extrapolated from the mean rollouts per run
  when fewer runs were measured than the grid holds);
* :func:`sac_episodes_to_reach`: the SAC episode at which the trailing-window mean of a logged
  column (``four_leg`` by default) first reaches a level, per seed. SAC draws V and phi uniformly
  over the map (docs/reference.md §7), so the trailing four-leg rate estimates the grid mean of
  the exploring policy; one SAC episode is one rollout;
* :func:`efficiency_table`: both, and their ratio SAC / per-condition, for named grids
  (:data:`GRIDS`: the 21 x 17 map with one run per cell, with the authors' three runs per cell, and
  a coarser 6 x 5 grid).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.learn.training import episodes_to_reach

# name -> (cells, runs per cell). docs/reference.md §8.3 (21 x 17 map), §13 (three runs per cell).
GRIDS: dict[str, tuple[int, int]] = {
    "21x17, 1 run per cell": (21 * 17, 1),
    "21x17, 3 runs per cell (authors)": (21 * 17, 3),
    "6x5, 1 run per cell": (6 * 5, 1),
}
ROLLOUT_COUNTS = ("rollouts_to_convergence", "rollouts_total")


def _check_results(results: pd.DataFrame, count: str) -> None:
    if count not in ROLLOUT_COUNTS:
        raise ValueError(f"count must be one of {list(ROLLOUT_COUNTS)}, got {count!r}")
    needed = {"method", "v_mps", "phi_deg", "run", count, "four_leg_rate"}
    missing = sorted(needed - set(results.columns))
    if missing:
        raise ValueError(f"per-condition results lack column(s) {missing}")
    if results.empty:
        raise ValueError("per-condition results are empty")


def grid_mean_four_leg(results: pd.DataFrame) -> float:
    """Mean over cells of each cell's four-leg rate (averaged over its runs)."""
    return float(results.groupby(["v_mps", "phi_deg"])["four_leg_rate"].mean().mean())


def per_condition_rollouts(
    results: pd.DataFrame, n_cells: int, runs_per_cell: int, count: str = "rollouts_to_convergence"
) -> dict[str, Any]:
    """Total rollouts of one per-condition method over ``n_cells`` x ``runs_per_cell`` runs.

    ``results`` holds one row per measured run (a :class:`~invland_lib.learn.ephe.ConditionResult`
    summary). The total is the mean of ``count`` per run times the number of runs the grid holds;
    ``extrapolated`` says whether that number differs from the runs measured.
    """
    _check_results(results, count)
    for name, value in (("n_cells", n_cells), ("runs_per_cell", runs_per_cell)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if results["method"].nunique() != 1:
        raise ValueError(f"results mix methods {sorted(results['method'].unique())}; pass one method at a time")
    per_run = float(results[count].mean())
    runs = int(n_cells) * int(runs_per_cell)
    return {
        "method": str(results["method"].iloc[0]),
        "count": count,
        "measured_runs": len(results),
        "rollouts_per_run": per_run,
        "runs": runs,
        "rollouts": per_run * runs,
        "extrapolated": runs != len(results),
        "grid_mean_four_leg": grid_mean_four_leg(results),
    }


def sac_episodes_to_reach(log: pd.DataFrame, level: float, column: str = "four_leg", window: int = 500) -> pd.Series:
    """Per seed of a SAC log (``episodes.parquet``; one or many seeds): the first episode at which the
    trailing ``window``-episode mean of ``column`` reaches ``level`` (NaN if never)."""
    if column not in log.columns or "episode" not in log.columns:
        raise ValueError(f"SAC log needs columns 'episode' and {column!r}; it has {sorted(log.columns)}")
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"window must be a positive integer, got {window!r}")
    if not math.isfinite(level):
        raise ValueError(f"level must be finite, got {level!r}")
    seeds = log["seed"] if "seed" in log.columns else pd.Series(0, index=log.index)
    out = {}
    for seed, part in log.groupby(seeds, sort=True):
        values = part.sort_values("episode")[column].astype(float).to_numpy()
        hit = episodes_to_reach(values, level=level, window=int(window))
        out[seed] = math.nan if hit is None else float(hit)
    return pd.Series(out, name="episodes_to_reach", dtype=float).rename_axis("seed")


def efficiency_table(
    results: pd.DataFrame,
    sac_log: pd.DataFrame | None,
    level: float | None = None,
    grids: dict[str, tuple[int, int]] | None = None,
    count: str = "rollouts_to_convergence",
    column: str = "four_leg",
    window: int = 500,
    sac_rollouts: float | None = None,
) -> pd.DataFrame:
    """One row per (method, grid): the per-condition method's rollouts, SAC's and their ratio.

    ``level`` is the grid mean SAC must reach; by default each method's own measured grid-mean
    four-leg rate (so SAC is asked for the coverage that method achieved). SAC's count is the mean
    over the seeds that reached the level (``sac_seeds_reached`` of ``sac_seeds``); the ratio
    SAC / per-condition is NaN if no seed reached it. ``sac_rollouts`` instead fixes SAC's count
    (e.g. the paper's "about 3000 episodes", docs/reference.md §8.1); then ``sac_log`` may be None.
    """
    _check_results(results, count)
    if sac_log is None and sac_rollouts is None:
        raise ValueError("give a SAC log (sac_log) or a fixed SAC count (sac_rollouts)")
    if sac_rollouts is not None and not (math.isfinite(sac_rollouts) and sac_rollouts > 0):
        raise ValueError(f"sac_rollouts must be > 0, got {sac_rollouts!r}")
    grids = GRIDS if grids is None else grids
    if not grids:
        raise ValueError("grids is empty")
    rows = []
    for _, part in results.groupby("method", sort=True):
        target = grid_mean_four_leg(part) if level is None else float(level)
        if sac_rollouts is None:
            reach = sac_episodes_to_reach(sac_log, target, column=column, window=window)
            sac = float(reach.mean()) if reach.notna().any() else math.nan
        else:
            reach, sac = pd.Series(dtype=float), float(sac_rollouts)
        for name, (cells, runs_per_cell) in grids.items():
            pc = per_condition_rollouts(part, cells, runs_per_cell, count=count)
            rows.append(
                {
                    "grid": name,
                    "cells": cells,
                    "runs_per_cell": runs_per_cell,
                    **pc,
                    "level": target,
                    "sac_column": column,
                    "sac_window": int(window),
                    "sac_seeds": len(reach),
                    "sac_seeds_reached": int(reach.notna().sum()),
                    "sac_rollouts": sac,
                    "ratio_sac_to_per_condition": sac / pc["rollouts"] if math.isfinite(sac) else math.nan,
                }
            )
    return pd.DataFrame(rows)
