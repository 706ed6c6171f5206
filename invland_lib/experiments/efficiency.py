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
  a coarser 6 x 5 grid);
* :func:`per_condition_grid`: run EPHE and/or PGPE at every cell of a (V, phi) grid, in parallel,
  with the seeds a study (:mod:`invland_lib.experiments.study`) gives the same cells, and
  :func:`per_condition_from_study`: the same table from a finished study's ``results.parquet``.

The claim of docs/reference.md §8.6 is judged on :data:`CLAIM_METHOD` (PGPE, the method the paper
names) over :data:`CLAIM_GRID` (the Fig. 4a grid with the authors' three runs per cell), with
:data:`BESIDE_METHOD` (EPHE, the method the authors' code ran, §13) beside it. The ratio rests on
two choices the paper does not state, the runs per cell and SAC's count; :func:`ratio_choices`
gives it for each of the 2 x 2 (:data:`CHOICE_GRIDS` x :data:`CHOICE_SAC_SOURCES`) with the
direction of its difference from the paper's, and ``capped_share`` (in every row of
:func:`efficiency_table`) the share of a method's runs that stopped at the episode cap, whose
rollouts the cap, not convergence, sets.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.eval.parallel import parallel_map
from invland_lib.eval.sweep import trial_seed
from invland_lib.facts import CONVERGENCE_LEVEL, PUBLISHED
from invland_lib.learn.percondition import METHODS, run_condition
from invland_lib.learn.percondition.pgpe import PGPESettings
from invland_lib.learn.percondition.problem import ConditionResult, EPHESettings
from invland_lib.learn.training import episodes_to_reach

# name -> (cells, runs per cell). docs/reference.md §8.3 (21 x 17 map), §13 (three runs per cell).
GRIDS: dict[str, tuple[int, int]] = {
    "21x17, 1 run per cell": (21 * 17, 1),
    "21x17, 3 runs per cell (authors)": (21 * 17, 3),
    "6x5, 1 run per cell": (6 * 5, 1),
}
ROLLOUT_COUNTS = ("rollouts_to_convergence", "rollouts_total")
#: The grid and method the claims table judges the 14 % against: PGPE, the method the paper names
#: (docs/reference.md §8.6), and EPHE, the one the authors' code ran (§13), beside it.
CLAIM_GRID = "21x17, 3 runs per cell (authors)"
CLAIM_METHOD = "pgpe"
BESIDE_METHOD = "ephe"
#: The choices the paper leaves open (docs/reference.md §13), two values each: the runs per cell on
#: the 21 x 17 map (runs per cell -> grid name) and SAC's count (its measured episodes to
#: convergence, or the paper's about 3000 episodes; :data:`SAC_SOURCES`).
CHOICE_GRIDS: dict[int, str] = {1: "21x17, 1 run per cell", 3: CLAIM_GRID}
CHOICE_SAC_SOURCES = ("convergence", "paper")
#: The columns of a per-condition results table (one row per run; a ConditionResult summary).
RESULT_COLUMNS = tuple(k for k in ConditionResult.__dataclass_fields__ if k != "rollouts")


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

    ``results`` holds one row per measured run (a :class:`~invland_lib.learn.percondition.problem.ConditionResult`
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
        "capped_share": capped_share(results),
    }


def capped_share(results: pd.DataFrame) -> float:
    """Share of the runs that stopped at the episode cap instead of converging (``converged`` False,
    docs/reference.md §13: 15 episodes of 6 rollouts); NaN when the table has no ``converged`` column.
    A capped run's rollouts are the cap's, so a high share means the cap, not the method, sets the count."""
    if "converged" not in results.columns or results.empty:
        return math.nan
    return float(1.0 - results["converged"].astype(bool).mean())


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
    source: str | None = None,
) -> pd.DataFrame:
    """One row per (method, grid): the per-condition method's rollouts, SAC's and their ratio.

    ``level`` is the grid mean SAC must reach; by default each method's own measured grid-mean
    four-leg rate (so SAC is asked for the coverage that method achieved). SAC's count is the mean
    over the seeds that reached the level (``sac_seeds_reached`` of ``sac_seeds``); the ratio
    SAC / per-condition is NaN if no seed reached it (``sac_run_episodes``, the shortest SAC run,
        then bounds SAC's count from below). ``sac_rollouts`` instead fixes SAC's count (e.g. the
    paper's "about 3000 episodes", docs/reference.md §8.1); then ``sac_log`` may be None.
    ``source`` labels the rows (column ``sac_source``; default "fixed" or "log").
    """
    _check_results(results, count)
    if sac_log is None and sac_rollouts is None:
        raise ValueError("give a SAC log (sac_log) or a fixed SAC count (sac_rollouts)")
    if sac_rollouts is not None and not (math.isfinite(sac_rollouts) and sac_rollouts > 0):
        raise ValueError(f"sac_rollouts must be > 0, got {sac_rollouts!r}")
    grids = GRIDS if grids is None else grids
    if not grids:
        raise ValueError("grids is empty")
    run_episodes = math.nan
    if sac_log is not None and sac_rollouts is None and len(sac_log):
        seeds = sac_log["seed"] if "seed" in sac_log.columns else pd.Series(0, index=sac_log.index)
        run_episodes = float(sac_log.groupby(seeds)["episode"].max().min())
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
                    "sac_source": source or ("fixed" if sac_rollouts is not None else "log"),
                    "grid": name,
                    "cells": cells,
                    "runs_per_cell": runs_per_cell,
                    **pc,
                    "level": target,
                    "sac_column": column,
                    "sac_window": int(window),
                    "sac_seeds": len(reach),
                    "sac_seeds_reached": int(reach.notna().sum()),
                    "sac_run_episodes": run_episodes,
                    "sac_rollouts": sac,
                    "ratio_sac_to_per_condition": sac / pc["rollouts"] if math.isfinite(sac) else math.nan,
                }
            )
    return pd.DataFrame(rows)


#: SAC's three counts in :func:`efficiency_tables` (column ``sac_source``).
SAC_SOURCES = {
    "convergence": f"SAC's episodes until its trailing-mean reward reached {CONVERGENCE_LEVEL:g} (reference §8.1)",
    "coverage": "SAC's episodes until its trailing four-leg rate reached the method's grid-mean four-leg rate",
    "paper": f"the paper's SAC count, about {PUBLISHED['convergence_episodes']:g} episodes (reference §8.1, §13)",
}
#: The SAC count the claims table uses (docs/reference.md §13: the 14 % compares SAC's rollouts to
#: convergence, "about 3000 episodes", with the per-condition method's).
CLAIM_SAC_SOURCE = "convergence"


def efficiency_tables(
    results: pd.DataFrame,
    sac_log: pd.DataFrame,
    grids: dict[str, tuple[int, int]] | None = None,
    window: int = 500,
    count: str = "rollouts_to_convergence",
) -> pd.DataFrame:
    """:func:`efficiency_table` with each of SAC's counts of :data:`SAC_SOURCES`: ``convergence``
    (the trailing-mean reward reaches ``CONVERGENCE_LEVEL``, as the convergence claim counts it),
    ``coverage`` (the trailing four-leg rate reaches the method's grid mean) and ``paper`` (fixed
    at the paper's about 3000 episodes). The trailing window is
    :func:`invland_lib.report.summary.choose_window` of ``window`` (a quarter of short runs)."""
    from invland_lib.eval.stats import choose_window

    win = choose_window(sac_log, window)
    common = {"grids": grids, "count": count, "window": win}
    return pd.concat(
        [
            efficiency_table(
                results, sac_log, level=CONVERGENCE_LEVEL, column="reward", source="convergence", **common
            ),
            efficiency_table(results, sac_log, column="four_leg", source="coverage", **common),
            efficiency_table(
                results, None, sac_rollouts=float(PUBLISHED["convergence_episodes"]), source="paper", **common
            ),
        ],
        ignore_index=True,
    )


RATIO_CHOICE_COLUMNS = [
    "method",
    "runs_per_cell",
    "sac_source",
    "per_condition_rollouts",
    "sac_rollouts",
    "ratio",
    "ratio_min",
    "direction",
    "capped_share",
    "claim_choice",
]


def direction_of(ratio: float, paper: float = float(PUBLISHED["rollout_ratio"])) -> str:
    """How a measured SAC / per-condition ratio differs from the paper's: "SAC more efficient than
    claimed" below it, "SAC less efficient than claimed" above it, "as claimed" equal, "" if NaN."""
    if not math.isfinite(ratio):
        return ""
    if math.isclose(ratio, paper, rel_tol=1e-9):
        return "as claimed"
    return "SAC more efficient than claimed" if ratio < paper else "SAC less efficient than claimed"


def ratio_choices(table: pd.DataFrame, methods: Sequence[str] | None = None) -> pd.DataFrame:
    """The rollout ratio for each of the 2 x 2 unstated choices, per method, from :func:`efficiency_tables`.

    One row per (method, runs per cell in :data:`CHOICE_GRIDS`, SAC count in
    :data:`CHOICE_SAC_SOURCES`): the per-condition total, SAC's count, ``ratio`` = SAC / per-condition
    (NaN if no SAC seed converged; ``ratio_min`` then bounds it by SAC's run length), the
    ``direction`` of its difference from the paper's ratio (:func:`direction_of`), the method's
    ``capped_share`` and ``claim_choice`` (the claims table's: :data:`CLAIM_GRID`, :data:`CLAIM_SAC_SOURCE`).
    Methods: ``methods`` or every method of the table, :data:`CLAIM_METHOD` first.
    """
    needed = {"sac_source", "grid", "method", "rollouts", "sac_rollouts", "ratio_sac_to_per_condition"}
    missing = sorted(needed - set(table.columns))
    if missing:
        raise ValueError(f"efficiency table lacks column(s) {missing}; pass efficiency_tables()")
    present = list(dict.fromkeys(table["method"]))
    chosen = list(methods) if methods is not None else sorted(present, key=lambda m: m != CLAIM_METHOD)
    rows = []
    for method in chosen:
        for runs_per_cell, grid in CHOICE_GRIDS.items():
            for source in CHOICE_SAC_SOURCES:
                sel = table[(table["method"] == method) & (table["grid"] == grid) & (table["sac_source"] == source)]
                if len(sel) != 1:
                    raise ValueError(
                        f"the efficiency table has {len(sel)} rows for {method!r}, grid {grid!r}, SAC count {source!r}"
                    )
                r = sel.iloc[0]
                ratio = float(r["ratio_sac_to_per_condition"])
                run_len = float(r["sac_run_episodes"]) if "sac_run_episodes" in r else math.nan
                rows.append(
                    {
                        "method": method,
                        "runs_per_cell": runs_per_cell,
                        "sac_source": source,
                        "per_condition_rollouts": float(r["rollouts"]),
                        "sac_rollouts": float(r["sac_rollouts"]),
                        "ratio": ratio,
                        "ratio_min": run_len / float(r["rollouts"]) if not math.isfinite(ratio) else math.nan,
                        "direction": direction_of(ratio),
                        "capped_share": float(r["capped_share"]) if "capped_share" in r else math.nan,
                        "claim_choice": grid == CLAIM_GRID and source == CLAIM_SAC_SOURCE,
                    }
                )
    return pd.DataFrame(rows, columns=RATIO_CHOICE_COLUMNS)


def ratio_choice_values(choices: pd.DataFrame) -> dict[str, Any]:
    """What the ``ratio_choices`` sentence says, from :func:`ratio_choices`: per method, each choice's
    ratio (or its lower bound), the directions of their differences from the paper's ratio and the
    share of the method's runs stopped by the episode cap."""
    methods = []
    for method, grp in choices.groupby("method", sort=False):
        methods.append(
            {
                "method": method,
                "choices": grp[["runs_per_cell", "sac_source", "ratio", "ratio_min"]].to_dict("records"),
                "directions": sorted(set(grp["direction"]) - {""}),
                "capped_share": float(grp["capped_share"].iloc[0]),
            }
        )
    return {"methods": methods, "paper_ratio": float(PUBLISHED["rollout_ratio"])}


# ------------------------------------------------------------------------------ running a grid
def condition_seed(run: int, cell: int) -> int:
    """Seed of per-condition run ``run`` at grid cell ``cell`` (row-major over V, then phi); the
    study and :func:`per_condition_grid` use it, so both fly the same rollouts for the same cell."""
    return trial_seed(int(run), int(cell), 0, stream=31)


def condition_run(cfg: dict[str, Any]) -> ConditionResult:
    """One per-condition run from a task config (keys ``method, v_mps, phi_deg, run, run_seed,
    eval_landings, max_episodes, env``); EPHE's stopping budget is PGPE's generation cap."""
    protocol = EPHESettings(eval_landings=cfg["eval_landings"], max_episodes=cfg["max_episodes"])
    if cfg["method"] == "ephe":
        options: dict[str, Any] = {"settings": protocol}
    else:
        options = {"settings": PGPESettings(max_generations=cfg["max_episodes"], protocol=protocol)}
    return run_condition(
        (cfg["v_mps"], cfg["phi_deg"]),
        method=cfg["method"],
        run=cfg["run"],
        seed=cfg["run_seed"],
        env_kwargs=cfg["env"],
        **options,
    )


def _summary(cfg: dict[str, Any]) -> dict[str, Any]:
    return condition_run(cfg).summary()


def _positive(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def per_condition_grid(
    v_values: Sequence[float],
    phi_values: Sequence[float],
    methods: Sequence[str] = METHODS,
    runs: Sequence[int] = (0,),
    env_kwargs: dict[str, Any] | None = None,
    eval_landings: int = 20,
    max_episodes: int = 15,
    workers: int = 1,
    progress: bool = False,
) -> pd.DataFrame:
    """Every (method, run, V, phi) of a grid: one :func:`condition_run` each, ``workers`` at a time.

    ``runs`` are run indices: run ``r`` starts from tau_0 = TAU0_CHOICES_S[r % 3] (docs/reference.md
    §13; 0, 1, 2 are the authors' three runs per cell) and is seeded by :func:`condition_seed`.
    Returns one row per run with :data:`RESULT_COLUMNS`, in (method, run, V, phi) order.
    """
    v = [float(x) for x in v_values]
    phi = [float(x) for x in phi_values]
    for name, values in (("v_values", v), ("phi_values", phi), ("methods", list(methods)), ("runs", list(runs))):
        if not values:
            raise ValueError(f"{name} is empty")
    for m in methods:
        if m not in METHODS:
            raise ValueError(f"unknown method {m!r} in methods; choose from {list(METHODS)}")
    for r in runs:
        if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 0:
            raise ValueError(f"runs must hold non-negative integers, got {r!r}")
    eval_landings = _positive("eval_landings", eval_landings)
    max_episodes = _positive("max_episodes", max_episodes)
    jobs = [
        {
            "method": m,
            "v_mps": vi,
            "phi_deg": pj,
            "run": int(r),
            "run_seed": condition_seed(int(r), i * len(phi) + j),
            "eval_landings": eval_landings,
            "max_episodes": max_episodes,
            "env": dict(env_kwargs or {}),
        }
        for m in methods
        for r in runs
        for i, vi in enumerate(v)
        for j, pj in enumerate(phi)
    ]
    rows = parallel_map(_summary, jobs, workers, progress, desc="per-condition", unit="run")
    return pd.DataFrame(rows, columns=list(RESULT_COLUMNS))


def per_condition_from_study(table: pd.DataFrame) -> pd.DataFrame:
    """The per-condition runs of a study's ``results.parquet`` (finished EPHE/PGPE tasks), with
    :data:`RESULT_COLUMNS` (the study's ``seed`` is the run index; ``run_seed`` is not kept there).

    A ValueError when the table has no finished per-condition task or lacks a column.
    """
    if "kind" not in table.columns or "status" not in table.columns:
        raise ValueError("not a study results table: it lacks the columns 'kind' and 'status'")
    rows = table[table["kind"].isin(METHODS) & table["status"].isin(["done", "skipped"])]
    if rows.empty:
        raise ValueError(f"the study results hold no finished per-condition ({'/'.join(METHODS)}) task")
    missing = sorted({"method", "v_mps", "phi_deg", "run", *ROLLOUT_COUNTS, "four_leg_rate"} - set(rows.columns))
    if missing:
        raise ValueError(f"the study results lack column(s) {missing}")
    out = rows.reindex(columns=list(RESULT_COLUMNS)).reset_index(drop=True)
    for col in ("v_mps", "phi_deg", "four_leg_rate", *ROLLOUT_COUNTS):
        out[col] = out[col].astype(float)
    out["run"] = out["run"].astype("int64")
    return out


def efficiency_values(
    table: pd.DataFrame, grid: str = CLAIM_GRID, method: str = CLAIM_METHOD, source: str = CLAIM_SAC_SOURCE
) -> dict[str, Any]:
    """What the ``efficiency`` sentence says: the row of :func:`efficiency_tables` for one ``grid``,
    ``method`` and SAC count ``source`` ("convergence" or "coverage"), with ``reached`` (some SAC seed
    got there) and, when none did, ``bound`` (SAC's run length over the per-condition total, a lower
    bound of the ratio), beside the paper's ratio (docs/reference.md §8.6)."""
    if source not in ("convergence", "coverage"):
        raise ValueError(f"source must be 'convergence' or 'coverage', got {source!r}")
    sel = table[(table["sac_source"] == source) & (table["grid"] == grid) & (table["method"] == method)]
    if len(sel) != 1:
        raise ValueError(f"the efficiency table has {len(sel)} {source} rows for {method!r} over grid {grid!r}")
    r = sel.iloc[0].to_dict()
    reached = math.isfinite(r["ratio_sac_to_per_condition"])
    run = r.get("sac_run_episodes", math.nan)
    return {
        **r,
        "name": method.upper(),
        "reached": reached,
        "bound": math.nan if reached or not math.isfinite(run) else run / r["rollouts"],
        "paper_ratio": float(PUBLISHED["rollout_ratio"]),
    }
