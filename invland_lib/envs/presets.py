"""Named presets: sets of environment keywords that stand for one way of running the simulator.

* ``paper``: the paper's text (docs/reference.md §1-§7), the bundle's default.

A preset is data: a dict of :class:`~invland_lib.envs.landing_env.InvertedLandingEnv` keywords.
:func:`preset_kwargs` resolves a name and applies overrides on top.
"""

from __future__ import annotations

from typing import Any

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
}
DEFAULT_PRESET = "paper"


def preset_kwargs(name: str = DEFAULT_PRESET, **overrides: Any) -> dict[str, Any]:
    """The environment keywords of preset ``name``, with ``overrides`` on top.

    An unknown name is a ``ValueError`` that lists the known presets.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; known presets: {sorted(PRESETS)}")
    return {**PRESETS[name], **overrides}
