"""Tests of msgs_json.auth: signing, verification, replay protection, Codec (the key: test_keys, the rule: test_replay)."""

from __future__ import annotations

import hashlib
import hmac
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from msgs_json import auth, keys, replay
from msgs_json.auth import (
    FutureEpochError,
    AuthError,
    Codec,
    SwarmKey,
    Verifier,
    sign,
)
from msgs_json.schemas import MessageError, canonical_json, decode, encode

KEY = SwarmKey(bytes(range(32)))
OTHER = SwarmKey(bytes(range(1, 33)))
BELIEF = {"sender": 3, "epoch": 7, "belief": 0.25}


def _signed(payload=BELIEF, *, sender="sensor_3", epoch=7, nonce=None, key=KEY, kind="belief"):
    return sign(key, kind, payload, sender=sender, epoch=epoch, nonce=nonce)


def test_the_key_and_the_replay_rule_are_importable_from_auth():
    for name in ("AuthError", "KEY_ENV", "SwarmKey", "generate_key", "load_key", "write_key"):
        assert getattr(auth, name) is getattr(keys, name)
    for name in ("FutureEpochError", "ReplayState", "future_epoch"):
        assert getattr(auth, name) is getattr(replay, name)
    assert set(auth.__all__) <= set(dir(auth))


# ---------------------------------------------------------------------------- sign / verify
def test_signed_envelope_layout_and_mac_definition():
    text = _signed(nonce="00ff")
    obj = json.loads(text)
    assert set(obj) == {"schema", "sender", "epoch", "belief", "auth"}
    assert obj["schema"] == "belief/1"
    assert set(obj["auth"]) == {"sender", "epoch", "nonce", "mac"}
    assert obj["auth"]["sender"] == "sensor_3" and obj["auth"]["epoch"] == 7 and obj["auth"]["nonce"] == "00ff"
    mac = obj["auth"].pop("mac")
    expected = hmac.new(bytes(range(32)), json.dumps(obj, sort_keys=True, separators=(",", ":")).encode(),
                        hashlib.sha256).hexdigest()
    assert mac == expected
    assert text == canonical_json({**obj, "auth": {**obj["auth"], "mac": mac}})
    assert _signed(nonce="00ff") == text  # fixed nonce: fixed bytes


def test_random_nonces_differ():
    assert json.loads(_signed())["auth"]["nonce"] != json.loads(_signed())["auth"]["nonce"]


def test_verify_returns_what_plain_decode_returns():
    v = Verifier(KEY)
    assert v.verify("belief", _signed()) == decode("belief", encode("belief", BELIEF))
    assert v.verify("belief", _signed().encode()) == decode("belief", encode("belief", BELIEF))
    assert v.counters == {"accepted": 2, "rejected_unsigned": 0, "rejected_forged": 0,
                          "rejected_replayed": 0, "rejected_invalid": 0}


def test_sign_validates_the_payload_and_its_arguments():
    with pytest.raises(MessageError, match=r"^belief/1: belief: must be in \[0, 1\], got 2\.0$"):
        _signed({**BELIEF, "belief": 2.0})
    with pytest.raises(MessageError, match=r"auth: added by sign\(\)"):
        _signed({**BELIEF, "auth": {}})
    with pytest.raises(AuthError, match=r"^sender: must be a string of 1 to 128 characters, got ''$"):
        _signed(sender="")
    with pytest.raises(AuthError, match=r"^epoch: must be an integer >= 0, got -1$"):
        _signed(epoch=-1)
    with pytest.raises(AuthError, match=r"^nonce: must be 1 to 64 hex digits, got 'xyz'$"):
        _signed(nonce="xyz")
    with pytest.raises(AuthError, match=r"^key: must be a SwarmKey, got bytes$"):
        sign(bytes(32), "belief", BELIEF, sender="s", epoch=0)


def test_unsigned_message_is_rejected_and_signed_one_fails_plain_decode():
    v = Verifier(KEY)
    with pytest.raises(AuthError, match=r"^belief/1: auth: missing \(unsigned message\)$"):
        v.verify("belief", encode("belief", BELIEF))
    assert v.rejected_unsigned == 1 and v.accepted == 0
    with pytest.raises(MessageError, match=r"^belief/1: auth: unexpected field$"):
        decode("belief", _signed())


def _tampered(change):
    obj = json.loads(_signed())
    change(obj)
    return json.dumps(obj)


@pytest.mark.parametrize("change", [
    lambda o: o.update(belief=0.5),
    lambda o: o.update(sender=4),
    lambda o: o.update(epoch=8),
    lambda o: o["auth"].update(sender="sensor_4"),
    lambda o: o["auth"].update(epoch=99),
    lambda o: o["auth"].update(nonce="ab"),
    lambda o: o["auth"].update(mac="0" * 64),
])
def test_any_change_to_a_signed_message_is_forgery(change):
    v = Verifier(KEY)
    with pytest.raises(AuthError, match=r"^belief/1: auth\.mac: does not match"):
        v.verify("belief", _tampered(change))
    assert v.rejected_forged == 1 and v.accepted == 0


def test_wrong_key_is_forgery():
    v = Verifier(OTHER)
    with pytest.raises(AuthError, match=r"auth\.mac: does not match"):
        v.verify("belief", _signed())
    assert v.rejected_forged == 1


@pytest.mark.parametrize(("change", "match"), [
    (lambda o: o.update(auth="signed"), r"auth: must be an object, got 'signed'"),
    (lambda o: o.update(auth=None), r"auth: must be an object, got null"),
    (lambda o: o["auth"].pop("mac"), r"auth\.mac: required field missing"),
    (lambda o: o["auth"].pop("nonce"), r"auth\.nonce: required field missing"),
    (lambda o: o["auth"].update(extra=1), r"auth\.extra: unexpected field$"),
    (lambda o: o["auth"].update(mac=o["auth"]["mac"].upper()), r"auth\.mac: must be 64 lower-case hex digits"),
    (lambda o: o["auth"].update(mac=o["auth"]["mac"][:-1]), r"auth\.mac: must be 64 lower-case hex digits"),
    (lambda o: o["auth"].update(epoch=True), r"auth\.epoch: must be an integer >= 0, got True"),
    (lambda o: o["auth"].update(sender=7), r"auth\.sender: must be a string"),
    (lambda o: o["auth"].update(nonce="g1"), r"auth\.nonce: must be 1 to 64 hex digits"),
])
def test_malformed_auth_is_forgery(change, match):
    v = Verifier(KEY)
    with pytest.raises(AuthError, match=rf"^belief/1: {match}"):
        v.verify("belief", _tampered(change))
    assert v.rejected_forged == 1


def test_authentic_but_invalid_payload_is_a_schema_error_not_an_auth_error():
    obj = {"schema": "belief/1", "sender": 3, "epoch": 7, "belief": 1.5,
           "auth": {"sender": "sensor_3", "epoch": 7, "nonce": "01"}}
    obj["auth"]["mac"] = KEY.mac(canonical_json(obj).encode())
    v = Verifier(KEY)
    with pytest.raises(MessageError, match=r"^belief/1: belief: must be in \[0, 1\], got 1\.5$") as info:
        v.verify("belief", json.dumps(obj))
    assert not isinstance(info.value, AuthError)
    assert v.rejected_invalid == 1 and v.rejected_forged == 0
    with pytest.raises(MessageError, match=r"schema: expected 'rx/1', got 'belief/1'"):
        v.verify("rx", _signed())
    with pytest.raises(MessageError, match=r"invalid JSON"):
        v.verify("belief", "{")
    assert v.rejected_invalid == 3


def test_replayed_nonce_is_rejected():
    v = Verifier(KEY)
    text = _signed()
    v.verify("belief", text)
    with pytest.raises(AuthError, match=r"^belief/1: auth\.nonce: [0-9a-f]+ from 'sensor_3' already seen \(replay\)$"):
        v.verify("belief", text)
    assert v.accepted == 1 and v.rejected_replayed == 1
    # the same nonce from another sender is another message
    v.verify("belief", _signed(sender="sensor_4", nonce=json.loads(text)["auth"]["nonce"]))
    assert v.accepted == 2


def test_epoch_window():
    v = Verifier(KEY, window=2)
    v.verify("belief", _signed(epoch=10))
    v.verify("belief", _signed(epoch=8))  # 10 - 2: still inside the window
    with pytest.raises(AuthError, match=r"^belief/1: auth\.epoch: 7 from 'sensor_3' is older than newest 10 minus window 2$"):
        v.verify("belief", _signed(epoch=7))
    v.verify("belief", _signed(epoch=7, sender="sensor_5"))  # per sender
    v.verify("belief", _signed(epoch=12))
    with pytest.raises(AuthError, match=r"older than newest 12"):
        v.verify("belief", _signed(epoch=9))
    assert v.counters == {"accepted": 4, "rejected_unsigned": 0, "rejected_forged": 0,
                          "rejected_replayed": 2, "rejected_invalid": 0}
    strict = Verifier(KEY, window=0)
    strict.verify("belief", _signed(epoch=3))
    strict.verify("belief", _signed(epoch=3))
    with pytest.raises(AuthError, match=r"older than newest 3 minus window 0"):
        strict.verify("belief", _signed(epoch=2))


def test_replay_memory_stays_bounded():
    v = Verifier(KEY, window=2)
    for epoch in range(200):
        for _ in range(5):
            v.verify("belief", _signed(epoch=epoch))
    assert v.accepted == 1000
    # only the nonces of epochs 197..199 can still be replayed inside the window
    assert v.replay.remembered("sensor_3") == 15


def test_verifier_arguments():
    with pytest.raises(ValueError, match=r"^window: must be an integer >= 0, got -1$"):
        Verifier(KEY, window=-1)
    with pytest.raises(AuthError, match=r"key: must be a SwarmKey, got NoneType"):
        Verifier(None)


def test_verify_any():
    v = Verifier(KEY)
    assert v.verify_any(_signed()) == ("belief", decode("belief", encode("belief", BELIEF)))
    with pytest.raises(MessageError, match=r"message: schema: required field missing"):
        v.verify_any("{}")
    assert v.rejected_invalid == 1


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_arbitrary_text_raises_only_message_error(text):
    v = Verifier(KEY)
    with pytest.raises(MessageError):
        v.verify("belief", text)
    assert sum(v.counters.values()) == 1


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_one_character_substitution_is_accepted_only_if_meaning_is_unchanged(data):
    text = _signed(sender="s\u00e9nsor", nonce="0a1b")
    i = data.draw(st.integers(0, len(text) - 1))
    c = data.draw(st.characters(codec="ascii"))
    mutated = text[:i] + c + text[i + 1:]
    try:
        same = json.loads(mutated) == json.loads(text)
    except ValueError:
        same = False
    v = Verifier(KEY)
    if same:
        assert v.verify("belief", mutated) == decode("belief", encode("belief", BELIEF))
    else:
        with pytest.raises(MessageError):
            v.verify("belief", mutated)


# ---------------------------------------------------------------------------- Codec
def test_plain_codec_round_trip_and_counts():
    c = Codec(key=None, sender="world")
    assert not c.signed
    text = c.encode("belief", BELIEF)
    assert text == encode("belief", BELIEF)
    assert c.decode("belief", text) == decode("belief", text)
    with pytest.raises(MessageError, match=r"auth: unexpected field"):
        c.decode("belief", _signed())
    with pytest.raises(MessageError):
        c.decode("belief", "garbage")
    assert c.counters["accepted"] == 1 and c.counters["rejected_invalid"] == 2 and c.rejected == 2


def test_keyed_codec_signs_with_the_payload_epoch():
    tx, rx = Codec(key=KEY, sender="sensor_3"), Codec(key=KEY, sender="sensor_4")
    assert tx.signed
    text = tx.encode("belief", BELIEF)
    assert json.loads(text)["auth"]["sender"] == "sensor_3"
    assert json.loads(text)["auth"]["epoch"] == 7
    assert rx.decode("belief", text) == decode("belief", encode("belief", BELIEF))
    with pytest.raises(AuthError, match=r"unsigned"):
        rx.decode("belief", encode("belief", BELIEF))
    with pytest.raises(AuthError, match=r"replay"):
        rx.decode("belief", text)
    assert rx.counters == {"accepted": 1, "rejected_unsigned": 1, "rejected_forged": 0,
                           "rejected_replayed": 1, "rejected_invalid": 0}
    assert rx.rejected == 2
    with pytest.raises(AuthError, match=r"^belief/1: epoch: must be an integer >= 0, got null$"):
        tx.encode("belief", {"sender": 3, "belief": 0.5})


def test_a_future_epoch_is_refused_before_the_replay_state():
    key = SwarmKey(bytes(range(32)))
    v = Verifier(key)
    ahead = sign(key, "rx", {"epoch": 9, "messages": []}, sender="w", epoch=9)
    with pytest.raises(FutureEpochError, match=r"^rx/1: epoch: 9 is beyond the newest possible, 5$"):
        v.verify("rx", ahead, max_epoch=5)
    assert v.counters["rejected_invalid"] == 1
    # Not recorded: the same text is accepted once the receiver has reached its epoch, then is a replay.
    assert v.verify("rx", ahead, max_epoch=9)["epoch"] == 9
    with pytest.raises(AuthError, match=r"already seen \(replay\)"):
        v.verify("rx", ahead)
