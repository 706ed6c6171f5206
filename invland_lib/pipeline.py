"""`make reproduce`: train, evaluate, run every notebook, render the reports.

Steps, each skipped when its inputs did not change:

1. train every seed of the profile's training config (in parallel, one process per core;
   finished runs are skipped, interrupted ones resume from their checkpoint);
2. baselines: mean reward of the scripted and random policies on the training distribution;
3. the measured values the claims table needs (data/measured_<profile>.json);
4. the notebooks, executed with papermill into reports/ and rendered to HTML with nbconvert;
5. reports/index.html with links, figures and the claims table.

The library's notebooks live in ``notebooks/`` of the repository; this module only runs them, it
does not know what they plot.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .provenance import provenance, read_parquet_provenance, sha256_file, write_json_atomic
from .training import episodes_to_reach, load_config, read_log, train

REPO = Path(__file__).resolve().parent.parent
PIPELINE_CONFIG = Path(__file__).resolve().parent / "configs" / "pipeline" / "profiles.yaml"

NOTEBOOKS = [
    ("01_reward_convergence", "Reward convergence (Fig. 3)"),
    ("03_landing_rates", "Landing-rate map (Fig. 4a)"),
    ("04_experiment_comparison", "Comparison with experiments (Fig. 4b)"),
    ("06_policy_region", "Policy region in observation space (Fig. 6)"),
    ("07_summary", "The paper's claims beside this run"),
]


def load_profile(name: str) -> dict[str, Any]:
    profiles = yaml.safe_load(PIPELINE_CONFIG.read_text())
    if name not in profiles:
        raise ValueError(f"unknown profile {name!r}; choose one of {sorted(profiles)}")
    return profiles[name]


def _train_one(args: tuple) -> str:
    config_name, seed, out_dir, position = args
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    cfg = load_config(config_name)
    return str(train(cfg, seed, out_dir, progress=True, position=position))


def train_seeds(config_name: str, runs_dir: Path, workers: int) -> list[Path]:
    cfg = load_config(config_name)
    jobs = [(config_name, s, str(runs_dir / f"seed_{s}"), i) for i, s in enumerate(cfg.seeds)]
    if workers <= 1 or len(jobs) == 1:
        return [Path(_train_one(j)) for j in jobs]
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
        return [Path(p) for p in pool.map(_train_one, jobs)]


def baseline_rewards(episodes: int, seed: int = 0) -> dict[str, float]:
    """Mean reward of the scripted and random baselines on the training distribution."""
    from .env import InvertedLandingEnv
    from .evaluation import run_episode
    from .policies import RandomPolicy, ScriptedPolicy

    env = InvertedLandingEnv()
    out = {}
    for policy in (ScriptedPolicy(), RandomPolicy()):
        rewards = [run_episode(env, policy, seed=seed * 100_000 + k)[0]["reward"] for k in range(episodes)]
        out[f"{policy.name} baseline"] = float(np.mean(rewards))
    return out


def training_measurements(run_dirs: list[Path]) -> dict[str, Any]:
    """Convergence and learned actions from the training logs (what the claims need)."""
    per_seed = []
    for run in run_dirs:
        log = read_log(run)
        r = log["reward"].to_numpy()
        last = log.tail(500)
        trig = last[last["triggered"]]
        per_seed.append({
            "seed": int(log["seed"].iloc[0]), "episodes": int(len(log)),
            "reward_at_3000": float(r[2500:3000].mean()) if len(r) >= 3000 else None,
            "reward_at_1500": float(r[1000:1500].mean()) if len(r) >= 1500 else None,
            "final_reward": float(r[-500:].mean()),
            "episodes_to_0p8": episodes_to_reach(r, 0.8, 500),
            "tau_trg_mean": float(trig["tau_trg_s"].mean()) if len(trig) else None,
            "my_mean": float(trig["my_nmm"].mean()) if len(trig) else None,
            "four_leg_rate_last500": float(last["four_leg"].mean()),
            "wall_s": float(log["wall_s"].iloc[-1]), "total_steps": int(log["total_steps"].iloc[-1]),
        })

    def mean_of(key):
        vals = [s[key] for s in per_seed if s[key] is not None]
        return float(np.mean(vals)) if vals else None

    return {"per_seed": per_seed, "reward_at_3000": mean_of("reward_at_3000"),
            "reward_at_1500": mean_of("reward_at_1500"), "final_reward": mean_of("final_reward"),
            "final_rewards": [s["final_reward"] for s in per_seed],
            "episodes_to_0p8": [s["episodes_to_0p8"] for s in per_seed],
            "tau_trg_mean": mean_of("tau_trg_mean"), "my_mean": mean_of("my_mean"),
            "tau_trg_per_seed": [s["tau_trg_mean"] for s in per_seed],
            "my_per_seed": [s["my_mean"] for s in per_seed]}


def best_policy(run_dirs: list[Path]) -> Path:
    """The seed with the highest final mean reward (the paper deployed one policy)."""
    scores = [(read_log(r)["reward"].tail(500).mean(), r) for r in run_dirs]
    return max(scores, key=lambda s: s[0])[1] / "policy.zip"


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def run_notebook(name: str, params: dict[str, Any], reports_dir: Path, inputs: list[Path]) -> Path:
    """Execute notebooks/<name>.ipynb into reports/ and render HTML; skip if nothing changed."""
    import papermill as pm

    src = REPO / "notebooks" / f"{name}.ipynb"
    out_nb = reports_dir / f"{name}.ipynb"
    html = reports_dir / f"{name}.html"
    stamp = reports_dir / f".{name}.inputs.json"
    key = _digest({"notebook": sha256_file(src), "params": params,
                   "inputs": {str(p): sha256_file(p) for p in inputs if Path(p).is_file()}})
    if html.exists() and stamp.exists() and json.loads(stamp.read_text()).get("key") == key:
        print(f"  {name}: inputs unchanged, kept {html.relative_to(REPO) if html.is_relative_to(REPO) else html}")
        return html
    t0 = time.perf_counter()
    pm.execute_notebook(str(src), str(out_nb), parameters=params, cwd=str(REPO), progress_bar=False,
                        kernel_name="python3", language="python")
    subprocess.run([sys.executable, "-m", "nbconvert", "--to", "html", "--log-level", "WARN", str(out_nb),
                    "--output", html.name, "--output-dir", str(reports_dir)], check=True)
    write_json_atomic(stamp, {"key": key, "params": params})
    print(f"  {name}: {time.perf_counter() - t0:.1f} s")
    return html


def reproduce(profile: str = "quick", workers: int | None = None, root: Path | None = None) -> Path:
    """Run the whole pipeline for ``profile``; returns reports/index.html."""
    root = Path(root or REPO)
    prof = load_profile(profile)
    workers = workers or os.cpu_count() or 1
    data, figures, reports = root / "data", root / "figures", root / "reports"
    for d in (data, figures, reports):
        d.mkdir(parents=True, exist_ok=True)
    runs_dir = data / "runs" / profile
    timings: dict[str, float] = {}
    t_all = time.perf_counter()

    print(f"[1/5] training ({prof['train_config']} config) into {runs_dir}")
    t0 = time.perf_counter()
    run_dirs = [p.parent for p in train_seeds(prof["train_config"], runs_dir, workers)]
    timings["train_s"] = time.perf_counter() - t0

    print("[2/5] baselines")
    t0 = time.perf_counter()
    baselines_path = data / f"baselines_{profile}.json"
    n_base = int(prof["baseline_episodes"])
    if not baselines_path.exists() or json.loads(baselines_path.read_text()).get("episodes") != n_base:
        write_json_atomic(baselines_path, {"episodes": n_base, **baseline_rewards(n_base)})
    baselines = {k: v for k, v in json.loads(baselines_path.read_text()).items() if k != "episodes"}
    write_json_atomic(data / f"baselines_rewards_{profile}.json", baselines)
    timings["baselines_s"] = time.perf_counter() - t0

    print("[3/5] measurements from the training logs")
    measured = training_measurements(run_dirs)
    policy = best_policy(run_dirs)
    measured["policy"] = str(policy)

    print("[4/5] notebooks")
    sweep = prof["sweep"]
    common = {"profile": profile, "data_dir": str(data), "figures_dir": str(figures)}
    logs = [r / "episodes.parquet" for r in run_dirs]
    t0 = time.perf_counter()
    run_notebook("01_reward_convergence", {**common, "runs_dir": str(runs_dir),
                                           "baselines_json": str(data / f"baselines_rewards_{profile}.json")},
                 reports, logs + [data / f"baselines_rewards_{profile}.json"])
    t_sweep = time.perf_counter()
    run_notebook("03_landing_rates", {**common, "policy": str(policy), "n_v": sweep["n_v"], "n_phi": sweep["n_phi"],
                                      "trials": sweep["trials"], "seed": sweep["seed"], "workers": workers},
                 reports, [policy])
    timings["landing_rates_notebook_s"] = time.perf_counter() - t_sweep
    rates_path = data / f"landing_rates_{profile}.parquet"
    run_notebook("04_experiment_comparison", {"profile": profile, "figures_dir": str(figures),
                                              "rates_path": str(rates_path), "trials_csv": ""},
                 reports, [rates_path])
    run_notebook("06_policy_region", {**common, "policy": str(policy)}, reports, [policy])

    from .evaluation import summarize_rates
    import pandas as pd

    rates = pd.read_parquet(rates_path)
    summary = summarize_rates(rates)
    measured.update(rate_mean=summary["mean_four_leg_rate"], rate_median=summary["median_four_leg_rate"],
                    slow_steep_mean=summary["slow_steep_mean"], fast_mean=summary["fast_mean"],
                    weakest_phi=summary["weakest_phi_deg"], two_leg_rate_mean=summary["mean_two_leg_rate"])
    trials = pd.read_parquet(data / f"landing_trials_{profile}.parquet")
    failures = trials[~trials["four_leg"]]
    measured["two_leg_share_of_failures"] = float(failures["two_leg"].mean()) if len(failures) else None
    measured["baselines"] = baselines
    measured_path = data / f"measured_{profile}.json"
    write_json_atomic(measured_path, measured)
    run_notebook("07_summary", {**common, "reports_dir": str(reports), "measured_json": str(measured_path)},
                 reports, [measured_path])
    timings["notebooks_s"] = time.perf_counter() - t0

    print("[5/5] reports/index.html")
    from .reports import claims, write_index

    claims_df = claims(measured)
    timings["total_s"] = time.perf_counter() - t_all
    prov = provenance(load_config(prof["train_config"]).to_dict(), load_config(prof["train_config"]).seeds,
                      profile=profile, pipeline=prof, timings=timings)
    figs = sorted(figures.glob(f"*_{profile}.png"))
    index = write_index(reports, [(title, f"{name}.html", "") for name, title in NOTEBOOKS], claims_df, prov, figs)
    write_json_atomic(data / f"reproduce_timings_{profile}.json", timings)
    print(f"done in {timings['total_s']:.0f} s: {index}")
    return index
