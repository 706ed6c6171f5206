"""Which modelling choice moves which landing-map trend: an ablation between the two presets.

The ``paper`` and ``authors_gazebo`` presets (:mod:`invland_lib.envs.presets`) differ in a dozen
keywords (docs/reference.md, the table at the top, and §9-§11). :data:`FACTORS` groups those
differences into named items, each derived from the presets themselves, so a factor cannot drift
from what the presets say. :func:`variants` builds the one-at-a-time design:

* ``paper`` and ``paper + <factor>``: the paper's simulator with one item switched to the
  authors' value (the factor **alone**);
* ``authors_gazebo`` and ``authors_gazebo - <factor>``: the authors' simulator with one item set
  back to the paper's value (the factor **left out**).

Values this bundle inferred rather than read are in neither preset
(:data:`~invland_lib.envs.presets.INFERRED_OPTIONS`, docs/reference.md §10.4). Each is a
**sensitivity**: ``paper + <option>`` and ``authors_gazebo + <option>``, the option added to each
preset; :func:`sensitivity_effects` gives its change of each trend on both.

:func:`run_ablation` sweeps one fixed policy through every variant on one (V, phi) grid. Every
variant uses the same trial seeds (the sweep's seeds depend on the cell and the trial only), so
differences between variants are paired. Variants that differ only in the landing class share
one simulation: every trial row carries both classes (docs/reference.md §9.2), and each variant's
rate is the four-leg rate under its own class. The number of trials per cell is the caller's and
the same in every variant (the presets' own counts, 30 and 20, are not a factor).

:func:`trend_table` measures, per variant, the published Fig. 4a trends (docs/reference.md §8.3):
grid mean and median, the slow-steep, slow-shallow and fast regions (:data:`facts.REGIONS`), the
weakest phi column and whether it is phi = 30, and the share of cells at exactly 0 or 1 (about
13 % in the authors' data, docs/reference.md §10.3). :func:`factor_effects` turns that into the
summary: each factor's change of each trend, alone (against ``paper``) and left out (against
``authors_gazebo``), with an approximate standard error for the trends that are means of cells.

:func:`reach_limit` answers the question of docs/reference.md §12: at each phi, the largest
trigger tau at which the pads still reach the ceiling, flown with a scripted flip on a preset's
physics; :func:`trigger_margins` puts each policy's mean trigger tau next to it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.envs.landing_env import PHI_LIMITS_DEG, V_LIMITS_MPS, InvertedLandingEnv
from invland_lib.envs.presets import INFERRED_OPTIONS, resolved_options, sweep_preset
from invland_lib.eval.parallel import check_workers, parallel_map
from invland_lib.eval.stats import wilson_interval
from invland_lib.eval.sweep import (
    FIXED_POLICY,
    SweepPlan,
    all_or_nothing_share,
    apply_policy_mode,
    landing_rates,
    plan_sweep,
    run_sweeps,
    summarize_rates,
)
from invland_lib.facts import DEPLOYED_TRIGGER, PUBLISHED, REGIONS
from invland_lib.learn.policies import Policy
from invland_lib.sim.params import MotorParams
from invland_lib.sim.sensing import cues
from invland_lib.sim.simulator import fly_scripted

BASE = "paper"
TARGET = "authors_gazebo"
POLICY_MODE_KEY = "policy_mode"
# docs/reference.md §9.1, §9.2: the trials per cell differ between the presets too, but an
# ablation uses one count everywhere, so it is not a factor.
NOT_FACTORS = ("trials",)

#: The grouping of the presets' differences into named items (docs/reference.md §9-§11). The
#: values of each key come from the presets (:data:`FACTORS`).
FACTOR_KEYS: dict[str, tuple[str, ...]] = {
    "policy sampled": (POLICY_MODE_KEY,),  # §9.1
    "timing": ("observation_age", "motor_cut_clock"),  # §10.3
    "approach": ("approach", "tau0_s"),  # §10.1: the sag, and the sweeps' launch at 0.5 s
    "mass": ("mass_properties",),  # §10.2
    "sensing frame": ("sensing_frame",),  # §10.3
    "landing classes": ("landing_class",),  # §9.2
    "contact": ("ceiling_friction", "pad_friction", "large_pad", "hip_axis_rotation_rad", "contact"),  # §11, §11.4
    "gate and reward": ("tau_gate_s", "reward_variant"),  # §5, §6, §9.1
}

BASELINE, ALONE, LEFT_OUT, SENSITIVITY = "baseline", "alone", "left out", "sensitivity"
#: A change "moves" a trend when it exceeds this many of its standard errors (:func:`factor_effects`).
MOVES_SE = 2.0


def preset_settings(name: str) -> dict[str, Any]:
    """Everything a sweep under preset ``name`` runs with: every preset-able environment keyword
    (:func:`~invland_lib.envs.presets.resolved_options`), the preset's sweep-only keywords on top
    (tau_0 = 0.5 s for ``authors_gazebo``, docs/reference.md §10.1) and its ``policy_mode``."""
    sweep_cfg = sweep_preset(name)
    return {**resolved_options(name), **sweep_cfg["env"], POLICY_MODE_KEY: sweep_cfg["policy_mode"]}


def preset_differences(a: str = BASE, b: str = TARGET) -> dict[str, tuple[Any, Any]]:
    """The keys of :func:`preset_settings` where presets ``a`` and ``b`` differ: key -> (a's, b's)."""
    sa, sb = preset_settings(a), preset_settings(b)
    return {k: (sa[k], sb[k]) for k in sa if sa[k] != sb[k]}


def _build_factors() -> dict[str, dict[str, tuple[Any, Any]]]:
    diffs = preset_differences()
    factors = {}
    for name, keys in FACTOR_KEYS.items():
        same = [k for k in keys if k not in diffs]
        if same:
            raise RuntimeError(f"factor {name!r}: key(s) {same} do not differ between {BASE} and {TARGET}")
        factors[name] = {k: diffs[k] for k in keys}
    return factors


#: factor name -> {key: (paper value, authors_gazebo value)}, read from the presets.
FACTORS: dict[str, dict[str, tuple[Any, Any]]] = _build_factors()


def _build_sensitivities() -> dict[str, dict[str, Any]]:
    out = {}
    for name, kv in INFERRED_OPTIONS.items():
        if name in FACTOR_KEYS:
            raise RuntimeError(f"inferred option {name!r} has the name of a factor")
        for preset in (BASE, TARGET):
            same = [k for k, v in kv.items() if preset_settings(preset)[k] == v]
            if same:
                raise RuntimeError(f"inferred option {name!r}: {preset} already has {same} at the option's value")
        out[name] = dict(kv)
    return out


#: inferred option name -> {key: value}: the sensitivities, each added to both presets.
SENSITIVITIES: dict[str, dict[str, Any]] = _build_sensitivities()


@dataclass(frozen=True)
class Variant:
    """One simulator set-up of the ablation: a preset with some keys set to the other preset's values."""

    name: str
    kind: str  # BASELINE | ALONE | LEFT_OUT
    factor: str  # "" for a baseline
    preset: str
    overrides: Mapping[str, Any] = field(default_factory=dict)

    @property
    def settings(self) -> dict[str, Any]:
        """Every setting the variant runs with (:func:`preset_settings` plus the overrides)."""
        return {**preset_settings(self.preset), **self.overrides}

    @property
    def landing_class(self) -> str:
        return self.settings["landing_class"]

    @property
    def policy_mode(self) -> str:
        return self.settings[POLICY_MODE_KEY]

    @property
    def env_overrides(self) -> dict[str, Any]:
        """The overrides that are environment keywords (for ``plan_sweep(env_kwargs=...)``)."""
        return {k: v for k, v in self.overrides.items() if k != POLICY_MODE_KEY}

    def simulation_key(self) -> str:
        """Equal for variants whose trials are the same runs (they differ in the landing class only)."""
        s = {k: v for k, v in self.settings.items() if k != "landing_class"}
        return json.dumps(s, sort_keys=True, default=str)


def variants() -> list[Variant]:
    """``paper``, ``paper + <factor>`` per factor, ``authors_gazebo``, ``authors_gazebo - <factor>``, then
    ``paper + <option>`` and ``authors_gazebo + <option>`` per inferred option (:data:`SENSITIVITIES`)."""
    out = [Variant(BASE, BASELINE, "", BASE)]
    out += [Variant(f"{BASE} + {f}", ALONE, f, BASE, {k: v[1] for k, v in kv.items()}) for f, kv in FACTORS.items()]
    out.append(Variant(TARGET, BASELINE, "", TARGET))
    out += [
        Variant(f"{TARGET} - {f}", LEFT_OUT, f, TARGET, {k: v[0] for k, v in kv.items()}) for f, kv in FACTORS.items()
    ]
    out += [
        Variant(f"{preset} + {name}", SENSITIVITY, name, preset, dict(kv))
        for preset in (BASE, TARGET)
        for name, kv in SENSITIVITIES.items()
    ]
    return out


def variant_names() -> list[str]:
    """The names of :func:`variants`, in their order."""
    return [v.name for v in variants()]


def _variant(name: str) -> Variant:
    by_name = {v.name: v for v in variants()}
    if name not in by_name:
        raise ValueError(f"unknown variant {name!r}; known variants: {list(by_name)}")
    return by_name[name]


# ---------------------------------------------------------------------------------- sweeping
CELL_KEYS = ["v_mps", "phi_deg"]


def cell_rates(trials: pd.DataFrame, landing_class: str) -> pd.DataFrame:
    """Per-cell rates of a sweep's trials under ``landing_class`` ("paper" | "authors").

    :func:`~invland_lib.eval.sweep.landing_rates`, with ``four_leg_rate`` and
    ``two_leg_rate`` set to the given class, the four-leg successes, a 95 % Wilson interval
    (:func:`~invland_lib.experiments.robustness.wilson_interval`) and the mean *true* tau at the
    trigger (the observed tau differs from it under body-frame sensing and old samples).
    """
    if landing_class not in ("paper", "authors"):
        raise ValueError(f"landing_class must be 'paper' or 'authors', got {landing_class!r}")
    rates = landing_rates(trials)
    g = trials.groupby(CELL_KEYS, sort=True)
    rates["landing_class"] = landing_class
    rates["four_leg_rate"] = rates[f"four_leg_rate_{landing_class}"]
    rates["two_leg_rate"] = rates[f"two_leg_rate_{landing_class}"]
    rates["four_leg_successes"] = g[f"four_leg_{landing_class}"].sum().astype(int).to_numpy()
    rates["mean_tau_trg_true_s"] = g["tau_trg_true_s"].mean().to_numpy()
    bounds = [wilson_interval(int(k), int(n)) for k, n in zip(rates["four_leg_successes"], rates["n"])]
    rates["ci_low"] = [b[0] for b in bounds]
    rates["ci_high"] = [b[1] for b in bounds]
    return rates


def _check_grid(grid: Any) -> tuple[list[float], list[float]]:
    if not (isinstance(grid, (tuple, list)) and len(grid) == 2):
        raise ValueError(f"grid must be (v_values, phi_values), got {grid!r}")
    v, phi = (list(map(float, g)) for g in grid)
    if not v or not phi:
        raise ValueError(f"grid must have at least one V and one phi, got {grid!r}")
    return v, phi


def run_ablation(
    policy: Policy,
    grid: tuple[Sequence[float], Sequence[float]],
    trials: int = 20,
    seed: int = 0,
    workers: int = 1,
    names: Iterable[str] | None = None,
    progress: bool = False,
) -> pd.DataFrame:
    """Sweep ``policy`` through every variant (or those in ``names``) on ``grid`` = (V values, phi values).

    Returns one row per (variant, cell): ``variant``, ``kind``, ``factor``, ``preset``,
    ``landing_class``, ``policy_mode`` (as recorded: "fixed" for a policy without Gaussian heads),
    then :func:`cell_rates`. Variants that differ only in the landing class are simulated once.
    """
    v_values, phi_values = _check_grid(grid)
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    workers = check_workers(workers)
    chosen = variants() if names is None else [_variant(n) for n in names]
    plans: dict[str, SweepPlan] = {}
    for var in chosen:
        key = var.simulation_key()
        if key not in plans:
            acting, recorded = apply_policy_mode(policy, var.policy_mode, strict=False)
            plans[key] = plan_sweep(
                acting,
                v_values,
                phi_values,
                trials=int(trials),
                seed=seed,
                workers=workers,
                env_kwargs=var.env_overrides,
                preset=var.preset,
                policy_mode=var.policy_mode if recorded != FIXED_POLICY else "mean",
            )
    # Every variant's cells in one pool: no idle tail at the end of each variant's sweep.
    swept = dict(zip(plans, run_sweeps(plans.values(), workers, progress, desc="ablation")))
    tables = []
    for var in chosen:
        rates = cell_rates(swept[var.simulation_key()], var.landing_class)
        rates.insert(0, "preset", var.preset)
        rates.insert(0, "factor", var.factor)
        rates.insert(0, "kind", var.kind)
        rates.insert(0, "variant", var.name)
        tables.append(rates)
    return pd.concat(tables, ignore_index=True)


# ---------------------------------------------------------------------------------- trends
PHI30 = float(PUBLISHED["weakest_phi_deg"])  # docs/reference.md §8.3, §12
#: The trends :func:`trend_table` measures, in display order (all four-leg rates under the
#: variant's landing class unless named otherwise).
TRENDS = (
    "mean_four_leg_rate",
    "median_four_leg_rate",
    "slow_steep_mean",
    "slow_shallow_mean",
    "fast_mean",
    "phi30_mean",
    "phi30_margin",
    "all_or_nothing_share",
    "mean_two_leg_rate",
    "mean_tau_trg_true_s",
)
_REGION_TRENDS = {"slow_steep_mean": "slow_steep", "slow_shallow_mean": "slow_shallow", "fast_mean": "fast"}


def _mean_se(cells: pd.DataFrame) -> float:
    """Binomial standard error of the mean of the cells' rates (cells independent)."""
    if cells.empty:
        return math.nan
    p, n = cells["four_leg_rate"].to_numpy(float), cells["n"].to_numpy(float)
    return float(np.sqrt(np.sum(p * (1 - p) / n)) / len(cells))


def _trends_of(rates: pd.DataFrame) -> dict[str, Any]:
    base = summarize_rates(rates)
    out: dict[str, Any] = {
        "n_cells": len(rates),
        "trials_per_cell": int(rates["n"].min()),
        "mean_four_leg_rate": base["mean_four_leg_rate"],
        "median_four_leg_rate": base["median_four_leg_rate"],
        "slow_steep_mean": base["slow_steep_mean"],
        "fast_mean": base["fast_mean"],
        "weakest_phi_deg": base["weakest_phi_deg"],
        "mean_two_leg_rate": base["mean_two_leg_rate"],
    }
    shallow = rates[REGIONS["slow_shallow"].mask(rates.v_mps, rates.phi_deg)]
    out["slow_shallow_mean"] = float(shallow["four_leg_rate"].mean()) if len(shallow) else math.nan
    by_phi = rates.groupby("phi_deg")["four_leg_rate"].mean()
    out["weakest_phi_rate"] = float(by_phi.min())
    is30 = np.isclose(by_phi.index.to_numpy(float), PHI30)
    col30 = rates[np.isclose(rates["phi_deg"], PHI30)]
    out["phi30_mean"] = float(by_phi[is30].iloc[0]) if is30.any() else math.nan
    # > 0: phi = 30 is the weakest column by this much; < 0: another column is weaker.
    others = by_phi[~is30]
    out["phi30_margin"] = float(others.min() - out["phi30_mean"]) if is30.any() and len(others) else math.nan
    out["weakest_is_phi30"] = bool(is30.any() and np.isclose(out["weakest_phi_deg"], PHI30))
    out["all_or_nothing_share"] = all_or_nothing_share(rates)
    out["mean_tau_trg_true_s"] = float(rates["mean_tau_trg_true_s"].mean())
    # Approximate standard errors of the trends that are means of cells.
    out["mean_four_leg_rate_se"] = _mean_se(rates)
    for trend, region in _REGION_TRENDS.items():
        out[f"{trend}_se"] = _mean_se(rates[REGIONS[region].mask(rates.v_mps, rates.phi_deg)])
    out["phi30_mean_se"] = _mean_se(col30) if len(col30) else math.nan
    if is30.any() and len(others):
        weakest_other = rates[np.isclose(rates["phi_deg"], float(others.idxmin()))]
        out["phi30_margin_se"] = math.hypot(out["phi30_mean_se"], _mean_se(weakest_other))
    else:
        out["phi30_margin_se"] = math.nan
    return out


def trend_table(rates: pd.DataFrame) -> pd.DataFrame:
    """Per variant of a :func:`run_ablation` table: the published trends (module docstring).

    Columns: ``variant``, ``kind``, ``factor``, ``landing_class``, the :data:`TRENDS`,
    ``weakest_phi_deg``, ``weakest_phi_rate``, ``weakest_is_phi30``, ``n_cells``,
    ``trials_per_cell`` and ``<trend>_se`` for the trends that are means of cells. Variants keep
    the table's order.
    """
    missing = [
        c for c in ("variant", "kind", "factor", "landing_class", *CELL_KEYS, "four_leg_rate", "n") if c not in rates
    ]
    if missing:
        raise ValueError(f"rates table lacks column(s) {missing}; pass the table run_ablation returns")
    rows = []
    for name, grp in rates.groupby("variant", sort=False):
        first = grp.iloc[0]
        rows.append(
            {
                "variant": name,
                "kind": first["kind"],
                "factor": first["factor"],
                "landing_class": first["landing_class"],
                **_trends_of(grp),
            }
        )
    return pd.DataFrame(rows)


def cell_table(rates: pd.DataFrame, variant: str, digits: int = 2) -> pd.DataFrame:
    """One variant's four-leg rates as a V x phi table of "rate [low, high]" (95 % Wilson)."""
    grp = rates[rates["variant"] == variant]
    if grp.empty:
        raise ValueError(f"no rows of variant {variant!r}; variants: {list(dict.fromkeys(rates['variant']))}")
    text = grp.assign(
        cell=[
            f"{r:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"
            for r, lo, hi in zip(grp.four_leg_rate, grp.ci_low, grp.ci_high)
        ]
    )
    return text.pivot(index="v_mps", columns="phi_deg", values="cell")


EFFECT_TRENDS = (
    "mean_four_leg_rate",
    "median_four_leg_rate",
    "slow_steep_mean",
    "slow_shallow_mean",
    "fast_mean",
    "phi30_margin",
    "all_or_nothing_share",
)


def _by_variant(trends: pd.DataFrame) -> pd.DataFrame:
    """The trend table indexed by variant, checked to hold both baselines."""
    by = trends.set_index("variant")
    for base in (BASE, TARGET):
        if base not in by.index:
            raise ValueError(f"trends lack the baseline variant {base!r}")
    return by


def _moves(row: Mapping[str, Any], labels: Iterable[str]) -> bool:
    """Whether any ``<label>_delta`` of ``row`` exceeds :data:`MOVES_SE` times its ``<label>_se``."""
    return bool(
        any(
            abs(row[f"{lab}_delta"]) > MOVES_SE * row[f"{lab}_se"]
            for lab in labels
            if np.isfinite(row[f"{lab}_delta"]) and np.isfinite(row[f"{lab}_se"])
        )
    )


def factor_effects(trends: pd.DataFrame, trend_names: Sequence[str] = EFFECT_TRENDS) -> pd.DataFrame:
    """Which factor moves which trend and by how much: one row per (factor, trend).

    ``alone_delta`` = trend(paper + factor) - trend(paper); ``left_out_delta`` =
    trend(authors_gazebo - factor) - trend(authors_gazebo). ``*_se`` is the binomial standard
    error of the difference with the two variants taken as independent (a conservative bound:
    the variants share trial seeds); NaN for trends that are not means of cells. ``moves`` is
    True when either change exceeds :data:`MOVES_SE` times its standard error.
    ``alone_weakest_is_phi30`` and ``left_out_weakest_is_phi30`` say whether phi = 30 is the
    weakest column in the variant.
    """
    by = _by_variant(trends)
    rows = []
    for factor in FACTORS:
        alone, left = f"{BASE} + {factor}", f"{TARGET} - {factor}"
        for trend in trend_names:
            row: dict[str, Any] = {"factor": factor, "trend": trend}
            for label, name, base in (("alone", alone, BASE), ("left_out", left, TARGET)):
                if name not in by.index:
                    row.update({f"{label}_delta": math.nan, f"{label}_se": math.nan})
                    continue
                row[f"{label}_delta"], row[f"{label}_se"] = _delta(by, name, base, trend)
                row[f"{label}_weakest_is_phi30"] = bool(by.at[name, "weakest_is_phi30"])
            row["moves"] = _moves(row, ("alone", "left_out"))
            rows.append(row)
    return pd.DataFrame(rows)


#: The columns of :func:`sensitivity_effects`, per preset the option is added to.
SENSITIVITY_ON = {BASE: "on_paper", TARGET: "on_authors"}


def _delta(by: pd.DataFrame, name: str, base: str, trend: str) -> tuple[float, float]:
    """trend(name) - trend(base) and its standard error (the two taken as independent; NaN if none)."""
    se = f"{trend}_se"
    d = float(by.at[name, trend] - by.at[base, trend])
    return d, (float(math.hypot(by.at[name, se], by.at[base, se])) if se in by else math.nan)


def sensitivity_effects(trends: pd.DataFrame, trend_names: Sequence[str] = EFFECT_TRENDS) -> pd.DataFrame:
    """What each inferred option (:data:`SENSITIVITIES`) changes: one row per (option, trend).

    ``on_paper_delta`` = trend(paper + option) - trend(paper); ``on_authors_delta`` =
    trend(authors_gazebo + option) - trend(authors_gazebo); ``*_se`` as in :func:`factor_effects`;
    ``moves`` when either change exceeds :data:`MOVES_SE` standard errors. A variant not in
    ``trends`` gives NaN. The options are in no preset (docs/reference.md §10.4), so these are
    sensitivities of the result to a hypothesis, not parts of either simulator.
    """
    by = _by_variant(trends)
    rows = []
    for option in SENSITIVITIES:
        for trend in trend_names:
            row: dict[str, Any] = {"option": option, "trend": trend}
            for base, label in SENSITIVITY_ON.items():
                name = f"{base} + {option}"
                d, se = _delta(by, name, base, trend) if name in by.index else (math.nan, math.nan)
                row.update({f"{label}_delta": d, f"{label}_se": se})
            row["moves"] = _moves(row, SENSITIVITY_ON.values())
            rows.append(row)
    return pd.DataFrame(rows)


def sensitivity_values(sens: pd.DataFrame, trend: str = "slow_shallow_mean") -> dict[str, Any]:
    """What the ``sensitivities`` sentence says, from :func:`sensitivity_effects`: per inferred option,
    its change of the grid mean and of ``trend`` on each preset, with their standard errors."""
    by = sens.set_index(["option", "trend"])
    options = []
    for option in dict.fromkeys(sens["option"]):
        changes = [
            {"trend": t, **by.loc[(option, t), ["on_paper_delta", "on_paper_se", "on_authors_delta", "on_authors_se"]]}
            for t in dict.fromkeys(["mean_four_leg_rate", trend])
            if (option, t) in by.index
        ]
        if changes:
            options.append({"option": option, "changes": changes})
    return {"options": options, "base": BASE, "target": TARGET}


def biggest_movers(effects: pd.DataFrame) -> pd.DataFrame:
    """Per trend, the factor with the largest change alone and the one with the largest left out."""
    rows = []
    for trend, grp in effects.groupby("trend", sort=False):
        row: dict[str, Any] = {"trend": trend}
        for label in ("alone", "left_out"):
            d = grp[f"{label}_delta"].abs()
            if d.notna().any():
                best = grp.loc[d.idxmax()]
                row[f"{label}_factor"] = best["factor"]
                row[f"{label}_delta"] = best[f"{label}_delta"]
                row[f"{label}_se"] = best[f"{label}_se"]
            else:
                row.update({f"{label}_factor": "", f"{label}_delta": math.nan, f"{label}_se": math.nan})
        rows.append(row)
    return pd.DataFrame(rows)


def effects_values(trends: pd.DataFrame, effects: pd.DataFrame, label: str = "") -> dict[str, Any]:
    """What the ``ablation`` sentence says, from :func:`trend_table` and :func:`factor_effects`: the
    grid mean under both presets beside the published one, the factor that moves it most alone and
    the one that moves it most left out (:func:`biggest_movers`), and the factors that move no trend
    (``quiet``: every change exactly 0; ``still``: none beyond :data:`MOVES_SE` standard errors)."""
    by = trends.set_index("variant")
    mover = biggest_movers(effects).set_index("trend").loc["mean_four_leg_rate"]
    with_se = effects.dropna(subset=["alone_se", "left_out_se"], how="all")
    quiet = [
        f
        for f, grp in with_se.groupby("factor", sort=False)
        if not grp["moves"].any()
        and not (effects.loc[effects.factor == f, ["alone_delta", "left_out_delta"]].abs() > 0).any().any()
    ]
    still = [f for f, grp in with_se.groupby("factor", sort=False) if not grp["moves"].any() and f not in quiet]
    return {
        "label": label,
        "base": BASE,
        "target": TARGET,
        "base_mean": float(by.loc[BASE, "mean_four_leg_rate"]),
        "target_mean": float(by.loc[TARGET, "mean_four_leg_rate"]),
        "published_mean": float(PUBLISHED["rate_mean"]),
        "mover": mover.to_dict(),
        "quiet": quiet,
        "still": still,
        "moves_se": MOVES_SE,
    }


# ---------------------------------------------------------------------------------- reach limit
REACH_TAU_START_S = 0.40  # the scan starts here (or at the launch, if that is closer)
REACH_TAU_MIN_S = 0.10  # and gives up this close to the ceiling


def _reach_env(preset: str) -> InvertedLandingEnv:
    """The sweep environment of ``preset`` with the nominal robot and a phase-locked clock."""
    return InvertedLandingEnv(
        preset=preset,
        domain_randomization=False,
        decision_phase=0.0,
        observation_age=0.0,
        **sweep_preset(preset)["env"],
    )


def _fly_at_step(env: InvertedLandingEnv, v: float, phi: float, k: int, my_nmm: float) -> tuple[float, Any]:
    """Launch, run ``k`` physics steps, flip with ``my_nmm``; (true tau at the flip, outcome).

    A run that ends before the flip (it touched the ceiling first) returns tau = NaN.
    """
    sim = env.sim
    sim.launch(v, phi, seed=0)
    sim.advance(k)
    if sim.done:
        return math.nan, sim.outcome
    sim.flip(my_nmm)
    o = sim.finish()
    return float(cues(o.d_ceil_trg_m, o.vz_trg_mps, o.vx_trg_mps)[0]), o


def _reach_job(job: tuple) -> dict[str, Any]:
    preset, v, phi, my_nmm, tau_check_s = job
    env = _reach_env(preset)
    dt = env.sim.world.timestep_s
    tau0 = env.sim.world.tau0_s
    reaches = {}

    def reached(k: int) -> bool:
        if k not in reaches:
            tau, o = _fly_at_step(env, v, phi, k, my_nmm)
            reaches[k] = (tau, o.pads_attached >= 1)
        return reaches[k][1]

    def bisect(lo: int, hi: int, reached_at_hi: bool) -> tuple[int, int]:
        """Narrow (lo, hi) to neighbouring steps with reached(lo) != reached(hi)."""
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if reached(mid) == reached_at_hi:
                hi = mid
            else:
                lo = mid
        return lo, hi

    # The scan flips at every 10 ms decision from the launch (or tau = 0.4 s) to tau = 0.1 s. The
    # early edge is bisected over the 1 ms steps before the first decision whose flip reaches; too
    # late a flip misses as well (the body strikes the ceiling before the legs swing up), so the
    # late edge is bisected after the last decision that reaches. Misses between the two are counted.
    steps = env.sim.world.steps_per_decision
    k_start = max(0, int(round((tau0 - REACH_TAU_START_S) / dt)))
    k_end = int(round((tau0 - REACH_TAU_MIN_S) / dt))
    grid = list(range(k_start, k_end + 1, steps))
    flags = [reached(k) for k in grid]
    nan = math.nan
    row: dict[str, Any] = {"preset": preset, "v_mps": v, "phi_deg": phi, "my_nmm": my_nmm}
    row.update(reach_limit_tau_s=nan, first_miss_tau_s=nan, reach_limit_step=-1, late_limit_tau_s=nan, window_s=nan)
    if not any(flags):
        row.update(status="never reaches", window_gaps=0)
    else:
        first = flags.index(True)
        last = len(flags) - 1 - flags[::-1].index(True)
        row["window_gaps"] = int(sum(not f for f in flags[first:last]))
        if first == 0:
            row.update(
                reach_limit_tau_s=reaches[grid[0]][0], reach_limit_step=grid[0], status="reaches at the scan start"
            )
        else:
            lo, hi = bisect(grid[first - 1], grid[first], True)
            row.update(
                reach_limit_tau_s=reaches[hi][0],
                first_miss_tau_s=reaches[lo][0],
                reach_limit_step=hi,
                status="bracketed",
            )
        if last < len(grid) - 1:
            late, _ = bisect(grid[last], grid[last + 1], False)
            row["late_limit_tau_s"] = reaches[late][0]
            row["window_s"] = row["reach_limit_tau_s"] - row["late_limit_tau_s"]
    # The scripted trigger at a fixed tau on the 10 ms decision grid (docs/reference.md §12).
    if tau_check_s is not None:
        o = fly_scripted(env.sim, v, phi, tau_trigger_s=tau_check_s, my_nmm=my_nmm, seed=0)
        row.update(
            scripted_tau_s=tau_check_s,
            scripted_tau_true_s=float(cues(o.d_ceil_trg_m, o.vz_trg_mps, o.vx_trg_mps)[0]) if o.triggered else math.nan,
            scripted_pads=int(o.pads_attached),
            scripted_four_leg_paper=bool(o.four_leg),
            scripted_four_leg_authors=bool(o.four_leg_authors),
        )
    row["resolution_s"] = dt
    return row


def reach_limit(
    phi_values: Iterable[float],
    v_mps: float | Iterable[float],
    my_nmm: float = 7.8,
    preset: str = BASE,
    tau_check_s: float | None = DEPLOYED_TRIGGER["tau_s"],
    workers: int = 1,
) -> pd.DataFrame:
    """Per (V, phi): the largest trigger tau whose flip still brings a pad to the ceiling, and the
    smallest (the window of flips that reach).

    Physics: the sweep environment of ``preset`` (its mass, approach, contact, motor cut-off and
    sweep launch distance; nominal robot, no domain randomization), a scripted flip with
    ``my_nmm`` (the default 7.8 N mm lies in the learned 7.1-8.0 N mm, docs/reference.md §8.2).
    The flip time is scanned on the 10 ms decision grid from tau = 0.4 s (or the launch) towards
    the ceiling, and the decision before the first flip that reaches is bisected over its 1 ms
    physics steps. ``reach_limit_tau_s`` is the true tau at the earliest flip that still reaches,
    ``first_miss_tau_s`` at the step before it (``reach_limit_step``: that flip's physics step after
    the launch). Flips too close to the ceiling miss as well (the body strikes first):
    ``late_limit_tau_s`` is the true tau at the latest flip that still reaches (NaN if the flip at
    tau = 0.1 s still reaches), ``window_s`` the width between the two edges and ``window_gaps``
    the decisions inside the window whose flip misses all the same. ``status`` says "bracketed",
    "never reaches" (no flip down to tau = 0.1 s reaches) or "reaches at the scan start".
    (docs/reference.md §12 puts the early edge near 0.25 s at phi = 30 deg, 0.265 s at 45 and
    0.28 s at 60.)

    With ``tau_check_s`` (default: the deployed network's 0.236 s, §12) each row also holds the
    outcome of :func:`~invland_lib.sim.simulator.fly_scripted` triggering there on the 10 ms grid.
    """
    phis = [float(p) for p in phi_values]
    vs = [float(v_mps)] if isinstance(v_mps, (int, float, np.floating)) else [float(v) for v in v_mps]
    if not phis or not vs:
        raise ValueError("phi_values and v_mps must not be empty")
    for name, values, lo, hi in (("phi_values", phis, *PHI_LIMITS_DEG), ("v_mps", vs, *V_LIMITS_MPS)):
        if not all(math.isfinite(x) and lo < x <= hi for x in values):
            raise ValueError(f"{name} must be finite and in ({lo}, {hi}], got {values}")
    my_max = MotorParams().my_max_nmm
    if not (math.isfinite(my_nmm) and 0 < my_nmm <= my_max):
        raise ValueError(f"my_nmm must be in (0, {my_max:g}] N mm, got {my_nmm!r}")
    _reach_env(preset).close()  # a bad preset fails here, naming itself
    jobs = [(preset, v, phi, float(my_nmm), tau_check_s) for v in vs for phi in phis]
    return pd.DataFrame(parallel_map(_reach_job, jobs, check_workers(workers)))


def trigger_margins(rates: pd.DataFrame, reach: pd.DataFrame, pairs: Mapping[str, str] | None = None) -> pd.DataFrame:
    """Where each policy triggers against the reach limit, per phi.

    ``pairs`` maps a variant of ``rates`` to the preset whose reach limit applies (default: each
    baseline to its own preset). Per (variant, phi): the mean true tau at the trigger over the V
    cells, the mean early edge (``reach_limit_tau_s``) and late edge (``late_limit_tau_s``) of the
    reach window over the same V, ``margin_s`` = trigger - early edge (> 0: earlier than the pads
    can reach), ``late_margin_s`` = trigger - late edge (< 0: too late, the body strikes first),
    and the shares of V cells whose mean trigger is beyond either edge (``share_beyond``,
    ``share_late``). ``rates`` may hold a ``policy`` column (kept in the output).
    """
    pairs = dict(pairs or {BASE: BASE, TARGET: TARGET})
    keys = ["policy"] if "policy" in rates.columns else []
    rows = []
    for variant, preset in pairs.items():
        sub = rates[rates["variant"] == variant]
        lim = reach[reach["preset"] == preset][["v_mps", "phi_deg", "reach_limit_tau_s", "late_limit_tau_s"]]
        if sub.empty or lim.empty:
            continue
        m = sub.merge(lim, on=CELL_KEYS, how="inner")
        m["beyond"] = m["mean_tau_trg_true_s"] > m["reach_limit_tau_s"]
        m["late"] = m["mean_tau_trg_true_s"] < m["late_limit_tau_s"]
        m["margin"] = m["mean_tau_trg_true_s"] - m["reach_limit_tau_s"]
        m["late_margin"] = m["mean_tau_trg_true_s"] - m["late_limit_tau_s"]
        for key, grp in m.groupby(keys + ["phi_deg"], sort=True):
            key = key if isinstance(key, tuple) else (key,)
            valid = grp.dropna(subset=["mean_tau_trg_true_s"])
            rows.append(
                {
                    **dict(zip(keys + ["phi_deg"], key)),
                    "variant": variant,
                    "physics": preset,
                    "mean_tau_trg_true_s": float(valid["mean_tau_trg_true_s"].mean()) if len(valid) else math.nan,
                    "reach_limit_tau_s": float(grp["reach_limit_tau_s"].mean()),
                    "margin_s": float(valid["margin"].mean()) if len(valid) else math.nan,
                    "late_limit_tau_s": float(grp["late_limit_tau_s"].mean()),
                    "late_margin_s": float(valid["late_margin"].mean()) if len(valid) else math.nan,
                    "share_beyond": float(valid["beyond"].mean()) if len(valid) else math.nan,
                    "share_late": float(valid["late"].mean()) if len(valid) else math.nan,
                    "four_leg_rate": float(grp["four_leg_rate"].mean()),
                }
            )
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------- figures


def reach_values(margins: pd.DataFrame, reach: pd.DataFrame) -> dict[str, Any]:
    """What the ``reach`` sentence says, from :func:`reach_limit` and :func:`trigger_margins` at phi = 30
    deg: per preset, the reach limit's mean and range over V and the narrowest window of flips that
    reach; per policy, its mean trigger, its margin to the reach limit (``beyond``: too early to reach)
    and the shares of V cells whose mean trigger is too early or too late."""
    presets = []
    for preset, grp in reach[np.isclose(reach["phi_deg"], PHI30)].groupby("preset", sort=False):
        widths = grp.dropna(subset=["window_s"])
        narrow = widths.loc[widths["window_s"].idxmin()] if len(widths) else None
        presets.append(
            {
                "preset": preset,
                "limit_mean_s": float(grp["reach_limit_tau_s"].mean()),
                "limit_min_s": float(grp["reach_limit_tau_s"].min()),
                "limit_max_s": float(grp["reach_limit_tau_s"].max()),
                "narrowest": None
                if narrow is None
                else {k: float(narrow[k]) for k in ("v_mps", "late_limit_tau_s", "reach_limit_tau_s", "window_s")},
            }
        )
    policies = []
    if not margins.empty:
        keys = ["policy", "variant"] if "policy" in margins.columns else ["variant"]
        for key, grp in margins.groupby(keys, sort=False):
            g30 = grp[np.isclose(grp["phi_deg"], PHI30)]
            name = " @ ".join(map(str, key if isinstance(key, tuple) else (key,)))
            if g30.empty or not np.isfinite(g30["mean_tau_trg_true_s"].iloc[0]):
                policies.append({"name": name, "triggers": False})
                continue
            r = g30.iloc[0]
            policies.append(
                {
                    "name": name,
                    "triggers": True,
                    "beyond": bool(r.margin_s > 0),
                    **{k: float(r[k]) for k in ("mean_tau_trg_true_s", "margin_s", "share_beyond", "share_late")},
                    "four_leg_rate": float(r.four_leg_rate),
                }
            )
    return {"phi_deg": PHI30, "presets": presets, "policies": policies}
