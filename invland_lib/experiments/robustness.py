"""Robustness of trained policies: landing rate under sensor noise and under mass/inertia mismatch.

Two studies, each over the training distribution of approaches (V ~ U[1.5, 3.5] m/s,
phi ~ U[30, 90] deg) in the training simulator, reporting the four-leg landing rate per level
with a 95% Wilson score interval:

* :func:`noise_study` — Gaussian noise on each observed cue, at multiples of a base standard
  deviation per channel (:data:`BASE_NOISE`); the robot is nominal (no domain randomization), so
  noise is the only perturbation.
* :func:`mismatch_study` — the robot's total mass or total Iyy set off its nominal value by fixed
  offsets (one parameter at a time, the other nominal), clean observations.

Every level flies the *same* episodes (the same approach conditions and episode seeds, drawn from
``seed`` and the episode number only), so differences between levels and between policies are
not sampling noise of the conditions (common random numbers). Results do not depend on
``workers``. A policy may be one policy or one per training seed (``{seed: policy}``); the
per-episode tables (:func:`noise_trials`, :func:`mismatch_trials`) keep every approach's outcome,
which :func:`dr_effects` needs: its DR-minus-no-DR effects carry a cluster bootstrap interval over
the training seeds and the approaches (:func:`cluster_bootstrap`, docs/reference.md §7.1).

Base noise (:data:`BASE_NOISE`, level 1): tau 10 ms (one decision period of trigger timing),
theta_x 0.1 1/s (about 5% of a typical 2 1/s at the trigger), D_ceil 10 mm (a small time-of-flight
range sensor's noise). These stand for onboard sensors, the paper's stated next step.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.envs.landing_env import PHI_RANGE_DEG, V_RANGE_MPS, InvertedLandingEnv
from invland_lib.eval.parallel import check_workers, parallel_map
from invland_lib.eval.stats import N_RESAMPLES, check_count, cluster_bootstrap, wilson_interval
from invland_lib.eval.sweep import run_episode
from invland_lib.learn.policies import Policy
from invland_lib.sim.params import Randomization, RobotParams
from invland_lib.sim.sensing import SensorNoise

BASE_NOISE = SensorNoise(tau_std_s=0.01, theta_x_std_per_s=0.1, d_ceil_std_m=0.01)
DEFAULT_NOISE_LEVELS = (0.0, 1.0, 2.0, 4.0, 8.0)
# 0, +-1, +-2, +-4, +-6 training std of each parameter (0.5 g, 1.5e-6 kg m^2): inside the
# randomization and well past it (a different battery or gear is a gram or two).
DEFAULT_MASS_OFFSETS_G = (-3.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 3.0)
DEFAULT_IYY_OFFSETS = (-9.0, -6.0, -3.0, -1.5, 0.0, 1.5, 3.0, 6.0, 9.0)  # multiples of 1e-6 kg m^2
NOMINAL_MASS_KG = RobotParams().total_mass_kg
NOMINAL_IYY = RobotParams().total_inertia[1]
MASS_STD_KG = Randomization().mass_std_kg
IYY_STD = Randomization().iyy_std
CHUNK = 50  # episodes per job: small enough to keep 2 workers busy and the bar moving


RATE_COLUMNS = [
    "n",
    "four_leg",
    "four_leg_rate",
    "ci_low",
    "ci_high",
    "two_leg_rate",
    "body_contact_rate",
    "trigger_rate",
    "mean_tau_trg_s",
]
NOISE_LEVEL_COLUMNS = ["noise_level", "tau_std_s", "theta_x_std_per_s", "d_ceil_std_m"]
MISMATCH_LEVEL_COLUMNS = ["parameter", "offset", "offset_unit", "offset_std", "total_mass_kg", "total_iyy"]
# "seed": the policy's training seed (<NA> for a policy given alone)
NOISE_COLUMNS = ["policy", "seed"] + NOISE_LEVEL_COLUMNS + RATE_COLUMNS
MISMATCH_COLUMNS = ["policy", "seed"] + MISMATCH_LEVEL_COLUMNS + RATE_COLUMNS
# One row per (policy, seed, level, approach); "approach" is the episode's number in episode_plan.
EPISODE_COLUMNS = ["approach", "v_mps", "phi_deg", "four_leg", "two_leg", "body_contact", "triggered", "tau_trg_s"]
NOISE_TRIAL_COLUMNS = ["policy", "seed"] + NOISE_LEVEL_COLUMNS + EPISODE_COLUMNS
MISMATCH_TRIAL_COLUMNS = ["policy", "seed"] + MISMATCH_LEVEL_COLUMNS + EPISODE_COLUMNS


def episode_plan(n_episodes: int, seed: int) -> list[tuple[float, float, int]]:
    """(V, phi, episode seed) per episode, from ``seed`` and the episode number only."""
    out = []
    for i in range(n_episodes):
        rng = np.random.default_rng([int(seed), i])
        v = float(rng.uniform(*V_RANGE_MPS))
        phi = float(rng.uniform(*PHI_RANGE_DEG))
        out.append((v, phi, int(rng.integers(0, 2**31 - 1))))
    return out


def _run_job(job: tuple) -> tuple[Any, list[tuple[bool, bool, bool, bool, float]]]:
    key, policy, env_kwargs, options, episodes = job
    env = InvertedLandingEnv(**env_kwargs)
    out = []
    for v, phi, seed in episodes:
        info, _ = run_episode(env, policy, (v, phi), seed=seed, options=options)
        out.append(
            (
                bool(info["four_leg"]),
                bool(info["two_leg"]),
                bool(info["body_contact"]),
                bool(info["triggered"]),
                float(info["tau_trg_s"]),
            )
        )
    env.close()
    return key, out


Policies = Mapping[str, "Policy | Mapping[int, Policy]"]


def _check_policies(policies: Policies) -> list[tuple[str, int | None, Policy]]:
    """``(name, training seed or None, policy)`` of each policy: a name maps to one policy or to
    ``{seed: policy}``, one per training seed."""
    if not isinstance(policies, Mapping) or not policies:
        raise ValueError("policies must be a non-empty dict {name: policy} or {name: {seed: policy}}")
    out = []
    for name, pol in policies.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"policy names must be non-empty strings, got {name!r}")
        if isinstance(pol, Mapping):
            if not pol:
                raise ValueError(f"policy {name!r} has no seeds (an empty {{seed: policy}})")
            for s, p in pol.items():
                if isinstance(s, bool) or not isinstance(s, (int, np.integer)):
                    raise ValueError(f"policy {name!r}: seeds must be integers, got {s!r}")
                out.append((name, int(s), p))
        else:
            out.append((name, None, pol))
    for name, s, pol in out:
        if not callable(getattr(pol, "act", None)):
            raise ValueError(f"policy {name!r}{'' if s is None else f' seed {s}'} has no act(obs, rng) method")
    return out


def _check_levels(name: str, values: Sequence[float], nonnegative: bool) -> list[float]:
    try:
        out = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}") from None
    if not out:
        raise ValueError(f"{name} is empty")
    if not all(math.isfinite(v) for v in out) or (nonnegative and min(out) < 0):
        raise ValueError(f"{name} must hold finite{' non-negative' if nonnegative else ''} numbers, got {out}")
    return out


def _run(
    specs: dict[Any, tuple[Policy, dict[str, Any], dict[str, Any]]], plan: list, workers: int, progress: bool, desc: str
) -> dict[Any, list]:
    """Fly ``plan`` under every spec; returns spec key -> per-episode results in plan order."""
    jobs = [
        ((key, k), pol, env_kwargs, options, plan[k : k + CHUNK])
        for key, (pol, env_kwargs, options) in specs.items()
        for k in range(0, len(plan), CHUNK)
    ]
    done = parallel_map(_run_job, jobs, workers, progress, desc=desc, unit="ep", weight=lambda job: len(job[4]))
    results: dict[Any, list] = {key: [] for key in specs}
    for (key, _), res in done:  # job order: each spec's chunks in plan order
        results[key].extend(res)
    return results


def _rates(episodes: list[tuple[bool, bool, bool, bool, float]]) -> dict[str, float]:
    arr = np.array([e[:4] for e in episodes], dtype=bool)
    taus = np.array([e[4] for e in episodes], dtype=float)
    n, k = len(arr), int(arr[:, 0].sum())
    lo, hi = wilson_interval(k, n)
    return {
        "n": n,
        "four_leg": k,
        "four_leg_rate": k / n,
        "ci_low": lo,
        "ci_high": hi,
        "two_leg_rate": float(arr[:, 1].mean()),
        "body_contact_rate": float(arr[:, 2].mean()),
        "trigger_rate": float(arr[:, 3].mean()),
        "mean_tau_trg_s": float(np.nanmean(taus)) if np.isfinite(taus).any() else math.nan,
    }


def _workers(workers: int | None) -> int:
    if workers is None:
        return max(1, min(2, os.cpu_count() or 1))
    return check_workers(workers)


def _trial_table(
    plan: list, flown: list[tuple[str, int | None, dict[str, Any], list]], columns: list[str]
) -> pd.DataFrame:
    """The per-episode table: ``flown`` is (policy, seed, level columns, episodes in plan order)."""
    rows = [
        {"policy": name, "seed": seed, **level, "approach": k, "v_mps": v, "phi_deg": phi}
        | dict(zip(EPISODE_COLUMNS[3:], outcome))
        for name, seed, level, episodes in flown
        for k, ((v, phi, _), outcome) in enumerate(zip(plan, episodes))
    ]
    table = pd.DataFrame(rows, columns=columns)
    return table.astype({"seed": "Int64", "approach": int, **{c: bool for c in EPISODE_COLUMNS[3:7]}})


def rate_table(trials: pd.DataFrame) -> pd.DataFrame:
    """Four-leg rate and its 95 % Wilson interval per (policy, seed, level) of a per-episode table
    (:func:`noise_trials`, :func:`mismatch_trials`), in the table's order: :data:`NOISE_COLUMNS` or
    :data:`MISMATCH_COLUMNS`."""
    levels = NOISE_LEVEL_COLUMNS if "noise_level" in trials.columns else MISMATCH_LEVEL_COLUMNS
    keys = ["policy", "seed"] + levels
    rows = []
    for key, grp in trials.groupby(keys, sort=False, dropna=False):
        episodes = list(zip(grp.four_leg, grp.two_leg, grp.body_contact, grp.triggered, grp.tau_trg_s))
        rows.append(dict(zip(keys, key)) | _rates(episodes))
    return pd.DataFrame(rows, columns=keys + RATE_COLUMNS).astype({"seed": "Int64"})


def noise_trials(
    policies: Policies,
    noise_levels: Sequence[float] = DEFAULT_NOISE_LEVELS,
    n_episodes: int = 500,
    seed: int = 0,
    workers: int | None = 2,
    progress: bool = True,
    base: SensorNoise = BASE_NOISE,
) -> pd.DataFrame:
    """Every episode of :func:`noise_study`, one row per (policy, seed, level, approach):
    :data:`NOISE_TRIAL_COLUMNS`."""
    flat = _check_policies(policies)
    levels = _check_levels("noise_levels", noise_levels, nonnegative=True)
    n_episodes = check_count("n_episodes", n_episodes)
    plan = episode_plan(n_episodes, seed)
    specs = {}
    for name, s, pol in flat:
        for i, x in enumerate(levels):
            std = tuple(float(v) for v in x * base.array)
            specs[(name, s, i)] = (pol, {"domain_randomization": False, "obs_noise_std": std}, {})
    res = _run(specs, plan, _workers(workers), progress, "noise study")
    flown = []
    for (name, s, i), episodes in res.items():
        x = levels[i]
        level = {
            "noise_level": x,
            "tau_std_s": x * base.tau_std_s,
            "theta_x_std_per_s": x * base.theta_x_std_per_s,
            "d_ceil_std_m": x * base.d_ceil_std_m,
        }
        flown.append((name, s, level, episodes))
    return _trial_table(plan, flown, NOISE_TRIAL_COLUMNS)


def noise_study(policies: Policies, *args: Any, **kwargs: Any) -> pd.DataFrame:
    """Four-leg landing rate vs observation noise, one row per (policy, seed, level).

    Level ``x`` adds Gaussian noise of ``x * base`` std to (tau, theta_x, D_ceil) independently
    at every decision; nominal robot. Arguments as :func:`noise_trials`. Columns: :data:`NOISE_COLUMNS`.
    """
    return rate_table(noise_trials(policies, *args, **kwargs))


def mismatch_trials(
    policies: Policies,
    mass_offsets_g: Sequence[float] = DEFAULT_MASS_OFFSETS_G,
    iyy_offsets: Sequence[float] = DEFAULT_IYY_OFFSETS,
    n_episodes: int = 500,
    seed: int = 0,
    workers: int | None = 2,
    progress: bool = True,
) -> pd.DataFrame:
    """Every episode of :func:`mismatch_study`, one row per (policy, seed, level, approach):
    :data:`MISMATCH_TRIAL_COLUMNS` (the two zero offsets, the same robot, are flown once and listed
    under both)."""
    flat = _check_policies(policies)
    masses = _check_levels("mass_offsets_g", mass_offsets_g, nonnegative=False)
    iyys = _check_levels("iyy_offsets", iyy_offsets, nonnegative=False)
    n_episodes = check_count("n_episodes", n_episodes)
    for dm in masses:
        if NOMINAL_MASS_KG + dm * 1e-3 <= 0.5 * NOMINAL_MASS_KG:
            raise ValueError(f"mass offset {dm:g} g leaves less than half the robot's {NOMINAL_MASS_KG * 1e3:g} g")
    for di in iyys:
        if NOMINAL_IYY + di * 1e-6 <= 0.5 * NOMINAL_IYY:
            raise ValueError(f"Iyy offset {di:g}e-6 leaves less than half the nominal {NOMINAL_IYY:g} kg m^2")
    plan = episode_plan(n_episodes, seed)
    levels = [("mass", dm, NOMINAL_MASS_KG + dm * 1e-3, NOMINAL_IYY) for dm in masses] + [
        ("iyy", di, NOMINAL_MASS_KG, NOMINAL_IYY + di * 1e-6) for di in iyys
    ]
    specs = {}
    for name, s, pol in flat:
        for _, _, mass, iyy in levels:
            # Both zero offsets are the same robot: fly it once (the dict key dedups it).
            specs[(name, s, round(mass, 12), round(iyy, 15))] = (
                pol,
                {"domain_randomization": False},
                {"total_mass_kg": mass, "total_iyy": iyy},
            )
    res = _run(specs, plan, _workers(workers), progress, "mismatch study")
    flown = []
    for name, s, _ in flat:
        for param, off, mass, iyy in levels:
            level = {
                "parameter": param,
                "offset": off,
                "offset_unit": "g" if param == "mass" else "1e-6 kg m^2",
                "offset_std": off * 1e-3 / MASS_STD_KG if param == "mass" else off * 1e-6 / IYY_STD,
                "total_mass_kg": mass,
                "total_iyy": iyy,
            }
            flown.append((name, s, level, res[(name, s, round(mass, 12), round(iyy, 15))]))
    return _trial_table(plan, flown, MISMATCH_TRIAL_COLUMNS)


def mismatch_study(policies: Policies, *args: Any, **kwargs: Any) -> pd.DataFrame:
    """Four-leg landing rate vs mass and Iyy mismatch, one row per (policy, seed, parameter, offset).

    ``mass_offsets_g`` are added to the nominal 38.1 g (Iyy nominal), ``iyy_offsets`` (in units of
    1e-6 kg m^2) to the nominal 30.46e-6 kg m^2 (mass nominal). ``offset_std`` states each offset
    in training-randomization std (0.5 g, 1.5e-6 kg m^2). Clean observations. Arguments as
    :func:`mismatch_trials`. Columns: :data:`MISMATCH_COLUMNS`.
    """
    return rate_table(mismatch_trials(policies, *args, **kwargs))


# ------------------------------------------------------------------------------ the answer
DR_NAME = "with DR"
NO_DR_NAME = "without DR"
# The study table's level of each row, and whether it is perturbed (pooled in the answer).
LEVEL_KEYS = {"noise": ["noise_level"], "mismatch": ["parameter", "offset"]}
EFFECT_COLUMNS = [
    "study",
    "parameter",  # noise | mass | iyy | pooled
    "offset",  # noise level (x base std), or offset (g, 1e-6 kg m^2); NaN for the pooled row
    "perturbed",
    "effect",  # DR minus no-DR four-leg rate, seed-averaged
    "ci_low",
    "ci_high",
    "verdict",
    "dr_rate",
    "no_dr_rate",
    "dr_seed_min",  # the DR arm's seeds' own rates: lowest and highest
    "dr_seed_max",
    "no_dr_seed_min",
    "no_dr_seed_max",
    "n_seeds_dr",
    "n_seeds_no_dr",
    "n_approaches",
    "n_resamples",
]
#: The numbers of an effects row (what the README's summary keeps of each pooled row).
EFFECT_NUMBERS = [c for c in EFFECT_COLUMNS if c not in ("study", "parameter", "offset", "perturbed", "verdict")]


def dr_verdict(effect: float, low: float, high: float) -> str:
    """The effect in words: a direction only where the interval excludes 0 (docs/reference.md §7.1)."""
    if math.isnan(effect):
        return "not measured (no perturbed level)"
    if low > 0:
        return "DR better"
    if high < 0:
        return "DR worse"
    return "no difference resolved"


def _outcome_arrays(
    trials: pd.DataFrame, study: str, arms: tuple[str, str]
) -> tuple[list[tuple], dict[str, np.ndarray], int]:
    """The levels (in the table's order), each arm's ``(seeds, levels, approaches)`` four-leg
    outcomes and the number of approaches, after checking that the design is complete."""
    if study not in LEVEL_KEYS:
        raise ValueError(f"study must be one of {sorted(LEVEL_KEYS)}, got {study!r}")
    keys = LEVEL_KEYS[study]
    need = ["policy", "seed", "approach", "v_mps", "phi_deg", "four_leg", *keys]
    missing = [c for c in need if c not in trials.columns]
    if missing:
        raise ValueError(f"the {study} trial table lacks column(s) {missing}")
    conditions = trials.groupby("approach")[["v_mps", "phi_deg"]].nunique()
    if (conditions > 1).any(axis=None):
        bad = conditions.index[(conditions > 1).any(axis=1)].tolist()
        raise ValueError(f"approach(es) {bad[:5]} were flown at different (V, phi): not the same approaches")
    levels = list(dict.fromkeys(trials[keys].itertuples(index=False, name=None)))
    approaches = np.sort(trials["approach"].unique())
    out = {}
    for arm in arms:
        sub = trials[trials["policy"] == arm]
        if sub.empty:
            raise ValueError(
                f"the {arm!r} arm has no seeds in the {study} table (policies: {sorted(set(trials.policy))})"
            )
        if sub["seed"].isna().any():
            raise ValueError(f"the {arm!r} arm has a policy without a training seed (give {{seed: policy}})")
        cube = sub.pivot_table(index=["seed", *keys], columns="approach", values="four_leg", aggfunc="count")
        full = pd.MultiIndex.from_tuples([(s, *lv) for s in sorted(sub.seed.unique()) for lv in levels])
        cube = cube.reindex(index=full, columns=approaches)
        if cube.isna().any(axis=None) or (cube != 1).any(axis=None):
            raise ValueError(
                f"the {arm!r} arm did not fly every approach once at every level for every seed: the arms "
                "must fly the same approaches (mismatched approaches)"
            )
        flown = sub.pivot_table(index=["seed", *keys], columns="approach", values="four_leg", aggfunc="first")
        flown = flown.reindex(index=full, columns=approaches).to_numpy(dtype=float)
        out[arm] = flown.reshape(sub.seed.nunique(), len(levels), len(approaches))
    return levels, out, len(approaches)


def dr_effects(
    trials: pd.DataFrame,
    study: str,
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
    arms: tuple[str, str] = (DR_NAME, NO_DR_NAME),
) -> pd.DataFrame:
    """DR-minus-no-DR four-leg rate per level of a per-episode table (:func:`noise_trials` or
    :func:`mismatch_trials`, every policy given as ``{seed: policy}``) and pooled over its
    perturbed levels (noise level > 0, offset != 0), with the 95 % :func:`cluster_bootstrap`
    interval, the :func:`dr_verdict` and each arm's range over its seeds. Columns:
    :data:`EFFECT_COLUMNS`, the pooled row last.
    """
    levels, cube, n_app = _outcome_arrays(trials, study, arms)
    perturbed = np.array([lv[0] > 0 if study == "noise" else lv[1] != 0 for lv in levels], dtype=bool)
    effect, low, high = cluster_bootstrap(cube[arms[0]], cube[arms[1]], perturbed, n_resamples, seed)
    # Each seed's rate per level, and pooled over the perturbed levels (the bootstrap's statistic).
    seed_rates = {
        arm: np.concatenate([a.mean(axis=2), a[:, perturbed].mean(axis=(1, 2))[:, None]], axis=1)
        if perturbed.any()
        else np.concatenate([a.mean(axis=2), np.full((a.shape[0], 1), np.nan)], axis=1)
        for arm, a in cube.items()
    }
    rows = []
    labels = [("noise", lv[0]) if study == "noise" else (lv[0], lv[1]) for lv in levels] + [("pooled", math.nan)]
    for i, (param, off) in enumerate(labels):
        dr_seeds, no_seeds = seed_rates[arms[0]][:, i], seed_rates[arms[1]][:, i]
        rows.append(
            {
                "study": study,
                "parameter": param,
                "offset": float(off),
                "perturbed": bool(perturbed[i]) if i < len(levels) else True,
                "effect": effect[i],
                "ci_low": low[i],
                "ci_high": high[i],
                "verdict": dr_verdict(effect[i], low[i], high[i]),
                "dr_rate": float(dr_seeds.mean()),
                "no_dr_rate": float(no_seeds.mean()),
                "dr_seed_min": float(dr_seeds.min()),
                "dr_seed_max": float(dr_seeds.max()),
                "no_dr_seed_min": float(no_seeds.min()),
                "no_dr_seed_max": float(no_seeds.max()),
                "n_seeds_dr": len(dr_seeds),
                "n_seeds_no_dr": len(no_seeds),
                "n_approaches": n_app,
                "n_resamples": int(n_resamples),
            }
        )
    return pd.DataFrame(rows, columns=EFFECT_COLUMNS)


def worst_levels(mismatch: pd.DataFrame) -> list[dict[str, Any]]:
    """Each policy's lowest four-leg rate (its seeds' mean) in a :func:`mismatch_study` table and
    where it occurs (``policy``, ``four_leg_rate``, ``parameter``, ``offset_std``). Ties go to the
    first such level of the table."""
    mean = mismatch.groupby(["policy", "parameter", "offset_std"], sort=False)["four_leg_rate"].mean().reset_index()
    worst = mean.loc[mean.groupby("policy", sort=False)["four_leg_rate"].idxmin()]
    return worst[["policy", "four_leg_rate", "parameter", "offset_std"]].to_dict("records")


def effect_values(row: Mapping[str, Any]) -> dict[str, Any]:
    """One pooled row of :func:`dr_effects` (or its numbers, :data:`EFFECT_NUMBERS`, with ``verdict``)
    with what its sentence adds: ``spread``, the widest range of one arm's seed rates (the scale of the
    seed-to-seed spread), whether it is ``spread_larger`` than the effect, and ``one_seed`` (an arm
    with a single seed: the interval holds no seed-to-seed spread)."""
    out = dict(row)
    spread = max(row["dr_seed_max"] - row["dr_seed_min"], row["no_dr_seed_max"] - row["no_dr_seed_min"])
    out.update(
        measured=not math.isnan(row["effect"]),
        spread=spread,
        spread_larger=bool(spread > abs(row["effect"])),
        one_seed=min(row["n_seeds_dr"], row["n_seeds_no_dr"]) < 2,
    )
    return out


def dr_values(effects: pd.DataFrame, mismatch: pd.DataFrame | None = None) -> dict[str, Any]:
    """What the ``robustness`` sentence says, from a :func:`dr_effects` table (both studies; their
    pooled rows, :func:`effect_values`) and, for the worst levels, a :func:`mismatch_study` table."""
    pooled = effects[effects["parameter"] == "pooled"].set_index("study")
    missing = sorted({"noise", "mismatch"} - set(pooled.index))
    if missing:
        raise ValueError(f"the effects table has no pooled row for {missing}")
    return {
        "noise": effect_values(pooled.loc["noise"].to_dict()),
        "mismatch": effect_values(pooled.loc["mismatch"].to_dict()),
        "worst": worst_levels(mismatch) if mismatch is not None else [],
    }
