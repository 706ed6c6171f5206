"""The ``invland`` command line: fly, train, sweep, export.

(``make reproduce`` runs scripts/reproduce.py, which drives the notebooks.) Each subcommand is a
thin wrapper over a library function; ``invland <cmd> --help`` lists its
options. Heavy imports happen inside the subcommand so that ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _cmd_fly(args: argparse.Namespace) -> int:
    from invland_lib.sim.simulator import LandingSim, fly_scripted

    out = fly_scripted(LandingSim(engine=args.engine), args.v, args.phi, tau_trigger_s=args.tau, my_nmm=args.my)
    record = out.as_dict()
    if args.json:
        print(json.dumps(record, default=float, indent=2))
    else:
        verdict = "four-leg landing" if out.four_leg else ("two-leg landing" if out.two_leg else "failure")
        print(
            f"scripted landing at V = {args.v} m/s, phi = {args.phi} deg, trigger at tau <= {args.tau} s, "
            f"My = {args.my} N mm"
        )
        print(f"  trigger at t = {out.t_trigger_s:.3f} s; motors cut at t = {out.t_motor_cut_s:.3f} s")
        print(
            f"  first impact at t = {out.t_first_impact_s:.3f} s, pitch {out.pitch_first_impact_deg:.1f} deg, "
            f"by {out.first_impact_part or 'nothing'}"
        )
        print(
            f"  pads attached: {out.pads_attached}; body contact: {out.body_contact}; "
            f"least ceiling distance {out.d_min_m * 1000:.1f} mm"
        )
        print(f"  outcome: {verdict} (run ended: {out.end_reason} at t = {out.t_end_s:.3f} s)")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from invland_lib.learn.training import load_config, train, train_many

    cfg = load_config(args.config)
    if args.preset is not None:
        cfg = cfg.replace(preset=args.preset)
    if args.seed is not None and args.seeds is not None:
        raise ValueError("give --seed or --seeds, not both")
    seeds = [args.seed] if args.seed is not None else (args.seeds if args.seeds is not None else cfg.seeds)
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds must be distinct, got {seeds}")
    if len(seeds) == 1 or args.tensorboard:  # TensorBoard logging goes through train(), one seed at a time
        for seed in seeds:
            out = Path(args.out) if len(seeds) == 1 else Path(args.out) / f"seed_{seed}"
            tb = Path(args.tensorboard) / f"seed_{seed}" if args.tensorboard else None
            policy = train(cfg, seed, out, episodes=args.episodes, progress=not args.no_progress, tensorboard_dir=tb)
            print(f"seed {seed}: policy {policy}")
        return 0
    batched = not args.no_batch
    if batched and cfg.algo != "fast_sac":
        print(f"config algo is {cfg.algo!r}: batching needs fast_sac, training the seeds one after the other")
        batched = False
    outs = [Path(args.out) / f"seed_{seed}" for seed in seeds]
    dirs = train_many(cfg, seeds, outs, episodes=args.episodes, progress=not args.no_progress, batched=batched)
    for seed, out in zip(seeds, dirs):
        print(f"seed {seed}: policy {out / 'policy.zip'}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from invland_lib.analysis.evaluation import summarize_rates, sweep_tables
    from invland_lib.envs.presets import sweep_preset

    out = Path(args.out)
    trials = args.trials if args.trials is not None else sweep_preset(args.preset)["trials"]
    trials_path = out.with_name(out.stem + "_trials.parquet")
    _, rates, _ = sweep_tables(
        args.policy,
        np.linspace(args.v_min, args.v_max, args.n_v),
        np.linspace(args.phi_min, args.phi_max, args.n_phi),
        trials,
        args.seed,
        out,
        trials_path,
        workers=args.workers,
        domain_randomization=not args.no_dr,
        reuse=False,
        progress=not args.no_progress,
        preset=args.preset,
        policy_mode=args.policy_mode,
        env_kwargs={"engine": args.engine},
    )
    print(json.dumps(summarize_rates(rates), indent=2))
    print(f"wrote {out} and {trials_path}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from invland_lib.hardware.export import export_policy

    paths = export_policy(args.policy, args.out, tau_gate_s=args.tau_gate if args.tau_gate > 0 else None)
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from invland_lib.analysis.study import load_study, plan, run_study

    study = load_study(args.study)
    out = Path(args.out or study.out or Path("runs") / "studies" / study.name)
    for note in study.notes:
        print(f"note: {note}", file=sys.stderr)
    if args.dry_run:
        tasks = plan(study, out)
        counts = tasks.groupby(["kind", "state"]).size()
        for row in tasks.itertuples():
            extra = f" (after {row.depends_on})" if row.depends_on else ""
            extra += " (resumes from its checkpoint)" if row.resumes else ""
            print(f"{row.state:8s} {row.kind:6s} {row.task_id}{extra}")
        print(f"{len(tasks)} tasks in {out}: " + ", ".join(f"{k} {s}: {n}" for (k, s), n in counts.items()))
        return 0
    table = run_study(
        study, out, address=args.address, num_cpus=args.num_cpus, progress=not args.no_progress,
        batch_seeds=not args.no_batch,
    )  # fmt: skip
    counts = table["status"].value_counts().to_dict()
    print(f"wrote {out / 'results.parquet'}: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    failed = table[table.status == "failed"]
    for row in failed.itertuples():
        print(f"failed: {row.task_id}: {row.error}", file=sys.stderr)
    return 1 if len(failed) else 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="invland", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    fly = sub.add_parser("fly", help="fly one scripted landing and print its outcome")
    fly.add_argument("--v", type=float, default=2.5, help="approach speed, m/s")
    fly.add_argument("--phi", type=float, default=60.0, help="flight angle from horizontal, deg")
    fly.add_argument("--tau", type=float, default=0.21, help="trigger once tau <= this, s")
    fly.add_argument("--my", type=float, default=8.0, help="flip moment, N mm")
    fly.add_argument("--json", action="store_true", help="print the outcome record as JSON")
    fly.add_argument("--engine", default="mujoco", help="physics engine: mujoco or ode (docs/reference.md §11.2)")
    fly.set_defaults(func=_cmd_fly)

    tr = sub.add_parser("train", help="train SAC policies (resumes an interrupted run in --out)")
    tr.add_argument(
        "--config",
        default="paper",
        help="train config: a name from invland_lib/learn/configs (paper, quick, sb3_defaults, no_dr) or a YAML path",
    )
    tr.add_argument("--seed", type=int, default=None, help="one seed (default: every seed of the config)")
    tr.add_argument("--seeds", type=int, nargs="+", default=None, help="several seeds, e.g. --seeds 0 1 2 3 4")
    tr.add_argument(
        "--no-batch",
        action="store_true",
        help="train several seeds one after the other (default: batched in one process, same results)",
    )
    tr.add_argument("--episodes", type=int, default=None, help="episodes per seed (default: the config's)")
    tr.add_argument("--out", required=True, help="run directory (per-seed subdirectories when several seeds)")
    tr.add_argument(
        "--preset", default=None, help="environment preset (paper, authors_gazebo; default: the config's `preset`)"
    )
    tr.add_argument(
        "--tensorboard",
        default=None,
        metavar="DIR",
        help="also log each episode (reward, its terms, tau and My at trigger) to TensorBoard in DIR/seed_<seed>",
    )
    tr.add_argument("--no-progress", action="store_true")
    tr.set_defaults(func=_cmd_train)

    sw = sub.add_parser("sweep", help="landing-rate sweep of a policy over a (V, phi) grid")
    sw.add_argument("--policy", required=True, help="policy.zip, 'scripted' or 'random'")
    sw.add_argument("--out", required=True, help="rates parquet (trials go beside it)")
    sw.add_argument("--v-min", type=float, default=1.5)
    sw.add_argument("--v-max", type=float, default=3.5)
    sw.add_argument("--n-v", type=int, default=21)
    sw.add_argument("--phi-min", type=float, default=30.0)
    sw.add_argument("--phi-max", type=float, default=90.0)
    sw.add_argument("--n-phi", type=int, default=17)
    sw.add_argument("--trials", type=int, default=None, help="trials per cell (default: the preset's, 30 or 20)")
    sw.add_argument("--preset", default="paper", help="environment preset: paper or authors_gazebo")
    sw.add_argument(
        "--policy-mode",
        choices=["mean", "sampled"],
        default=None,
        help="act on the mean or sample the policy at every decision (default: the preset's)",
    )
    sw.add_argument("--engine", default="mujoco", help="physics engine: mujoco or ode (docs/reference.md §11.2)")
    sw.add_argument("--seed", type=int, default=0)
    sw.add_argument("--workers", type=int, default=None)
    sw.add_argument("--no-dr", action="store_true", help="turn domain randomization off")
    sw.add_argument("--no-progress", action="store_true")
    sw.set_defaults(func=_cmd_sweep)

    ex = sub.add_parser("export", help="write the actor as a C header and an ONNX file")
    ex.add_argument("--policy", required=True, help="a trained policy.zip")
    ex.add_argument("--out", required=True, help="output directory")
    ex.add_argument("--tau-gate", type=float, default=0.4, help="firmware tau gate, s (<= 0 disables)")
    ex.set_defaults(func=_cmd_export)

    st = sub.add_parser("study", help="run a study YAML (training, sweeps, per-condition baselines) as Ray tasks")
    st.add_argument("study", help="study YAML, e.g. studies/legs.yaml")
    st.add_argument("--out", default=None, help="study directory (default: the YAML's out, else runs/studies/<name>)")
    st.add_argument("--address", default=None, help="join this Ray cluster (default: RAY_ADDRESS, else a local Ray)")
    st.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: all cores)")
    st.add_argument("--dry-run", action="store_true", help="list the tasks and their state; run nothing")
    st.add_argument(
        "--no-batch", action="store_true",
        help="one training task per seed (default: seeds sharing a config train batched when tasks outnumber CPUs)",
    )  # fmt: skip
    st.add_argument("--no-progress", action="store_true")
    st.set_defaults(func=_cmd_study)

    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as err:
        print(f"invland {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
