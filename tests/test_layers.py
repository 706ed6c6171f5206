"""The layer contract in pyproject.toml is kept, and it would catch an import that runs upstream."""

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def _config(tmp: Path) -> Path:
    """The repository's import-linter contract, written as an .importlinter file in ``tmp``."""
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]
    lines = ["[importlinter]", f"root_package = {cfg['root_package']}", ""]
    for i, contract in enumerate(cfg["contracts"]):
        lines += [
            f"[importlinter:contract:{i}]",
            f"name = {contract['name']}",
            f"type = {contract['type']}",
            *(["containers =", *[f"    {c}" for c in contract["containers"]]] if "containers" in contract else []),
            "layers =",
            *[f"    {layer}" for layer in contract["layers"]],
            "",
        ]
    path = tmp / ".importlinter"
    path.write_text("\n".join(lines))
    return path


def _lint(tmp: Path, inject: tuple[str, str] | None) -> subprocess.CompletedProcess:
    """Run lint-imports over a copy of the package, with ``(module file, import line)`` appended."""
    pkg = tmp / "invland_lib"
    shutil.copytree(REPO / "invland_lib", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    if inject is not None:
        target = pkg / inject[0]
        target.write_text(target.read_text() + f"\n{inject[1]}  # injected by the test\n")
    return subprocess.run(
        [str(LINT_IMPORTS), "--config", str(_config(tmp)), "--no-cache"],
        cwd=tmp,
        env={"PYTHONPATH": str(tmp), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.skipif(not LINT_IMPORTS.exists(), reason="import-linter is not installed (dev extras)")
def test_contract_is_kept(tmp_path):
    run = _lint(tmp_path, None)
    assert run.returncode == 0, run.stdout + run.stderr
    n = len(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"])
    assert n == 2 and f"{n} kept, 0 broken" in run.stdout


@pytest.mark.skipif(not LINT_IMPORTS.exists(), reason="import-linter is not installed (dev extras)")
@pytest.mark.parametrize(
    "inject",
    [
        ("sim/params.py", "import invland_lib.envs.reward"),  # physics must not know the task
        ("report/figures.py", "from invland_lib import cli"),  # the report must not know the CLI
        ("learn/policies.py", "import invland_lib.hardware.export"),  # learning must not know the hardware
        ("experiments/engines.py", "import invland_lib.report.claims"),  # an experiment must not know its verdict
        (
            "learn/percondition/pgpe.py",
            "from invland_lib.learn.percondition import ephe",
        ),  # the methods are independent
    ],
)
def test_contract_catches_an_upstream_import(tmp_path, inject):
    run = _lint(tmp_path, inject)
    assert run.returncode != 0, run.stdout
    assert "BROKEN" in run.stdout and "1 kept, 1 broken" in run.stdout
