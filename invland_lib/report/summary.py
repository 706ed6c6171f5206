"""Tables computed from the bundle's results: the numbers behind the figures and the claims.

* :func:`reward_convergence_table`: per seed, episodes to a trailing mean of 0.8, the trailing
  mean at the paper's Fig. 3 episodes and the final means; plus a ``mean`` and a ``paper`` row
  (docs/reference.md §8.1, §8.2).
* :func:`measure_from_data`: the ``measured`` dict that :func:`invland_lib.report.claims.claims`
  judges, from the tables the notebooks write into ``data/`` for one profile;
  :func:`sweep_measures` is its part that one landing sweep gives (from its per-cell rates alone
  when its trials are not at hand), and :func:`seed_cells` the committable table of every trained
  seed's cells that the claims over seeds read;
* :func:`write_summary`: ``data/summary_<profile>.parquet``, the key/value figures that README's
  results block shows (:func:`summary_values`), built on :func:`measure_from_data`'s values.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.eval.stats import choose_window, is_finite_number, spearman, trailing_mean_rewards
from invland_lib.eval.sweep import all_or_nothing_share, summarize_rates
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
from invland_lib.provenance import provenance, read_parquet_provenance, sha256_file, write_parquet_atomic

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
    size, mean and median, the share of its cells that are exactly 0 or 1, the region means, the
    weakest column, how often phi = 30 is a row's lowest cell and the figures of the paper's two
    conclusions (:func:`conclusion_measures`); from its ``trials`` the mean tau and My at the
    trigger and the two-leg share of the failures (from the rates,
    :func:`cell_trigger_measures`, when ``trials`` is None). Either table may be None (its keys
    are left out)."""
    m: dict[str, Any] = {}
    if rates is not None:
        s = summarize_rates(rates)
        m["rate_mean"] = s["mean_four_leg_rate"]
        m["rate_median"] = s["median_four_leg_rate"]
        m["weakest_phi_deg"] = s["weakest_phi_deg"]
        m["all_or_nothing_share"] = all_or_nothing_share(rates)
        m["n_v"], m["n_phi"] = int(rates["v_mps"].nunique()), int(rates["phi_deg"].nunique())
        m["trials_per_cell"] = int(rates["n"].min())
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


#: The per-seed figures of a reward-convergence table that the claims and the README read.
SEED_CONVERGENCE_FIELDS = (
    "n_episodes",
    "window",
    "episodes_to_0p8",
    "reward_at_3000",
    "final_reward",
    "final_tau_trg_s",
    "final_my_nmm",
)


def seed_convergence(table: pd.DataFrame) -> list[dict[str, Any]]:
    """One dict per training seed of a :func:`reward_convergence_table` (its ``seed`` and
    :data:`SEED_CONVERGENCE_FIELDS`; a figure the run did not reach, such as episodes to 0.8, is None)."""
    rows = []
    for r in table[~table["run"].isin(["mean", "paper"])].to_dict("records"):
        row: dict[str, Any] = {"seed": int(r["seed"])}
        for key in SEED_CONVERGENCE_FIELDS:
            x = r.get(key)
            integer = key in ("n_episodes", "window", "episodes_to_0p8")
            row[key] = None if not is_finite_number(x) else (int(x) if integer else float(x))
        rows.append(row)
    return rows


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
        mean = t[t["run"] == "mean"]
        rows = seed_convergence(t)
        m["seed_convergence"] = rows
        m["episodes_to_0p8"] = [r["episodes_to_0p8"] for r in rows]
        m["run_lengths"] = [r["n_episodes"] for r in rows]
        m["final_rewards"] = [r["final_reward"] for r in rows]
        m["final_reward"] = float(np.mean(m["final_rewards"]))
        if len(mean) and is_finite_number(mean["reward_at_3000"].iloc[0]):
            m["reward_at_3000"] = float(mean["reward_at_3000"].iloc[0])
        taus = [r["final_tau_trg_s"] for r in rows if r["final_tau_trg_s"] is not None]
        mys = [r["final_my_nmm"] for r in rows if r["final_my_nmm"] is not None]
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


# ------------------------------------------------------------------------------ the summary table
# ``data/summary_<profile>.parquet``: one key/value row per figure that README's "What was
# measured" block shows (invland_lib.report.readme renders it). The figures the claims judge come
# from :func:`measure_from_data` itself, so the README and the claims read one computation; the
# rest (the scripted baseline, every seed's range, the twin, robustness, wall times) are added here.

REPO = Path(__file__).resolve().parents[2]  # the repository: data/ sits here
#: The committed 3000-episode reference logs (FastSAC and SB3 on the paper's settings).
REFERENCE_LOGS = {"fast_sac": "convergence_paper_3000ep.parquet", "sb3": "convergence_sb3_defaults_3000ep.parquet"}
#: The trends of data/seed_trends_<profile>.parquet the README gives a range for, with their words.
SEED_TRENDS = {
    "mean_four_leg_rate": "mean",
    "median_four_leg_rate": "median",
    "slow_steep_mean": "slow and steep",
    "all_or_nothing_share": "cells exactly 0 or 1",
}
#: The map figures of :func:`sweep_measures` that the summary keeps, by their summary name.
MAP_FIGURES = {
    "n_v": "n_v",
    "n_phi": "n_phi",
    "trials_per_cell": "trials_per_cell",
    "mean": "rate_mean",
    "median": "rate_median",
    "fast_mean": "fast_mean",
    "slow_steep_mean": "slow_steep_mean",
    "weakest_phi_deg": "weakest_phi_deg",
    "all_or_nothing_share": "all_or_nothing_share",
}


class ResultsError(ValueError):
    """A table the summary or the README block needs is missing or unreadable; the message names it."""


def summary_inputs(data: Path, profile: str) -> list[Path]:
    """The tables :func:`write_summary` reads for ``profile`` (present or not)."""
    p = profile
    names = [
        f"reward_convergence_{p}.parquet",
        f"landing_rates_{p}.parquet",
        f"landing_trials_{p}.parquet",
        f"landing_rates_scripted_{p}.parquet",
        f"landing_rates_authors_gazebo_{p}.parquet",
        f"seed_trends_{p}.parquet",
        f"twin_comparison_{p}.parquet",
        f"twin_trials_{p}.csv",
        f"twin_latency_{p}.parquet",
        f"robustness_effects_{p}.parquet",
        f"reproduce_timings_{p}.json",
        *REFERENCE_LOGS.values(),
    ]
    return [Path(data) / n for n in names]


def _need(path: Path) -> None:
    """A table the summary cannot do without is there (read later, once)."""
    if not path.is_file():
        raise ResultsError(f"{path} is missing: run `make reproduce` (it writes it)")


def cells_at_least_as_good(learned: pd.DataFrame, scripted: pd.DataFrame) -> float:
    """Share of the (V, phi) cells where the learned four-leg rate >= the scripted one.

    Both tables must cover the same cells (the same sweep grid); otherwise an error names them.
    """
    keys = ["v_mps", "phi_deg"]
    merged = learned[keys + ["four_leg_rate"]].merge(scripted[keys + ["four_leg_rate"]], on=keys, how="outer")
    if merged.isna().any().any() or len(merged) != len(learned):
        raise ResultsError("the learned and scripted landing-rate tables cover different (V, phi) cells")
    return float((merged["four_leg_rate_x"] >= merged["four_leg_rate_y"] - 1e-12).mean())


def _number(x: Any) -> float:
    return float(x) if is_finite_number(x) else math.nan


def summary_values(data: str | os.PathLike[str], profile: str) -> dict[str, float]:
    """The summary's figures of one profile's run (key -> value), from its tables in ``data``.

    ``conv.*`` and ``map.*`` are :func:`measure_from_data`'s own values (the training seeds'
    convergence, the chosen policy's map), ``authors.*`` :func:`sweep_measures` of the
    authors_gazebo map; the scripted baseline, the seeds' ranges, the twin, the robustness
    effects, the wall times and the reference logs are read here. A table the block cannot do
    without (convergence, the learned map and its trials, the scripted map) missing is a
    :class:`ResultsError`.
    """
    from invland_lib.experiments.robustness import EFFECT_NUMBERS

    data = Path(data)
    for name in ("reward_convergence", "landing_rates", "landing_trials", "landing_rates_scripted"):
        _need(data / f"{name}_{profile}.parquet")
    m = measure_from_data(data, profile)
    out: dict[str, float] = {}
    rows = m["seed_convergence"]
    out["conv.n_seeds"] = len(rows)
    out["conv.n_episodes"] = min(r["n_episodes"] for r in rows)
    out["conv.window"] = rows[0]["window"]
    for r in rows:
        for key in ("episodes_to_0p8", "reward_at_3000", "final_reward", "final_tau_trg_s", "final_my_nmm"):
            out[f"conv.seed{r['seed']}.{key}"] = _number(r[key])

    rates = pd.read_parquet(data / f"landing_rates_{profile}.parquet")
    for name, key in MAP_FIGURES.items():
        out[f"map.{name}"] = _number(m.get(key))
    authors_path = data / f"landing_rates_authors_gazebo_{profile}.parquet"
    if authors_path.is_file():  # the same figures under the authors_gazebo preset, with its own policy
        a = sweep_measures(pd.read_parquet(authors_path))
        for name, key in MAP_FIGURES.items():
            if name not in ("n_v", "n_phi"):
                out[f"authors.{name}"] = _number(a.get(key))
    seeds_path = data / f"seed_trends_{profile}.parquet"
    if seeds_path.is_file():  # every trained seed swept under its own preset (the workflow, workflow/)
        for preset, grp in pd.read_parquet(seeds_path).groupby("preset", sort=False):
            out[f"seeds.{preset}.n"] = len(grp)
            if "chosen" in grp and grp["chosen"].astype(bool).sum() == 1:
                out[f"seeds.{preset}.chosen_seed"] = int(grp.loc[grp["chosen"].astype(bool), "seed"].iloc[0])
            for trend in SEED_TRENDS:
                out[f"seeds.{preset}.{trend}.min"] = float(grp[trend].min())
                out[f"seeds.{preset}.{trend}.max"] = float(grp[trend].max())
    out["map.two_leg_share_of_failures"] = _number(m.get("two_leg_share_of_failures"))
    sweep_config = (read_parquet_provenance(data / f"landing_rates_{profile}.parquet") or {}).get("config", {})
    out["map.domain_randomization"] = float(bool(sweep_config.get("domain_randomization", True)))

    scripted_path = data / f"landing_rates_scripted_{profile}.parquet"
    scripted = pd.read_parquet(scripted_path)
    out["scripted.mean"] = float(scripted["four_leg_rate"].mean())
    out["scripted.share_cells_learned_at_least_as_good"] = cells_at_least_as_good(rates, scripted)
    described = (read_parquet_provenance(scripted_path) or {}).get("policy_describe", {})
    out["scripted.tau_trigger_s"] = float(described.get("tau_trigger_s", math.nan))
    out["scripted.my_nmm"] = float(described.get("my_nmm", math.nan))

    twin_path, twin_csv = data / f"twin_comparison_{profile}.parquet", data / f"twin_trials_{profile}.csv"
    if twin_path.is_file() and twin_csv.is_file():
        from invland_lib.hardware.trials import load_trials

        twin = pd.read_parquet(twin_path)
        logs = load_trials(twin_csv)
        fail = logs[logs["outcome"] != "four_leg"]
        out["twin.n_trials"] = len(logs)
        out["twin.n_conditions"] = len(twin)
        out["twin.four_leg_rate"] = float(logs["outcome"].eq("four_leg").mean())
        out["twin.sim_four_leg_rate"] = float(twin["sim_four_leg_rate"].mean())
        out["twin.correlation"] = float(twin["twin_four_leg_rate"].corr(twin["sim_four_leg_rate"]))
        out["twin.body_contact_share_of_failures"] = float(fail["body_contact"].mean()) if len(fail) else math.nan
    # The twin's latency sweep (invland_lib.experiments.twin.latency_table), one entry per latency.
    latency_path = data / f"twin_latency_{profile}.parquet"
    if latency_path.is_file():
        latency = pd.read_parquet(latency_path).sort_values("latency_ms").reset_index(drop=True)
        out["twin.sweep.n"] = float(len(latency))
        for i, r in latency.iterrows():
            for key in ("latency_ms", "four_leg_rate", "body_contact_share_of_failures"):
                out[f"twin.sweep.{i}.{key}"] = float(r[key])

    # The robustness study's pooled DR-minus-no-DR effects (robustness.dr_effects).
    robust_path = data / f"robustness_effects_{profile}.parquet"
    if robust_path.is_file():
        effects = pd.read_parquet(robust_path)
        for r in effects[effects["parameter"] == "pooled"].itertuples():
            for key in EFFECT_NUMBERS:
                out[f"robust.{r.study}.{key}"] = float(getattr(r, key))

    timings_path = data / f"reproduce_timings_{profile}.json"
    if timings_path.is_file():
        stored = json.loads(timings_path.read_text())
        timings = stored.get("timings", stored)
        for key in ("total_s", "train_s", "notebooks_s", "steps", "steps_run", "train_steps_run"):
            if key in timings:
                out[f"time.{key}"] = float(timings[key])

    for algo, name in REFERENCE_LOGS.items():
        path = data / name
        if path.is_file():
            log = pd.read_parquet(path, columns=["seed", "episode", "reward"])
            for seed, grp in log.sort_values(["seed", "episode"]).groupby("seed"):
                reach = episodes_to_reach(grp["reward"].to_numpy(), level=CONVERGENCE_LEVEL)
                out[f"ref.{algo}.seed{int(seed)}.episodes_to_0p8"] = math.nan if reach is None else float(reach)
    return {k: float(v) for k, v in out.items()}


def _rel(path: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        return Path(path).name


def summary_key(data: Path, profile: str) -> dict[str, Any]:
    """What the summary depends on: the hashes of its input tables and of this module."""
    return {
        "inputs": {_rel(p): sha256_file(p) if p.is_file() else None for p in summary_inputs(data, profile)},
        "script_sha256": sha256_file(Path(__file__)),
    }


def write_summary(data: str | os.PathLike[str], profile: str) -> Path:
    """Write ``data/summary_<profile>.parquet`` (columns key, value, :func:`summary_values`); its
    provenance config is :func:`summary_key` (the hashes of the tables it came from and of this module)."""
    data = Path(data)
    values = summary_values(data, profile)
    conv_prov = read_parquet_provenance(data / f"reward_convergence_{profile}.parquet") or {}
    rates_prov = read_parquet_provenance(data / f"landing_rates_{profile}.parquet") or {}
    prov = provenance(
        summary_key(data, profile),
        conv_prov.get("seeds"),
        kind="summary",
        profile=profile,
        training_config=conv_prov.get("config", {}).get("training_config"),
        sweep_config=rates_prov.get("config"),
    )
    frame = pd.DataFrame({"key": list(values), "value": list(values.values())})
    return write_parquet_atomic(frame, data / f"summary_{profile}.parquet", prov)
