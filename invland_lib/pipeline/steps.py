"""The steps of ``make reproduce``, one function each, called by the Snakemake workflow (``workflow/``).

The workflow (``workflow/Snakefile``, ``workflow/rules/*.smk``) names each step's inputs, outputs
and parameters and decides what reruns; this module does the work of one step and knows nothing
of the others. Every step is also a command, ``python -m invland_lib.pipeline.steps STEP
--profile P ...``, which is how the rules run them (one process per step, so that steps run side
by side on the cores Snakemake hands out). A rule's ``code`` parameter is
:func:`step_digest` of its step: an edit to a module reruns the steps that import it, and no other.

Where each step's results go (``P`` is the profile, ``data/runs/P`` its run directory):

- ``train``: every seed of the profile's train config under one preset (and, for the profile's own
  preset, the same seeds without domain randomization, ``data/runs/P/no_dr/seed_<k>``), batched in one process
  (:func:`invland_lib.learn.training.train_many`: finished runs are reused, interrupted ones
  resume from their checkpoint, a run made by another config or other code is moved to
  ``.stale/`` and redone); ``data/runs/P/<preset>.trained.json`` lists the runs;
- ``choose``: the seed with the best final training reward (the paper deployed one policy),
  ``data/runs/P/<preset>.chosen.json``;
- ``baselines``, ``sweep``, ``convergence``, ``seed-sweeps``, ``seed-trends``, ``fidelity``,
  ``surfaces``, ``clip``, ``notebook``, ``timings``, ``index``: see each function.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.pipeline.profiles import load_profile, profile_names
from invland_lib.provenance import (
    function_digest,
    module_digest,
    notebook_modules,
    provenance,
    read_parquet_provenance,
    sha256_file,
    write_json_atomic,
    write_parquet_atomic,
)

# Every pipeline trains and sweeps under both presets (invland_lib.envs.presets); "paper" is the
# default and its tables keep the plain names (landing_rates_<profile>.parquet), the other's carry
# the preset (landing_rates_authors_gazebo_<profile>.parquet).
PRESET_ORDER = ("paper", "authors_gazebo")

# (stem, title, description), in the order they are listed in reports/<profile>/index.html.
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
    (
        "12_engines",
        "Physics engines: MuJoCo and ODE",
        "scripted flips and the authors_gazebo policy in MuJoCo, in ODE as the authors' Gazebo world ran it, "
        "and in MuJoCo calibrated to ODE",
    ),
    (
        "13_surfaces",
        "Surfaces from wall to ceiling, and legs by search",
        "landing-rate maps at 90, 135 and 180 deg for a policy trained over 90-180 deg and for the ceiling-only "
        "policy, the learned trigger against the surface angle, and searched landing gears against the six presets",
    ),
    ("07_summary", "Claims summary", "each published claim against what this reproduction measured"),
]

# What each step of the notebooks' tables writes into data/ (as <stem>_<profile>.<ext>): the outputs
# of its rule (workflow/rules/tables.smk). No notebook writes a table: each reads these and draws.
STEP_OUTPUTS = {
    "convergence": ["reward_convergence.parquet"],  # of the paper preset; authors_gazebo's beside it
    "experiment-comparison": ["experiment_comparison.parquet"],
    "twin": ["twin_trials.csv", "twin_comparison.parquet", "twin_latency.parquet"],
    "policy-region": ["policy_region.parquet", "policy_region_trajectories.parquet"],
    "robustness": ["robustness.parquet", "robustness_trials.parquet", "robustness_effects.parquet"],
    "per-condition": ["per_condition.parquet", "efficiency.parquet"],
    "leg-designs": ["leg_designs.parquet"],
    "ablation": [
        "ablation.parquet",
        "ablation_trends.parquet",
        "ablation_effects.parquet",
        "ablation_sensitivity.parquet",
        "reach_limit.parquet",
    ],
    "approach-offsets": ["approach_offsets.parquet"],
    "landing-classes": ["landing_classes.parquet"],
    "claims": ["claims.parquet", "claims_authors_gazebo.parquet", "seed_cells.parquet"],
    # its trial tables are caches it reuses while their inputs hold (engines.runs_table), not outputs
    "engines": ["engines_summary.parquet", "engines_traces.parquet", "engines_events.parquet"],
}
# The tables of STEP_OUTPUTS each notebook reads (its rule's inputs, beside the sweeps' and runs').
NOTEBOOK_TABLES = {
    "01_reward_convergence": ["reward_convergence.parquet"],
    "03_landing_rates": [],
    "04_experiment_comparison": STEP_OUTPUTS["experiment-comparison"] + STEP_OUTPUTS["twin"],
    "06_policy_region": STEP_OUTPUTS["policy-region"],
    "08_robustness": ["robustness.parquet", "robustness_effects.parquet"],  # not the per-approach record
    "10_per_condition_baseline": STEP_OUTPUTS["per-condition"],
    "11_leg_designs": STEP_OUTPUTS["leg-designs"],
    "09_fidelity": STEP_OUTPUTS["ablation"] + STEP_OUTPUTS["approach-offsets"] + STEP_OUTPUTS["landing-classes"],
    "07_summary": STEP_OUTPUTS["claims"],
    "12_engines": STEP_OUTPUTS["engines"],
    "13_surfaces": [],  # it reads the surfaces rule's table and the leg search's results
}
# The tables invland_lib.report.summary.measure_from_data reads for the claims (07_summary).
CLAIM_INPUTS = [
    "reward_convergence",
    "landing_rates",
    "landing_trials",
    "experiment_comparison",
    "policy_region",
    "efficiency",
]


def profiled(name: str, profile: str, preset: str = "paper") -> str:
    """``landing_rates.parquet`` -> ``landing_rates_<profile>.parquet`` (``_<preset>_<profile>``
    for a preset other than paper)."""
    stem, ext = name.rsplit(".", 1)
    tag = profile if preset == "paper" else f"{preset}_{profile}"
    return f"{stem}_{tag}.{ext}"


def runs_dir(profile: str, data: str | os.PathLike[str] = "data") -> Path:
    return Path(data) / "runs" / profile


def reports_dir(profile: str, reports: str | os.PathLike[str] = "reports") -> Path:
    """``reports/<profile>``: each profile's rendered notebooks and index, so that a quick run never
    overwrites the paper run's reports."""
    return Path(reports) / profile


def run_dirs(profile: str, preset: str, data: str | os.PathLike[str] = "data") -> list[Path]:
    """The seed run directories of ``preset``: ``data/runs/P/seed_<k>``, another preset's in
    ``data/runs/P/<preset>/seed_<k>``."""
    from invland_lib.learn.training import load_config

    cfg = load_config(load_profile(profile)["train_config"])
    base = runs_dir(profile, data) if preset == cfg.preset else runs_dir(profile, data) / preset
    return [base / f"seed_{s}" for s in cfg.seeds]


def no_dr_runs(profile: str, data: str | os.PathLike[str] = "data") -> tuple[list[int], list[Path]]:
    """The seeds and run directories of the robustness study's arm without domain randomization,
    ``data/runs/P/no_dr/seed_<k>``: the profile's ``no_dr`` seeds, which must be the train config's
    (the DR arm's), so that the two arms differ in the randomization alone."""
    from invland_lib.learn.training import load_config

    prof = load_profile(profile)
    seeds, dr_seeds = prof["no_dr"]["seeds"], load_config(prof["train_config"]).seeds
    if not isinstance(seeds, list) or [int(s) for s in seeds] != list(dr_seeds):
        raise ValueError(
            f"profile {profile!r}: no_dr.seeds must be the seeds of train config {prof['train_config']!r} "
            f"(the arm with DR), {list(dr_seeds)}, got {seeds!r}"
        )
    return [int(s) for s in seeds], [runs_dir(profile, data) / "no_dr" / f"seed_{s}" for s in seeds]


def grid(sweep: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The landing-rate grid of a profile: the paper's V and phi ranges (docs/reference.md §8.3)."""
    from invland_lib.eval.sweep import PAPER_PHI_GRID, PAPER_V_GRID

    v = np.round(np.linspace(float(PAPER_V_GRID[0]), float(PAPER_V_GRID[-1]), int(sweep["n_v"])), 3)
    phi = np.round(np.linspace(float(PAPER_PHI_GRID[0]), float(PAPER_PHI_GRID[-1]), int(sweep["n_phi"])), 3)
    return v, phi


def _rel(path: str | os.PathLike[str]) -> str:
    """``path`` relative to the working directory (the repository, where the workflow runs)."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _read_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    return json.loads(Path(path).read_text())


# ------------------------------------------------------------------------------ training
def train(profile: str, preset: str, out: str | os.PathLike[str], data: str = "data") -> Path:
    """Train every seed of ``profile`` under ``preset`` in one batched process; list them in ``out``.

    The profile's own preset's group holds the runs without domain randomization too, as their SAC
    settings are the same (a batch matches single-seed runs only to rounding, so this grouping is
    part of what the policies are). A run made by another config or other code is moved to
    ``<runs>/.stale/`` first and trained anew.
    """
    from invland_lib.learn.training import TrainingRun, load_config, train_many

    prof = load_profile(profile)
    base_cfg = load_config(prof["train_config"])
    cfg = base_cfg if preset == base_cfg.preset else base_cfg.replace(preset=preset)
    dirs = run_dirs(profile, preset, data)
    configs, seeds, episodes = [cfg] * len(dirs), list(cfg.seeds), [None] * len(dirs)
    if preset == base_cfg.preset:  # the no-DR arm, one run per seed of the DR arm, in the same batch
        no_dr_seeds, no_dr_dirs = no_dr_runs(profile, data)
        dirs += no_dr_dirs
        configs += [load_config("no_dr")] * len(no_dr_seeds)
        seeds += no_dr_seeds
        episodes += [int(prof["no_dr"]["episodes"])] * len(no_dr_seeds)
    for c, s, d, n in zip(configs, seeds, dirs, episodes):
        action, reason = TrainingRun(c, s, d, episodes=n, progress=False).status()
        print(f"train {_rel(d)}: {action} ({reason})", flush=True)
        if action == "stale":  # made by another config or other code: kept aside, then trained anew
            target = d.parent / ".stale" / d.name
            if target.exists():
                shutil.rmtree(target)
            target.parent.mkdir(parents=True, exist_ok=True)
            d.rename(target)
    train_many(configs, seeds, dirs, episodes=episodes)
    runs = [
        {
            "seed": int(s),
            "dir": _rel(d),
            "no_dr": i >= len(cfg.seeds),
            "policy_sha256": sha256_file(d / "policy.zip"),
            "log_sha256": sha256_file(d / "episodes.parquet"),
        }
        for i, (s, d) in enumerate(zip(seeds, dirs))
    ]
    return write_json_atomic(out, {"profile": profile, "preset": preset, "runs": runs})


def trained_runs(manifest: str | os.PathLike[str], no_dr: bool = False) -> list[Path]:
    """The run directories a ``train`` manifest lists (the seeds with DR; with ``no_dr``, those without)."""
    return [Path(r["dir"]) for r in _read_json(manifest)["runs"] if r["no_dr"] == no_dr]


def choose(manifest: str | os.PathLike[str], out: str | os.PathLike[str]) -> Path:
    """The seed to evaluate (the paper deployed one policy): :data:`invland_lib.learn.pretrained.CHOSEN_BY`."""
    from invland_lib.learn.pretrained import CHOSEN_BY, best_run

    best = best_run(trained_runs(manifest))
    print(f"chosen: {best / 'policy.zip'} ({CHOSEN_BY})")
    return write_json_atomic(out, {"policy": str(best / "policy.zip"), "seed": int(best.name.removeprefix("seed_"))})


def chosen_policy(chosen: str | os.PathLike[str]) -> Path:
    return Path(_read_json(chosen)["policy"])


def chosen_spec(chosen: str | os.PathLike[str]) -> str:
    """The chosen policy as a :func:`invland_lib.learn.policies.make_policy` spec: its file's absolute
    path, or the record's spec as written when it names no file (``scripted``, ``pretrained:...``)."""
    path = chosen_policy(chosen)
    return str(path.resolve()) if path.is_file() else str(path)


#: The profile whose chosen policies the repository ships (invland_lib.learn.pretrained).
SHIPPING_PROFILE = "paper"


def ship(paper_chosen: str, authors_chosen: str, paper_manifest: str) -> list[Path]:
    """Ship the paper profile's chosen policies and one no-DR run (:mod:`invland_lib.learn.pretrained`):
    the ``paper`` and ``authors_gazebo`` choices, and the robustness study's run without domain
    randomization chosen among its seeds by the same rule, each with its training provenance."""
    from invland_lib.learn.pretrained import CHOSEN_BY_RULE, best_run, ship_policy

    no_dr = best_run(trained_runs(paper_manifest, no_dr=True))
    return [
        ship_policy(chosen_policy(paper_chosen).parent, "paper"),
        ship_policy(chosen_policy(authors_chosen).parent, "authors_gazebo"),
        ship_policy(
            no_dr,
            "no_dr",
            chosen_by=f"{CHOSEN_BY_RULE} among the paper profile's runs without domain randomization "
            "(the robustness study's other arm)",
        ),
    ]


# ------------------------------------------------------------------------------ baselines and sweeps
def baselines(profile: str, out: str | os.PathLike[str], seed: int = 0) -> Path:
    """Mean reward of the scripted and random baselines on the training distribution."""
    from invland_lib.envs.landing_env import InvertedLandingEnv
    from invland_lib.eval.sweep import run_episode
    from invland_lib.learn.policies import RandomPolicy, ScriptedPolicy

    episodes = int(load_profile(profile)["baseline_episodes"])
    env = InvertedLandingEnv()
    rewards = {}
    for policy in (ScriptedPolicy(), RandomPolicy()):
        got = [run_episode(env, policy, seed=seed * 100_000 + k)[0]["reward"] for k in range(episodes)]
        rewards[f"{policy.name} baseline"] = float(np.mean(got))
    inputs = {"episodes": episodes, "seed": seed}
    prov = provenance(inputs, [seed], kind="baseline_rewards")
    return write_json_atomic(out, {"inputs": inputs, "rewards": rewards, "provenance": prov})


def sweep(
    profile: str, policy: str, rates: str, trials: str, workers: int, preset: str = "paper", step: str = "sweep"
) -> None:
    """The landing-rate map of ``policy`` (a policy.zip, ``scripted``, or a ``.chosen.json``) over the
    profile's grid under ``preset`` (:func:`invland_lib.eval.sweep.sweep_tables`)."""
    from invland_lib.eval.sweep import sweep_tables

    if policy.endswith(".json"):
        policy = str(chosen_policy(policy).resolve())
    prof_sweep = load_profile(profile)["sweep"]
    v, phi = grid(prof_sweep)
    sweep_tables(
        policy,
        v,
        phi,
        int(prof_sweep["trials"]),
        int(prof_sweep["seed"]),
        rates,
        trials,
        workers=workers,
        progress=True,
        preset=preset,
        profile=profile,
        step=step,
    )


def convergence(manifest: str, out: str, profile: str) -> Path:
    """The reward-convergence table (what notebook 01 writes for the paper preset) of a preset's runs."""
    from invland_lib.learn.training import read_log
    from invland_lib.report.summary import reward_convergence_table

    dirs = trained_runs(manifest)
    table = reward_convergence_table(pd.concat([read_log(r) for r in dirs], ignore_index=True))
    inputs = {
        "runs": [_rel(r) for r in dirs],
        "logs_sha256": [sha256_file(r / "episodes.parquet") for r in dirs],
        # the train config the runs share (the README names it), from the first log's own provenance
        "training_config": (read_parquet_provenance(dirs[0] / "episodes.parquet") or {}).get("config"),
    }
    seeds = [int(s) for s in table["seed"].dropna()]
    return write_parquet_atomic(table, out, provenance(inputs, seeds, profile=profile, kind="reward_convergence"))


def seed_sweeps(
    profile: str, preset: str, manifest: str, chosen: str, main_rates: str, main_trials: str, out: str, workers: int
) -> Path:
    """Sweep every trained seed of ``preset`` but the chosen one (whose map is the preset's main
    table) into its run directory, as the chosen one's; ``out`` lists
    ``(preset, seed, chosen, rates path, trials path)`` per run."""
    pick = chosen_policy(chosen).resolve()
    entries = []
    for run_dir in trained_runs(manifest):
        seed = int(run_dir.name.removeprefix("seed_"))
        policy = run_dir / "policy.zip"
        if policy.resolve() == pick:
            entries.append([preset, seed, True, main_rates, main_trials])
            continue
        rates, trials = run_dir / "landing_rates.parquet", run_dir / "landing_trials.parquet"
        sweep(profile, str(policy.resolve()), str(rates), str(trials), workers, preset, f"sweep {_rel(run_dir)}")
        entries.append([preset, seed, False, _rel(rates), _rel(trials)])
    return write_json_atomic(out, {"entries": entries})


def derived_key(inputs: list[str | os.PathLike[str]]) -> dict[str, Any]:
    """What a table made from other tables records in its provenance: its inputs' hashes."""
    return {"inputs": {_rel(p): sha256_file(p) for p in inputs}}


def seed_trends(entry_lists: list[str], out: str, profile: str) -> Path:
    """``data/seed_trends_<profile>.parquet``: the target trends of every trained run
    (:func:`invland_lib.report.fidelity.seed_trends`), with its sweep's tables (``rates_path``,
    ``trials_path``, relative to the repository) for the claims per seed."""
    from invland_lib.report.fidelity import seed_trends as trends

    by_preset = {}
    for path in entry_lists:
        for e in _read_json(path)["entries"]:
            by_preset.setdefault(e[0], []).append(e)
    entries = [e for preset in PRESET_ORDER for e in by_preset.get(preset, [])]
    runs = [(preset, seed, chosen, pd.read_parquet(rates)) for preset, seed, chosen, rates, _ in entries]
    table = trends(runs).assign(rates_path=[_rel(e[3]) for e in entries], trials_path=[_rel(e[4]) for e in entries])
    inputs = [p for e in entries for p in e[3:]]
    prov = provenance(derived_key(inputs), sorted({e[1] for e in entries}), profile=profile, kind="seed_trends")
    return write_parquet_atomic(table, out, prov)


def fidelity(effects: str, rates: str, seeds: str, out: str, profile: str) -> Path:
    """``data/fidelity_<profile>.parquet``: each target trend under authors_gazebo, met or not and
    why, with its spread over training seeds (:func:`invland_lib.report.fidelity.fidelity_table`)."""
    from invland_lib.report.fidelity import fidelity_table, run_summary

    table = fidelity_table(run_summary(pd.read_parquet(rates)), pd.read_parquet(effects), pd.read_parquet(seeds))
    prov = provenance(
        derived_key([effects, rates, seeds]),
        (read_parquet_provenance(rates) or {}).get("seeds"),
        profile=profile,
        kind="fidelity",
    )
    return write_parquet_atomic(table, out, prov)


def surfaces(profile: str, out: str, workers: int) -> Path:
    """``data/surfaces_<profile>.parquet``: the surfaces policy and the ceiling-only one flown over
    the profile's coarse grid at each of its surface angles, per-cell rates with the mean trigger
    tau and My (:func:`invland_lib.experiments.surfaces.surface_rates`; notebook 13)."""
    from invland_lib.experiments.surfaces import SURFACE_POLICIES, surface_rates, surface_trials
    from invland_lib.learn.policies import policy_sha256

    sec = load_profile(profile)["surfaces"]
    v, phi = grid(sec)
    trials = surface_trials(
        SURFACE_POLICIES, sec["angles"], v, phi, int(sec["trials"]), int(sec["seed"]), workers=workers, progress=True
    )
    inputs = {**sec, "policies": {k: policy_sha256(p) for k, p in SURFACE_POLICIES.items()}}
    return write_parquet_atomic(
        surface_rates(trials), out, provenance(inputs, [int(sec["seed"])], profile=profile, kind="surfaces")
    )


def clip(out: str) -> Path | None:
    """A slow-motion GIF of one scripted landing for the report (an empty file without a GL backend,
    so that the workflow does not try again until the simulator changes)."""
    from invland_lib.sim.render import RenderUnavailable, render_landing_clip, setup_gl

    try:
        setup_gl()
        return render_landing_clip(
            out, v_mps=2.5, phi_deg=60.0, tau_trigger_s=0.21, my_nmm=8.0, width=320, height=240, fps=20
        )
    except (RenderUnavailable, ImportError) as err:  # rendering is optional for the figures
        print(f"no landing clip: {err}")
        Path(out).write_bytes(b"")
        return None


# ------------------------------------------------------------------------------ the notebooks' tables
# Each table a notebook draws is written by one of these steps (a rule each, workflow/rules/tables.smk);
# the notebooks only read them (docs/pipeline.md "Notebooks are views").

#: Notebook 06's panels and approaches (paper Fig. 6): ceiling distances (m), (V m/s, phi deg) of the
#: three trajectories (the paper's Fig. 4b trials), tau (s) and theta_x (1/s) ranges, the episode seed.
POLICY_REGION = {
    "d_ceil_values": [0.3, 0.5, 0.8],
    "conditions": [[2.25, 70.0], [2.75, 40.0], [2.50, 40.0]],
    "tau_range": [0.0, 0.5],
    "theta_x_range": [0.0, 15.0],
    "seed": 0,
}
#: The flip moment of notebook 09's scripted reach-limit runs (N mm, docs/reference.md §12).
REACH_MY_NMM = 7.8
#: The trained policy notebook 12 flies in each engine: the shipped authors_gazebo one (the paper profile
#: ships its choice first, rule ship), so that a fresh clone's committed trial tables are this step's.
ENGINES_POLICY = "pretrained:authors_gazebo"


def experiment_comparison(rates: str, out: str, profile: str, trials_csv: str = "") -> Path:
    """``data/experiment_comparison_<profile>.parquet``: the paper's real-flight trials (or a trial log,
    docs/trial_log_schema.md) on the nearest cell of the simulated map
    (:func:`invland_lib.eval.sweep.nearest_cell_rates`; notebook 04)."""
    from invland_lib.eval.sweep import nearest_cell_rates
    from invland_lib.hardware.trials import load_trials, paper_trials

    trials_df = load_trials(trials_csv) if trials_csv else paper_trials()
    inputs = {
        "rates_path": _rel(rates),
        "rates_sha256": sha256_file(rates),
        "trials": _rel(trials_csv) if trials_csv else "paper_trials()",
    }
    prov = provenance(inputs, None, profile=profile, kind="experiment_comparison")
    return write_parquet_atomic(nearest_cell_rates(pd.read_parquet(rates), trials_df), out, prov)


def twin(profile: str, chosen: str, rates: str, trials: str, comparison: str, latency: str, seed: int = 0) -> Path:
    """The chosen policy flown on the simulated hardware twin at each latency of the profile's ``twin``
    section (:func:`invland_lib.experiments.twin.latency_sweep`; notebook 04): ``trials`` (the default
    latency's trials, a trial-log CSV), ``comparison`` (per condition, twin against simulation) and
    ``latency`` (per latency, :func:`invland_lib.experiments.twin.latency_table`)."""
    from invland_lib.experiments.twin import TwinConfig, latency_sweep, latency_table, twin_per_condition, twin_vs_sim
    from invland_lib.hardware.trials import write_trials
    from invland_lib.learn.policies import SACPolicy

    sec = load_profile(profile)["twin"]
    policy = chosen_policy(chosen)
    rates_df = pd.read_parquet(rates)
    latencies_ms = [int(ms) for ms in sec["latencies_ms"]]
    n = int(sec["trials_per_condition"])
    # Every latency flies the same conditions with the same trial seeds; the default latency's trials
    # are the twin's trials, the sweep's table beside them.
    sweep_df = latency_sweep(SACPolicy.load(str(policy)), [ms / 1e3 for ms in latencies_ms], None, n, seed=seed)
    by_latency = latency_table(sweep_df, rates_df)
    default_s = TwinConfig().latency_s  # the smallest latency when the sweep leaves the default out
    shown_s = default_s if np.isclose(sweep_df["latency_s"], default_s).any() else float(sweep_df["latency_s"].min())
    shown = sweep_df[np.isclose(sweep_df["latency_s"], shown_s)].drop(columns="latency_s")
    matched, _ = twin_vs_sim(twin_per_condition(shown), rates_df)
    inputs = {
        "rates_path": _rel(rates),
        "rates_sha256": sha256_file(rates),
        "policy": _rel(policy),
        "policy_sha256": sha256_file(policy),
        "twin": TwinConfig().__dict__,
        "twin_latencies_ms": latencies_ms,
        "twin_latency_s_shown": shown_s,
        "trials_per_condition": n,
    }
    prov = provenance(inputs, [seed], profile=profile, kind="hardware_twin")
    write_trials(shown, trials, prov=prov)
    write_parquet_atomic(matched, comparison, prov)
    return write_parquet_atomic(by_latency, latency, prov)


def policy_region(profile: str, chosen: str, region: str, trajectories: str) -> Path:
    """Notebook 06's tables (paper Fig. 6): ``region``, the trigger head over (theta_x, tau) at each
    ceiling distance of :data:`POLICY_REGION` (:func:`invland_lib.experiments.policy_region.policy_region_grid`),
    and ``trajectories``, its approaches flown without domain randomization, every step recorded."""
    from invland_lib.envs.landing_env import InvertedLandingEnv
    from invland_lib.eval.sweep import run_episode
    from invland_lib.experiments.policy_region import policy_region_grid
    from invland_lib.hardware.trials import outcome
    from invland_lib.learn.policies import make_policy, policy_sha256

    spec = POLICY_REGION
    policy = chosen_spec(chosen)
    pol = make_policy(policy)  # deterministic: the mean action tanh(mu), as the firmware runs it
    env = InvertedLandingEnv(domain_randomization=False)
    frames = []
    for i, (v, phi) in enumerate(spec["conditions"]):
        info, traj = run_episode(env, pol, (float(v), float(phi)), seed=spec["seed"] + i, record=True)
        result = outcome(int(info["pads_attached"]), bool(info["body_contact"]))
        label = f"{v:g} m/s, {phi:g} deg"
        frames.append(traj.assign(label=label, v_mps=float(v), phi_deg=float(phi), outcome=result))
    env.close()
    inputs = {
        "policy_sha256": policy_sha256(policy),
        **{k: spec[k] for k in ("conditions", "d_ceil_values", "tau_range", "theta_x_range")},
        "domain_randomization": False,
    }
    prov = provenance(inputs, [spec["seed"]], profile=profile, policy=_rel(policy), kind="policy_region")
    write_parquet_atomic(pd.concat(frames, ignore_index=True), trajectories, prov)
    grid_df = policy_region_grid(pol, spec["d_ceil_values"], tuple(spec["tau_range"]), tuple(spec["theta_x_range"]))
    return write_parquet_atomic(grid_df, region, prov)


def robustness(profile: str, manifest: str, rates: str, trials: str, effects: str, workers: int, seed: int = 0) -> Path:
    """Notebook 08's tables: every seed of both arms (with and without domain randomization, the
    paper preset's train manifest) under sensor noise and mass/inertia mismatch
    (:mod:`invland_lib.experiments.robustness`): ``rates`` per seed and level, ``trials`` per approach,
    ``effects`` the DR-minus-no-DR effect with its cluster bootstrap interval; each table's ``study``
    column says noise or mismatch."""
    from invland_lib.experiments import robustness as R
    from invland_lib.learn.policies import make_policy, policy_sha256

    n_episodes = int(load_profile(profile)["robustness"]["n_episodes"])
    arms = {
        arm: {
            int(r.name.removeprefix("seed_")): str((r / "policy.zip").resolve()) for r in trained_runs(manifest, no_dr)
        }
        for arm, no_dr in ((R.DR_NAME, False), (R.NO_DR_NAME, True))
    }
    policies = {arm: {s: make_policy(p) for s, p in by_seed.items()} for arm, by_seed in arms.items()}
    levels = list(R.DEFAULT_NOISE_LEVELS)
    mass, iyy = list(R.DEFAULT_MASS_OFFSETS_G), list(R.DEFAULT_IYY_OFFSETS)
    noise_trials = R.noise_trials(policies, levels, n_episodes=n_episodes, seed=seed, workers=workers)
    mismatch_trials = R.mismatch_trials(policies, mass, iyy, n_episodes=n_episodes, seed=seed, workers=workers)
    effects_df = pd.concat(
        [
            R.dr_effects(noise_trials, "noise", n_resamples=R.N_RESAMPLES, seed=seed),
            R.dr_effects(mismatch_trials, "mismatch", n_resamples=R.N_RESAMPLES, seed=seed),
        ],
        ignore_index=True,
    )

    def studies(noise: pd.DataFrame, mismatch: pd.DataFrame) -> pd.DataFrame:
        table = pd.concat([noise.assign(study="noise"), mismatch.assign(study="mismatch")], ignore_index=True)
        return table[["study"] + [c for c in table.columns if c != "study"]]

    inputs = {
        "policies": {
            arm: [{"seed": s, "path": _rel(p), "sha256": policy_sha256(p)} for s, p in by_seed.items()]
            for arm, by_seed in arms.items()
        },
        "n_episodes": n_episodes,
        "n_resamples": R.N_RESAMPLES,
        "noise_levels": levels,
        "base_noise": R.BASE_NOISE.array.tolist(),
        "mass_offsets_g": mass,
        "iyy_offsets_1e-6": iyy,
    }
    prov = provenance(inputs, [seed], profile=profile, kind="robustness")
    write_parquet_atomic(studies(R.rate_table(noise_trials), R.rate_table(mismatch_trials)), rates, prov)
    write_parquet_atomic(studies(noise_trials, mismatch_trials), trials, prov)
    return write_parquet_atomic(effects_df, effects, prov)


def efficiency_grids(runs: pd.DataFrame) -> dict[str, tuple[int, int]]:
    """The grid definitions the rollout totals are given for: :data:`invland_lib.experiments.efficiency.GRIDS`,
    and the grid ``runs`` measured (cells, runs per cell) when it is none of them."""
    from invland_lib.experiments.efficiency import GRIDS

    n_v, n_phi = runs["v_mps"].nunique(), runs["phi_deg"].nunique()
    per_cell = int(runs.groupby(["method", "v_mps", "phi_deg"]).size().max())
    grids = dict(GRIDS)
    if (n_v * n_phi, per_cell) not in grids.values():
        grids[f"{n_v}x{n_phi}, {per_cell} run(s) per cell (measured)"] = (n_v * n_phi, per_cell)
    return grids


def per_condition(profile: str, manifest: str, table: str, efficiency: str, workers: int) -> Path:
    """Notebook 10's tables: EPHE and PGPE tuned at each cell of the profile's ``per_condition`` grid
    (:func:`invland_lib.experiments.efficiency.per_condition_grid`), or a finished study's results, in
    ``table``; their rollout totals per grid definition against SAC's counts from the training logs of
    ``manifest`` (:func:`invland_lib.experiments.efficiency.efficiency_tables`) in ``efficiency``."""
    from invland_lib.envs.presets import preset_kwargs
    from invland_lib.experiments import efficiency as eff_mod

    pc = load_profile(profile)["per_condition"]
    methods, preset, gear = ["ephe", "pgpe"], "paper", "NL"
    if pc["results"]:
        runs_df = eff_mod.per_condition_from_study(pd.read_parquet(pc["results"]))
        runs_df = runs_df[runs_df["method"].isin(methods)].reset_index(drop=True)
        source = {
            "results": pc["results"],
            "sha256": sha256_file(pc["results"]),
            "study": read_parquet_provenance(pc["results"]),
        }
    else:
        from invland_lib.eval.sweep import PAPER_PHI_GRID, PAPER_V_GRID

        v_values = np.round(np.linspace(PAPER_V_GRID[0], PAPER_V_GRID[-1], int(pc["n_v"])), 4).tolist()
        phi_values = np.round(np.linspace(PAPER_PHI_GRID[0], PAPER_PHI_GRID[-1], int(pc["n_phi"])), 4).tolist()
        runs = [int(r) for r in pc["runs"]]
        runs_df = eff_mod.per_condition_grid(
            v_values,
            phi_values,
            methods=methods,
            runs=runs,
            env_kwargs=preset_kwargs(preset, gear=gear),
            eval_landings=int(pc["eval_landings"]),
            max_episodes=int(pc["max_episodes"]),
            workers=workers,
        )
        source = {
            "v_values": v_values,
            "phi_values": phi_values,
            "runs": runs,
            "preset": preset,
            "gear": gear,
            "eval_landings": int(pc["eval_landings"]),
            "max_episodes": int(pc["max_episodes"]),
            "methods": methods,
        }
    seeds = sorted(int(r) for r in runs_df["run"].unique())
    write_parquet_atomic(runs_df, table, provenance(source, seeds, profile=profile, kind="per_condition"))
    logs = sorted(r / "episodes.parquet" for r in trained_runs(manifest))
    sac_log = pd.concat([pd.read_parquet(p) for p in logs], ignore_index=True)
    grids = efficiency_grids(runs_df)
    eff = eff_mod.efficiency_tables(runs_df, sac_log, grids=grids)
    inputs = {
        **source,
        "grids": grids,
        "sac_logs": {_rel(p): sha256_file(p) for p in logs},
        "sac_window": int(eff["sac_window"].iloc[0]),
    }
    sac_seeds = sorted(int(s) for s in sac_log["seed"].unique())
    return write_parquet_atomic(eff, efficiency, provenance(inputs, sac_seeds, profile=profile, kind="efficiency"))


def leg_designs(profile: str, out: str) -> Path:
    """``data/leg_designs_<profile>.parquet``: each gear's mean four-leg rate over seeds, with the seeds'
    range, over the whole grid and the regions of the paper's Fig. 4a trends, from the landing-gear
    study the profile names (:func:`invland_lib.experiments.legs.gear_region_means`; notebook 11)."""
    from invland_lib.experiments import legs

    results = load_profile(profile)["legs"]["results"]
    rates = legs.load_study_rates(results)
    source = {"results": _rel(results), "sha256": sha256_file(results), "study": read_parquet_provenance(results) or {}}
    prov = provenance(source, sorted(int(s) for s in rates["seed"].unique()), profile=profile, kind="leg_designs")
    return write_parquet_atomic(legs.gear_region_means(rates), out, prov)


def ablation(
    profile: str,
    chosen: str,
    chosen_authors: str,
    cells: str,
    trends: str,
    effects: str,
    sensitivity: str,
    reach: str,
    workers: int,
) -> Path:
    """Notebook 09's ablation tables (:mod:`invland_lib.experiments.ablation`): every variant flown by the
    paper preset's chosen policy and the authors_gazebo one over the profile's ``ablation`` grid
    (``cells``), its trends (``trends``), which factor moves which trend (``effects``), the inferred
    options as sensitivities (``sensitivity``), and the reach limit under each preset's physics (``reach``)."""
    from invland_lib.experiments import ablation as A
    from invland_lib.learn.policies import make_policy, policy_sha256

    ab = load_profile(profile)["ablation"]
    v_values, phi_values = grid(ab)
    trials, seed = int(ab["trials"]), int(ab["seed"])
    policies = {"paper-trained": chosen_spec(chosen), "authors-trained": chosen_spec(chosen_authors)}
    parts = [
        A.run_ablation(make_policy(p), (v_values, phi_values), trials=trials, seed=seed, workers=workers).assign(
            policy=label
        )
        for label, p in policies.items()
    ]
    cells_df = pd.concat(parts, ignore_index=True)
    cells_df = cells_df[["policy"] + [c for c in cells_df.columns if c != "policy"]]

    def per_policy(fn: Callable[[pd.DataFrame], pd.DataFrame], table: pd.DataFrame) -> pd.DataFrame:
        return pd.concat(
            [fn(g).assign(policy=label) for label, g in table.groupby("policy", sort=False)], ignore_index=True
        )

    trends_df = per_policy(A.trend_table, cells_df)
    reach_df = pd.concat(
        [
            A.reach_limit(phi_values, v_values, my_nmm=REACH_MY_NMM, preset=p, workers=workers)
            for p in (A.BASE, A.TARGET)
        ],
        ignore_index=True,
    )
    inputs = {
        "policies": {label: {"path": _rel(p), "sha256": policy_sha256(p)} for label, p in policies.items()},
        "v_values": v_values.tolist(),
        "phi_values": phi_values.tolist(),
        "trials": trials,
        "variants": {v.name: {k: repr(x) for k, x in v.settings.items()} for v in A.variants()},
        "reach_my_nmm": REACH_MY_NMM,
    }
    prov = provenance(inputs, [seed], profile=profile, kind="fidelity_ablation")
    write_parquet_atomic(cells_df, cells, prov)
    write_parquet_atomic(trends_df, trends, prov)
    write_parquet_atomic(per_policy(A.factor_effects, trends_df), effects, prov)
    write_parquet_atomic(per_policy(A.sensitivity_effects, trends_df), sensitivity, prov)
    return write_parquet_atomic(reach_df, reach, prov)


def approach_offsets(profile: str, out: str, workers: int) -> Path:
    """``data/approach_offsets_<profile>.parquet``: a scripted flip at the deployed trigger tau under
    authors_gazebo, the offsets of the approach at the flip (:func:`invland_lib.experiments.approach.approach_offsets`;
    notebook 09, docs/reference.md §10.1)."""
    from invland_lib.experiments import approach as F

    table = F.approach_offsets(workers=workers)
    inputs = {
        "preset": F.PRESET,
        "v_values": list(F.APPROACH_V_MPS),
        "phi_values": list(F.APPROACH_PHI_DEG),
        "trigger_tau_s": F.APPROACH_TRIGGER_TAU_S,
        "my_nmm": F.APPROACH_MY_NMM,
    }
    prov = provenance(inputs, sorted(set(table["seed"].tolist())), profile=profile, kind="approach_offsets")
    return write_parquet_atomic(table, out, prov)


def landing_classes(trials: str, out: str, profile: str) -> Path:
    """``data/landing_classes_<profile>.parquet``: the authors_gazebo sweep's trials counted under each
    landing class (:func:`invland_lib.report.fidelity.landing_class_trends`; notebook 09, docs/reference.md §9.2)."""
    from invland_lib.report.fidelity import LANDING_CLASSES, landing_class_trends

    inputs = {
        "trials": {"path": _rel(trials), "sha256": sha256_file(trials)},
        "trials_seeds": (read_parquet_provenance(trials) or {}).get("seeds"),
        "classes": list(LANDING_CLASSES),
    }
    prov = provenance(inputs, [0], profile=profile, kind="landing_classes")
    return write_parquet_atomic(landing_class_trends(pd.read_parquet(trials)), out, prov)


def claims(profile: str, seed_trends: str, out: str, out_authors: str, seed_cells: str, data: str = "data") -> Path:
    """Notebook 07's tables: every seed's cells (``seed_cells``, from the sweeps ``seed_trends`` lists;
    :func:`invland_lib.report.summary.seed_cells`), and the claims judged from this profile's tables
    under the paper preset (``out``) and authors_gazebo (``out_authors``), with the sweep's claims
    judged over every trained seed (:mod:`invland_lib.report.claims`)."""
    from invland_lib.report import claims as C
    from invland_lib.report.summary import measure_from_data
    from invland_lib.report.summary import seed_cells as cells_of

    seed_runs = pd.read_parquet(seed_trends)
    cells = cells_of(
        (str(r.preset), int(r.seed), bool(r.chosen), pd.read_parquet(r.rates_path)) for r in seed_runs.itertuples()
    )
    inputs = {"seed_trends": _rel(seed_trends), "rates": {str(p): sha256_file(p) for p in seed_runs["rates_path"]}}
    seeds_all = sorted({int(s) for s in seed_runs["seed"]})
    write_parquet_atomic(cells, seed_cells, provenance(inputs, seeds_all, profile=profile, kind="seed_cells"))
    rc_path = Path(data) / profiled("reward_convergence.parquet", profile)
    seeds = (read_parquet_provenance(rc_path) or {}).get("seeds") if rc_path.exists() else None
    written = []
    for preset, path in zip(PRESET_ORDER, (out, out_authors)):
        measured = measure_from_data(data, profile if preset == "paper" else f"{preset}_{profile}")
        table = C.with_over_seeds(C.claims(measured), C.seed_verdicts_of_cells(cells, preset))
        prov = provenance(
            {"data_dir": _rel(data), "measured": measured}, seeds, profile=profile, preset=preset, kind="claims"
        )
        written.append(write_parquet_atomic(table, path, prov))
    return written[0]


def engines(profile: str, out: str, traces: str, events: str, workers: int, data: str = "data") -> Path:
    """Notebook 12's tables (:mod:`invland_lib.experiments.engines`, docs/reference.md §11.5): scripted
    flips and the shipped authors_gazebo policy in MuJoCo, ODE and (when it exists) MuJoCo calibrated
    to ODE over the profile's ``engines`` grid, and the calibration's held-out cells; their trial tables
    ``data/engines_{scripted,policy,heldout}_trials_<profile>.parquet`` are caches read back while their
    inputs hold (:func:`invland_lib.experiments.engines.runs_table`), ``out`` the summary of the three,
    ``traces`` and ``events`` the post-impact traces."""
    from invland_lib.experiments import calibration as Cal
    from invland_lib.experiments import engines as E
    from invland_lib.sim.contacts import named_contacts

    eng = load_profile(profile)["engines"]
    v, phi = grid(eng)
    v_values, phi_values, trials = [float(x) for x in v], [float(x) for x in phi], int(eng["trials"])
    policy_file = ENGINES_POLICY
    d = Path(data)
    runs = dict(E.ENGINE_RUNS)
    if Cal.CALIBRATED_NAME in named_contacts():  # MuJoCo with the contacts chosen to agree with ODE (§11.4)
        runs["mujoco_calibrated"] = Cal.heldout_runs()["mujoco_calibrated"]
    table = partial(E.runs_table, runs=runs, v_values=v_values, phi_values=phi_values, trials=trials, workers=workers)
    scripted = table("scripted_drawn", path=d / profiled("engines_scripted_trials.parquet", profile))
    heldout = Cal.heldout_table(
        d / profiled("engines_heldout_trials.parquet", profile),
        workers,
        v_values=[float(x) for x in eng["heldout_v"]],
        phi_values=[float(x) for x in eng["heldout_phi"]],
        trials=int(eng["heldout_trials"]),
    )
    policy = table(policy_file, path=d / profiled("engines_policy_trials.parquet", profile))
    summary = pd.concat(
        [
            E.map_trends(E.run_rate_maps(scripted)).assign(flights="scripted"),
            E.map_trends(E.run_rate_maps(policy)).assign(flights=policy_file),
            Cal.heldout_summary(heldout).assign(flights="heldout_scripted"),
        ],
        ignore_index=True,
    )
    inputs = {
        "v_values": v_values,
        "phi_values": phi_values,
        "trials": trials,
        "runs": runs,
        "policy_file": policy_file,
    }
    prov = provenance(inputs, [0], profile=profile, kind="engines")
    traces_df, events_df = E.post_impact_traces()
    write_parquet_atomic(traces_df, traces, prov)
    write_parquet_atomic(events_df, events, prov)
    return write_parquet_atomic(summary, out, prov)


# ------------------------------------------------------------------------------ notebooks
def notebook_params(name: str, profile: str, workers: int, data: str = "data", figures: str = "figures") -> dict:
    """The papermill parameters of notebook ``name`` for ``profile`` (paths absolute): the tables the
    steps wrote (:data:`NOTEBOOK_TABLES`) and, for notebook 03, its sweep's settings."""
    prof = load_profile(profile)
    d = Path(data).resolve()
    runs = runs_dir(profile, d)

    def table(stem: str, preset: str = "paper") -> str:
        return str(d / profiled(stem, profile, preset))

    common = {"profile": profile, "figures_dir": str(Path(figures).resolve())}
    if name == "01_reward_convergence":
        return {
            **common,
            "runs_dir": str(runs),
            "table": table("reward_convergence.parquet"),
            "baselines_json": str(d / f"baselines_{profile}.json"),
        }
    if name == "03_landing_rates":
        v, phi = grid(prof["sweep"])
        return {
            **common,
            "data_dir": str(d),
            "policy": str(chosen_policy(runs / "paper.chosen.json").resolve()),
            "v_min": float(v[0]),
            "v_max": float(v[-1]),
            "n_v": int(prof["sweep"]["n_v"]),
            "phi_min": float(phi[0]),
            "phi_max": float(phi[-1]),
            "n_phi": int(prof["sweep"]["n_phi"]),
            "trials": prof["sweep"]["trials"],
            "seed": prof["sweep"]["seed"],
            "workers": workers,
            "compare_rates": table("landing_rates.parquet", "authors_gazebo"),
            "compare_label": "authors_gazebo",
        }
    if name == "04_experiment_comparison":
        return {
            **common,
            "rates_path": table("landing_rates.parquet"),
            "comparison": table("experiment_comparison.parquet"),
            "twin_trials": table("twin_trials.csv"),
            "twin_comparison": table("twin_comparison.parquet"),
            "twin_latency": table("twin_latency.parquet"),
        }
    if name == "06_policy_region":
        return {
            **common,
            "region": table("policy_region.parquet"),
            "trajectories": table("policy_region_trajectories.parquet"),
        }
    if name == "08_robustness":
        return {**common, "rates": table("robustness.parquet"), "effects": table("robustness_effects.parquet")}
    if name == "10_per_condition_baseline":
        return {
            **common,
            "table": table("per_condition.parquet"),
            "efficiency": table("efficiency.parquet"),
            "runs_dir": str(runs),
            "sac_rates": table("landing_rates.parquet"),
        }
    if name == "11_leg_designs":
        return {
            **common,
            "results": str(Path(prof["legs"]["results"]).resolve()),
            "table": table("leg_designs.parquet"),
        }
    if name == "09_fidelity":
        return {**common, "data_dir": str(d), "seed_trends": table("seed_trends.parquet")}
    if name == "12_engines":
        return {**common, "data_dir": str(d)}
    if name == "13_surfaces":
        return {
            **common,
            "data_dir": str(d),
            "surfaces_table": table("surfaces.parquet"),
            "leg_search_results": str(Path(prof["surfaces"]["leg_search"]).resolve()),
        }
    if name == "07_summary":
        return {"profile": profile, "data_dir": str(d), "presets": list(PRESET_ORDER)}  # it draws no figure
    raise ValueError(f"unknown notebook {name!r}; known: {[n for n, _, _ in NOTEBOOKS]}")


def notebook(name: str, profile: str, workers: int, notebooks: str = "notebooks", reports: str = "reports") -> Path:
    """Execute ``notebooks/<name>.ipynb`` with papermill into ``reports/<profile>/`` (:func:`reports_dir`)
    and render it to HTML there."""
    import papermill as pm

    params = notebook_params(name, profile, workers)
    out_dir = reports_dir(profile, reports)
    out_nb = out_dir / f"{name}.ipynb"
    out_nb.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    pm.execute_notebook(
        str(Path(notebooks) / f"{name}.ipynb"),
        str(out_nb),
        parameters=params,
        cwd=os.getcwd(),
        progress_bar=False,
        kernel_name="python3",
        language="python",
    )
    t1 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "nbconvert", "--to", "html", "--log-level", "WARN", str(out_nb)]
        + ["--output", f"{name}.html", "--output-dir", str(out_dir)],
        check=True,
    )
    print(f"{name}: {t1 - t0:.1f} s, and {time.perf_counter() - t1:.1f} s to render", flush=True)
    return out_dir / f"{name}.html"


# ------------------------------------------------------------------------------ report
def timings(profile: str, bench_dir: str, out: str) -> Path:
    """``data/reproduce_timings_<profile>.json``: the wall times of this run, from the benchmark files
    Snakemake writes in ``bench_dir`` (one per job, ``<rule>.tsv``) for the jobs that ran since the
    workflow started (``bench_dir/.started`` holds that time); training's is its longest group
    (the groups train side by side)."""
    from invland_lib.learn.training import load_config

    start = Path(bench_dir) / ".started"
    t_start = float(start.read_text()) if start.is_file() else 0.0
    benchmarks = sorted(Path(bench_dir).glob("*.tsv"))
    ran = {}
    for path in benchmarks:
        if path.stat().st_mtime >= t_start:
            ran[path.stem] = float(pd.read_csv(path, sep="\t")["s"].iloc[0])
    result = {
        "total_s": time.time() - t_start if t_start else sum(ran.values()),
        "train_s": max([s for k, s in ran.items() if k.startswith("train_")], default=0.0),
        "notebooks_s": sum(s for k, s in ran.items() if k.startswith("notebook_")),
        "steps": len(benchmarks),
        "steps_run": len(ran),
        "train_steps_run": sum(k.startswith("train_") for k in ran),
    }
    prof = load_profile(profile)
    cfg = load_config(prof["train_config"])
    prov = provenance(cfg.to_dict(), cfg.seeds, profile=profile, pipeline=prof, kind="reproduce_timings")
    return write_json_atomic(out, {"timings": result, "provenance": prov})


def index(profile: str, timings_json: str, data: str = "data", figures: str = "figures", reports: str = "reports"):
    """``reports/<profile>/index.html`` (:func:`reports_dir`): links to the notebooks, the claims, the
    fidelity table, the figures (each captioned with the claims it supports)."""
    from invland_lib.learn.training import load_config
    from invland_lib.report.index import write_index

    d, f = Path(data), Path(figures)
    prof = load_profile(profile)
    cfg = load_config(prof["train_config"])
    times = _read_json(timings_json)["timings"]

    def table(name: str) -> pd.DataFrame | None:
        path = d / profiled(name, profile)
        return pd.read_parquet(path) if path.exists() else None

    clip_path = f / "landing.gif"
    figs = sorted(f.glob(f"*_{profile}.png")) + (
        [clip_path] if clip_path.is_file() and clip_path.stat().st_size else []
    )
    return write_index(
        reports_dir(profile, reports),
        [(title, f"{stem}.html", desc) for stem, title, desc in NOTEBOOKS],
        table("claims.parquet"),
        provenance(cfg.to_dict(), cfg.seeds, profile=profile, pipeline=prof, timings=times),
        figs,
        fidelity_df=table("fidelity.parquet"),
        approach_df=table("approach_offsets.parquet"),
        seeds_df=table("seed_trends.parquet"),
        classes_df=table("landing_classes.parquet"),
        twin_df=table("twin_latency.parquet"),
        engines_df=table("engines_summary.parquet"),
    )


# ------------------------------------------------------------------------------ digests and the command
STEPS: dict[str, Callable[..., Any]] = {
    "train": train,
    "surfaces": surfaces,
    "choose": choose,
    "ship": ship,
    "baselines": baselines,
    "sweep": sweep,
    "convergence": convergence,
    "seed-sweeps": seed_sweeps,
    "seed-trends": seed_trends,
    "fidelity": fidelity,
    "experiment-comparison": experiment_comparison,
    "twin": twin,
    "policy-region": policy_region,
    "robustness": robustness,
    "per-condition": per_condition,
    "leg-designs": leg_designs,
    "ablation": ablation,
    "approach-offsets": approach_offsets,
    "landing-classes": landing_classes,
    "claims": claims,
    "engines": engines,
    "clip": clip,
    "notebook": notebook,
    "timings": timings,
    "index": index,
}


def step_digest(step: str, notebook_path: str | os.PathLike[str] | None = None) -> str:
    """The code a step runs, as a digest (:func:`invland_lib.provenance.function_digest`); for a
    notebook, also the library modules its cells import (:func:`invland_lib.provenance.notebook_modules`)."""
    if step not in STEPS:
        raise ValueError(f"unknown step {step!r}; known: {sorted(STEPS)}")
    digest = function_digest(STEPS[step])
    if notebook_path is not None:
        digest += "-" + module_digest(notebook_modules(notebook_path))
    return digest


def main(argv: list[str] | None = None) -> int:
    """``python -m invland_lib.pipeline.steps STEP --profile P [--arg value ...]``: one step,
    its keyword arguments given as ``--name value`` (``--name`` repeated for a list)."""
    parser = argparse.ArgumentParser(description="Run one step of the reproduce workflow.")
    parser.add_argument("step", choices=sorted(STEPS))
    args, rest = parser.parse_known_args(argv)
    kwargs: dict[str, Any] = {}
    key = None
    for tok in rest:
        if tok.startswith("--"):
            key = tok[2:].replace("-", "_")
            kwargs.setdefault(key, [])
        elif key is None:
            parser.error(f"value {tok!r} without an option name")
        else:
            kwargs[key].append(tok)
    fn = STEPS[args.step]
    import inspect

    sig = inspect.signature(fn)
    for name, values in kwargs.items():
        if name not in sig.parameters:
            parser.error(f"step {args.step} takes no --{name}; it takes {', '.join(sig.parameters)}")
        ann = str(sig.parameters[name].annotation)
        if ann.startswith("list"):
            kwargs[name] = values
        elif ann == "int":
            kwargs[name] = int(values[-1])
        else:
            kwargs[name] = values[-1]
    if "profile" in kwargs and kwargs["profile"] not in profile_names():
        parser.error(f"unknown profile {kwargs['profile']!r}; choose one of {profile_names()}")
    fn(**kwargs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
