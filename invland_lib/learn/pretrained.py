"""Shipped policies: the pipeline's chosen SAC policies, committed so that a fresh clone can fly one.

``make_policy("pretrained")`` (or ``"pretrained:authors_gazebo"``, ``"pretrained:no_dr"``) loads
one of them; the CLI, the notebooks and the sweeps take the same strings. Each lives in
``invland_lib/learn/pretrained/<name>/`` as the SB3 ``policy.zip`` the training run wrote (a few
tens of kB for the 3 -> 12 -> 12 -> 4 actor and its critics) beside ``provenance.json``: the
training run's own provenance (train config, seed, episodes, git commit, code digest), the learn
digest its run identity was keyed on, the rule that chose the seed, the final reward and the zip's
SHA-256.

Which policies ship (the paper profile's choices, ``make reproduce PROFILE=paper``):

* ``paper``: the ``paper`` train config under the ``paper`` preset, the seed with the highest mean
  reward over its last 500 episodes;
* ``authors_gazebo``: the same train config under the ``authors_gazebo`` preset, chosen the same way;
* ``no_dr``: the ``no_dr`` train config (domain randomization off), for the robustness study, the seed
  chosen the same way among its runs;
* ``surfaces``: the ``surfaces_quick`` train config (each episode's surface drawn from 90-180 deg,
  docs/reference.md §3.1), chosen the same way among its seeds; trained by hand (its record says
  how), not by the paper profile, for notebook 13.

A policy trained by other code may not be the one the current code would train: loading one whose
recorded ``learn_digest`` (the code digest of the learn layer and below that keyed its training
run, :meth:`invland_lib.learn.training.TrainRun.status`) differs from the current code's warns
once per process (:class:`StalePretrainedWarning`). The shipped folder itself is not part of that
digest (:data:`invland_lib.provenance.SHIPPED_POLICIES`), so shipping a policy does not stale it.
"""

from __future__ import annotations

import json
import os
import shutil
import warnings
from pathlib import Path
from typing import Any

from invland_lib.provenance import code_digest, sha256_file, write_json_atomic

#: Where the shipped policies live, one folder per name.
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
#: The names a spec may give after ``pretrained:``; plain ``pretrained`` is the first.
PRETRAINED_NAMES = ("paper", "authors_gazebo", "no_dr", "surfaces")
PREFIX = "pretrained"
POLICY_FILE, RECORD_FILE = "policy.zip", "provenance.json"
#: A training run's identity file (config, seed, learn digest) beside its policy.
IDENTITY_FILE = "config.json"

#: The rule that picks the seed to evaluate and ship among a preset's training runs (the paper
#: deployed one policy): the highest mean reward over the last CHOICE_WINDOW episodes.
CHOICE_WINDOW = 500
CHOSEN_BY_RULE = f"highest mean reward over the last {CHOICE_WINDOW} training episodes"
CHOSEN_BY = f"{CHOSEN_BY_RULE} among the preset's seeds"

_warned: set[str] = set()


class StalePretrainedWarning(UserWarning):
    """A shipped policy was trained by code other than the current code."""


def is_pretrained(spec: str | os.PathLike[str]) -> bool:
    """Whether ``spec`` names a shipped policy (``pretrained`` or ``pretrained:<name>``)."""
    s = str(spec)
    return s == PREFIX or s.startswith(PREFIX + ":")


def pretrained_name(spec: str | os.PathLike[str]) -> str:
    """The shipped policy's name in ``spec``; a ValueError lists the names when it is none of them."""
    s = str(spec)
    name = PRETRAINED_NAMES[0] if s == PREFIX else s.partition(":")[2]
    if not is_pretrained(s) or name not in PRETRAINED_NAMES:
        choices = ", ".join([PREFIX] + [f"{PREFIX}:{n}" for n in PRETRAINED_NAMES])
        raise ValueError(f"unknown shipped policy {s!r}; choose one of {choices}")
    return name


def pretrained_record(spec: str | os.PathLike[str] = PREFIX) -> dict[str, Any]:
    """The provenance record of a shipped policy (``provenance.json`` beside its zip)."""
    path = PRETRAINED_DIR / pretrained_name(spec) / RECORD_FILE
    if not path.is_file():
        raise FileNotFoundError(f"shipped policy record missing: {path} (a broken install or checkout)")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise ValueError(f"{path} is not valid JSON: {err}") from err


def pretrained_path(spec: str | os.PathLike[str] = PREFIX, check: bool = True) -> Path:
    """The ``policy.zip`` of a shipped policy; with ``check``, its SHA-256 is checked against its
    record (a corrupt file is an error) and a code-digest mismatch warns once."""
    name = pretrained_name(spec)
    path = PRETRAINED_DIR / name / POLICY_FILE
    if not path.is_file():
        raise FileNotFoundError(f"shipped policy missing: {path} (a broken install or checkout)")
    if check:
        record = pretrained_record(f"{PREFIX}:{name}")
        if sha256_file(path) != record["policy_sha256"]:
            raise ValueError(f"{path} does not match the SHA-256 in its {RECORD_FILE}: the file is corrupt")
        now, then = code_digest("learn"), record.get("learn_digest", "(none recorded)")
        if then != now and name not in _warned:
            _warned.add(name)
            warnings.warn(
                f"shipped policy {PREFIX}:{name} was trained with learn digest {then}; "
                f"the learn layer and below are now {now}, whose training may give another policy "
                f"({record.get('trained_by') or 'make reproduce PROFILE=paper retrains and ships it again'})",
                StalePretrainedWarning,
                stacklevel=3,
            )
    return path


def trained_preset(spec: str | os.PathLike[str]) -> str | None:
    """The environment preset a shipped policy was trained under (None for any other spec), the
    preset to fly it in unless another is asked for."""
    return pretrained_record(spec)["config"]["preset"] if is_pretrained(spec) else None


def resolve_policy_spec(spec: str | os.PathLike[str]) -> str:
    """``spec`` with a shipped policy's name replaced by its zip's path; anything else unchanged."""
    return str(pretrained_path(spec)) if is_pretrained(spec) else str(spec)


def final_reward(run_dir: str | os.PathLike[str], window: int = CHOICE_WINDOW) -> float:
    """Mean reward of a training run's last ``window`` episodes (its ``episodes.parquet``)."""
    from invland_lib.learn.training import read_log

    return float(read_log(run_dir)["reward"].tail(window).mean())


def episodes_trained(run_dir: str | os.PathLike[str]) -> int:
    """How many episodes a training run's log holds."""
    from invland_lib.learn.training import read_log

    return len(read_log(run_dir))


def best_run(run_dirs: list[str | os.PathLike[str]]) -> Path:
    """The run that :data:`CHOSEN_BY` picks (the first of equals)."""
    if not run_dirs:
        raise ValueError("best_run needs at least one training run")
    scores = [(final_reward(r), i) for i, r in enumerate(run_dirs)]
    return Path(run_dirs[max(scores, key=lambda s: (s[0], -s[1]))[1]])


def ship_policy(run_dir: str | os.PathLike[str], name: str, chosen_by: str = CHOSEN_BY, **extra: Any) -> Path:
    """Copy a finished training run's policy into the shipped folder ``name``, with its record.

    The record is the run's own ``provenance.json`` (less its local ``out`` path) plus
    ``learn_digest`` (the code digest in the run's identity, ``config.json``, which
    :func:`pretrained_path` compares with the current code), ``chosen_by`` (the rule that chose
    the seed), its :func:`final_reward` and
    :func:`episodes_trained`, the zip's SHA-256 and any ``extra`` fields. Both files are written
    atomically, the record last, so a half-shipped folder fails its checksum.
    """
    if name not in PRETRAINED_NAMES:
        raise ValueError(f"name must be one of {list(PRETRAINED_NAMES)}, got {name!r}")
    run_dir = Path(run_dir)
    src, prov, ident = run_dir / POLICY_FILE, run_dir / RECORD_FILE, run_dir / IDENTITY_FILE
    for p in (src, prov, ident):
        if not p.is_file():
            raise FileNotFoundError(f"{p} missing: ship a finished training run")
    record = json.loads(prov.read_text(encoding="utf-8"))
    record.pop("out", None)  # where it ran on the machine that trained it
    try:
        learn_digest = json.loads(ident.read_text(encoding="utf-8"))["code_digest"]
    except (ValueError, KeyError) as err:
        raise ValueError(f"{ident} holds no run identity with a code digest: {err}") from err
    dest = PRETRAINED_DIR / name
    dest.mkdir(parents=True, exist_ok=True)
    tmp = dest / (POLICY_FILE + ".tmp")
    shutil.copyfile(src, tmp)
    os.replace(tmp, dest / POLICY_FILE)
    record.update(
        name=name,
        learn_digest=learn_digest,
        chosen_by=chosen_by,
        final_reward=final_reward(run_dir),
        episodes=episodes_trained(run_dir),
        policy_sha256=sha256_file(dest / POLICY_FILE),
        **extra,
    )
    write_json_atomic(dest / RECORD_FILE, record)
    return dest / POLICY_FILE
