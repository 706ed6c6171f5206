"""SAC training with per-episode logs, checkpoints, resume and provenance.

A run lives in one directory::

    out/
      config.json         the resolved config and the code digest of the learn layer and below
                          (a resume must match both; until the first checkpoint, a rerun with
                          another config may replace it)
      provenance.json     config, seed, versions, git commit, date
      episodes.parquet    one row per finished episode (written at each checkpoint and at the end)
      checkpoint/         model.zip, replay.pkl, state.json (state.json is written last: the commit point)
      policy.zip          the final policy (SB3 format)

Several seeds: :func:`train_many` writes one such directory per seed, by default training the
seeds together in one process with one batched update per env step
(:mod:`invland_lib.learn.batched_sac`; each seed's directory holds what :func:`train` writes
for it, tested in ``tests/learn/test_batched_sac.py``).

Train configs are YAML files (``invland_lib/learn/configs/<name>.yaml``, chosen with ``invland train
--config NAME``; ``quick`` by default): the SAC settings of docs/reference.md §7 (the "Training" table),
the learner (``algo:``, :data:`ALGOS`: FastSAC by default, or SB3's SAC, TD3 or PPO), the environment
preset (``preset:``, :mod:`invland_lib.envs.presets`, default ``paper``), the environment options on
top of it (``env:``; ``robot``, ``motors``, ``world`` and ``randomization`` as mappings of their
fields), the environment class (``env_class:``, an entry point of a subclass,
:mod:`invland_lib.envs.factory`) and the run length. Unknown keys are errors. Each run's provenance
records every simulator option as the environment resolved it. (A train config is not a pipeline
*profile*: see :mod:`invland_lib.pipeline.profiles`.)
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar

import numpy as np
import pandas as pd
import yaml
from pydantic import Field, ValidationError, field_validator, model_validator

from invland_lib.envs.factory import env_class as resolve_env_class
from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.envs.options import EnvOptions
from invland_lib.envs.presets import DEFAULT_PRESET, PRESETS
from invland_lib.extras import require
from invland_lib.provenance import (
    atomic_path,
    code_digest,
    describe_change,
    provenance,
    write_json_atomic,
    write_parquet_atomic,
)
from invland_lib.schema import Config, describe, integer, unknown_key_message, validate
from invland_lib.sim.params import GearPreset, MotorParams, Randomization, RobotParams, WorldParams, gear_preset

CONFIG_DIR = Path(__file__).resolve().parent / "configs"

# docs/reference.md §7: the authors' SB3 SAC settings; everything else is SB3's default.
PAPER_SAC = {
    "gamma": 0.999,
    "learning_rate": 0.002,
    "net_arch": [12, 12],
    "learning_starts": 100,
    "batch_size": 256,
    "buffer_size": 1_000_000,
}

LOG_COLUMNS = [
    "episode",
    "steps",
    "total_steps",
    "reward",
    "r_d",
    "r_tau",
    "r_theta",
    "r_legs",
    "triggered",
    "pads_attached",
    "body_contact",
    "four_leg",
    "two_leg",
    "tau_trg_s",
    "theta_x_trg_per_s",
    "d_ceil_trg_m",
    "my_nmm",
    "pitch_impact_deg",
    "v_mps",
    "phi_deg",
    "surface_angle_deg",  # the episode's surface (docs/reference.md §3.1): 180 unless the config draws it
    "total_mass_kg",
    "total_iyy",
    "end_reason",
    "wall_s",
]


# Per-episode TensorBoard scalars (``invland train --tensorboard DIR``): log column -> tag. The
# episodes.parquet log stays the record; TensorBoard is a view of it while a run trains.
TENSORBOARD_TAGS = {
    "reward": "episode/reward",
    "r_d": "episode/r_d",
    "r_tau": "episode/r_tau",
    "r_theta": "episode/r_theta",
    "r_legs": "episode/r_legs",
    "tau_trg_s": "episode/tau_trg_s",
    "my_nmm": "episode/my_nmm",
    "four_leg": "episode/four_leg",
}


class ConfigError(ValueError):
    """A config file or value that cannot be used; the message names the key."""


# The algorithms a config may name: "module:Class" of each (imported when used). fast_sac is this
# package's SAC (the same update as SB3's, less overhead; its own settings are SAC's); the others are
# SB3's own, SAC's off-policy kin TD3 and the on-policy PPO, for comparing learners on one task.
ALGOS = {
    "fast_sac": "invland_lib.learn.fast_sac:FastSAC",
    "sac": "stable_baselines3:SAC",
    "td3": "stable_baselines3:TD3",
    "ppo": "stable_baselines3:PPO",
}


class TrainConfig(Config):
    """What one training run needs (pydantic; a bad value is a :class:`ConfigError` naming its key).
    ``sac`` goes to the algorithm's constructor (SAC's settings, or those of another of
    :data:`ALGOS`), ``env`` to the env (:class:`~invland_lib.envs.options.EnvOptions`, plus the
    keywords of ``env_class``; ``robot``, ``motors``, ``world`` and ``randomization`` as mappings of
    their fields). ``env`` and ``sac`` are kept as given, so that :meth:`to_dict` (the run's
    identity and provenance) records what the config said."""

    key_word: ClassVar[str] = "key"

    name: str = "paper"
    algo: str = "fast_sac"  # a key of ALGOS: "fast_sac" (SAC's update, less overhead), "sac", "td3", "ppo"
    episodes: integer(ge=1) = 3000
    seeds: Annotated[list[integer()], Field(min_length=1)] = Field(default_factory=lambda: [0, 1, 2, 3, 4])
    checkpoint_every: integer(ge=1) = 500  # episodes
    torch_threads: integer(ge=1) = 1
    sac: dict[str, Any] = Field(default_factory=lambda: dict(PAPER_SAC))
    env: dict[str, Any] = Field(default_factory=dict)
    preset: str = DEFAULT_PRESET  # environment preset; ``env`` overrides its keywords
    description: str = ""
    # The environment class as an entry point "package.module:Class" (invland_lib.envs.factory): a
    # subclass of InvertedLandingEnv with another reward trains through this pipeline. None: the bundle's.
    env_class: str | None = None

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as err:
            raise ConfigError(describe(err)) from None

    @field_validator("algo")
    @classmethod
    def _known_algo(cls, algo: str) -> str:
        if algo not in ALGOS:
            raise ValueError(f"algo must be one of {sorted(ALGOS)}, got {algo!r}")
        return algo

    @field_validator("preset")
    @classmethod
    def _known_preset(cls, preset: str) -> str:
        if preset not in PRESETS:  # PRESETS, not a fixed list: register_preset adds to it
            raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {preset!r}")
        return preset

    @model_validator(mode="after")
    def _sections(self) -> TrainConfig:
        allowed = _algo_parameters(self.algo)
        unknown = [k for k in self.sac if k not in allowed]
        if "policy_kwargs" in self.sac:
            raise ValueError("sac.policy_kwargs: use sac.net_arch (a list of hidden sizes) instead")
        if unknown:
            raise ValueError("; ".join(unknown_key_message(k, allowed, "sac key") for k in unknown))
        try:
            cls = resolve_env_class(self.env_class)
        except ValueError as err:
            raise ValueError(str(err)) from None
        allowed = _env_parameters(cls)
        unknown = [k for k in self.env if k not in allowed]
        if unknown:
            raise ValueError("; ".join(unknown_key_message(k, allowed, "env key") for k in unknown))
        # The environment's own options are checked now, so that a bad value fails before a run starts.
        env = {k: env_object(k, v) if k in ENV_OBJECTS else v for k, v in self.env.items()}
        validate(EnvOptions, {k: v for k, v in env.items() if k in EnvOptions.model_fields}, prefix="env")
        return self

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump()

    def replace(self, **changes: Any) -> TrainConfig:
        return TrainConfig(**{**{k: getattr(self, k) for k in type(self).model_fields}, **changes})


def flatten_keys(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{"sac": {"gamma": 1}} -> {"sac.gamma": 1}, to name exactly which setting differs."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten_keys(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _algo_parameters(algo: str = "sac") -> set[str]:
    """The settings ``algo``'s constructor takes (fast_sac: SAC's), plus ``net_arch``."""
    cls = _algo_class("sac" if algo == "fast_sac" else algo)
    names = set(inspect.signature(cls.__init__).parameters) - {
        "self",
        "policy",
        "env",
        "seed",
        "device",
        "_init_setup_model",
        "verbose",
        "tensorboard_log",
    }
    return names | {"net_arch"}


def _env_parameters(cls: type = InvertedLandingEnv) -> set[str]:
    """The keywords env class ``cls`` takes (with ``**kwargs``, also the options of EnvOptions it passes on)."""
    params = inspect.signature(cls.__init__).parameters
    names = {n for n, p in params.items() if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}
    if any(p.kind == p.VAR_KEYWORD for p in params.values()):
        names |= set(EnvOptions.model_fields)
    return names - {"self", "render_mode", "preset", "options"}


def train_config_names() -> list[str]:
    """The names of the train configs shipped in ``invland_lib/learn/configs``, sorted."""
    return sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))


def _check_fields(raw: Any, cls: type, where: str) -> None:
    """``raw`` must be a mapping of fields of dataclass ``cls``: else a ConfigError naming ``where``."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} must be a mapping of {cls.__name__} fields, got {raw!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = [k for k in raw if k not in names]
    if unknown:
        what = f"{cls.__name__} field"
        raise ConfigError(f"{where}: " + "; ".join(unknown_key_message(k, names, what) for k in unknown))


def load_config(path_or_name: str | os.PathLike[str]) -> TrainConfig:
    """Load a train config: a YAML path, or the name of one in ``invland_lib/learn/configs``."""
    path = Path(path_or_name)
    if not path.suffix and not path.exists():
        path = CONFIG_DIR / f"{path_or_name}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"train config not found: {path_or_name} (train configs: {train_config_names()})")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ConfigError(f"config {path} is not valid YAML: {err}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"config {path} must be a mapping of TrainConfig keys, got {raw!r}")
    # The paper's settings (docs/reference.md §7) as far as the algorithm takes them (PPO keeps no
    # replay buffer, so buffer_size and learning_starts are not its), then the config's own.
    algo = raw.get("algo", TrainConfig.model_fields["algo"].default)
    sac = raw.pop("sac", {}) or {}
    if algo in ALGOS and isinstance(sac, dict):
        allowed = _algo_parameters(algo)
        sac = {**{k: v for k, v in PAPER_SAC.items() if k in allowed}, **sac}
    try:
        return TrainConfig(sac=sac, **raw)
    except ConfigError as err:
        raise ConfigError(f"config {path}: {err}") from None


# Env keywords that take a parameter object of invland_lib.sim.params: a config (YAML or JSON) gives
# each as a mapping of that object's fields, e.g. ``env: {robot: {gear: WL, pad_friction: 1.0}}``.
ENV_OBJECTS = {"robot": RobotParams, "motors": MotorParams, "world": WorldParams, "randomization": Randomization}


def env_object(key: str, fields: Any) -> Any:
    """The parameter object of env keyword ``key`` (:data:`ENV_OBJECTS`) from a config's mapping of
    its fields (an object of that class is taken as it is); a bad field is a ConfigError naming
    ``env.<key>.<field>``. ``robot.gear`` may be a gear preset's name (docs/reference.md §1)."""
    cls = ENV_OBJECTS[key]
    if isinstance(fields, cls):
        return fields
    _check_fields(fields, cls, f"env.{key}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}  # YAML lists: tuples
    try:
        if key == "robot" and isinstance(values.get("gear"), str):
            values["gear"] = gear_preset(values["gear"])
        elif key == "robot" and isinstance(values.get("gear"), dict):
            values["gear"] = GearPreset(**values["gear"])
        return cls(**values)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"env.{key}: {err}") from None


def make_env(config: TrainConfig) -> InvertedLandingEnv:
    env = {k: env_object(k, v) if k in ENV_OBJECTS else v for k, v in config.env.items()}
    return resolve_env_class(config.env_class)(preset=config.preset, **env)


def _algo_class(name: str):
    import importlib

    module, cls = ALGOS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def build_model(config: TrainConfig, env, seed: int):
    sac = dict(config.sac)
    net_arch = sac.pop("net_arch", [12, 12])
    # ReLU, as the authors' [12, 12] network (docs/reference.md §7); small enough for the Crazyflie's MCU.
    import torch

    policy_kwargs = {"net_arch": list(net_arch), "activation_fn": torch.nn.ReLU}
    return _algo_class(config.algo)(
        "MlpPolicy", env, seed=seed, policy_kwargs=policy_kwargs, device="cpu", verbose=0, **sac
    )


def _off_policy(model) -> bool:
    """Whether ``model`` learns from a replay buffer (SAC, TD3), which a checkpoint must keep."""
    return hasattr(model, "save_replay_buffer")


# ------------------------------------------------------------------------------ the run
def _make_callback(run: TrainingRun):
    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodeLogger(BaseCallback):
        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"]):
                if done:
                    run.on_episode(info, self.num_timesteps, self.model)
            return run.keep_going()

    return EpisodeLogger()


class TrainingRun:
    """Train one seed into ``out_dir``, resuming from its checkpoint when there is one."""

    def __init__(
        self,
        config: TrainConfig,
        seed: int,
        out_dir: str | os.PathLike[str],
        episodes: int | None = None,
        progress: bool = True,
        stop_after: int | None = None,
        position: int = 0,
        tensorboard_dir: str | os.PathLike[str] | None = None,
    ):
        self.config = config
        self.seed = int(seed)
        self.out = Path(out_dir)
        self.target = int(episodes if episodes is not None else config.episodes)
        if self.target < 1:
            raise ConfigError(f"episodes must be >= 1, got {self.target}")
        self.progress = progress
        self.position = position
        self.stop_after = stop_after  # for tests: simulate an interruption after this many episodes
        self.rows: list[dict[str, Any]] = []
        self._t0 = time.perf_counter()
        self._bar = None
        self._closed_env = None
        self._env_options: dict[str, Any] = {}
        self.tensorboard_dir = Path(tensorboard_dir) if tensorboard_dir is not None else None
        if self.tensorboard_dir is not None:  # before anything is written: the extra may be missing
            require("tensorboard", "TensorBoard logging (invland train --tensorboard)")
        self._tb = None  # an SB3 Logger writing TensorBoard events, while run() trains

    # paths
    @property
    def ckpt_dir(self) -> Path:
        return self.out / "checkpoint"

    @property
    def log_path(self) -> Path:
        return self.out / "episodes.parquet"

    @property
    def policy_path(self) -> Path:
        return self.out / "policy.zip"

    @property
    def episodes_done(self) -> int:
        return len(self.rows)

    def should_stop(self) -> bool:
        return self.stop_after is not None and self.episodes_done >= self.stop_after

    def _run_identity(self) -> dict[str, Any]:
        """What a run directory must match to be resumed or reused: config, seed and code.

        ``code_digest`` covers the learn layer and the layers below it (the simulator, the
        environment, the reward, the facts): a run made by other code is never taken for this one.
        """
        cfg = self.config.to_dict()
        cfg.pop("episodes")  # a run may be extended
        cfg.pop("seeds")
        cfg.pop("description", None)
        if cfg.get("env_class") is None:  # the bundle's env: identities from before the option stay valid
            cfg.pop("env_class", None)
        return {"config": cfg, "seed": self.seed, "code_digest": code_digest("learn")}

    def _stale_reason(self, stored: dict[str, Any], ident: dict[str, Any]) -> str:
        """Why a stored identity does not match this run's ("" when it does)."""
        if stored == ident:
            return ""
        if stored.get("config") != ident["config"] or stored.get("seed") != ident["seed"]:
            a, b = flatten_keys(stored.get("config") or {}), flatten_keys(ident["config"])
            diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            if stored.get("seed") != ident["seed"]:
                diff.append("seed")
            return f"config changed ({', '.join(diff)})"
        if "code_digest" not in stored:
            return "no code digest recorded"
        return describe_change(stored.get("code_digest"), ident["code_digest"], "code digest.")

    def status(self) -> tuple[str, str]:
        """What :meth:`run` would do, without doing it: ``(action, reason)``.

        ``action`` is ``"run"`` (nothing there yet), ``"reuse"`` (finished with this config and
        code), ``"resume"`` (a checkpoint or a shorter finished run of the same config and code)
        or ``"stale"`` (made by another config or other code: :meth:`run` refuses it, a caller
        that wants it redone must move it away first).
        """
        ident_path = self.out / "config.json"
        if not ident_path.exists():
            return "run", "no previous run"
        if not self._committed():
            return "run", "a previous start left no checkpoint and no policy"
        try:
            stored = json.loads(ident_path.read_text())
        except ValueError as err:
            return "stale", f"unreadable {ident_path.name}: {err}"
        digest = code_digest("learn")
        reason = self._stale_reason(stored, json.loads(json.dumps(self._run_identity())))
        if reason:
            return "stale", reason
        done = len(pd.read_parquet(self.log_path, columns=["episode"])) if self.log_path.exists() else 0
        if self.policy_path.exists() and done >= self.target:
            return "reuse", f"finished, {done} episodes, code digest {digest} unchanged"
        state_path = self.ckpt_dir / "state.json"
        if state_path.exists():
            return "resume", f"{done} of {self.target} episodes done, code digest {digest} unchanged"
        return "run", "started but no checkpoint"

    def _committed(self) -> bool:
        """Whether the directory holds anything a run made: a checkpoint (its state.json, written
        last) or a final policy. A start that failed before its first checkpoint made nothing."""
        return (self.ckpt_dir / "state.json").exists() or self.policy_path.exists()

    def _check_or_write_identity(self) -> None:
        """Refuse a directory holding another config's (or other code's) run; claim it otherwise.

        Only a run that committed something is protected: the config.json of a start that failed
        before its first checkpoint (a bad option, a crash) is replaced, so the corrected rerun in
        the same directory goes ahead.
        """
        ident_path = self.out / "config.json"
        ident = json.loads(json.dumps(self._run_identity()))
        if ident_path.exists() and not self._committed():
            write_json_atomic(ident_path, ident)
        elif ident_path.exists():
            stored = json.loads(ident_path.read_text())
            reason = self._stale_reason(stored, ident)
            if reason:
                raise ConfigError(
                    f"{self.out} holds a run made by another config or other code ({reason}); "
                    f"use another --out (or move that run away) so nothing logged is overwritten"
                )
        else:
            write_json_atomic(ident_path, ident)

    def record_episode(self, info: dict[str, Any], total_steps: int) -> None:
        row = {k: info.get(k, math.nan) for k in LOG_COLUMNS if k not in ("episode", "total_steps", "wall_s")}
        row["episode"] = self.episodes_done + 1
        row["total_steps"] = int(total_steps)
        row["wall_s"] = self._wall_offset + time.perf_counter() - self._t0
        self.rows.append(row)
        if self._tb is not None:
            self._log_tensorboard(row)
        if self._bar is not None:
            self._bar.update(1)
            if self.episodes_done % 50 == 0:
                recent = [r["reward"] for r in self.rows[-500:]]
                self._bar.set_postfix(reward500=f"{np.mean(recent):.3f}")

    def _log_tensorboard(self, row: dict[str, Any]) -> None:
        """One TensorBoard step per episode (step = episode number): :data:`TENSORBOARD_TAGS`.
        tau and My exist only for an episode that triggered; otherwise they are left out."""
        for col, tag in TENSORBOARD_TAGS.items():
            x = row.get(col)
            if x is not None and not isinstance(x, str) and math.isfinite(float(x)):
                self._tb.record(tag, float(x))
        self._tb.dump(int(row["episode"]))

    def log_frame(self) -> pd.DataFrame:
        df = pd.DataFrame(self.rows, columns=LOG_COLUMNS)
        for col in ("body_contact", "four_leg", "two_leg", "triggered"):
            df[col] = df[col].fillna(False).astype(bool)
        for col in ("episode", "steps", "total_steps", "pads_attached"):
            df[col] = df[col].astype("int64")
        df["end_reason"] = df["end_reason"].astype(str)
        df.insert(1, "seed", self.seed)
        return df

    def _write_log(self) -> None:
        write_parquet_atomic(
            self.log_frame(),
            self.log_path,
            provenance(self.config.to_dict(), [self.seed], kind="training_log", env_options=self._env_options),
        )

    def checkpoint(self, model) -> None:
        """Model, replay buffer, log, then state.json: a crash at any point leaves a usable set."""
        self.ckpt_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.ckpt_dir / "model.zip", suffix=".zip") as tmp:
            model.save(tmp)
        if _off_policy(model):  # on-policy learners (PPO) keep no replay buffer
            with atomic_path(self.ckpt_dir / "replay.pkl", suffix=".pkl") as tmp:
                model.save_replay_buffer(tmp)
        self._write_log()
        write_json_atomic(
            self.ckpt_dir / "state.json",
            {
                "episodes": self.episodes_done,
                "num_timesteps": int(model.num_timesteps),
                "wall_s": self.rows[-1]["wall_s"] if self.rows else 0.0,
            },
        )

    def _resume(self, env):
        """Load the checkpoint if there is one; a corrupt one is an error, never silently replaced."""
        state_path = self.ckpt_dir / "state.json"
        if not state_path.exists():
            return None
        try:
            state = json.loads(state_path.read_text())
            n = int(state["episodes"])
        except (ValueError, KeyError, TypeError) as err:
            raise ValueError(f"corrupt checkpoint {state_path}: {err}") from None
        model_path = self.ckpt_dir / "model.zip"
        if not model_path.exists():
            raise FileNotFoundError(f"checkpoint {self.ckpt_dir} has state.json but no model.zip")
        try:
            model = _algo_class(self.config.algo).load(model_path, env=env, device="cpu")
            if _off_policy(model):
                model.load_replay_buffer(self.ckpt_dir / "replay.pkl")
        except Exception as err:  # SB3 raises many kinds for a damaged zip or pickle
            raise ValueError(f"corrupt checkpoint in {self.ckpt_dir}: {type(err).__name__}: {err}") from None
        log = pd.read_parquet(self.log_path) if self.log_path.exists() else pd.DataFrame(columns=LOG_COLUMNS)
        if len(log) < n:
            raise ValueError(f"corrupt checkpoint: {self.log_path} has {len(log)} episodes, state.json says {n}")
        self.rows = log.iloc[:n].drop(columns=["seed"], errors="ignore").to_dict("records")
        self._wall_offset = float(state.get("wall_s", 0.0))
        return model

    def start(self, **provenance_extra: Any):
        """Open the run: identity check, then ``(env, model)`` resumed or built; None if already finished.

        Between this and :meth:`finish` the model learns (``run``: SB3's ``learn``;
        :func:`train_many`: batched with other seeds). The global RNGs are seeded here.
        """
        import torch

        self.out.mkdir(parents=True, exist_ok=True)
        self._check_or_write_identity()
        self._wall_offset = 0.0
        if self.policy_path.exists() and self.log_path.exists():
            done = len(pd.read_parquet(self.log_path, columns=["episode"]))
            if done >= self.target:
                return None
        torch.set_num_threads(self.config.torch_threads)
        env = make_env(self.config)
        self._env_options = env.options_record()
        model = self._resume(env)
        if model is None:
            model = build_model(self.config, env, self.seed)
        else:
            # A resumed run draws new approaches from a seed tied to where it stopped.
            model.set_random_seed(self.seed + 100_003 * self.episodes_done)
            model.env.seed(self.seed + 100_003 * self.episodes_done)
        write_json_atomic(
            self.out / "provenance.json",
            provenance(
                self.config.to_dict(),
                [self.seed],
                kind="training_run",
                out=str(self.out),
                env_options=self._env_options,
                **provenance_extra,
            ),
        )
        if self.progress:
            import sys

            from tqdm.auto import tqdm

            self._bar = tqdm(
                total=self.target,
                initial=self.episodes_done,
                desc=f"seed {self.seed}",
                unit="ep",
                dynamic_ncols=True,
                position=self.position,
                mininterval=0.5 if sys.stderr.isatty() else 15.0,
            )
        self._t0 = time.perf_counter()
        return env, model

    def keep_going(self) -> bool:
        return self.episodes_done < self.target and not self.should_stop()

    def on_episode(self, info: dict[str, Any], total_steps: int, model) -> bool:
        """Log a finished episode, checkpoint when due; False once the run should stop."""
        self.record_episode(info, total_steps)
        if self.episodes_done % self.config.checkpoint_every == 0 and self.episodes_done < self.target:
            self.checkpoint(model)
        return self.keep_going()

    def finish(self, model) -> None:
        """After learning stopped: the final log, policy and checkpoint (or only a checkpoint if interrupted)."""
        if self.should_stop() and self.episodes_done < self.target:
            self.checkpoint(model)
            return
        self._write_log()
        with atomic_path(self.policy_path, suffix=".zip") as tmp:
            model.save(tmp)
        self.checkpoint(model)

    def close(self, env) -> None:
        """Close the progress bar, the TensorBoard writer and the env (once)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._tb is not None:
            self._tb.close()
            self._tb = None
        if env is not None and env is not self._closed_env:
            env.close()
            self._closed_env = env

    def run(self) -> Path:
        """Train to ``self.target`` episodes; returns the policy path. Skips a finished run."""
        started = self.start()
        if started is None:
            return self.policy_path
        env, model = started
        try:
            if self.tensorboard_dir is not None:
                from stable_baselines3.common.logger import configure

                # Its own SB3 logger: the model's logger dumps at SB3's own steps (timesteps).
                self._tb = configure(str(self.tensorboard_dir), ["tensorboard"])
            if self.episodes_done < self.target:
                model.learn(
                    total_timesteps=10**9,
                    callback=_make_callback(self),
                    reset_num_timesteps=self.episodes_done == 0,
                    progress_bar=False,
                )
            self.finish(model)
        finally:
            self.close(env)
        return self.policy_path


def train(
    config: TrainConfig | str,
    seed: int,
    out_dir: str | os.PathLike[str],
    episodes: int | None = None,
    progress: bool = True,
    position: int = 0,
    tensorboard_dir: str | os.PathLike[str] | None = None,
) -> Path:
    """Train one seed; see :class:`TrainingRun`. ``tensorboard_dir`` also logs every episode's
    :data:`TENSORBOARD_TAGS` there as TensorBoard events (through SB3's logger)."""
    if not isinstance(config, TrainConfig):
        config = load_config(config)
    return TrainingRun(
        config, seed, out_dir, episodes=episodes, progress=progress, position=position, tensorboard_dir=tensorboard_dir
    ).run()


def _per_seed(name: str, value: Any, n: int, kinds: tuple[type, ...]) -> list[Any]:
    """``value`` for each of ``n`` seeds: itself when it is one of ``kinds``, else a list of ``n``."""
    if isinstance(value, kinds) and not isinstance(value, bool):
        return [value] * n
    values = list(value) if isinstance(value, (list, tuple)) else None
    if values is None or len(values) != n or not all(isinstance(v, kinds) and not isinstance(v, bool) for v in values):
        raise ConfigError(f"{name} must be one value or a list with one per seed ({n}), got {value!r}")
    return values


def train_many(
    config: TrainConfig | str | Sequence[TrainConfig | str],
    seeds: list[int],
    out_dirs: list[str | os.PathLike[str]],
    episodes: int | None | Sequence[int | None] = None,
    progress: bool = True,
    batched: bool = True,
    stop_after: int | None = None,
) -> list[Path]:
    """Train several seeds, each into its own run directory (as :func:`train`); returns the directories.

    ``config`` and ``episodes`` are one for every seed, or a list with one per seed: runs of
    other environments (another preset, no domain randomization) batch together as long as
    their SAC settings agree. ``batched=True`` (needs ``algo: fast_sac``) trains them in this
    process in lockstep with one stacked gradient update per env step
    (:class:`invland_lib.learn.batched_sac.BatchedSAC`): each seed's log, checkpoints and policy
    are what :func:`train` writes for that seed, its own resume included; a seed is finished
    (policy written) as soon as it reaches its episode count. ``batched=False`` runs
    :func:`train` for one seed after the other. ``stop_after`` (tests) interrupts every seed
    after that many episodes, with a checkpoint.
    """
    seeds = list(seeds)
    out_dirs = [Path(d) for d in out_dirs]
    if not seeds or not all(isinstance(s, int | np.integer) and not isinstance(s, bool) for s in seeds):
        raise ConfigError(f"seeds must be a non-empty list of integers, got {seeds!r}")
    if len(out_dirs) != len(seeds):
        raise ConfigError(f"out_dirs must hold one directory per seed: {len(out_dirs)} for {len(seeds)} seeds")
    if len({d.resolve() for d in out_dirs}) != len(out_dirs):
        raise ConfigError(f"out_dirs must be distinct, got {[str(d) for d in out_dirs]}")
    configs = _per_seed("config", config, len(seeds), (TrainConfig, str))
    configs = [c if isinstance(c, TrainConfig) else load_config(c) for c in configs]
    counts = _per_seed("episodes", episodes, len(seeds), (int, np.integer, type(None)))
    if batched:
        other = sorted({c.algo for c in configs} - {"fast_sac"})
        if other:
            raise ConfigError(f"batched training needs algo 'fast_sac', the config has {other[0]!r}; use batched=False")
        # Checked here, before any run directory is written (BatchedSAC checks the built models).
        first = flatten_keys(configs[0].sac, "sac.")
        for i, c in enumerate(configs[1:], start=1):
            other_sac = flatten_keys(c.sac, "sac.")
            differ = sorted(k for k in first.keys() | other_sac.keys() if first.get(k) != other_sac.get(k))
            if differ:
                raise ConfigError(
                    f"batched runs must share their SAC settings: seed {i}'s config differs from seed 0's in "
                    f"{', '.join(differ)}; use batched=False"
                )
    runs = [
        TrainingRun(c, int(s), d, episodes=n, progress=progress, stop_after=stop_after, position=i)
        for i, (c, s, d, n) in enumerate(zip(configs, seeds, out_dirs, counts))
    ]
    if not batched:
        for run in runs:
            run.run()
        return [run.out for run in runs]

    from invland_lib.learn.batched_sac import BatchedSAC, Member, SeedStreams

    opened: list[tuple[TrainingRun, Any]] = []
    members: list[Member] = []
    engine: BatchedSAC | None = None

    def on_episode(i: int, run: TrainingRun):
        return lambda info, total_steps: run.on_episode(info, total_steps, engine.sync(i))  # type: ignore[union-attr]

    def on_stop(run: TrainingRun, env, model):
        def stop() -> None:
            run.finish(model)
            run.close(env)

        return stop

    try:
        for run in runs:
            started = run.start(trainer="batched_sac", batch_seeds=[int(s) for s in seeds])
            if started is None:
                continue
            env, model = started
            opened.append((run, env))
            # the RNG states a single-seed run would start learn() with
            members.append(Member(model, SeedStreams.from_global()))
        for i, (mem, (run, env)) in enumerate(zip(members, opened)):
            mem.on_episode = on_episode(i, run)
            mem.on_stop = on_stop(run, env, mem.model)
            if not run.keep_going():  # nothing left to learn (e.g. resumed at stop_after)
                mem.on_episode = lambda info, total_steps: False
        if members:
            engine = BatchedSAC(members)
            engine.learn()
    finally:
        for run, env in opened:
            run.close(env)
    return [run.out for run in runs]


def read_log(run_dir: str | os.PathLike[str]) -> pd.DataFrame:
    path = Path(run_dir) / "episodes.parquet"
    if not path.exists():
        raise FileNotFoundError(f"no training log at {path}")
    return pd.read_parquet(path)


def episodes_to_reach(rewards: np.ndarray, level: float = 0.8, window: int = 500) -> int | None:
    """First episode at which the trailing ``window``-episode mean reward reaches ``level``."""
    r = np.asarray(rewards, dtype=float)
    if len(r) < window:
        return None
    means = np.convolve(r, np.ones(window) / window, mode="valid")
    hit = np.flatnonzero(means >= level)
    return int(hit[0] + window) if hit.size else None
