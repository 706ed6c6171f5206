"""`make reproduce`: train, evaluate, run every notebook, render the reports, rewrite README's results.

This script sits outside the library on purpose: ``invland_lib`` knows nothing of notebooks; this
is the one place that knows which notebooks make the paper's figures and in what order.

Steps, each reused when its inputs did not change, and redone when they did:

1. train every seed of the profile's train config (and the no-domain-randomization policy
   for the robustness study) in parallel, one process per core; finished runs are reused,
   interrupted ones resume from their checkpoint, and a run made by another config or other
   code (a different code digest of the learn layer and below) is moved to ``.stale/`` and redone;
2. baselines: mean reward of the scripted and random policies on the training distribution,
   and the scripted baseline's landing-rate map over the same grid as the learned policy's
   (neither needs a trained policy: they run on the core that training frees first);
3. the policy to evaluate: the seed with the best final training reward;
4. the ``authors_gazebo`` policy's map under its preset, and every other trained seed's map
   under its preset (into its run directory), for the trends' spread over training seeds (those
   on the side lane, :class:`SideLane`, which then runs the notebooks that need no map);
5. the notebooks, executed with papermill into reports/ and rendered to HTML with nbconvert
   (the landing-gear notebook renders committed study results, data/studies/; it trains nothing).
   All but the landing-rate map (03), the fidelity ablation (09) and the claims (07), and every
   HTML rendering, run on the side lane, beside the main line's sweeps and notebooks.
   Before 09_fidelity: the trends of every trained seed (``data/seed_trends_<profile>.parquet``),
   which that notebook plots;
6. the small summary table (``data/summary_<profile>.parquet``), the fidelity table (the
   paper's landing-map trends under ``authors_gazebo`` and their spread over training seeds,
   ``data/fidelity_<profile>.parquet``; the
   report sets notebook 09's approach table beside the authors' data and adds its recounts of
   the ``authors_gazebo`` trials, ``data/fidelity_whatif_<profile>.parquet``), a
   clip of a landing, reports/index.html, and README's "What was measured" block
   (``scripts/results.py``).

Every cache key holds a code digest (:func:`invland_lib.provenance.code_digest`): of the layers
a step's result depends on (the import contract in pyproject.toml makes that well defined), plus
the notebook file and the configs for a notebook. ``--dry-run`` prints each step, whether it would
run or be reused, and why.

Usage: ``python scripts/reproduce.py --profile quick|paper [--workers N] [--dry-run]``. The pipeline
profiles (``quick``, ``paper``) are defined in ``invland_lib/analysis/profiles.yaml``
(:mod:`invland_lib.analysis.profiles`); each names the train config it trains.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.analysis.profiles import load_profile, profile_names
from invland_lib.learn.pretrained import best_run
from invland_lib.learn.training import TrainingRun, load_config, read_log, train_many
from invland_lib.provenance import (
    code_digest,
    describe_change,
    provenance,
    read_parquet_provenance,
    sha256_file,
    write_json_atomic,
    write_parquet_atomic,
)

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
        "10_per_condition_baseline",
        "Per-condition baselines (efficiency claim)",
        "EPHE and PGPE tuned per (V, phi) cell: rollouts per cell, totals against SAC's, four-leg maps",
    ),
    (
        "11_leg_designs",
        "Landing-gear designs",
        "four-leg maps and grid means over seeds for the six gears, from a landing-gear study",
    ),
    (
        "09_fidelity",
        "Fidelity ablation",
        "which difference between the paper's and the authors' simulator moves which landing-map trend, "
        "and the phi = 30 reach limit",
    ),
    ("07_summary", "Claims summary", "each published claim against what this reproduction measured"),
]

# What each notebook writes into data/ (as <stem>_<profile>.<ext>): a step whose input one of
# these is reruns when the notebook does. 03_landing_rates's tables come from its sweep, which
# is a step of its own (reused on the same inputs even when the notebook reruns).
SWEEP_OUTPUTS = ["landing_rates.parquet", "landing_trials.parquet"]
NOTEBOOK_OUTPUTS = {
    "01_reward_convergence": ["reward_convergence.parquet"],
    "03_landing_rates": [],
    "04_experiment_comparison": ["experiment_comparison.parquet", "twin_trials.csv", "twin_comparison.parquet"],
    "06_policy_region": ["policy_region.parquet", "policy_region_trajectories.parquet"],
    "08_robustness": ["robustness.parquet"],
    "10_per_condition_baseline": ["per_condition.parquet", "efficiency.parquet"],
    "11_leg_designs": ["leg_designs.parquet"],
    "09_fidelity": [
        "ablation.parquet",
        "ablation_trends.parquet",
        "ablation_effects.parquet",
        "reach_limit.parquet",
        "approach_offsets.parquet",
        "fidelity_whatif.parquet",
    ],
    "07_summary": ["claims.parquet", "claims_authors_gazebo.parquet"],
}
# The tables invland_lib.analysis.tables.measure_from_data reads for the claims (07_summary).
CLAIM_INPUTS = [
    "reward_convergence",
    "landing_rates",
    "landing_trials",
    "experiment_comparison",
    "policy_region",
    "efficiency",
]
# Parameters that change how fast a step runs, never what it writes: left out of cache keys.
NOT_IN_KEY = ("workers",)
# Every pipeline trains and sweeps under both presets (invland_lib.envs.presets); "paper" is the
# default and its tables keep the plain names (landing_rates_<profile>.parquet), the other's carry
# the preset (landing_rates_authors_gazebo_<profile>.parquet).
PRESET_ORDER = ("paper", "authors_gazebo")


@dataclass
class Decision:
    """One step of the pipeline: what it will do (run, rerun, resume, reuse, always) and why."""

    step: str
    action: str
    reason: str

    def __str__(self) -> str:
        return f"{self.step}: {self.action} ({self.reason})"


@dataclass
class Plan:
    """The decisions so far, and which files the steps that run will rewrite (path -> step)."""

    dry_run: bool = False
    decisions: list[Decision] = field(default_factory=list)
    changing: dict[str, str] = field(default_factory=dict)

    def add(self, step: str, action: str, reason: str, outputs: list[Path] | None = None) -> Decision:
        decision = Decision(step, action, reason)
        self.decisions.append(decision)
        if action != "reuse":
            for out in outputs or []:
                self.changing[str(Path(out).resolve())] = step
        print(f"  {decision}", flush=True)
        return decision

    def changed_input(self, inputs: list[Path]) -> str:
        """Reason naming the first input an earlier step will rewrite ("" if none)."""
        for path in inputs:
            step = self.changing.get(str(Path(path).resolve()))
            if step:
                return f"input {_rel(path)} is rewritten by step {step!r}"
        return ""


def _rel(path: Path | str) -> str:
    try:
        return str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def _job_config(train_config: str, preset: str):
    cfg = load_config(train_config)
    return cfg if preset == cfg.preset else cfg.replace(preset=preset)


def _train_group(jobs: list[tuple]) -> list[str]:
    """Train one group's (train config, seed, episodes, out, preset) jobs, batched in one process."""
    configs = [_job_config(name, preset) for name, _, _, _, preset in jobs]
    seeds = [j[1] for j in jobs]
    dirs = train_many(configs, seeds, [Path(j[3]) for j in jobs], episodes=[j[2] for j in jobs])
    return [str(d) for d in dirs]


def train_all(jobs: list[tuple], workers: int, meanwhile: Callable[[int], None] | None = None) -> list[Path]:
    """Train (train config, seed, episodes, out, preset) jobs; returns the run dirs in job order.

    The runs of one preset train together in one process with one batched update per step
    (:func:`invland_lib.learn.training.train_many`), the no-DR run among them, as its SAC
    settings are the same. The groups never depend on ``workers`` (a batch matches
    single-seed runs only to rounding, so another grouping would train other policies); they
    run ``workers`` at a time, each drawing its own progress bars. ``meanwhile(free)``, work
    that needs no trained policy, runs in this process as soon as a group has finished and
    ``free`` of the ``workers`` cores are idle (after training with one worker).
    """
    groups: dict[str, list[tuple]] = {}
    for job in jobs:
        groups.setdefault(job[4], []).append(job)
    tasks = list(groups.values())
    workers = max(1, workers)
    if workers == 1 or len(tasks) == 1:
        results = [_train_group(t) for t in tasks]
        if meanwhile is not None:
            meanwhile(workers)
    else:
        with ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
            futures = [pool.submit(_train_group, t) for t in tasks]
            if meanwhile is not None:
                pending = set(futures)
                while len(pending) >= workers:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in done:
                        f.result()  # a failed group stops the pipeline here
                meanwhile(workers - len(pending))
            results = [f.result() for f in futures]
    done_dirs = {out: Path(d) for task, dirs in zip(tasks, results) for out, d in zip((j[3] for j in task), dirs)}
    return [done_dirs[job[3]] for job in jobs]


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
    """The seed with the highest final mean reward (the paper deployed one policy; the rule is
    :data:`invland_lib.learn.pretrained.CHOSEN_BY`)."""
    return best_run(run_dirs) / "policy.zip"


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _stamp_parts(src: Path, params: dict[str, Any], inputs: list[Path]) -> dict[str, Any]:
    """What a notebook run depends on: its file, the whole library's code digest (configs,
    templates and facts included), its parameters and the hashes of its input files."""
    return json.loads(
        json.dumps(
            {
                "notebook_sha256": sha256_file(src),
                "code_digest": code_digest(),
                "params": {k: v for k, v in params.items() if k not in NOT_IN_KEY},
                "inputs": {_rel(p): sha256_file(p) if Path(p).is_file() else None for p in inputs},
            },
            default=str,
        )
    )


def notebook_decision(name: str, params: dict[str, Any], reports_dir: Path, inputs: list[Path], plan: Plan):
    """Whether notebooks/<name>.ipynb must run again, and why: (action, reason, parts)."""
    src = REPO / "notebooks" / f"{name}.ipynb"
    html = reports_dir / f"{name}.html"
    stamp = reports_dir / f".{name}.inputs.json"
    parts = _stamp_parts(src, params, inputs)
    if not html.exists():
        return "run", f"no {html.name} yet", parts
    pending = plan.changed_input(inputs)
    if pending:
        return "rerun", pending, parts
    if not stamp.exists():
        return "rerun", "no input stamp", parts
    try:
        stored = json.loads(stamp.read_text()).get("parts")
    except ValueError:
        stored = None
    if stored is None:
        return "rerun", "stamp without a code digest (made by an older pipeline)", parts
    if stored != parts:
        return "rerun", describe_change(stored, parts), parts
    return "reuse", f"notebook, parameters, inputs and code digest {parts['code_digest']} unchanged", parts


class SideLane:
    """Work that runs beside the main line of steps, on one thread.

    The notebooks of ``SIDE_NOTEBOOKS`` and the HTML rendering of every notebook go here, each
    as soon as its inputs exist, while the main line sweeps and runs the fidelity notebook.
    Each task runs in subprocesses of its own (a kernel, its pool, nbconvert), so the two lines
    share the cores: what one leaves idle (kernel starts, plotting, the last jobs of a pool) the
    other takes. No result depends on it: every job is seeded from its own arguments. With one
    worker everything runs inline, in the order of the calls. :meth:`wait` re-raises the first failure.
    """

    def __init__(self, workers: int):
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="side") if workers > 1 else None
        self._futures: list[Future] = []

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Run ``fn(*args)`` on the lane (at once, inline, with one worker); its future."""
        if self._pool is None:
            done: Future = Future()
            done.set_result(fn(*args))
            return done
        future = self._pool.submit(fn, *args)
        self._futures.append(future)
        return future

    def wait(self) -> None:
        """Block until every task submitted so far has finished."""
        futures, self._futures = self._futures, []
        for f in futures:
            f.result()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)


# The notebooks that run on the side lane (SideLane), beside the main line's sweeps and 09_fidelity.
SIDE_NOTEBOOKS = (
    "01_reward_convergence",
    "04_experiment_comparison",
    "06_policy_region",
    "08_robustness",
    "10_per_condition_baseline",
    "11_leg_designs",
)


def run_notebook(
    name: str,
    params: dict[str, Any],
    reports_dir: Path,
    inputs: list[Path],
    plan: Plan,
    side: SideLane | None = None,
) -> Path:
    """Execute notebooks/<name>.ipynb into reports/ and render HTML, unless nothing changed.

    The decision is taken here, on the inputs as they are now. With ``side``, a notebook of
    ``SIDE_NOTEBOOKS`` runs on it whole; any other runs here and leaves its HTML to it.
    """
    out_nb = reports_dir / f"{name}.ipynb"
    action, reason, parts = notebook_decision(name, params, reports_dir, inputs, plan)
    outputs = [REPO / "data" / _profiled(o, params["profile"]) for o in NOTEBOOK_OUTPUTS.get(name, [])]
    html = reports_dir / f"{name}.html"
    plan.add(f"notebook {name}", action, reason, outputs + [html])
    if plan.dry_run or action == "reuse":
        return html
    lane = side or SideLane(1)  # without a side lane, everything runs here, in order
    if name in SIDE_NOTEBOOKS:
        lane.submit(_execute_and_render, name, params, reports_dir, parts)
    else:
        lane.submit(_render, name, params, reports_dir, parts, _execute(name, params, out_nb))
    return html


def _execute(name: str, params: dict[str, Any], out_nb: Path) -> float:
    """Run the notebook with papermill; returns its wall time in seconds."""
    import papermill as pm

    t0 = time.perf_counter()
    pm.execute_notebook(
        str(REPO / "notebooks" / f"{name}.ipynb"),
        str(out_nb),
        parameters=params,
        cwd=str(REPO),  # papermill changes the process's directory: reproduce() already is in REPO
        progress_bar=False,
        kernel_name="python3",
        language="python",
    )
    return time.perf_counter() - t0


def _render(name: str, params: dict[str, Any], reports_dir: Path, parts: dict[str, Any], run_s: float) -> None:
    """The executed notebook to HTML, then its input stamp (only once the HTML exists)."""
    t0 = time.perf_counter()
    html = reports_dir / f"{name}.html"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "nbconvert",
            "--to",
            "html",
            "--log-level",
            "WARN",
            str(reports_dir / f"{name}.ipynb"),
            "--output",
            html.name,
            "--output-dir",
            str(reports_dir),
        ],
        check=True,
    )
    write_json_atomic(reports_dir / f".{name}.inputs.json", {"key": _digest(parts), "parts": parts, "params": params})
    print(f"    {name}: {run_s:.1f} s, and {time.perf_counter() - t0:.1f} s to render", flush=True)


def _execute_and_render(name: str, params: dict[str, Any], reports_dir: Path, parts: dict[str, Any]) -> None:
    _render(name, params, reports_dir, parts, _execute(name, params, reports_dir / f"{name}.ipynb"))


def _profiled(output: str, profile: str) -> str:
    stem, ext = output.rsplit(".", 1)
    return f"{stem}_{profile}.{ext}"


def landing_clip(figures: Path, plan: Plan) -> Path | None:
    """A slow-motion GIF of one scripted landing for the report (skipped without a GL backend).

    Remade when the code digest of the simulator layer changes (the clip is a scripted flight).
    """
    clip = figures / "landing.gif"
    stamp = figures / ".landing.inputs.json"
    key = {"code_digest": code_digest("sim")}
    stored = json.loads(stamp.read_text()) if stamp.exists() else None
    if clip.exists() and stored == key:
        plan.add("landing clip", "reuse", f"simulator code digest {key['code_digest']} unchanged")
        return clip
    reason = "no clip yet" if not clip.exists() else describe_change(stored or {}, key) or "no stamp"
    plan.add("landing clip", "run" if not clip.exists() else "rerun", reason, [clip])
    if plan.dry_run:
        return clip if clip.exists() else None
    try:
        from invland_lib.sim.render import RenderUnavailable, render_landing_clip, setup_gl

        setup_gl()
        out = render_landing_clip(
            clip, v_mps=2.5, phi_deg=60.0, tau_trigger_s=0.21, my_nmm=8.0, width=320, height=240, fps=20
        )
        write_json_atomic(stamp, key)
        return out
    except (RenderUnavailable, ImportError) as err:  # rendering is optional for the figures
        print(f"    no landing clip: {err}")
        return None


def _load_results():
    """scripts/results.py as a module (it is a script, not part of the library)."""
    spec = importlib.util.spec_from_file_location("invland_results", Path(__file__).resolve().parent / "results.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _grid(sweep: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The landing-rate grid of a profile: the paper's V and phi ranges (docs/reference.md §8.3)."""
    from invland_lib.analysis.evaluation import PAPER_PHI_GRID, PAPER_V_GRID

    v = np.round(np.linspace(float(PAPER_V_GRID[0]), float(PAPER_V_GRID[-1]), int(sweep["n_v"])), 3)
    phi = np.round(np.linspace(float(PAPER_PHI_GRID[0]), float(PAPER_PHI_GRID[-1]), int(sweep["n_phi"])), 3)
    return v, phi


def _stale_dir(run_dir: Path) -> Path:
    return run_dir.parent / ".stale" / run_dir.name


def step_training(
    cfg, prof: dict[str, Any], runs_dir: Path, workers: int, plan: Plan, meanwhile: Callable[[int], None]
) -> tuple[dict[str, list[Path]], Path]:
    """Train every seed under each preset and the no-DR policy; returns ({preset: seed run dirs},
    no-DR run dir). The ``paper`` preset's runs sit in ``runs_dir/seed_<k>``, another preset's in
    ``runs_dir/<preset>/seed_<k>``. ``meanwhile(workers)`` (steps that need no trained policy)
    runs once: on the cores training frees (:func:`train_all`), or after it when nothing trains."""
    no_dr = prof["no_dr"]
    jobs = []
    for preset in PRESET_ORDER:
        base = runs_dir if preset == cfg.preset else runs_dir / preset
        jobs += [(cfg.name, s, None, str(base / f"seed_{s}"), preset) for s in cfg.seeds]
    jobs.append(("no_dr", int(no_dr["seed"]), int(no_dr["episodes"]), str(runs_dir / "no_dr"), cfg.preset))
    stale = []
    for name, seed, episodes, out, preset in jobs:
        run = TrainingRun(_job_config(name, preset), seed, out, episodes=episodes, progress=False)
        action, reason = run.status()
        if action == "stale":
            action = "rerun"
            stale.append(Path(out))
        plan.add(f"train {Path(out).relative_to(runs_dir)}", action, reason, [run.log_path, run.policy_path])
    dirs = [Path(j[3]) for j in jobs]
    if not plan.dry_run:
        for out in stale:  # made by another config or other code: kept aside, then trained anew
            target = _stale_dir(out)
            if target.exists():
                shutil.rmtree(target)
            target.parent.mkdir(parents=True, exist_ok=True)
            out.rename(target)
            print(f"    moved {_rel(out)} to {_rel(target)}")
        if any(d.step.startswith("train ") and d.action != "reuse" for d in plan.decisions):
            dirs = train_all(jobs, workers, meanwhile)
            meanwhile = None
    if meanwhile is not None:
        meanwhile(workers)
    by_preset: dict[str, list[Path]] = {}
    for job, d in zip(jobs[:-1], dirs[:-1]):
        by_preset.setdefault(job[4], []).append(d)
    return by_preset, dirs[-1]


def step_baselines(path: Path, episodes: int, plan: Plan) -> Path:
    """Mean reward of the scripted and random policies, cached in ``path`` with provenance."""
    inputs = {"episodes": episodes, "seed": 0, "code_digest": code_digest("analysis")}
    stored = None
    if path.exists():
        try:
            stored = json.loads(path.read_text())
        except ValueError:
            stored = None
    old = stored.get("inputs") if isinstance(stored, dict) else None
    if old == inputs and isinstance(stored.get("rewards"), dict):
        plan.add("baselines", "reuse", f"same episodes and code digest {inputs['code_digest']}")
        return path
    reason = "no baselines yet" if stored is None else describe_change(old or {}, inputs)
    plan.add("baselines", "run" if stored is None else "rerun", reason, [path])
    if not plan.dry_run:
        rewards = baseline_rewards(episodes, seed=inputs["seed"])
        prov = provenance(inputs, [inputs["seed"]], kind="baseline_rewards")
        write_json_atomic(path, {"inputs": inputs, "rewards": rewards, "provenance": prov})
    return path


def step_sweep(
    step: str,
    policy: str | Path,
    sweep: dict[str, Any],
    rates: Path,
    trials: Path,
    workers: int,
    plan: Plan,
    execute: bool = True,
    preset: str = "paper",
) -> None:
    """A landing-rate sweep of ``policy`` over the profile's grid under ``preset`` (reused when unchanged).

    ``execute=False`` only records the decision (for a sweep a notebook makes).
    """
    from invland_lib.analysis.evaluation import sweep_inputs, sweep_status, sweep_tables

    v, phi = _grid(sweep)
    pending = plan.changed_input([Path(policy)]) if Path(policy).suffix == ".zip" else ""
    exists = rates.exists() and trials.exists()
    if pending:
        plan.add(step, "rerun" if exists else "run", pending if exists else f"no {rates.name} yet", [rates, trials])
        reusable = False
    else:
        if Path(policy).suffix == ".zip" and not Path(policy).is_file():
            plan.add(step, "run", f"{_rel(policy)} does not exist yet", [rates, trials])
            return
        inputs = sweep_inputs(str(policy), v, phi, int(sweep["trials"]), int(sweep["seed"]), preset=preset)
        reusable, reason = sweep_status(inputs, rates, trials)
        plan.add(step, "reuse" if reusable else ("rerun" if exists else "run"), reason, [rates, trials])
    if plan.dry_run or reusable or not execute:
        return
    sweep_tables(
        str(policy),
        v,
        phi,
        int(sweep["trials"]),
        int(sweep["seed"]),
        rates,
        trials,
        workers=workers,
        progress=True,
        preset=preset,
        profile=rates.stem.rsplit("_", 1)[-1],
        step=step,
    )


def step_convergence(run_dirs: list[Path], path: Path, profile: str, plan: Plan) -> Path:
    """The reward-convergence table (what notebook 01 writes for the paper preset) of ``run_dirs``."""
    logs = [r / "episodes.parquet" for r in run_dirs]
    reason = plan.changed_input(logs)
    if not reason and path.exists():
        stored = (read_parquet_provenance(path) or {}).get("config", {})
        if stored.get("logs_sha256") == [sha256_file(p) if p.exists() else None for p in logs]:
            plan.add(f"convergence {path.stem}", "reuse", "same training logs")
            return path
    plan.add(f"convergence {path.stem}", "run", reason or "new or changed training logs", [path])
    if not plan.dry_run:
        from invland_lib.analysis.tables import reward_convergence_table

        table = reward_convergence_table(pd.concat([read_log(r) for r in run_dirs], ignore_index=True))
        inputs = {"runs": [_rel(r) for r in run_dirs], "logs_sha256": [sha256_file(p) for p in logs]}
        seeds = [int(s) for s in table["seed"].dropna()]
        write_parquet_atomic(table, path, provenance(inputs, seeds, profile=profile, kind="reward_convergence"))
    return path


def step_summary(results, data: Path, profile: str, plan: Plan) -> Path:
    """The small summary table README's results block is made from (scripts/results.py)."""
    path = data / f"summary_{profile}.parquet"
    key = results.summary_key(data, profile)
    pending = plan.changed_input(results.summary_inputs(data, profile))
    stored = None
    if path.exists():
        from invland_lib.provenance import read_parquet_provenance

        stored = (read_parquet_provenance(path) or {}).get("config")
    if not path.exists():
        plan.add("summary", "run", f"no {path.name} yet", [path])
    elif pending:
        plan.add("summary", "rerun", pending, [path])
    elif stored == key:
        plan.add("summary", "reuse", "its input tables and scripts/results.py are unchanged")
        return path
    else:
        plan.add("summary", "rerun", describe_change(stored or {}, key), [path])
    if not plan.dry_run:
        results.write_summary(data, profile)
    return path


def derived_key(inputs: list[Path]) -> dict[str, Any]:
    """What a table made from other tables depends on: their hashes and the analysis code digest."""
    return {"inputs": {_rel(p): sha256_file(p) for p in inputs}, "code_digest": code_digest("analysis")}


def step_derived(
    step: str,
    path: Path,
    inputs: list[Path],
    build: Callable[[], tuple[pd.DataFrame, list[int] | None]],
    plan: Plan,
    profile: str,
    kind: str,
) -> Path | None:
    """``path``, a table made by ``build()`` (which returns it and its seeds) from ``inputs``.

    Skipped while an input is missing and no earlier step writes it; reused while the inputs and
    the analysis code are unchanged (:func:`derived_key`, the table's provenance config)."""
    pending = plan.changed_input(inputs)
    absent = [p for p in inputs if not p.is_file() and str(p.resolve()) not in plan.changing]
    if absent:
        print(f"  {step}: skipped (no {_rel(absent[0])}, and no step writes it)", flush=True)
        return None
    stored = (read_parquet_provenance(path) or {}).get("config") if path.exists() else None
    if not path.exists():
        plan.add(step, "run", f"no {path.name} yet", [path])
    elif pending:
        plan.add(step, "rerun", pending, [path])
    else:
        key = derived_key(inputs)
        if stored == key:
            plan.add(step, "reuse", f"its input tables and code digest {key['code_digest']} are unchanged")
            return path
        plan.add(step, "rerun", describe_change(stored or {}, key) or "no stored key", [path])
    if plan.dry_run:
        return path
    table, seeds = build()
    return write_parquet_atomic(table, path, provenance(derived_key(inputs), seeds, profile=profile, kind=kind))


def seed_trends_path(data: Path, profile: str) -> Path:
    return data / f"seed_trends_{profile}.parquet"


def step_seed_sweeps(
    by_preset: dict[str, list[Path]],
    chosen: dict[str, Path],
    main_tables: dict[str, tuple[Path, Path]],
    runs_dir: Path,
    sweep: dict[str, Any],
    workers: int,
    plan: Plan,
) -> list[tuple[str, int, bool, Path, Path]]:
    """Sweep every trained run's policy under the preset it was trained in, as the chosen one's
    (its rates and trials tables are ``main_tables[preset]``; the others' go to
    ``<run dir>/landing_rates.parquet`` and ``landing_trials.parquet``). Returns
    ``(preset, seed, chosen, rates path, trials path)`` per run."""
    entries = []
    for preset in PRESET_ORDER:
        for run_dir in by_preset[preset]:
            seed = int(run_dir.name.removeprefix("seed_"))
            policy = run_dir / "policy.zip"
            if policy.resolve() == Path(chosen[preset]).resolve():
                entries.append((preset, seed, True, *main_tables[preset]))
                continue
            rates, trials = run_dir / "landing_rates.parquet", run_dir / "landing_trials.parquet"
            step_sweep(
                f"sweep {run_dir.relative_to(runs_dir)}", policy, sweep, rates, trials, workers, plan, preset=preset
            )
            entries.append((preset, seed, False, rates, trials))
    return entries


def step_seed_trends(
    entries: list[tuple[str, int, bool, Path, Path]], data: Path, profile: str, plan: Plan
) -> Path | None:
    """``data/seed_trends_<profile>.parquet``: the target trends of every trained run
    (:func:`invland_lib.analysis.fidelity.seed_trends`), with its sweep's tables
    (``rates_path``, ``trials_path``, relative to the repository) for the claims per seed."""

    def build() -> tuple[pd.DataFrame, list[int]]:
        from invland_lib.analysis.fidelity import seed_trends

        runs = [(preset, seed, chosen, pd.read_parquet(rates)) for preset, seed, chosen, rates, _ in entries]
        table = seed_trends(runs).assign(
            rates_path=[_rel(e[3]) for e in entries], trials_path=[_rel(e[4]) for e in entries]
        )
        return table, sorted({e[1] for e in entries})

    inputs = [p for e in entries for p in e[3:]]
    return step_derived("seed trends", seed_trends_path(data, profile), inputs, build, plan, profile, "seed_trends")


def fidelity_inputs(data: Path, profile: str, plan: Plan | None = None) -> list[Path]:
    """The tables the fidelity table is made from: the ablation's factor effects (notebook
    09_fidelity), the authors_gazebo sweep of the policy trained under it, and the trends over
    training seeds when there are any (on disk, or written by an earlier step of ``plan``)."""
    inputs = [data / f"ablation_effects_{profile}.parquet", data / f"landing_rates_authors_gazebo_{profile}.parquet"]
    seeds = seed_trends_path(data, profile)
    if seeds.is_file() or (plan is not None and str(seeds.resolve()) in plan.changing):
        inputs.append(seeds)
    return inputs


def step_fidelity(data: Path, profile: str, plan: Plan) -> Path | None:
    """``data/fidelity_<profile>.parquet``: each target trend under authors_gazebo, met or not and
    why, with its spread over training seeds (:func:`invland_lib.analysis.fidelity.fidelity_table`)."""
    inputs = fidelity_inputs(data, profile, plan)

    def build() -> tuple[pd.DataFrame, list[int] | None]:
        from invland_lib.analysis.fidelity import fidelity_table, run_summary

        effects_path, rates_path, *seeds_path = inputs
        seeds = pd.read_parquet(seeds_path[0]) if seeds_path else None
        table = fidelity_table(run_summary(pd.read_parquet(rates_path)), pd.read_parquet(effects_path), seeds)
        return table, (read_parquet_provenance(rates_path) or {}).get("seeds")

    return step_derived("fidelity", data / f"fidelity_{profile}.parquet", inputs, build, plan, profile, "fidelity")


def reproduce(profile: str, workers: int | None = None, dry_run: bool = False) -> Path | list[Decision]:
    """Run the pipeline for ``profile``; with ``dry_run``, only say what would run and why."""
    workers = workers or os.cpu_count() or 1
    side = SideLane(1 if dry_run else workers)
    cwd = os.getcwd()
    os.chdir(REPO)  # papermill changes directory around each notebook: from here it never moves
    try:
        return _reproduce(profile, workers, dry_run, side)
    finally:
        side.close()
        os.chdir(cwd)


def _reproduce(profile: str, workers: int, dry_run: bool, side: SideLane) -> Path | list[Decision]:
    prof = load_profile(profile)
    data, figures, reports = REPO / "data", REPO / "figures", REPO / "reports"
    if not dry_run:
        for d in (data, figures, reports):
            d.mkdir(parents=True, exist_ok=True)
    plan = Plan(dry_run=dry_run)
    if dry_run:
        print(f"dry run of profile {profile!r}: nothing is run or written")
    runs_dir = data / "runs" / profile
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    cfg = load_config(prof["train_config"])
    results = _load_results()

    print(
        f"[1/6] training {len(cfg.seeds)} seeds of '{cfg.name}' under each of {', '.join(PRESET_ORDER)}"
        " (+ 1 without domain randomization)"
    )
    sweep = prof["sweep"]
    baselines_path = data / f"baselines_{profile}.json"

    def independent(free: int) -> None:
        """The steps that need no trained policy, on the ``free`` cores."""
        print(f"[2/6] baselines, and the scripted baseline's landing-rate map ({free} of {workers} workers)")
        step_baselines(baselines_path, int(prof["baseline_episodes"]), plan)
        t_sweep = time.perf_counter()
        step_sweep(
            "sweep scripted",
            "scripted",
            sweep,
            data / f"landing_rates_scripted_{profile}.parquet",
            data / f"landing_trials_scripted_{profile}.parquet",
            free,
            plan,
        )
        timings["scripted_sweep_s"] = time.perf_counter() - t_sweep

    t0 = time.perf_counter()
    by_preset, no_dr_dir = step_training(cfg, prof, runs_dir, workers, plan, independent)
    run_dirs, authors_dirs = by_preset["paper"], by_preset["authors_gazebo"]
    timings["train_s"] = time.perf_counter() - t0  # with step 2 where it ran beside training

    print("[3/6] choosing the policy to evaluate, per preset")
    chosen = {}
    for preset, dirs in (("paper", run_dirs), ("authors_gazebo", authors_dirs)):
        names = {f"train {d.relative_to(runs_dir)}" for d in dirs}
        retrained = sorted(d.step for d in plan.decisions if d.step in names and d.action != "reuse")
        if dry_run and retrained:
            chosen[preset] = dirs[0] / "policy.zip"
            print(f"  {preset}: chosen after training ({', '.join(retrained)} will train)")
            for r in dirs:  # whichever seed wins, its policy is new
                plan.changing[str((r / "policy.zip").resolve())] = "training"
        else:
            chosen[preset] = best_policy(dirs)
            print(f"  {preset}: {_rel(chosen[preset])} (highest mean reward over its last 500 episodes)")
    policy, policy_authors = chosen["paper"], chosen["authors_gazebo"]

    print("[4/6] the trained policies' landing-rate maps, per preset and seed (and beside them, the notebooks")
    print("      that need no map of this run)")
    # Every other seed's map starts now on the side lane (SideLane), and after it the notebooks
    # that need no sweep of this run; the main line sweeps the chosen authors_gazebo policy.
    authors_rates = data / f"landing_rates_authors_gazebo_{profile}.parquet"
    authors_trials = data / f"landing_trials_authors_gazebo_{profile}.parquet"
    rates_path = data / f"landing_rates_{profile}.parquet"  # notebook 03_landing_rates sweeps the chosen one
    main_tables = {
        "paper": (rates_path, data / f"landing_trials_{profile}.parquet"),
        "authors_gazebo": (authors_rates, authors_trials),
    }

    def seed_sweeps() -> list[tuple[str, int, bool, Path, Path]]:
        t = time.perf_counter()
        runs = step_seed_sweeps(by_preset, chosen, main_tables, runs_dir, sweep, workers, plan)
        timings["seed_sweeps_s"] = time.perf_counter() - t
        return runs

    seed_sweeps_done = side.submit(seed_sweeps)
    common = {"profile": profile, "data_dir": str(data), "figures_dir": str(figures)}
    run_notebook(
        "01_reward_convergence",
        {**common, "runs_dir": str(runs_dir), "baselines_json": str(baselines_path)},
        reports,
        [r / "episodes.parquet" for r in run_dirs] + [baselines_path],
        plan,
        side,
    )
    run_notebook("06_policy_region", {**common, "policy": str(policy)}, reports, [policy], plan, side)
    legs_results = REPO / prof["legs"]["results"]
    run_notebook(
        "11_leg_designs",
        {**common, "results": str(legs_results)},
        reports,
        [legs_results, legs_results.with_name("sweep_rates.parquet")],
        plan,
        side,
    )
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
        plan,
        side,
    )

    # The authors_gazebo policy under its own preset (sampled actions, tau0 = 0.5 s; both landing
    # classes in the tables), and its training curves in the claims' terms.
    t0 = time.perf_counter()
    step_sweep(
        "sweep authors_gazebo",
        policy_authors,
        sweep,
        authors_rates,
        authors_trials,
        workers,
        plan,
        preset="authors_gazebo",
    )
    timings["authors_sweep_s"] = time.perf_counter() - t0
    step_convergence(authors_dirs, data / f"reward_convergence_authors_gazebo_{profile}.parquet", profile, plan)

    print("[5/6] notebooks")
    v, phi = _grid(sweep)
    t0 = t1 = time.perf_counter()
    # The learned policy's sweep runs inside 03_landing_rates (sweep_tables, same reuse rule).
    learned = [data / _profiled(name, profile) for name in SWEEP_OUTPUTS]
    step_sweep("sweep learned (in 03_landing_rates)", policy, sweep, *learned, workers, plan, execute=False)
    run_notebook(
        "03_landing_rates",
        {
            **common,
            "policy": str(policy),
            "v_min": float(v[0]),
            "v_max": float(v[-1]),
            "n_v": int(sweep["n_v"]),
            "phi_min": float(phi[0]),
            "phi_max": float(phi[-1]),
            "n_phi": int(sweep["n_phi"]),
            "trials": sweep["trials"],
            "seed": sweep["seed"],
            "workers": workers,
            "compare_rates": str(authors_rates),
            "compare_label": "authors_gazebo",
        },
        reports,
        [policy, authors_rates],
        plan,
        side,
    )
    timings["landing_rates_s"] = time.perf_counter() - t1
    run_notebook(
        "04_experiment_comparison",
        {**common, "rates_path": str(rates_path), "trials_csv": "", "policy": str(policy)},
        reports,
        [rates_path, policy],
        plan,
        side,
    )
    pc = prof["per_condition"]
    pc_results = str(REPO / pc["results"]) if pc["results"] else ""
    run_notebook(
        "10_per_condition_baseline",
        {
            **common,
            "results": pc_results,
            "n_v": int(pc["n_v"]),
            "n_phi": int(pc["n_phi"]),
            "runs": [int(r) for r in pc["runs"]],
            "eval_landings": int(pc["eval_landings"]),
            "max_episodes": int(pc["max_episodes"]),
            "workers": workers,
            "runs_dir": str(runs_dir),
            "sac_rates": str(rates_path),
        },
        reports,
        [r / "episodes.parquet" for r in run_dirs] + [rates_path] + ([Path(pc_results)] if pc_results else []),
        plan,
        side,
    )
    seeds_path = step_seed_trends(seed_sweeps_done.result(), data, profile, plan)
    ablation = prof["ablation"]
    # Run (b) of the ablation: the policy trained under authors_gazebo (step 1 trains it).
    run_notebook(
        "09_fidelity",
        {
            **common,
            "policy": str(policy),
            "policy_authors": str(policy_authors),
            "n_v": int(ablation["n_v"]),
            "n_phi": int(ablation["n_phi"]),
            "trials": int(ablation["trials"]),
            "seed": int(ablation["seed"]),
            "workers": workers,
            "seed_trends": str(seeds_path) if seeds_path is not None else "",
            "trials_authors": str(authors_trials),
        },
        reports,
        [policy, policy_authors, authors_trials] + ([seeds_path] if seeds_path is not None else []),
        plan,
        side,
    )
    # The claims are measured from the tables the notebooks above wrote (not from its own output).
    side.wait()  # the side lane's tables are inputs too
    claim_inputs = [data / f"{name}_{profile}.parquet" for name in CLAIM_INPUTS]
    claim_inputs += [data / f"{name}_authors_gazebo_{profile}.parquet" for name in CLAIM_INPUTS]
    claim_inputs = [p for p in claim_inputs if p.exists() or str(p.resolve()) in plan.changing]
    if seeds_path is not None:  # and, through it, every seed's sweep tables
        claim_inputs.append(seeds_path)
    run_notebook(
        "07_summary",
        {
            **common,
            "measured_json": "",
            "presets": list(PRESET_ORDER),
            "seed_trends": str(seeds_path) if seeds_path is not None else "",
        },
        reports,
        claim_inputs,
        plan,
        side,
    )
    side.wait()
    timings["notebooks_s"] = time.perf_counter() - t0

    print("[6/6] summary table, fidelity table, landing clip, reports/index.html, README results block")
    # Wall times are kept from the last run that did some work (one that reused everything says nothing).
    timings_path = data / f"reproduce_timings_{profile}.json"
    if any(d.action not in ("reuse", "always") for d in plan.decisions):
        plan.changing.setdefault(str(timings_path.resolve()), "reproduce")
        if not dry_run:
            timings["total_s"] = time.perf_counter() - t_all
            timings["steps"] = len(plan.decisions)
            timings["steps_run"] = sum(d.action not in ("reuse", "always") for d in plan.decisions)
            timings["train_steps_run"] = sum(
                d.step.startswith("train ") and d.action != "reuse" for d in plan.decisions
            )
            prov = provenance(cfg.to_dict(), cfg.seeds, profile=profile, pipeline=prof, kind="reproduce_timings")
            write_json_atomic(timings_path, {"timings": timings, "provenance": prov})
    step_summary(results, data, profile, plan)
    fidelity_path = step_fidelity(data, profile, plan)
    clip = landing_clip(figures, plan)
    plan.add("reports/index.html", "always", "links, figures, claims and fidelity of this run")
    plan.add("README results block", "always", f"regenerated by scripts/results.py from data/*_{profile}.parquet")
    if dry_run:
        return plan.decisions

    from invland_lib.analysis.report import write_index

    claims_df = pd.read_parquet(data / f"claims_{profile}.parquet")
    timings["total_s"] = time.perf_counter() - t_all
    prov = provenance(cfg.to_dict(), cfg.seeds, profile=profile, pipeline=prof, timings=timings)
    figs = sorted(figures.glob(f"*_{profile}.png")) + ([clip] if clip else [])
    fidelity_df = pd.read_parquet(fidelity_path) if fidelity_path is not None else None
    approach_path = data / f"approach_offsets_{profile}.parquet"  # notebook 09_fidelity writes it
    approach_df = pd.read_parquet(approach_path) if approach_path.exists() else None
    seeds_df = pd.read_parquet(seeds_path) if seeds_path is not None and seeds_path.exists() else None
    whatif_path = data / f"fidelity_whatif_{profile}.parquet"  # notebook 09_fidelity writes it
    whatif_df = pd.read_parquet(whatif_path) if whatif_path.exists() else None
    index = write_index(
        reports,
        [(title, f"{stem}.html", desc) for stem, title, desc in NOTEBOOKS],
        claims_df,
        prov,
        figs,
        fidelity_df=fidelity_df,
        approach_df=approach_df,
        seeds_df=seeds_df,
        whatif_df=whatif_df,
    )
    results.write_readme_block(REPO / "README.md", data, profile)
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
    parser.add_argument(
        "--dry-run", action="store_true", help="list each step, whether it would run or be reused, and why"
    )
    args = parser.parse_args(argv)
    reproduce(args.profile, workers=args.workers, dry_run=args.dry_run)
    return 0


if __name__ == "__main__":
    sys.exit(main())
