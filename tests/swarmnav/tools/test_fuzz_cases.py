"""The structure-aware fuzz cases of signed texts, without ROS: resign, the genuinely_signed oracle, mutations."""

import json

import pytest
from hypothesis import HealthCheck, given, settings

from msgs_json import SwarmKey, sign
from msgs_json.cdr import from_cdr
from msgs_json.wire import Wire, topic_key
from swarmnav.tools.fuzz import schema_verdict
from swarmnav.tools.fuzz_cases import (MUTANT_KINDS, WRONG_KEY, genuinely_signed, mutate_text, resign,
                                        signed_mutant)

KEY = SwarmKey(bytes(range(32)))
TK = topic_key(KEY, "sensors/s3/rx")
SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck))
PAYLOAD = {"epoch": 3, "messages": [{"sender": 1, "belief": 0.5}, {"sender": 4, "belief": 0.25}]}


def _genuine():
    return sign(TK, "rx", PAYLOAD, sender="world_sim", epoch=3)


def _decode(text):
    w = Wire(key=KEY, sender="me")
    return w, w.decode(w.topic("sensors/s3/rx"), "rx", text)


def test_a_genuine_text_is_its_own_resign_and_genuinely_signed():
    text = _genuine()
    assert resign(TK, text) == text
    assert genuinely_signed(TK, text)
    assert not genuinely_signed(topic_key(KEY, "sensors/s5/rx"), text)
    assert not genuinely_signed(TK, text.replace("0.25", "0.75"))


def test_a_resigned_mangled_text_verifies_on_the_fast_path_rule_only():
    """The wire MACs the bytes as received: a resigned non-canonical text passes the MAC, and the oracle
    calls it genuine (a key holder made it); with the MAC kept it is a forgery."""
    mangled = _genuine().replace('"belief":0.25', '"belief":0.750')
    assert not genuinely_signed(TK, mangled)
    again = resign(TK, mangled)
    assert again != mangled and genuinely_signed(TK, again)
    w, got = _decode(again)
    assert got is not None and w.fast == 1  # the same value, written differently: admits nothing new
    assert got["messages"][1]["belief"] == 0.75
    assert _decode(mangled)[1] is None


def test_a_reformatted_genuine_text_is_genuine_by_the_strict_rule():
    text = json.dumps(json.loads(_genuine()), indent=1)
    assert genuinely_signed(TK, text)
    assert not genuinely_signed(WRONG_KEY, text)


@pytest.mark.parametrize("text", ["", "{", "[]", '{"auth": 1}', '{"auth": {"mac": 5}}', "\ud800", 7, None,
                                  '{"auth":{"mac":"x"},"auth":{"mac":"y"}}'])
def test_garbage_is_never_genuine(text):
    assert not genuinely_signed(TK, text)


def test_resign_leaves_a_text_without_a_mac_field_alone():
    assert resign(TK, '{"schema":"rx/1"}') == '{"schema":"rx/1"}'
    assert resign(TK, '{"auth":{"mac":"' + "a" * 64 + '","x":"\u00e9"}}').endswith('"x":"\u00e9"}}')


@SETTINGS
@given(mutate_text(_genuine()))
def test_a_mutated_text_with_its_mac_kept_is_rejected_unless_the_oracle_calls_it_genuine(text):
    w, got = _decode(text)
    if not genuinely_signed(TK, text):
        assert got is None
    else:
        assert schema_verdict("rx", text) != "invalid" or got is None


@SETTINGS
@given(signed_mutant("rx", lambda draw: {"schema": "rx/1", **PAYLOAD}, key=TK, sender="world_sim"))
def test_signed_mutants_are_labelled_and_what_the_wire_accepts_validates(case):
    label, msg = case
    assert label in MUTANT_KINDS
    text = from_cdr(msg) if isinstance(msg, bytes) else msg.data
    if label == "text:resigned" and '"mac":"' in text and text.isascii():
        assert genuinely_signed(TK, text) or resign(TK, text) == text
    w, got = _decode(msg)
    if got is not None:
        assert genuinely_signed(TK, text)
        assert schema_verdict("rx", text) == "unchanged" if w.fast else schema_verdict("rx", text) != "invalid"


@pytest.mark.parametrize("text, verdict", [
    ('{"schema":"rx/1","epoch":3,"messages":[]}', "unchanged"),
    ('{"schema":"rx/1","epoch":3,"messages":[{"sender":1,"belief":1}]}', "normalised"),
    ('{"schema":"rx/1","epoch":3,"messages":[{"sender":1,"belief":NaN}]}', "invalid"),
    ('{"schema":"rx/1","epoch":3,"epoch":3,"messages":[]}', "invalid"),
    ('{"schema":"rx/1","epoch":-1,"messages":[]}', "invalid"),
    ("[1]", "invalid"), ("{", "invalid"),
])
def test_schema_verdict(text, verdict):
    assert schema_verdict("rx", text) == verdict


def test_mutate_text_changes_texts():
    seen = set()

    @SETTINGS
    @given(mutate_text(_genuine()))
    def run(text):
        seen.add(text != _genuine())

    run()
    assert True in seen


@pytest.mark.parametrize("kw, match", [
    ({"cases": 0}, r"cases: expected an integer >= 1, got 0"),
    ({"cases": True}, r"cases: expected an integer >= 1, got True"),
    ({"cases": 5, "kinds": ["rx", "belief"]}, r"kinds: expected some of rx, detect, tx, neighbours, cmd"),
    ({"cases": 5, "paths": []}, r"paths: expected some of plain, signed, structured, got \[\]"),
])
def test_run_fuzz_checks_its_arguments_before_any_ros(kw, match):
    from swarmnav.tools.fuzz import run_fuzz

    with pytest.raises(ValueError, match=match):
        run_fuzz(**kw)


@SETTINGS
@given(mutate_text("\u00b3\u0663 1 \u00b2"))
def test_digit_bumps_only_ascii_digits(text):
    """Regression: str.isdigit() is true of "³" and "٣", which int() refuses; the fuzzer itself crashed."""
    assert isinstance(text, str)


def test_a_key_holder_s_duplicate_keys_take_the_fast_path_as_orjson_reads_them():
    """Found by the fuzz at 10^4 cases (detect, text:resigned): duplicate keys whose MAC the key holder made
    over those bytes are accepted, the last value winning; the strict parser would refuse the text. Only a
    key holder can make one, and what it admits he could sign canonically (docs/DESIGN.md, Security)."""
    tk = topic_key(KEY, "sensors/s3/detect")
    genuine = sign(tk, "detect", {"epoch": 3, "detected": True}, sender="world_sim", epoch=3)
    dup = resign(tk, genuine.replace('"schema":"detect/1"', '"schema":true,"epoch":3,"schema":"detect/1"'))
    w = Wire(key=KEY, sender="me")
    got = w.decode(w.topic("sensors/s3/detect"), "detect", dup)
    assert got == {"schema": "detect/1", "epoch": 3, "detected": True} and w.fast == 1
    assert schema_verdict("detect", dup) == "invalid" and schema_verdict("detect", json.dumps(got)) == "unchanged"
    w2 = Wire(key=KEY, sender="me")  # the same bytes under another key holder's MAC: a forgery
    assert w2.decode(w2.topic("sensors/s3/detect"), "detect", resign(WRONG_KEY, dup)) is None
