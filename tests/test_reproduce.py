"""`make reproduce`'s caching: each step is reused only when its inputs and code digest are unchanged.

The fast tests drive single steps (baselines, a scripted sweep, a notebook's decision) with an
injected code digest; the slow one runs the whole pipeline on a tiny profile in a copy of the
repository, then checks what a dry run says after nothing changed, after an edit to a plot and
after an edit to the simulator.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import invland_lib.provenance as provenance_module
from invland_lib.provenance import code_digest, read_parquet_provenance

REPO = Path(__file__).resolve().parents[1]


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def rp():
    return _load("invland_reproduce", REPO / "scripts" / "reproduce.py")


def _last(plan):
    return plan.decisions[-1].action, plan.decisions[-1].reason


def test_baselines_are_reused_until_their_code_or_size_changes(rp, tmp_path, monkeypatch):
    path = tmp_path / "baselines_quick.json"
    plan = rp.Plan()
    rp.step_baselines(path, 3, plan)
    assert _last(plan) == ("run", "no baselines yet")
    stored = json.loads(path.read_text())
    assert set(stored["rewards"]) == {"scripted baseline", "random baseline"}
    assert stored["provenance"]["code_digest"] == code_digest() and stored["inputs"]["episodes"] == 3
    before = path.read_bytes()
    rp.step_baselines(path, 3, plan)
    assert plan.decisions[-1].action == "reuse" and path.read_bytes() == before
    dry = rp.Plan(dry_run=True)
    rp.step_baselines(path, 4, dry)
    assert _last(dry) == ("rerun", "episodes changed: 3 -> 4") and path.read_bytes() == before
    monkeypatch.setattr(rp, "code_digest", lambda upto=None: "feedfeedfeedfeed")
    rp.step_baselines(path, 3, dry)
    assert _last(dry) == ("rerun", f"code_digest changed: {code_digest('analysis')} -> feedfeedfeedfeed")


def test_a_sweep_is_reused_until_the_simulator_code_changes(rp, tmp_path, monkeypatch):
    rates, trials = (
        tmp_path / "landing_rates_scripted_quick.parquet",
        tmp_path / "landing_trials_scripted_quick.parquet",
    )
    sweep = {"n_v": 2, "n_phi": 2, "trials": 1, "seed": 0}
    plan = rp.Plan()
    rp.step_sweep("sweep scripted", "scripted", sweep, rates, trials, 1, plan)
    assert _last(plan)[0] == "run"
    prov = read_parquet_provenance(rates)
    assert prov["config"]["code_digest"] == code_digest("analysis") and prov["code_digest"] == code_digest()
    assert prov["config"]["v_values"] == [1.5, 3.5] and prov["config"]["phi_values"] == [30.0, 90.0]
    rp.step_sweep("sweep scripted", "scripted", sweep, rates, trials, 1, plan)
    assert plan.decisions[-1].action == "reuse"
    dry = rp.Plan(dry_run=True)
    rp.step_sweep("sweep scripted", "scripted", {**sweep, "trials": 2}, rates, trials, 1, dry)
    assert _last(dry) == ("rerun", "trials changed: 1 -> 2")
    monkeypatch.setattr(provenance_module, "code_digest", lambda upto=None: "0000111122223333")
    rp.step_sweep("sweep scripted", "scripted", sweep, rates, trials, 1, dry)
    assert _last(dry) == ("rerun", f"code_digest changed: {code_digest('analysis')} -> 0000111122223333")


def test_a_notebook_reruns_when_its_code_inputs_or_upstream_steps_change(rp, tmp_path, monkeypatch):
    reports, table = tmp_path / "reports", tmp_path / "input.parquet"
    reports.mkdir()
    table.write_bytes(b"one")
    name, params = "07_summary", {"profile": "quick", "data_dir": str(tmp_path), "workers": 2}
    plan = rp.Plan(dry_run=True)
    assert rp.notebook_decision(name, params, reports, [table], plan)[:2] == ("run", "no 07_summary.html yet")
    (reports / f"{name}.html").write_text("<html></html>")
    _, _, parts = rp.notebook_decision(name, params, reports, [table], plan)
    (reports / f".{name}.inputs.json").write_text(json.dumps({"parts": parts}))
    action, reason, _ = rp.notebook_decision(name, params, reports, [table], plan)
    assert action == "reuse" and code_digest() in reason
    # Only the number of workers differs: still the same results.
    assert rp.notebook_decision(name, {**params, "workers": 1}, reports, [table], plan)[0] == "reuse"
    table.write_bytes(b"two")
    action, reason, _ = rp.notebook_decision(name, params, reports, [table], plan)
    assert action == "rerun" and reason.startswith("inputs.") and reason.endswith("changed")
    table.write_bytes(b"one")
    plan.changing[str(table.resolve())] = "notebook 01_reward_convergence"
    action, reason, _ = rp.notebook_decision(name, params, reports, [table], plan)
    assert (action, reason.split(" is ")[1]) == ("rerun", "rewritten by step 'notebook 01_reward_convergence'")
    monkeypatch.setattr(rp, "code_digest", lambda upto=None: "abcdabcdabcdabcd")
    action, reason, _ = rp.notebook_decision(name, params, reports, [table], rp.Plan(dry_run=True))
    assert (action, reason) == ("rerun", f"code_digest changed: {code_digest()} -> abcdabcdabcdabcd")


def test_the_claims_notebook_does_not_take_its_own_output_as_input(rp):
    own = {o.rsplit(".", 1)[0] for o in rp.NOTEBOOK_OUTPUTS["07_summary"]}
    assert own == {"claims", "claims_authors_gazebo"} and not own & set(rp.CLAIM_INPUTS)
    outputs = [o for nb, outs in rp.NOTEBOOK_OUTPUTS.items() if nb != "07_summary" for o in outs] + rp.SWEEP_OUTPUTS
    written = {o.rsplit(".", 1)[0] for o in outputs}
    assert set(rp.CLAIM_INPUTS) <= written


def test_the_side_lane_runs_beside_the_caller_in_order_and_reraises(rp):
    import threading

    seen = []
    gate = threading.Event()

    def task(k):
        gate.wait(5)  # held until the caller has gone on: the task runs beside it
        seen.append((k, threading.current_thread().name.startswith("side")))

    side = rp.SideLane(2)
    try:
        side.submit(task, 1)
        side.submit(task, 2)
        assert seen == []  # submit did not wait
        gate.set()
        side.wait()
        assert seen == [(1, True), (2, True)]
        side.submit(lambda: 1 / 0)
        with pytest.raises(ZeroDivisionError):
            side.wait()
        side.wait()  # a failure is raised once
    finally:
        side.close()
    inline = rp.SideLane(1)  # one worker: each task runs at once, in the caller
    inline.submit(seen.append, ("inline", threading.current_thread().name))
    assert seen[-1] == ("inline", threading.current_thread().name)
    assert set(rp.SIDE_NOTEBOOKS) < {stem for stem, _, _ in rp.NOTEBOOKS}


# ------------------------------------------------------------------------------ the whole pipeline
TINY_PROFILE = {
    "train_config": "quick",
    "no_dr": {"seed": 0, "episodes": 20},
    "sweep": {"n_v": 2, "n_phi": 2, "trials": 1, "seed": 0},
    "baseline_episodes": 3,
    "robustness": {"n_episodes": 1},
    "per_condition": {"n_v": 2, "n_phi": 2, "runs": [0], "eval_landings": 1, "max_episodes": 1, "results": ""},
    "legs": {"results": "data/studies/legs_small/results.parquet"},
    "ablation": {"n_v": 2, "n_phi": 2, "trials": 1, "seed": 0},
}


def _steps(output: str) -> dict[str, tuple[str, str]]:
    out = {}
    for line in output.splitlines():
        m = re.match(r"  (.+?): (run|rerun|resume|reuse|always) \((.*)\)$", line)
        if m:
            out[m.group(1)] = (m.group(2), m.group(3))
    return out


@pytest.fixture(scope="module")
def repo_copy(tmp_path_factory):
    """A copy of the repository whose quick profile is tiny, after one full `make reproduce`."""
    root = tmp_path_factory.mktemp("repo")
    for item in ("invland_lib", "scripts", "notebooks", "README.md", "pyproject.toml", "data/studies"):
        src = REPO / item
        if src.is_dir():
            shutil.copytree(src, root / item, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))  # makes parents
        else:
            shutil.copy2(src, root / item)
    cfg_path = root / "invland_lib" / "learn" / "configs" / "quick.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg.update(seeds=[0], episodes=20, checkpoint_every=10)
    cfg_path.write_text(yaml.safe_dump(cfg))
    profile_files = sorted(p for p in root.rglob("profiles.yaml"))
    assert profile_files, "no profiles.yaml in the repository"
    for path in profile_files:
        profiles = yaml.safe_load(path.read_text())
        profiles["quick"] = TINY_PROFILE
        path.write_text(yaml.safe_dump(profiles))
    env = {**os.environ, "PYTHONPATH": str(root)}  # MUJOCO_GL as it is: render.setup_gl picks a backend
    run = subprocess.run(
        # two workers: training groups in parallel, the light notebooks and HTML on the side lane
        [sys.executable, "scripts/reproduce.py", "--profile", "quick", "--workers", "2"],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return root, env


def _dry_run(root: Path, env: dict) -> dict[str, tuple[str, str]]:
    run = subprocess.run(
        [sys.executable, "scripts/reproduce.py", "--profile", "quick", "--dry-run"],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return _steps(run.stdout)


@pytest.mark.slow
def test_dry_run_names_what_an_edit_reruns(repo_copy):
    root, env = repo_copy
    readme = (root / "README.md").read_text()
    assert "- **Landing-rate map**" in readme and "<!-- results:end -->" in readme
    steps = _dry_run(root, env)
    cached = {k: v for k, v in steps.items() if v[0] != "always"}
    assert "notebook 07_summary" in cached and "train seed_0" in cached and "sweep scripted" in cached
    assert {k for k, v in cached.items() if v[0] != "reuse"} <= {"landing clip"}  # no GL backend: no clip

    # An edit to a plot: the notebooks rerun, the training runs are reused.
    plots = root / "invland_lib" / "analysis" / "plots.py"
    original = plots.read_text()
    plots.write_text(original + "\n# touched\n")
    steps = _dry_run(root, env)
    assert steps["train seed_0"][0] == "reuse" and steps["train no_dr"][0] == "reuse"
    assert steps["baselines"][0] == "rerun" and steps["notebook 01_reward_convergence"] == (
        "rerun",
        "input data/baselines_quick.json is rewritten by step 'baselines'",
    )
    assert steps["notebook 06_policy_region"][0] == "rerun"
    assert steps["notebook 06_policy_region"][1].startswith("code_digest changed: ")
    assert steps["sweep scripted"][0] == "rerun" and steps["sweep scripted"][1].startswith("code_digest changed: ")
    plots.write_text(original)
    assert all(v[0] in ("reuse", "always") for k, v in _dry_run(root, env).items() if k != "landing clip")

    # An edit to the simulator: everything that depends on it reruns, and says why.
    sim = root / "invland_lib" / "sim" / "simulator.py"
    sim.write_text(sim.read_text() + "\n# touched\n")
    steps = _dry_run(root, env)
    for step in ("train seed_0", "train no_dr", "baselines", "sweep scripted"):
        action, reason = steps[step]
        assert action == "rerun" and re.fullmatch(r"code.digest changed: \w{16} -> \w{16}", reason), (step, reason)
    for step in ("notebook 01_reward_convergence", "notebook 03_landing_rates", "notebook 07_summary", "summary"):
        assert steps[step][0] == "rerun", steps[step]
    assert "rewritten by step" in steps["notebook 07_summary"][1]


def test_the_fidelity_step_runs_once_its_inputs_exist_and_is_reused_after(rp, tmp_path, monkeypatch):
    import pandas as pd

    from invland_lib.provenance import write_parquet_atomic

    data = tmp_path / "data"
    data.mkdir()
    effects, rates = rp.fidelity_inputs(data, "quick")
    plan = rp.Plan()
    assert rp.step_fidelity(data, "quick", plan) is None and not plan.decisions  # no inputs: skipped
    plan.changing[str(effects.resolve())] = "notebook 09_fidelity"  # a dry run: an earlier step writes it
    plan.changing[str(rates.resolve())] = "sweep authors_gazebo"
    dry = rp.Plan(dry_run=True, changing=dict(plan.changing))
    rp.step_fidelity(data, "quick", dry)
    assert _last(dry) == ("run", "no fidelity_quick.parquet yet") and not (data / "fidelity_quick.parquet").exists()
    cells = [(v, phi) for v in (1.5, 3.0) for phi in (30.0, 60.0)]
    write_parquet_atomic(
        pd.DataFrame({"v_mps": [c[0] for c in cells], "phi_deg": [c[1] for c in cells], "n": 20}).assign(
            four_leg_rate=[0.0, 0.9, 1.0, 0.6], two_leg_rate=0.0
        ),
        rates,
    )
    write_parquet_atomic(
        pd.DataFrame(
            [("mass", "slow_steep_mean", -0.5, 0.05)], columns=["factor", "trend", "left_out_delta", "left_out_se"]
        ),
        effects,
    )
    plan = rp.Plan()
    path = rp.step_fidelity(data, "quick", plan)
    assert _last(plan) == ("run", "no fidelity_quick.parquet yet")
    table = pd.read_parquet(path)
    assert table.set_index("trend").loc["slow_steep_mean", "measured"] == pytest.approx(0.9)
    assert "Leaving out “mass” lowers it by 0.50 ± 0.05" in table.set_index("trend").loc["slow_steep_mean", "why"]
    prov = read_parquet_provenance(path)
    assert prov["kind"] == "fidelity" and prov["config"] == rp.derived_key(rp.fidelity_inputs(data, "quick"))
    rp.step_fidelity(data, "quick", plan)
    assert plan.decisions[-1].action == "reuse"
    pending = rp.Plan(changing={str(rates.resolve()): "sweep authors_gazebo"})
    rp.step_fidelity(data, "quick", pending)
    assert _last(pending)[0] == "rerun" and "rewritten by step 'sweep authors_gazebo'" in _last(pending)[1]
    monkeypatch.setattr(rp, "code_digest", lambda upto=None: "feedfeedfeedfeed")
    dry = rp.Plan(dry_run=True)
    rp.step_fidelity(data, "quick", dry)
    assert _last(dry)[0] == "rerun" and _last(dry)[1].startswith("code_digest changed: ")


def test_seed_sweeps_sweep_every_run_but_the_chosen_one(rp, tmp_path):
    runs = tmp_path / "runs" / "quick"
    by_preset = {
        "paper": [runs / "seed_0", runs / "seed_1"],
        "authors_gazebo": [runs / "authors_gazebo" / "seed_0", runs / "authors_gazebo" / "seed_1"],
    }
    chosen = {"paper": runs / "seed_1" / "policy.zip", "authors_gazebo": runs / "authors_gazebo/seed_0/policy.zip"}
    main = {
        "paper": (tmp_path / "landing_rates_quick.parquet", tmp_path / "landing_trials_quick.parquet"),
        "authors_gazebo": (tmp_path / "authors.parquet", tmp_path / "authors_trials.parquet"),
    }
    plan = rp.Plan(dry_run=True)
    sweep = {"n_v": 2, "n_phi": 2, "trials": 2, "seed": 0}
    entries = rp.step_seed_sweeps(by_preset, chosen, main, runs, sweep, 1, plan)
    a1 = runs / "authors_gazebo" / "seed_1"
    assert entries == [
        ("paper", 0, False, runs / "seed_0" / "landing_rates.parquet", runs / "seed_0" / "landing_trials.parquet"),
        ("paper", 1, True, *main["paper"]),
        ("authors_gazebo", 0, True, *main["authors_gazebo"]),
        ("authors_gazebo", 1, False, a1 / "landing_rates.parquet", a1 / "landing_trials.parquet"),
    ]
    # The policies do not exist yet (training writes them): the two sweeps are planned, nothing else.
    assert [(d.step, d.action) for d in plan.decisions] == [
        ("sweep seed_0", "run"),
        ("sweep authors_gazebo/seed_1", "run"),
    ]


def test_the_seed_trends_step_tabulates_every_run_and_feeds_the_fidelity_table(rp, tmp_path):
    import pandas as pd

    from invland_lib.provenance import write_parquet_atomic

    data = tmp_path / "data"
    data.mkdir()
    cells = [(v, phi) for v in (1.5, 3.0) for phi in (30.0, 60.0)]

    def rates(path, r):
        table = pd.DataFrame({"v_mps": [c[0] for c in cells], "phi_deg": [c[1] for c in cells], "n": 20})
        write_parquet_atomic(
            table.assign(four_leg_rate=r, two_leg_rate=0.0, mean_tau_trg_s=0.23, std_tau_trg_landed_s=0.003), path
        )
        return path

    def trials(path):  # only its hash matters here
        write_parquet_atomic(pd.DataFrame({"trial": [0]}), path)
        return path

    entries = [
        ("authors_gazebo", 0, True, rates(data / "a0.parquet", [0.6, 0.3, 0.8, 0.9]), trials(data / "t0.parquet")),
        ("authors_gazebo", 1, False, rates(data / "a1.parquet", [1.0, 1.0, 1.0, 0.0]), trials(data / "t1.parquet")),
        ("paper", 0, True, rates(data / "p0.parquet", [1.0, 0.2, 1.0, 1.0]), trials(data / "t2.parquet")),
    ]
    plan = rp.Plan()
    path = rp.step_seed_trends(entries, data, "quick", plan)
    assert path == data / "seed_trends_quick.parquet" and _last(plan) == ("run", "no seed_trends_quick.parquet yet")
    table = pd.read_parquet(path)
    assert table[["preset", "seed", "chosen"]].values.tolist() == [
        ["authors_gazebo", 0, True],
        ["authors_gazebo", 1, False],
        ["paper", 0, True],
    ]
    assert table["mean_four_leg_rate"].tolist() == pytest.approx([0.65, 0.75, 0.8])
    assert table["rates_path"].tolist() == [str(data / n) for n in ("a0.parquet", "a1.parquet", "p0.parquet")]
    assert table["trials_path"].tolist() == [str(data / n) for n in ("t0.parquet", "t1.parquet", "t2.parquet")]
    prov = read_parquet_provenance(path)
    assert prov["kind"] == "seed_trends" and prov["seeds"] == [0, 1]
    rp.step_seed_trends(entries, data, "quick", plan)
    assert plan.decisions[-1].action == "reuse"
    rates(data / "a1.parquet", [0.0, 1.0, 1.0, 0.0])
    rp.step_seed_trends(entries, data, "quick", plan)
    assert plan.decisions[-1].action == "rerun" and "a1.parquet" in plan.decisions[-1].reason
    write_parquet_atomic(pd.DataFrame({"trial": [0, 1]}), data / "t1.parquet")  # a trials table alone changed
    rp.step_seed_trends(entries, data, "quick", plan)
    assert plan.decisions[-1].action == "rerun" and "t1.parquet" in plan.decisions[-1].reason
    # The fidelity table reads it once it exists: the spread over the authors_gazebo seeds.
    effects, authors = rp.fidelity_inputs(data, "quick")[:2]
    assert rp.fidelity_inputs(data, "quick")[2:] == [path]
    write_parquet_atomic(pd.read_parquet(data / "a0.parquet"), authors)
    write_parquet_atomic(pd.DataFrame(columns=["factor", "trend", "left_out_delta", "left_out_se"]), effects)
    fidelity = pd.read_parquet(rp.step_fidelity(data, "quick", rp.Plan())).set_index("trend")
    assert fidelity["n_seeds"].tolist() == [2] * 4
    assert fidelity.loc["mean_four_leg_rate", ["seeds_min", "seeds_max", "seeds_met"]].tolist() == pytest.approx(
        [0.5, 0.65, 1]
    )


def _fake_group(jobs):
    """A stand-in for one training group: sleeps 0.5 s per run, then marks each run done."""
    import time

    time.sleep(0.5 * len(jobs))
    for job in jobs:
        Path(job[3]).mkdir(parents=True)
    return [job[3] for job in jobs]


@pytest.mark.parametrize("workers", [1, 2])
def test_training_groups_by_preset_and_the_steps_needing_no_policy_run_once_a_core_is_free(
    rp, tmp_path, monkeypatch, workers
):
    """The no-DR run trains among the paper preset's seeds (3 runs: 1.5 s), authors_gazebo's
    2 seeds by themselves (1.0 s). With 2 workers the independent steps start on the core the
    shorter group frees, while the longer one still runs; with 1 worker, after both."""
    monkeypatch.setattr(rp, "_train_group", _fake_group)
    jobs = [
        ("quick", 0, None, str(tmp_path / "seed_0"), "paper"),
        ("quick", 1, None, str(tmp_path / "seed_1"), "paper"),
        ("quick", 0, None, str(tmp_path / "authors_gazebo" / "seed_0"), "authors_gazebo"),
        ("quick", 1, None, str(tmp_path / "authors_gazebo" / "seed_1"), "authors_gazebo"),
        ("no_dr", 0, 3000, str(tmp_path / "no_dr"), "paper"),
    ]
    seen = []

    def meanwhile(free):
        seen.append((free, sorted(p.name for p in tmp_path.rglob("seed_*")), (tmp_path / "no_dr").exists()))

    dirs = rp.train_all(jobs, workers, meanwhile)
    assert dirs == [Path(j[3]) for j in jobs] and all(d.is_dir() for d in dirs)
    if workers == 2:
        # authors_gazebo's group has finished; the paper group (with no_dr) has not
        assert seen == [(1, ["seed_0", "seed_1"], False)]
        assert (tmp_path / "authors_gazebo" / "seed_0").is_dir()
    else:
        assert seen == [(1, ["seed_0", "seed_0", "seed_1", "seed_1"], True)]
