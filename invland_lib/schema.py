"""The base of every typed config in the bundle (pydantic models), and how their errors read.

Each layer owns its models (the environment's options in :mod:`invland_lib.envs.options`, the train
config in :mod:`invland_lib.learn.training`, the pipeline profile, the study spec and the notebooks'
parameters in :mod:`invland_lib.pipeline`); this module gives them one behaviour:

* an unknown key fails with the nearest known one (``unknown option 'tau_gate'; did you mean
  'tau_gate_s'?``), at any depth;
* :func:`validate` turns pydantic's report into one line per problem that names the field by its
  dotted path (``sweep.trials must be an integer >= 1, got 0``, ``twin.latencies_ms[1] ...``),
  raised as the caller's own error class (a ``ValueError``);
* numbers and flags (:func:`real`, :func:`integer`, :data:`Flag`) are kept as given, numpy's
  included, so that a config's record (a cache key) is what the file said.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Iterable
from typing import Annotated, Any, ClassVar, TypeVar

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, PlainValidator, ValidationError, model_validator

M = TypeVar("M", bound="Config")

#: Stands for the field's dotted path in a validator's message (a validator does not know where it is):
#: ``unknown {field} 'ppo'; choose one of [...]`` reads ``unknown methods[0] 'ppo'; ...``.
FIELD = "{field}"


def _bounds_text(ge: float | None, gt: float | None, le: float | None, lt: float | None) -> str:
    """``>= 1 and < 10`` (empty without bounds)."""
    ops = ((">=", ge), (">", gt), ("<=", le), ("<", lt))
    return " and ".join(f"{op} {v:g}" for op, v in ops if v is not None)


def _in_bounds(x: float, ge: float | None, gt: float | None, le: float | None, lt: float | None) -> bool:
    return (ge is None or x >= ge) and (gt is None or x > gt) and (le is None or x <= le) and (lt is None or x < lt)


def real(
    ge: float | None = None, gt: float | None = None, le: float | None = None, lt: float | None = None, hint: str = ""
) -> Any:
    """The type of a finite number (an int or a float, numpy's too; not a bool) within the bounds.

    The value is kept as given (an int stays an int), so that a config records what it was told;
    ``hint`` is added to the error in parentheses (what to give instead).
    """
    bounds = _bounds_text(ge, gt, le, lt)
    what, tail = f"a finite number {bounds}".strip(), f" ({hint})" if hint else ""

    def check(value: Any) -> Any:
        ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, float, np.integer, np.floating))
        if not (ok and math.isfinite(value) and _in_bounds(value, ge, gt, le, lt)):
            raise ValueError(f"must be {what}, got {value!r}{tail}")
        return value

    return Annotated[float, PlainValidator(check)]


def integer(
    ge: float | None = None, gt: float | None = None, le: float | None = None, lt: float | None = None, hint: str = ""
) -> Any:
    """The type of an integer (numpy's too; not a bool) within the bounds, kept as given."""
    bounds = _bounds_text(ge, gt, le, lt)
    what, tail = f"an integer {bounds}".strip(), f" ({hint})" if hint else ""

    def check(value: Any) -> Any:
        ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, np.integer))
        if not (ok and _in_bounds(value, ge, gt, le, lt)):
            raise ValueError(f"must be {what}, got {value!r}{tail}")
        return value

    return Annotated[int, PlainValidator(check)]


def one_of(choices: Iterable[Any] | Callable[[], Iterable[Any]], hint: str = "") -> AfterValidator:
    """A check that the value is one of ``choices`` (or of what ``choices()`` returns when called:
    a table that may grow at run time, such as the presets): ``unknown preset 'x'; choose one of [...]``."""
    tail = f" ({hint})" if hint else ""

    def check(value: Any) -> Any:
        known = list(choices() if callable(choices) else choices)
        if value not in known:
            raise ValueError(f"unknown {FIELD} {value!r}; choose one of {known}{tail}")
        return value

    return AfterValidator(check)


def _flag(value: Any) -> Any:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"must be True or False, got {value!r}")
    return value


#: True or False (numpy's too), kept as given.
Flag = Annotated[bool, PlainValidator(_flag)]
#: Any finite number, kept as given.
Real = real()


def unknown_key_message(key: Any, known: Iterable[str], what: str = "option") -> str:
    """``unknown option 'tau_gate'; did you mean 'tau_gate_s'?`` (or the known names when none is close)."""
    known = sorted(known)
    close = difflib.get_close_matches(str(key), known, n=1)
    hint = f"did you mean {close[0]!r}?" if close else f"known: {known}"
    return f"unknown {what} {key!r}; {hint}"


class Config(BaseModel):
    """A config section: unknown keys are refused with a suggestion; no silent coercion of bools to
    numbers (``strict``; an int is taken where a float is asked)."""

    model_config = ConfigDict(extra="forbid", strict=True, arbitrary_types_allowed=True, frozen=True)
    #: The word for one key in "unknown <what> 'x'" (a subclass may say "key", "parameter"...).
    key_word: ClassVar[str] = "option"

    @classmethod
    def unknown_message(cls, keys: list[Any]) -> str:
        """What is said of ``keys``, which are not fields of this model."""
        return "; ".join(unknown_key_message(k, cls.model_fields, cls.key_word) for k in keys)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            unknown = [k for k in data if k not in cls.model_fields]
            if unknown:
                raise ValueError(cls.unknown_message(unknown))
        return data

    def given(self) -> dict[str, Any]:
        """The fields set explicitly (not left at their defaults), as they were validated."""
        return {k: getattr(self, k) for k in type(self).model_fields if k in self.model_fields_set}


# pydantic's names of the members of a union, which it puts in an error's location after the field's.
_UNION_TAG = re.compile(r"^(float|int|str|bool|none|dict|list|tuple)$|\[")


# How our validators' messages about a field begin: they read on from its name.
_PREDICATES = ("is ", "must ", "lists ", "needs ")


def describe(err: ValidationError, where: str = "", prefix: str = "") -> str:
    """One line per problem of ``err``, each naming the field by its dotted path (under ``prefix``),
    all after ``where: `` when given (what was being read, e.g. a file)."""
    problems: dict[str, list[str]] = {}
    inputs: dict[str, Any] = {}
    own: set[str] = set()
    for e in err.errors(include_url=False):
        loc = "".join(
            f"[{p}]" if isinstance(p, int) else f".{p}"
            for p in e["loc"]
            if not (isinstance(p, str) and _UNION_TAG.search(p))
        ).lstrip(".")
        path = f"{prefix}.{loc}" if prefix and loc and not loc.startswith("[") else f"{prefix}{loc}"
        if e["type"] == "missing":
            problems.setdefault(path, []).append("is required")
            own.add("is required")
            continue
        if e["type"] == "value_error":
            msg = str(e["ctx"]["error"]) if "ctx" in e else e["msg"]
            own.add(msg)
        elif e["type"] in ("model_type", "dict_type", "model_attributes_type") and len(e["loc"]) <= 1:
            msg = "must be a mapping"
        elif e["type"] == "none_required":
            msg = "must be None"
        elif e["type"] == "literal_error":
            msg = f"must be {e['ctx']['expected']}"
        else:
            msg = f"{e['msg'][0].lower()}{e['msg'][1:]}"
        problems.setdefault(path, []).append(msg)
        inputs[path] = e.get("input")
    lines = []
    for path, msgs in problems.items():
        msgs = list(dict.fromkeys(msgs))
        if len(msgs) == 1 and msgs[0] in own:
            line = msgs[0]  # a message of our own validators: it says what it got already
        else:  # the members of a union, each refusing the value: "must be 'random' or a finite number, got True"
            parts = [m.split(", got ")[0] for m in msgs]
            parts = [parts[0], *(p.removeprefix("must be ") for p in parts[1:])]
            line = f"{' or '.join(parts)}, got {inputs[path]!r}"
        if FIELD in line:
            lines.append(line.replace(FIELD, path or "value"))
        elif not path or line.startswith((f"{path} ", f"{path}:", f"{path}=")):
            lines.append(line)  # it names the field itself
        else:  # "grid.gear must not be empty", "sweep.trials: input should be..."
            lines.append(f"{path} {line}" if line.startswith(_PREDICATES) else f"{path}: {line}")
    return f"{where}: {'; '.join(lines)}" if where else "; ".join(lines)


def validate(model: type[M], data: Any, where: str = "", error: type[Exception] = ValueError, prefix: str = "") -> M:
    """``model`` validated from ``data``; a problem is an ``error`` naming the field (:func:`describe`)."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise error(describe(err, where, prefix)) from None
