"""Pipeline profiles: the named settings of a whole ``make reproduce`` run (``quick`` | ``paper``).

A *profile* is not a *train config*. A train config (``invland_lib/learn/configs/<name>.yaml``,
``invland train --config NAME``, :func:`invland_lib.learn.training.load_config`) sets up one
training run. A profile (``invland_lib/analysis/profiles.yaml``, ``make reproduce PROFILE=NAME``,
the notebooks' ``profile`` parameter) picks a train config for the pipeline and sizes the sweep,
the baselines, the robustness study, the per-condition baselines, the fidelity ablation and the
hardware twin's latency sweep, and names the landing-gear study results to render; it also names
the pipeline's outputs (``data/*_<profile>.parquet``, ``figures/*_<profile>.png``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

PROFILES_PATH = Path(__file__).resolve().parent / "profiles.yaml"
REQUIRED_KEYS = (
    "train_config",
    "no_dr",
    "sweep",
    "baseline_episodes",
    "robustness",
    "per_condition",
    "legs",
    "ablation",
    "twin",
    "engines",
)
# The sections that are mappings, with their keys.
SECTION_KEYS = {
    # the robustness study's arm without domain randomization: the train config's seeds (pipeline.no_dr_runs)
    "no_dr": ("seeds", "episodes"),
    "sweep": ("n_v", "n_phi", "trials", "seed"),
    "robustness": ("n_episodes",),
    # notebooks/10: the per-condition grid (or a finished study's results.parquet in ``results``)
    "per_condition": ("n_v", "n_phi", "runs", "eval_landings", "max_episodes", "results"),
    # notebooks/11: the landing-gear study whose results it renders
    "legs": ("results",),
    "ablation": ("n_v", "n_phi", "trials", "seed"),  # notebook 09 (invland_lib.analysis.ablation)
    "twin": ("latencies_ms", "trials_per_condition"),  # notebook 04 (invland_lib.hardware.twin.latency_sweep)
    # notebook 12 (invland_lib.analysis.engines, .calibration): the map grid and the held-out cells
    "engines": ("n_v", "n_phi", "trials", "heldout_v", "heldout_phi", "heldout_trials"),
}


def pipeline_profiles(path: str | Path = PROFILES_PATH) -> dict[str, dict[str, Any]]:
    """Every pipeline profile in ``path``: name -> settings (a ValueError when malformed)."""
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as err:
        raise ValueError(f"pipeline profiles {path} are not valid YAML: {err}") from None
    if not isinstance(raw, dict) or not raw:
        raise ValueError(f"pipeline profiles {path} must map profile names to settings")
    for name, prof in raw.items():
        if not isinstance(prof, dict):
            raise ValueError(f"profile {name!r} in {path} must be a mapping, got {prof!r}")
        missing = [k for k in REQUIRED_KEYS if k not in prof]
        unknown = sorted(set(prof) - set(REQUIRED_KEYS))
        if missing or unknown:
            raise ValueError(
                f"profile {name!r} in {path}: missing key(s) {missing}, unknown key(s) {unknown}; "
                f"the keys are {list(REQUIRED_KEYS)}"
            )
        for section, keys in SECTION_KEYS.items():
            if not isinstance(prof[section], dict) or sorted(prof[section]) != sorted(keys):
                raise ValueError(f"profile {name!r} in {path}: {section} must have exactly the keys {list(keys)}")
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
