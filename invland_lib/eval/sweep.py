"""Evaluate policies: single episodes, trajectories through observation space, landing-rate sweeps.

A sweep flies ``trials`` approaches at every (V, phi) of a grid (the paper's Fig. 4a grid is
V = 1.5..3.5 m/s in 21 values x phi = 30..90 deg in 17 values, 30 trials per cell), with domain
randomization on by default, and returns one row per trial. Trial seeds depend only on the
sweep seed, the cell and the trial number, so results do not depend on the number of workers.

Two options say how the authors' simulator was run (docs/reference.md §9-§10):

* ``preset``: the environment preset (:mod:`invland_lib.envs.presets`) plus its sweep-only
  keywords (``authors_gazebo``: launch at tau_0 = 0.5 s, docs/reference.md §10.1);
* ``policy_mode``: ``"mean"`` (the deterministic action tanh(mu)) or ``"sampled"`` (both Gaussian
  heads sampled at every decision, as the authors' firmware did, with its normal made of 12
  uniforms, docs/reference.md §9.1); by
  default the preset's (paper: mean, authors_gazebo: sampled). Policies without a Gaussian
  (scripted, random) act the same in both modes and are recorded as ``"fixed"``.

Every trial row carries both landing classes (``four_leg``/``two_leg`` as the env's
``landing_class`` says, plus ``*_paper`` and ``*_authors``, docs/reference.md §9.2) and the
policy mode; :func:`landing_rates` gives a rate for each.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.envs.factory import entry_point
from invland_lib.envs.factory import env_class as resolve_env_class
from invland_lib.envs.landing_env import PHI_LIMITS_DEG, V_LIMITS_MPS, InvertedLandingEnv
from invland_lib.envs.presets import DEFAULT_PRESET, POLICY_MODES, sweep_preset
from invland_lib.eval.parallel import parallel_map
from invland_lib.facts import REGIONS
from invland_lib.learn.policies import FIRMWARE_NOISE, Policy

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
    "prop_contact",
    "four_leg",
    "two_leg",
    "four_leg_paper",
    "two_leg_paper",
    "four_leg_authors",
    "two_leg_authors",
    "reward",
    "tau_trg_s",
    "tau_trg_true_s",
    "theta_x_trg_per_s",
    "d_ceil_trg_m",
    "vz_trg_mps",
    "vx_trg_mps",
    "my_nmm",
    "pitch_impact_deg",
    "total_mass_kg",
    "total_iyy",
    "clock_phase_s",
    "obs_age_s",
    "end_reason",
    "diverged",
    "policy_mode",
    "t_first_impact_s",
    "third_pad_after_impact_s",
]
FIXED_POLICY = "fixed"  # policy_mode of a policy without a Gaussian (scripted, random)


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


# How the outcome record names the parts that touched (sim.simulator.IMPACT_PARTS), in words.
_BOXES = {"prop_contact": "the body/propeller box", "base_contact": "the lower base box"}


def explain_landing(outcome: dict[str, Any], landing_class: str = "paper") -> dict[str, Any]:
    """Why one run landed as it did, from its outcome record (``Outcome.as_dict()``, or ``info["outcome"]``).

    Returns (JSON-friendly) ``verdict`` ("four-leg landing", "two-leg landing" or "failure", by
    ``landing_class``: "paper" or "authors", docs/reference.md §9.2), ``pads`` (the legs whose pads
    attached, in the order they did), ``touched`` (the boxes that touched the ceiling),
    ``first_impact`` (part, time in s, body pitch in deg) and ``reasons``: for a failure, each
    thing that made it one; for a landing, what kept it from the better class (if anything).
    """
    from invland_lib.sim.params import LEG_NAMES

    times = list(outcome.get("pad_attach_times_s") or [])
    pads = sorted((t, n) for t, n in zip(times, LEG_NAMES) if t == t)  # t == t: not NaN
    pads = [n for _, n in pads]
    prop = bool(outcome.get("prop_contact"))
    body = bool(outcome.get("body_contact"))
    touched = ([_BOXES["prop_contact"]] if prop else []) + ([_BOXES["base_contact"]] if body and not prop else [])
    four = outcome.get("four_leg_authors" if landing_class == "authors" else "four_leg")
    two = outcome.get("two_leg_authors" if landing_class == "authors" else "two_leg")
    verdict = "four-leg landing" if four else ("two-leg landing" if two else "failure")
    t_imp, pitch = outcome.get("t_first_impact_s", math.nan), outcome.get("pitch_first_impact_deg", math.nan)
    reasons = []
    if not outcome.get("triggered"):
        end = outcome.get("end_reason", "")
        how = {
            "timeout": "the approach ran out of time (0.7 s) without a flip",
            "contact_before_trigger": "the robot hit the ceiling before it flipped",
            "fell": "the robot fell away before it flipped",
        }.get(end, f"the run ended ({end}) without a flip")
        reasons.append(f"no trigger: {how}")
    elif not pads:
        reasons.append("no pad attached" + (" (nothing touched the ceiling)" if t_imp != t_imp else ""))
    elif len(pads) < 3:  # Outcome.four_leg: 3 or 4 pads (paper Sec. II-C)
        reasons.append(f"{len(pads)} of 4 pads attached ({', '.join(pads)}); a four-leg landing needs 3")
    if touched and landing_class == "paper" and (outcome.get("triggered") or pads):
        reasons.append(f"{' and '.join(touched)} touched the ceiling (body contact)")
    return {
        "verdict": verdict,
        "landing_class": landing_class,
        "pads": pads,
        "touched": touched,
        "first_impact": {
            "part": outcome.get("first_impact_part") or None,
            "t_s": None if t_imp != t_imp else float(t_imp),
            "pitch_deg": None if pitch != pitch else float(pitch),
        },
        "reasons": reasons,
    }


def fly_policy(
    policy: Policy,
    v_mps: float,
    phi_deg: float,
    seed: int = 0,
    preset: str = DEFAULT_PRESET,
    policy_mode: str | None = None,
    domain_randomization: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    env_class: str | type | None = None,
) -> tuple[InvertedLandingEnv, dict[str, Any]]:
    """One approach at (V, phi) flown as one trial of a sweep flies it (same env keywords and policy
    mode, :func:`sweep_settings`); returns the env and the final ``info``. Replay it with
    :func:`render_flight`."""
    kwargs, mode = sweep_settings(preset, policy_mode, env_kwargs)
    acting, _ = apply_policy_mode(policy, mode, strict=policy_mode is not None)
    kwargs.setdefault("domain_randomization", domain_randomization)
    env = resolve_env_class(env_class)(**kwargs)
    info, _ = run_episode(env, acting, (float(v_mps), float(phi_deg)), seed=seed)
    return env, info


def _same(a: Any, b: Any) -> bool:
    """Equal, NaN equal to NaN (also inside lists)."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b or (a != a and b != b)


def replay_launch(env: InvertedLandingEnv, info: dict[str, Any], seed: int) -> tuple[int | None, float]:
    """Launch the episode ``run_episode(env, ..., seed=seed)`` flew (and ended with ``info``) again:
    the env is reset with the same seed and condition, so the same launch, inertia and clock.
    Returns the physics step the flip fell on (None: no flip) and its My, N mm; stepping the sim
    from here with that flip (e.g. :func:`~invland_lib.sim.render.render_replay_clip`) flies the
    same run, whatever the policy (a sampled one's draws included)."""
    env.reset(seed=seed, options={"condition": (info["v_mps"], info["phi_deg"])})
    if not info["triggered"]:
        return None, 0.0
    return int(round(info["t_trigger_s"] / env.sim.model.opt.timestep)), float(info["my_nmm"])


def render_flight(
    env: InvertedLandingEnv, info: dict[str, Any], seed: int, path: str | os.PathLike[str], **clip: Any
) -> Path:
    """Write a GIF/MP4 of the episode ``run_episode(env, ..., seed=seed)`` flew and ended with ``info``
    (:func:`replay_launch`, then :func:`~invland_lib.sim.render.render_replay_clip`; ``clip``: fps,
    slowmo, width, height). A replay that ends otherwise than the flight is an error."""
    from invland_lib.sim.render import render_replay_clip

    trigger_step, my_nmm = replay_launch(env, info, seed)
    out = render_replay_clip(path, env.sim, trigger_step, my_nmm, **clip)
    flown, replayed = info["outcome"], env.sim.outcome.as_dict()
    differ = [k for k in flown if not _same(flown[k], replayed[k])]
    if differ:
        raise RuntimeError(f"the replay of the flight differs from it in {differ}")
    return out


def trial_seed(base_seed: int, cell: int, trial: int, stream: int = 0) -> int:
    """Seed of one trial: a function of the base seed, the cell index and the trial number only,
    so a subset of cells, or any number of workers, reproduces the same trials. ``stream`` keeps
    independent studies (the hardware twin uses 17) from sharing trial seeds."""
    return (int(base_seed) * 1_000_003 + cell * 1_009 + trial + stream) % (2**31 - 1)


def third_pad_after_impact_s(outcome: dict[str, Any]) -> float:
    """Time from the first impact to the third pad's attachment, s, of one outcome record; NaN
    when fewer than three pads attached (docs/reference.md §11.5)."""
    times = sorted(t for t in (outcome.get("pad_attach_times_s") or []) if t == t)  # t == t: not NaN
    if len(times) < 3:
        return math.nan
    return float(times[2] - outcome["t_first_impact_s"])


def _run_cells(args: tuple) -> list[dict[str, Any]]:
    policy, cells, trials, base_seed, env_kwargs, mode, env_cls = args
    env = resolve_env_class(env_cls)(**env_kwargs)
    out = []
    for cell, v, phi in cells:
        for trial in range(trials):
            seed = trial_seed(base_seed, cell, trial)
            info, _ = run_episode(env, policy, (float(v), float(phi)), seed=seed)
            row = {k: info.get(k, math.nan) for k in TRIAL_COLUMNS}
            row["third_pad_after_impact_s"] = third_pad_after_impact_s(info.get("outcome") or {})
            row.update(v_mps=float(v), phi_deg=float(phi), trial=trial, seed=seed, policy_mode=mode)
            out.append(row)
    return out


def apply_policy_mode(policy: Policy, policy_mode: str, strict: bool = True) -> tuple[Policy, str]:
    """The policy as it will act under ``policy_mode`` ("mean" | "sampled"), and the mode to record.

    A policy with Gaussian heads (a ``stochastic`` field, :class:`SACPolicy`) is switched to the
    mode; any other policy is left as it is and recorded as ``"fixed"``. With ``strict``, asking
    such a policy for ``"sampled"`` is an error (a preset's default is not strict).
    """
    if policy_mode not in POLICY_MODES:
        raise ValueError(f"policy_mode must be one of {list(POLICY_MODES)}, got {policy_mode!r}")
    fields = {f.name for f in dataclasses.fields(policy)} if dataclasses.is_dataclass(policy) else set()
    if "stochastic" in fields:
        sampled = policy_mode == "sampled"
        # Sampled as the firmware sampled, with its own normal generator (docs/reference.md §9.1).
        noise = {"noise": FIRMWARE_NOISE if sampled else policy.noise} if "noise" in fields else {}
        return dataclasses.replace(policy, stochastic=sampled, **noise), policy_mode
    if strict and policy_mode == "sampled":
        raise ValueError(f"policy_mode='sampled' needs a policy with Gaussian heads; {policy.name!r} has none")
    return policy, FIXED_POLICY


def sweep_settings(
    preset: str = DEFAULT_PRESET, policy_mode: str | None = None, env_kwargs: dict[str, Any] | None = None
) -> tuple[dict[str, Any], str | None]:
    """Environment keywords and policy mode of a sweep under ``preset`` (module docstring).

    The preset's sweep-only keywords (e.g. tau_0 = 0.5 s) come first and ``env_kwargs`` override
    them; a ``policy_mode`` given wins over the preset's.
    """
    settings = sweep_preset(preset)
    kwargs = {"preset": preset, **settings["env"], **dict(env_kwargs or {})}
    if kwargs["preset"] != preset:
        raise ValueError(f"env_kwargs preset {kwargs['preset']!r} differs from preset {preset!r}")
    return kwargs, policy_mode if policy_mode is not None else settings["policy_mode"]


def _check_grid(name: str, values: Iterable[float], low: float, high: float) -> np.ndarray:
    arr = np.asarray(list(values), dtype=float)
    if arr.size == 0:
        raise ValueError(f"{name} is empty")
    if not np.all(np.isfinite(arr)) or arr.min() <= low or arr.max() > high:
        raise ValueError(f"{name} must hold finite values in ({low}, {high}], got {arr.tolist()}")
    return arr


@dataclasses.dataclass(frozen=True)
class SweepPlan:
    """One sweep, checked and cut into jobs (:func:`plan_sweep`); :func:`run_sweeps` flies them."""

    jobs: tuple[tuple, ...]


def plan_sweep(
    policy: Policy,
    v_values: Iterable[float] = PAPER_V_GRID,
    phi_values: Iterable[float] = PAPER_PHI_GRID,
    trials: int = 30,
    seed: int = 0,
    workers: int | None = None,
    domain_randomization: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    preset: str = DEFAULT_PRESET,
    policy_mode: str | None = None,
    env_class: str | type | None = None,
) -> SweepPlan:
    """The jobs of :func:`sweep` (same arguments), every option checked here, none flown yet.

    ``workers`` only sets the size of the jobs (small enough to keep that many cores busy to
    the end); a trial's seed never depends on it.
    """
    if not isinstance(trials, (int, np.integer)) or isinstance(trials, bool) or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    v_arr = _check_grid("v_values", v_values, *V_LIMITS_MPS)
    phi_arr = _check_grid("phi_values", phi_values, *PHI_LIMITS_DEG)
    env_kwargs, mode = sweep_settings(preset, policy_mode, env_kwargs)
    policy, mode = apply_policy_mode(policy, mode, strict=policy_mode is not None)
    env_kwargs.setdefault("domain_randomization", domain_randomization)
    resolve_env_class(env_class)(**env_kwargs).close()  # a bad option fails here, naming itself, not in a worker
    cells = [(i * len(phi_arr) + j, v, phi) for i, v in enumerate(v_arr) for j, phi in enumerate(phi_arr)]
    workers = max(1, min(workers or os.cpu_count() or 1, len(cells)))
    # Small chunks keep both cores busy to the end and the progress bar moving.
    chunk = max(1, min(8, len(cells) // (workers * 4) or 1))
    return SweepPlan(
        tuple(
            (policy, cells[k : k + chunk], int(trials), int(seed), env_kwargs, mode, env_class)
            for k in range(0, len(cells), chunk)
        )
    )


def run_sweeps(
    plans: Iterable[SweepPlan], workers: int | None = None, progress: bool = True, desc: str = "sweep"
) -> list[pd.DataFrame]:
    """Fly every plan's jobs in one pool of ``workers`` processes; one trial table per plan.

    One pool for all keeps the cores busy across the plans (no pool starts, no idle tail per
    sweep); the tables are those of the plans swept one by one.
    """
    plans = list(plans)
    jobs = [job for plan in plans for job in plan.jobs]
    results = parallel_map(  # it never starts more processes than there are jobs
        _run_cells,
        jobs,
        max(1, workers or os.cpu_count() or 1),
        progress,
        desc=desc,
        unit="ep",
        weight=lambda job: len(job[1]) * job[2],
    )
    tables, k = [], 0
    for plan in plans:
        rows = [row for result in results[k : k + len(plan.jobs)] for row in result]
        k += len(plan.jobs)
        df = pd.DataFrame(rows, columns=TRIAL_COLUMNS)
        tables.append(df.sort_values(["v_mps", "phi_deg", "trial"], kind="stable").reset_index(drop=True))
    return tables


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
    preset: str = DEFAULT_PRESET,
    policy_mode: str | None = None,
    env_class: str | type | None = None,
) -> pd.DataFrame:
    """Landing trials over a (V, phi) grid, in parallel; one row per trial.

    ``preset`` and ``policy_mode``: see the module docstring (the policy mode defaults to the
    preset's; ``env_kwargs`` override the preset's keywords). ``env_class``: the environment, an
    entry point "module:Class" or a subclass of InvertedLandingEnv (:mod:`invland_lib.envs.factory`).
    """
    plan = plan_sweep(
        policy,
        v_values,
        phi_values,
        trials,
        seed,
        workers,
        domain_randomization,
        env_kwargs,
        preset,
        policy_mode,
        env_class,
    )
    return run_sweeps([plan], workers, progress)[0]


def sweep_inputs(
    policy_spec: str | os.PathLike[str],
    v_values: Iterable[float],
    phi_values: Iterable[float],
    trials: int,
    seed: int,
    domain_randomization: bool = True,
    preset: str = DEFAULT_PRESET,
    policy_mode: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    env_class: str | type | None = None,
) -> dict[str, Any]:
    """What a sweep's tables depend on, as stored in their provenance ``config``: the policy
    (its file's hash), the grid, trials, seed, domain randomization, the preset, the policy mode,
    every simulator option as the environment resolves it, the environment class when it is not
    the bundle's, and the code digest of this module and what it imports
    (:func:`invland_lib.provenance.module_digest`: a plot edit keeps the tables)."""
    from invland_lib.learn.policies import make_policy, policy_sha256
    from invland_lib.provenance import module_digest

    v_arr, phi_arr = np.asarray(list(v_values), float), np.asarray(list(phi_values), float)
    kwargs, mode = sweep_settings(preset, policy_mode, env_kwargs)
    kwargs.setdefault("domain_randomization", domain_randomization)
    _, mode = apply_policy_mode(make_policy(policy_spec), mode, strict=policy_mode is not None)
    cls = resolve_env_class(env_class)
    env = cls(**kwargs)
    env_options = env.options_record()
    env.close()
    custom = {} if env_class is None else {"env_class": entry_point(cls)}
    return json.loads(
        json.dumps(
            {
                **custom,
                "policy_sha256": policy_sha256(policy_spec),
                "v_values": v_arr.tolist(),
                "phi_values": phi_arr.tolist(),
                "trials": trials,
                "seed": seed,
                "domain_randomization": domain_randomization,
                "preset": preset,
                "policy_mode": mode,
                "env_options": env_options,
                "code_digest": module_digest([__name__]),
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
    preset: str = DEFAULT_PRESET,
    policy_mode: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    env_class: str | type | None = None,
    **provenance_extra: Any,
) -> tuple[pd.DataFrame, pd.DataFrame, bool]:
    """Sweep ``policy_spec`` ("scripted", "random" or a policy.zip) and write both tables.

    Returns ``(trials, rates, reused)``. The inputs (:func:`sweep_inputs`: policy file hash,
    grid, trials, seed, domain randomization, preset, policy mode, every simulator option as the
    environment resolved it, and the code digest) are stored as each table's provenance config;
    with ``reuse``, tables made from the same inputs are read back instead of swept again, so a
    change to the simulator, environment or policy code sweeps again.
    """
    from invland_lib.learn.policies import make_policy
    from invland_lib.provenance import provenance, write_parquet_atomic

    v_arr, phi_arr = np.asarray(list(v_values), float), np.asarray(list(phi_values), float)
    inputs = sweep_inputs(
        policy_spec, v_arr, phi_arr, trials, seed, domain_randomization, preset, policy_mode, env_kwargs, env_class
    )
    rates_path, trials_path = Path(rates_path), Path(trials_path)
    if reuse and sweep_status(inputs, rates_path, trials_path)[0]:
        return pd.read_parquet(trials_path), pd.read_parquet(rates_path), True
    policy = make_policy(policy_spec)  # deterministic for a trained policy; sweep() applies the mode
    acting, _ = apply_policy_mode(
        policy, sweep_settings(preset, policy_mode, env_kwargs)[1], strict=policy_mode is not None
    )
    trial_rows = sweep(
        policy,
        v_arr,
        phi_arr,
        trials=trials,
        seed=seed,
        workers=workers,
        domain_randomization=domain_randomization,
        env_kwargs=env_kwargs,
        progress=progress,
        preset=preset,
        policy_mode=policy_mode,
        env_class=env_class,
    )
    rates = landing_rates(trial_rows)
    prov = provenance(
        inputs,
        [seed],
        kind="landing_sweep",
        policy=str(policy_spec),
        policy_describe=acting.describe(),
        workers=workers,
        **provenance_extra,
    )
    write_parquet_atomic(trial_rows, trials_path, prov)
    write_parquet_atomic(rates, rates_path, prov)
    return trial_rows, rates, False


# Rate column -> trial column it averages; the optional ones are used when the trials have them
# (sweeps always do; older or other trial tables may not).
_RATE_COLUMNS = {
    "four_leg_rate": "four_leg",
    "two_leg_rate": "two_leg",
    "four_leg_rate_paper": "four_leg_paper",
    "two_leg_rate_paper": "two_leg_paper",
    "four_leg_rate_authors": "four_leg_authors",
    "two_leg_rate_authors": "two_leg_authors",
    "body_contact_rate": "body_contact",
    "prop_contact_rate": "prop_contact",
    "trigger_rate": "triggered",
    "diverged_rate": "diverged",
    "mean_tau_trg_s": "tau_trg_s",
    "mean_my_nmm": "my_nmm",
    "mean_vz_trg_mps": "vz_trg_mps",
    "mean_vx_trg_mps": "vx_trg_mps",
    "mean_reward": "reward",
}


def landing_rates(trials: pd.DataFrame) -> pd.DataFrame:
    """Per (V, phi) cell: landing rates (as the trials' landing class says, and under both the
    paper's and the authors' classes, docs/reference.md §9.2), contact and trigger rates, mean
    trigger tau, My and velocity, mean reward, trial count, the policy mode, and the count and
    rate of trials whose physics diverged (``n_diverged``, ``diverged_rate``; such a trial is no
    landing of any class, docs/reference.md §11.1).

    ``std_tau_trg_landed_s`` is the standard deviation of the tau seen at the trigger over the
    cell's four-leg trials (NaN with fewer than two): the authors' per-cell flip statistics cover
    successful trials only (docs/reference.md §9.2), and its median over cells is about 3.5 ms in
    their data (§10.3)."""
    g = trials.groupby(["v_mps", "phi_deg"], sort=True)
    aggs = {name: (col, "mean") for name, col in _RATE_COLUMNS.items() if col in trials.columns}
    if "diverged" in trials.columns:  # the count too: a sweep's tables should show zero
        aggs["n_diverged"] = ("diverged", "sum")
    out = g.agg(n=("trial", "size"), **aggs).reset_index()
    if "tau_trg_s" in trials.columns and "four_leg" in trials.columns:
        landed = trials[trials["four_leg"].astype(bool)].groupby(["v_mps", "phi_deg"])["tau_trg_s"].std()
        cells = pd.MultiIndex.from_frame(out[["v_mps", "phi_deg"]])
        out["std_tau_trg_landed_s"] = landed.reindex(cells).to_numpy(float)
    if "policy_mode" in trials.columns:
        out["policy_mode"] = g["policy_mode"].agg(lambda m: "+".join(sorted(set(map(str, m))))).to_numpy()
    return out


def summarize_rates(rates: pd.DataFrame) -> dict[str, float]:
    """Grid-wide figures in the paper's terms (docs/reference.md §8.3), of ``four_leg_rate`` (the
    sweep's landing class); with the authors' classes in the table, also their mean."""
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
        **(
            {
                "mean_four_leg_rate_paper": float(rates["four_leg_rate_paper"].mean()),
                "mean_four_leg_rate_authors": float(rates["four_leg_rate_authors"].mean()),
            }
            if "four_leg_rate_authors" in rates.columns and "four_leg_rate_paper" in rates.columns
            else {}
        ),
    }


def all_or_nothing_share(rates: pd.DataFrame) -> float:
    """The share of cells whose ``four_leg_rate`` is exactly 0 or 1 (about 13 % in the authors'
    Fig. 4a data, docs/reference.md §10.3: a map of many such cells has too little spread)."""
    r = rates["four_leg_rate"].to_numpy(float)
    return float(np.mean((r == 0.0) | (r == 1.0)))


def nearest_cell_rates(rates: pd.DataFrame, trials_df: pd.DataFrame) -> pd.DataFrame:
    """Each real trial with the simulated rates of its nearest (V, phi) cell.

    A trial outside the simulated grid (beyond half a grid step from its edge) gets NaN rates.
    """
    v = np.unique(rates["v_mps"].to_numpy(float))
    phi = np.unique(rates["phi_deg"].to_numpy(float))
    dv = float(np.min(np.diff(v))) if v.size > 1 else 0.1
    dphi = float(np.min(np.diff(phi))) if phi.size > 1 else 2.0
    indexed = rates.set_index(["v_mps", "phi_deg"])
    out = []
    for _, trial in trials_df.iterrows():
        tv, tp = float(trial["V_mps"]), float(trial["phi_deg"])
        cv, cp = float(v[np.argmin(np.abs(v - tv))]), float(phi[np.argmin(np.abs(phi - tp))])
        inside = (v[0] - dv / 2 <= tv <= v[-1] + dv / 2) and (phi[0] - dphi / 2 <= tp <= phi[-1] + dphi / 2)
        row = {
            "trial_id": trial.get("trial_id", ""),
            "V_mps": tv,
            "phi_deg": tp,
            "outcome": trial["outcome"],
            "cell_v_mps": cv,
            "cell_phi_deg": cp,
            "inside_grid": bool(inside),
        }
        for col in ("four_leg_rate", "two_leg_rate", "n"):
            val = indexed[col].get((cv, cp), math.nan) if col in indexed else math.nan
            row[f"sim_{col}"] = float(val) if inside and val is not None else math.nan
        out.append(row)
    return pd.DataFrame(out)
