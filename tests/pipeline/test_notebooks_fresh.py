"""The notebooks run from a fresh clone with their defaults: shipped policies and committed tables,
no training (notebook 03, the slowest of them, is tests/learn/test_pretrained.py's)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[2]
# The cheapest notebooks, in an order in which none reads a table an earlier one rewrote (07 first: it
# judges the claims from the committed tables that 01 and 04 write again).
# 06_policy_region (about 25 s more) is left to the notebook tier (tests/pipeline/test_notebooks.py):
# CI is near its limit.
CHEAP = ("07_summary", "01_reward_convergence", "04_experiment_comparison", "11_leg_designs", "12_engines")


def _fresh_copy(dest: Path) -> Path:
    """The files git tracks, copied to ``dest``: what a fresh clone holds (no runs, no untracked tables)."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=False)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: cannot tell the committed files")
    for rel in filter(None, listed.stdout.decode().split("\0")):
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    return dest


@pytest.mark.slow
def test_the_cheapest_notebooks_run_from_a_fresh_clone_with_their_defaults(tmp_path):
    """`papermill notebooks/<name>.ipynb out.ipynb` in a fresh clone, each with no parameter given
    (about a minute and a half on 2 cores for the five)."""
    root = _fresh_copy(tmp_path / "clone")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    for name in CHEAP:
        run = subprocess.run(
            [sys.executable, "-m", "papermill", "--no-progress-bar", f"notebooks/{name}.ipynb", f"{name}.out.ipynb"],
            cwd=root,
            env=env,
            capture_output=True,
            text=True,
        )
        assert run.returncode == 0, f"{name}:\n{run.stderr[-3000:]}"
    data, figures = root / "data", root / "figures"
    # 07: the committed tables give the committed claims table's verdicts
    committed = pd.read_parquet(REPO / "data" / "claims_quick.parquet").set_index("id")["verdict"]
    fresh = pd.read_parquet(data / "claims_quick.parquet").set_index("id")["verdict"]
    assert fresh.to_dict() == committed.to_dict()
    # 01: the committed 5-seed training logs; seeds 0 and 1 reach 0.8 where README's sample efficiency says
    conv = pd.read_parquet(data / "reward_convergence_quick.parquet")
    seeds = conv[conv["run"].isin([str(s) for s in range(5)])].set_index("run")["episodes_to_0p8"]
    assert len(seeds) == 5 and (seeds["0"], seeds["1"]) == (1613, 1147)
    # 04: the paper's Fig. 6 trials on the committed map, as the workflow put them
    expected = pd.read_parquet(REPO / "data" / "experiment_comparison_quick.parquet")
    pd.testing.assert_frame_equal(pd.read_parquet(data / "experiment_comparison_quick.parquet"), expected)
    # 11: the committed landing-gear study, three seeds per gear over the 11 x 9 grid
    legs = pd.read_parquet(data / "leg_designs_quick.parquet").set_index(["region", "gear"])
    assert legs.loc[("grid", "NL"), "seeds"] == 3 and legs.loc[("grid", "NL"), "cells"] == 99
    assert legs.loc[("grid", "NL"), "mean"] == pytest.approx(0.7098, abs=1e-4)
    # 12: every engine table is the committed one (none flown again), so the summary comes out the same
    engines = pd.read_parquet(REPO / "data" / "engines_summary_quick.parquet")
    pd.testing.assert_frame_equal(pd.read_parquet(data / "engines_summary_quick.parquet"), engines)
    for name in ("scripted", "policy", "heldout"):
        rel = Path("data") / f"engines_{name}_trials_quick.parquet"
        assert (root / rel).read_bytes() == (REPO / rel).read_bytes(), rel
    for stem in (
        "fig3_reward_convergence",
        "fig4b_experiment_comparison",
        "fig_leg_designs_maps",
        "fig_engines_policy_maps",
    ):
        assert (figures / f"{stem}_quick.png").stat().st_size > 10_000, stem
