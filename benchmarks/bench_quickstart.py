"""The newcomer's first minutes, measured (`make bench`): set-up, `make demo`, the fast tests.

1. ``make setup``: its wall time, which the Makefile writes to ``.venv/.setup_seconds`` when it
   builds the venv, and the venv's size on disk;
2. ``make demo`` (:func:`invland_lib.pipeline.demo.run_demo`, into a temporary folder): the quick
   grid swept with the shipped policy, the map and the GIF;
3. ``make test`` (the fast tier, ``pytest -m "not slow"``) in a subprocess; ``--no-tests`` skips it.

The figures go to ``data/bench_quickstart.parquet`` (key, value; provenance in the metadata), from
which ``invland_lib.report.readme`` writes the README's quickstart table beside the two profiles' wall
times (``data/summary_<profile>.parquet``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from invland_lib.pipeline.demo import run_demo
from invland_lib.provenance import provenance, write_parquet_atomic

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "data" / "bench_quickstart.parquet"
VENV = REPO / ".venv"


def dir_size_mb(path: Path) -> float:
    """Bytes of every regular file below ``path`` (links not followed), in MB."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink()) / 1e6


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-tests", action="store_true", help="skip timing the fast test tier")
    parser.add_argument("--out", default=str(OUT), help="the figures table (parquet with provenance)")
    args = parser.parse_args(argv)
    figures: dict[str, float] = {}
    setup = VENV / ".setup_seconds"
    if setup.is_file():
        figures["setup_s"] = float(setup.read_text().strip())
    if VENV.is_dir():
        figures["venv_mb"] = dir_size_mb(VENV)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        run_demo(tmp, progress=False)
    figures["demo_s"] = time.perf_counter() - t0
    print(f"make demo: {figures['demo_s']:.0f} s", flush=True)
    if not args.no_tests:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "not slow", "-p", "no:cacheprovider"], cwd=REPO)
        figures["fast_tests_s"] = time.perf_counter() - t0
        print(f"make test (fast tier): {figures['fast_tests_s']:.0f} s")
    table = pd.DataFrame({"key": list(figures), "value": list(figures.values())})
    prov = provenance({"tests": not args.no_tests}, kind="bench_quickstart")
    print("wrote", write_parquet_atomic(table, Path(args.out), prov))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
