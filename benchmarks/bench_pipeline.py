"""Wall-time benchmark (`make bench`): training to 3000 episodes, and the full landing-rate sweep.

1. One seed of the paper's configuration trained to 3000 episodes with FastSAC and, in the same
   run, with plain SB3 SAC (config ``sb3_defaults``), for the wall-time ratio (``--no-sb3`` skips
   it: it takes ~6 minutes more). The original took about 9 hours of Gazebo time to reach 3000
   episodes.
2. The paper's full sweep, 21 V x 17 phi x 30 trials = 10,710 landings with domain randomization,
   over all cores, with the policy just trained. Target: under 2 minutes on 2 cores.

The figures go to ``data/bench_pipeline.parquet`` (columns key, value; provenance in the file's
metadata), which ``invland_lib.report.readme`` turns into README's speed line.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import pandas as pd

from invland_lib.eval.sweep import PAPER_PHI_GRID, PAPER_V_GRID, landing_rates, summarize_rates, sweep
from invland_lib.learn.policies import SACPolicy
from invland_lib.learn.training import episodes_to_reach, load_config, read_log, train
from invland_lib.provenance import provenance, write_parquet_atomic

OUT = Path(__file__).resolve().parent.parent / "data" / "bench_pipeline.parquet"


def time_training(config: str, episodes: int, seed: int, out: Path) -> dict:
    t0 = time.perf_counter()
    train(load_config(config), seed, out, episodes=episodes, progress=False)
    wall = time.perf_counter() - t0
    log = read_log(out)
    steps = int(log["total_steps"].iloc[-1])
    return {
        "config": config,
        "episodes": episodes,
        "wall_s": wall,
        "env_steps": steps,
        "steps_per_s": steps / wall,
        "episodes_to_0p8": episodes_to_reach(log["reward"].to_numpy()),
        "reward_last500": float(log["reward"].tail(500).mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    parser.add_argument("--no-sb3", action="store_true", help="skip plain SB3 SAC (no wall-time ratio)")
    parser.add_argument("--out", type=str, default=str(OUT), help="the figures table (parquet with provenance)")
    parser.add_argument("--json", type=str, default="", help="also write the figures to this JSON file")
    args = parser.parse_args()
    results: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        fast = time_training("paper", args.episodes, args.seed, Path(tmp) / "fast")
        results["fast_sac"] = fast
        print(
            f"training, FastSAC: {args.episodes} episodes ({fast['env_steps']} steps) in {fast['wall_s']:.0f} s "
            f"= {fast['steps_per_s']:.0f} steps/s; reward over the last 500: {fast['reward_last500']:.3f}; "
            f"0.8 reached at episode {fast['episodes_to_0p8']}"
        )
        if not args.no_sb3:
            sb3 = time_training("sb3_defaults", args.episodes, args.seed, Path(tmp) / "sb3")
            results["sb3"] = sb3
            print(
                f"training, plain SB3: {sb3['wall_s']:.0f} s = {sb3['steps_per_s']:.0f} steps/s; "
                f"reward over the last 500: {sb3['reward_last500']:.3f}; 0.8 at episode {sb3['episodes_to_0p8']}"
            )
            print(f"  FastSAC / SB3 wall-time ratio to {args.episodes} episodes: {sb3['wall_s'] / fast['wall_s']:.2f}x")
        policy = SACPolicy.load(Path(tmp) / "fast" / "policy.zip")
        t0 = time.perf_counter()
        trials = sweep(policy, PAPER_V_GRID, PAPER_PHI_GRID, trials=args.trials, workers=args.workers, progress=False)
        wall = time.perf_counter() - t0
    summary = summarize_rates(landing_rates(trials))
    results["sweep"] = {
        "episodes": len(trials),
        "wall_s": wall,
        "episodes_per_s": len(trials) / wall,
        "workers": args.workers,
        **summary,
    }
    print(
        f"full sweep: {len(trials)} landings on {args.workers} workers in {wall:.0f} s "
        f"({len(trials) / wall:.0f} episodes/s; target under 120 s); four-leg rate mean "
        f"{summary['mean_four_leg_rate']:.2f}, median {summary['median_four_leg_rate']:.2f}"
    )
    flat = {"episodes": float(args.episodes), "seed": float(args.seed)}
    for section, figures in results.items():
        for key, value in figures.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                flat[f"{section}.{key}"] = float(value)
            elif value is None:  # e.g. never reached 0.8
                flat[f"{section}.{key}"] = float("nan")
    prov = provenance(
        {"episodes": args.episodes, "trials": args.trials, "workers": args.workers, "with_sb3": not args.no_sb3},
        [args.seed],
        kind="bench_pipeline",
        configs={"fast_sac": "paper", "sb3": "sb3_defaults"},
    )
    out = write_parquet_atomic(pd.DataFrame({"key": list(flat), "value": list(flat.values())}), args.out, prov)
    print(f"wrote {out}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
