"""The typed configs' common behaviour (invland_lib.schema): suggestions, field paths, values kept as given."""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

import numpy as np
import pytest
from pydantic import Field

from invland_lib.schema import Config, Flag, Real, integer, one_of, real, unknown_key_message, validate


class Inner(Config):
    key_word: ClassVar[str] = "key"
    trials: integer(ge=1) = 30
    values: Annotated[list[real(gt=0)], Field(min_length=1)] = Field(default_factory=lambda: [1.0])


class Outer(Config):
    phase: Literal["random"] | Real = "random"
    gate: real(gt=0) | None = None
    flag: Flag = True
    mode: Annotated[str, one_of(["a", "b"])] = "a"
    inner: Inner = Field(default_factory=Inner)


def test_unknown_keys_name_the_nearest_known_one_at_any_depth():
    assert unknown_key_message("tau_gate", ["tau_gate_s", "tau0_s"]) == (
        "unknown option 'tau_gate'; did you mean 'tau_gate_s'?"
    )
    assert unknown_key_message("zzz", ["b", "a"], "key") == "unknown key 'zzz'; known: ['a', 'b']"
    with pytest.raises(ValueError, match=r"^unknown option 'gat'; did you mean 'gate'\?$"):
        validate(Outer, {"gat": 1})
    with pytest.raises(ValueError, match=r"^f.yaml: inner: unknown key 'trails'; did you mean 'trials'\?$"):
        validate(Outer, {"inner": {"trails": 3}}, "f.yaml")


def test_errors_name_the_field_by_its_path():
    cases = [
        ({"inner": {"trials": 0}}, "inner.trials must be an integer >= 1, got 0"),
        ({"inner": {"values": [1, -2]}}, "inner.values[1] must be a finite number > 0, got -2"),
        ({"inner": {"values": []}}, "inner.values: list should have at least 1 item after validation, not 0, got []"),
        ({"phase": True}, "phase must be 'random' or a finite number, got True"),
        ({"gate": -1}, "gate must be a finite number > 0, got -1"),
        ({"flag": 1}, "flag must be True or False, got 1"),
        ({"mode": "c"}, "unknown mode 'c'; choose one of ['a', 'b']"),
        ({"inner": 3}, "inner must be a mapping, got 3"),
        ([1], "must be a mapping, got [1]"),
    ]
    for data, message in cases:
        with pytest.raises(ValueError) as err:
            validate(Outer, data)
        assert str(err.value) == message
    with pytest.raises(KeyError, match=r"env.inner.trials must be"):  # the caller's class, under a prefix
        validate(Outer, {"inner": {"trials": 0}}, error=KeyError, prefix="env")
    with pytest.raises(ValueError, match=r"^gate must .*; flag must be True or False, got 'no'$"):  # all at once
        validate(Outer, {"gate": 0, "flag": "no"})


def test_values_are_kept_as_given_and_the_given_fields_known():
    o = validate(Outer, {"phase": 1, "inner": {"values": [np.float32(2.5), 3]}})
    assert type(o.phase) is int and type(o.inner.values[0]) is np.float32 and type(o.inner.values[1]) is int
    assert o.given() == {"phase": 1, "inner": o.inner} and validate(Outer, {}).given() == {}
    assert validate(Inner, {"trials": np.int64(5)}).trials == 5
    with pytest.raises(ValueError, match="phase must be 'random' or a finite number, got nan"):
        validate(Outer, {"phase": float("nan")})
