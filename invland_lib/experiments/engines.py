"""The two engines compared (issue 22 items 3-5, docs/reference.md §11.5): the same landings flown
in MuJoCo and in ODE set up as the authors' Gazebo world, landing by landing.

* :func:`fly_runs`: one policy over a grid under several environment settings ("runs", e.g. the
  two engines), through the sweep machinery (:func:`~invland_lib.eval.sweep.plan_sweep`,
  one worker pool), so trial seeds, workers and domain randomization behave as in every sweep.
  With the same sweep seed every run flies the same launches, masses and clocks.
* :func:`run_rate_maps`, :func:`map_difference`: four-leg, two-leg and neither rates per cell and run,
  and one run's minus another's.
* :func:`landing_agreement`, :func:`agreement_summary`: the share of landings two runs class alike
  (a diverged landing agrees with nothing), and the cell-rate agreement of issue 22's "done when".
* :func:`third_pad_times`: time from the first impact to the third pad, per run.
* :func:`post_impact_traces`: pitch, hip angles, pad attachments and prop-box contacts after the
  flip, physics step by physics step, in each engine.
* :func:`map_trends`: a map's mean, slow-and-steep mean and Spearman correlations with V and phi.

The calibration of MuJoCo's contacts against ODE is :mod:`invland_lib.experiments.calibration`.
Landing classes are the preset's (``authors_gazebo``: the authors' classes, docs/reference.md §9.2).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.eval.sweep import (
    PAPER_PHI_GRID,
    PAPER_V_GRID,
    landing_rates,
    plan_sweep,
    run_sweeps,
    sweep_settings,
)
from invland_lib.facts import PUBLISHED, REGIONS
from invland_lib.learn.policies import DrawnScriptedPolicy, Policy
from invland_lib.sim.params import LEG_NAMES

PRESET = "authors_gazebo"
#: The scripted flips of the comparison (issue 22): tau and My drawn per trial from these ranges.
SCRIPTED_TAU_RANGE_S = (0.20, 0.26)
SCRIPTED_MY_RANGE_NMM = (6.0, 8.0)
#: The quick grid of the comparison: every other V and phi of the paper's grid (11 x 9).
QUICK_V_GRID = PAPER_V_GRID[::2]
QUICK_PHI_GRID = PAPER_PHI_GRID[::2]
#: The two engines as runs of :func:`fly_runs` (environment keywords on top of the preset's). MuJoCo
#: flies its default contacts here, whatever the preset's (the calibrated ones are a run of their own).
ENGINE_RUNS: dict[str, dict[str, Any]] = {
    "mujoco": {"engine": "mujoco", "contact": "default"},
    "ode": {"engine": "ode"},
}
#: The traced conditions (V m/s, phi deg) and their flip (issue 22's probe).
TRACE_CONDITIONS = ((1.8, 75.0), (3.0, 60.0), (2.0, 40.0))
TRACE_TAU_S, TRACE_MY_NMM = 0.22, 7.8
#: How far a cell's rate may differ between two engines and still count as agreeing.
AGREEMENT_TOLERANCE = 0.15
CLASSES = ("four_leg", "two_leg", "neither", "diverged")
_KEY = ["v_mps", "phi_deg", "trial", "seed"]


def scripted_policy() -> DrawnScriptedPolicy:
    """The comparison's scripted flips (tau 0.20-0.26 s, My 6-8 N mm, drawn per trial)."""
    return DrawnScriptedPolicy(SCRIPTED_TAU_RANGE_S, SCRIPTED_MY_RANGE_NMM)


def fly_runs(
    policy: Policy,
    runs: Mapping[str, Mapping[str, Any]],
    v_values: Iterable[float] = QUICK_V_GRID,
    phi_values: Iterable[float] = QUICK_PHI_GRID,
    trials: int = 20,
    seed: int = 0,
    preset: str = PRESET,
    workers: int | None = None,
    progress: bool = False,
    domain_randomization: bool = True,
    policy_mode: str | None = None,
) -> pd.DataFrame:
    """Sweep ``policy`` once per run (``runs``: name -> environment keywords on top of the preset's
    sweep settings), all in one worker pool; the trial tables stacked, with a ``run`` column.

    Every run uses the same sweep ``seed``, so trial k of a cell has the same seed, launch, mass,
    inertia and clock in every run (:func:`~invland_lib.eval.sweep.trial_seed`)."""
    if not runs:
        raise ValueError("runs is empty: give at least one name -> environment keywords")
    v_values, phi_values = list(v_values), list(phi_values)
    plans = [
        plan_sweep(
            policy,
            v_values,
            phi_values,
            trials,
            seed,
            workers,
            domain_randomization,
            dict(kw),
            preset,
            policy_mode,
        )
        for kw in runs.values()
    ]
    tables = run_sweeps(plans, workers, progress, desc="engines")
    return pd.concat([t.assign(run=name) for name, t in zip(runs, tables)], ignore_index=True)


def landing_class(trials: pd.DataFrame) -> pd.Series:
    """Each trial's class: "four_leg", "two_leg", "neither" or "diverged" (:data:`CLASSES`), by the
    trial table's ``four_leg`` / ``two_leg`` columns (the preset's classes)."""
    out = np.where(
        trials["four_leg"].astype(bool), "four_leg", np.where(trials["two_leg"].astype(bool), "two_leg", "neither")
    )
    out = np.where(trials["diverged"].astype(bool), "diverged", out)
    return pd.Series(out, index=trials.index, name="landing_class")


def run_rate_maps(trials: pd.DataFrame) -> pd.DataFrame:
    """Per run and cell: :func:`~invland_lib.eval.sweep.landing_rates` plus
    ``neither_rate`` (neither four-leg nor two-leg, diverged included) and the median time from
    the first impact to the third pad (s, over trials with three pads)."""
    tables = []
    for name, t in trials.groupby("run", sort=False):
        r = landing_rates(t)
        r["neither_rate"] = 1.0 - r["four_leg_rate"] - r["two_leg_rate"]
        third = t.groupby(["v_mps", "phi_deg"])["third_pad_after_impact_s"].median()
        r["median_third_pad_s"] = third.reindex(pd.MultiIndex.from_frame(r[["v_mps", "phi_deg"]])).to_numpy(float)
        tables.append(r.assign(run=name))
    return pd.concat(tables, ignore_index=True)


RATE_COLUMNS = ("four_leg_rate", "two_leg_rate", "neither_rate")


def map_difference(rates: pd.DataFrame, a: str, b: str) -> pd.DataFrame:
    """Per cell, run ``b``'s rates minus run ``a``'s (``d_four_leg_rate`` ...), beside both."""
    cols = ["v_mps", "phi_deg", *RATE_COLUMNS]
    ra, rb = (_run(rates, name)[cols] for name in (a, b))
    m = ra.merge(rb, on=["v_mps", "phi_deg"], suffixes=(f"_{a}", f"_{b}"), validate="one_to_one")
    if len(m) != len(ra) or len(m) != len(rb):
        raise ValueError(f"runs {a!r} and {b!r} cover different cells")
    for c in RATE_COLUMNS:
        m[f"d_{c}"] = m[f"{c}_{b}"] - m[f"{c}_{a}"]
    return m


def _run(table: pd.DataFrame, name: str) -> pd.DataFrame:
    out = table[table["run"] == name]
    if out.empty:
        raise ValueError(f"no run {name!r}; runs: {sorted(table['run'].unique())}")
    return out


def landing_agreement(trials: pd.DataFrame, a: str, b: str) -> pd.DataFrame:
    """Per cell, the share of landings runs ``a`` and ``b`` (same seeds) class alike
    (:func:`landing_class`); a landing that diverged in either run is a disagreement."""
    ta, tb = _run(trials, a), _run(trials, b)
    ca = ta[_KEY].assign(class_a=landing_class(ta).to_numpy())
    cb = tb[_KEY].assign(class_b=landing_class(tb).to_numpy())
    m = ca.merge(cb, on=_KEY, validate="one_to_one")
    if len(m) != len(ca) or len(m) != len(cb):
        raise ValueError(f"runs {a!r} and {b!r} did not fly the same trials (same grid, trials and seed)")
    m["agree"] = (m["class_a"] == m["class_b"]) & (m["class_a"] != "diverged")
    m["diverged"] = (m["class_a"] == "diverged") | (m["class_b"] == "diverged")
    return (
        m.groupby(["v_mps", "phi_deg"], sort=True)
        .agg(n=("agree", "size"), agreement=("agree", "mean"), n_diverged=("diverged", "sum"))
        .reset_index()
    )


def slow_steep_mask(table: pd.DataFrame) -> pd.Series:
    """The slow-and-steep corner (V <= 2.0 m/s, phi >= 60 deg, :data:`invland_lib.facts.REGIONS`)."""
    return REGIONS["slow_steep"].mask(table["v_mps"], table["phi_deg"])


def agreement_summary(trials: pd.DataFrame, a: str, b: str, tolerance: float = AGREEMENT_TOLERANCE) -> dict[str, float]:
    """How well run ``b`` agrees with run ``a``: the share of landings classed alike
    (``per_landing_agreement``), the share of cells whose four-leg rates differ by at most
    ``tolerance`` (``cells_within``), the four-leg rate difference b - a over the slow-and-steep
    corner's landings (``slow_steep_difference``, NaN without such cells) and the diverged landings
    in either (``n_diverged``). Issue 22's bar: 0.8 of cells within 0.15, the corner within 0.1."""
    per_cell = landing_agreement(trials, a, b)
    d = map_difference(run_rate_maps(trials[trials["run"].isin([a, b])]), a, b)
    corner = slow_steep_mask(d)
    weights = per_cell["n"].to_numpy(float)
    return {
        "per_landing_agreement": float(np.average(per_cell["agreement"], weights=weights)),
        "cells_within": float((d["d_four_leg_rate"].abs() <= tolerance + 1e-12).mean()),
        "slow_steep_difference": float(d.loc[corner, "d_four_leg_rate"].mean()) if corner.any() else math.nan,
        "mean_abs_difference": float(d["d_four_leg_rate"].abs().mean()),
        "n_cells": float(len(d)),
        "n_landings": float(weights.sum()),
        "n_diverged": float(per_cell["n_diverged"].sum()),
    }


def third_pad_times(trials: pd.DataFrame) -> pd.DataFrame:
    """Per run, over all cells and over the slow-and-steep corner: the landings that reached three
    pads, and the median, quartiles and share above 150 ms of the time from the first impact to
    the third pad (s)."""
    rows = []
    for name, t in trials.groupby("run", sort=False):
        for region, sub in (("all", t), ("slow_steep", t[slow_steep_mask(t)])):
            x = sub["third_pad_after_impact_s"].dropna().to_numpy(float)
            q = np.quantile(x, [0.25, 0.5, 0.75]) if x.size else [math.nan] * 3
            rows.append(
                {
                    "run": name,
                    "region": region,
                    "n_landings": len(sub),
                    "n_three_pads": int(x.size),
                    "q25_s": float(q[0]),
                    "median_s": float(q[1]),
                    "q75_s": float(q[2]),
                    "share_over_150ms": float((x > 0.150).mean()) if x.size else math.nan,
                }
            )
    return pd.DataFrame(rows)


def map_trends(rates: pd.DataFrame, column: str = "four_leg_rate") -> pd.DataFrame:
    """Per run: the map's mean ``column``, its slow-and-steep mean and the Spearman correlation of
    the cell rate with V and with phi (the paper's Fig. 4a trends, docs/reference.md §8.3)."""
    rows = []
    for name, r in rates.groupby("run", sort=False):
        rank = r[[column, "v_mps", "phi_deg"]].rank()
        rows.append(
            {
                "run": name,
                "mean": float(r[column].mean()),
                "slow_steep_mean": float(r.loc[slow_steep_mask(r), column].mean()),
                "spearman_v": float(rank[column].corr(rank["v_mps"])),
                "spearman_phi": float(rank[column].corr(rank["phi_deg"])),
                "n_cells": len(r),
                "n_diverged": int(r["n_diverged"].sum()) if "n_diverged" in r else 0,
            }
        )
    return pd.DataFrame(rows)


def trigger_by_phi(trials: pd.DataFrame) -> pd.DataFrame:
    """Where a policy triggers: per run and flight angle, the share of trials that triggered and the
    median tau (the policy's cue, s) and My (N mm) at the trigger over those that did (docs/reference.md
    §12 gives the authors' deployed network's timing)."""
    for col in ("run", "phi_deg", "triggered", "tau_trg_s", "my_nmm"):
        if col not in trials.columns:
            raise ValueError(f"trials table lacks column {col!r}")
    fired = trials[trials["triggered"].astype(bool)]
    out = (
        fired.groupby(["run", "phi_deg"], sort=False)
        .agg(tau_trg_median_s=("tau_trg_s", "median"), my_median_nmm=("my_nmm", "median"))
        .reset_index()
    )
    share = trials.groupby(["run", "phi_deg"], sort=False)["triggered"].mean().rename("triggered_share").reset_index()
    return share.merge(out, on=["run", "phi_deg"], how="left")


def post_impact_traces(
    conditions: Iterable[tuple[float, float]] = TRACE_CONDITIONS,
    runs: Mapping[str, Mapping[str, Any]] = ENGINE_RUNS,
    tau_s: float = TRACE_TAU_S,
    my_nmm: float = TRACE_MY_NMM,
    seed: int = 0,
    preset: str = PRESET,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One scripted landing per condition and run (the nominal robot, no domain randomization,
    the preset's sweep settings), traced at every physics step from the flip to the end.

    The flip comes at the first decision whose observed tau is at most ``tau_s``, with ``my_nmm``.
    Returns ``(traces, events)``: traces has one row per step (``t_s`` from the first impact,
    NaN before it; ``pitch_deg``, unwrapped; ``splay_<leg>_deg`` and ``swing_<leg>_deg``, the hip angles;
    ``pads_attached``; ``prop_touch``, the prop box touching in that step); events one row per
    condition and run (each pad's attach time from the first impact, ``pad_<leg>_s``, the first
    prop-box contact ``prop_s``, the part that touched first, the pads and the landing class)."""
    traces, events = [], []
    for name, kw in runs.items():
        env_kwargs, _ = sweep_settings(preset, None, dict(kw))
        env = InvertedLandingEnv(**env_kwargs, domain_randomization=False)
        sim, eng = env.sim, env.sim.engine
        for v, phi in conditions:
            obs, _ = env.reset(seed=seed, options={"condition": (float(v), float(phi))})
            while not sim.done and obs[0] > tau_s + 1e-4:
                obs, *_ = env.step(np.array([-1.0, 0.0]))
            if sim.done:
                raise RuntimeError(f"run {name!r} at ({v}, {phi}) ended ({sim.outcome.end_reason}) before tau {tau_s}")
            sim.flip(float(my_nmm))
            rows = []
            while not sim.done:
                sim.advance(1)
                hips = np.degrees(eng.hip_angles())
                row = {"t_launch_s": sim.time_s, "pitch_deg": sim.pitch_deg, "prop_touch": bool(eng.touch[0] > 0)}
                row["pads_attached"] = sim.outcome.pads_attached
                for i, leg in enumerate(LEG_NAMES):
                    row[f"splay_{leg}_deg"], row[f"swing_{leg}_deg"] = float(hips[i, 0]), float(hips[i, 1])
                rows.append(row)
            o = sim.outcome
            t = pd.DataFrame(rows)
            t["t_s"] = t["t_launch_s"] - o.t_first_impact_s
            # pitch_deg is an angle in (-180, 180]: unwrapped, a flip past inverted reads above 180
            t["pitch_deg"] = np.degrees(np.unwrap(np.radians(t["pitch_deg"].to_numpy(float))))
            traces.append(t.assign(run=name, v_mps=float(v), phi_deg=float(phi)))
            event = {"run": name, "v_mps": float(v), "phi_deg": float(phi), "pads_attached": o.pads_attached}
            for leg, ta in zip(LEG_NAMES, o.pad_attach_times_s):
                event[f"pad_{leg}_s"] = ta - o.t_first_impact_s
            prop = t.loc[t["prop_touch"], "t_s"]
            # a touch read after a step was found at the step's start (as the outcome's times are)
            event["prop_s"] = float(prop.iloc[0]) - eng.dt if len(prop) else math.nan
            event["first_impact_part"] = o.first_impact_part
            event["landing_class"] = landing_class(
                pd.DataFrame(
                    {
                        "four_leg": [o.four_leg_authors if env.landing_class == "authors" else o.four_leg],
                        "two_leg": [o.two_leg_authors if env.landing_class == "authors" else o.two_leg],
                        "diverged": [o.diverged],
                    }
                )
            ).iloc[0]
            events.append(event)
        env.close()
    return pd.concat(traces, ignore_index=True), pd.DataFrame(events)


def runs_table(
    policy_spec: str,
    runs: Mapping[str, Mapping[str, Any]],
    path: str | Path,
    v_values: Iterable[float] = QUICK_V_GRID,
    phi_values: Iterable[float] = QUICK_PHI_GRID,
    trials: int = 20,
    seed: int = 0,
    preset: str = PRESET,
    workers: int | None = None,
    progress: bool = False,
    reuse: bool = True,
) -> pd.DataFrame:
    """:func:`fly_runs` of ``policy_spec`` (``"scripted_drawn"``: :func:`scripted_policy`; else
    any :func:`~invland_lib.learn.policies.make_policy` spec, flown in the preset's policy mode),
    stored at ``path`` as a trial table whose provenance names each run's keywords and every
    simulator option as its environment resolves them (so a changed preset or default flies again),
    the grid, trials, seed and preset. With ``reuse``, the runs already stored under the same inputs are read
    back and only the missing ones flown (the code digest is recorded, not compared: the table is
    a result to read, like the other committed tables)."""
    from invland_lib.learn.policies import make_policy, policy_sha256
    from invland_lib.provenance import provenance, read_parquet_provenance, write_parquet_atomic

    path = Path(path)
    v_values, phi_values = [float(x) for x in v_values], [float(x) for x in phi_values]
    scripted = policy_spec == "scripted_drawn"
    base = {
        "policy": policy_spec,
        "policy_sha256": "scripted_drawn" if scripted else policy_sha256(policy_spec),
        "v_values": v_values,
        "phi_values": phi_values,
        "trials": int(trials),
        "seed": int(seed),
        "preset": preset,
    }
    if scripted:
        base["scripted"] = scripted_policy().describe()
    stored, stored_runs = None, {}
    if reuse and path.exists():
        config = (read_parquet_provenance(path) or {}).get("config") or {}
        if {k: config.get(k) for k in base} == base:
            stored, stored_runs = pd.read_parquet(path), dict(config.get("runs") or {})
    wanted = {name: _run_record(kw, preset) for name, kw in runs.items()}
    keep = [n for n in wanted if stored_runs.get(n) == wanted[n]]
    missing = {n: dict(runs[n]) for n in wanted if n not in keep}
    parts = [stored[stored["run"].isin(keep)]] if keep else []
    if missing:
        policy = scripted_policy() if scripted else make_policy(policy_spec)
        parts.append(fly_runs(policy, missing, v_values, phi_values, trials, seed, preset, workers, progress))
    out = pd.concat(parts, ignore_index=True)
    out = out[out["run"].isin(wanted)].reset_index(drop=True)
    if missing or set(stored_runs) != set(wanted):
        all_runs = {n: wanted[n] for n in wanted}
        write_parquet_atomic(out, path, provenance({**base, "runs": all_runs}, [seed], kind="engine_runs"))
    return out


def _run_record(keywords: Mapping[str, Any], preset: str) -> dict[str, Any]:
    """A run as :func:`runs_table` stores it: its keywords and its environment's resolved options."""
    import json

    kwargs, _ = sweep_settings(preset, None, dict(keywords))
    kwargs.setdefault("domain_randomization", True)
    env = InvertedLandingEnv(**kwargs)
    options = env.options_record()
    env.close()
    return json.loads(json.dumps({"keywords": dict(keywords), "env_options": options}))


def engines_values(summary: pd.DataFrame) -> dict[str, Any]:
    """What the ``engines`` sentence says, from notebook 12's summary table (``engines_summary_<profile>``):
    per kind of flight, each run's grid four-leg mean, slow-and-steep mean and Spearman correlations
    with V and phi; the runs that show the paper's direction (the rate follows V more than it falls
    with phi, and is lower slow and steep than over the grid, docs/reference.md §8.3) and those whose
    slow-and-steep rate lies in the paper's band (Fig. 4a); then the held-out agreement with ODE."""
    for col in ("run", "flights", "mean", "slow_steep_mean", "spearman_v", "spearman_phi"):
        if col not in summary.columns:
            raise ValueError(f"engines summary lacks column {col!r}")
    lo, hi = PUBLISHED["slow_steep_band"]
    flights = []
    for name, group in summary[summary["mean"].notna()].groupby("flights", sort=False):
        velocity_first = (group["spearman_v"] > 0) & (group["spearman_v"] > -group["spearman_phi"])
        flights.append(
            {
                "flights": name,
                "runs": group[["run", "mean", "slow_steep_mean", "spearman_v", "spearman_phi"]].to_dict("records"),
                "direction": sorted(group.loc[velocity_first & (group["slow_steep_mean"] < group["mean"]), "run"]),
                "in_band": sorted(group.loc[group["slow_steep_mean"].between(lo, hi), "run"]),
            }
        )
    held: list[dict[str, Any]] = []
    if "per_landing_agreement" in summary.columns:
        rows = summary[summary["flights"] == "heldout_scripted"]
        held = [
            {
                "run": r["run"],
                "per_landing_agreement": r["per_landing_agreement"],
                "cells_within": r["cells_within"],
                "slow_steep_difference": r["slow_steep_difference"] if str(r["run"]).startswith("mujoco") else None,
            }
            for r in rows.to_dict("records")
        ]
    return {"flights": flights, "band": (float(lo), float(hi)), "held_out": held, "tolerance": AGREEMENT_TOLERANCE}
