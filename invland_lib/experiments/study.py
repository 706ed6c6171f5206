"""Studies: a grid of training runs, sweeps and per-condition baselines, run as Ray tasks.

A study YAML crosses preset x gear x seed x method (``sac``, ``ephe``, ``pgpe``)::

    name: legs
    grid:
      preset: [paper]            # invland_lib.envs.presets names
      optional_preset: [authors_gazebo]  # included only where that preset exists
      gear: [NL, NS, WL, WS, XNL, XNS]
      seed: [0, 1, 2]
      method: [sac]
    sac: {config: paper, episodes: 3000}                   # a training task per (preset, gear, seed)
    tensorboard: runs/tb/legs    # optional: each training task also logs to TensorBoard in <dir>/<task id>
    sweep: {v: {min: 1.5, max: 3.5, n: 21}, phi: [30, 60, 90], trials: 30, seed: 0}
    per_condition: {v: ..., phi: ..., eval_landings: 20}   # ephe/pgpe: one task per cell and seed

Tasks: ``train`` (SAC, :func:`invland_lib.learn.training.train`), ``sweep`` (of that run's policy,
when a ``sweep`` section is given; it waits for its training task), and ``ephe`` / ``pgpe`` (one
:func:`invland_lib.learn.percondition.run_condition` per cell; the seed is the run index, which picks the
start threshold, docs/reference.md §13). Every task writes into ``<out>/<task id>/`` and finishes
by writing ``done.json`` with its config; a re-run skips a task whose ``done.json`` has the same
config and refuses one whose config differs. An interrupted training task resumes from its
checkpoint (``train`` does that). All rows gather into ``<out>/results.parquet``, and every sweep's
per-cell rates into ``<out>/sweep_rates.parquet``, with provenance. With ``tensorboard: DIR`` each
training task also logs its episodes to TensorBoard in ``DIR/<task id>`` (not part of its config).

Batched seeds: training tasks whose configs differ only in the seed run together in one Ray task,
one process with one stacked update per env step (:func:`invland_lib.learn.training.train_many`,
the same results as one run per seed), when there are more of them than CPUs: they are split into
as many groups as the cluster has CPUs (:func:`train_groups`), so no core idles for the batching.
Each seed still has its own directory, log, checkpoints, policy and marker. ``batch_seeds=False``
(``invland study --no-batch``) runs one training task per seed.

Ray: by default an embedded local Ray with this machine's cores (nothing to start by hand);
``address`` (or ``RAY_ADDRESS``) joins a running cluster, whose nodes must have this package
installed. Every input is checked before Ray starts: unknown keys, gears, presets or methods, an
empty grid, an unreachable address.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, ClassVar

import numpy as np
import pandas as pd
import yaml
from pydantic import AfterValidator, BeforeValidator, Field, field_validator

from invland_lib.envs.presets import PRESETS, preset_kwargs
from invland_lib.extras import require
from invland_lib.learn.percondition import METHODS as PER_CONDITION_METHODS
from invland_lib.learn.training import flatten_keys
from invland_lib.provenance import provenance, write_json_atomic, write_parquet_atomic
from invland_lib.schema import Config, Real, integer, one_of, validate
from invland_lib.sim.params import GEAR_PRESETS

METHODS: tuple[str, ...] = ("sac", *PER_CONDITION_METHODS)
MARKER = "done.json"
SWEEP_RATES = "sweep_rates.parquet"  # every finished sweep's per-cell rates, next to results.parquet
# docs/reference.md §8.3: the Fig. 4a grid; 30 trials per cell in the paper's text.
_PAPER_V = {"min": 1.5, "max": 3.5, "n": 21}
_PAPER_PHI = {"min": 30.0, "max": 90.0, "n": 17}


class StudyError(ValueError):
    """A study file or option that cannot be used; the message names the key or option."""


# ------------------------------------------------------------------------------- the spec
class _Section(Config):
    key_word: ClassVar[str] = "key"


def _as_list(value: Any) -> Any:
    """A single value stands for a list of one; None is no value."""
    if value is None:
        raise ValueError("is required")
    return value if isinstance(value, list) else [value]


def _not_empty(values: list) -> list:
    if not values:
        raise ValueError("must not be empty (the study would have no tasks)")
    return values


def _distinct(values: list) -> list:
    if len(set(map(str, values))) != len(values):
        raise ValueError(f"lists a value twice: {values!r}")
    return values


def _axis(item: Any) -> Any:
    """A grid axis: a list (or one value) of ``item``, not empty, no value twice."""
    return Annotated[list[item], BeforeValidator(_as_list), AfterValidator(_not_empty), AfterValidator(_distinct)]


class _Range(_Section):
    min: Real
    max: Real
    n: integer(ge=1)


def _expand(spec: Any) -> Any:
    """``{min, max, n}``: n evenly spaced values (rounded to 0.1 mm/s, 1e-4 deg); a list as it is."""
    if isinstance(spec, dict):
        r = _Range.model_validate(spec)
        return np.round(np.linspace(float(r.min), float(r.max), r.n), 4).tolist()
    return spec


#: A list of numbers, or {min, max, n} for n evenly spaced values; the values as floats.
Values = Annotated[
    list[Real],
    BeforeValidator(_expand),
    AfterValidator(_not_empty),
    AfterValidator(lambda values: [float(v) for v in values]),
]


def _empty_if_none(value: Any) -> Any:
    return {} if value is None else value


class StudyGrid(_Section):
    preset: _axis(Annotated[str, one_of(lambda: sorted(PRESETS))]) = ["paper"]
    # included only where that preset exists (a note otherwise)
    optional_preset: Annotated[list[str], BeforeValidator(lambda v: [] if v is None else _as_list(v))] = []
    gear: _axis(Annotated[str, one_of(lambda: sorted(GEAR_PRESETS))]) = ["NL"]
    seed: _axis(integer(ge=0)) = [0]
    method: _axis(Annotated[str, one_of(METHODS)])


class SacSpec(_Section):
    """The training task per (preset, gear, seed): a train config and its run length."""

    config: str = "paper"
    episodes: integer(ge=1) | None = None  # None: the config's own
    checkpoint_every: integer(ge=1) | None = None


class SweepSpec(_Section):
    v: Values = Field(default_factory=lambda: _expand(_PAPER_V))
    phi: Values = Field(default_factory=lambda: _expand(_PAPER_PHI))
    trials: integer(ge=1) = 30
    seed: integer() = 0


class PerConditionSpec(_Section):
    v: Values = Field(default_factory=lambda: _expand(_PAPER_V))
    phi: Values = Field(default_factory=lambda: _expand(_PAPER_PHI))
    eval_landings: integer(ge=1) = 20
    max_episodes: integer(ge=1) = 15


def _section(cls: type) -> Any:
    return Annotated[cls | None, BeforeValidator(_empty_if_none)]


class StudySpec(_Section):
    """A study file (module docstring); a section given (even empty) is in ``model_fields_set``."""

    name: str | None = None  # default: the file's stem
    description: str = ""
    out: str | None = None
    tensorboard: Annotated[str, Field(min_length=1)] | None = None
    grid: StudyGrid
    sac: _section(SacSpec) = None
    sweep: _section(SweepSpec) = None
    per_condition: _section(PerConditionSpec) = None

    @field_validator("name")
    @classmethod
    def _name(cls, name: str | None) -> str | None:
        if name is not None and (not name or "/" in name):
            raise ValueError(f"name must be a non-empty string without '/', got {name!r}")
        return name


@dataclass(frozen=True)
class Task:
    """One unit of work. ``config`` is everything its result depends on (compared on re-runs)."""

    task_id: str
    kind: str  # "train" | "sweep" | "ephe" | "pgpe"
    config: dict[str, Any]
    depends_on: str | None = None
    # Where a training task also logs TensorBoard events; not part of ``config`` (it changes no result).
    tensorboard_dir: str | None = None

    def out_dir(self, root: Path) -> Path:
        return root / self.task_id


@dataclass
class Study:
    name: str
    description: str
    tasks: list[Task]
    spec: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    out: str | None = None


def parse_study(raw: dict[str, Any], source: str = "study") -> Study:
    """Check a study mapping (:class:`StudySpec`) and expand it into tasks. Every error is a :class:`StudyError`."""
    from invland_lib.experiments.efficiency import condition_seed
    from invland_lib.learn.training import ConfigError, load_config

    if not isinstance(raw, dict):
        raise StudyError(f"{source} must be a mapping at the top level")
    if not raw.get("grid"):
        raise StudyError(f"{source} has no grid")
    spec = validate(StudySpec, raw, source, StudyError)
    grid = spec.grid
    notes: list[str] = []
    presets = list(grid.preset)
    for p in grid.optional_preset:
        if p in PRESETS:
            presets = presets + [p] if p not in presets else presets
        else:
            notes.append(f"optional preset {p!r} is not defined here (known: {sorted(PRESETS)}); skipped")
    gears, seeds, methods = grid.gear, grid.seed, grid.method

    tensorboard = spec.tensorboard
    sac = spec.sac or SacSpec()
    pc = spec.per_condition or PerConditionSpec()
    if spec.sac is not None and "sac" not in methods:
        notes.append("the sac section is unused: grid.method has no 'sac'")
    if spec.sweep is not None and "sac" not in methods:
        raise StudyError("sweep sweeps trained SAC policies, but grid.method has no 'sac'")

    tasks: list[Task] = []
    if "sac" in methods:
        try:
            base = load_config(sac.config)
        except (ConfigError, FileNotFoundError) as err:
            raise StudyError(f"sac.config: {err}") from None
        episodes = base.episodes if sac.episodes is None else sac.episodes
        ckpt = base.checkpoint_every if sac.checkpoint_every is None else sac.checkpoint_every
        sweep_cfg = None
        if spec.sweep is not None:
            sweep_cfg = {
                "v_values": spec.sweep.v,
                "phi_values": spec.sweep.phi,
                "trials": spec.sweep.trials,
                "seed": spec.sweep.seed,
            }
        for preset in presets:
            for gear in gears:
                for seed in seeds:
                    env = {**base.env, **preset_kwargs(preset), "gear": gear}
                    try:
                        cfg = base.replace(env=env, episodes=episodes, checkpoint_every=ckpt, torch_threads=1)
                    except ConfigError as err:
                        raise StudyError(f"sac with preset {preset!r}, gear {gear!r}: {err}") from None
                    common = {"method": "sac", "preset": preset, "gear": gear, "seed": seed}
                    tid = f"sac/{preset}/{gear}/seed{seed}"
                    train_cfg = {**common, "train_config": _jsonable(cfg.to_dict())}
                    tb = str(Path(tensorboard) / tid) if tensorboard else None
                    tasks.append(Task(f"{tid}/train", "train", train_cfg, tensorboard_dir=tb))
                    if sweep_cfg is not None:
                        tasks.append(
                            Task(
                                f"{tid}/sweep",
                                "sweep",
                                {**common, **sweep_cfg, "env": _jsonable(preset_kwargs(preset, gear=gear))},
                                depends_on=f"{tid}/train",
                            )
                        )
    per_condition_methods = [m for m in methods if m in PER_CONDITION_METHODS]
    if spec.per_condition is not None and not per_condition_methods:
        notes.append("the per_condition section is unused: grid.method has no 'ephe' or 'pgpe'")
    if per_condition_methods:
        v_values, phi_values = pc.v, pc.phi
        eval_landings, max_episodes = pc.eval_landings, pc.max_episodes
        for method in per_condition_methods:
            for preset in presets:
                for gear in gears:
                    for seed in seeds:
                        for i, v in enumerate(v_values):
                            for j, phi in enumerate(phi_values):
                                cell = i * len(phi_values) + j
                                cfg = {
                                    "method": method,
                                    "preset": preset,
                                    "gear": gear,
                                    "seed": seed,
                                    "v_mps": v,
                                    "phi_deg": phi,
                                    "run": seed,
                                    "run_seed": condition_seed(seed, cell),
                                    "eval_landings": eval_landings,
                                    "max_episodes": max_episodes,
                                    "env": _jsonable(preset_kwargs(preset, gear=gear)),
                                }
                                tid = f"{method}/{preset}/{gear}/seed{seed}/v{v:.3f}_phi{phi:.3f}"
                                tasks.append(Task(tid, method, cfg))
    if not tasks:
        raise StudyError(f"{source} expands to no tasks")
    ids = [t.task_id for t in tasks]
    if len(set(ids)) != len(ids):
        raise StudyError("two tasks share an id: the grid lists a value twice (e.g. 1.5 and 1.50 in v)")
    name = Path(source).stem if spec.name is None else spec.name
    if not name or "/" in name:
        raise StudyError(f"name must be a non-empty string without '/', got {name!r}")
    spec_json = json.loads(json.dumps(raw, default=str))
    return Study(name, spec.description, tasks, spec_json, notes, spec.out)


def read_study_yaml(path: str | os.PathLike[str]) -> Any:
    """The parsed YAML of a study file (grid or search); a missing file or bad YAML is an error naming it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"study file not found: {path}")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise StudyError(f"study {path} is not valid YAML: {err}") from None


def load_study(path: str | os.PathLike[str]) -> Study:
    """Read and check a study YAML (see the module docstring)."""
    raw = read_study_yaml(path)
    return parse_study(raw if raw is not None else {}, source=str(path))


def _jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON data (a dataclass in a preset becomes its fields)."""

    def default(o: Any) -> Any:
        return dataclasses.asdict(o) if dataclasses.is_dataclass(o) else str(o)

    return json.loads(json.dumps(obj, default=default))


# ----------------------------------------------------------------------------- task state
def task_state(task: Task, root: Path) -> str:
    """``done`` (marker with this config), ``pending`` (no marker); a marker with another config
    is a :class:`StudyError` (a re-run must not overwrite results made from other inputs)."""
    marker = task.out_dir(root) / MARKER
    if not marker.exists():
        return "pending"
    try:
        stored = json.loads(marker.read_text())
        config = stored["config"]
    except (ValueError, KeyError, TypeError) as err:
        raise StudyError(f"corrupt completion marker {marker}: {err}; delete it to re-run the task") from None
    if config != task.config:
        a, b = flatten_keys(config), flatten_keys(task.config)
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        raise StudyError(f"{marker} was made with a different config ({', '.join(diff)}); use another --out")
    return "done"


def execute_task(task: Task, root: str | os.PathLike[str], _dependency: Any = None) -> dict[str, Any]:
    """Run one task into ``<root>/<task id>/`` and write its marker last; returns its summary row.

    ``_dependency`` is the upstream task's result; Ray passes it so that a sweep starts only after
    its training run has finished.
    """
    out = task.out_dir(Path(root))
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cfg = task.config
    if task.kind == "train":
        summary = _run_train(cfg, out, task.tensorboard_dir)
    elif task.kind == "sweep":
        summary = _run_sweep(cfg, out, task.out_dir(Path(root)).parent / "train" / "policy.zip")
    elif task.kind in PER_CONDITION_METHODS:
        summary = _run_per_condition(cfg, out)
    else:
        raise StudyError(f"unknown task kind {task.kind!r}")
    return _finish(task, out, summary, t0)


def _finish(task: Task, out: Path, summary: dict[str, Any], t0: float) -> dict[str, Any]:
    """Record the task's wall time and write its marker, last (the task counts as done from here)."""
    summary["task_wall_s"] = time.perf_counter() - t0
    write_json_atomic(out / MARKER, {"config": task.config, "summary": summary, "task_id": task.task_id})
    return summary


def execute_train_group(tasks: list[Task], root: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """Run training tasks that differ only in their seeds as one batched process; returns
    ``{task id: summary row}``. Each task's directory and marker are what :func:`execute_task`
    writes for it (``batch_seeds`` in its summary names the seeds it trained with)."""
    from invland_lib.learn.training import TrainConfig, train_many

    if len(tasks) == 1:
        return {tasks[0].task_id: execute_task(tasks[0], root)}
    if any(t.kind != "train" or t.tensorboard_dir for t in tasks) or len({_seedless(t) for t in tasks}) != 1:
        raise StudyError(f"tasks {[t.task_id for t in tasks]} cannot train as one batch")
    outs = [t.out_dir(Path(root)) for t in tasks]
    for out in outs:
        out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    seeds = [int(t.config["seed"]) for t in tasks]
    train_many(TrainConfig(**tasks[0].config["train_config"]), seeds, outs, progress=False)
    return {
        t.task_id: _finish(t, out, {**_train_summary(out, out / "policy.zip"), "batch_seeds": seeds}, t0)
        for t, out in zip(tasks, outs)
    }


def _seedless(task: Task) -> str:
    """What must agree between training tasks that share a batch: everything but the seed."""
    return json.dumps({k: v for k, v in task.config.items() if k != "seed"}, sort_keys=True)


def train_groups(tasks: list[Task], cpus: int) -> list[list[Task]]:
    """Split pending training tasks into batches for :func:`execute_train_group`.

    Tasks batch only with tasks that differ from them in the seed alone, FastSAC ones without
    TensorBoard (the batched trainer's scope). With no more such tasks than ``cpus``, each runs on
    its own (a free core beats batching); otherwise each set is cut into about its share of the
    ``cpus`` groups, of near-equal size, in task order.
    """
    if cpus < 1:
        raise StudyError(f"cpus must be >= 1, got {cpus!r}")
    sets: dict[str, list[Task]] = {}
    singles: list[list[Task]] = []
    for t in tasks:
        batchable = t.kind == "train" and not t.tensorboard_dir and t.config["train_config"].get("algo") == "fast_sac"
        if batchable:
            sets.setdefault(_seedless(t), []).append(t)
        else:
            singles.append([t])
    n = sum(len(v) for v in sets.values())
    groups: list[list[Task]] = []
    for members in sets.values():
        if n <= cpus:
            groups += [[t] for t in members]
            continue
        k = max(1, min(len(members), round(len(members) * cpus / n)))
        size, extra = divmod(len(members), k)
        start = 0
        for i in range(k):
            stop = start + size + (1 if i < extra else 0)
            groups.append(members[start:stop])
            start = stop
    return groups + singles


def _run_train(cfg: dict[str, Any], out: Path, tensorboard_dir: str | None = None) -> dict[str, Any]:
    from invland_lib.learn.training import TrainConfig, train

    config = TrainConfig(**cfg["train_config"])
    policy = train(config, cfg["seed"], out, progress=False, tensorboard_dir=tensorboard_dir)
    return _train_summary(out, policy)


def _train_summary(out: Path, policy: Path) -> dict[str, Any]:
    from invland_lib.learn.training import read_log

    log = read_log(out)
    tail = log.tail(min(500, len(log)))
    return {
        "episodes": len(log),
        "total_steps": int(log["total_steps"].iloc[-1]),
        "reward_last500": float(tail["reward"].mean()),
        "four_leg_last500": float(tail["four_leg"].mean()),
        "train_wall_s": float(log["wall_s"].iloc[-1]),
        "policy": str(policy),
    }


def _run_sweep(cfg: dict[str, Any], out: Path, policy_path: Path) -> dict[str, Any]:
    from invland_lib.eval.sweep import landing_rates, summarize_rates, sweep
    from invland_lib.learn.policies import SACPolicy

    if not policy_path.exists():
        raise FileNotFoundError(f"sweep needs the trained policy {policy_path}, which is missing")
    policy = SACPolicy.load(policy_path)
    trials = sweep(
        policy,
        cfg["v_values"],
        cfg["phi_values"],
        trials=cfg["trials"],
        seed=cfg["seed"],
        workers=1,
        env_kwargs=cfg["env"],
        progress=False,
    )
    rates = landing_rates(trials)
    prov = provenance(cfg, [cfg["seed"]], kind="study_sweep", policy=str(policy_path))
    write_parquet_atomic(trials, out / "trials.parquet", prov)
    write_parquet_atomic(rates, out / "rates.parquet", prov)
    return {**summarize_rates(rates), "policy": str(policy_path)}


def _run_per_condition(cfg: dict[str, Any], out: Path) -> dict[str, Any]:
    from invland_lib.experiments.efficiency import condition_run

    result = condition_run(cfg)
    summary = result.summary()
    write_parquet_atomic(result.rollouts, out / "rollouts.parquet", provenance(cfg, [cfg["run_seed"]], kind="rollouts"))
    return summary


# ----------------------------------------------------------------------------------- Ray
def check_address(address: str, timeout_s: float = 3.0) -> None:
    """Fail fast, naming the option, when a Ray address cannot be reached (TCP connect, short timeout).

    ``host:port`` (a GCS address) and ``ray://host:port`` (Ray Client) are checked; ``auto`` is left to Ray.
    """
    if address == "auto":
        return
    if address.startswith("ray://"):
        import importlib.util

        if importlib.util.find_spec("grpc") is None:
            raise StudyError(
                f"--address {address!r} uses Ray Client (ray://), which needs ray[client] (not installed); "
                "give the cluster's host:port instead"
            )
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise StudyError(f"--address must be host:port, ray://host:port or auto, got {address!r}")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as err:
        raise StudyError(f"--address {address!r} is unreachable ({err}); is a Ray cluster running there?") from None


def _init_ray(address: str | None, num_cpus: int | None) -> bool:
    """Start or join Ray; returns True if this call started it (and so should shut it down)."""
    ray = require("ray", "invland study")

    if ray.is_initialized():
        return False
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=num_cpus or os.cpu_count() or 1, include_dashboard=False, log_to_driver=False)
    return True


def plan(study: Study, out: str | os.PathLike[str]) -> pd.DataFrame:
    """The tasks with their state in ``out`` (what ``--dry-run`` prints); checks every marker."""
    root = Path(out)
    rows = []
    for t in study.tasks:
        rows.append(
            {
                "task_id": t.task_id,
                "kind": t.kind,
                "state": task_state(t, root),
                "depends_on": t.depends_on or "",
                "resumes": t.kind == "train" and (t.out_dir(root) / "checkpoint" / "state.json").exists(),
            }
        )
    return pd.DataFrame(rows)


def run_study(
    study: Study | str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    address: str | None = None,
    num_cpus: int | None = None,
    progress: bool = True,
    batch_seeds: bool = True,
) -> pd.DataFrame:
    """Run every unfinished task of ``study`` on Ray and gather all rows into ``<out>/results.parquet``.

    ``address`` (default: ``RAY_ADDRESS``) joins a running cluster; otherwise a local Ray starts with
    ``num_cpus`` (default: this machine's cores). ``batch_seeds`` trains seeds that share a config
    together when there are more of them than CPUs (module docstring). Failed tasks get
    ``status = "failed"`` and their error; the others still run. Returns the results table.
    """
    if not isinstance(study, Study):
        study = load_study(study)
    root = Path(out if out is not None else (study.out or Path("runs") / "studies" / study.name))
    if num_cpus is not None and (isinstance(num_cpus, bool) or not isinstance(num_cpus, int) or num_cpus < 1):
        raise StudyError(f"--num-cpus must be a positive integer, got {num_cpus!r}")
    address = address or os.environ.get("RAY_ADDRESS") or None
    states = plan(study, root)  # before Ray starts: a mismatched marker is an error here
    if address:
        check_address(address)
    ray = require("ray", "invland study")

    by_id = {t.task_id: t for t in study.tasks}
    state = dict(zip(states.task_id, states.state))
    rows: dict[str, dict[str, Any]] = {}
    for tid, st in state.items():
        if st == "done":
            stored = json.loads((by_id[tid].out_dir(root) / MARKER).read_text())
            rows[tid] = {"status": "skipped", **stored["summary"]}
    todo = len(study.tasks) - len(rows)
    started = _init_ray(address, num_cpus) if todo else False  # nothing left to do: no Ray at all
    remote = ray.remote(num_cpus=1, max_retries=0)(execute_task)
    remote_group = ray.remote(num_cpus=1, max_retries=0)(execute_train_group)
    cluster_cpus = ray.cluster_resources().get("CPU") if ray.is_initialized() else None
    todo_tasks = [t for t in study.tasks if state[t.task_id] != "done"]
    trains = [t for t in todo_tasks if t.kind == "train"]
    groups = train_groups(trains, int(cluster_cpus or 1)) if batch_seeds else [[t] for t in trains]
    refs: dict[str, Any] = {}
    pending: dict[Any, list[str]] = {}  # ref -> the task ids it finishes
    for g in groups:
        ref = remote_group.remote(g, str(root)) if len(g) > 1 else remote.remote(g[0], str(root), None)
        pending[ref] = [t.task_id for t in g]
        refs.update({t.task_id: ref for t in g})
    for t in todo_tasks:  # upstream (training) tasks are submitted above
        if t.kind == "train":
            continue
        dep = refs.get(t.depends_on) if t.depends_on else None
        refs[t.task_id] = remote.remote(t, str(root), dep)
        pending[refs[t.task_id]] = [t.task_id]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(study.tasks), initial=len(rows), desc=study.name, unit="task", dynamic_ncols=True)
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            tids = pending.pop(ready[0])
            try:
                result = ray.get(ready[0])
                for tid in tids:
                    rows[tid] = {"status": "done", **(result[tid] if len(tids) > 1 else result)}
            except Exception as err:  # a task's own error, wrapped by Ray
                cause = getattr(err, "cause", None) or err
                for tid in tids:
                    rows[tid] = {"status": "failed", "error": f"{type(cause).__name__}: {cause}"}
            if bar is not None:
                bar.update(len(tids))
    finally:
        if bar is not None:
            bar.close()
        if started:
            ray.shutdown()
    table = _results_table(study, root, rows)
    prov = provenance(
        study.spec,
        sorted({t.config.get("seed") for t in study.tasks}),
        kind="study",
        study=study.name,
        ray={"version": ray.__version__, "address": address or "local", "cluster_cpus": cluster_cpus},
        batch_seeds=batch_seeds,
        notes=study.notes,
    )
    write_parquet_atomic(table, root / "results.parquet", prov)
    rates = gather_sweep_rates(table)
    if rates is not None:
        write_parquet_atomic(rates, root / SWEEP_RATES, {**prov, "kind": "study_sweep_rates"})
    return table


def gather_sweep_rates(table: pd.DataFrame) -> pd.DataFrame | None:
    """Every finished sweep's per-cell rates (its ``rates.parquet``) in one table, with the task's
    ``task_id, preset, gear, seed`` first; None when the study has no finished sweep. A missing
    rates file of a finished sweep is an error (the study directory is incomplete)."""
    sweeps = table[(table["kind"] == "sweep") & table["status"].isin(["done", "skipped"])]
    if sweeps.empty:
        return None
    parts = []
    for row in sweeps.itertuples():
        path = Path(row.out_dir) / "rates.parquet"
        if not path.is_file():
            raise FileNotFoundError(f"sweep {row.task_id} is marked done but {path} is missing")
        rates = pd.read_parquet(path)
        for i, (col, value) in enumerate((("task_id", row.task_id), ("preset", row.preset), ("gear", row.gear))):
            rates.insert(i, col, value)
        rates.insert(3, "seed", int(row.seed))
        parts.append(rates)
    return pd.concat(parts, ignore_index=True)


def _results_table(study: Study, root: Path, rows: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """One row per task. ``seed`` is the run's seed (for a sweep: its training task's seed, since
    the sweep's own ``seed`` key is the sweep seed, in ``sweep_seed``)."""
    by_id = {t.task_id: t for t in study.tasks}
    records = []
    for t in study.tasks:
        is_sweep = t.kind == "sweep" and t.depends_on in by_id
        base = {
            "task_id": t.task_id,
            "kind": t.kind,
            "method": t.config["method"],
            "preset": t.config["preset"],
            "gear": t.config["gear"],
            "seed": by_id[t.depends_on].config["seed"] if is_sweep else t.config["seed"],
            "out_dir": str(t.out_dir(root)),
        }
        if is_sweep:
            base["sweep_seed"] = t.config["seed"]
        row = {**rows.get(t.task_id, {"status": "failed", "error": "not run"})}
        for key in ("method", "seed"):  # the task's own keys win over a summary's copies
            row.pop(key, None)
        records.append({**base, **row})
    df = pd.DataFrame(records)
    if "error" not in df:
        df["error"] = ""
    df["error"] = df["error"].fillna("").astype(str)
    for col in df.columns:  # a column that some kinds lack holds NaN; keep parquet types uniform
        if df[col].dtype != object:
            continue
        present = df[col].map(lambda x: not (x is None or (isinstance(x, float) and math.isnan(x))))
        if all(isinstance(x, (bool, np.bool_)) for x in df[col][present]):
            df[col] = df[col].where(present, None).astype("boolean")
        else:
            df[col] = df[col].where(present, None).map(lambda x: x if x is None else str(x))
    return df
