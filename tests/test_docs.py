"""docs/extending.md runs as written: every Python block, in order, in one namespace."""

import re
from pathlib import Path

import pytest

from invland_lib.envs import presets

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"
BLOCKS = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


@pytest.fixture
def fresh_presets():
    """The tutorial registers a preset: take it out again afterwards (the dicts are shared by
    every module that imported them, so they are restored in place)."""
    saved = dict(presets.PRESETS), dict(presets.SWEEP_PRESETS)
    yield
    for table, before in zip((presets.PRESETS, presets.SWEEP_PRESETS), saved):
        table.clear()
        table.update(before)


def test_the_extending_tutorial_runs(fresh_presets, capsys):
    assert len(BLOCKS) == 4  # a gear, a reward, a preset, an algorithm
    ns: dict = {"__name__": "extending_tutorial"}
    for i, block in enumerate(BLOCKS):
        exec(compile(block, f"docs/extending.md python block {i}", "exec"), ns)
    out = capsys.readouterr().out
    assert "slippery ceiling friction: 0.3" in out
    assert ns["medium"].gear.leg_length_m == 0.06
    # The new reward reached the sweep: 0.1 off for each pad short of four.
    assert ns["trials"].reward.max() <= 1.0
    assert len(ns["read_log"](ns["run"])) == 4 and (ns["run"] / "policy.zip").is_file()


def test_a_bundled_preset_cannot_be_redefined(fresh_presets):
    with pytest.raises(ValueError, match="exists already"):
        presets.register_preset("paper", {})
    with pytest.raises(ValueError, match="unknown preset-able option 'wheels'"):
        presets.register_preset("mine", {"wheels": 3})
