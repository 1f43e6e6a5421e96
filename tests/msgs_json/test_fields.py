"""Tests of msgs_json.fields: each spec's check (normalised value or a complaint naming the field) and emit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from msgs_json.fields import (
    MAX_LIST_LENGTH,
    MAX_TEXT_LENGTH,
    _Bool,
    _Code,
    _Enum,
    _Float,
    _Int,
    _Invalid,
    _List,
    _Nullable,
    _Object,
    _show,
    _Str,
    _Tuple,
)


def _complaint(spec, value, path="f"):
    with pytest.raises(_Invalid) as info:
        spec.check(value, path)
    return f"{info.value.path}: {info.value.problem}"


def test_checks_normalise_to_plain_types():
    assert type(_Int().check(np.int64(3), "f")) is int
    assert type(_Float().check(2, "f")) is float and _Float().check(np.float32(0.5), "f") == 0.5
    assert _Bool().check(np.bool_(True), "f") is True
    assert _Tuple(_Float(), _Int()).check(np.array([1.0, 2.0])[:1].tolist() + [2], "f") == [1.0, 2]
    assert _List(_Int()).check((1, 2), "f") == [1, 2]
    assert _Nullable(_Int()).check(None, "f") is None
    assert _Object({"a": _Int()}, optional={"b": _Bool()}).check({"a": 1}, "") == {"a": 1}


def test_complaints_name_the_field_on_one_line():
    assert _complaint(_Int(lo=1), 0) == "f: must be >= 1, got 0"
    assert _complaint(_Int(), True) == "f: must be an integer, got True (bool)"
    assert _complaint(_Float(lo=0.0, hi=1.0), 1.5) == "f: must be in [0, 1], got 1.5"
    assert _complaint(_Float(lo=0.0), -1.0) == "f: must be >= 0, got -1.0"
    assert _complaint(_Float(), math.inf) == "f: must be finite, got inf"
    assert _complaint(_Float(), 10**400) == "f: must be a finite number, got 1" + "0" * 36 + "..."
    assert _complaint(_Str(max_len=3), "abcd") == "f: must be at most 3 characters, got 4"
    assert _complaint(_Enum(("a", "b")), "c") == "f: must be one of a|b, got 'c'"
    assert _complaint(_Tuple(_Int(), _Int()), [1]) == "f: must be a list of 2 numbers, got 1 entries"
    assert _complaint(_List(_Int()), [0, -1]) == "f[1]: must be >= 0, got -1"
    assert _complaint(_List(_Int()), "ab") == "f: must be a list, got 'ab'"
    assert _complaint(_Object({"a": _Int()}), {}, "") == "a: required field missing"
    assert _complaint(_Object({"a": _Int()}), {"a": 1, "x" * 50: 0}, "m") == f"m.{'x' * 37}...: unexpected field"
    assert _show("line\nbreak") == "'line\\nbreak'" and _show(None) == "null"
    assert MAX_LIST_LENGTH == 10_000 and MAX_TEXT_LENGTH == 1000


def test_emit_writes_the_condition_of_each_spec():
    code = _Code()
    _Nullable(_Int(hi=7)).emit("v", code)
    assert code.lines == ["    if v is not None:", "        if type(v) is not int or not 0 <= v <= 7:",
                          "            return False"]
    code = _Code()
    _Float(lo=0.0).emit("x", code)
    assert code.lines == ["    if type(x) is not float or not 0.0 <= x < _inf:", "        return False"]
