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
``workers``.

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

from invland_lib.analysis.evaluation import run_episode
from invland_lib.analysis.parallel import check_workers, parallel_map
from invland_lib.envs.landing_env import PHI_RANGE_DEG, V_RANGE_MPS, InvertedLandingEnv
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
WILSON_Z = 1.959963984540054  # two-sided 95%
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
NOISE_COLUMNS = ["policy", "noise_level", "tau_std_s", "theta_x_std_per_s", "d_ceil_std_m"] + RATE_COLUMNS
MISMATCH_COLUMNS = [
    "policy",
    "parameter",
    "offset",
    "offset_unit",
    "offset_std",
    "total_mass_kg",
    "total_iyy",
] + RATE_COLUMNS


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


def _check_policies(policies: Mapping[str, Policy]) -> None:
    if not isinstance(policies, Mapping) or not policies:
        raise ValueError("policies must be a non-empty dict {name: policy}")
    for name, pol in policies.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"policy names must be non-empty strings, got {name!r}")
        if not callable(getattr(pol, "act", None)):
            raise ValueError(f"policy {name!r} has no act(obs, rng) method")


def _check_count(name: str, value: Any, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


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


def noise_study(
    policies: Mapping[str, Policy],
    noise_levels: Sequence[float] = DEFAULT_NOISE_LEVELS,
    n_episodes: int = 500,
    seed: int = 0,
    workers: int | None = 2,
    progress: bool = True,
    base: SensorNoise = BASE_NOISE,
) -> pd.DataFrame:
    """Four-leg landing rate vs observation noise, one row per (policy, level).

    Level ``x`` adds Gaussian noise of ``x * base`` std to (tau, theta_x, D_ceil) independently
    at every decision; nominal robot. Columns: :data:`NOISE_COLUMNS`.
    """
    _check_policies(policies)
    levels = _check_levels("noise_levels", noise_levels, nonnegative=True)
    n_episodes = _check_count("n_episodes", n_episodes)
    plan = episode_plan(n_episodes, seed)
    specs = {}
    for name, pol in policies.items():
        for i, x in enumerate(levels):
            std = tuple(float(s) for s in x * base.array)
            specs[(name, i)] = (pol, {"domain_randomization": False, "obs_noise_std": std}, {})
    res = _run(specs, plan, _workers(workers), progress, "noise study")
    rows = []
    for (name, i), episodes in res.items():
        x = levels[i]
        rows.append(
            {
                "policy": name,
                "noise_level": x,
                "tau_std_s": x * base.tau_std_s,
                "theta_x_std_per_s": x * base.theta_x_std_per_s,
                "d_ceil_std_m": x * base.d_ceil_std_m,
                **_rates(episodes),
            }
        )
    return pd.DataFrame(rows, columns=NOISE_COLUMNS)


def mismatch_study(
    policies: Mapping[str, Policy],
    mass_offsets_g: Sequence[float] = DEFAULT_MASS_OFFSETS_G,
    iyy_offsets: Sequence[float] = DEFAULT_IYY_OFFSETS,
    n_episodes: int = 500,
    seed: int = 0,
    workers: int | None = 2,
    progress: bool = True,
) -> pd.DataFrame:
    """Four-leg landing rate vs mass and Iyy mismatch, one row per (policy, parameter, offset).

    ``mass_offsets_g`` are added to the nominal 38.1 g (Iyy nominal), ``iyy_offsets`` (in units of
    1e-6 kg m^2) to the nominal 30.46e-6 kg m^2 (mass nominal). ``offset_std`` states each offset
    in training-randomization std (0.5 g, 1.5e-6 kg m^2). Clean observations. Columns:
    :data:`MISMATCH_COLUMNS`.
    """
    _check_policies(policies)
    masses = _check_levels("mass_offsets_g", mass_offsets_g, nonnegative=False)
    iyys = _check_levels("iyy_offsets", iyy_offsets, nonnegative=False)
    n_episodes = _check_count("n_episodes", n_episodes)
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
    for name, pol in policies.items():
        for _, _, mass, iyy in levels:
            # Both zero offsets are the same robot: fly it once (the dict key dedups it).
            specs[(name, round(mass, 12), round(iyy, 15))] = (
                pol,
                {"domain_randomization": False},
                {"total_mass_kg": mass, "total_iyy": iyy},
            )
    res = _run(specs, plan, _workers(workers), progress, "mismatch study")
    rows = []
    for name in policies:
        for param, off, mass, iyy in levels:
            episodes = res[(name, round(mass, 12), round(iyy, 15))]
            std = off * 1e-3 / MASS_STD_KG if param == "mass" else off * 1e-6 / IYY_STD
            rows.append(
                {
                    "policy": name,
                    "parameter": param,
                    "offset": off,
                    "offset_unit": "g" if param == "mass" else "1e-6 kg m^2",
                    "offset_std": std,
                    "total_mass_kg": mass,
                    "total_iyy": iyy,
                    **_rates(episodes),
                }
            )
    return pd.DataFrame(rows, columns=MISMATCH_COLUMNS)


# ------------------------------------------------------------------------------ the answer
DR_NAME = "with DR"
NO_DR_NAME = "without DR"


def pooled_difference(
    table: pd.DataFrame, perturbed: Sequence[bool] | pd.Series, policy: str = DR_NAME, reference: str = NO_DR_NAME
) -> tuple[float, float]:
    """(pooled four-leg rate of ``policy`` - that of ``reference``, conservative 95% half-width).

    Pooled over the rows of ``table`` (a :func:`noise_study` or :func:`mismatch_study` table) where
    ``perturbed`` is true: rate = sum of ``four_leg`` / sum of ``n`` per policy. The half-width
    bounds each arm's binomial variance p (1 - p) by its maximum 1/4, so it holds for any rates:
    ``z * sqrt(1 / (4 n_policy) + 1 / (4 n_reference))``. Both NaN when either policy has no
    perturbed row.
    """
    mask = np.asarray(perturbed, dtype=bool)
    if mask.shape != (len(table),):
        raise ValueError(f"perturbed must hold one flag per row of the table ({len(table)}), got shape {mask.shape}")
    rates, counts = {}, {}
    for name in (policy, reference):
        if name not in set(table["policy"]):
            raise ValueError(f"policy {name!r} is not in the table (policies: {sorted(set(table['policy']))})")
        sel = table[mask & (table["policy"] == name).to_numpy()]
        counts[name] = int(sel["n"].sum())
        rates[name] = float(sel["four_leg"].sum() / counts[name]) if counts[name] else math.nan
    if not (counts[policy] and counts[reference]):
        return math.nan, math.nan
    half = WILSON_Z * math.sqrt(0.25 / counts[policy] + 0.25 / counts[reference])
    return rates[policy] - rates[reference], half


def dr_verdict(difference: float, half_width: float) -> str:
    """The difference in words: "no different" when ``|difference| <= half_width``."""
    if math.isnan(difference):
        return "not measured (no perturbed level)"
    if abs(difference) <= half_width:
        return f"no different ({difference:+.3f}, within +-{half_width:.3f})"
    return f"{'higher' if difference > 0 else 'lower'} by {abs(difference):.3f} (+-{half_width:.3f})"


def worst_levels(mismatch: pd.DataFrame) -> str:
    """Each policy's lowest four-leg rate in a :func:`mismatch_study` table and where it occurs.

    Ties go to the first such row of the table.
    """
    worst = mismatch.loc[mismatch.groupby("policy", sort=False)["four_leg_rate"].idxmin()]
    return "; ".join(
        f"{r.policy} {r.four_leg_rate:.2f} at {r.parameter} {r.offset_std:+g} std" for r in worst.itertuples()
    )


def dr_answer(noise: pd.DataFrame, mismatch: pd.DataFrame) -> str:
    """The robustness study's answer in one sentence (Markdown), from its two tables.

    With vs without domain randomization, pooled over the perturbed levels (mass or Iyy offset
    not 0; noise level above 0), judged by :func:`dr_verdict` on :func:`pooled_difference`.
    """
    n = sorted(set(noise["n"]) | set(mismatch["n"]))
    mis = dr_verdict(*pooled_difference(mismatch, mismatch["offset"] != 0))
    noi = dr_verdict(*pooled_difference(noise, noise["noise_level"] > 0))
    return (
        f"**As measured:** with domain randomization the four-leg rate is {mis} under mass/inertia mismatch and "
        f"{noi} under sensor noise than without it (pooled over the perturbed levels, "
        f"{'/'.join(str(int(k)) for k in n)} approaches each; worst level: {worst_levels(mismatch)})."
    )
