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

Each helper returns a pydantic type (an ``Annotated`` type with its checks); :func:`check_params`
builds one model of the notebook's parameters from them and validates ``globals()`` with it. Bad
input raises a ValueError that names the parameter, says what it must be and shows the value it
got, e.g. ``trials must be an integer >= 1, got -1``, before the notebook does any work.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar

from pydantic import AfterValidator, BeforeValidator, create_model

from invland_lib.learn.pretrained import PREFIX, PRETRAINED_NAMES
from invland_lib.schema import FIELD, Config, Flag, validate
from invland_lib.schema import integer as _integer
from invland_lib.schema import one_of as _one_of
from invland_lib.schema import real as _real


class NotebookParams(Config):
    """The base of the model :func:`check_params` builds for one notebook's parameters."""

    key_word: ClassVar[str] = "parameter"


def _hinted(hint: str) -> str:
    return f" ({hint})" if hint else ""


# ---------------------------------------------------------------------- building specs
def integer(
    ge: float | None = None, gt: float | None = None, le: float | None = None, lt: float | None = None, hint: str = ""
) -> Any:
    """An int (not a bool) within the given bounds."""
    return _integer(ge=ge, gt=gt, le=le, lt=lt, hint=hint)


def number(
    ge: float | None = None, gt: float | None = None, le: float | None = None, lt: float | None = None, hint: str = ""
) -> Any:
    """A finite int or float (not a bool) within the given bounds."""
    return _real(ge=ge, gt=gt, le=le, lt=lt, hint=hint)


def boolean() -> Any:
    """True or False."""
    return Flag


def _string(value: Any) -> Any:
    if not isinstance(value, str):
        raise ValueError(f"must be a string, got {value!r}")
    return value


def text(hint: str = "") -> Any:
    """Any string."""
    return Annotated[str, BeforeValidator(_string)]


def one_of(choices: Sequence[Any], hint: str = "") -> Any:
    """One of ``choices`` (strings: :func:`text` with a fixed set of values)."""
    choices = tuple(choices)
    if all(isinstance(c, str) for c in choices):
        return Annotated[Any, BeforeValidator(_string), _one_of(choices, hint)]
    return Annotated[Any, _one_of(choices, hint)]


def _path(kind: str, special: Sequence[str], contains: str | None, check: Callable | None, hint: str) -> Any:
    def valid(value: Any) -> Any:
        _string(value)
        if value in special:
            return value
        path = Path(value)
        if kind == "file" and not path.is_file():
            raise ValueError(f"{FIELD} {value!r} does not exist{_hinted(hint)}")
        if kind == "dir" and not path.is_dir():
            raise ValueError(f"{FIELD} {value!r} is not a directory{_hinted(hint)}")
        if contains is not None and next(path.glob(contains), None) is None:
            raise ValueError(f"{FIELD} {value!r} holds no {contains}{_hinted(hint)}")
        problem = check(value) if check is not None else None
        if problem:
            raise ValueError(f"{FIELD} {value!r} {problem}{_hinted(hint)}")
        return value

    return Annotated[Any, AfterValidator(valid)]


def existing_file(special: Sequence[str] = (), hint: str = "", check: Callable[[Any], str | None] | None = None) -> Any:
    """A path to an existing file, or one of the ``special`` values (e.g. ``""`` for none); ``check``
    returns what is wrong with the file's content, or None."""
    return _path("file", tuple(special), None, check, hint)


def policy_file(special: Sequence[str] = (), hint: str = "") -> Any:
    """A trained ``policy.zip``, a shipped policy (``pretrained``, ``pretrained:<name>``) or one of
    the ``special`` values (e.g. ``"scripted"``)."""
    shipped = (PREFIX, *(f"{PREFIX}:{name}" for name in PRETRAINED_NAMES))
    return existing_file(special=(*special, *shipped), hint=hint)


def existing_dir(contains: str | None = None, hint: str = "") -> Any:
    """A path to an existing directory; with ``contains``, one holding a match of that glob."""
    return _path("dir", (), contains, None, hint)


def list_of(
    items: Any = None,
    length: int | None = None,
    min_length: int = 1,
    increasing: bool = False,
    hint: str = "",
) -> Any:
    """A list (or tuple) whose items each are of type ``items`` (or, for a sequence of types, the type
    at their position: a pair of a V and a phi)."""
    per_position = isinstance(items, (list, tuple))
    if per_position:
        length = len(items)
    if length is not None:
        size = f"a list of {length} items"
    elif min_length <= 0:
        size = "a list"
    else:
        size = f"a list of at least {min_length} item{'s' * (min_length != 1)}"

    def shape(value: Any) -> Any:
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"must be {size}, got {value!r}{_hinted(hint)}")
        n = len(value)
        if (length is not None and n != length) or n < min_length:
            raise ValueError(f"must be {size}, got {list(value)!r}{_hinted(hint)}")
        return tuple(value) if per_position else list(value)

    def order(value: Any) -> Any:
        if increasing and not all(a < b for a, b in zip(value[:-1], value[1:])):
            raise ValueError(f"must be increasing (each item above the one before), got {list(value)!r}{_hinted(hint)}")
        return value

    inner = tuple[tuple(items)] if per_position else list[Any if items is None else items]
    return Annotated[inner, BeforeValidator(shape), AfterValidator(order)]


def number_list(
    length: int | None = None,
    min_length: int = 1,
    increasing: bool = False,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    hint: str = "",
) -> Any:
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
    """A ``check`` of :func:`existing_file`: the file holds a JSON object of name -> number
    (see :func:`read_number_map`)."""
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
def params_model(spec: Mapping[str, Any]) -> type[NotebookParams]:
    """The pydantic model of a notebook's parameters: one required field per name in ``spec``."""
    return create_model("NotebookParams", __base__=NotebookParams, **{name: (t, ...) for name, t in spec.items()})


def check_params(
    namespace: Mapping[str, Any],
    spec: Mapping[str, Any],
    ordered: Sequence[tuple[str, str]] = (),
) -> dict[str, Any]:
    """Check every parameter named in ``spec`` (name -> a type made by the helpers above) with one
    model (:func:`params_model`); returns their values as given.

    ``namespace`` is the notebook's ``globals()``. ``ordered`` lists pairs ``(low, high)`` of
    parameters that must satisfy ``low <= high``. A problem raises a ValueError that names the
    parameter (all problems at once, in the order of ``spec``).
    """
    missing = [name for name in spec if name not in namespace]
    if missing:
        raise ValueError(f"parameter {', '.join(missing)} is not set")
    values = {name: namespace[name] for name in spec}
    validate(params_model(spec), values)
    for low, high in ordered:
        for name in (low, high):
            if name not in values:
                raise ValueError(f"ordered names {name}, which the spec does not check")
        if not values[low] <= values[high]:
            raise ValueError(f"need {low} <= {high}, got {low}={values[low]!r}, {high}={values[high]!r}")
    return values
