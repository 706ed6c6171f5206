"""Pipeline profiles: the named settings of a whole ``make reproduce`` run (``quick`` | ``paper``).

A *profile* is not a *train config*. A train config (``invland_lib/learn/configs/<name>.yaml``,
``invland train --config NAME``, :func:`invland_lib.learn.training.load_config`) sets up one
training run. A profile (``invland_lib/pipeline/profiles.yaml``, ``make reproduce PROFILE=NAME``,
the notebooks' ``profile`` parameter) picks a train config for the pipeline and sizes the sweep,
the baselines, the robustness study, the per-condition baselines, the fidelity ablation and the
hardware twin's latency sweep, and names the landing-gear study results to render; it also names
the pipeline's outputs (``data/*_<profile>.parquet``, ``figures/*_<profile>.png``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, ClassVar

import yaml
from pydantic import Field, model_validator

from invland_lib.schema import Config, integer, real, validate

PROFILES_PATH = Path(__file__).resolve().parent / "profiles.yaml"

Count = integer(ge=1)
Seed = integer(ge=0)


class Section(Config):
    """One mapping of a profile: every key is required (a profile states all its sizes)."""

    key_word: ClassVar[str] = "key"


class NoDR(Section):
    """The robustness study's arm without domain randomization: its ``seeds``, which must be the
    train config's (the DR arm's; :func:`invland_lib.pipeline.steps.no_dr_runs` checks), and
    ``episodes`` per seed."""

    seeds: Annotated[list[Seed], Field(min_length=1)]
    episodes: Count

    @model_validator(mode="after")
    def _distinct_seeds(self) -> NoDR:
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"no_dr.seeds must be distinct, got {self.seeds}")
        return self


class Grid(Section):
    """A sweep's grid over the paper's V and phi ranges, with trials per cell and a seed."""

    n_v: Count
    n_phi: Count
    trials: Count
    seed: Seed


class Robustness(Section):
    n_episodes: Count


class PerCondition(Section):
    """notebooks/10: the per-condition grid (or a finished study's results.parquet in ``results``)."""

    n_v: Count
    n_phi: Count
    runs: Annotated[list[Seed], Field(min_length=1)]
    eval_landings: Count
    max_episodes: Count
    results: str


class Legs(Section):
    """notebooks/11: the landing-gear study whose results it renders."""

    results: str


class Twin(Section):
    """notebook 04 (invland_lib.experiments.twin.latency_sweep): latencies and trials per condition."""

    latencies_ms: Annotated[list[real(ge=0)], Field(min_length=1)]
    trials_per_condition: Count


class Engines(Section):
    """notebook 12 (invland_lib.experiments.engines, .calibration): the map grid and the held-out cells."""

    n_v: Count
    n_phi: Count
    trials: Count
    heldout_v: Annotated[list[real(gt=0)], Field(min_length=1)]
    heldout_phi: Annotated[list[real(gt=0)], Field(min_length=1)]
    heldout_trials: Count


class Surfaces(Section):
    """notebook 13 (invland_lib.experiments.surfaces): the coarse grid, its surface angles (deg, 0 a
    floor, 180 the ceiling), and the committed leg search (studies/leg_search.yaml) it renders."""

    n_v: Count
    n_phi: Count
    trials: Count
    seed: Seed
    angles: Annotated[list[real(ge=0, le=180)], Field(min_length=1)]
    leg_search: str


class Profile(Section):
    """One pipeline profile (module docstring)."""

    train_config: str  # a name in invland_lib/learn/configs/
    no_dr: NoDR
    sweep: Grid
    baseline_episodes: Count
    robustness: Robustness
    per_condition: PerCondition
    legs: Legs
    ablation: Grid  # notebook 09 (invland_lib.experiments.ablation)
    twin: Twin
    engines: Engines
    surfaces: Surfaces


def pipeline_profiles(path: str | Path = PROFILES_PATH) -> dict[str, dict[str, Any]]:
    """Every pipeline profile in ``path``: name -> settings, as the file gives them, each checked by
    :class:`Profile` (a ValueError naming the profile and the key when malformed)."""
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as err:
        raise ValueError(f"pipeline profiles {path} are not valid YAML: {err}") from None
    if not isinstance(raw, dict) or not raw:
        raise ValueError(f"pipeline profiles {path} must map profile names to settings")
    for name, prof in raw.items():
        validate(Profile, prof, f"profile {name!r} in {path}")
    return raw


def profile_names(path: str | Path = PROFILES_PATH) -> list[str]:
    """The names of the pipeline profiles, sorted."""
    return sorted(pipeline_profiles(path))


def load_profile(name: str, path: str | Path = PROFILES_PATH) -> dict[str, Any]:
    """The settings of pipeline profile ``name``; a ValueError listing the known names otherwise."""
    profiles = pipeline_profiles(path)
    if name not in profiles:
        raise ValueError(f"unknown profile {name!r}; choose one of {sorted(profiles)}")
    return profiles[name]
