"""The notebooks run from a fresh clone with their defaults: shipped policies and committed tables,
no training (notebook 03, the slowest of them, is tests/learn/test_pretrained.py's)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[2]
# Every notebook but 03 (a sweep of its own when its table is missing: tests/learn/test_pretrained.py's):
# each reads committed tables and draws.
CHEAP = (
    "07_summary",
    "01_reward_convergence",
    "04_experiment_comparison",
    "06_policy_region",
    "08_robustness",
    "09_fidelity",
    "10_per_condition_baseline",
    "11_leg_designs",
    "12_engines",
)


def _tracked(path: Path) -> bool:
    return path.is_file() and path.relative_to(REPO).as_posix() in _TRACKED


def _text(root: Path, name: str) -> str:
    """The outputs of an executed notebook, as text."""
    import json

    nb = json.loads((root / f"{name}.out.ipynb").read_text())
    outs = [o for c in nb["cells"] for o in c.get("outputs", [])]
    return "".join("".join(o.get("text", "")) + "".join(o.get("data", {}).get("text/plain", "")) for o in outs)


_TRACKED: set[str] = set()


def _fresh_copy(dest: Path) -> Path:
    """The files git tracks, copied to ``dest``: what a fresh clone holds (no runs, no untracked tables)."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=False)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: cannot tell the committed files")
    _TRACKED.update(filter(None, listed.stdout.decode().split("\0")))
    for rel in filter(None, listed.stdout.decode().split("\0")):
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    return dest


@pytest.mark.slow
def test_the_cheapest_notebooks_run_from_a_fresh_clone_with_their_defaults(tmp_path):
    """`papermill notebooks/<name>.ipynb out.ipynb` in a fresh clone, each with no parameter given: they
    read the committed tables and write none."""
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
    # The notebooks are views: every committed table is as it was, and none was added.
    tracked = sorted(p.relative_to(root) for p in data.rglob("*") if p.is_file())
    assert tracked == sorted(p.relative_to(REPO) for p in (REPO / "data").rglob("*") if _tracked(p)), (
        "a table was added"
    )
    for rel in tracked:
        assert (root / rel).read_bytes() == (REPO / rel).read_bytes(), rel
    # 01: the committed 5-seed training logs drawn, their convergence episodes shown (seeds 0 and 1 at 1613
    # and 1147, where README's sample efficiency says)
    nb01 = (root / "01_reward_convergence.out.ipynb").read_text()
    assert "5 seeds, 3000-3000 episodes each; trailing-mean window 500" in nb01
    assert "1613" in nb01 and "1147" in nb01
    # 07: the committed claims table's verdicts, counted
    counts = pd.read_parquet(data / "claims_quick.parquet")["verdict"].value_counts()
    assert counts.sum() == 16
    for verdict, n in counts.items():
        assert re.search(rf"{verdict}\s+{n}\n", _text(root, "07_summary")), (verdict, n)
    for stem in (
        "fig3_reward_convergence",
        "fig4b_experiment_comparison",
        "fig_leg_designs_maps",
        "fig_engines_policy_maps",
    ):
        assert (figures / f"{stem}_quick.png").stat().st_size > 10_000, stem
