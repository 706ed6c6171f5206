"""Legs by search (invland_lib.experiments.leg_search): the design space's bounds, the study file's
checks, the results' forms, and (slow) a tiny search killed mid-way and resumed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from invland_lib.experiments import leg_search
from invland_lib.experiments.study import StudyError
from invland_lib.learn.training import env_object
from invland_lib.sim.params import LEG_DESIGN_BOUNDS, check_leg_design, leg_design

REPO = Path(__file__).resolve().parents[2]
TINY = {
    "name": "tiny",
    "search": {"trials": 3, "batch": 1, "presets": ["NL", "WS"], "target_surface_deg": 135},
    "train": {"config": "surfaces_quick", "episodes": 20, "checkpoint_every": 5},
    "sweep": {"v": [2.5], "phi": [60.0, 90.0], "trials": 1, "surfaces": [135, 180]},
}


def test_the_bounds_hold_the_six_presets_and_refuse_a_design_outside():
    assert LEG_DESIGN_BOUNDS == {
        "leg_angle_deg": (0.0, 60.0),
        "leg_length_m": (0.0375, 0.075),
        "hip_stiffness_nm_per_rad": (0.02, 0.32),
    }
    for gear in ("NL", "NS", "WL", "WS", "XNL", "XNS"):
        check_leg_design(leg_search.preset_design(gear))
    assert leg_search.preset_design("WS") == {
        "leg_angle_deg": 60.0,
        "leg_length_m": 0.0375,
        "hip_stiffness_nm_per_rad": 0.08,
    }
    with pytest.raises(ValueError, match=r"leg_angle_deg must be a number in \[0, 60\].*got 61"):
        leg_design(61.0, 0.05)
    with pytest.raises(ValueError, match=r"leg_length_m must be a number in \[0.0375, 0.075\]"):
        leg_design(30.0, 0.1)
    with pytest.raises(ValueError, match="unknown leg design parameter 'leg_mass'"):
        check_leg_design({"leg_mass": 1.0})


def test_a_design_becomes_the_robot_it_names():
    fields = leg_search.robot_fields(
        {"leg_angle_deg": 42.0, "leg_length_m": 0.05, "hip_stiffness_nm_per_rad": 0.16}, "S7"
    )
    robot = env_object("robot", fields)
    assert (robot.gear.name, robot.gear.leg_angle_deg, robot.gear.leg_length_m) == ("S7", 42.0, 0.05)
    assert robot.hip_stiffness_nm_per_rad == 0.16


def test_the_study_file_is_checked_key_by_key():
    search = leg_search.parse_search(TINY)
    assert (search.trials, search.batch, search.target_surface_deg) == (3, 1, 135.0)
    assert search.sweep["surfaces"] == [135.0, 180.0] and search.train["episodes"] == 20
    bad = [
        ({"search": {**TINY["search"], "presets": ["NL", "QQ"]}}, "search.presets must list distinct gear presets"),
        ({"search": {**TINY["search"], "bounds": {"leg_angle_deg": [0, 70]}}}, r"within \[0, 60\]"),
        ({"search": {**TINY["search"], "bounds": {"leg_angle_deg": [40, 60]}}}, "NL lies outside search.bounds"),
        ({"search": {**TINY["search"], "target_surface_deg": 90}}, "must include search.target_surface_deg 90"),
        ({"sweep": {**TINY["sweep"], "surfaces": [200]}}, "surface_angle_deg must be in"),
        ({"train": {"config": "nope"}}, "train.config"),
        ({"extra": 1}, r"unknown key\(s\) \['extra'\]"),
        ({"search": {**TINY["search"], "trials": 0}}, "search.trials must be an integer >= 1"),
    ]
    for change, message in bad:
        with pytest.raises(StudyError, match=message):
            leg_search.parse_search({**TINY, **change})


def test_a_design_id_follows_the_design_and_the_settings():
    s = leg_search.parse_search(TINY).settings()
    d = leg_search.preset_design("NL")
    assert leg_search.design_id(d, s) == leg_search.design_id(dict(d), json.loads(json.dumps(s)))
    assert leg_search.design_id({**d, "leg_angle_deg": 31.0}, s) != leg_search.design_id(d, s)
    assert leg_search.design_id(d, {**s, "target_surface_deg": 180.0}) != leg_search.design_id(d, s)


def _table() -> pd.DataFrame:
    rows = [
        ("NL", True, 30.0, 0.075, 0.08, 0.40, 0.70),
        ("WS", True, 60.0, 0.0375, 0.08, 0.55, 0.20),
        ("S2", False, 12.0, 0.06, 0.05, 0.80, 0.35),
    ]
    t = pd.DataFrame(
        rows,
        columns=["label", "preset", *leg_search.PARAMS, "four_leg_135deg", "four_leg_180deg"],
    )
    t["objective"] = t["four_leg_135deg"]
    t = t.sort_values("objective", ascending=False).reset_index(drop=True)
    t.insert(0, "rank", range(1, 4))
    t.insert(1, "trial", [2, 1, 0])
    return t


def test_per_surface_and_the_sentence_values_read_the_results_table():
    long = leg_search.per_surface(_table())
    assert len(long) == 6 and sorted(long["surface_angle_deg"].unique()) == [135.0, 180.0]
    assert long[(long.label == "WS") & (long.surface_angle_deg == 180.0)]["four_leg_rate"].item() == 0.20
    from invland_lib.report.sentences import sentence

    values = leg_search.search_values(_table(), 135.0)
    assert values["best"]["label"] == "S2" and values["best"]["objective"] == 0.8
    assert values["preset"] == {"label": "WS", "objective": 0.55} and values["verdict"] == "above"
    assert (values["n_searched"], values["n_presets"]) == (1, 2)
    text = sentence("leg_search", **values)
    assert text.startswith("At 135 deg the best searched design, S2 (legs at 12 deg, 60 mm, hip spring 0.050")
    assert "in 80% of trials, above the best preset WS (55%)" in text


def _done_markers(out: Path) -> dict[str, float]:
    return {p.parent.name: p.stat().st_mtime_ns for p in out.glob("designs/*/done.json")}


@pytest.mark.slow
def test_a_killed_search_resumes_without_rerunning_its_completed_trials(tmp_path):
    import yaml

    spec = tmp_path / "tiny.yaml"  # two presets, one at a time: killed after the first, resumed for the second
    tiny = {**TINY, "search": {**TINY["search"], "trials": 2}, "train": {**TINY["train"], "episodes": 10}}
    spec.write_text(yaml.safe_dump(tiny))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "invland_lib.cli", "study", str(spec), "--out", str(out), "--num-cpus", "1"]
    cmd.append("--no-progress")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    first = subprocess.Popen(cmd, env=env, cwd=tmp_path, start_new_session=True)
    deadline = time.monotonic() + 300
    while not _done_markers(out) and time.monotonic() < deadline and first.poll() is None:
        time.sleep(0.5)
    os.killpg(first.pid, signal.SIGKILL)  # the driver and the Ray it started
    first.wait()
    before = _done_markers(out)
    assert len(before) == 1, before
    assert not (out / "results.parquet").exists()
    run = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    after = _done_markers(out)
    assert len(after) == 2
    done_first = next(iter(before))
    assert after[done_first] == before[done_first]  # read again, not run again
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 2 and table["rank"].tolist() == [1, 2]
    assert set(table["label"]) == {"NL", "WS"} and table["design_id"].nunique() == 2
    nl = table[table.label == "NL"].iloc[0]
    assert (nl.leg_angle_deg, nl.leg_length_m, nl.hip_stiffness_nm_per_rad) == (30.0, 0.075, 0.08)
    assert table["objective"].equals(table["four_leg_135deg"])
    from invland_lib.provenance import read_parquet_provenance

    prov = read_parquet_provenance(out / "results.parquet")
    assert prov["kind"] == "leg_search" and prov["config"]["name"] == "tiny" and prov["optuna"]
    assert {"git_commit", "code_digest", "versions"} <= set(prov)
    rates = pd.read_parquet(out / "sweep_rates.parquet")
    assert len(rates) == 2 * 2 * 2  # trials x surfaces x cells
