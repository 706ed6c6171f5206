"""invland: fly, train, sweep, export and study from the command line.

Each subcommand is a thin wrapper over a library function; invland <command> --help lists its
options with their defaults and units. Results go to stdout (as JSON with --json where offered);
progress and messages go to stderr. make reproduce runs the Snakemake workflow (workflow/), which drives the
notebooks.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from invland_lib import __version__
from invland_lib.envs.landing_env import PHI_LIMITS_DEG, V_LIMITS_MPS
from invland_lib.envs.presets import DEFAULT_PRESET, POLICY_MODES, PRESETS
from invland_lib.extras import MissingExtra
from invland_lib.sim.params import MotorParams
from invland_lib.sim.render import RenderUnavailable

MY_MAX_NMM = MotorParams.my_max_nmm  # the one My range, [0, 8] N mm (docs/reference.md §2)
SCRIPTED_TAU_S = 0.21  # fly's scripted trigger: the README's clean four-leg landing at (2.5 m/s, 60 deg)
DEFAULT_TRAIN_CONFIG = "quick"  # minutes, not hours; `--config paper` for the paper's run


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's default in its help, except where there is none to show (None, a flag's False)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False or action.default is argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


def _number(kind: type, low: float | None = None, high: float | None = None, low_open: bool = False) -> Callable:
    """An argparse ``type``: a finite ``kind`` (int or float) in [low, high] ((low, high] with
    ``low_open``); argparse names the flag in the error ("argument --v: must be in (0, 10], got 20")."""

    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            what = "a whole number" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"{what} is needed, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text}")
        too_low = low is not None and (value <= low if low_open else value < low)
        if too_low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be in {_span(low, high, low_open)}, got {text}")
        return value

    parse.__name__ = kind.__name__  # argparse's own messages name the type by it
    return parse


def _span(low: float | None, high: float | None, low_open: bool = False) -> str:
    """An interval as text: "(0, 10]", "[1, inf)"."""
    lo = "(-inf" if low is None else f"{'(' if low_open else '['}{low:g}"
    return f"{lo}, {'inf)' if high is None else f'{high:g}]'}"


SPEED = _number(float, *V_LIMITS_MPS, low_open=True)
ANGLE = _number(float, *PHI_LIMITS_DEG, low_open=True)
MOMENT = _number(float, 0.0, MY_MAX_NMM)
POSITIVE_S = _number(float, 0.0, low_open=True)
COUNT = _number(int, 1)
SEED = _number(int, 0)


def _emit(args: argparse.Namespace, record: dict[str, Any], lines: list[str]) -> None:
    """The result on stdout: ``record`` as strict JSON with --json (NaN and inf as null), else the text ``lines``."""
    if getattr(args, "json", False):
        print(json.dumps(_plain(record), indent=2, allow_nan=False))
    else:
        print("\n".join(lines))


def _plain(x: Any) -> Any:
    """``x`` with only JSON's types: paths as text, numpy scalars as Python numbers, NaN and inf as None."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (str, bool)) or x is None:
        return x
    if isinstance(x, Path):
        return str(x)
    if getattr(getattr(x, "dtype", None), "kind", "") == "b":  # numpy's bool
        return bool(x)
    try:
        f = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(f):
        return None
    return int(x) if isinstance(x, int) or (hasattr(x, "dtype") and x.dtype.kind in "iu") else f


def _note(text: str) -> None:
    print(text, file=sys.stderr)


# ---------------------------------------------------------------------------------------- fly
def _cmd_fly(args: argparse.Namespace) -> int:
    from invland_lib.eval.sweep import explain_landing

    render = Path(args.render) if args.render else None
    if render is not None and render.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"--render must name a .gif or .mp4 file, got {render}")
    if render is not None and args.engine != "mujoco":
        raise ValueError(f"--render draws with MuJoCo's renderer: it needs --engine mujoco, got --engine {args.engine}")
    if args.policy is None:
        record, heading = _fly_scripted_sim(args, render)
    else:
        record, heading = _fly_policy(args, render)
    o = record["outcome"]
    why = explain_landing(o, record["landing_class"])
    record["explain"] = why
    imp = why["first_impact"]
    lines = [
        heading,
        f"  trigger at t = {o['t_trigger_s']:.3f} s; motors cut at t = {o['t_motor_cut_s']:.3f} s"
        if o["triggered"]
        else "  no trigger",
        f"  first impact at t = {imp['t_s']:.3f} s, pitch {imp['pitch_deg']:.1f} deg, by {imp['part']}"
        if imp["t_s"] is not None
        else "  nothing touched the ceiling",
        f"  pads attached: {len(why['pads'])} ({', '.join(why['pads']) or 'none'}); "
        f"touched: {', '.join(why['touched']) or 'no box'}; least ceiling distance {o['d_min_m'] * 1000:.1f} mm",
        f"  outcome: {why['verdict']} (run ended: {o['end_reason']} at t = {o['t_end_s']:.3f} s)",
        *(f"  why: {r}" for r in why["reasons"]),
    ]
    _emit(args, record, lines)
    return 0


def _fly_scripted_sim(args: argparse.Namespace, render: Path | None) -> tuple[dict[str, Any], str]:
    """The scripted landing of the bare simulator (no preset, no randomization, phase-locked clock)."""
    from invland_lib.sim.simulator import LandingSim, fly_scripted

    only_with_policy = [
        f"--{k.replace('_', '-')}"
        for k in ("preset", "seed", "policy_mode", "env_class")
        if getattr(args, k) is not None
    ]
    only_with_policy += ["--no-dr"] if args.no_dr else []
    if only_with_policy:
        verb = "applies" if len(only_with_policy) == 1 else "apply"
        flags = ", ".join(only_with_policy)
        raise ValueError(f"{flags} {verb} to a --policy flight only; add --policy (e.g. scripted)")
    tau = SCRIPTED_TAU_S if args.tau is None else args.tau
    my = MY_MAX_NMM if args.my is None else args.my
    out = fly_scripted(LandingSim(engine=args.engine), args.v, args.phi, tau_trigger_s=tau, my_nmm=my)
    if render is not None:
        from invland_lib.sim.render import render_landing_clip

        render = render_landing_clip(render, args.v, args.phi, tau, my)  # .mp4 without ffmpeg: a .gif
        _note(f"wrote {render}")
    record = {
        "v_mps": args.v,
        "phi_deg": args.phi,
        "policy": "scripted (bare simulator)",
        "tau_trigger_s": tau,
        "my_nmm": my,
        "landing_class": "paper",
        "outcome": out.as_dict(),
        "render": render,
    }
    heading = f"scripted landing at V = {args.v} m/s, phi = {args.phi} deg, trigger at tau <= {tau} s, My = {my} N mm"
    return record, heading


def _fly_policy(args: argparse.Namespace, render: Path | None) -> tuple[dict[str, Any], str]:
    """One approach flown by a policy in the environment, as one trial of a sweep flies it."""
    from invland_lib.eval.sweep import fly_policy, render_flight
    from invland_lib.learn.policies import ScriptedPolicy, make_policy
    from invland_lib.learn.pretrained import trained_preset

    if args.policy == "scripted":
        policy = ScriptedPolicy(
            tau_trigger_s=SCRIPTED_TAU_S if args.tau is None else args.tau,
            my_nmm=MY_MAX_NMM if args.my is None else args.my,
        )
    elif args.tau is not None or args.my is not None:
        raise ValueError("--tau and --my set the scripted trigger; they do not apply to --policy " + args.policy)
    else:
        policy = make_policy(args.policy)
    preset = args.preset or trained_preset(args.policy) or DEFAULT_PRESET
    seed = 0 if args.seed is None else args.seed
    env, info = fly_policy(
        policy,
        args.v,
        args.phi,
        seed=seed,
        preset=preset,
        policy_mode=args.policy_mode,
        domain_randomization=not args.no_dr,
        env_kwargs={"engine": args.engine},
        env_class=args.env_class,
    )
    if render is not None:
        render = render_flight(env, info, seed, render)  # the path written (.mp4 without ffmpeg: a .gif)
        _note(f"wrote {render}")
    env.close()
    record = {
        "v_mps": args.v,
        "phi_deg": args.phi,
        "policy": policy.describe(),
        "preset": preset,
        "seed": seed,
        "domain_randomization": not args.no_dr,
        "landing_class": info["landing_class"],
        "tau_trg_s": info["tau_trg_s"],
        "my_nmm": info["my_nmm"],
        "reward": info["reward"],
        "outcome": info["outcome"],
        "render": render,
    }
    trig = f"triggered at tau = {info['tau_trg_s']:.3f} s with My = {info['my_nmm']:.2f} N mm"
    heading = (
        f"{policy.name} policy at V = {args.v} m/s, phi = {args.phi} deg (preset {preset}, seed {seed}): "
        + (trig if info["triggered"] else "no trigger")
        + f", reward {info['reward']:.3f}"
    )
    return record, heading


# -------------------------------------------------------------------------------------- train
def _cmd_train(args: argparse.Namespace) -> int:
    from invland_lib.learn.training import load_config, train, train_many

    if args.seed is not None and args.seeds is not None:
        raise ValueError("give --seed or --seeds, not both")
    cfg = load_config(args.config)
    if args.preset is not None:
        cfg = cfg.replace(preset=args.preset)
    seeds = [args.seed] if args.seed is not None else (args.seeds if args.seeds is not None else cfg.seeds)
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds must be distinct, got {seeds}")
    policies: dict[int, Path] = {}
    if len(seeds) == 1 or args.tensorboard:  # TensorBoard logging goes through train(), one seed at a time
        for seed in seeds:
            out = Path(args.out) if len(seeds) == 1 else Path(args.out) / f"seed_{seed}"
            tb = Path(args.tensorboard) / f"seed_{seed}" if args.tensorboard else None
            policies[seed] = train(
                cfg, seed, out, episodes=args.episodes, progress=not args.no_progress, tensorboard_dir=tb
            )
    else:
        batched = not args.no_batch
        if batched and cfg.algo != "fast_sac":
            _note(f"config algo is {cfg.algo!r}: batching needs fast_sac, training the seeds one after the other")
            batched = False
        outs = [Path(args.out) / f"seed_{seed}" for seed in seeds]
        dirs = train_many(cfg, seeds, outs, episodes=args.episodes, progress=not args.no_progress, batched=batched)
        policies = {seed: out / "policy.zip" for seed, out in zip(seeds, dirs)}
    record = {"config": cfg.name, "preset": cfg.preset, "policies": {str(s): p for s, p in policies.items()}}
    _emit(args, record, [f"seed {seed}: policy {path}" for seed, path in policies.items()])
    return 0


# --------------------------------------------------------------------------------------- demo
def _cmd_demo(args: argparse.Namespace) -> int:
    from invland_lib.learn.pretrained import trained_preset
    from invland_lib.pipeline.demo import run_demo

    preset = args.preset or trained_preset(args.policy) or DEFAULT_PRESET
    res = run_demo(args.out, args.policy, preset, workers=args.workers, clip=not args.no_clip)
    s = res["summary"]
    lines = [
        f"four-leg landing rate over the quick grid: mean {s['mean_four_leg_rate']:.2f}, "
        f"median {s['median_four_leg_rate']:.2f}, slow and steep {s['slow_steep_mean']:.2f}",
        f"map: {res['map'][0]} (sweep {res['sweep_s']:.0f} s)",
    ]
    if "clip" in res:
        lines.append(
            f"clip: {res['clip']} ({res['clip_outcome']['pads_attached']} pads attached, {res['clip_s']:.0f} s)"
        )
    _emit(args, {k: v for k, v in res.items() if k != "clip_outcome"}, lines)
    return 0


# -------------------------------------------------------------------------------------- sweep
def _cmd_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from invland_lib.envs.presets import sweep_preset
    from invland_lib.eval.sweep import summarize_rates, sweep_tables

    for name in ("v", "phi"):
        lo, hi = getattr(args, f"{name}_min"), getattr(args, f"{name}_max")
        if lo > hi:
            raise ValueError(f"--{name}-min ({lo}) must be <= --{name}-max ({hi})")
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
        env_class=args.env_class,
    )
    summary = summarize_rates(rates)
    _note(f"wrote {out} and {trials_path}")
    _emit(
        args,
        {"rates": out, "trials": trials_path, "summary": summary},
        [f"{k}: {v:.4g}" if isinstance(v, float) else f"{k}: {v}" for k, v in summary.items()],
    )
    return 0


# ------------------------------------------------------------------------------------- export
def _cmd_export(args: argparse.Namespace) -> int:
    from invland_lib.hardware.export import export_policy

    paths = export_policy(args.policy, args.out, tau_gate_s=args.tau_gate if args.tau_gate > 0 else None)
    _emit(args, dict(paths), [f"{kind}: {path}" for kind, path in paths.items()])
    return 0


# -------------------------------------------------------------------------------------- study
def _cmd_study(args: argparse.Namespace) -> int:
    from invland_lib.experiments.study import load_study, plan, run_study

    if _is_search(args.study):
        return _cmd_search(args)
    study = load_study(args.study)
    out = Path(args.out or study.out or Path("runs") / "studies" / study.name)
    for note in study.notes:
        _note(f"note: {note}")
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
        _note(f"failed: {row.task_id}: {row.error}")
    return 1 if len(failed) else 0


def _is_search(path: str) -> bool:
    """Whether a study YAML is a search (a ``search`` section: :mod:`invland_lib.experiments.leg_search`)."""
    import yaml

    from invland_lib.experiments.leg_search import is_search_study

    p = Path(path)
    try:
        return p.is_file() and is_search_study(yaml.safe_load(p.read_text()))
    except yaml.YAMLError:
        return False  # load_study reports it


def _cmd_search(args: argparse.Namespace) -> int:
    from invland_lib.experiments.leg_search import load_search, run_leg_search

    search = load_search(args.study)
    out = Path(args.out or search.out or Path("runs") / "studies" / search.name)
    if args.dry_run:
        print(f"search {search.name}: {search.trials} trials ({len(search.presets)} presets first), "
              f"{search.batch} at a time, into {out}")  # fmt: skip
        return 0
    table = run_leg_search(search, out, address=args.address, num_cpus=args.num_cpus, progress=not args.no_progress)
    best = table.iloc[0]
    print(
        f"wrote {out / 'results.parquet'}: {len(table)} trials; best {best.label} "
        f"(angle {best.leg_angle_deg:.1f} deg, length {best.leg_length_m * 1000:.1f} mm, "
        f"hip {best.hip_stiffness_nm_per_rad:.3f} N m/rad): four-leg rate {best.objective:.2f} "
        f"at {search.target_surface_deg:g} deg"
    )
    return 0


# ------------------------------------------------------------------------------------- parser
def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout (messages stay on stderr)")


def _add_policy_mode(p: argparse.ArgumentParser, prefix: str = "") -> None:
    p.add_argument(
        "--policy-mode",
        choices=POLICY_MODES,
        default=None,
        help=f"{prefix}act on the mean or sample the policy at every decision (default: the preset's)",
    )


def _config_sizes() -> str:
    """The shipped train configs with their seeds and episodes, read from their YAML files."""
    import yaml

    from invland_lib.learn.training import CONFIG_DIR, TrainConfig

    sizes = []
    for path in sorted(CONFIG_DIR.glob("*.yaml")):
        raw = yaml.safe_load(path.read_text()) or {}
        default = TrainConfig()
        seeds, episodes = len(raw.get("seeds", default.seeds)), raw.get("episodes", default.episodes)
        sizes.append(f"{path.stem}: {seeds} seed{'s' * (seeds != 1)} x {episodes} episodes")
    return "; ".join(sizes)


def _add_engine(p: argparse.ArgumentParser) -> None:
    from invland_lib.sim.engines import ENGINES

    p.add_argument(
        "--engine", choices=ENGINES, default=ENGINES[0], help="physics engine (docs/reference.md §11.2 for ODE)"
    )


def _add_env_class(p: argparse.ArgumentParser, prefix: str = "") -> None:
    p.add_argument(
        "--env-class",
        default=None,
        metavar="MODULE:CLASS",
        help=f"{prefix}a subclass of InvertedLandingEnv to fly instead (default: InvertedLandingEnv)",
    )


def build_parser() -> argparse.ArgumentParser:
    doc = __doc__.split("\n\n")
    parser = argparse.ArgumentParser(prog="invland", description=doc[0], epilog=doc[1], formatter_class=_Help)
    parser.add_argument("--version", action="version", version=f"invland {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    presets = sorted(PRESETS)

    def command(name: str, help: str, description: str = "") -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help, description=description or help, formatter_class=_Help)

    fly = command(
        "fly",
        "fly one landing and print its outcome and why it failed (if it did)",
        "Fly one landing and print its outcome: pads attached, what touched the ceiling, pitch at impact, and "
        "why a failure failed. Without --policy: the scripted flip of the bare simulator (no preset, no domain "
        "randomization). With --policy: one approach in the environment, flown as one trial of a sweep flies it.",
    )
    fly.add_argument("--v", type=SPEED, default=2.5, help=f"approach speed V, m/s, in {_span(*V_LIMITS_MPS, True)}")
    fly.add_argument(
        "--phi",
        type=ANGLE,
        default=60.0,
        help=f"flight angle phi from horizontal, deg, in {_span(*PHI_LIMITS_DEG, True)}",
    )
    fly.add_argument(
        "--policy",
        default=None,
        help="who decides: 'scripted', 'random', a trained policy.zip (or any spec make_policy takes); "
        "default: the scripted flip of the bare simulator",
    )
    fly.add_argument(
        "--tau",
        type=POSITIVE_S,
        default=None,
        help=f"scripted trigger: flip once tau <= this, s (default {SCRIPTED_TAU_S})",
    )
    fly.add_argument(
        "--my",
        type=MOMENT,
        default=None,
        help=f"scripted flip moment My, N mm, in {_span(0.0, MY_MAX_NMM)} (default {MY_MAX_NMM:g})",
    )
    fly.add_argument(
        "--preset",
        choices=presets,
        default=None,
        help=f"with --policy: environment preset (default: a shipped policy's own, else {DEFAULT_PRESET})",
    )
    fly.add_argument("--seed", type=SEED, default=None, help="with --policy: the episode's seed (default 0)")
    _add_policy_mode(fly, "with --policy: ")
    fly.add_argument("--no-dr", action="store_true", help="with --policy: domain randomization off")
    _add_env_class(fly, "with --policy: ")
    _add_engine(fly)
    fly.add_argument(
        "--render", default=None, metavar="FILE", help="also write a clip of the landing: FILE.gif or FILE.mp4"
    )
    _add_json(fly)
    fly.set_defaults(func=_cmd_fly)

    tr = command("train", "train SAC policies (resumes an interrupted run in --out)")
    tr.add_argument(
        "--config",
        default=DEFAULT_TRAIN_CONFIG,
        help=f"train config: a name from invland_lib/learn/configs ({_config_sizes()}) or a YAML path",
    )
    tr.add_argument("--seed", type=SEED, default=None, help="one seed (default: every seed of the config)")
    tr.add_argument("--seeds", type=SEED, nargs="+", default=None, help="several seeds, e.g. --seeds 0 1 2 3 4")
    tr.add_argument(
        "--no-batch",
        action="store_true",
        help="train several seeds one after the other (default: batched in one process, same results)",
    )
    tr.add_argument("--episodes", type=COUNT, default=None, help="episodes per seed (default: the config's)")
    tr.add_argument("--out", required=True, help="run directory (per-seed subdirectories when several seeds)")
    tr.add_argument("--preset", choices=presets, default=None, help="environment preset (default: the config's)")
    tr.add_argument(
        "--tensorboard",
        default=None,
        metavar="DIR",
        help="also log each episode (reward, its terms, tau and My at trigger) to TensorBoard in DIR/seed_<seed> "
        "(needs the [tensorboard] extra)",
    )
    tr.add_argument("--no-progress", action="store_true", help="no progress bars")
    _add_json(tr)
    tr.set_defaults(func=_cmd_train)

    de = command("demo", "landing-rate map of a shipped policy over the quick grid, and a landing GIF (no training)")
    de.add_argument("--out", default="figures/demo", help="output directory")
    de.add_argument(
        "--policy",
        default="pretrained",
        help="a shipped policy (pretrained, pretrained:authors_gazebo) or a policy.zip",
    )
    de.add_argument(
        "--preset",
        choices=presets,
        default=None,
        help=f"environment preset (default: the policy's own, else {DEFAULT_PRESET})",
    )
    de.add_argument("--workers", type=COUNT, default=None, help="worker processes (default: all cores)")
    de.add_argument("--no-clip", action="store_true", help="skip the GIF")
    _add_json(de)
    de.set_defaults(func=_cmd_demo)

    sw = command("sweep", "landing-rate sweep of a policy over a (V, phi) grid")
    sw.add_argument(
        "--policy", required=True, help="policy.zip, 'scripted' or 'random' (or any spec make_policy takes)"
    )
    sw.add_argument("--out", required=True, help="rates parquet (the trials go beside it, <out>_trials.parquet)")
    sw.add_argument("--v-min", type=SPEED, default=1.5, help="lowest V, m/s")
    sw.add_argument("--v-max", type=SPEED, default=3.5, help="highest V, m/s")
    sw.add_argument("--n-v", type=COUNT, default=21, help="number of V values")
    sw.add_argument("--phi-min", type=ANGLE, default=30.0, help="lowest phi, deg")
    sw.add_argument("--phi-max", type=ANGLE, default=90.0, help="highest phi, deg")
    sw.add_argument("--n-phi", type=COUNT, default=17, help="number of phi values")
    sw.add_argument("--trials", type=COUNT, default=None, help="trials per cell (default: the preset's, 30 or 20)")
    sw.add_argument("--preset", choices=presets, default=DEFAULT_PRESET, help="environment preset")
    _add_policy_mode(sw)
    sw.add_argument("--seed", type=SEED, default=0, help="sweep seed (each trial's seed follows from it)")
    sw.add_argument("--workers", type=COUNT, default=None, help="worker processes (default: all cores)")
    sw.add_argument("--no-dr", action="store_true", help="turn domain randomization off")
    _add_env_class(sw)
    _add_engine(sw)
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_json(sw)
    sw.set_defaults(func=_cmd_sweep)

    ex = command("export", "write the actor as a C header and an ONNX file (ONNX needs the [export] extra)")
    ex.add_argument("--policy", required=True, help="a trained policy.zip")
    ex.add_argument("--out", required=True, help="output directory")
    ex.add_argument("--tau-gate", type=_number(float), default=0.4, help="firmware tau gate, s (<= 0 disables)")
    _add_json(ex)
    ex.set_defaults(func=_cmd_export)

    st = command(
        "study", "run a study YAML (training, sweeps, per-condition baselines) as Ray tasks (needs the [studies] extra)"
    )
    st.add_argument("study", help="study YAML, e.g. studies/legs.yaml")
    st.add_argument("--out", default=None, help="study directory (default: the YAML's out, else runs/studies/<name>)")
    st.add_argument("--address", default=None, help="join this Ray cluster (default: RAY_ADDRESS, else a local Ray)")
    st.add_argument("--num-cpus", type=COUNT, default=None, help="CPUs of the local Ray (default: all cores)")
    st.add_argument("--dry-run", action="store_true", help="list the tasks and their state; run nothing")
    st.add_argument(
        "--no-batch", action="store_true",
        help="one training task per seed (default: seeds sharing a config train batched when tasks outnumber CPUs)",
    )  # fmt: skip
    st.add_argument("--no-progress", action="store_true", help="no progress bars")
    st.set_defaults(func=_cmd_study)

    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, MissingExtra, RenderUnavailable) as err:
        # RenderUnavailable: no headless OpenGL for --render; its message says what to install.
        print(f"invland {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
