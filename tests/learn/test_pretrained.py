"""The shipped policies (invland_lib.learn.pretrained): they load by name, are checked against
their records, and land."""

from __future__ import annotations

import json
import shutil
import warnings

import imageio.v3 as iio
import pandas as pd
import pytest

from invland_lib.eval.sweep import landing_rates, sweep
from invland_lib.learn import pretrained
from invland_lib.learn.policies import SACPolicy, make_policy, policy_sha256
from invland_lib.learn.pretrained import PRETRAINED_NAMES, StalePretrainedWarning, pretrained_path, pretrained_record
from invland_lib.pipeline.notebook_params import check_params, policy_file
from invland_lib.provenance import code_digest, sha256_file


@pytest.fixture
def shipped_copy(tmp_path, monkeypatch):
    """A private copy of the shipped folder, so a test may break it."""
    root = tmp_path / "pretrained"
    shutil.copytree(pretrained.PRETRAINED_DIR, root)
    monkeypatch.setattr(pretrained, "PRETRAINED_DIR", root)
    monkeypatch.setattr(pretrained, "_warned", set())
    return root


@pytest.mark.parametrize("name", PRETRAINED_NAMES)
def test_every_shipped_policy_loads_and_records_its_training(name):
    record = pretrained_record(f"pretrained:{name}")
    policy = make_policy(f"pretrained:{name}")
    assert isinstance(policy, SACPolicy)
    # The 3 -> 12 -> 12 -> 4 actor of the paper's Fig. 2 (docs/reference.md §5).
    assert [w.shape for w in policy.weights.values() if w.ndim == 2] == [(12, 3), (12, 12), (2, 12), (2, 12)]
    assert record["policy_sha256"] == sha256_file(pretrained_path(f"pretrained:{name}"))
    for key in ("config", "seeds", "code_digest", "git_commit", "date_utc", "chosen_by", "final_reward"):
        assert key in record, key
    # the paper profile's run length; surfaces: its own config's (surfaces_quick, 3000)
    assert record["episodes"] == (3000 if name == "surfaces" else 7000)
    assert record["final_reward"] > (0.6 if name == "surfaces" else 0.8)


def test_plain_pretrained_is_the_paper_preset_policy():
    assert pretrained_path("pretrained") == pretrained_path("pretrained:paper")
    assert pretrained_record("pretrained")["config"]["preset"] == "paper"
    assert pretrained_record("pretrained:authors_gazebo")["config"]["preset"] == "authors_gazebo"
    assert pretrained_record("pretrained:no_dr")["config"]["env"]["domain_randomization"] is False
    assert policy_sha256("pretrained") == sha256_file(pretrained_path("pretrained:paper"))
    assert policy_sha256("scripted") == "scripted"


def test_unknown_name_lists_the_choices():
    with pytest.raises(ValueError, match=r"unknown shipped policy 'pretrained:nope'.*pretrained:authors_gazebo"):
        make_policy("pretrained:nope")


def test_corrupt_zip_is_an_error_not_a_policy(shipped_copy):
    zip_path = shipped_copy / "paper" / "policy.zip"
    zip_path.write_bytes(zip_path.read_bytes()[:-10])
    with pytest.raises(ValueError, match="corrupt"):
        make_policy("pretrained")


def test_other_code_digest_warns_once(shipped_copy):
    rec_path = shipped_copy / "paper" / "provenance.json"
    rec = json.loads(rec_path.read_text())
    rec["learn_digest"] = "0000000000000000"
    rec_path.write_text(json.dumps(rec))
    with pytest.warns(StalePretrainedWarning, match="0000000000000000"):
        make_policy("pretrained")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_policy("pretrained")  # once per process


@pytest.mark.parametrize("name", PRETRAINED_NAMES)
def test_shipped_policies_were_trained_by_the_current_learn_layer(name):
    """Each record's learn digest is the one the current code keys training on: loading warns not."""
    assert pretrained_record(f"pretrained:{name}")["learn_digest"] == code_digest("learn")
    with warnings.catch_warnings():
        warnings.simplefilter("error", StalePretrainedWarning)
        pretrained_path(f"pretrained:{name}")


def test_ship_policy_records_the_runs_learn_digest_and_ships_fresh(shipped_copy, tmp_path):
    """ship_policy copies a run's zip with its identity's learn digest; the shipped copy loads
    without a stale warning, and the folder's change leaves the learn digest as it was."""
    run = tmp_path / "run"
    run.mkdir()
    shutil.copyfile(shipped_copy / "paper" / "policy.zip", run / "policy.zip")
    record = {"kind": "training_run", "code_digest": "whole-package", "out": "/x"}
    (run / "provenance.json").write_text(json.dumps(record))
    (run / "config.json").write_text(json.dumps({"config": {}, "seed": 3, "code_digest": code_digest("learn")}))
    pd.DataFrame({"episode": range(600), "reward": [0.5] * 100 + [0.9] * 500}).to_parquet(run / "episodes.parquet")
    before = code_digest("learn")
    pretrained.ship_policy(run, "no_dr", chosen_by="test")
    record = json.loads((shipped_copy / "no_dr" / "provenance.json").read_text())
    assert record["learn_digest"] == before and record["code_digest"] == "whole-package"
    assert record["final_reward"] == pytest.approx(0.9) and record["episodes"] == 600 and "out" not in record
    assert code_digest("learn") == before
    with warnings.catch_warnings():
        warnings.simplefilter("error", StalePretrainedWarning)
        pretrained_path("pretrained:no_dr")
    (run / "config.json").write_text("{}")
    with pytest.raises(ValueError, match="config.json holds no run identity"):
        pretrained.ship_policy(run, "no_dr")


def test_notebook_parameter_accepts_shipped_names():
    spec = {"policy": policy_file(special=("scripted",))}
    for value in ("pretrained", "pretrained:authors_gazebo", "scripted"):
        check_params({"policy": value}, spec)
    with pytest.raises(ValueError, match="does not exist"):
        check_params({"policy": "pretrained:nope"}, spec)


# Four-leg rates of the shipped policies at named conditions, 20 trials each with domain
# randomization, each preset's own sweep settings (seed 0); measured once and pinned, so that a
# change to the simulator, the environment or the policy file shows here.
PINNED = {
    "paper": {(3.0, 60.0): 0.95, (2.5, 45.0): 1.0, (1.6, 82.5): 0.15},
    # retrained under the authors' approach controller and the ODE-calibrated contacts (issue 22);
    # (2.0, 60) is one of its weak cells
    "authors_gazebo": {(3.0, 60.0): 1.0, (2.5, 45.0): 1.0, (1.6, 82.5): 1.0, (2.0, 60.0): 0.25},
}


@pytest.mark.parametrize("preset", sorted(PINNED))
def test_shipped_policy_lands_at_named_conditions(preset):
    cells = PINNED[preset]
    policy = make_policy(f"pretrained:{preset}")
    got = {}
    for v, phi in cells:
        rates = landing_rates(sweep(policy, [v], [phi], trials=20, seed=0, workers=1, progress=False, preset=preset))
        got[(v, phi)] = float(rates["four_leg_rate"].iloc[0])
    assert got == cells
    assert got[(3.0, 60.0)] >= 0.8  # fast approaches land (paper Sec. III-A)


@pytest.mark.slow
def test_landing_rate_notebook_runs_from_a_fresh_clone(tmp_path):
    """`papermill notebooks/03_landing_rates.ipynb out.ipynb` with its defaults, no training first:
    the default policy is the shipped one (about 2 minutes on 2 cores: the full 21 x 17 x 30 sweep)."""
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    (tmp_path / "notebooks").mkdir()
    shutil.copy(repo / "notebooks" / "03_landing_rates.ipynb", tmp_path / "notebooks")
    subprocess.run(
        [sys.executable, "-m", "papermill", "--no-progress-bar", "notebooks/03_landing_rates.ipynb", "out.ipynb"],
        cwd=tmp_path,
        check=True,
        capture_output=True,
    )
    rates = pd.read_parquet(tmp_path / "data" / "landing_rates_quick.parquet")
    assert len(rates) == 21 * 17
    assert (rates["n"] == 30).all()
    # The shipped policy is the paper profile's chosen one: its map is the one that profile's
    # summary reports (the same grid, trials and sweep seed 0).
    summary = pd.read_parquet(repo / "data" / "summary_paper.parquet").set_index("key")["value"]
    assert rates["four_leg_rate"].mean() == summary["map.mean"]
    assert (tmp_path / "figures" / "fig4a_landing_rates_quick.png").stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.render
def test_demo_maps_the_quick_grid_and_renders_a_four_leg_landing(tmp_path):
    """`make demo` (invland demo): the quick grid swept with the shipped policy, its map, and a GIF of
    a learned four-leg landing."""
    from invland_lib.pipeline.demo import CLIP_CONDITION, run_demo
    from invland_lib.sim import render

    try:
        render.setup_gl()
    except render.RenderUnavailable as err:
        pytest.skip(f"no headless OpenGL: {err}")
    res = run_demo(tmp_path, progress=False)
    rates = pd.read_parquet(tmp_path / "landing_rates.parquet")
    assert len(rates) == 11 * 9 and (rates["n"] == 20).all()
    assert res["summary"]["mean_four_leg_rate"] == rates["four_leg_rate"].mean()
    assert (tmp_path / "landing_rates.png").stat().st_size > 10_000
    assert CLIP_CONDITION == (3.0, 60.0)
    assert res["clip_outcome"]["pads_attached"] == 4 and not res["clip_outcome"]["body_contact"]
    frames = iio.imread(res["clip"])
    assert frames.shape[0] > 30 and frames.shape[1:] == (240, 320, 3)
