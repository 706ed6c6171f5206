"""Studies: the YAML is checked before anything runs; tasks run on a local Ray; re-runs skip and resume."""

import dataclasses
import json
import socket
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from invland_lib.cli import main
from invland_lib.experiments.study import (
    MARKER,
    StudyError,
    check_address,
    load_study,
    parse_study,
    plan,
    run_study,
)
from invland_lib.learn.training import TrainConfig, TrainingRun, read_log
from invland_lib.provenance import read_parquet_provenance

REPO = Path(__file__).resolve().parents[2]
TINY = {
    "name": "tiny",
    "grid": {"preset": ["paper"], "gear": ["NL"], "seed": [0], "method": ["sac", "ephe", "pgpe"]},
    "sac": {"config": "quick", "episodes": 30, "checkpoint_every": 10},
    "sweep": {"v": [2.5], "phi": [60.0], "trials": 2},
    "per_condition": {"v": [2.5], "phi": [45.0, 60.0], "eval_landings": 2, "max_episodes": 1},
}


def _with(**changes):
    raw = json.loads(json.dumps(TINY))
    for dotted, value in changes.items():
        section, _, key = dotted.partition("__")
        if key:
            raw[section][key] = value
        else:
            raw[section] = value
    return raw


def test_tasks_of_the_tiny_study():
    study = parse_study(TINY)
    kinds = [t.kind for t in study.tasks]
    assert kinds == ["train", "sweep", "ephe", "ephe", "pgpe", "pgpe"]
    sweep = study.tasks[1]
    assert sweep.depends_on == study.tasks[0].task_id == "sac/paper/NL/seed0/train"
    train_cfg = study.tasks[0].config["train_config"]
    assert train_cfg["episodes"] == 30 and train_cfg["env"]["gear"] == "NL" and train_cfg["torch_threads"] == 1
    ephe = study.tasks[2].config
    assert (ephe["v_mps"], ephe["phi_deg"], ephe["run"]) == (2.5, 45.0, 0)
    # the two cells draw from different seeds; ephe and pgpe share them (paired starts)
    assert study.tasks[2].config["run_seed"] != study.tasks[3].config["run_seed"]
    assert study.tasks[2].config["run_seed"] == study.tasks[4].config["run_seed"]


def test_shipped_studies_parse():
    legs = load_study(REPO / "studies" / "legs.yaml")
    assert len(legs.tasks) == 6 * 3 * 2  # gears x seeds x (train, sweep)
    assert {t.config["gear"] for t in legs.tasks} == {"NL", "NS", "WL", "WS", "XNL", "XNS"}
    legs_small = load_study(REPO / "studies" / "legs_small.yaml")
    assert len(legs_small.tasks) == 6 * 3 * 2
    assert {t.config["train_config"]["episodes"] for t in legs_small.tasks if t.kind == "train"} == {3000}
    small = load_study(REPO / "studies" / "per_condition_small.yaml")
    assert len(small.tasks) == 2 * 3 * 3
    pc = load_study(REPO / "studies" / "per_condition.yaml")
    presets = {t.config["preset"] for t in pc.tasks}
    assert len(pc.tasks) == 2 * len(presets) * 3 * 21 * 17  # methods x presets x runs x cells
    assert {t.kind for t in pc.tasks} == {"ephe", "pgpe"}


def test_the_committed_legs_study_is_what_its_yaml_describes():
    """data/studies/legs_small/: the results of studies/legs_small.yaml, every task done."""
    from invland_lib.experiments.legs import gear_grid_means, load_study_rates

    results = REPO / "data" / "studies" / "legs_small" / "results.parquet"
    prov = read_parquet_provenance(results)
    assert prov["config"] == yaml.safe_load((REPO / "studies" / "legs_small.yaml").read_text())
    table = pd.read_parquet(results)
    assert len(table) == 36 and (table["status"] == "done").all()
    assert sorted(table.loc[table.kind == "sweep", "seed"]) == sorted([0, 1, 2] * 6)
    rates = load_study_rates(results)
    assert len(rates) == 6 * 3 * 11 * 9 and (rates["n"] == 10).all()
    means = gear_grid_means(rates)
    assert list(means["gear"]) == ["NL", "NS", "WL", "WS", "XNL", "XNS"] and (means["seeds"] == 3).all()
    # the gathered rates are each sweep's summary: its grid mean is the sweep row's mean_four_leg_rate
    sweeps = table[table.kind == "sweep"].set_index(["gear", "seed"])["mean_four_leg_rate"]
    per_seed = rates.groupby(["gear", "seed"])["four_leg_rate"].mean()
    assert np.allclose(per_seed.loc[sweeps.index], sweeps)


@pytest.mark.parametrize(
    "raw, match",
    [
        (_with(extra=1), r"study: unknown key 'extra'"),
        (_with(grid__gears=["NL"]), r"grid: unknown key 'gears'; did you mean 'gear'\?"),
        (_with(sac__lr=0.1), r"sac: unknown key 'lr'"),
        (_with(per_condition__trials=3), r"per_condition: unknown key 'trials'"),
        (_with(grid__gear=["NL", "XL"]), r"unknown grid.gear\[1\] 'XL'; choose one of \['NL', 'NS'"),
        (_with(grid__preset=["gazebo"]), r"unknown grid.preset\[0\] 'gazebo'"),
        (_with(grid__method=["sac", "ppo"]), r"unknown grid.method\[1\] 'ppo'"),
        (_with(grid__gear=[]), r"grid.gear must not be empty"),
        (_with(grid__seed=[]), r"grid.seed must not be empty"),
        (_with(per_condition__v=[]), r"per_condition.v must not be empty"),
        (_with(grid__seed=[-1]), r"grid.seed\[0\] must be an integer >= 0, got -1"),
        (_with(grid__method=None), r"grid.method is required"),
        (_with(sac__config="nonexistent"), r"sac.config"),
        (_with(sac__episodes=0), r"sac.episodes must be an integer >= 1"),
        (_with(grid__method=["ephe"]), r"sweep sweeps trained SAC policies"),
        (_with(sweep__v={"min": 1.5, "n": 3}), r"sweep.v.max is required"),
        (_with(grid__gear=["NL", "NL"]), r"grid.gear lists a value twice"),
        ([1, 2], r"mapping"),
    ],
)
def test_bad_study_input_is_a_clear_error(raw, match):
    with pytest.raises(StudyError, match=match):
        parse_study(raw)


def test_tensorboard_option_reaches_the_training_tasks_only(tmp_path):
    from invland_lib.experiments.study import execute_task

    study = parse_study({**_with(grid__method=["sac"], per_condition=None), "tensorboard": str(tmp_path / "tb")})
    train_task, sweep_task = study.tasks
    assert train_task.tensorboard_dir == str(tmp_path / "tb" / "sac" / "paper" / "NL" / "seed0")
    assert sweep_task.tensorboard_dir is None
    assert train_task.config == parse_study(_with(grid__method=["sac"], per_condition=None)).tasks[0].config
    with pytest.raises(StudyError, match="tensorboard: input should be a valid string, got 3"):
        parse_study({**TINY, "tensorboard": 3})
    short = dataclasses.replace(
        train_task, config={**train_task.config, "train_config": {**train_task.config["train_config"], "episodes": 3}}
    )
    execute_task(short, tmp_path / "out")
    assert len(list(Path(train_task.tensorboard_dir).glob("events.out.tfevents.*"))) == 1


def test_a_sweep_row_carries_its_training_seed(tmp_path):
    from invland_lib.experiments.study import _results_table

    study = parse_study(_with(grid__method=["sac"], grid__seed=[0, 1], sweep__seed=5, per_condition=None))
    assert [t.config["seed"] for t in study.tasks] == [0, 5, 1, 5]  # a sweep's own seed key is the sweep seed
    rows = {t.task_id: {"status": "done", "seed": 99} for t in study.tasks}
    table = _results_table(study, tmp_path, rows)
    assert table["seed"].tolist() == [0, 0, 1, 1]
    assert table["sweep_seed"].tolist()[1::2] == [5, 5] and table["sweep_seed"].isna().tolist()[::2] == [True, True]


def test_optional_presets_are_included_only_where_defined():
    raw = _with(grid__optional_preset=["paper", "not_a_preset"])
    study = parse_study(raw)
    assert {t.config["preset"] for t in study.tasks} == {"paper"}
    assert any("not_a_preset" in n for n in study.notes)


def test_cli_reports_a_bad_study_before_running(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_with(grid__gear=["ZZ"])))
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "unknown grid.gear[0] 'ZZ'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    assert main(["study", str(tmp_path / "missing.yaml")]) == 2
    assert "study file not found" in capsys.readouterr().err


def test_dry_run_lists_the_tasks(tmp_path, capsys):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    assert main(["study", str(path), "--out", str(tmp_path / "out"), "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert sum(line.startswith("pending") for line in out) == 6
    assert "(after sac/paper/NL/seed0/train)" in out[1]
    assert not (tmp_path / "out").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_address_is_an_error_before_anything_runs(tmp_path):
    address = f"127.0.0.1:{_free_port()}"
    with pytest.raises(StudyError, match="unreachable"):
        check_address(address, timeout_s=1.0)
    with pytest.raises(StudyError, match="--address must be"):
        check_address("no-port-here")
    with pytest.raises(StudyError, match="unreachable"):
        run_study(parse_study(TINY), tmp_path / "out", address=address, progress=False)
    assert not (tmp_path / "out").exists()


def test_a_marker_with_another_config_is_refused(tmp_path):
    study = parse_study(TINY)
    task = study.tasks[2]
    task.out_dir(tmp_path).mkdir(parents=True)
    (task.out_dir(tmp_path) / MARKER).write_text(json.dumps({"config": {**task.config, "eval_landings": 99}}))
    with pytest.raises(StudyError, match=r"different config \(eval_landings\)"):
        plan(study, tmp_path)
    (task.out_dir(tmp_path) / MARKER).write_text("{not json")
    with pytest.raises(StudyError, match="corrupt completion marker"):
        plan(study, tmp_path)


@pytest.mark.slow
def test_a_tiny_study_on_local_ray_then_skip_and_resume(tmp_path, capsys):
    study = parse_study(TINY)
    out = tmp_path / "study"
    # An interrupted training run (10 of 30 episodes, checkpointed) waits in the train task's dir.
    train_task = study.tasks[0]
    cfg = TrainConfig(**train_task.config["train_config"])
    TrainingRun(cfg, 0, train_task.out_dir(out), progress=False, stop_after=10).run()
    first10 = read_log(train_task.out_dir(out))
    assert len(first10) == 10
    states = plan(study, out)
    assert states.resumes.tolist() == [True, False, False, False, False, False]

    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)  # run_study uses it and leaves it up
    try:
        table = run_study(study, out, progress=False)
        assert ray.is_initialized()  # a Ray it did not start is left running
        # A failing task is recorded and fails the sweep waiting for it; nothing else is lost.
        sac_only = parse_study(_with(grid__method=["sac"], per_condition=None))
        bad = tmp_path / "bad"
        # Another config's run that made a checkpoint (a start that made nothing would be replaced).
        (bad / sac_only.tasks[0].task_id / "checkpoint").mkdir(parents=True)
        (bad / sac_only.tasks[0].task_id / "config.json").write_text(json.dumps({"config": {}, "seed": 0}))
        (bad / sac_only.tasks[0].task_id / "checkpoint" / "state.json").write_text(json.dumps({"episodes": 1}))
        failed = run_study(sac_only, bad, progress=False)
    finally:
        ray.shutdown()
    assert failed.status.tolist() == ["failed", "failed"]
    # The training run refuses a directory another config made (learn.training.TrainingRun), and the
    # sweep waiting on it fails with it.
    assert all("made by another config or other code" in e for e in failed.error), failed.error.tolist()
    assert not (bad / sac_only.tasks[0].task_id / MARKER).exists()
    assert (table.status == "done").all(), table[["task_id", "error"]]
    log = read_log(train_task.out_dir(out))
    assert len(log) == 30  # resumed to the target
    pd.testing.assert_frame_equal(log.head(10)[["episode", "reward"]], first10[["episode", "reward"]])
    per_cond = table[table.kind.isin(["ephe", "pgpe"])]
    assert (per_cond.rollouts_to_convergence == 6).all() and (per_cond.rollouts_total == 24).all()
    assert per_cond.four_leg_rate.between(0, 1).all()
    sweep = table.set_index("kind").loc["sweep"]
    assert 0.0 <= sweep.mean_four_leg_rate <= 1.0
    assert (Path(sweep.out_dir) / "rates.parquet").exists()
    gathered = pd.read_parquet(out / "sweep_rates.parquet")
    assert gathered[["task_id", "preset", "gear", "seed"]].iloc[0].tolist() == [sweep.task_id, "paper", "NL", 0]
    assert len(gathered) == 1 and gathered.four_leg_rate.iloc[0] == sweep.mean_four_leg_rate
    stored = pd.read_parquet(out / "results.parquet")
    assert len(stored) == 6
    prov = read_parquet_provenance(out / "results.parquet")
    assert prov["kind"] == "study" and prov["ray"]["cluster_cpus"] == 2 and prov["config"]["name"] == "tiny"

    # Re-run from the command line (its own local Ray): finished tasks are skipped; a task whose
    # marker is gone runs again, with the same seeded result.
    (study.tasks[3].out_dir(out) / MARKER).unlink()
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    assert main(["study", str(path), "--out", str(out), "--num-cpus", "2", "--no-progress"]) == 0
    again = pd.read_parquet(out / "results.parquet")
    assert again.status.tolist() == ["skipped", "skipped", "skipped", "done", "skipped", "skipped"]
    assert again.loc[3, "four_leg_rate"] == table.loc[3, "four_leg_rate"]
    assert main(["study", str(path), "--out", str(out), "--no-progress"]) == 0  # all done: Ray is not started
    assert "6 skipped" in capsys.readouterr().out


# ------------------------------------------------------------------------------ batched seeds
def _sac_study(seeds, gears=("NL",), **sac):
    return parse_study(
        {
            "name": "batch",
            "grid": {"preset": ["paper"], "gear": list(gears), "seed": list(seeds), "method": ["sac"]},
            "sac": {"config": "quick", "episodes": 20, "checkpoint_every": 10, **sac},
        }
    )


def test_train_groups_batch_seeds_only_when_tasks_outnumber_cpus():
    from invland_lib.experiments.study import train_groups

    def ids(groups):
        return [[t.config["seed"] for t in g] for g in groups]

    tasks = _sac_study([0, 1, 2]).tasks
    assert ids(train_groups(tasks, cpus=3)) == [[0], [1], [2]]  # a core each: no batching
    assert ids(train_groups(tasks, cpus=2)) == [[0, 1], [2]]
    assert ids(train_groups(tasks, cpus=1)) == [[0, 1, 2]]
    # two gears: a batch never mixes configs; each gear gets its share of the cpus
    two = _sac_study([0, 1, 2], gears=("NL", "WS")).tasks
    groups = train_groups(two, cpus=2)
    assert ids(groups) == [[0, 1, 2], [0, 1, 2]]
    assert [{t.config["gear"] for t in g} for g in groups] == [{"NL"}, {"WS"}]
    assert ids(train_groups(two, cpus=4)) == [[0, 1], [2], [0, 1], [2]]
    # plain SB3 SAC is outside the batched trainer's scope: one task each
    assert ids(train_groups(_sac_study([0, 1], config="sb3_defaults").tasks, cpus=1)) == [[0], [1]]
    with pytest.raises(StudyError, match="cpus must be >= 1"):
        train_groups(tasks, cpus=0)


def test_tasks_with_tensorboard_train_on_their_own():
    from invland_lib.experiments.study import train_groups

    raw = {
        "name": "tb",
        "grid": {"preset": ["paper"], "gear": ["NL"], "seed": [0, 1], "method": ["sac"]},
        "sac": {"config": "quick", "episodes": 20},
        "tensorboard": "runs/tb",
    }
    assert [len(g) for g in train_groups(parse_study(raw).tasks, cpus=1)] == [1, 1]


@pytest.mark.slow
def test_batched_study_training_gives_the_per_seed_results(tmp_path):
    """On one CPU the two seeds train as one batch; their logs equal those of one task per seed."""
    import ray

    study = _sac_study([0, 1])
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        batched = run_study(study, tmp_path / "batched", progress=False)
        single = run_study(study, tmp_path / "single", progress=False, batch_seeds=False)
    finally:
        ray.shutdown()
    assert (batched.status == "done").all() and (single.status == "done").all(), batched[["task_id", "error"]]
    assert batched.batch_seeds.tolist() == ["[0, 1]", "[0, 1]"]  # the table keeps lists as text
    assert "batch_seeds" not in single or single.batch_seeds.isna().all()
    for task in study.tasks:
        a = read_log(task.out_dir(tmp_path / "batched")).drop(columns="wall_s")
        b = read_log(task.out_dir(tmp_path / "single")).drop(columns="wall_s")
        assert len(a) == 20
        pd.testing.assert_frame_equal(a, b, check_exact=True)
        prov = json.loads((task.out_dir(tmp_path / "batched") / "provenance.json").read_text())
        assert prov["trainer"] == "batched_sac" and prov["batch_seeds"] == [0, 1]
        assert json.loads((task.out_dir(tmp_path / "batched") / MARKER).read_text())["config"] == task.config
    assert read_parquet_provenance(tmp_path / "batched" / "results.parquet")["batch_seeds"] is True
