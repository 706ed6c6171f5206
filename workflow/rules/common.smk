# Shared by the rules: the profile, paths, and the digests rules put in their params.
import json
import sys
import time
from pathlib import Path

from invland_lib.pipeline import steps as pipeline
from invland_lib.pipeline.profiles import load_profile, profile_names
from invland_lib.learn.training import load_config

P = config.get("profile", "quick")
if P not in profile_names():
    raise ValueError(f"unknown profile {P!r}; choose one of {profile_names()} (--config profile=NAME)")
PROFILE = load_profile(P)
TRAIN = load_config(PROFILE["train_config"])
PY = sys.executable
STEP = f"{PY} -m invland_lib.pipeline.steps"
RUNS = f"data/runs/{P}"
# this profile's rendered notebooks and index (a quick run never overwrites the paper run's)
REPORTS = pipeline.reports_dir(P).as_posix()
BENCH = f"{RUNS}/.bench"
START = Path(BENCH) / ".started"
PRESETS = list(pipeline.PRESET_ORDER)


wildcard_constraints:
    preset="|".join(PRESETS),


def data(name):
    return f"data/{name}"


def tables(name, preset="paper"):
    """data/<name>_<profile>.<ext> (with the preset in the name when it is not paper)."""
    return data(pipeline.profiled(name, P, preset))


def cfg(obj):
    """A param value Snakemake compares between runs: the config, as sorted JSON."""
    return json.dumps(obj, sort_keys=True, default=str)


def code(step, notebook=None):
    return pipeline.step_digest(step, notebook)
