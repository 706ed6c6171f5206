"""Evaluate policies: single episodes, trajectories through observation space, landing-rate sweeps.

A sweep flies ``trials`` approaches at every (V, phi) of a grid (the paper's Fig. 4a grid is
V = 1.5..3.5 m/s in 21 values x phi = 30..90 deg in 17 values, 30 trials per cell), with domain
randomization on by default, and returns one row per trial. Trial seeds depend only on the
sweep seed, the cell and the trial number, so results do not depend on the number of workers.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.facts import REGIONS
from invland_lib.learn.policies import Policy

PAPER_V_GRID = np.round(np.linspace(1.5, 3.5, 21), 3)
PAPER_PHI_GRID = np.round(np.linspace(30.0, 90.0, 17), 3)

TRIAL_COLUMNS = [
    "v_mps",
    "phi_deg",
    "trial",
    "seed",
    "triggered",
    "pads_attached",
    "body_contact",
    "four_leg",
    "two_leg",
    "reward",
    "tau_trg_s",
    "theta_x_trg_per_s",
    "d_ceil_trg_m",
    "my_nmm",
    "pitch_impact_deg",
    "total_mass_kg",
    "total_iyy",
    "end_reason",
]


def run_episode(
    env: InvertedLandingEnv,
    policy: Policy,
    condition: tuple[float, float] | None = None,
    seed: int | None = None,
    record: bool = False,
    options: dict[str, Any] | None = None,
) -> tuple[dict[str, Any], pd.DataFrame | None]:
    """Fly one episode; returns the final ``info`` and, if ``record``, the per-step trajectory.

    ``options`` go to ``env.reset`` (e.g. ``total_mass_kg``); ``condition`` is added to them.
    """
    options = dict(options or {})
    if condition is not None:
        options["condition"] = condition
    obs, _ = env.reset(seed=seed, options=options or None)
    rng = np.random.default_rng(None if seed is None else seed + 7_919)
    rows = []
    while True:
        action = policy.act(obs, rng)
        if record:
            rows.append(
                {
                    "t_s": env.sim.time_s,
                    "tau_s": float(obs[0]),
                    "theta_x_per_s": float(obs[1]),
                    "d_ceil_m": float(obs[2]),
                    "a_trg": float(action[0]),
                    "a_my": float(action[1]),
                }
            )
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    traj = None
    if record:
        traj = pd.DataFrame(rows)
        traj["triggered_here"] = False
        if info.get("triggered"):
            traj.loc[traj.index[-1], "triggered_here"] = True
    return info, traj


def trial_seed(base_seed: int, cell: int, trial: int, stream: int = 0) -> int:
    """Seed of one trial: a function of the base seed, the cell index and the trial number only,
    so a subset of cells, or any number of workers, reproduces the same trials. ``stream`` keeps
    independent studies (the hardware twin uses 17) from sharing trial seeds."""
    return (int(base_seed) * 1_000_003 + cell * 1_009 + trial + stream) % (2**31 - 1)


def _run_cells(args: tuple) -> list[dict[str, Any]]:
    policy, cells, trials, base_seed, env_kwargs = args
    env = InvertedLandingEnv(**env_kwargs)
    out = []
    for cell, v, phi in cells:
        for trial in range(trials):
            seed = trial_seed(base_seed, cell, trial)
            info, _ = run_episode(env, policy, (float(v), float(phi)), seed=seed)
            row = {k: info.get(k, math.nan) for k in TRIAL_COLUMNS}
            row.update(v_mps=float(v), phi_deg=float(phi), trial=trial, seed=seed)
            out.append(row)
    return out


def _check_grid(name: str, values: Iterable[float], low: float, high: float) -> np.ndarray:
    arr = np.asarray(list(values), dtype=float)
    if arr.size == 0:
        raise ValueError(f"{name} is empty")
    if not np.all(np.isfinite(arr)) or arr.min() <= low or arr.max() > high:
        raise ValueError(f"{name} must hold finite values in ({low}, {high}], got {arr.tolist()}")
    return arr


def sweep(
    policy: Policy,
    v_values: Iterable[float] = PAPER_V_GRID,
    phi_values: Iterable[float] = PAPER_PHI_GRID,
    trials: int = 30,
    seed: int = 0,
    workers: int | None = None,
    domain_randomization: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Landing trials over a (V, phi) grid, in parallel; one row per trial."""
    if not isinstance(trials, (int, np.integer)) or isinstance(trials, bool) or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    v_arr = _check_grid("v_values", v_values, 0.0, 10.0)
    phi_arr = _check_grid("phi_values", phi_values, 0.0, 90.0)
    env_kwargs = dict(env_kwargs or {})
    env_kwargs.setdefault("domain_randomization", domain_randomization)
    cells = [(i * len(phi_arr) + j, v, phi) for i, v in enumerate(v_arr) for j, phi in enumerate(phi_arr)]
    workers = max(1, min(workers or os.cpu_count() or 1, len(cells)))
    # Small chunks keep both cores busy to the end and the progress bar moving.
    chunk = max(1, min(8, len(cells) // (workers * 4) or 1))
    jobs = [(policy, cells[k : k + chunk], int(trials), int(seed), env_kwargs) for k in range(0, len(cells), chunk)]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(cells) * trials, desc="sweep", unit="ep", dynamic_ncols=True, mininterval=1.0)
    rows: list[dict[str, Any]] = []
    try:
        if workers == 1:
            for job in jobs:
                rows.extend(_run_cells(job))
                if bar is not None:
                    bar.update(len(job[1]) * trials)
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for result in pool.map(_run_cells, jobs):
                    rows.extend(result)
                    if bar is not None:
                        bar.update(len(result))
    finally:
        if bar is not None:
            bar.close()
    df = pd.DataFrame(rows, columns=TRIAL_COLUMNS)
    return df.sort_values(["v_mps", "phi_deg", "trial"], kind="stable").reset_index(drop=True)


def sweep_inputs(
    policy_spec: str | os.PathLike[str],
    v_values: Iterable[float],
    phi_values: Iterable[float],
    trials: int,
    seed: int,
    domain_randomization: bool = True,
) -> dict[str, Any]:
    """What a sweep's tables depend on, as stored in their provenance ``config``: the policy
    (its file's hash), the grid, trials, seed, domain randomization, and the code digest of the
    analysis layer and below (:func:`invland_lib.provenance.code_digest`)."""
    from invland_lib.provenance import code_digest, sha256_file

    v_arr, phi_arr = np.asarray(list(v_values), float), np.asarray(list(phi_values), float)
    is_file = Path(policy_spec).is_file()
    return json.loads(
        json.dumps(
            {
                "policy_sha256": sha256_file(policy_spec) if is_file else str(policy_spec),
                "v_values": v_arr.tolist(),
                "phi_values": phi_arr.tolist(),
                "trials": trials,
                "seed": seed,
                "domain_randomization": domain_randomization,
                "code_digest": code_digest("analysis"),
            }
        )
    )


def sweep_status(
    inputs: dict[str, Any], rates_path: str | os.PathLike[str], trials_path: str | os.PathLike[str]
) -> tuple[bool, str]:
    """Whether the tables at the two paths were made from ``inputs`` (:func:`sweep_inputs`),
    and why not: ``(reusable, reason)``."""
    from invland_lib.provenance import describe_change, read_parquet_provenance

    for path in (Path(rates_path), Path(trials_path)):
        if not path.exists():
            return False, f"no {path.name}"
        stored = (read_parquet_provenance(path) or {}).get("config")
        if stored != inputs:
            if not isinstance(stored, dict):
                return False, f"{path.name} has no provenance"
            return False, describe_change(stored, inputs)
    return True, f"same policy, grid, trials, seed and code digest {inputs['code_digest']}"


def sweep_tables(
    policy_spec: str | os.PathLike[str],
    v_values: Iterable[float],
    phi_values: Iterable[float],
    trials: int,
    seed: int,
    rates_path: str | os.PathLike[str],
    trials_path: str | os.PathLike[str],
    workers: int | None = None,
    domain_randomization: bool = True,
    reuse: bool = True,
    progress: bool = False,
    **provenance_extra: Any,
) -> tuple[pd.DataFrame, pd.DataFrame, bool]:
    """Sweep ``policy_spec`` ("scripted", "random" or a policy.zip) and write both tables.

    Returns ``(trials, rates, reused)``. The inputs (:func:`sweep_inputs`: policy file hash,
    grid, trials, seed, domain randomization, code digest) are stored as each table's
    provenance config; with ``reuse``, tables made from the same inputs are read back instead
    of swept again, so a change to the simulator, environment or policy code sweeps again.
    """
    from invland_lib.learn.policies import make_policy
    from invland_lib.provenance import provenance, write_parquet_atomic

    v_arr, phi_arr = np.asarray(list(v_values), float), np.asarray(list(phi_values), float)
    inputs = sweep_inputs(policy_spec, v_arr, phi_arr, trials, seed, domain_randomization)
    rates_path, trials_path = Path(rates_path), Path(trials_path)
    if reuse and sweep_status(inputs, rates_path, trials_path)[0]:
        return pd.read_parquet(trials_path), pd.read_parquet(rates_path), True
    policy = make_policy(policy_spec)  # deterministic for a trained policy: the mean action tanh(mu)
    trial_rows = sweep(
        policy,
        v_arr,
        phi_arr,
        trials=trials,
        seed=seed,
        workers=workers,
        domain_randomization=domain_randomization,
        progress=progress,
    )
    rates = landing_rates(trial_rows)
    prov = provenance(
        inputs,
        [seed],
        kind="landing_sweep",
        policy=str(policy_spec),
        policy_describe=policy.describe(),
        workers=workers,
        **provenance_extra,
    )
    write_parquet_atomic(trial_rows, trials_path, prov)
    write_parquet_atomic(rates, rates_path, prov)
    return trial_rows, rates, False


def landing_rates(trials: pd.DataFrame) -> pd.DataFrame:
    """Per (V, phi) cell: four-leg and two-leg rates, mean trigger tau and My, trial count."""
    g = trials.groupby(["v_mps", "phi_deg"], sort=True)
    out = g.agg(
        n=("trial", "size"),
        four_leg_rate=("four_leg", "mean"),
        two_leg_rate=("two_leg", "mean"),
        body_contact_rate=("body_contact", "mean"),
        trigger_rate=("triggered", "mean"),
        mean_tau_trg_s=("tau_trg_s", "mean"),
        mean_my_nmm=("my_nmm", "mean"),
        mean_reward=("reward", "mean"),
    ).reset_index()
    return out


def summarize_rates(rates: pd.DataFrame) -> dict[str, float]:
    """Grid-wide figures in the paper's terms (docs/reference.md §8.3)."""
    r = rates["four_leg_rate"]
    slow_steep = rates[REGIONS["slow_steep"].mask(rates.v_mps, rates.phi_deg)]["four_leg_rate"]
    fast = rates[REGIONS["fast"].mask(rates.v_mps, rates.phi_deg)]["four_leg_rate"]
    by_phi = rates.groupby("phi_deg")["four_leg_rate"].mean()
    return {
        "mean_four_leg_rate": float(r.mean()),
        "median_four_leg_rate": float(r.median()),
        "slow_steep_mean": float(slow_steep.mean()) if len(slow_steep) else math.nan,
        "fast_mean": float(fast.mean()) if len(fast) else math.nan,
        "weakest_phi_deg": float(by_phi.idxmin()),
        "mean_two_leg_rate": float(rates["two_leg_rate"].mean()),
    }
