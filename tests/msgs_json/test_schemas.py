"""Tests of msgs_json.schemas: encode/decode, every rejection rule, and robustness to any input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from msgs_json.schemas import (
    KINDS,
    MAX_LIST_LENGTH,
    MessageError,
    decode,
    decode_any,
    encode,
    schema_id,
    validate,
)
from tests.msgs_json.message_cases import VALID, _any_kind_payload, _decode_or_error, _json


def _text(kind: str, **changes) -> str:
    obj = {"schema": schema_id(kind), **VALID[kind], **changes}
    return json.dumps(obj)


def test_kinds_match_design():
    assert KINDS == ("belief", "rx", "detect", "neighbours", "cmd", "status", "epoch", "config")
    assert set(VALID) == set(KINDS)


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_every_kind(kind):
    text = encode(kind, VALID[kind])
    out = decode(kind, text)
    assert out == {"schema": f"{kind}/1", **VALID[kind]}
    assert decode_any(text) == (kind, out)
    assert decode(kind, text.encode("utf-8")) == out


@pytest.mark.parametrize("kind", KINDS)
def test_encoding_is_compact_sorted_and_deterministic(kind):
    reordered = dict(reversed(list(VALID[kind].items())))
    text = encode(kind, VALID[kind])
    assert text == encode(kind, reordered)
    assert " " not in text.replace("leg 3", "")
    keys = list(json.loads(text))
    assert keys == sorted(keys)


def test_encode_accepts_matching_schema_and_numpy_values():
    payload = {"schema": "neighbours/1", "epoch": np.int64(2), "pose": np.array([1.0, -2.0, 0.5]),
               "sensors": [{"rel": np.array([3.0, 4.0]), "belief": np.float32(0.0)}]}
    assert encode("neighbours", payload) == encode("neighbours", VALID["neighbours"])
    cmd = {"epoch": 4, "plan_id": 1, "controls": np.array([[2.0, -0.1, 0.5], [10.0, 0.5, 0.0]])}
    assert decode("cmd", encode("cmd", cmd))["controls"] == VALID["cmd"]["controls"]


def test_ints_are_accepted_where_floats_are_expected():
    out = decode("belief", _text("belief", belief=1))
    assert out["belief"] == 1.0 and isinstance(out["belief"], float)


def test_error_message_format_is_pinned():
    with pytest.raises(MessageError, match=r"^belief/1: belief: must be in \[0, 1\], got 1\.5$"):
        decode("belief", _text("belief", belief=1.5))


@pytest.mark.parametrize(("kind", "changes", "match"), [
    ("belief", {"belief": -0.01}, r"belief: must be in \[0, 1\], got -0\.01"),
    ("belief", {"sender": True}, r"sender: must be an integer, got True \(bool\)"),
    ("belief", {"epoch": -1}, r"epoch: must be >= 0, got -1"),
    ("belief", {"epoch": 2**63}, r"epoch: must be <= 9223372036854775807"),
    ("belief", {"epoch": 1.0}, r"epoch: must be an integer, got 1\.0"),
    ("belief", {"belief": "0.5"}, r"belief: must be a number, got '0\.5'"),
    ("belief", {"belief": None}, r"belief: must be a number, got null"),
    ("belief", {"extra": 1}, r"^belief/1: extra: unexpected field$"),
    ("belief", {"auth": {}}, r"auth: unexpected field"),
    ("rx", {"messages": [{"sender": 1, "belief": 2.0}]}, r"^rx/1: messages\[0\]\.belief: must be in \[0, 1\]"),
    ("rx", {"messages": [{"sender": 1}]}, r"messages\[0\]\.belief: required field missing"),
    ("rx", {"messages": [{"sender": -4, "belief": 0.1}]}, r"messages\[0\]\.sender: must be >= 0"),
    ("rx", {"messages": {"sender": 1, "belief": 0.1}}, r"messages: must be a list, got dict"),
    ("rx", {"messages": [{"sender": 1, "belief": 0.1, "x": 0}]}, r"messages\[0\]\.x: unexpected field"),
    ("detect", {"detected": 1}, r"detected: must be a boolean, got 1"),
    ("detect", {"detected": "true"}, r"detected: must be a boolean, got 'true'"),
    ("neighbours", {"pose": [1.0, 2.0]}, r"pose: must be a list of 3 numbers, got 2 entries"),
    ("neighbours", {"pose": [1.0, 2.0, False]}, r"pose\[2\]: must be a number, got False \(bool\)"),
    ("neighbours", {"sensors": [{"rel": [1.0, 2.0, 3.0], "belief": 0.5}]}, r"sensors\[0\]\.rel: must be a list of 2"),
    ("neighbours", {"sensors": [{"rel": [1.0, 2.0], "belief": 1.01}]}, r"sensors\[0\]\.belief: must be in \[0, 1\]"),
    ("cmd", {"controls": [[1.0, 0.0, -0.5]]}, r"controls\[0\]\[2\]: must be >= 0, got -0\.5"),
    ("cmd", {"plan_id": -1}, r"plan_id: must be >= 0"),
    ("status", {"state": "lost"}, r"state: must be one of waiting\|navigating\|reached\|failed, got 'lost'"),
    ("status", {"waypoint_belief": -0.1}, r"waypoint_belief: must be >= 0, got -0\.1"),
    ("status", {"waypoint": [1.0]}, r"waypoint: must be a list of 2 numbers"),
    ("status", {"message": "x" * 1001}, r"message: must be at most 1000 characters, got 1001"),
    ("status", {"message": 5}, r"message: must be a string, got 5"),
    ("epoch", {"done": None}, r"done: must be a boolean, got null"),
    ("neighbours", {"pose_cov": [1.0]}, r"pose_cov: must be a list of 9 numbers, got 1 entries"),
    ("epoch", {"reason": ["a"]}, r"reason: must be a string, got list"),
])
def test_bad_fields_are_rejected_naming_the_field(kind, changes, match):
    with pytest.raises(MessageError, match=match):
        decode(kind, _text(kind, **changes))
    # encode applies the same rules to what a node is about to send
    with pytest.raises(MessageError, match=match):
        encode(kind, {**VALID[kind], **changes})


def test_status_waypoint_may_be_null():
    assert decode("status", _text("status", waypoint=None))["waypoint"] is None


@pytest.mark.parametrize("kind", KINDS)
def test_every_missing_field_is_rejected(kind):
    for name in VALID[kind]:
        payload = {k: v for k, v in VALID[kind].items() if k != name}
        with pytest.raises(MessageError, match=rf"^{kind}/1: {name}: required field missing$"):
            decode(kind, json.dumps({"schema": f"{kind}/1", **payload}))



def test_unknown_kind_and_unknown_schema():
    with pytest.raises(MessageError, match=r"^kind: must be one of belief\|rx\|"):
        decode("beliefs", _text("belief"))
    with pytest.raises(MessageError, match=r"kind: must be one of"):
        encode("odom", {})
    with pytest.raises(MessageError, match=r"^message: schema: must be one of belief/1\|.*got 'belief/9'$"):
        decode_any('{"schema": "belief/9"}')
    with pytest.raises(MessageError, match=r"^message: schema: required field missing$"):
        decode_any("{}")
    with pytest.raises(MessageError, match=r"payload must be a mapping, got list"):
        encode("belief", [1, 2])


def test_encode_rejects_non_finite_and_mismatched_schema():
    with pytest.raises(MessageError, match=r"^belief/1: belief: must be finite, got nan$"):
        encode("belief", {**VALID["belief"], "belief": math.nan})
    with pytest.raises(MessageError, match=r"pose\[0\]: must be finite, got inf"):
        encode("neighbours", {**VALID["neighbours"], "pose": [math.inf, 0.0, 0.0]})
    with pytest.raises(MessageError, match=r"schema: expected 'belief/1', got 'rx/1'"):
        encode("belief", {**VALID["belief"], "schema": "rx/1"})
    with pytest.raises(MessageError, match=r"epoch: must be an integer, got np.True_|epoch: must be an integer, got True"):
        encode("belief", {**VALID["belief"], "epoch": np.bool_(True)})



# ---------------------------------------------------------------------------- size limits
def test_list_length_cap():
    entries = [{"sender": i, "belief": 0.5} for i in range(MAX_LIST_LENGTH)]
    assert len(decode("rx", encode("rx", {"epoch": 1, "messages": entries}))["messages"]) == MAX_LIST_LENGTH
    text = json.dumps({"schema": "rx/1", "epoch": 1, "messages": entries + [{"sender": 0, "belief": 0.5}]})
    with pytest.raises(MessageError, match=rf"^rx/1: messages: must have at most {MAX_LIST_LENGTH} entries, got 10001$"):
        decode("rx", text)
    with pytest.raises(MessageError, match=r"controls: must have at most"):
        encode("cmd", {"epoch": 1, "plan_id": 0, "controls": np.zeros((MAX_LIST_LENGTH + 1, 3))})


def test_encode_refuses_to_produce_an_oversized_message():
    with pytest.raises(MessageError, match=r"^rx/1: message is \d+ bytes, limit 1000$"):
        encode("rx", {"epoch": 1, "messages": [{"sender": i, "belief": 0.5} for i in range(100)]}, max_bytes=1000)


# ---------------------------------------------------------------------------- properties
@settings(max_examples=200, deadline=None)
@given(_any_kind_payload)
def test_valid_payloads_round_trip_exactly(kind_payload):
    kind, payload = kind_payload
    text = encode(kind, payload)
    out = decode(kind, text)
    assert out == {"schema": f"{kind}/1", **payload}
    assert encode(kind, out) == text  # deterministic bytes
    assert decode_any(text.encode("utf-8")) == (kind, out)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(KINDS), _json)
def test_arbitrary_json_values_raise_only_message_error(kind, value):
    _decode_or_error(kind, json.dumps(value))
    if isinstance(value, dict):
        _decode_or_error(kind, json.dumps({**value, "schema": f"{kind}/1"}))


@settings(max_examples=300, deadline=None)
@given(_any_kind_payload, st.data())
def test_one_field_replaced_by_any_json_value(kind_payload, data):
    kind, payload = kind_payload
    name = data.draw(st.sampled_from(sorted(payload)))
    value = data.draw(_json)
    mutated = {"schema": f"{kind}/1", **payload, name: value}
    out = _decode_or_error(kind, json.dumps(mutated))
    if out is not None:  # accepted only if it really is a valid message of this kind
        assert validate(kind, out) == out
        assert decode(kind, encode(kind, out)) == out


@settings(max_examples=100, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_belief_is_accepted_iff_in_unit_interval(x):
    text = json.dumps({"schema": "belief/1", "sender": 0, "epoch": 0, "belief": x})
    out = _decode_or_error("belief", text)
    if math.isfinite(x) and 0.0 <= x <= 1.0:
        assert out is not None
        assert_allclose(out["belief"], x, rtol=0, atol=0)
    else:
        assert out is None

