"""`make reproduce`: the steps of invland_lib.pipeline.steps, the digests that decide what the
Snakemake workflow reruns, and (slow) the whole workflow on a tiny profile in a copy of the
repository, with what its dry run lists after nothing changed, after a plot edit and after a
simulator edit.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from invland_lib.pipeline import steps as pipeline
from invland_lib.pipeline.profiles import load_profile
from invland_lib.provenance import (
    module_digest,
    module_files,
    notebook_modules,
    provenance,
    read_parquet_provenance,
    write_parquet_atomic,
)

REPO = Path(__file__).resolve().parents[2]


# ------------------------------------------------------------------------------ digests
def test_a_module_digest_follows_the_files_its_module_imports_and_no_other(package_copy):
    evaluation = module_files(["invland_lib.eval.sweep"], package_copy)
    rel = {p.relative_to(package_copy).as_posix() for p in evaluation}
    # its own file, the packages above it, the simulator stack it imports and the facts' CSV
    assert {"eval/sweep.py", "eval/__init__.py", "__init__.py", "sim/simulator.py"} <= rel
    assert "facts/paper_trials.csv" in rel
    assert "report/figures.py" not in rel and "report/index.py" not in rel
    # a module naming a data folder of its own depends on its files
    training = {
        p.relative_to(package_copy).as_posix() for p in module_files(["invland_lib.learn.training"], package_copy)
    }
    assert "learn/configs/quick.yaml" in training and "report/figures.py" not in training

    names = ["invland_lib.eval.sweep", "invland_lib.learn.training", "invland_lib.report.figures"]
    before = {n: module_digest([n], root=package_copy) for n in names}
    assert all(re.fullmatch(r"[0-9a-f]{16}", d) for d in before.values())
    plots = package_copy / "report" / "figures.py"
    plots.write_text(plots.read_text() + "\n# an edit to a plot\n")
    after = {n: module_digest([n], root=package_copy) for n in names}
    assert after["invland_lib.report.figures"] != before["invland_lib.report.figures"]
    assert after["invland_lib.eval.sweep"] == before["invland_lib.eval.sweep"]
    assert after["invland_lib.learn.training"] == before["invland_lib.learn.training"]
    sim = package_copy / "sim" / "simulator.py"
    sim.write_text(sim.read_text() + "\n# an edit to the simulator\n")
    assert all(module_digest([n], root=package_copy) != after[n] for n in names)


def test_an_import_inside_a_function_is_not_a_dependency_of_its_module(tmp_path):
    pkg = tmp_path / "invland_lib"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from invland_lib import b\n\ndef f():\n    from invland_lib import c\n")
    (pkg / "b.py").write_text("from . import d\n")
    (pkg / "c.py").write_text("")
    (pkg / "d.py").write_text("")
    got = [p.name for p in module_files(["invland_lib.a"], pkg)]
    assert got == ["__init__.py", "a.py", "b.py", "d.py"]


def test_notebook_modules_are_the_library_imports_of_its_cells():
    mods = notebook_modules(REPO / "notebooks" / "03_landing_rates.ipynb")
    assert "invland_lib.report.figures" in mods and "invland_lib.eval.sweep" in mods
    assert all(m.startswith("invland_lib") for m in mods)


def test_a_step_digest_is_of_the_step_alone():
    digests = {s: pipeline.step_digest(s) for s in pipeline.STEPS}
    assert len(set(digests.values())) == len(digests)  # each step runs other code
    nb = pipeline.step_digest("notebook", REPO / "notebooks" / "06_policy_region.ipynb")
    assert nb.startswith(digests["notebook"] + "-")
    with pytest.raises(ValueError, match="unknown step 'trian'"):
        pipeline.step_digest("trian")


# ------------------------------------------------------------------------------ steps
def test_every_notebook_parameter_the_pipeline_sets_is_declared_in_the_notebook(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runs = tmp_path / "data" / "runs" / "quick"
    runs.mkdir(parents=True)
    (runs / "paper.chosen.json").write_text(json.dumps({"policy": str(runs / "seed_0" / "policy.zip")}))
    for name, _, _ in pipeline.NOTEBOOKS:
        nb = json.loads((REPO / "notebooks" / f"{name}.ipynb").read_text())
        cell = next(c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", []))
        declared = set(re.findall(r"^(\w+)\s*:", "".join(cell["source"]), re.M))
        params = pipeline.notebook_params(name, "quick", workers=2)
        assert set(params) <= declared, (name, set(params) - declared)
        assert params["profile"] == "quick"
        # each table the notebook reads is named by a parameter, or found in data_dir by the profile
        named = {Path(v).name for v in params.values() if isinstance(v, str)}
        wanted = {pipeline.profiled(t, "quick") for t in pipeline.NOTEBOOK_TABLES[name]}
        assert wanted <= named or Path(params.get("data_dir", "")).is_absolute(), (name, wanted - named)
    assert pipeline.notebook_params("03_landing_rates", "quick", 2)["n_v"] == 11
    assert pipeline.notebook_params("08_robustness", "quick", 2)["rates"] == str(
        tmp_path / "data" / "robustness_quick.parquet"
    )
    with pytest.raises(ValueError, match="unknown notebook 'nb99'"):
        pipeline.notebook_params("nb99", "quick", 2)


def test_each_table_a_notebook_reads_is_written_by_one_step():
    """12 steps write the notebooks' 26 tables, one step each; each step is a command."""
    owners = [(t, step) for step, outs in pipeline.STEP_OUTPUTS.items() for t in outs]
    assert len(pipeline.STEP_OUTPUTS) == 12 and len(owners) == 26
    assert len({t for t, _ in owners}) == len(owners)  # one step per table
    assert set(pipeline.STEP_OUTPUTS) <= set(pipeline.STEPS)
    read = {t for tables in pipeline.NOTEBOOK_TABLES.values() for t in tables}
    assert read <= {t for t, _ in owners}  # no notebook reads a table no step makes
    assert {t for t, _ in owners} - read == {"robustness_trials.parquet"}  # every other table is drawn
    assert set(pipeline.NOTEBOOK_TABLES) == {nb for nb, _, _ in pipeline.NOTEBOOKS}


def _log(path: Path, rewards: list[float], seed: int) -> None:
    path.mkdir(parents=True)
    write_parquet_atomic(
        pd.DataFrame({"seed": seed, "episode": range(1, len(rewards) + 1), "reward": rewards}),
        path / "episodes.parquet",
    )


def test_choose_takes_the_seed_with_the_best_final_reward(tmp_path):
    runs = tmp_path / "runs"
    _log(runs / "seed_0", [0.9] * 100 + [0.2] * 500, 0)  # better early, worse over the last 500
    _log(runs / "seed_1", [0.1] * 100 + [0.5] * 500, 1)
    _log(runs / "no_dr" / "seed_0", [1.0] * 600, 0)  # never chosen: not a seed of the preset
    manifest = tmp_path / "paper.trained.json"
    entries = [
        {"seed": 0, "dir": str(runs / "seed_0"), "no_dr": False},
        {"seed": 1, "dir": str(runs / "seed_1"), "no_dr": False},
        {"seed": 0, "dir": str(runs / "no_dr" / "seed_0"), "no_dr": True},
    ]
    manifest.write_text(json.dumps({"runs": entries}))
    out = pipeline.choose(manifest, tmp_path / "paper.chosen.json")
    assert json.loads(out.read_text()) == {"policy": str(runs / "seed_1" / "policy.zip"), "seed": 1}
    assert pipeline.trained_runs(manifest, no_dr=True) == [runs / "no_dr" / "seed_0"]


def test_the_convergence_table_names_the_train_config_of_its_runs(tmp_path):
    """The README names the training config from this table's provenance (report.readme)."""
    from invland_lib.report.summary import seed_convergence

    runs = tmp_path / "runs"
    entries = []
    for seed in (0, 1):
        (runs / f"seed_{seed}").mkdir(parents=True)
        log = pd.DataFrame({"seed": seed, "episode": range(1, 801), "reward": [0.5] * 300 + [0.9] * 500})
        prov = provenance({"name": "paper", "episodes": 800}, [seed], kind="training_log")
        write_parquet_atomic(log, runs / f"seed_{seed}" / "episodes.parquet", prov)
        entries.append({"seed": seed, "dir": str(runs / f"seed_{seed}"), "no_dr": False})
    manifest = tmp_path / "paper.trained.json"
    manifest.write_text(json.dumps({"runs": entries}))
    out = pipeline.convergence(manifest, tmp_path / "reward_convergence_t.parquet", "t")
    prov = read_parquet_provenance(out)
    assert prov["config"]["training_config"] == {"name": "paper", "episodes": 800} and prov["seeds"] == [0, 1]
    rows = seed_convergence(pd.read_parquet(out))
    assert [r["final_reward"] for r in rows] == [pytest.approx(0.9)] * 2 and rows[0]["n_episodes"] == 800


def test_the_no_dr_arm_trains_the_dr_arms_seeds(monkeypatch):
    seeds, dirs = pipeline.no_dr_runs("quick", "data")
    assert seeds == [0, 1] and dirs == [Path("data/runs/quick/no_dr/seed_0"), Path("data/runs/quick/no_dr/seed_1")]
    prof = {**load_profile("quick"), "no_dr": {"seeds": [0], "episodes": 3000}}
    monkeypatch.setattr(pipeline, "load_profile", lambda name: prof)
    with pytest.raises(
        ValueError, match=r"no_dr.seeds must be the seeds of train config 'quick' .*\[0, 1\], got \[0\]"
    ):
        pipeline.no_dr_runs("quick")


def test_ship_picks_the_no_dr_seed_by_the_same_rule(tmp_path, monkeypatch):
    import invland_lib.learn.pretrained as pretrained

    runs = tmp_path / "runs"
    _log(runs / "no_dr" / "seed_0", [0.3] * 600, 0)
    _log(runs / "no_dr" / "seed_1", [0.6] * 600, 1)  # the higher final reward
    entries = [{"seed": s, "dir": str(runs / "no_dr" / f"seed_{s}"), "no_dr": True} for s in (0, 1)]
    manifest = tmp_path / "paper.trained.json"
    manifest.write_text(json.dumps({"runs": entries}))
    chosen = tmp_path / "c.json"
    chosen.write_text(json.dumps({"policy": str(runs / "seed_0" / "policy.zip"), "seed": 0}))
    shipped = []
    monkeypatch.setattr(pretrained, "ship_policy", lambda run, name, **kw: shipped.append((run, name, kw)))
    pipeline.ship(str(chosen), str(chosen), str(manifest))
    run, name, kw = shipped[-1]
    assert (run, name) == (runs / "no_dr" / "seed_1", "no_dr")
    assert kw["chosen_by"].startswith(pretrained.CHOSEN_BY_RULE + " among the paper profile's runs without domain")


def test_seed_sweeps_sweep_every_run_but_the_chosen_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runs = Path("data/runs/quick/authors_gazebo")
    manifest = tmp_path / "m.json"
    manifest.write_text(
        json.dumps({"runs": [{"seed": s, "dir": str(runs / f"seed_{s}"), "no_dr": False} for s in (0, 1, 2)]})
    )
    chosen = tmp_path / "c.json"
    chosen.write_text(json.dumps({"policy": str(runs / "seed_1" / "policy.zip"), "seed": 1}))
    swept = []
    monkeypatch.setattr(
        pipeline,
        "sweep",
        lambda profile, policy, rates, trials, workers, preset, step: swept.append(
            (Path(policy).relative_to(tmp_path).as_posix(), rates, preset, step)
        ),
    )
    out = pipeline.seed_sweeps(
        "quick", "authors_gazebo", manifest, chosen, "main_r.parquet", "main_t.parquet", tmp_path / "e.json", 2
    )
    a = "data/runs/quick/authors_gazebo"
    assert swept == [
        (f"{a}/seed_0/policy.zip", f"{a}/seed_0/landing_rates.parquet", "authors_gazebo", f"sweep {a}/seed_0"),
        (f"{a}/seed_2/policy.zip", f"{a}/seed_2/landing_rates.parquet", "authors_gazebo", f"sweep {a}/seed_2"),
    ]
    assert json.loads(out.read_text())["entries"] == [
        ["authors_gazebo", 0, False, f"{a}/seed_0/landing_rates.parquet", f"{a}/seed_0/landing_trials.parquet"],
        ["authors_gazebo", 1, True, "main_r.parquet", "main_t.parquet"],
        ["authors_gazebo", 2, False, f"{a}/seed_2/landing_rates.parquet", f"{a}/seed_2/landing_trials.parquet"],
    ]


def test_the_seed_trends_step_tabulates_every_run_and_feeds_the_fidelity_table(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data = Path("data")
    data.mkdir()
    cells = [(v, phi) for v in (1.5, 3.0) for phi in (30.0, 60.0)]

    def rates(name, r):
        table = pd.DataFrame({"v_mps": [c[0] for c in cells], "phi_deg": [c[1] for c in cells], "n": 20})
        write_parquet_atomic(
            table.assign(four_leg_rate=r, two_leg_rate=0.0, mean_tau_trg_s=0.23, std_tau_trg_landed_s=0.003),
            data / name,
        )
        return str(data / name)

    def trials(name):
        write_parquet_atomic(pd.DataFrame({"trial": [0]}), data / name)
        return str(data / name)

    authors = [
        ["authors_gazebo", 0, True, rates("a0.parquet", [0.6, 0.3, 0.8, 0.9]), trials("t0.parquet")],
        ["authors_gazebo", 1, False, rates("a1.parquet", [1.0, 1.0, 1.0, 0.0]), trials("t1.parquet")],
    ]
    paper = [["paper", 0, True, rates("p0.parquet", [1.0, 0.2, 1.0, 1.0]), trials("t2.parquet")]]
    (data / "a.json").write_text(json.dumps({"entries": authors}))
    (data / "p.json").write_text(json.dumps({"entries": paper}))
    # the paper preset's runs come first, whatever order the lists are given in
    path = pipeline.seed_trends([str(data / "a.json"), str(data / "p.json")], str(data / "st.parquet"), "quick")
    table = pd.read_parquet(path)
    assert table[["preset", "seed", "chosen"]].values.tolist() == [
        ["paper", 0, True],
        ["authors_gazebo", 0, True],
        ["authors_gazebo", 1, False],
    ]
    assert table["mean_four_leg_rate"].tolist() == pytest.approx([0.8, 0.65, 0.75])
    assert table["rates_path"].tolist() == ["data/p0.parquet", "data/a0.parquet", "data/a1.parquet"]
    prov = read_parquet_provenance(path)
    assert prov["kind"] == "seed_trends" and prov["seeds"] == [0, 1]
    assert set(prov["config"]["inputs"]) == {f"data/{n}.parquet" for n in ("a0", "a1", "p0", "t0", "t1", "t2")}
    # The fidelity table reads it: the spread over the authors_gazebo seeds.
    write_parquet_atomic(pd.DataFrame(columns=["factor", "trend", "left_out_delta", "left_out_se"]), data / "e.parquet")
    out = pipeline.fidelity("data/e.parquet", authors[0][3], str(path), "data/f.parquet", "quick")
    fidelity = pd.read_parquet(out).set_index("trend")
    assert fidelity["n_seeds"].tolist() == [2] * 4
    assert fidelity.loc["mean_four_leg_rate", ["seeds_min", "seeds_max", "seeds_met"]].tolist() == pytest.approx(
        [0.65, 0.75, 1]
    )
    assert read_parquet_provenance(out)["kind"] == "fidelity"


def test_timings_count_the_jobs_that_ran_since_the_workflow_started(tmp_path):
    bench = tmp_path / "bench"
    bench.mkdir()
    for name, s in (("train_paper", 100.0), ("train_authors_gazebo", 80.0), ("notebook_01", 5.0), ("old", 9.0)):
        (bench / f"{name}.tsv").write_text(f"s\th:m:s\n{s}\t0:00:00\n")
    os.utime(bench / "old.tsv", (1.0, 1.0))  # from an earlier run
    (bench / ".started").write_text("1000.0")
    out = pipeline.timings("quick", str(bench), str(tmp_path / "t.json"))
    t = json.loads(out.read_text())["timings"]
    assert t["train_s"] == 100.0 and t["notebooks_s"] == 5.0
    assert (t["steps"], t["steps_run"], t["train_steps_run"]) == (4, 3, 2)


def test_the_step_command_names_a_wrong_option(capsys):
    with pytest.raises(SystemExit):
        pipeline.main(["choose", "--manifest", "m.json", "--oops", "x"])
    assert "step choose takes no --oops; it takes manifest, out" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        pipeline.main(["baselines", "--profile", "quik", "--out", "x.json"])
    assert "unknown profile 'quik'" in capsys.readouterr().err


# ------------------------------------------------------------------------------ the whole workflow
TINY_PROFILE = {
    "train_config": "quick",
    "no_dr": {"seeds": [0, 1], "episodes": 20},
    "sweep": {"n_v": 2, "n_phi": 2, "trials": 1, "seed": 0},
    "baseline_episodes": 3,
    "robustness": {"n_episodes": 1},
    "per_condition": {"n_v": 2, "n_phi": 2, "runs": [0], "eval_landings": 1, "max_episodes": 1, "results": ""},
    "legs": {"results": "data/studies/legs_small/results.parquet"},
    "ablation": {"n_v": 2, "n_phi": 2, "trials": 1, "seed": 0},
    "twin": {"latencies_ms": [0, 10], "trials_per_condition": 1},
    "engines": {"n_v": 2, "n_phi": 2, "trials": 1, "heldout_v": [2.0], "heldout_phi": [60.0], "heldout_trials": 1},
    "surfaces": {
        "n_v": 2,
        "n_phi": 2,
        "trials": 1,
        "seed": 0,
        "angles": [90, 135, 180],
        "leg_search": "data/studies/leg_search/results.parquet",
    },
}


@pytest.fixture(scope="module")
def repo_copy(tmp_path_factory):
    """A copy of the repository whose quick profile is tiny, after one whole workflow run."""
    root = tmp_path_factory.mktemp("repo")
    items = ("invland_lib", "scripts", "notebooks", "workflow", "README.md", "pyproject.toml", "data/studies")
    for item in items:
        src = REPO / item
        if src.is_dir():
            shutil.copytree(src, root / item, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(src, root / item)
    for name in ("convergence_paper_3000ep.parquet", "convergence_sb3_defaults_3000ep.parquet"):
        shutil.copy2(REPO / "data" / name, root / "data" / name)
    cfg_path = root / "invland_lib" / "learn" / "configs" / "quick.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg.update(seeds=[0, 1], episodes=20, checkpoint_every=10)
    cfg_path.write_text(yaml.safe_dump(cfg))
    path = root / "invland_lib" / "pipeline" / "profiles.yaml"
    profiles = yaml.safe_load(path.read_text())
    profiles["quick"] = TINY_PROFILE
    path.write_text(yaml.safe_dump(profiles))
    env = {**os.environ, "PYTHONPATH": str(root), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    run = _snakemake(root, env)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return root, env


def _snakemake(root: Path, env: dict, *args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", "--cores", "2", "--config", "profile=quick", *args]
    return subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=1500)


def _dry_run(root: Path, env: dict) -> dict[str, str]:
    """rule -> reason, of each job a dry run lists."""
    run = _snakemake(root, env, "-n")
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    jobs, rule = {}, None
    for line in run.stdout.splitlines():
        m = re.match(r"(?:local)?rule (\w+):", line)
        if m:
            rule = m.group(1)
        m = re.match(r"\s+reason: (.*)", line)
        if m and rule:
            jobs[rule] = m.group(1)
    return jobs


@pytest.mark.slow
def test_the_workflow_reruns_what_an_edit_touches(repo_copy):
    root, env = repo_copy
    for path in ("reports/quick/index.html", "data/summary_quick.parquet", "data/fidelity_quick.parquet"):
        assert (root / path).is_file(), path
    readme = (root / "README.md").read_text()
    assert "- **Learning and landing**" in readme and "<!-- results:end -->" in readme
    assert json.loads((root / "data/reproduce_timings_quick.json").read_text())["timings"]["train_steps_run"] == 2
    assert _dry_run(root, env) == {}  # nothing changed: nothing to do

    plots = root / "invland_lib" / "report" / "figures.py"
    original = plots.read_text()
    plots.write_text(original + "\n# touched\n")
    jobs = _dry_run(root, env)
    notebooks = {f"notebook_{nb}" for nb, _, _ in pipeline.NOTEBOOKS}
    # the 10 notebooks that draw with report/figures.py (07 draws no figure) and the report pages built from
    # them; no table step, no training, no sweep
    assert set(jobs) == (notebooks - {"notebook_07_summary"}) | {"all", "timings", "summary", "index"}, jobs
    assert "Params have changed since last execution" in jobs["notebook_06_policy_region"]
    plots.write_text(original)

    sim = root / "invland_lib" / "sim" / "simulator.py"
    sim.write_text(sim.read_text() + "\n# touched\n")
    jobs = _dry_run(root, env)
    for rule in ("train", "baselines", "sweep_scripted", "clip"):
        assert "Params have changed since last execution" in jobs[rule], (rule, jobs.get(rule))
    assert {
        "sweep_learned",
        "seed_trends",
        "claims",
        "ablation",
        "robustness",
        "notebook_07_summary",
        "summary",
    } <= set(jobs)


def test_the_committed_engine_tables_are_the_engines_steps_policy():
    """Notebook 12 reads, in a fresh clone, the committed trial tables; they are what the engines step
    flies (the shipped authors_gazebo policy on the quick profile's grid), so the step reads them back."""
    from invland_lib.learn.policies import policy_sha256

    config = read_parquet_provenance(REPO / "data" / "engines_policy_trials_quick.parquet")["config"]
    assert config["policy"] == pipeline.ENGINES_POLICY == "pretrained:authors_gazebo"
    assert config["policy_sha256"] == policy_sha256(pipeline.ENGINES_POLICY)
    v, phi = pipeline.grid(load_profile("quick")["engines"])
    assert config["v_values"] == [float(x) for x in v] and len(v) * len(phi) == 11 * 9
