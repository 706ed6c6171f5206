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
* :func:`surfaces_sentence`: one sentence of what the table shows.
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


def surfaces_sentence(summary: pd.DataFrame, trained: str = "surfaces", ceiling: str = "paper") -> str:
    """One sentence from :func:`trigger_by_surface`: how each policy's grid-mean four-leg rate runs
    from the ceiling down to the steepest surface in the table, and how the trigger moves."""
    by = {label: g.set_index("surface_angle_deg").sort_index() for label, g in summary.groupby("policy")}
    for label in (trained, ceiling):
        if label not in by:
            raise ValueError(f"the summary has no policy {label!r}; it has {sorted(by)}")
    t, c = by[trained], by[ceiling]
    lo, hi = float(t.index.min()), float(t.index.max())
    tau_span = float(t["tau_trg_s"].max() - t["tau_trg_s"].min())
    my_span = float(t["my_nmm"].max() - t["my_nmm"].min())
    if tau_span < TRIGGER_SAME_TAU_S and my_span < TRIGGER_SAME_MY_NMM:
        trigger = (
            f"its trigger stays at tau = {t['tau_trg_s'].mean():.3f} s and My = {t['my_nmm'].mean():.2f} N mm on "
            f"every surface (spans {tau_span * 1000:.2f} ms and {my_span:.3f} N mm): its cues are measured against "
            "the plane, so the approach looks the same at every angle"
        )
    else:
        trigger = (
            f"its trigger moves from tau = {t.loc[hi, 'tau_trg_s']:.3f} s, My = {t.loc[hi, 'my_nmm']:.2f} N mm "
            f"to tau = {t.loc[lo, 'tau_trg_s']:.3f} s, My = {t.loc[lo, 'my_nmm']:.2f} N mm"
        )
    return (
        f"Trained over surfaces, the policy lands on four legs in {t.loc[hi, 'mean_four_leg_rate']:.0%} of trials "
        f"at {hi:g} deg and {t.loc[lo, 'mean_four_leg_rate']:.0%} at {lo:g} deg "
        f"({t.loc[lo, 'share_cells_landing']:.0%} of cells at >= {LANDS_AT:g}), where the ceiling-only policy "
        f"goes from {c.loc[hi, 'mean_four_leg_rate']:.0%} to {c.loc[lo, 'mean_four_leg_rate']:.0%}; {trigger}."
    )


__all__ = [
    "LANDS_AT",
    "MAP_ANGLES_DEG",
    "SURFACE_POLICIES",
    "surface_rates",
    "surface_trials",
    "surfaces_sentence",
    "trigger_by_surface",
]
