"""The invland command line: help, flags checked by name, one My range, results on stdout and
messages on stderr, train's default and reruns, fly's explanation and clip; the optional extras."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest
import yaml

from invland_lib import __version__
from invland_lib.cli import MY_MAX_NMM, build_parser, main
from invland_lib.envs.landing_env import V_LIMITS_MPS, InvertedLandingEnv
from invland_lib.eval.sweep import explain_landing, fly_policy, replay_launch
from invland_lib.learn.policies import SACPolicy, ScriptedPolicy
from invland_lib.learn.training import ConfigError, TrainConfig, load_config, make_env
from invland_lib.sim.params import MotorParams

REPO = Path(__file__).resolve().parents[1]


def _sac_tau_trigger(tau_s: float = 0.21) -> SACPolicy:
    """A made-up SAC actor (3 -> 12 -> 12 -> 2 x 2) that triggers once tau <= ``tau_s`` with My near 8 N mm."""
    w = {f"W{i}": np.zeros((12, 3 if i == 1 else 12)) for i in (1, 2)}
    w.update(b1=np.zeros(12), b2=np.zeros(12), b_mu=np.array([0.0, 3.0]), b_logstd=np.array([-3.0, -3.0]))
    w["W1"][0] = (-1.0, 0.0, 0.0)
    w["b1"][0] = tau_s + 0.04  # h = relu(tau_s + 0.04 - tau) ...
    w["W2"][0, 0] = 1.0
    w["W_mu"], w["W_logstd"] = np.zeros((2, 12)), np.zeros((2, 12))
    w["W_mu"][0, 0] = 1.5 / 0.04 + 1e-3  # ... mu_Trg reaches atanh(0.905) = 1.5 at tau = tau_s
    return SACPolicy(weights=w)


# ------------------------------------------------------------------------------------- help
def test_help_shows_defaults_and_units_without_restructured_text(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    top = capsys.readouterr().out
    assert "``" not in top and ":func:" not in top
    for command in ("fly", "train", "sweep", "export", "study"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        assert "``" not in text and ":mod:" not in text and ":func:" not in text, command
    with pytest.raises(SystemExit):
        main(["fly", "--help"])
    fly = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert "approach speed V, m/s, in (0, 10] (default: 2.5)" in fly
    assert "flight angle phi from horizontal, deg, in (0, 90] (default: 60.0)" in fly
    assert f"N mm, in [0, {MY_MAX_NMM:g}]" in fly
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    sweep = " ".join(capsys.readouterr().out.split())
    assert "lowest V, m/s (default: 1.5)" in sweep and "(default: None)" not in sweep


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"invland {__version__}"


# --------------------------------------------------------------------------- flags by name
@pytest.mark.parametrize(
    "argv, message",
    [
        (["fly", "--tau", "-1"], "argument --tau: must be in (0, inf), got -1"),
        (["fly", "--tau", "nan"], "argument --tau: must be finite, got nan"),
        (["fly", "--v", "20"], "argument --v: must be in (0, 10], got 20"),
        (["fly", "--v", "0"], "argument --v: must be in (0, 10], got 0"),
        (["fly", "--phi", "95"], "argument --phi: must be in (0, 90], got 95"),
        (["fly", "--my", "9.56"], "argument --my: must be in [0, 8], got 9.56"),
        (["fly", "--my", "-0.1"], "argument --my: must be in [0, 8], got -0.1"),
        (
            ["sweep", "--policy", "scripted", "--out", "x.parquet", "--workers", "0"],
            "argument --workers: must be in [1",
        ),
        (["sweep", "--policy", "scripted", "--out", "x.parquet", "--trials", "0"], "argument --trials: must be in [1"),
        (
            ["sweep", "--policy", "scripted", "--out", "x.parquet", "--v-max", "12"],
            "argument --v-max: must be in (0, 10]",
        ),
        (["train", "--out", "x", "--episodes", "0"], "argument --episodes: must be in [1"),
        (["train", "--out", "x", "--seed", "1.5"], "argument --seed: a whole number is needed, got '1.5'"),
    ],
)
def test_out_of_range_values_are_refused_naming_the_flag(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err


def test_one_my_range_everywhere():
    """The CLI's --my, the scripted policy and the env's action mapping share MotorParams.my_max_nmm."""
    assert MY_MAX_NMM == MotorParams().my_max_nmm == 8.0
    assert ScriptedPolicy().my_max_nmm == MY_MAX_NMM
    assert InvertedLandingEnv().my_max_nmm == MY_MAX_NMM
    with pytest.raises(ValueError, match=r"\[0, 8.0\]"):
        ScriptedPolicy(my_nmm=9.56)
    assert V_LIMITS_MPS == (0.0, 10.0)
    with pytest.raises(ValueError, match="condition V"):
        InvertedLandingEnv(condition=(20.0, 60.0))


def test_errors_from_the_library_are_one_line_naming_the_problem(tmp_path, capsys):
    assert main(["sweep", "--policy", "scripted", "--out", "x.parquet", "--v-min", "3", "--v-max", "2"]) == 2
    assert "--v-min (3.0) must be <= --v-max (2.0)" in capsys.readouterr().err
    assert main(["fly", "--seed", "1"]) == 2
    assert "--seed applies to a --policy flight only" in capsys.readouterr().err
    assert main(["fly", "--policy", "random", "--tau", "0.2"]) == 2
    assert "--tau and --my set the scripted trigger" in capsys.readouterr().err
    assert main(["fly", "--policy", str(tmp_path / "missing.zip")]) == 2
    assert "policy not found" in capsys.readouterr().err
    assert main(["fly", "--render", str(tmp_path / "x.png")]) == 2
    assert "--render must name a .gif or .mp4 file" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------ fly
def test_fly_prints_why_a_landing_failed(capsys):
    # A late trigger (tau 0.05 s) at V = 2.5 m/s, phi = 60 deg: the props hit the ceiling first.
    assert main(["fly", "--tau", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "outcome: failure" in out and "why:" in out
    assert main(["fly", "--tau", "0.05", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    why = record["explain"]
    assert why["verdict"] == "failure" and "the body/propeller box" in why["touched"]
    assert why["first_impact"]["part"] == "body" and why["first_impact"]["pitch_deg"] < 60.0
    assert any("body contact" in r for r in why["reasons"])
    # The README's scripted landing: four pads, nothing else, no reason to give.
    assert main(["fly", "--json"]) == 0
    why = json.loads(capsys.readouterr().out)["explain"]
    assert why["verdict"] == "four-leg landing" and sorted(why["pads"]) == ["fl", "fr", "rl", "rr"]
    assert why["touched"] == [] and why["reasons"] == []
    assert 100.0 < why["first_impact"]["pitch_deg"] < 130.0


def test_explain_names_pads_boxes_and_a_missing_trigger():
    nan = math.nan
    base = {"triggered": True, "pad_attach_times_s": [0.40, nan, nan, 0.41], "prop_contact": False}
    two = {**base, "body_contact": False, "four_leg": False, "two_leg": True, "t_first_impact_s": 0.4}
    two.update(pitch_first_impact_deg=150.0, first_impact_part="pad_fl")
    why = explain_landing(two)
    assert why["verdict"] == "two-leg landing" and why["pads"] == ["fl", "fr"]
    assert why["reasons"] == ["2 of 4 pads attached (fl, fr); a four-leg landing needs 3"]
    base_box = {**two, "body_contact": True, "two_leg": False}
    why = explain_landing(base_box)
    assert why["verdict"] == "failure" and why["touched"] == ["the lower base box"]
    assert explain_landing(base_box, "authors")["reasons"] == why["reasons"][:1]  # authors: boxes do not count
    hanging_on_the_props = {**base_box, "pad_attach_times_s": [0.40, 0.41, 0.41, 0.40], "prop_contact": True}
    why = explain_landing(hanging_on_the_props)
    assert why["verdict"] == "failure" and len(why["pads"]) == 4
    assert why["reasons"] == ["the body/propeller box touched the ceiling (body contact)"]
    idle = {"triggered": False, "end_reason": "timeout", "pad_attach_times_s": [nan] * 4, "t_first_impact_s": nan}
    assert explain_landing(idle)["reasons"] == ["no trigger: the approach ran out of time (0.7 s) without a flip"]


def test_fly_with_a_policy_is_one_trial_of_a_sweep(capsys):
    assert main(["fly", "--policy", "scripted", "--preset", "authors_gazebo", "--seed", "3", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["preset"] == "authors_gazebo" and record["landing_class"] == "authors"
    env, info = fly_policy(ScriptedPolicy(tau_trigger_s=0.21), 2.5, 60.0, seed=3, preset="authors_gazebo")
    assert env.sim.world.tau0_s == 0.5  # the sweeps' launch distance under authors_gazebo
    assert record["outcome"]["pads_attached"] == info["pads_attached"]
    assert record["outcome"]["t_end_s"] == info["outcome"]["t_end_s"]
    assert record["reward"] == pytest.approx(info["reward"])


@pytest.mark.parametrize("preset, mode", [("paper", "mean"), ("authors_gazebo", "sampled")])
def test_a_replayed_launch_flies_the_same_run(preset, mode):
    """render_flight's replay without the rendering: the same outcome, field by field, as the flight."""
    from invland_lib.sim.render import _advance_to

    for seed in range(4):
        env, info = fly_policy(_sac_tau_trigger(), 2.2 + 0.3 * seed, 45.0 + 10 * seed, seed, preset, mode)
        step, my = replay_launch(env, info, seed)
        assert info["triggered"] and step is not None
        _advance_to(env.sim, 10**9, step, my)
        flown, replayed = info["outcome"], env.sim.outcome.as_dict()
        for key, value in flown.items():
            assert replayed[key] == value or (value != value and replayed[key] != replayed[key]), key


@pytest.mark.render
@pytest.mark.slow
def test_fly_renders_a_clip_of_the_policy_flight(tmp_path, capsys):
    import imageio.v3 as iio

    from invland_lib.sim import render

    try:
        render.setup_gl()
    except render.RenderUnavailable as err:
        pytest.skip(str(err))
    path = tmp_path / "landing.gif"
    assert main(["fly", "--policy", "scripted", "--v", "2.5", "--phi", "60", "--render", str(path)]) == 0
    captured = capsys.readouterr()
    assert f"wrote {path}" in captured.err and "wrote" not in captured.out
    frames = iio.imread(path, index=None)
    # 4x slow motion at 30 fps of a run that settles 0.75-0.8 s after the launch: about 90 frames.
    assert frames.shape[1:3] == (360, 480) and 80 <= len(frames) <= 100
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 5  # the robot moved


# -------------------------------------------------------------------------------------- sweep
def test_sweep_result_on_stdout_messages_on_stderr(tmp_path, capsys):
    out = tmp_path / "rates.parquet"
    argv = ["sweep", "--policy", "scripted", "--out", str(out), "--n-v", "1", "--v-min", "2.5", "--v-max", "2.5"]
    argv += ["--n-phi", "1", "--phi-min", "60", "--phi-max", "60", "--trials", "3", "--workers", "1", "--no-progress"]
    assert main([*argv, "--json"]) == 0
    captured = capsys.readouterr()
    record = json.loads(captured.out, parse_constant=pytest.fail)  # all of stdout is one strict JSON document
    assert record["rates"] == str(out) and 0.0 <= record["summary"]["mean_four_leg_rate"] <= 1.0
    assert record["summary"]["fast_mean"] is None  # no cell of the fast region: NaN, written as null
    assert "wrote" in captured.err
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "mean_four_leg_rate:" in captured.out and "wrote" not in captured.out


# -------------------------------------------------------------------------------------- train
def test_train_defaults_to_the_quick_config(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "quick: 2 seeds x 3000 episodes" in help_text and "paper: 5 seeds x 7000 episodes" in help_text
    assert "(default: quick)" in help_text
    args = build_parser().parse_args(["train", "--out", "x"])
    assert args.config == "quick"
    cfg = load_config(args.config)
    assert cfg.name == "quick" and len(cfg.seeds) * cfg.episodes < len(load_config("paper").seeds) * 7000


def test_a_failed_train_does_not_block_the_corrected_rerun(tmp_path, capsys):
    out = tmp_path / "run"
    bad = tmp_path / "bad.yaml"
    # A bad value is refused with the config, before anything is written ...
    bad.write_text(yaml.safe_dump({"name": "bad", "episodes": 4, "seeds": [0], "env": {"tau_gate_s": -1.0}}))
    assert main(["train", "--config", str(bad), "--out", str(out), "--no-progress"]) == 2
    assert "env.tau_gate_s must be a finite number > 0" in capsys.readouterr().err
    assert not out.exists()
    # ... a pair of values that only the environment can judge, when the run starts.
    env = {"sensing_frame": "body", "surface_angle_range_deg": [90, 180]}
    bad.write_text(yaml.safe_dump({"name": "bad", "episodes": 4, "seeds": [0], "env": env}))
    assert main(["train", "--config", str(bad), "--out", str(out), "--no-progress"]) == 2
    assert "sensing_frame='body'" in capsys.readouterr().err
    assert (out / "config.json").exists()  # the failed start claimed the directory ...
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump({"name": "good", "episodes": 4, "seeds": [0], "checkpoint_every": 2}))
    assert main(["train", "--config", str(good), "--out", str(out), "--no-progress", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)  # ... but it made nothing, so the corrected run goes ahead
    assert record["policies"] == {"0": str(out / "policy.zip")} and (out / "policy.zip").exists()
    assert json.loads((out / "config.json").read_text())["config"]["name"] == "good"
    # A run that made something stays protected: another config is refused, naming what differs.
    assert main(["train", "--config", str(bad), "--out", str(out), "--no-progress"]) == 2
    assert "config changed" in capsys.readouterr().err


def test_robot_fields_from_a_config_work_or_are_refused_by_name(tmp_path, capsys):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump({"name": "r", "env": {"robot": {"gear": "WL", "pad_friction": 1.0}}}))
    env = make_env(load_config(path))
    assert env.sim.robot.gear.name == "WL" and env.sim.robot.pad_friction == 1.0
    env = make_env(TrainConfig(env={"robot": {"total_inertia": [30e-6, 31e-6, 50e-6]}, "world": {"tau0_s": 0.5}}))
    assert env.sim.robot.total_inertia == (30e-6, 31e-6, 50e-6) and env.sim.world.tau0_s == 0.5
    for bad, message in [
        ({"robot": {"wheels": 4}}, "env.robot: unknown RobotParams field 'wheels'"),
        ({"robot": {"gear": "ZZ"}}, "env.robot: unknown gear preset 'ZZ'"),
        ({"robot": "NL"}, "env.robot must be a mapping of RobotParams fields"),
        ({"motors": {"max_thrust_n": -1}}, "env.motors: max_thrust_n must be"),
    ]:
        with pytest.raises(ConfigError) as err:
            TrainConfig(env=bad)
        assert message in str(err.value)
    path.write_text(yaml.safe_dump({"name": "r", "env": {"robot": {"wheels": 4}}}))
    assert main(["train", "--config", str(path), "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "env.robot: unknown RobotParams field 'wheels'" in err and "TypeError" not in err
    assert not (tmp_path / "r").exists()  # refused before anything was written


# ---------------------------------------------------------------------------- optional extras
BLOCKED = ("ray", "evotorch", "cma", "onnx", "onnxruntime", "tensorboard")


def test_the_package_and_the_env_work_without_the_extras(tmp_path):
    """With ray, evotorch, cma, onnx, onnxruntime and tensorboard unimportable: import invland_lib,
    fly the env and the CLI; asking for a feature of an extra names that extra."""
    script = textwrap.dedent(f"""
        import importlib.abc, sys
        BLOCKED = {BLOCKED!r}
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"blocked by the test: {{name}}")
        sys.meta_path.insert(0, Block())
        import invland_lib
        from invland_lib.envs.landing_env import InvertedLandingEnv
        env = InvertedLandingEnv()
        env.reset(seed=0)
        env.step([1.0, 1.0])
        from invland_lib.cli import main
        assert main(["fly", "--policy", "scripted"]) == 0
        assert main(["train", "--seed", "0", "--episodes", "2", "--out", {str(tmp_path / "tb")!r},
                     "--tensorboard", {str(tmp_path / "tblog")!r}, "--no-progress"]) == 2
        from invland_lib.extras import MissingExtra, require
        for module, extra in (("ray", "studies"), ("onnx", "export"), ("evotorch", "studies")):
            try:
                require(module, "a test")
            except MissingExtra as err:
                assert f"invland[{{extra}}]" in str(err), err
            else:
                raise AssertionError(module + " imported")
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
        assert not loaded, loaded
        print("ok")
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, cwd=REPO)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.strip().endswith("ok")
    assert "pip install 'invland[tensorboard]'" in run.stderr
    assert not (tmp_path / "tb").exists()  # refused before the run directory was made


def test_extras_are_declared_and_kept_out_of_the_base_install():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    base = " ".join(project["dependencies"])
    extras = project["optional-dependencies"]
    for extra, packages in {"studies": ("ray", "evotorch", "cma"), "export": ("onnx", "onnxruntime")}.items():
        for name in packages:
            assert any(dep.startswith(f"{name}>") for dep in extras[extra]), (extra, name)
            assert f'"{name}>' not in base and not any(d.startswith(f"{name}>") for d in project["dependencies"])
    assert any(d.startswith("tensorboard>") for d in extras["tensorboard"])
    lock = (REPO / "requirements.lock").read_text()  # make setup installs the lock: every extra
    for name in ("ray", "evotorch", "cma", "onnx", "onnxruntime", "tensorboard"):
        assert f"\n{name}==" in lock, name


def test_makefile_leaves_mujoco_gl_to_setup_gl():
    """MUJOCO_GL is set only where it is unset and a backend renders (render.setup_gl), never forced."""
    make = (REPO / "Makefile").read_text()
    assert not any(line.strip().startswith(("export MUJOCO_GL", "MUJOCO_GL")) for line in make.splitlines())


def test_fly_a_shipped_policy_in_the_preset_it_was_trained_under(capsys):
    """`invland fly --policy pretrained:authors_gazebo` flies under authors_gazebo unless told otherwise,
    and the flight is the one fly_policy flies for that policy and preset."""
    from invland_lib.learn.policies import make_policy

    assert main(["fly", "--policy", "pretrained:authors_gazebo", "--v", "1.8", "--phi", "75", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["preset"] == "authors_gazebo" and record["landing_class"] == "authors"
    _, info = fly_policy(make_policy("pretrained:authors_gazebo"), 1.8, 75.0, seed=0, preset="authors_gazebo")
    assert record["outcome"]["pads_attached"] == info["pads_attached"]
    assert record["tau_trg_s"] == pytest.approx(info["tau_trg_s"])
    assert main(["fly", "--policy", "pretrained:authors_gazebo", "--preset", "paper", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["preset"] == "paper"
