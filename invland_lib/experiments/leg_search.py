"""Legs by search: an Optuna search over continuous landing-gear designs, its trials run as Ray tasks.

A search study YAML (``invland study studies/leg_search.yaml``; a study with a ``search`` section)::

    name: leg_search
    results: data/studies/leg_search   # also write the results tables here (optional)
    search:
      trials: 8                 # completed trials wanted, the presets' included
      batch: 2                  # trials proposed and run together per round
      sampler_seed: 0
      presets: [NL, NS, WL, WS, XNL, XNS]   # flown first, as trials (docs/reference.md §1)
      target_surface_deg: 135   # the objective's surface
      bounds: {leg_angle_deg: [0, 60], ...} # optional: narrower than LEG_DESIGN_BOUNDS
    train: {config: surfaces_quick, episodes: 1500, seed: 0}
    sweep: {v: {min: 1.5, max: 3.5, n: 6}, phi: {min: 30, max: 90, n: 5}, trials: 10, seed: 0,
            surfaces: [90, 135, 180]}

A design is a leg angle, a leg length and a hip stiffness within
:data:`invland_lib.sim.params.LEG_DESIGN_BOUNDS` (docs/reference.md §1.1; the stiffness on a log
scale). Each trial trains one short policy with that gear (the ``train`` config, e.g. over 90-180
deg surfaces) and sweeps it over the coarse grid at every ``sweep.surfaces`` angle; the objective
is the mean four-leg rate over the grid on ``target_surface_deg``.

Proposals: Optuna's TPE sampler, after the presets (its start-up trials), batch by batch: each
round asks ``batch`` designs, runs them side by side and tells their values. The sampler of a
round is seeded with ``sampler_seed`` plus the number of completed trials, so a round's proposals
depend only on the trials before it and a resumed search proposes what an uninterrupted one would.

Resume: the Optuna study lives in ``<out>/optuna.journal`` (a journal file). Each design's work goes
into ``<out>/designs/<design id>/`` (the id is a digest of the design and the trial settings),
which ends by writing ``done.json``: a rerun reads a done design's marker instead of running it
again, and an interrupted design's training resumes from its checkpoint. Trials left running by an
interrupt are marked failed and their designs asked again, first. A rerun with other settings is
refused (``<out>/search.json``).

Results: ``<out>/results.parquet`` (one row per completed trial: design, objective, per-surface
means, training figures, wall times) and ``<out>/sweep_rates.parquet`` (per trial, surface and
cell), with provenance (the spec, Optuna's and Ray's versions, the git commit and code digest).
Ray: embedded by default, ``address`` joins a cluster (:func:`invland_lib.experiments.study.check_address`).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from invland_lib.experiments.study import StudyError, Values, _init_ray, check_address, read_study_yaml
from invland_lib.extras import require
from invland_lib.provenance import provenance, write_json_atomic, write_parquet_atomic
from invland_lib.sim.params import GEAR_PRESETS, LEG_DESIGN_BOUNDS, RobotParams, check_leg_design
from invland_lib.sim.surface import check_surface_angle

MARKER = "done.json"
SPEC_FILE = "search.json"
JOURNAL = "optuna.journal"
SWEEP_RATES = "sweep_rates.parquet"
PARAMS = tuple(LEG_DESIGN_BOUNDS)  # leg_angle_deg, leg_length_m, hip_stiffness_nm_per_rad
LOG_SCALE = {"hip_stiffness_nm_per_rad"}  # a spring's effect goes with its ratio, not its difference
DEFAULT_STIFFNESS = RobotParams().hip_stiffness_nm_per_rad  # the presets' (docs/reference.md §1)
_TOP = {"name", "description", "out", "results", "search", "train", "sweep"}
_SEARCH = {"trials", "batch", "sampler_seed", "presets", "target_surface_deg", "bounds"}
_TRAIN = {"config", "episodes", "seed", "checkpoint_every"}
_SWEEP = {"v", "phi", "trials", "seed", "surfaces"}


@dataclass
class LegSearch:
    """A checked search study (see the module docstring)."""

    name: str
    description: str
    trials: int
    batch: int
    sampler_seed: int
    presets: list[str]
    target_surface_deg: float
    bounds: dict[str, tuple[float, float]]
    train: dict[str, Any]
    sweep: dict[str, Any]
    spec: dict[str, Any] = field(default_factory=dict)
    out: str | None = None
    results: str | None = None

    def settings(self) -> dict[str, Any]:
        """What every trial's result depends on besides its design (part of each design's id)."""
        return {"train": self.train, "sweep": self.sweep, "target_surface_deg": self.target_surface_deg}


def is_search_study(raw: Any) -> bool:
    """Whether a study mapping is a search (it has a ``search`` section)."""
    return isinstance(raw, dict) and "search" in raw


def _mapping(raw: dict[str, Any], key: str, allowed: set[str]) -> dict[str, Any]:
    sec = raw.get(key) or {}
    if not isinstance(sec, dict):
        raise StudyError(f"{key} must be a mapping, got {sec!r}")
    unknown = sorted(set(sec) - allowed)
    if unknown:
        raise StudyError(f"unknown key(s) {unknown} in {key}; allowed: {sorted(allowed)}")
    return sec


def _values(section: str, key: str, spec: Any) -> list[float]:
    """A grid axis as the grid studies take it (:data:`invland_lib.experiments.study.Values`): a list of
    numbers or ``{min, max, n}``."""
    from pydantic import TypeAdapter, ValidationError

    try:
        return TypeAdapter(Values).validate_python(spec)
    except ValidationError as err:
        raise StudyError(f"{section}.{key}: {err.errors()[0]['msg']}, got {spec!r}") from None


def _int(where: str, value: Any, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise StudyError(f"{where} must be an integer >= {low}, got {value!r}")
    return value


def parse_search(raw: dict[str, Any], source: str = "study") -> LegSearch:
    """Check a search study mapping; every error is a :class:`StudyError` naming the key."""
    from invland_lib.learn.training import ConfigError, load_config

    unknown = sorted(set(raw) - _TOP)
    if unknown:
        raise StudyError(f"unknown key(s) {unknown} in {source}; allowed: {sorted(_TOP)}")
    s = _mapping(raw, "search", _SEARCH)
    tr = _mapping(raw, "train", _TRAIN)
    sw = _mapping(raw, "sweep", _SWEEP)
    presets = s.get("presets", [])
    if not isinstance(presets, list) or any(p not in GEAR_PRESETS for p in presets) or len(set(presets)) < len(presets):
        raise StudyError(f"search.presets must list distinct gear presets of {sorted(GEAR_PRESETS)}, got {presets!r}")
    trials = _int("search.trials", s.get("trials", len(presets) + 2))
    bounds = dict(LEG_DESIGN_BOUNDS)
    given = s.get("bounds") or {}
    if not isinstance(given, dict):
        raise StudyError(f"search.bounds must be a mapping, got {given!r}")
    for key, pair in given.items():
        if key not in LEG_DESIGN_BOUNDS:
            raise StudyError(f"unknown key {key!r} in search.bounds; allowed: {sorted(LEG_DESIGN_BOUNDS)}")
        lo, hi = LEG_DESIGN_BOUNDS[key]
        if not (isinstance(pair, list) and len(pair) == 2 and lo <= float(pair[0]) < float(pair[1]) <= hi):
            raise StudyError(f"search.bounds.{key} must be [low, high] within [{lo:g}, {hi:g}], got {pair!r}")
        bounds[key] = (float(pair[0]), float(pair[1]))
    for p in presets:
        if not _inside(preset_design(p), bounds):
            raise StudyError(f"search.presets: {p} lies outside search.bounds {bounds}")
    try:
        target = check_surface_angle(s.get("target_surface_deg", 135.0))
        surfaces = [check_surface_angle(a) for a in sw.get("surfaces", [target])]
    except ValueError as err:
        raise StudyError(f"sweep.surfaces / search.target_surface_deg: {err}") from None
    if target not in surfaces:
        raise StudyError(f"sweep.surfaces {surfaces} must include search.target_surface_deg {target:g}")
    config = tr.get("config", "surfaces_quick")
    try:
        base = load_config(config)
    except (ConfigError, FileNotFoundError) as err:
        raise StudyError(f"train.config: {err}") from None
    train = {
        "config": config,
        "episodes": _int("train.episodes", tr.get("episodes", base.episodes)),
        "seed": _int("train.seed", tr.get("seed", 0), low=0),
        "checkpoint_every": _int("train.checkpoint_every", tr.get("checkpoint_every", 500)),
    }
    sweep = {
        "v_values": _values("sweep", "v", sw.get("v", {"min": 1.5, "max": 3.5, "n": 6})),
        "phi_values": _values("sweep", "phi", sw.get("phi", {"min": 30.0, "max": 90.0, "n": 5})),
        "trials": _int("sweep.trials", sw.get("trials", 10)),
        "seed": _int("sweep.seed", sw.get("seed", 0), low=0),
        "surfaces": surfaces,
    }
    name = raw.get("name", Path(source).stem)
    if not isinstance(name, str) or not name or "/" in name:
        raise StudyError(f"name must be a non-empty string without '/', got {name!r}")
    for key in ("out", "results"):
        if raw.get(key) is not None and not isinstance(raw.get(key), str):
            raise StudyError(f"{key} must be a path string, got {raw.get(key)!r}")
    return LegSearch(
        name=name,
        description=str(raw.get("description", "")),
        trials=trials,
        batch=_int("search.batch", s.get("batch", 2)),
        sampler_seed=_int("search.sampler_seed", s.get("sampler_seed", 0), low=0),
        presets=list(presets),
        target_surface_deg=target,
        bounds=bounds,
        train=train,
        sweep=sweep,
        spec=json.loads(json.dumps(raw, default=str)),
        out=raw.get("out"),
        results=raw.get("results"),
    )


def load_search(path: str | os.PathLike[str]) -> LegSearch:
    raw = read_study_yaml(path)
    if not is_search_study(raw):
        raise StudyError(f"{path} has no search section: run it as a grid study")
    return parse_search(raw, str(path))


def preset_design(gear: str) -> dict[str, float]:
    """A gear preset as a point of the design space (with the presets' hip stiffness)."""
    g = GEAR_PRESETS[gear]
    return {
        "leg_angle_deg": g.leg_angle_deg,
        "leg_length_m": g.leg_length_m,
        "hip_stiffness_nm_per_rad": DEFAULT_STIFFNESS,
    }


def _inside(design: dict[str, float], bounds: dict[str, tuple[float, float]]) -> bool:
    return all(bounds[k][0] <= design[k] <= bounds[k][1] for k in PARAMS)


def design_id(design: dict[str, float], settings: dict[str, Any]) -> str:
    """A short digest of a design and the trial settings: the design's directory name."""
    text = json.dumps({"design": {k: round(float(design[k]), 12) for k in PARAMS}, **settings}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def robot_fields(design: dict[str, float], label: str) -> dict[str, Any]:
    """The ``env.robot`` mapping of a train config for ``design`` (gear and hip stiffness)."""
    d = check_leg_design(design)
    gear = {"name": label, "leg_angle_deg": d["leg_angle_deg"], "leg_length_m": d["leg_length_m"]}
    return {"gear": gear, "hip_stiffness_nm_per_rad": d["hip_stiffness_nm_per_rad"]}


# ------------------------------------------------------------------------------- one trial
def evaluate_design(design: dict[str, float], label: str, settings: dict[str, Any], out: str) -> dict[str, Any]:
    """Train a policy with ``design``'s gear and sweep it on every surface; write ``done.json`` last.

    Returns the summary: the objective (mean four-leg rate on the target surface), each surface's
    mean, the training figures and the wall times. A done design's marker is read, not rerun.
    """
    from invland_lib.eval.sweep import summarize_rates
    from invland_lib.experiments.surfaces import surface_rates, surface_trials
    from invland_lib.learn.training import env_object, load_config, read_log, train

    root = Path(out)
    marker = root / MARKER
    config = {"design": {k: float(design[k]) for k in PARAMS}, "label": label, **settings}
    if marker.is_file():
        stored = json.loads(marker.read_text())
        if stored["config"] == json.loads(json.dumps(config)):
            return stored["summary"]
    root.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    tr = settings["train"]
    base = load_config(tr["config"])
    robot = robot_fields(design, label)
    cfg = base.replace(
        env={**base.env, "robot": robot},
        episodes=tr["episodes"],
        checkpoint_every=tr["checkpoint_every"],
        torch_threads=1,
    )
    policy = train(cfg, tr["seed"], root / "train", progress=False)
    log = read_log(root / "train")
    t1 = time.perf_counter()
    sw = settings["sweep"]
    trials = surface_trials(
        {label: str(policy)},
        sw["surfaces"],
        sw["v_values"],
        sw["phi_values"],
        sw["trials"],
        sw["seed"],
        workers=1,
        env_kwargs={"robot": env_object("robot", robot)},
    )
    rates = surface_rates(trials)
    write_parquet_atomic(rates, root / "rates.parquet", provenance(config, [tr["seed"]], kind="leg_search_rates"))
    per_surface = {
        f"four_leg_{a:g}deg": summarize_rates(g)["mean_four_leg_rate"] for a, g in rates.groupby("surface_angle_deg")
    }
    tail = log.tail(min(500, len(log)))
    summary = {
        "objective": per_surface[f"four_leg_{settings['target_surface_deg']:g}deg"],
        **per_surface,
        "episodes": len(log),
        "reward_last500": float(tail["reward"].mean()),
        "train_wall_s": t1 - t0,
        "sweep_wall_s": time.perf_counter() - t1,
        "trial_wall_s": time.perf_counter() - t0,
    }
    write_json_atomic(marker, {"config": config, "summary": summary})
    return summary


# ------------------------------------------------------------------------------- the search
def _check_spec(search: LegSearch, root: Path) -> None:
    """Refuse to continue a search made with other settings in ``root``; record them otherwise."""
    path = root / SPEC_FILE
    record = {
        "trials_settings": search.settings(),
        "presets": search.presets,
        "sampler_seed": search.sampler_seed,
        "bounds": {k: list(v) for k, v in search.bounds.items()},
        "batch": search.batch,
    }
    record = json.loads(json.dumps(record))
    if path.is_file():
        stored = json.loads(path.read_text())
        if stored != record:
            diff = sorted(k for k in set(stored) | set(record) if stored.get(k) != record.get(k))
            raise StudyError(f"{root} holds a search with other settings ({', '.join(diff)}); use another --out")
    else:
        root.mkdir(parents=True, exist_ok=True)
        write_json_atomic(path, record)


def _sampler(optuna: Any, search: LegSearch, completed: int) -> Any:
    return optuna.samplers.TPESampler(
        seed=search.sampler_seed + completed, n_startup_trials=len(search.presets), multivariate=True
    )


def _open_study(optuna: Any, search: LegSearch, root: Path) -> Any:
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    storage = JournalStorage(JournalFileBackend(str(root / JOURNAL)))
    study = optuna.create_study(
        study_name=search.name, storage=storage, direction="maximize", load_if_exists=True,
        sampler=_sampler(optuna, search, 0),
    )  # fmt: skip
    if not study.trials:  # a new search: the presets go first
        for p in search.presets:
            study.enqueue_trial(preset_design(p), user_attrs={"label": p})
    # Trials an interrupt left running: failed, and their designs asked again first.
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(t.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(t.params, user_attrs={"label": t.user_attrs.get("label", "")})
    return study


def _ask(optuna: Any, study: Any, search: LegSearch) -> tuple[Any, dict[str, float], str]:
    trial = study.ask()
    design = {
        k: trial.suggest_float(k, *search.bounds[k], log=k in LOG_SCALE) for k in PARAMS
    }  # an enqueued design comes back as enqueued
    label = trial.user_attrs.get("label") or f"S{trial.number}"
    trial.set_user_attr("label", label)
    return trial, design, label


def run_leg_search(
    search: LegSearch | str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    address: str | None = None,
    num_cpus: int | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Run the search until it has ``search.trials`` completed trials; returns the results table
    (also written to ``<out>/results.parquet`` and, when the study names one, its ``results`` dir)."""
    if not isinstance(search, LegSearch):
        search = load_search(search)
    optuna = require("optuna", "invland study (a search)")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    root = Path(out if out is not None else (search.out or Path("runs") / "studies" / search.name))
    if num_cpus is not None and (isinstance(num_cpus, bool) or not isinstance(num_cpus, int) or num_cpus < 1):
        raise StudyError(f"--num-cpus must be a positive integer, got {num_cpus!r}")
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address:
        check_address(address)
    _check_spec(search, root)
    study = _open_study(optuna, search, root)
    settings = json.loads(json.dumps(search.settings()))
    complete = optuna.trial.TrialState.COMPLETE
    ray, started, remote = None, False, None
    errors: list[str] = []
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=search.trials, desc=search.name, unit="trial", dynamic_ncols=True)
    try:
        while True:
            done = len(study.get_trials(deepcopy=False, states=(complete,)))
            if bar is not None:
                bar.n = done
                bar.refresh()
            if done >= search.trials or errors:
                break
            study.sampler = _sampler(optuna, search, done)
            round_ = [_ask(optuna, study, search) for _ in range(min(search.batch, search.trials - done))]
            if ray is None:  # Ray starts only when there is a trial to run
                ray = require("ray", "invland study")
                started = _init_ray(address, num_cpus)
                remote = ray.remote(num_cpus=1, max_retries=0)(evaluate_design)
            refs = [
                remote.remote(design, label, settings, str(root / "designs" / design_id(design, settings)))
                for _, design, label in round_
            ]
            for (trial, design, label), ref in zip(round_, refs):
                trial.set_user_attr("design_id", design_id(design, settings))
                try:
                    summary = ray.get(ref)
                except Exception as err:  # the trial's own error, wrapped by Ray
                    cause = getattr(err, "cause", None) or err
                    errors.append(f"trial {trial.number} ({label}): {type(cause).__name__}: {cause}")
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                    continue
                for k, v in summary.items():
                    trial.set_user_attr(k, v)
                study.tell(trial, summary["objective"])
    finally:
        if bar is not None:
            bar.close()
        if started:
            ray.shutdown()
    table, rates = results_tables(study, root)
    prov = provenance(
        search.spec,
        [search.train["seed"]],
        kind="leg_search",
        study=search.name,
        optuna=optuna.__version__,
        ray={"version": ray.__version__ if ray else None, "address": address or "local"},
        errors=errors,
    )
    for dest in [root] + ([Path(search.results)] if search.results else []):
        write_parquet_atomic(table, dest / "results.parquet", prov)
        write_parquet_atomic(rates, dest / SWEEP_RATES, {**prov, "kind": "leg_search_sweep_rates"})
    if errors:
        raise StudyError("the search stopped at a failed trial: " + "; ".join(errors))
    return table


def results_tables(study: Any, root: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The completed trials (one row each, best first) and their per-surface, per-cell rates."""
    import optuna

    rows, parts = [], []
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        attrs = dict(t.user_attrs)
        label = attrs.pop("label")
        did = attrs.pop("design_id")
        rows.append(
            {"trial": t.number, "label": label, "preset": label in GEAR_PRESETS, **t.params, **attrs, "design_id": did}
        )
        rates = pd.read_parquet(root / "designs" / did / "rates.parquet").drop(columns="policy")
        parts.append(rates.assign(trial=t.number, label=label))
    table = pd.DataFrame(rows)
    if not table.empty:
        table = table.sort_values(["objective", "trial"], ascending=[False, True], kind="stable").reset_index(drop=True)
        table.insert(0, "rank", range(1, len(table) + 1))
    rates = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    return table, rates


def per_surface(table: pd.DataFrame) -> pd.DataFrame:
    """The results table in long form: per trial and surface angle, its grid-mean four-leg rate
    (``label``, ``preset``, the design, ``surface_angle_deg``, ``four_leg_rate``)."""
    cols = [c for c in table.columns if c.startswith("four_leg_") and c.endswith("deg")]
    if not cols:
        raise ValueError("the leg search results have no four_leg_<angle>deg column")
    keep = ["rank", "trial", "label", "preset", *PARAMS, "objective"]
    long = table.melt(id_vars=keep, value_vars=cols, var_name="surface", value_name="four_leg_rate")
    long["surface_angle_deg"] = long.pop("surface").str.removeprefix("four_leg_").str.removesuffix("deg").astype(float)
    return long.sort_values(["rank", "surface_angle_deg"], kind="stable").reset_index(drop=True)


def search_values(table: pd.DataFrame, target_surface_deg: float) -> dict[str, Any]:
    """What the ``leg_search`` sentence says: the best searched design against the best preset on the
    target surface (their rows of the results table), ``verdict`` "above", "level with" or "below",
    and how many designs and presets were trained alike."""
    searched, presets = table[~table["preset"].astype(bool)], table[table["preset"].astype(bool)]
    if presets.empty or searched.empty:
        raise ValueError("the leg search results need both presets and searched designs to compare")
    b = searched.sort_values("objective", ascending=False).iloc[0]
    p = presets.iloc[presets["objective"].to_numpy().argmax()]
    verdict = "above" if b.objective > p.objective else ("level with" if b.objective == p.objective else "below")
    return {
        "target_surface_deg": float(target_surface_deg),
        "best": b[["label", *PARAMS, "objective"]].to_dict(),
        "preset": p[["label", "objective"]].to_dict(),
        "verdict": verdict,
        "n_searched": len(searched),
        "n_presets": len(presets),
    }


__all__ = [
    "LOG_SCALE",
    "LegSearch",
    "design_id",
    "evaluate_design",
    "is_search_study",
    "load_search",
    "parse_search",
    "per_surface",
    "search_values",
    "preset_design",
    "results_tables",
    "run_leg_search",
]
