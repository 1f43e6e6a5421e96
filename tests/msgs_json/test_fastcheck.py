"""Tests of msgs_json.fastcheck and schemas.fast_valid: the generated checks admit only what validate returns unchanged."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from msgs_json.fastcheck import compile_fast_checks
from msgs_json.fields import _Bool, _Int, _List, _Nullable, _Object
from msgs_json.schemas import FAST_CHECK_SOURCE, KINDS, MessageError, decode, encode, fast_valid, validate
from tests.msgs_json.message_cases import VALID, _any_kind_payload, _json


def test_compile_fast_checks_of_a_small_table():
    table = {"t": (2, _Object({"a": _Int(hi=5), "l": _List(_Bool(), max_len=2)}, optional={"b": _Nullable(_Bool())}))}
    checks, sources = compile_fast_checks(table)
    assert set(checks) == set(sources) == {"t"}
    assert sources["t"].startswith("def fast_t(p, _absent=_absent, _inf=_inf):\n")
    check = checks["t"]
    assert check({"schema": "t/2", "a": 5, "l": [True]})
    assert check({"schema": "t/2", "a": 0, "l": [], "b": None}) and check({"schema": "t/2", "a": 0, "l": [], "b": False})
    for bad in ({"schema": "t/1", "a": 5, "l": []}, {"schema": "t/2", "a": 6, "l": []},
                {"schema": "t/2", "a": True, "l": []}, {"schema": "t/2", "a": 1, "l": [1]},
                {"schema": "t/2", "a": 1, "l": [True] * 3}, {"schema": "t/2", "a": 1, "l": [], "b": 0},
                {"schema": "t/2", "a": 1, "l": [], "c": None}, {"schema": "t/2", "a": 1}):
        assert not check(bad), bad
    assert set(FAST_CHECK_SOURCE) == set(KINDS)


@settings(max_examples=200, deadline=None)
@given(_any_kind_payload)
def test_every_decoded_message_passes_the_fast_check(kind_payload):
    """What decode returns (floats as floats, ints as ints) is exactly what the fast check admits."""
    kind, payload = kind_payload
    out = decode(kind, encode(kind, payload))
    assert fast_valid(kind, out)
    assert not any(fast_valid(other, out) for other in KINDS if other != kind)  # the schema field decides


@settings(max_examples=300, deadline=None)
@given(_any_kind_payload, st.data())
def test_the_fast_check_passes_only_what_validate_returns_unchanged(kind_payload, data):
    kind, payload = kind_payload
    name = data.draw(st.sampled_from(sorted(payload)))
    mutated = json.loads(json.dumps({"schema": f"{kind}/1", **payload, name: data.draw(_json)}))
    if fast_valid(kind, mutated):
        assert validate(kind, mutated) == mutated


@pytest.mark.parametrize("kind, name", [(k, n) for k in KINDS for n in VALID[k]])
def test_the_fast_check_refuses_a_missing_field_even_with_an_extra_one(kind, name):
    # The count of fields matches; a null-able field (status waypoint) read as absent must not pass as null.
    obj = {"schema": f"{kind}/1", **{k: v for k, v in VALID[kind].items() if k != name}, "zzz": None}
    assert not fast_valid(kind, obj)
    with pytest.raises(MessageError, match=rf"^{kind}/1: {name}: required field missing$"):
        validate(kind, obj)
    assert fast_valid(kind, {"schema": f"{kind}/1", **VALID[kind]})


def test_the_fast_check_wants_json_types():
    assert not fast_valid("belief", {"schema": "belief/1", "sender": 3, "epoch": 7, "belief": 1})  # int belief
    assert not fast_valid("belief", {"schema": "belief/1", "sender": True, "epoch": 7, "belief": 0.5})
    assert not fast_valid("detect", {"schema": "detect/1", "epoch": 7, "detected": 1})
    assert not fast_valid("neighbours", {**VALID["neighbours"], "schema": "neighbours/1", "pose": (1.0, 2.0, 0.5)})
    assert not fast_valid("cmd", {**VALID["cmd"], "schema": "cmd/1", "controls": [[2.0, 0.1, -0.5]]})
    assert not fast_valid("cmd", {**VALID["cmd"], "schema": "cmd/1", "controls": [[math.inf, 0.1, 0.5]]})
    assert not fast_valid("status", {**VALID["status"], "schema": "status/1", "waypoint_belief": math.nan})
    assert not fast_valid("nope", {"schema": "nope/1"}) and not fast_valid("rx", [])
