"""The README's Python examples run as written."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_python_examples():
    assert BLOCKS, "README.md shows no ```python example"


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, capsys):
    exec(compile(BLOCKS[index], f"README.md python block {index}", "exec"), {"__name__": "readme_example"})


def test_readme_pictures_are_committed():
    """Every picture the README shows is a file in the repository (figures/demo/ comes from `make demo`)."""
    pictures = re.findall(r"!\[[^\]]+\]\(([^)]+)\)", README.read_text())
    assert "figures/demo/landing_rates.png" in pictures and "figures/demo/landing.gif" in pictures
    for rel in pictures:
        assert (README.parent / rel).stat().st_size > 10_000, rel
