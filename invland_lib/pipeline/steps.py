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

# What each notebook writes into data/ (as <stem>_<profile>.<ext>): the outputs of its rule.
NOTEBOOK_OUTPUTS = {
    "01_reward_convergence": ["reward_convergence.parquet"],
    "03_landing_rates": [],
    "04_experiment_comparison": [
        "experiment_comparison.parquet",
        "twin_trials.csv",
        "twin_comparison.parquet",
        "twin_latency.parquet",
    ],
    "06_policy_region": ["policy_region.parquet", "policy_region_trajectories.parquet"],
    "08_robustness": ["robustness.parquet", "robustness_trials.parquet", "robustness_effects.parquet"],
    "10_per_condition_baseline": ["per_condition.parquet", "efficiency.parquet"],
    "11_leg_designs": ["leg_designs.parquet"],
    "09_fidelity": [
        "ablation.parquet",
        "ablation_trends.parquet",
        "ablation_effects.parquet",
        "reach_limit.parquet",
        "approach_offsets.parquet",
        "landing_classes.parquet",
        "ablation_sensitivity.parquet",
    ],
    "07_summary": ["claims.parquet", "claims_authors_gazebo.parquet", "seed_cells.parquet"],
    # its trial tables are caches it reuses while their inputs hold (engines.runs_table), not outputs
    "12_engines": ["engines_summary.parquet"],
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
    inputs = {"runs": [_rel(r) for r in dirs], "logs_sha256": [sha256_file(r / "episodes.parquet") for r in dirs]}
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


# ------------------------------------------------------------------------------ notebooks
def notebook_params(name: str, profile: str, workers: int, data: str = "data", figures: str = "figures") -> dict:
    """The papermill parameters of notebook ``name`` for ``profile`` (paths absolute)."""
    prof = load_profile(profile)
    d = Path(data).resolve()
    runs = runs_dir(profile, d)
    common = {"profile": profile, "data_dir": str(d), "figures_dir": str(Path(figures).resolve())}
    # the chosen policy, read only by the notebooks that take it (01 runs before it is chosen; 08 flies every seed)
    # (12 flies the shipped authors_gazebo policy instead, 13 the shipped ones)
    takes_policy = name not in ("01_reward_convergence", "11_leg_designs", "08_robustness", "12_engines")
    policy = str(chosen_policy(runs / "paper.chosen.json").resolve()) if takes_policy else ""
    rates_path = str(d / profiled("landing_rates.parquet", profile))
    seeds_path = str(d / profiled("seed_trends.parquet", profile))
    if name == "01_reward_convergence":
        return {**common, "runs_dir": str(runs), "baselines_json": str(d / f"baselines_{profile}.json")}
    if name == "06_policy_region":
        return {**common, "policy": policy}
    if name == "11_leg_designs":
        return {**common, "results": str(Path(prof["legs"]["results"]).resolve())}
    if name == "08_robustness":  # every seed of both arms (the paper preset's train manifest)
        arms = {}
        for arm, no_dr in (("dr", False), ("no_dr", True)):
            dirs = trained_runs(runs / "paper.trained.json", no_dr=no_dr)
            arms[f"policies_{arm}"] = [str((r / "policy.zip").resolve()) for r in dirs]
            arms[f"seeds_{arm}"] = [int(r.name.removeprefix("seed_")) for r in dirs]
        return {**common, **arms, "n_episodes": int(prof["robustness"]["n_episodes"]), "workers": workers}
    if name == "03_landing_rates":
        v, phi = grid(prof["sweep"])
        return {
            **common,
            "policy": policy,
            "v_min": float(v[0]),
            "v_max": float(v[-1]),
            "n_v": int(prof["sweep"]["n_v"]),
            "phi_min": float(phi[0]),
            "phi_max": float(phi[-1]),
            "n_phi": int(prof["sweep"]["n_phi"]),
            "trials": prof["sweep"]["trials"],
            "seed": prof["sweep"]["seed"],
            "workers": workers,
            "compare_rates": str(d / profiled("landing_rates.parquet", profile, "authors_gazebo")),
            "compare_label": "authors_gazebo",
        }
    if name == "04_experiment_comparison":
        return {
            **common,
            "rates_path": rates_path,
            "trials_csv": "",
            "policy": policy,
            "twin_latencies_ms": [int(ms) for ms in prof["twin"]["latencies_ms"]],
            "twin_trials_per_condition": int(prof["twin"]["trials_per_condition"]),
        }
    if name == "10_per_condition_baseline":
        pc = prof["per_condition"]
        return {
            **common,
            "results": str(Path(pc["results"]).resolve()) if pc["results"] else "",
            "n_v": int(pc["n_v"]),
            "n_phi": int(pc["n_phi"]),
            "runs": [int(r) for r in pc["runs"]],
            "eval_landings": int(pc["eval_landings"]),
            "max_episodes": int(pc["max_episodes"]),
            "workers": workers,
            "runs_dir": str(runs),
            "sac_rates": rates_path,
        }
    if name == "12_engines":
        eng = prof["engines"]
        v, phi = grid(eng)
        return {
            **common,
            # The shipped authors_gazebo policy (the paper config's choice, which the paper profile
            # ships again first): the notebook's own default, so a fresh clone reads these tables.
            "policy_file": "pretrained:authors_gazebo",
            "v_values": [float(x) for x in v],
            "phi_values": [float(x) for x in phi],
            "trials": int(eng["trials"]),
            "heldout_v": [float(x) for x in eng["heldout_v"]],
            "heldout_phi": [float(x) for x in eng["heldout_phi"]],
            "heldout_trials": int(eng["heldout_trials"]),
            "workers": workers,
        }
    if name == "09_fidelity":
        ab = prof["ablation"]
        return {
            **common,
            "policy": policy,
            "policy_authors": str(chosen_policy(runs / "authors_gazebo.chosen.json").resolve()),
            "n_v": int(ab["n_v"]),
            "n_phi": int(ab["n_phi"]),
            "trials": int(ab["trials"]),
            "seed": int(ab["seed"]),
            "workers": workers,
            "seed_trends": seeds_path,
            "trials_authors": str(d / profiled("landing_trials.parquet", profile, "authors_gazebo")),
        }
    if name == "13_surfaces":
        sec = prof["surfaces"]
        return {
            **common,
            "surfaces_table": str(d / profiled("surfaces.parquet", profile)),
            "leg_search_results": str(Path(sec["leg_search"]).resolve()),
        }
    if name == "07_summary":
        return {**common, "measured_json": "", "presets": list(PRESET_ORDER), "seed_trends": seeds_path}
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
