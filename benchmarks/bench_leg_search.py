"""Leg-search benchmark (`make bench`): trials per hour of studies/leg_search.yaml on 2 cores.

Runs the study's first ``--trials`` trials (by default two: one round of its batch of two, the
presets NL and NS, each trained and swept exactly as in the study) on an embedded Ray with
``--cpus`` CPUs in a fresh directory, and reports the rate ``trials / wall time``. The quick
budget's 8 trials then take about ``8 / rate`` hours. The load average at the start is recorded:
on a shared machine the rate is a floor. Writes ``data/bench_leg_search.parquet`` (key, value;
provenance in the file's metadata).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import pandas as pd

from invland_lib.experiments.leg_search import load_search, run_leg_search
from invland_lib.provenance import provenance, write_parquet_atomic

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "data" / "bench_leg_search.parquet"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default=str(REPO / "studies" / "leg_search.yaml"))
    parser.add_argument("--trials", type=int, default=2, help="trials to run (default: one round of two)")
    parser.add_argument("--cpus", type=int, default=2, help="CPUs of the embedded Ray")
    parser.add_argument("--episodes", type=int, default=None, help="training episodes per trial (default: the study's)")
    parser.add_argument("--out", default=str(OUT), help="the figures table (parquet with provenance)")
    args = parser.parse_args()
    search = load_search(args.study)
    train = {**search.train, **({"episodes": args.episodes} if args.episodes else {})}
    search = replace(search, trials=args.trials, batch=min(search.batch, args.cpus), train=train, results=None)
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        table = run_leg_search(search, Path(tmp) / "search", num_cpus=args.cpus, progress=False)
        wall = time.perf_counter() - t0
    rate = len(table) * 3600.0 / wall
    figures = {
        "trials": float(len(table)),
        "cpus": float(args.cpus),
        "episodes_per_trial": float(train["episodes"]),
        "wall_s": wall,
        "trials_per_hour": rate,
        "mean_trial_wall_s": float(table["trial_wall_s"].mean()),
        "mean_train_wall_s": float(table["train_wall_s"].mean()),
        "mean_sweep_wall_s": float(table["sweep_wall_s"].mean()),
        "load_avg_1min": load,
    }
    print(
        f"leg search: {len(table)} trials ({train['episodes']} episodes and a {len(search.sweep['surfaces'])}-surface "
        f"sweep each) on {args.cpus} CPUs in {wall:.0f} s = {rate:.1f} trials per hour "
        f"(a trial: {figures['mean_trial_wall_s']:.0f} s, training {figures['mean_train_wall_s']:.0f} s; "
        f"load average at the start {load:.1f})"
    )
    prov = provenance(
        {"study": search.spec, "trials": args.trials, "cpus": args.cpus}, [train["seed"]], kind="bench_leg_search"
    )
    out = write_parquet_atomic(pd.DataFrame({"key": list(figures), "value": list(figures.values())}), args.out, prov)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
