"""Named MuJoCo contact settings (:class:`~invland_lib.sim.params.MujocoContact`), and the
committed table of them (``contacts.yaml``, docs/reference.md §11.4).

``"default"`` is the bundle's own choice; ``"ode_calibrated"`` (when the table has it) is the
setting a search chose for agreeing landing by landing with the ODE engine, with the search's
provenance beside it (:mod:`invland_lib.experiments.engines` writes it). The environment's
``contact=`` keyword takes a name, a mapping of :class:`MujocoContact` fields, or a
:class:`MujocoContact`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import yaml

from invland_lib.sim.params import MujocoContact

CONTACTS_FILE = Path(__file__).with_name("contacts.yaml")
DEFAULT_CONTACT = "default"
_FIELDS = {f.name for f in fields(MujocoContact)}


def named_contacts(path: str | Path = CONTACTS_FILE) -> dict[str, dict[str, Any]]:
    """Every named setting of the table at ``path``: name -> {"settings": {...}, "provenance": {...}};
    ``"default"`` always (the dataclass defaults)."""
    path = Path(path)
    table = (yaml.safe_load(path.read_text()) or {}) if path.exists() else {}
    if not isinstance(table, dict):
        raise ValueError(f"{path}: expected a mapping of named contact settings, got {type(table).__name__}")
    return {DEFAULT_CONTACT: {"settings": {}, "provenance": {"source": "MujocoContact defaults"}}, **table}


def mujoco_contact(spec: str | Mapping[str, Any] | MujocoContact | None = None) -> MujocoContact:
    """The :class:`MujocoContact` of ``spec``: None or ``"default"`` (the defaults), a name in the
    committed table, a mapping of fields (unknown names are an error) or a MujocoContact."""
    if isinstance(spec, MujocoContact):
        return spec
    if spec is None:
        return MujocoContact()
    if isinstance(spec, str):
        table = named_contacts()
        if spec not in table:
            raise ValueError(f"unknown contact setting {spec!r}; known: {sorted(table)} ({CONTACTS_FILE.name})")
        spec = table[spec]["settings"]
    if not isinstance(spec, Mapping):
        raise ValueError(f"contact must be a name, a mapping of MujocoContact fields or a MujocoContact, got {spec!r}")
    unknown = sorted(set(spec) - _FIELDS)
    if unknown:
        raise ValueError(f"unknown MujocoContact field(s) {unknown}; known: {sorted(_FIELDS)}")
    return MujocoContact(**{k: tuple(v) if isinstance(v, list) else v for k, v in spec.items()})


def contact_record(contact: MujocoContact) -> dict[str, Any]:
    """``contact`` as a JSON/YAML-friendly dict (tuples as lists)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(contact).items()}


def write_named_contact(
    name: str, contact: MujocoContact, provenance: dict[str, Any], path: str | Path = CONTACTS_FILE
) -> Path:
    """Add or replace setting ``name`` in the table at ``path``, with its ``provenance``."""
    if not isinstance(name, str) or not name or name == DEFAULT_CONTACT:
        raise ValueError(f"a named contact setting needs a name other than {DEFAULT_CONTACT!r}, got {name!r}")
    path = Path(path)
    table = (yaml.safe_load(path.read_text()) or {}) if path.exists() else {}
    table[name] = {"settings": contact_record(contact), "provenance": provenance}
    path.write_text(
        "# Named MuJoCo contact settings (invland_lib/sim/contacts.py, docs/reference.md §11.4).\n"
        + yaml.safe_dump(table, sort_keys=True)
    )
    return path
