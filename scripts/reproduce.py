"""`make reproduce`: train, evaluate, run every notebook, render the reports.

This script sits outside the library on purpose: ``invland_lib`` knows nothing of notebooks; this
is the one place that knows which notebooks make the paper's figures and in what order.

Steps, each skipped when its inputs did not change:

1. train every seed of the profile's train config (and the no-domain-randomization policy
   for the robustness study) in parallel, one process per core; finished runs are skipped and
   interrupted ones resume from their checkpoint;
2. baselines: mean reward of the scripted and random policies on the training distribution;
3. the policy to evaluate: the seed with the best final training reward;
4. the notebooks, executed with papermill into reports/ and rendered to HTML with nbconvert;
5. a clip of a landing, and reports/index.html with links, figures and the claims table.

Usage: ``python scripts/reproduce.py --profile quick|paper [--workers N]``. The pipeline profiles
(``quick``, ``paper``) are defined in ``invland_lib/analysis/profiles.yaml``
(:mod:`invland_lib.analysis.profiles`); each names the train config it trains.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.analysis.parallel import parallel_map
from invland_lib.analysis.profiles import load_profile, profile_names
from invland_lib.learn.training import load_config, read_log, train
from invland_lib.provenance import provenance, sha256_file, write_json_atomic

REPO = Path(__file__).resolve().parent.parent

# (stem, title, description), in the order they run and are listed in reports/index.html.
NOTEBOOKS = [
    (
        "01_reward_convergence",
        "Reward convergence (Fig. 3)",
        "trailing-mean training reward per seed against the paper's published mean curve",
    ),
    (
        "03_landing_rates",
        "Landing-rate map (Fig. 4a)",
        "four-leg and two-leg landing rates, trigger tau and My over the (V, phi) grid",
    ),
    (
        "04_experiment_comparison",
        "Simulation vs experiment (Fig. 4b)",
        "real-flight and hardware-twin trials on the simulated four-leg map",
    ),
    (
        "06_policy_region",
        "Policy region (Fig. 6)",
        "the trigger head over (theta_x, tau) at fixed D_ceil, with three trajectories",
    ),
    (
        "08_robustness",
        "Robustness to noise and mismatch",
        "landing rate against observation noise and mass/inertia mismatch, with and without domain randomization",
    ),
    (
        "09_fidelity",
        "Fidelity ablation",
        "which difference between the paper's and the authors' simulator moves which landing-map trend, "
        "and the phi = 30 reach limit",
    ),
    ("07_summary", "Claims summary", "each published claim against what this reproduction measured"),
]


def _train_one(args: tuple) -> str:
    train_config, seed, episodes, out_dir, position = args
    cfg = load_config(train_config)
    return str(train(cfg, seed, out_dir, episodes=episodes, progress=True, position=position))


def train_all(jobs: list[tuple], workers: int) -> list[Path]:
    """Train (train config, seed, episodes, out) jobs, ``workers`` at a time; returns run dirs.

    Each run draws its own progress bar (at its own ``position``), so the pool draws none.
    """
    jobs = [(*job, i) for i, job in enumerate(jobs)]
    return [Path(p).parent for p in parallel_map(_train_one, jobs, max(1, workers))]


def baseline_rewards(episodes: int, seed: int = 0) -> dict[str, float]:
    """Mean reward of the scripted and random baselines on the training distribution."""
    from invland_lib.analysis.evaluation import run_episode
    from invland_lib.envs.landing_env import InvertedLandingEnv
    from invland_lib.learn.policies import RandomPolicy, ScriptedPolicy

    env = InvertedLandingEnv()
    out = {}
    for policy in (ScriptedPolicy(), RandomPolicy()):
        rewards = [run_episode(env, policy, seed=seed * 100_000 + k)[0]["reward"] for k in range(episodes)]
        out[f"{policy.name} baseline"] = float(np.mean(rewards))
    return out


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
    key = _digest(
        {
            "notebook": sha256_file(src),
            "params": params,
            "inputs": {str(p): sha256_file(p) for p in inputs if Path(p).is_file()},
        }
    )
    if html.exists() and stamp.exists() and json.loads(stamp.read_text()).get("key") == key:
        print(f"  {name}: inputs unchanged, kept {html.name}")
        return html
    t0 = time.perf_counter()
    pm.execute_notebook(
        str(src),
        str(out_nb),
        parameters=params,
        cwd=str(REPO),
        progress_bar=False,
        kernel_name="python3",
        language="python",
    )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "nbconvert",
            "--to",
            "html",
            "--log-level",
            "WARN",
            str(out_nb),
            "--output",
            html.name,
            "--output-dir",
            str(reports_dir),
        ],
        check=True,
    )
    write_json_atomic(stamp, {"key": key, "params": params})
    print(f"  {name}: {time.perf_counter() - t0:.1f} s")
    return html


def landing_clip(policy: Path, figures: Path) -> Path | None:
    """A slow-motion GIF of one scripted landing for the report (skipped without a GL backend)."""
    clip = figures / "landing.gif"
    if clip.exists():
        return clip
    try:
        from invland_lib.sim.render import RenderUnavailable, render_landing_clip, setup_gl

        setup_gl()
        return render_landing_clip(
            clip, v_mps=2.5, phi_deg=60.0, tau_trigger_s=0.21, my_nmm=8.0, width=320, height=240, fps=20
        )
    except (RenderUnavailable, ImportError) as err:  # rendering is optional for the figures
        print(f"  no landing clip: {err}")
        return None


def reproduce(profile: str, workers: int | None = None) -> Path:
    prof = load_profile(profile)
    workers = workers or os.cpu_count() or 1
    data, figures, reports = REPO / "data", REPO / "figures", REPO / "reports"
    for d in (data, figures, reports):
        d.mkdir(parents=True, exist_ok=True)
    runs_dir = data / "runs" / profile
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    cfg = load_config(prof["train_config"])

    print(f"[1/5] training {len(cfg.seeds)} seeds of '{cfg.name}' (+ 1 without domain randomization)")
    t0 = time.perf_counter()
    no_dr = prof["no_dr"]
    jobs = [(cfg.name, s, None, str(runs_dir / f"seed_{s}")) for s in cfg.seeds]
    jobs.append(
        (
            "no_dr",
            int(no_dr["seed"]),
            int(no_dr["episodes"]),
            str(runs_dir / "no_dr"),
        )
    )
    dirs = train_all(jobs, workers)
    run_dirs, no_dr_dir = dirs[:-1], dirs[-1]
    timings["train_s"] = time.perf_counter() - t0

    print("[2/5] baselines")
    baselines_path = data / f"baselines_{profile}.json"
    n_base = int(prof["baseline_episodes"])
    stored = json.loads(baselines_path.read_text()) if baselines_path.exists() else {}
    if stored.get("episodes") != n_base:
        stored = {"episodes": n_base, "rewards": baseline_rewards(n_base)}
        write_json_atomic(baselines_path, stored)
    rewards_path = data / f"baseline_rewards_{profile}.json"
    write_json_atomic(rewards_path, stored["rewards"])

    print("[3/5] choosing the policy to evaluate")
    policy = best_policy(run_dirs)
    print(f"  {policy.relative_to(REPO)} (highest mean reward over its last 500 episodes)")

    print("[4/5] notebooks")
    sweep = prof["sweep"]
    common = {"profile": profile, "data_dir": str(data), "figures_dir": str(figures)}
    rates_path = data / f"landing_rates_{profile}.parquet"
    t0 = time.perf_counter()
    run_notebook(
        "01_reward_convergence",
        {**common, "runs_dir": str(runs_dir), "baselines_json": str(rewards_path)},
        reports,
        [r / "episodes.parquet" for r in run_dirs] + [rewards_path],
    )
    t1 = time.perf_counter()
    run_notebook(
        "03_landing_rates",
        {
            **common,
            "policy": str(policy),
            "n_v": sweep["n_v"],
            "n_phi": sweep["n_phi"],
            "trials": sweep["trials"],
            "seed": sweep["seed"],
            "workers": workers,
        },
        reports,
        [policy],
    )
    timings["landing_rates_s"] = time.perf_counter() - t1
    run_notebook(
        "04_experiment_comparison",
        {**common, "rates_path": str(rates_path), "trials_csv": "", "policy": str(policy)},
        reports,
        [rates_path, policy],
    )
    run_notebook("06_policy_region", {**common, "policy": str(policy)}, reports, [policy])
    robust = prof["robustness"]
    run_notebook(
        "08_robustness",
        {
            **common,
            "policy_dr": str(policy),
            "policy_no_dr": str(no_dr_dir / "policy.zip"),
            "n_episodes": int(robust["n_episodes"]),
            "workers": workers,
        },
        reports,
        [policy, no_dr_dir / "policy.zip"],
    )
    ablation = prof["ablation"]
    # Run (b) of the ablation needs a policy trained under authors_gazebo; the pipeline trains none,
    # so it runs when one has been put there (invland train --preset authors_gazebo).
    policy_authors = runs_dir / "authors_gazebo" / "policy.zip"
    run_notebook(
        "09_fidelity",
        {
            **common,
            "policy": str(policy),
            "policy_authors": str(policy_authors) if policy_authors.is_file() else "",
            "n_v": int(ablation["n_v"]),
            "n_phi": int(ablation["n_phi"]),
            "trials": int(ablation["trials"]),
            "seed": int(ablation["seed"]),
            "workers": workers,
        },
        reports,
        [policy] + ([policy_authors] if policy_authors.is_file() else []),
    )
    # The claims are measured from the tables the notebooks above wrote.
    tables = sorted(data.glob(f"*_{profile}.parquet"))
    run_notebook("07_summary", {**common, "measured_json": ""}, reports, tables)
    timings["notebooks_s"] = time.perf_counter() - t0

    print("[5/5] landing clip and reports/index.html")
    from invland_lib.analysis.report import write_index

    clip = landing_clip(policy, figures)
    claims_df = pd.read_parquet(data / f"claims_{profile}.parquet")
    timings["total_s"] = time.perf_counter() - t_all
    prov = provenance(cfg.to_dict(), cfg.seeds, profile=profile, pipeline=prof, timings=timings)
    figs = sorted(figures.glob(f"*_{profile}.png")) + ([clip] if clip else [])
    index = write_index(
        reports, [(title, f"{stem}.html", desc) for stem, title, desc in NOTEBOOKS], claims_df, prov, figs
    )
    write_json_atomic(data / f"reproduce_timings_{profile}.json", timings)
    print(f"done in {timings['total_s']:.0f} s: {index}")
    return index


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Regenerate every figure and reports/index.html.")
    parser.add_argument(
        "--profile",
        default="quick",
        choices=profile_names(),
        help="pipeline profile (invland_lib/analysis/profiles.yaml): quick (minutes) or paper (5 seeds, full sweep)",
    )
    parser.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    args = parser.parse_args(argv)
    reproduce(args.profile, workers=args.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
