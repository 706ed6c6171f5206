"""Write requirements.lock: the exact versions of the dependency closure of invland with its dev extras and
every optional extra (studies, export, tensorboard, calibrate) in this venv.

Run it after an upgrade (``.venv/bin/python scripts/lock.py``); `make setup` installs the file.
Local version labels (``+cpu``) are dropped: ``torch==2.13.0`` is satisfied by ``2.13.0+cpu``.
"""

from __future__ import annotations

import re
import sys
from importlib import metadata
from pathlib import Path

from packaging.markers import default_environment
from packaging.requirements import Requirement

HEADER = """\
# Exact versions of every package the project (with its dev and optional extras) runs on: what the
# committed results were made with. `make setup` installs torch alone first, then this file, then the
# package itself with --no-deps; pyproject.toml declares the compatible ranges.
# Regenerate after an upgrade with `.venv/bin/python scripts/lock.py` (the dependency closure of
# invland[dev,studies,export,tensorboard,calibrate] in a working venv; local labels such as +cpu dropped).
# Every pin was checked to have a wheel for CPython 3.11, 3.12 and 3.13 on manylinux x86_64
# (pip download --only-binary=:all:).
"""


LOCKED_EXTRAS = ("dev", "studies", "export", "tensorboard", "calibrate")  # make setup installs them all


def closure(root: str = "invland", extras: tuple[str, ...] = LOCKED_EXTRAS) -> dict[str, str]:
    """name -> installed version of everything ``root[extras]`` needs, transitively."""
    env = default_environment()
    seen: dict[str, str] = {}
    todo = [(root, extras)]
    while todo:
        name, wanted = todo.pop()
        dist = metadata.distribution(name)
        key = dist.metadata["Name"]
        if key.lower() in {k.lower() for k in seen} and not wanted:
            continue
        seen[key] = dist.version
        for spec in dist.requires or []:
            req = Requirement(spec)
            ok = any(req.marker is None or req.marker.evaluate({**env, "extra": e}) for e in (wanted or ("",)))
            if not ok:
                continue
            if req.name.lower() not in {k.lower() for k in seen}:
                todo.append((req.name, tuple(req.extras)))
    seen.pop(metadata.distribution(root).metadata["Name"])
    return seen


def main() -> int:
    pins = closure()
    lines = [
        f"{name}=={re.sub(r'[+].*$', '', version)}"
        for name, version in sorted(pins.items(), key=lambda kv: kv[0].lower())
    ]
    out = Path(__file__).resolve().parent.parent / "requirements.lock"
    out.write_text(HEADER + "\n".join(lines) + "\n")
    print(f"wrote {out} ({len(lines)} packages)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
