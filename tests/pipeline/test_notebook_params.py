"""The notebooks' parameter checks (invland_lib.pipeline.notebook_params) and the pipeline profiles
they validate ``profile`` against (invland_lib.pipeline.profiles)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from invland_lib.eval.stats import wilson_interval
from invland_lib.eval.sweep import PAPER_PHI_GRID, PAPER_V_GRID
from invland_lib.learn.training import load_config, train_config_names
from invland_lib.pipeline.notebook_params import (
    boolean,
    check_params,
    existing_dir,
    existing_file,
    integer,
    json_number_map,
    list_of,
    number,
    number_list,
    one_of,
    params_model,
    text,
)
from invland_lib.pipeline.profiles import PROFILES_PATH, load_profile, pipeline_profiles, profile_names
from invland_lib.report.fidelity import MIN_TRIALS_PER_CELL


def _fails(spec, value, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        check_params({"x": value}, {"x": spec})


def _passes(spec, value) -> None:
    assert check_params({"x": value}, {"x": spec}) == {"x": value}


# ------------------------------------------------------------------------------ scalars
def test_integer_bounds_are_inclusive_or_strict_as_asked():
    _passes(integer(ge=1), 1)
    _passes(integer(ge=1), np.int64(7))
    _fails(integer(ge=1), 0, "x must be an integer >= 1, got 0")
    _fails(integer(ge=1), -1, "x must be an integer >= 1, got -1")
    _passes(integer(gt=0, le=3), 3)
    _fails(integer(gt=0, le=3), 4, "x must be an integer > 0 and <= 3, got 4")
    _fails(integer(gt=0, le=3), 0, "x must be an integer > 0 and <= 3, got 0")
    _fails(integer(lt=5), 5, "x must be an integer < 5, got 5")
    # Bools are ints in Python, floats are not integers: both refused.
    _fails(integer(ge=0), True, "x must be an integer >= 0, got True")
    _fails(integer(ge=0), 2.0, "x must be an integer >= 0, got 2.0")
    _fails(integer(), "3", "x must be an integer, got '3'")


def test_number_accepts_ints_and_refuses_nan_inf_and_bools():
    _passes(number(gt=0, le=10), 10)
    _passes(number(gt=0, le=10), 1e-9)
    _passes(number(gt=0, le=10), np.float32(2.5))
    _fails(number(gt=0, le=10), 0.0, "x must be a finite number > 0 and <= 10, got 0.0")
    _fails(number(gt=0, le=10), 10.000001, "x must be a finite number > 0 and <= 10, got 10.000001")
    _fails(number(), math.nan, "x must be a finite number, got nan")
    _fails(number(), math.inf, "x must be a finite number, got inf")
    _fails(number(), False, "x must be a finite number, got False")


def test_boolean_text_and_choices():
    _passes(boolean(), False)
    _passes(boolean(), np.bool_(True))
    _fails(boolean(), 1, "x must be True or False, got 1")
    _fails(boolean(), "True", "x must be True or False, got 'True'")
    _passes(text(), "")
    _fails(text(), 3, "x must be a string, got 3")
    _passes(one_of(["paper", "quick"]), "quick")
    _fails(one_of(["paper", "quick"]), "sb3_defaults", "unknown x 'sb3_defaults'; choose one of ['paper', 'quick']")
    _fails(one_of(["paper", "quick"]), 1, "x must be a string, got 1")
    _fails(one_of([1, 2]), 3, "unknown x 3; choose one of [1, 2]")


# ------------------------------------------------------------------------------ paths
def test_existing_file_with_special_values_and_a_content_check(tmp_path):
    good = tmp_path / "b.json"
    good.write_text('{"scripted baseline": 0.41, "random baseline": 0}')
    spec = existing_file(special=("",), check=json_number_map, hint='use "" for none')
    _passes(spec, "")  # special: accepted without a file and without the check
    _passes(spec, str(good))
    _fails(
        spec, str(tmp_path / "missing.json"), f'x {str(tmp_path / "missing.json")!r} does not exist (use "" for none)'
    )
    _fails(spec, str(tmp_path), "does not exist")  # a directory is not a file
    bad = tmp_path / "bad.json"
    bad.write_text('{"a": "high"}')
    _fails(spec, str(bad), "must hold a JSON object of name -> number")
    bad.write_text('{"a": true}')
    _fails(spec, str(bad), "must hold a JSON object of name -> number")
    bad.write_text("[0.4]")
    _fails(spec, str(bad), "must hold a JSON object of name -> number")
    bad.write_text("{not json")
    _fails(spec, str(bad), "is not valid JSON")
    _fails(existing_file(), "", "x '' does not exist")  # "" is only special when asked
    _fails(existing_file(), None, "x must be a string, got None")


def test_existing_dir_and_its_contents(tmp_path):
    spec = existing_dir(contains="seed_*/episodes.parquet")
    _fails(spec, str(tmp_path / "nope"), "is not a directory")
    _fails(spec, str(tmp_path), "holds no seed_*/episodes.parquet")
    (tmp_path / "seed_3").mkdir()
    _fails(spec, str(tmp_path), "holds no seed_*/episodes.parquet")  # the directory alone is not enough
    (tmp_path / "seed_3" / "episodes.parquet").write_bytes(b"")
    _passes(spec, str(tmp_path))
    _passes(existing_dir(), str(tmp_path))


# ------------------------------------------------------------------------------ lists
def test_number_lists_length_bounds_and_order():
    _passes(number_list(gt=0, le=2.1), [0.3, 2.1])
    _passes(number_list(), (1, 2.5))
    _fails(number_list(), [], "x must be a list of at least 1 item, got []")
    _fails(number_list(), 0.3, "x must be a list of at least 1 item, got 0.3")
    _fails(number_list(gt=0, le=2.1), [0.3, 2.2], "x[1] must be a finite number > 0 and <= 2.1, got 2.2")
    _fails(number_list(), [1.0, math.nan], "x[1] must be a finite number, got nan")
    rng = number_list(length=2, increasing=True)
    _passes(rng, [0.0, 0.5])
    _fails(rng, [0.0, 0.5, 1.0], "x must be a list of 2 items, got [0.0, 0.5, 1.0]")
    _fails(rng, [0.5, 0.5], "x must be increasing (each item above the one before), got [0.5, 0.5]")
    _fails(number_list(min_length=3), [1, 2], "x must be a list of at least 3 items")
    _passes(number_list(min_length=0), [])


def test_per_position_item_specs_name_the_item():
    pair = list_of([number(gt=0, le=10, hint="V, m/s"), number(gt=0, le=90, hint="phi, deg")])
    spec = list_of(pair)
    _passes(spec, [[2.25, 70.0], [2.75, 40]])
    _fails(spec, [[2.25, 70.0], [2.75, 95.0]], "x[1][1] must be a finite number > 0 and <= 90, got 95.0 (phi, deg)")
    _fails(spec, [[2.25, 70.0, 1.0]], "x[0] must be a list of 2 items, got [2.25, 70.0, 1.0]")
    _fails(spec, [[12.0, 70.0]], "x[0][0] must be a finite number > 0 and <= 10, got 12.0 (V, m/s)")
    _fails(spec, [], "x must be a list of at least 1 item, got []")


# ------------------------------------------------------------------------------ the call
def test_check_params_order_missing_names_and_the_first_error_wins():
    spec = {"v_min": number(gt=0, le=10), "v_max": number(gt=0, le=10), "n": integer(ge=1)}
    ns = {"v_min": 1.5, "v_max": 3.5, "n": 21, "other": object()}
    assert check_params(ns, spec, ordered=[("v_min", "v_max")]) == {"v_min": 1.5, "v_max": 3.5, "n": 21}
    assert check_params({**ns, "v_max": 1.5}, spec, ordered=[("v_min", "v_max")])["v_max"] == 1.5  # equal is fine
    with pytest.raises(ValueError, match=re.escape("need v_min <= v_max, got v_min=3.5, v_max=1.5")):
        check_params({**ns, "v_min": 3.5, "v_max": 1.5}, spec, ordered=[("v_min", "v_max")])
    with pytest.raises(ValueError, match="parameter n is not set"):
        check_params({"v_min": 1.5, "v_max": 3.5}, spec)
    # Checked in spec order: v_min's error comes before n's.
    with pytest.raises(ValueError, match="^v_min must be a finite number > 0 and <= 10, got -1; n must be an integer"):
        check_params({"v_min": -1, "v_max": 3.5, "n": 0}, spec)
    with pytest.raises(ValueError, match="ordered names w"):
        check_params(ns, spec, ordered=[("v_min", "w")])
    # the model refuses a parameter it does not know
    with pytest.raises(ValueError, match=r"unknown parameter 'n_v'; known: \['n', 'v_max', 'v_min'\]"):
        params_model(spec).model_validate({**{k: ns[k] for k in spec}, "n_v": 3})


# ------------------------------------------------------------------------------ pipeline profiles
def test_pipeline_profiles_are_not_train_configs():
    assert PROFILES_PATH.name == "profiles.yaml" and PROFILES_PATH.parent.name == "pipeline"
    assert profile_names() == ["paper", "quick"]
    assert set(profile_names()) < set(train_config_names())  # same names, different things
    quick, paper = load_profile("quick"), load_profile("paper")
    assert quick["sweep"] == {"n_v": 11, "n_phi": 9, "trials": 20, "seed": 0}
    # quick's map: every other V and phi of the paper's grid, the authors' 20 trials per cell
    for n, paper_axis in ((quick["sweep"]["n_v"], PAPER_V_GRID), (quick["sweep"]["n_phi"], PAPER_PHI_GRID)):
        axis = np.round(np.linspace(paper_axis[0], paper_axis[-1], n), 3)
        np.testing.assert_array_equal(axis, paper_axis[::2])
    assert quick["sweep"]["trials"] == MIN_TRIALS_PER_CELL == 20
    # quick's robustness levels: a rate to within +-0.1 at worst (profiles.yaml says so)
    lo, hi = wilson_interval(quick["robustness"]["n_episodes"] // 2, quick["robustness"]["n_episodes"])
    assert quick["robustness"]["n_episodes"] == 100 and 0.09 < (hi - lo) / 2 <= 0.1
    assert paper["sweep"]["trials"] == 30 and paper["baseline_episodes"] == 2000
    assert (quick["per_condition"]["n_v"], quick["per_condition"]["n_phi"], quick["per_condition"]["runs"]) == (
        6,
        5,
        [0],
    )
    assert paper["per_condition"]["runs"] == [0, 1, 2]  # the authors' three runs per cell (docs/reference.md §13)
    # The ablation: a coarse grid for quick, an 11 x 9 grid for paper (36 sweeps), >= 20 trials per cell.
    assert quick["ablation"] == {"n_v": 5, "n_phi": 5, "trials": 20, "seed": 0}
    assert paper["ablation"] == {"n_v": 11, "n_phi": 9, "trials": 20, "seed": 0}
    # The twin's latency sweep: 0-30 ms on its 10 ms mocap grid; quick flies 3 trials per feasible cell.
    assert quick["twin"] == {"latencies_ms": [0, 10, 20, 30], "trials_per_condition": 3}
    assert paper["twin"] == {"latencies_ms": [0, 10, 20, 30], "trials_per_condition": 5}
    # Every profile names a train config that loads, and its no-DR policy trains as long as those
    # with DR (the robustness study compares the two); the paper profile trains the paper's 5 seeds.
    for name, prof in pipeline_profiles().items():
        cfg = load_config(prof["train_config"])
        assert cfg.name == prof["train_config"], name
        assert prof["no_dr"]["episodes"] == cfg.episodes, name
        assert prof["no_dr"]["seeds"] == cfg.seeds, name  # the same seeds in both arms
    assert load_config(paper["train_config"]).seeds == [0, 1, 2, 3, 4]
    with pytest.raises(ValueError, match=re.escape("unknown profile 'sb3_defaults'; choose one of ['paper', 'quick']")):
        load_profile("sb3_defaults")


def test_malformed_pipeline_profiles_are_refused(tmp_path):
    path = tmp_path / "profiles.yaml"
    good = PROFILES_PATH.read_text()
    path.write_text(good)
    assert pipeline_profiles(path) == pipeline_profiles()
    path.write_text(good.replace("baseline_episodes: 400", "baseline_episode: 400"))
    with pytest.raises(
        ValueError, match=r"profile 'quick' .*unknown key 'baseline_episode'; did you mean 'baseline_episodes'\?"
    ):
        pipeline_profiles(path)
    path.write_text(
        good.replace("sweep: {n_v: 11, n_phi: 9, trials: 20, seed: 0}", "sweep: {n_v: 11, n_phi: 9, seed: 0}")
    )
    with pytest.raises(ValueError, match=r"profile 'quick' .*sweep.trials is required"):
        pipeline_profiles(path)
    path.write_text(
        good.replace('eval_landings: 20, max_episodes: 15, results: ""}', 'eval_landings: 20, results: ""}', 1)
    )
    with pytest.raises(ValueError, match=r"profile 'quick' .*per_condition.max_episodes is required"):
        pipeline_profiles(path)
    path.write_text(good.replace("  legs: {", "  leg_study: {", 1))
    with pytest.raises(ValueError, match=r"profile 'quick' .*unknown key 'leg_study'; did you mean 'legs'\?"):
        pipeline_profiles(path)
    path.write_text(good.replace("ablation: {n_v: 5, n_phi: 5, trials: 20, seed: 0}", "ablation: {n_v: 6}"))
    with pytest.raises(ValueError, match=r"profile 'quick' .*ablation.n_phi is required"):
        pipeline_profiles(path)
    path.write_text("quick: [1, 2]\n")
    with pytest.raises(ValueError, match="must be a mapping"):
        pipeline_profiles(path)
    path.write_text("quick: {a: [\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        pipeline_profiles(path)
    path.write_text("")
    with pytest.raises(ValueError, match="must map profile names"):
        pipeline_profiles(path)


def test_profile_values_are_typed_and_no_dr_takes_a_list_of_seeds(tmp_path):
    path = tmp_path / "profiles.yaml"
    good = PROFILES_PATH.read_text()
    quick_no_dr = "no_dr: {seeds: [0, 1], episodes: 3000}"
    assert quick_no_dr in good and pipeline_profiles()["quick"]["no_dr"] == {"seeds": [0, 1], "episodes": 3000}
    for bad, message in (
        ("no_dr: {episodes: 3000}", r"no_dr.seeds"),
        ("no_dr: {seed: 0, episodes: 3000}", r"no_dr"),  # the one-seed form of before is gone
        ("no_dr: {seeds: [0, 0], episodes: 3000}", r"no_dr.seeds must be distinct, got \[0, 0\]"),
        ("no_dr: {seeds: [], episodes: 3000}", r"no_dr.seeds"),
    ):
        path.write_text(good.replace(quick_no_dr, bad))
        with pytest.raises(ValueError, match=r"profile 'quick' .*" + message):
            pipeline_profiles(path)
    path.write_text(
        good.replace(
            "sweep: {n_v: 11, n_phi: 9, trials: 20, seed: 0}", "sweep: {n_v: 11, n_phi: 9, trials: 0, seed: 0}"
        )
    )
    with pytest.raises(ValueError, match=r"profile 'quick' .*sweep.trials must be an integer >= 1, got 0"):
        pipeline_profiles(path)
    path.write_text(
        good.replace(
            "latencies_ms: [0, 10, 20, 30], trials_per_condition: 3", "latencies_ms: [0, -10], trials_per_condition: 3"
        )
    )
    with pytest.raises(ValueError, match=r"profile 'quick' .*twin.latencies_ms\[1\] must be a finite number >= 0"):
        pipeline_profiles(path)
