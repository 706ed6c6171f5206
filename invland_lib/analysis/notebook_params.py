"""Declarative checks for the notebooks' parameters, run in the cell after the ``parameters`` cell.

A notebook states what each parameter must be and makes one call::

    check_params(
        globals(),
        {
            "profile": one_of(profile_names()),
            "policy": existing_file(special=("scripted", "random"), hint="a policy.zip, 'scripted' or 'random'"),
            "trials": integer(ge=1),
            "v_min": number(gt=0, le=10),
            "v_max": number(gt=0, le=10),
            "tau_range": number_list(length=2, increasing=True),
        },
        ordered=[("v_min", "v_max")],
    )

Bad input raises a ValueError that names the parameter, says what it must be and shows the value
it got, e.g. ``trials must be an integer >= 1, got -1``, before the notebook does any work.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from invland_lib.learn.pretrained import PREFIX, PRETRAINED_NAMES

KINDS = ("int", "number", "bool", "str", "list")


@dataclass(frozen=True)
class Param:
    """What one parameter must be. Build it with the helpers below (:func:`integer`, ...)."""

    kind: str
    """One of :data:`KINDS`; ``int`` and ``number`` refuse bools, ``number`` accepts ints."""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    """Bounds of an ``int`` or ``number`` (``ge``: >=, ``gt``: >, ``le``: <=, ``lt``: <)."""
    choices: tuple[Any, ...] | None = None
    """The allowed values, if only a few are."""
    path: str | None = None
    """``"file"`` or ``"dir"``: a ``str`` that must name an existing file or directory."""
    special: tuple[str, ...] = ()
    """Values of a path parameter accepted as they are (``""`` for "none", ``"scripted"``...)."""
    contains: str | None = None
    """For ``path="dir"``: a glob pattern that must match at least one path inside it."""
    items: Param | tuple[Param, ...] | None = None
    """For ``list``: the spec of every item, or one spec per position."""
    length: int | None = None
    min_length: int = 1
    """For ``list``: the exact length, or else the least length (1: not empty)."""
    increasing: bool = False
    """For ``list``: items strictly increasing (a ``[low, high]`` range has low < high)."""
    check: Callable[[Any], str | None] | None = None
    """A last check once the others pass: returns what is wrong, or None."""
    hint: str = ""
    """Added to every error message in parentheses (what to give instead)."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if self.path not in (None, "file", "dir"):
            raise ValueError(f"path must be None, 'file' or 'dir', got {self.path!r}")

    # ------------------------------------------------------------------ description
    def bounds_text(self) -> str:
        """The bounds in words, e.g. ``> 0 and <= 10`` ("" without bounds)."""
        parts = [
            f"{op} {v:g}"
            for op, v in ((">=", self.ge), (">", self.gt), ("<=", self.le), ("<", self.lt))
            if v is not None
        ]
        return " and ".join(parts)

    def describe(self) -> str:
        """What a valid value is, in words (used in error messages)."""
        if self.kind == "bool":
            return "True or False"
        if self.kind in ("int", "number"):
            text = "an integer" if self.kind == "int" else "a finite number"
            bounds = self.bounds_text()
            return f"{text} {bounds}" if bounds else text
        if self.kind == "str":
            return "a string"
        length = len(self.items) if isinstance(self.items, tuple) else self.length
        if length is not None:
            size = f"a list of {length} items"
        elif self.min_length <= 0:
            size = "a list"
        elif self.min_length == 1:
            size = "a non-empty list"
        else:
            size = f"a list of at least {self.min_length} items"
        if isinstance(self.items, Param):
            return f"{size}, each {self.items.describe()}"
        if isinstance(self.items, tuple):
            return f"{size} ({'; '.join(p.describe() for p in self.items)})"
        return size

    # ------------------------------------------------------------------ checking
    def validate(self, name: str, value: Any) -> None:
        """Raise a ValueError naming ``name`` when ``value`` does not meet this spec."""
        hint = f" ({self.hint})" if self.hint else ""
        if not self._type_ok(value):
            raise ValueError(f"{name} must be {self.describe()}, got {value!r}{hint}")
        if self.kind in ("int", "number") and not self._in_bounds(value):
            raise ValueError(f"{name} must be {self.describe()}, got {value!r}{hint}")
        if self.choices is not None and value not in self.choices:
            raise ValueError(f"unknown {name} {value!r}; choose one of {list(self.choices)}{hint}")
        if self.path is not None and value not in self.special:
            self._check_path(name, value, hint)
        if self.kind == "list":
            self._check_list(name, value, hint)
        if self.check is not None and value not in self.special:
            problem = self.check(value)
            if problem:
                raise ValueError(f"{name} {value!r} {problem}{hint}")

    def _type_ok(self, value: Any) -> bool:
        if self.kind == "bool":
            return isinstance(value, (bool, np.bool_))
        if isinstance(value, (bool, np.bool_)):
            return False
        if self.kind == "int":
            return isinstance(value, (int, np.integer))
        if self.kind == "number":
            return isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)
        if self.kind == "str":
            return isinstance(value, str)
        return isinstance(value, (list, tuple))

    def _in_bounds(self, value: float) -> bool:
        return (
            (self.ge is None or value >= self.ge)
            and (self.gt is None or value > self.gt)
            and (self.le is None or value <= self.le)
            and (self.lt is None or value < self.lt)
        )

    def _check_path(self, name: str, value: str, hint: str) -> None:
        path = Path(value)
        if self.path == "file" and not path.is_file():
            raise ValueError(f"{name} {value!r} does not exist{hint}")
        if self.path == "dir":
            if not path.is_dir():
                raise ValueError(f"{name} {value!r} is not a directory{hint}")
            if self.contains is not None and next(path.glob(self.contains), None) is None:
                raise ValueError(f"{name} {value!r} holds no {self.contains}{hint}")

    def _check_list(self, name: str, value: Sequence[Any], hint: str) -> None:
        n = len(value)
        per_position = isinstance(self.items, tuple)
        length = len(self.items) if per_position else self.length
        if (length is not None and n != length) or n < self.min_length:
            raise ValueError(f"{name} must be {self.describe()}, got {list(value)!r}{hint}")
        for i, item in enumerate(value):
            spec = self.items[i] if per_position else self.items
            if spec is not None:
                spec.validate(f"{name}[{i}]", item)
        if self.increasing and not all(a < b for a, b in zip(value[:-1], value[1:])):
            raise ValueError(f"{name} must be increasing (each item above the one before), got {list(value)!r}{hint}")


# ---------------------------------------------------------------------- building specs
def integer(
    ge: float | None = None, gt: float | None = None, le: float | None = None, lt: float | None = None, hint: str = ""
) -> Param:
    """An int (not a bool) within the given bounds."""
    return Param("int", ge=ge, gt=gt, le=le, lt=lt, hint=hint)


def number(
    ge: float | None = None, gt: float | None = None, le: float | None = None, lt: float | None = None, hint: str = ""
) -> Param:
    """A finite int or float (not a bool) within the given bounds."""
    return Param("number", ge=ge, gt=gt, le=le, lt=lt, hint=hint)


def boolean() -> Param:
    """True or False."""
    return Param("bool")


def text(hint: str = "") -> Param:
    """Any string."""
    return Param("str", hint=hint)


def one_of(choices: Sequence[Any], hint: str = "") -> Param:
    """One of ``choices`` (strings: :func:`text` with a fixed set of values)."""
    choices = tuple(choices)
    kind = "str" if all(isinstance(c, str) for c in choices) else "number"
    return Param(kind, choices=choices, hint=hint)


def existing_file(
    special: Sequence[str] = (), hint: str = "", check: Callable[[Any], str | None] | None = None
) -> Param:
    """A path to an existing file, or one of the ``special`` values (e.g. ``""`` for none)."""
    return Param("str", path="file", special=tuple(special), hint=hint, check=check)


def policy_file(special: Sequence[str] = (), hint: str = "") -> Param:
    """A trained ``policy.zip``, a shipped policy (``pretrained``, ``pretrained:<name>``) or one of
    the ``special`` values (e.g. ``"scripted"``)."""
    shipped = (PREFIX, *(f"{PREFIX}:{name}" for name in PRETRAINED_NAMES))
    return existing_file(special=(*special, *shipped), hint=hint)


def existing_dir(contains: str | None = None, hint: str = "") -> Param:
    """A path to an existing directory; with ``contains``, one holding a match of that glob."""
    return Param("str", path="dir", contains=contains, hint=hint)


def list_of(
    items: Param | Sequence[Param] | None = None,
    length: int | None = None,
    min_length: int = 1,
    increasing: bool = False,
    hint: str = "",
) -> Param:
    """A list (or tuple) whose items each meet ``items`` (or, for a sequence, the spec at their position)."""
    if items is not None and not isinstance(items, Param):
        items = tuple(items)
    return Param("list", items=items, length=length, min_length=min_length, increasing=increasing, hint=hint)


def number_list(
    length: int | None = None,
    min_length: int = 1,
    increasing: bool = False,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    hint: str = "",
) -> Param:
    """A list of finite numbers within the given bounds."""
    return list_of(number(ge=ge, gt=gt, le=le, lt=lt), length, min_length, increasing, hint)


def read_number_map(path: str) -> dict:
    """The name -> number object of a JSON file: the file itself, or its ``"rewards"`` entry (the
    pipeline's baselines file holds ``{"inputs", "rewards", "provenance"}``)."""
    data = json.loads(Path(path).read_text())
    if isinstance(data, dict) and isinstance(data.get("rewards"), dict):
        return data["rewards"]
    return data


def json_number_map(path: str) -> str | None:
    """A :attr:`Param.check`: the file holds a JSON object of name -> number (see :func:`read_number_map`)."""
    try:
        data = read_number_map(path)
    except (OSError, ValueError) as err:
        return f"is not valid JSON: {err}"
    if not isinstance(data, dict) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in data.values()
    ):
        return "must hold a JSON object of name -> number"
    return None


# ---------------------------------------------------------------------- the call
def check_params(
    namespace: Mapping[str, Any],
    spec: Mapping[str, Param],
    ordered: Sequence[tuple[str, str]] = (),
) -> dict[str, Any]:
    """Check every parameter named in ``spec`` against its :class:`Param`; returns their values.

    ``namespace`` is the notebook's ``globals()``. ``ordered`` lists pairs ``(low, high)`` of
    parameters that must satisfy ``low <= high``. The first problem raises a ValueError that names
    the parameter.
    """
    values = {}
    for name, param in spec.items():
        if not isinstance(param, Param):
            raise TypeError(f"the spec of {name} must be a Param, got {param!r}")
        if name not in namespace:
            raise ValueError(f"parameter {name} is not set")
        param.validate(name, namespace[name])
        values[name] = namespace[name]
    for low, high in ordered:
        for name in (low, high):
            if name not in values:
                raise ValueError(f"ordered names {name}, which the spec does not check")
        if not values[low] <= values[high]:
            raise ValueError(f"need {low} <= {high}, got {low}={values[low]!r}, {high}={values[high]!r}")
    return values
