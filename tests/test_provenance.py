"""Provenance: the code digest that every cache key holds, and provenance on every artifact."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pandas as pd
import pytest

import invland_lib.learn.training as training
from invland_lib.hardware.trials import TrialLogError, load_trials, paper_trials, read_trials_provenance, write_trials
from invland_lib.learn.training import ConfigError, TrainingRun, load_config, train
from invland_lib.provenance import LAYERS, code_digest, describe_change, library_files, provenance

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "invland_lib"


def test_layers_are_the_import_contract_of_pyproject():
    contract = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]
    layers = [
        tuple(sorted(n.strip().removeprefix("invland_lib.") for n in entry.split("|"))) for entry in contract["layers"]
    ]
    assert list(reversed(layers)) == [tuple(sorted(layer)) for layer in LAYERS]


def test_library_files_cover_code_configs_and_facts_by_layer():
    names = {p.relative_to(PACKAGE).as_posix() for p in library_files()}
    assert {"sim/simulator.py", "learn/configs/paper.yaml", "facts/paper_trials.csv", "__init__.py"} <= names
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    sim = {p.relative_to(PACKAGE).as_posix() for p in library_files("sim")}
    assert "sim/simulator.py" in sim and "provenance.py" in sim and "facts/__init__.py" in sim
    assert not any(
        n.startswith(("envs/", "learn/", "eval/", "experiments/", "report/", "pipeline/", "hardware/")) or n == "cli.py"
        for n in sim
    )
    assert {p.relative_to(PACKAGE).as_posix() for p in library_files("cli")} == names
    with pytest.raises(ValueError, match="upto"):
        library_files("plots")


def test_digest_follows_the_code_of_a_layer_and_below(package_copy):
    before = {u: code_digest(u, root=package_copy) for u in ("facts", "sim", "envs", "learn", "report", None)}
    # A copy of the package has the package's digests: paths are relative, contents the same.
    assert before[None] == code_digest() and before["sim"] == code_digest("sim")
    sim_file = package_copy / "sim" / "simulator.py"
    original = sim_file.read_text()
    sim_file.write_text(original + "\n# touched\n")
    after = {u: code_digest(u, root=package_copy) for u in before}
    assert after["facts"] == before["facts"]
    assert all(after[u] != before[u] for u in ("sim", "envs", "learn", "report", None))
    sim_file.write_text(original)
    assert code_digest(None, root=package_copy) == before[None]  # back to the same content, same digest
    plots = package_copy / "report" / "figures.py"
    plots.write_text(plots.read_text() + "\n# touched\n")
    assert code_digest("learn", root=package_copy) == before["learn"]  # training does not depend on plots
    assert code_digest("report", root=package_copy) != before["report"]
    assert code_digest("experiments", root=package_copy) == code_digest("experiments")  # below the report
    # a shipped policy is an output of training, not its source: shipping one leaves the digest
    shipped = package_copy / "learn" / "pretrained" / "paper" / "policy.zip"
    shipped.write_bytes(shipped.read_bytes() + b"x")
    assert code_digest("learn", root=package_copy) == before["learn"]
    assert not any("pretrained/" in p.as_posix() for p in library_files(root=package_copy))
    # A new module outside the known layers counts for every layer.
    (package_copy / "extra.py").write_text("X = 1\n")
    assert code_digest("facts", root=package_copy) != before["facts"]


def test_provenance_records_the_code_digest():
    prov = provenance({"a": 1}, [0], kind="test")
    assert prov["code_digest"] == code_digest() and len(prov["code_digest"]) == 16
    assert prov["config"] == {"a": 1} and prov["seeds"] == [0] and prov["kind"] == "test"


def test_describe_change_names_what_differs():
    assert describe_change({"a": 1}, {"a": 1}) == ""
    text = describe_change(
        {"code_digest": "abc", "trials": 10, "grid": list(range(30))},
        {"code_digest": "def", "trials": 30, "grid": list(range(31)), "new": 1},
    )
    assert text == "code_digest changed: abc -> def; grid changed; new added; trials changed: 10 -> 30"


# ------------------------------------------------------------------------------ trial logs
def test_a_trial_log_carries_its_provenance_and_loads_back(tmp_path):
    df = paper_trials()
    path = write_trials(df, tmp_path / "twin.csv", prov=provenance({"twin": "cfg"}, [7], kind="hardware_twin"))
    assert path.read_text().startswith("# invland_provenance: {")
    back = load_trials(path)
    pd.testing.assert_frame_equal(back, df)
    prov = read_trials_provenance(path)
    assert prov["config"] == {"twin": "cfg"} and prov["seeds"] == [7] and prov["code_digest"] == code_digest()
    # Without an explicit record, a bare one still says which code wrote the file.
    default = read_trials_provenance(write_trials(df, tmp_path / "plain.csv"))
    assert default["kind"] == "trial_log" and default["rows"] == len(df) and "git_commit" in default


def test_trial_log_comment_keeps_error_line_numbers_and_a_bad_header_is_an_error(tmp_path):
    header = "trial_id,V_mps,phi_deg,pads_attached,body_contact"
    p = tmp_path / "bad.csv"
    p.write_text(f"# invland_provenance: {{}}\n{header}\nt1,2.0,60,4,true\nt2,2.0,60,9,true\n")
    with pytest.raises(TrialLogError, match=r"row 2 \(line 4"):
        load_trials(p)
    plain = tmp_path / "plain.csv"
    plain.write_text(f"{header}\nt1,2.0,60,4,false\n")
    assert read_trials_provenance(plain) is None and len(load_trials(plain)) == 1
    broken = tmp_path / "broken.csv"
    broken.write_text(f"# invland_provenance: {{not json\n{header}\nt1,2.0,60,4,false\n")
    with pytest.raises(TrialLogError, match="provenance header is not valid JSON"):
        read_trials_provenance(broken)


# ------------------------------------------------------------------------------ training runs
TINY = dict(episodes=12, checkpoint_every=6)


def test_a_run_made_by_other_code_is_stale_not_reused(tmp_path, monkeypatch):
    cfg = load_config("quick").replace(**TINY)
    out = tmp_path / "run"
    assert TrainingRun(cfg, 0, out, progress=False).status() == ("run", "no previous run")
    TrainingRun(cfg, 0, out, progress=False, stop_after=6).run()
    action, reason = TrainingRun(cfg, 0, out, progress=False).status()
    assert action == "resume" and reason.startswith("6 of 12 episodes done")
    train(cfg, 0, out, progress=False)
    digest = code_digest("learn")
    assert json.loads((out / "config.json").read_text())["code_digest"] == digest
    assert TrainingRun(cfg, 0, out, progress=False).status() == (
        "reuse",
        f"finished, 12 episodes, code digest {digest} unchanged",
    )
    # The same run directory, after an edit to the simulator (injected digest): stale, refused.
    monkeypatch.setattr(training, "code_digest", lambda upto=None: "0123456789abcdef")
    assert TrainingRun(cfg, 0, out, progress=False).status() == (
        "stale",
        f"code digest changed: {digest} -> 0123456789abcdef",
    )
    mtime = (out / "policy.zip").stat().st_mtime_ns
    with pytest.raises(ConfigError, match="other code"):
        train(cfg, 0, out, progress=False)
    assert (out / "policy.zip").stat().st_mtime_ns == mtime


def test_provenance_names_the_cpu_and_the_torch_kernels():
    """The host record carries the processor's name and, once torch is loaded, the vector-kernel
    level PyTorch runs at (training takes another path under other kernels)."""
    import subprocess
    import sys

    import torch

    from invland_lib.provenance import cpu_model

    host = provenance()["host"]
    assert host["cpu_model"] == cpu_model() and host["cpu_model"]
    info = Path("/proc/cpuinfo")
    if info.exists():
        names = [ln.split(":", 1)[1].strip() for ln in info.read_text().splitlines() if ln.startswith("model name")]
        assert host["cpu_model"] == names[0]
    assert host["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    # In a process without torch the entry is left out rather than importing torch for it.
    code = (
        "import json, sys; from invland_lib.provenance import provenance; "
        "h = provenance()['host']; print(json.dumps(['torch' in sys.modules, 'torch_cpu_capability' in h]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert json.loads(out) == [False, False]


def test_git_dirty_leaves_out_what_the_pipeline_writes(tmp_path, monkeypatch):
    """A changed committed table (data/), figure, report or README block does not make the code dirty;
    a changed library file does (issue 23: the first table a run rewrote marked every later one dirty)."""
    import subprocess

    import invland_lib.provenance as prov

    repo = tmp_path / "repo"
    for rel in ("data/t.parquet", "README.md", "invland_lib/x.py", "invland_lib/learn/pretrained/paper/policy.zip"):
        (repo / rel).parent.mkdir(parents=True, exist_ok=True)
        (repo / rel).write_text("a")

    def git(*args):
        return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True, check=True)

    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    monkeypatch.setattr(prov, "_REPO", repo)
    assert prov.git_state()["git_dirty"] is False
    (repo / "data" / "t.parquet").write_text("b")
    (repo / "README.md").write_text("b")
    # the paper profile's ship step rewrites the shipped policies halfway through its run
    (repo / "invland_lib" / "learn" / "pretrained" / "paper" / "policy.zip").write_text("b")
    assert prov.git_state()["git_dirty"] is False
    (repo / "invland_lib" / "x.py").write_text("b")
    assert prov.git_state()["git_dirty"] is True
