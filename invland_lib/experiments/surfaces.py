"""Landing on tilted surfaces in numbers: landing-rate maps per surface angle, and the learned trigger.

The surface's inclination ``surface_angle_deg`` runs from 0 (a floor) through 90 (a wall) to 180
(the paper's ceiling); V, phi and the cues are relative to the plane (docs/reference.md §3.1).
The train config ``surfaces_quick`` draws the angle per episode from 90-180 deg, and its chosen
seed ships as ``pretrained:surfaces``; ``pretrained:paper`` saw only the ceiling.

* :func:`surface_trials`: every policy flown over a (V, phi) grid at every surface angle, one row
  per trial (one pool of workers for all the sweeps);
* :func:`surface_rates`: per policy, angle and cell, the rates and the mean trigger tau and My
  (:func:`invland_lib.eval.sweep.landing_rates`);
* :func:`trigger_by_surface`: per policy and angle, the grid-mean four-leg rate, the mean tau and
  My at the trigger over triggered trials, and the share of cells at a four-leg rate >= 0.5;
* :func:`surfaces_values`: what the ``surfaces`` sentence (:mod:`invland_lib.report.sentences`) says.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.eval.sweep import landing_rates, plan_sweep, run_sweeps
from invland_lib.learn.policies import make_policy
from invland_lib.sim.surface import check_surface_angle

#: The maps notebook 13 draws: a wall, halfway, the ceiling.
MAP_ANGLES_DEG: tuple[float, ...] = (90.0, 135.0, 180.0)
#: The policies it compares: trained over 90-180 deg, and the paper's ceiling-only one.
SURFACE_POLICIES: dict[str, str] = {"surfaces": "pretrained:surfaces", "paper": "pretrained:paper"}
#: A cell "lands" at this four-leg rate or above (the issue's done-when: half the cells at 135 deg).
LANDS_AT = 0.5
#: Spans of the mean trigger over the angles below which the sentence calls the trigger unchanged.
TRIGGER_SAME_TAU_S, TRIGGER_SAME_MY_NMM = 1e-3, 0.05


def _angles(angles: Iterable[float]) -> list[float]:
    out = [check_surface_angle(a) for a in angles]
    if not out:
        raise ValueError("angles is empty: give at least one surface angle (deg)")
    if len(set(out)) != len(out):
        raise ValueError(f"angles lists a surface twice: {out!r}")
    return out


def surface_trials(
    policies: Mapping[str, Any],
    angles: Iterable[float],
    v_values: Iterable[float],
    phi_values: Iterable[float],
    trials: int,
    seed: int = 0,
    workers: int | None = None,
    progress: bool = False,
    env_kwargs: Mapping[str, Any] | None = None,
) -> pd.DataFrame:
    """Trials of every policy (label -> spec or Policy) at every surface angle over the grid.

    Each (policy, angle) is one sweep with the same trial seeds (the sweep seed, cell and trial:
    the approaches differ only in the surface); the columns are the sweep's plus ``policy`` and
    ``surface_angle_deg``. ``env_kwargs`` go to every sweep's env (e.g. a ``robot``).
    """
    if not policies:
        raise ValueError("policies is empty: give at least one label -> policy")
    angles = _angles(angles)
    flown = {label: make_policy(p) if isinstance(p, str) else p for label, p in policies.items()}
    keys = [(label, a) for label in flown for a in angles]
    plans = [
        plan_sweep(
            flown[label],
            v_values,
            phi_values,
            trials,
            seed,
            workers,
            env_kwargs={**dict(env_kwargs or {}), "surface_angle_deg": a},
        )
        for label, a in keys
    ]
    tables = run_sweeps(plans, workers, progress, desc="surfaces")
    parts = []
    for (label, a), df in zip(keys, tables):
        parts.append(df.assign(policy=label, surface_angle_deg=a))
    return pd.concat(parts, ignore_index=True)


def surface_rates(trials: pd.DataFrame) -> pd.DataFrame:
    """Per policy, surface angle and (V, phi) cell: :func:`landing_rates` of its trials."""
    parts = []
    for (label, a), g in trials.groupby(["policy", "surface_angle_deg"], sort=False):
        rates = landing_rates(g)
        rates.insert(0, "surface_angle_deg", float(a))
        rates.insert(0, "policy", label)
        parts.append(rates)
    return pd.concat(parts, ignore_index=True)


def trigger_by_surface(rates: pd.DataFrame) -> pd.DataFrame:
    """Per policy and surface angle: the grid-mean four-leg rate, the share of cells landing at
    :data:`LANDS_AT` or above, and the mean trigger tau and My over the grid's triggered trials
    (cells weighted by their trial counts)."""
    need = {"policy", "surface_angle_deg", "four_leg_rate", "trigger_rate", "mean_tau_trg_s", "mean_my_nmm", "n"}
    missing = sorted(need - set(rates.columns))
    if missing:
        raise ValueError(f"surface rates lack column(s) {missing}")
    rows = []
    for (label, a), g in rates.groupby(["policy", "surface_angle_deg"], sort=True):
        weight = (g["n"] * g["trigger_rate"]).to_numpy(float)  # triggered trials per cell
        ok = (weight > 0) & g["mean_tau_trg_s"].notna().to_numpy()
        rows.append(
            {
                "policy": label,
                "surface_angle_deg": float(a),
                "mean_four_leg_rate": float(g["four_leg_rate"].mean()),
                "share_cells_landing": float((g["four_leg_rate"] >= LANDS_AT).mean()),
                "n_cells": len(g),
                "tau_trg_s": float(np.average(g["mean_tau_trg_s"][ok], weights=weight[ok])) if ok.any() else math.nan,
                "my_nmm": float(np.average(g["mean_my_nmm"][ok], weights=weight[ok])) if ok.any() else math.nan,
                "trigger_rate": float(np.average(g["trigger_rate"], weights=g["n"])),
            }
        )
    return pd.DataFrame(rows)


def surfaces_values(summary: pd.DataFrame, trained: str = "surfaces", ceiling: str = "paper") -> dict[str, Any]:
    """What the ``surfaces`` sentence says, from :func:`trigger_by_surface`: each policy's grid-mean
    four-leg rate at the ceiling and at the steepest surface of the table, the trained policy's share
    of cells that land there, and its trigger at both, with ``trigger_same`` when it moves less than
    :data:`TRIGGER_SAME_TAU_S` and :data:`TRIGGER_SAME_MY_NMM` over every surface."""
    by = {label: g.set_index("surface_angle_deg").sort_index() for label, g in summary.groupby("policy")}
    for label in (trained, ceiling):
        if label not in by:
            raise ValueError(f"the summary has no policy {label!r}; it has {sorted(by)}")
    t, c = by[trained], by[ceiling]
    lo, hi = float(t.index.min()), float(t.index.max())
    tau_span = float(t["tau_trg_s"].max() - t["tau_trg_s"].min())
    my_span = float(t["my_nmm"].max() - t["my_nmm"].min())
    return {
        "ceiling_deg": hi,
        "steepest_deg": lo,
        "rate_at_ceiling": float(t.loc[hi, "mean_four_leg_rate"]),
        "rate_at_steepest": float(t.loc[lo, "mean_four_leg_rate"]),
        "share_landing_at_steepest": float(t.loc[lo, "share_cells_landing"]),
        "lands_at": LANDS_AT,
        "ceiling_rate_at_ceiling": float(c.loc[hi, "mean_four_leg_rate"]),
        "ceiling_rate_at_steepest": float(c.loc[lo, "mean_four_leg_rate"]),
        "trigger_same": tau_span < TRIGGER_SAME_TAU_S and my_span < TRIGGER_SAME_MY_NMM,
        "tau_mean_s": float(t["tau_trg_s"].mean()),
        "my_mean_nmm": float(t["my_nmm"].mean()),
        "tau_span_s": tau_span,
        "my_span_nmm": my_span,
        "tau_at": {"ceiling": float(t.loc[hi, "tau_trg_s"]), "steepest": float(t.loc[lo, "tau_trg_s"])},
        "my_at": {"ceiling": float(t.loc[hi, "my_nmm"]), "steepest": float(t.loc[lo, "my_nmm"])},
    }


__all__ = [
    "LANDS_AT",
    "MAP_ANGLES_DEG",
    "SURFACE_POLICIES",
    "surface_rates",
    "surface_trials",
    "surfaces_values",
    "trigger_by_surface",
]
