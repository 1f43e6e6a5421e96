"""Tests of msgs_json.jsontext: canonical JSON and the strict parser of untrusted text (through decode too)."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from msgs_json.jsontext import MAX_MESSAGE_BYTES, MessageError, canonical_json, parse
from msgs_json.schemas import KINDS, decode
from tests.msgs_json.message_cases import _decode_or_error


def test_parse_returns_the_object_without_a_schema_check_and_names_its_context():
    assert parse('{"b": [1, 2.5, null], "a": "\\u00e9"}') == {"b": [1, 2.5, None], "a": "\u00e9"}
    assert parse(b'{"x": true}', context="detect/1") == {"x": True}
    with pytest.raises(MessageError, match=r"^message: must be a JSON object, got array$"):
        parse("[1]")
    with pytest.raises(MessageError, match=r"^rx/1: invalid JSON: duplicate key 'a'$"):
        parse('{"a": 1, "a": 1}', context="rx/1")


def test_canonical_json_is_compact_sorted_ascii():
    assert canonical_json({"b": 1, "a": ["\u00e9", 0.5, None]}) == '{"a":["\\u00e9",0.5,null],"b":1}'


@pytest.mark.parametrize(("text", "match"), [
    ('{"sender": 3, "epoch": 7, "belief": 0.25}', r"^belief/1: schema: required field missing$"),
    ('{"schema": "belief/2", "sender": 3, "epoch": 7, "belief": 0.25}', r"schema: expected 'belief/1', got 'belief/2'"),
    ('{"schema": "rx/1", "sender": 3, "epoch": 7, "belief": 0.25}', r"schema: expected 'belief/1', got 'rx/1'"),
    ('{"schema": 1, "sender": 3, "epoch": 7, "belief": 0.25}', r"schema: expected 'belief/1', got 1"),
    ("", r"^belief/1: invalid JSON: Expecting value at char 0$"),
    ("{", r"invalid JSON"),
    ('{"schema": "belief/1"} trailing', r"invalid JSON: Extra data"),
    ("[1, 2]", r"^belief/1: must be a JSON object, got array$"),
    ('"belief"', r"must be a JSON object, got string"),
    ("null", r"must be a JSON object, got null"),
    ("0.5", r"must be a JSON object, got number"),
    ('{"schema": "belief/1", "sender": 3, "epoch": 7, "belief": NaN}', r"invalid JSON: NaN is not allowed"),
    ('{"schema": "belief/1", "sender": 3, "epoch": 7, "belief": Infinity}', r"Infinity is not allowed"),
    ('{"schema": "belief/1", "sender": 3, "epoch": 7, "belief": -Infinity}', r"-Infinity is not allowed"),
    ('{"schema": "belief/1", "sender": 3, "epoch": 7, "belief": 1e400}', r"number 1e400 overflows to infinity"),
    ('{"schema": "belief/1", "sender": 3, "epoch": 7, "belief": 0.2, "belief": 0.3}', r"duplicate key 'belief'"),
    ("[" * 100_000, r"nested too deeply"),
    ('{"schema": "belief/1", "sender": ' + "9" * 5000 + "}", r"invalid JSON: Exceeds the limit"),
    ("\ufeff{}", r"invalid JSON"),
])
def test_bad_documents_are_rejected(text, match):
    with pytest.raises(MessageError, match=match):
        decode("belief", text)


def test_bytes_must_be_utf8_and_text_must_be_str_or_bytes():
    with pytest.raises(MessageError, match=r"^belief/1: not valid UTF-8 at byte 1$"):
        decode("belief", b'{\xff}')
    for bad in (None, 5, ["{}"], {"schema": "belief/1"}):
        with pytest.raises(MessageError, match=r"text must be str or bytes"):
            decode("belief", bad)
    with pytest.raises(MessageError, match=r"not encodable as UTF-8"):
        decode("belief", '{"x": "\ud800"}')



def test_oversized_text_is_rejected_in_bytes_not_characters():
    pad = "x" * (MAX_MESSAGE_BYTES - 100)
    ok = json.dumps({"schema": "belief/1", "sender": 3, "epoch": 7, "belief": 0.25, "p": pad})
    assert len(ok) < MAX_MESSAGE_BYTES
    with pytest.raises(MessageError, match=r"p: unexpected field"):  # size passes, the schema does not
        decode("belief", ok)
    with pytest.raises(MessageError, match=rf"^belief/1: message is over {MAX_MESSAGE_BYTES} bytes"):
        decode("belief", ok + " " * 200)
    # 2-byte characters: fewer characters than the limit, more bytes
    wide = '{"reason": "' + "\u00e9" * (MAX_MESSAGE_BYTES // 2 + 10) + '"}'
    assert len(wide) < MAX_MESSAGE_BYTES
    with pytest.raises(MessageError, match=rf"message is {len(wide.encode())} bytes, limit {MAX_MESSAGE_BYTES}"):
        decode("epoch", wide)
    with pytest.raises(MessageError, match=rf"message is {len(wide.encode())} bytes"):
        decode("epoch", wide.encode("utf-8"))
    with pytest.raises(MessageError, match=r"message is 31 bytes, limit 30"):
        decode("epoch", b" " * 31, max_bytes=30)



@settings(max_examples=300, deadline=None)
@given(st.sampled_from(KINDS), st.text())
def test_arbitrary_text_raises_only_message_error(kind, text):
    _decode_or_error(kind, text)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(KINDS), st.binary())
def test_arbitrary_bytes_raise_only_message_error(kind, data):
    _decode_or_error(kind, data)



@settings(max_examples=30, deadline=None)
@given(st.sampled_from(KINDS), st.text(min_size=1, max_size=8), st.integers(50_000, 200_000))
def test_huge_strings_raise_only_message_error(kind, chunk, repeat):
    huge = chunk * repeat  # up to 1.6 M characters, often over the byte limit
    _decode_or_error(kind, huge)
    _decode_or_error(kind, json.dumps({"schema": f"{kind}/1", "reason": huge, "message": huge}))
    _decode_or_error(kind, '{"schema": "' + huge + '"}')


def test_canonical_json_refuses_nan():
    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        canonical_json({"x": math.nan})
