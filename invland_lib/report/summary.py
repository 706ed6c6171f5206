"""Tables computed from the bundle's results: the numbers behind the figures and the claims.

* :func:`reward_convergence_table`: per seed, episodes to a trailing mean of 0.8, the trailing
  mean at the paper's Fig. 3 episodes and the final means; plus a ``mean`` and a ``paper`` row
  (docs/reference.md §8.1, §8.2).
* :func:`measure_from_data`: the ``measured`` dict that :func:`invland_lib.report.claims.claims`
  judges, from the tables the notebooks write into ``data/`` for one profile;
  :func:`sweep_measures` is its part that one landing sweep gives (from its per-cell rates alone
  when its trials are not at hand), and :func:`seed_cells` the committable table of every trained
  seed's cells that the claims over seeds read.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.eval.stats import choose_window, is_finite_number, spearman, trailing_mean_rewards
from invland_lib.eval.sweep import summarize_rates
from invland_lib.experiments.efficiency import (
    BESIDE_METHOD,
    CHOICE_GRIDS,
    CHOICE_SAC_SOURCES,
    CLAIM_GRID,
    CLAIM_METHOD,
    CLAIM_SAC_SOURCE,
    ratio_choices,
)
from invland_lib.experiments.policy_region import trigger_boundary_tau
from invland_lib.facts import CONVERGENCE_LEVEL, PAPER_FIG3, PUBLISHED, REGIONS
from invland_lib.learn.training import episodes_to_reach

#: The episodes at which the paper's Fig. 3 mean curve is read (docs/reference.md §8.1).
CHECKPOINT_EPISODES = tuple(sorted(PAPER_FIG3))


def reward_convergence_table(
    logs: pd.DataFrame,
    window: int = 500,
    level: float = CONVERGENCE_LEVEL,
    episodes: Sequence[int] = CHECKPOINT_EPISODES,
) -> pd.DataFrame:
    """One row per seed, then ``mean`` (of the seeds) and ``paper`` (docs/reference.md §8.1 Fig. 3).

    Columns: ``run`` ("0", "1", ..., "mean", "paper"), ``seed`` (nullable int), ``n_episodes``,
    ``window`` (the trailing-mean window, :func:`choose_window`),
    ``episodes_to_0p8`` (first episode whose trailing mean reaches ``level``; NA if never; the
    ``mean`` row holds the mean over seeds that reached it), ``reward_at_<e>`` (trailing mean
    ending at episode e; NaN when the run is shorter than e or than one window),
    ``final_reward`` (mean of the last window), ``final_tau_trg_s`` and ``final_my_nmm``
    (mean over the triggered episodes of the last window).
    """
    win = choose_window(logs, window)
    wide = trailing_mean_rewards(logs, win)
    rows = []
    for seed, grp in logs.sort_values(["seed", "episode"]).groupby("seed", sort=True):
        rewards = grp["reward"].to_numpy(dtype=float)
        last = grp.tail(win)
        trig = last[last["triggered"].astype(bool)] if "triggered" in last else last
        reach = episodes_to_reach(rewards, level=level, window=win)
        row: dict[str, Any] = {
            "run": str(seed),
            "seed": int(seed),
            "n_episodes": int(len(grp)),
            "window": win,
            "episodes_to_0p8": reach,
        }
        col = wide[seed]
        for e in episodes:
            row[f"reward_at_{e}"] = float(col.get(e, np.nan)) if e in col.index else math.nan
        row["final_reward"] = float(last["reward"].mean())
        row["final_tau_trg_s"] = float(trig["tau_trg_s"].mean()) if "tau_trg_s" in trig and len(trig) else math.nan
        row["final_my_nmm"] = float(trig["my_nmm"].mean()) if "my_nmm" in trig and len(trig) else math.nan
        rows.append(row)
    table = pd.DataFrame(rows)
    value_cols = [c for c in table.columns if c.startswith(("reward_at_", "final_"))]
    reached = table["episodes_to_0p8"].dropna()
    mean_row = {
        "run": "mean",
        "seed": None,
        "n_episodes": int(table["n_episodes"].min()),
        "window": win,
        "episodes_to_0p8": float(reached.mean()) if len(reached) else None,
        **{c: float(table[c].mean()) for c in value_cols},
    }
    # A checkpoint counts in the mean only when every seed has reached it.
    for e in episodes:
        if table[f"reward_at_{e}"].isna().any():
            mean_row[f"reward_at_{e}"] = math.nan
    paper_row = {
        "run": "paper",
        "seed": None,
        "n_episodes": None,
        "window": None,
        "episodes_to_0p8": None,
        **{f"reward_at_{e}": PAPER_FIG3.get(e, math.nan) for e in episodes},
        "final_reward": math.nan,
        "final_tau_trg_s": PUBLISHED["tau_trg_mean_s"],
        "final_my_nmm": PUBLISHED["my_mean_nmm"],
    }
    table = pd.concat([table, pd.DataFrame([mean_row, paper_row])], ignore_index=True)
    table["seed"] = table["seed"].astype("Int64")
    table["n_episodes"] = table["n_episodes"].astype("Int64")
    table["window"] = table["window"].astype("Int64")
    table["episodes_to_0p8"] = pd.to_numeric(table["episodes_to_0p8"], errors="coerce").astype("Float64")
    return table


def conclusion_measures(rates: pd.DataFrame) -> dict[str, float]:
    """The figures that judge the paper's two stated conclusions (docs/reference.md §8.3), of a
    landing-rate table: the four-leg rate's Spearman correlation over the cells with V and with phi,
    the mean at V >= 3.0 m/s minus the mean at V <= 2.0 m/s, and, among the cells at V <= 2.5 m/s,
    the mean at phi <= 52.5 deg minus the mean at phi >= 67.5 deg (the limits:
    :mod:`invland_lib.report.claims`). A figure whose cells the grid lacks is left out."""
    from invland_lib.eval import regions as c  # the bounds the claims' rules name (docs/reference.md §8.3)

    v, phi, r = (rates[k].to_numpy(float) for k in ("v_mps", "phi_deg", "four_leg_rate"))
    m: dict[str, float] = {}
    rho_v, rho_phi = spearman(r, v), spearman(r, phi)
    if math.isfinite(rho_v) and math.isfinite(rho_phi):
        m["rate_v_spearman"], m["rate_phi_spearman"] = rho_v, rho_phi
    fast, slow = r[v >= c.DOMINANT_FAST_V_MPS - 1e-9], r[v <= c.DOMINANT_SLOW_V_MPS + 1e-9]
    if fast.size and slow.size:
        m["fast_minus_slow"] = float(fast.mean() - slow.mean())
    low_v = v <= c.ROBUST_V_MAX_MPS + 1e-9
    low = r[low_v & (phi <= c.ROBUST_LOW_PHI_MAX_DEG + 1e-9)]
    steep = r[low_v & (phi >= c.ROBUST_STEEP_PHI_MIN_DEG - 1e-9)]
    if low.size and steep.size:
        m["low_minus_steep_at_low_v"] = float(low.mean() - steep.mean())
    return m


def cell_trigger_measures(rates: pd.DataFrame) -> dict[str, float]:
    """The trigger and failure figures of a sweep from its per-cell rates alone (no trial table):
    the mean tau and My at the trigger over the triggered trials (each cell's mean weighted by its
    triggered trials) and the two-leg share of the non-four-leg trials. The same numbers as from the
    trials, since a cell's means cover its triggered trials and the two classes exclude each other."""
    n = rates["n"].to_numpy(float)
    m: dict[str, float] = {}
    if {"trigger_rate", "mean_tau_trg_s", "mean_my_nmm"} <= set(rates.columns):
        w = n * rates["trigger_rate"].to_numpy(float)
        tau, my = rates["mean_tau_trg_s"].to_numpy(float), rates["mean_my_nmm"].to_numpy(float)
        ok = (w > 0) & np.isfinite(tau) & np.isfinite(my)
        if ok.any():
            m["tau_trg_mean"] = float(np.sum(w[ok] * tau[ok]) / np.sum(w[ok]))
            m["my_mean"] = float(np.sum(w[ok] * my[ok]) / np.sum(w[ok]))
    failures = float(np.sum(n * (1.0 - rates["four_leg_rate"].to_numpy(float))))
    if failures > 0.5 and "two_leg_rate" in rates.columns:
        m["two_leg_share_of_failures"] = float(np.sum(n * rates["two_leg_rate"].to_numpy(float)) / failures)
    return m


def sweep_measures(rates: pd.DataFrame | None, trials: pd.DataFrame | None = None) -> dict[str, Any]:
    """The ``measured`` keys of one policy's landing sweep: from its per-cell ``rates`` the grid's
    mean and median, the region means, the weakest column, how often phi = 30 is a row's lowest
    cell and the figures of the paper's two conclusions (:func:`conclusion_measures`); from its
    ``trials`` the mean tau and My at the trigger and the two-leg share of the failures (from the
    rates, :func:`cell_trigger_measures`, when ``trials`` is None). Either table may be None (its
    keys are left out)."""
    m: dict[str, Any] = {}
    if rates is not None:
        s = summarize_rates(rates)
        m["rate_mean"] = s["mean_four_leg_rate"]
        m["rate_median"] = s["median_four_leg_rate"]
        for key in ("slow_steep_mean", "fast_mean"):
            if is_finite_number(s[key]):
                m[key] = s[key]
        shallow = rates[REGIONS["slow_shallow"].mask(rates.v_mps, rates.phi_deg)]["four_leg_rate"]
        if len(shallow):
            m["slow_shallow_mean"] = float(shallow.mean())
        phis = np.unique(rates["phi_deg"].to_numpy(float))
        if phis.size > 1 and np.isclose(phis.min(), PUBLISHED["weakest_phi_deg"]):
            m["weakest_phi"] = s["weakest_phi_deg"]
            wide = rates.pivot_table(index="v_mps", columns="phi_deg", values="four_leg_rate")
            col_weak = wide.columns[np.isclose(wide.columns.to_numpy(float), PUBLISHED["weakest_phi_deg"])][0]
            m["phi30_weakest_share"] = float((wide[col_weak] <= wide.min(axis=1) + 1e-12).mean())
        m.update(conclusion_measures(rates))
        m["n_cells"] = int(len(rates))
        if trials is None:
            m.update(cell_trigger_measures(rates))
            if "tau_trg_mean" in m:
                m["actions_source"] = "landing sweep"
    if trials is not None:
        trig = trials[trials["triggered"].astype(bool)]
        if len(trig):
            m["tau_trg_mean"] = float(trig["tau_trg_s"].mean())
            m["my_mean"] = float(trig["my_nmm"].mean())
            m["actions_source"] = "landing sweep"
        failures = trials[~trials["four_leg"].astype(bool)]
        if len(failures):
            m["two_leg_share_of_failures"] = float(failures["two_leg"].astype(bool).mean())
        m["n_trials"] = int(len(trials))
    return m


#: The per-cell columns of a landing-rate table that the sweep's claims read (:func:`sweep_measures`
#: without trials): :func:`seed_cells` keeps these, and a table of them is small enough to commit.
SEED_CELL_COLUMNS = (
    "v_mps",
    "phi_deg",
    "n",
    "four_leg_rate",
    "two_leg_rate",
    "trigger_rate",
    "mean_tau_trg_s",
    "mean_my_nmm",
)


def seed_cells(runs: Iterable[tuple[str, int, bool, pd.DataFrame]]) -> pd.DataFrame:
    """Every trained seed's landing-rate cells in one table, the input of the claims over seeds
    (:func:`invland_lib.report.claims.seed_verdicts_of_cells`): ``runs`` holds ``(preset, seed,
    chosen, rates)``; columns ``preset, seed, chosen`` and :data:`SEED_CELL_COLUMNS`."""
    frames = []
    for preset, seed, chosen, rates in runs:
        missing = [c for c in SEED_CELL_COLUMNS if c not in rates.columns]
        if missing:
            raise ValueError(f"landing-rate table of {preset} seed {seed} lacks column(s) {missing}")
        part = rates[list(SEED_CELL_COLUMNS)].copy()
        part.insert(0, "chosen", bool(chosen))
        part.insert(0, "seed", int(seed))
        part.insert(0, "preset", str(preset))
        frames.append(part)
    if not frames:
        raise ValueError("seed_cells needs at least one run")
    table = pd.concat(frames, ignore_index=True)
    per = table.drop_duplicates(["preset", "seed"])
    if len(per) != len(frames):
        raise ValueError("a (preset, seed) is given twice")
    chosen = per.groupby("preset")["chosen"].sum()
    if (chosen != 1).any():
        raise ValueError(f"each preset needs exactly one chosen seed: {chosen.to_dict()}")
    return table


#: The small tables of one preset and profile (``<stem>_<profile>.parquet``, or
#: ``<stem>_<preset>_<profile>.parquet``) that the claims' verdicts are judged from
#: (:func:`measure_from_data`): committed to git, they make every verdict re-derivable
#: (tests/report/test_rederive.py). The policy region is shown beside ``tau_trg`` only, and the trials are
#: not needed (:func:`cell_trigger_measures`), so neither large table is among them.
CLAIM_TABLES = ("reward_convergence", "landing_rates", "experiment_comparison", "efficiency")
#: The table of every trained seed's cells (:func:`seed_cells`), one per profile: the claims over seeds.
SEED_CELLS = "seed_cells"


def _ratio_measures(e: pd.DataFrame, method: str, where: Path) -> dict[str, Any]:
    """The claim's keys for ``method`` (``<method>_rollouts``, ``<method>_rollout_ratio`` or
    ``<method>_rollout_ratio_min``) from an efficiency table's row over the claim's grid and SAC count."""
    sel = e[(e["sac_source"] == CLAIM_SAC_SOURCE) & (e["method"] == method) & (e["grid"] == CLAIM_GRID)]
    if len(sel) > 1:
        raise ValueError(f"{where} holds {len(sel)} rows for {method} over {CLAIM_GRID}")
    if not len(sel):
        return {}
    row = sel.iloc[0]
    out: dict[str, Any] = {
        f"{method}_rollouts": {
            "per_condition_rollouts": float(row["rollouts"]),
            "sac_rollouts": float(row["sac_rollouts"]),
            "level": float(row["level"]),
            "sac_window": int(row["sac_window"]),
            "sac_seeds": int(row["sac_seeds"]),
            "sac_seeds_reached": int(row["sac_seeds_reached"]),
            "measured_runs": int(row["measured_runs"]),
        }
    }
    if "capped_share" in row and is_finite_number(row["capped_share"]):
        out[f"{method}_rollouts"]["capped_share"] = float(row["capped_share"])
    if is_finite_number(row["ratio_sac_to_per_condition"]):
        out[f"{method}_rollout_ratio"] = float(row["ratio_sac_to_per_condition"])
    elif is_finite_number(row["sac_run_episodes"]):
        out[f"{method}_rollout_ratio_min"] = float(row["sac_run_episodes"]) / float(row["rollouts"])
    return out


def measure_from_data(data_dir: str | os.PathLike[str], profile: str) -> dict[str, Any]:
    """The ``measured`` dict for :func:`invland_lib.report.claims.claims`, from ``data_dir/*_<profile>.parquet``.

    Reads whichever of these exist (a missing file leaves its keys out, so those claims come out
    "not tested"): ``reward_convergence_``, ``landing_rates_``, ``landing_trials_``,
    ``experiment_comparison_``, ``policy_region_`` and ``efficiency_<profile>.parquet`` (its row
    for :data:`~invland_lib.experiments.efficiency.CLAIM_METHOD` and ``BESIDE_METHOD`` over
    :data:`~invland_lib.experiments.efficiency.CLAIM_GRID`, with SAC's count to convergence, and the
    2 x 2 of :func:`~invland_lib.experiments.efficiency.ratio_choices`).
    """
    d = Path(data_dir)
    m: dict[str, Any] = {}

    def path(name: str) -> Path:
        return d / f"{name}_{profile}.parquet"

    if path("reward_convergence").exists():
        t = pd.read_parquet(path("reward_convergence"))
        seeds = t[~t["run"].isin(["mean", "paper"])]
        mean = t[t["run"] == "mean"]
        m["episodes_to_0p8"] = [None if pd.isna(e) else int(e) for e in seeds["episodes_to_0p8"]]
        m["run_lengths"] = [int(n) for n in seeds["n_episodes"]]
        m["final_rewards"] = [float(x) for x in seeds["final_reward"]]
        m["final_reward"] = float(np.mean(m["final_rewards"]))
        if len(mean) and is_finite_number(mean["reward_at_3000"].iloc[0]):
            m["reward_at_3000"] = float(mean["reward_at_3000"].iloc[0])
        taus = [float(x) for x in seeds["final_tau_trg_s"] if is_finite_number(x)]
        mys = [float(x) for x in seeds["final_my_nmm"] if is_finite_number(x)]
        if taus:
            m["tau_trg_per_seed"] = taus
        if mys:
            m["my_per_seed"] = mys
    m.update(
        sweep_measures(
            pd.read_parquet(path("landing_rates")) if path("landing_rates").exists() else None,
            pd.read_parquet(path("landing_trials")) if path("landing_trials").exists() else None,
        )
    )
    if path("experiment_comparison").exists():
        e = pd.read_parquet(path("experiment_comparison"))
        m["experiment_trials"] = [
            {
                "trial_id": str(r.trial_id),
                "V_mps": float(r.V_mps),
                "phi_deg": float(r.phi_deg),
                "outcome": str(r.outcome),
                "sim_four_leg_rate": float(r.sim_four_leg_rate),
            }
            for r in e.itertuples()
            if is_finite_number(r.sim_four_leg_rate)
        ]
        if not m["experiment_trials"]:
            del m["experiment_trials"]
    if path("policy_region").exists():
        b = trigger_boundary_tau(pd.read_parquet(path("policy_region")))["boundary_tau_s"].dropna()
        if len(b):
            m["trigger_boundary_tau_median"] = float(b.median())
    if path("efficiency").exists():
        e = pd.read_parquet(path("efficiency"))
        for method in (CLAIM_METHOD, BESIDE_METHOD):
            m.update(_ratio_measures(e, method, path("efficiency")))
        # The 2 x 2 needs the 21 x 17 grids and both SAC counts (a table made with other grids has none).
        has_choices = set(CHOICE_GRIDS.values()) <= set(e["grid"]) and set(CHOICE_SAC_SOURCES) <= set(e["sac_source"])
        methods = [x for x in (CLAIM_METHOD, BESIDE_METHOD) if x in set(e["method"])]
        if has_choices and methods:
            choices = ratio_choices(e, methods=methods)
            m["rollout_ratio_choices"] = [
                {
                    "method": str(r.method),
                    "runs_per_cell": int(r.runs_per_cell),
                    "sac_source": str(r.sac_source),
                    "ratio": float(r.ratio),
                }
                for r in choices.itertuples()
            ]
    return m
