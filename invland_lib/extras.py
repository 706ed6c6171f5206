"""Optional parts of the install: which extra brings which package, and a clear error when one is missing.

``pip install invland`` gives the simulator, the environment, training, sweeps and the figures;
the heavy parts that only some commands need are extras of ``pyproject.toml`` (``make setup``
installs all of them, from requirements.lock):

* ``studies``: Ray (``invland study``), evotorch (the PGPE baseline) and cma;
* ``export``: onnx and onnxruntime (``invland export``'s ONNX file and its check);
* ``tensorboard``: TensorBoard event files (``invland train --tensorboard``);
* ``calibrate``: Optuna (the search of MuJoCo's contact settings, :mod:`invland_lib.experiments.calibration`).

Those packages are imported only where they are used, through :func:`require`, so that
``import invland_lib`` and the environment work without them (tests/test_cli.py blocks their
import and checks it).
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: Top-level module -> the extra of pyproject.toml that installs it.
EXTRAS: dict[str, str] = {
    "ray": "studies",
    "evotorch": "studies",
    "cma": "studies",
    "onnx": "export",
    "onnxruntime": "export",
    "tensorboard": "tensorboard",
    "optuna": "studies",  # the leg search's; the calibrate extra has it too
}


class MissingExtra(ImportError):
    """An optional package is not installed; the message names the extra that brings it."""


def missing_message(module: str, feature: str) -> str:
    """The text of :class:`MissingExtra` for ``module`` (a key of :data:`EXTRAS`), needed by ``feature``."""
    extra = EXTRAS[module.split(".")[0]]
    return (
        f"{feature} needs the optional package {module.split('.')[0]!r}, which is not installed: "
        f"pip install 'invland[{extra}]' (make setup installs every extra)"
    )


def require(module: str, feature: str) -> ModuleType:
    """Import ``module`` (whose top level is a key of :data:`EXTRAS`) or raise :class:`MissingExtra`
    naming its extra and the ``feature`` that needs it."""
    top = module.split(".")[0]
    if top not in EXTRAS:
        raise ValueError(f"{top!r} is not an optional package; optional: {sorted(EXTRAS)}")
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise MissingExtra(missing_message(module, feature)) from err
