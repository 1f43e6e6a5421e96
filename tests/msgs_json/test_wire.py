"""msgs_json.wire: the nodes' fast paths give exactly what msgs_json gives, and keep replay state whole."""

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from std_msgs.msg import String

from msgs_json import MessageError, SwarmKey, canonical_json, decode, encode, sign
from msgs_json.auth import Codec
from msgs_json.cdr import from_cdr, string_bytes, to_cdr
from msgs_json.schemas import fast_valid, validate
from msgs_json.wire import Wire, canonical_body, reject_reason, topic_key
from tests.support import JSON, garbage

KEY = SwarmKey(bytes(range(32)))
SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck))
PAYLOADS = {
    "belief": {"sender": 3, "epoch": 7, "belief": 0.25},
    "rx": {"epoch": 7, "messages": [{"sender": 1, "belief": 0.5}, {"sender": 4, "belief": 1e-300}]},
    "detect": {"epoch": 7, "detected": True},
    "neighbours": {"epoch": 7, "pose": [1.0, -2.5, 3.0], "sensors": [{"rel": [3.0, -4.0], "belief": 0.75}]},
    "cmd": {"epoch": 7, "plan_id": 2, "controls": [[2.0, 0.1, 1.5]], "waypoint": [5.0, 6.0],
            "waypoint_belief": 0.5, "plan_exact": True},
    "status": {"epoch": 7, "state": "navigating", "waypoint_belief": 0.5, "waypoint": None, "message": "ok"},
    "epoch": {"epoch": 7, "done": False, "reason": ""},
}


def _pair(key=KEY, topic="sensors/s3/rx"):
    tx, rx = Wire(key=key, sender="world_sim"), Wire(key=key, sender="sensor_3")
    return tx, tx.topic(topic), rx, rx.topic(topic)


@pytest.mark.parametrize("kind", sorted(PAYLOADS))
def test_encode_is_sign_and_encode_byte_for_byte(kind):
    payload = PAYLOADS[kind]
    plain = Wire(key=None, sender="x")
    assert plain.encode(plain.topic("t"), kind, payload) == encode(kind, payload)
    w = Wire(key=KEY, sender="world_sim")
    t = w.topic("robot/x")
    text = w.encode(t, kind, payload)
    nonce = json.loads(text)["auth"]["nonce"]
    assert text == sign(topic_key(KEY, "robot/x"), kind, payload, sender="world_sim", epoch=7, nonce=nonce)
    assert w.encode(t, kind, payload) != text  # a new nonce every time


def test_encode_falls_back_to_the_codec_and_its_errors():
    w = Wire(key=KEY, sender="world_sim")
    t = w.topic("sensors/s3/tx")
    import numpy as np

    # numpy scalars are not on the fast path but are valid: the Codec normalises them.
    text = w.encode(t, "belief", {"sender": np.int64(3), "epoch": 1, "belief": np.float64(0.5)})
    assert Codec(key=topic_key(KEY, "sensors/s3/tx"), sender="r").decode("belief", text)["belief"] == 0.5
    with pytest.raises(MessageError, match=r"^belief/1: belief: must be in \[0, 1\], got 1.5$"):
        w.encode(t, "belief", {"sender": 3, "epoch": 1, "belief": 1.5})


@pytest.mark.parametrize("kind", sorted(PAYLOADS))
def test_decode_accepts_what_sign_makes_on_the_fast_path(kind):
    tx, _, rx, t = _pair(topic="a/b")
    text = sign(topic_key(KEY, "a/b"), kind, PAYLOADS[kind], sender="someone", epoch=7)
    for msg in (text, String(data=text), to_cdr(text)):
        rx2 = Wire(key=KEY, sender="me")
        assert rx2.decode(rx2.topic("a/b"), kind, msg) == decode(kind, encode(kind, PAYLOADS[kind]))
        assert rx2.fast == 1 and rx2.strict == 0


def test_replays_are_caught_whichever_path_the_copy_takes():
    tx, tt, rx, rt = _pair()
    texts = [tx.encode(tt, "rx", {"epoch": k, "messages": []}) for k in range(1, 6)]
    assert rx.decode(rt, "rx", texts[0]) is not None
    assert rx.decode(rt, "rx", texts[0]) is None  # verbatim: fast path
    assert rx.decode(rt, "rx", json.dumps(json.loads(texts[0]), indent=2)) is None  # re-formatted: strict path
    for text in texts[1:]:
        assert rx.decode(rt, "rx", text) is not None
    # Epoch 1 is older than the newest (5) minus the window (2), even under a new nonce.
    stale = json.loads(tx.encode(tt, "rx", {"epoch": 1, "messages": []}))
    assert rx.decode(rt, "rx", json.dumps(stale)) is None
    assert rx.counters == {"accepted": 5, "rejected_unsigned": 0, "rejected_forged": 0, "rejected_replayed": 3,
                           "rejected_invalid": 0}
    assert rx.rejected == {"rx:replayed": 3}


@given(st.binary(max_size=2000), st.text(min_size=1, max_size=30))
@SETTINGS
def test_topic_mac_is_the_topic_keys_hmac(data, name):
    t = Wire(key=KEY, sender="me").topic(name)
    assert t.mac(data) == t.key.mac(data) == topic_key(KEY, name).mac(data)


def test_a_message_is_authentic_on_its_own_topic_only():
    tx, tt, rx, _ = _pair(topic="sensors/s3/rx")
    text = tx.encode(tt, "rx", {"epoch": 1, "messages": []})
    assert rx.decode(rx.topic("sensors/s5/rx"), "rx", text) is None
    assert rx.rejected == {"rx:forged": 1}
    assert topic_key(KEY, "sensors/s3/rx") != topic_key(KEY, "sensors/s5/rx") != KEY
    with pytest.raises(ValueError, match=r"topic: expected a non-empty string"):
        topic_key(KEY, "")


def test_signed_future_epochs_do_not_lock_the_sender_out():
    tx, tt, rx, rt = _pair()
    assert rx.decode(rt, "rx", tx.encode(tt, "rx", {"epoch": 50, "messages": []}), max_epoch=5) is None
    assert rx.rejected == {"rx:future": 1}
    assert rx.decode(rt, "rx", tx.encode(tt, "rx", {"epoch": 5, "messages": []}), max_epoch=5) is not None


def test_warnings_are_rate_limited_and_the_rest_counted():
    logged = []
    rx = Wire(key=KEY, sender="me", log=logged.append, warn_period=60.0)
    t = rx.topic("x")
    for _ in range(50):
        rx.decode(t, "rx", "nope")
        rx.decode(t, "detect", "{}")
    assert rx.warnings == 2 and rx.suppressed == 98 and len(logged) == 2
    assert rx.rejected == {"rx:message": 50, "detect:unsigned": 50}


def test_reject_reasons_stay_bounded():
    assert reject_reason("rx", MessageError("rx/1: messages[0].belief: must be in [0, 1]")) == "rx:messages"
    assert reject_reason("rx", MessageError("rx/1: invalid JSON: Expecting value at char 0")) == "rx:message"
    assert reject_reason("rx", MessageError("rx/1: zzz_made_up: unexpected field")) == "rx:unexpected"


@pytest.mark.ros
@given(st.text(max_size=300).filter(lambda t: "\x00" not in t))  # JSON text never holds a raw NUL
@SETTINGS
def test_cdr_is_what_rclpy_serializes(text):
    # rclpy here, not at the top, so that the rest of this file runs in the pure suite without it.
    from rclpy.serialization import serialize_message
    raw = to_cdr(text)
    assert raw == serialize_message(String(data=text))
    assert from_cdr(raw) == text


@pytest.mark.parametrize("raw, match", [
    (b"", r"bad CDR header"), (b"\x01\x01\x00\x00\x01\x00\x00\x00\x00", r"bad CDR header"),
    (b"\x00\x01\x00\x00\x09\x00\x00\x00abc\x00", r"bad string length"),
    (b"\x00\x01\x00\x00\x02\x00\x00\x00ab", r"bad string length"),
    (b"\x00\x01\x00\x00\x02\x00\x00\x00\xff\x00", r"not valid UTF-8"),
])
def test_bad_cdr_is_a_message_error(raw, match):
    with pytest.raises(MessageError, match=match):
        from_cdr(raw)


def _near(kind):
    """Objects around the schema of ``kind``: valid ones, and ones with one thing wrong."""
    base = {**PAYLOADS[kind], "schema": f"{kind}/1"}
    return garbage(kind, lambda draw: json.loads(json.dumps(base)), key=None, sender="x").map(lambda c: c[1]) \
        .map(lambda m: m if isinstance(m, bytes) else m.data)


@pytest.mark.parametrize("kind", ["belief", "rx", "detect"])
def test_canonical_body_of_any_valid_payload(kind):
    payloads = {
        "belief": st.fixed_dictionaries({"sender": st.integers(0, 2**63 - 1), "epoch": st.integers(0, 2**63 - 1),
                                         "belief": st.floats(0, 1)}),
        "rx": st.fixed_dictionaries({"epoch": st.integers(0, 10**6), "messages": st.lists(st.fixed_dictionaries(
            {"sender": st.integers(0, 10**6), "belief": st.floats(0, 1)}), max_size=12)}),
        "detect": st.fixed_dictionaries({"epoch": st.integers(0, 10**6), "detected": st.booleans()}),
    }[kind]

    @SETTINGS
    @given(payloads)
    def run(payload):
        obj = {**payload, "schema": f"{kind}/1"}
        assert fast_valid(kind, obj)
        assert canonical_body(kind, obj) == canonical_json(obj)[1:-1]

    run()


@pytest.mark.parametrize("kind", sorted(PAYLOADS))
def test_fast_check_only_passes_what_validate_returns_unchanged(kind):
    @SETTINGS
    @given(_near(kind) | JSON.map(lambda v: json.dumps(v, allow_nan=True)))
    def run(text):
        if isinstance(text, bytes):
            return
        try:
            obj = json.loads(text)
        except ValueError:
            return
        if fast_valid(kind, obj):
            assert validate(kind, obj) == obj
            assert canonical_body(kind, obj) == canonical_json(obj)[1:-1]

    run()
    assert fast_valid(kind, {**PAYLOADS[kind], "schema": f"{kind}/1"})


@pytest.mark.parametrize("signed", [False, True], ids=["plain", "signed"])
@pytest.mark.parametrize("kind", ["belief", "rx", "detect", "neighbours", "cmd"])
def test_decode_agrees_with_the_codec(kind, signed):
    """Whatever the text, a fresh Wire accepts it iff a fresh Codec does, with the same payload."""
    key = topic_key(KEY, "t") if signed else None
    base = {**PAYLOADS[kind], "schema": f"{kind}/1"}

    @SETTINGS
    @given(garbage(kind, lambda draw: json.loads(json.dumps(base)), key=key, sender="s"))
    def run(case):
        _, msg = case
        w = Wire(key=KEY if signed else None, sender="me")
        got = w.decode(w.topic("t"), kind, msg)
        try:
            text = from_cdr(msg) if isinstance(msg, bytes) else msg.data
            want = Codec(key=key, sender="me").decode(kind, text)
        except MessageError:
            want = None
        assert got == want
        assert sum(w.counters.values()) == 1

    run()


@given(st.lists(st.tuples(st.integers(0, 10**6), st.floats(0, 1)), max_size=12), st.integers(0, 2**63 - 1))
@SETTINGS
def test_the_fast_path_parses_every_belief_exactly(items, epoch):
    """orjson on the fast path reads each float back to the bit, as json does on the strict path."""
    payload = {"epoch": epoch, "messages": [{"sender": s, "belief": b} for s, b in items]}
    text = sign(topic_key(KEY, "t"), "rx", payload, sender="world_sim", epoch=epoch)
    w = Wire(key=KEY, sender="me")
    got = w.decode(w.topic("t"), "rx", to_cdr(text))
    assert w.fast == 1 and w.strict == 0
    assert got == decode("rx", encode("rx", payload))
    assert [m["belief"].hex() for m in got["messages"]] == [float(b).hex() for _, b in items]


def test_a_signed_text_whose_bytes_differ_from_what_was_signed_is_forged():
    """The fast path MACs the received bytes: one changed digit anywhere takes it to the strict path."""
    payload = {"epoch": 3, "messages": [{"sender": 1, "belief": 0.5}]}
    text = sign(topic_key(KEY, "t"), "rx", payload, sender="world_sim", epoch=3)
    w = Wire(key=KEY, sender="me")
    assert w.decode(w.topic("t"), "rx", text.replace("0.5", "0.6")) is None
    assert w.fast == 0 and w.strict == 1 and w.rejected == {"rx:forged": 1}


def test_a_future_epoch_on_the_strict_path_does_not_enter_the_replay_state():
    """A re-formatted (strict-path) signed copy from the future is refused before any replay bookkeeping."""
    tx, tt, rx, rt = _pair()
    ahead = tx.encode(tt, "rx", {"epoch": 50, "messages": []})
    assert rx.decode(rt, "rx", " " + ahead, max_epoch=5) is None  # leading space: the strict path
    assert rx.rejected == {"rx:future": 1} and rx.strict == 1
    for k in (4, 5):  # the sender's genuine messages, re-formatted too, are still accepted
        assert rx.decode(rt, "rx", " " + tx.encode(tt, "rx", {"epoch": k, "messages": []}), max_epoch=5) is not None
    assert rx.counters["accepted"] == 2 and rx.counters["rejected_replayed"] == 0


@pytest.mark.parametrize("key", [None, KEY])
def test_the_hello_says_d_bar_on_the_fast_path_as_the_codec_would(key):
    hello = {"sender": 3, "epoch": 0, "belief": 0.0, "d_bar": 7}
    w = Wire(key=key, sender="sensor_3.00000000")
    text = w.encode(w.topic("sensors/s3/tx"), "belief", hello)
    body = canonical_body("belief", {"schema": "belief/1", **hello})
    assert body == canonical_json({"schema": "belief/1", **hello})[1:-1]
    assert text.endswith(body + "}")
    reader = Wire(key=key, sender="world_sim")
    assert reader.decode(reader.topic("sensors/s3/tx"), "belief", to_cdr(text)) == {"schema": "belief/1", **hello}
    with pytest.raises(MessageError, match=r"^belief/1: d_bar: must be >= 1, got 0$"):
        w.encode(w.topic("sensors/s3/tx"), "belief", {**hello, "d_bar": 0})


@given(host=st.text(max_size=64), more=st.none() | st.lists(st.floats(0, 1), min_size=1, max_size=3))
@settings(max_examples=60, deadline=None)
def test_the_hellos_host_is_canonical_on_the_fast_path_whatever_its_text(host, more):
    hello = {"sender": 3, "epoch": 0, "belief": 0.0, "d_bar": 7, "host": host,
             **({} if more is None else {"more_beliefs": more})}
    assert canonical_body("belief", {"schema": "belief/1", **hello}) == canonical_json(
        {"schema": "belief/1", **hello})[1:-1]
    w, reader = Wire(key=KEY, sender="sensor_3.00000000"), Wire(key=KEY, sender="world_sim")
    text = w.encode(w.topic("sensors/s3/tx"), "belief", hello)
    assert reader.decode(reader.topic("sensors/s3/tx"), "belief", to_cdr(text)) == {"schema": "belief/1", **hello}


@given(messages=st.lists(st.fixed_dictionaries({"sender": st.integers(0, 10**6), "belief": st.floats(0, 1)}),
                         max_size=5), detected=st.booleans(),
       more=st.none() | st.lists(st.booleans(), min_size=1, max_size=3))
@settings(max_examples=60, deadline=None)
def test_an_rx_carrying_its_detection_is_canonical_on_the_fast_path(messages, detected, more):
    rx = {"schema": "rx/1", "epoch": 4, "messages": messages, "detected": detected,
          **({} if more is None else {"more_detected": more})}
    assert canonical_body("rx", rx) == canonical_json(rx)[1:-1]
    w, reader = Wire(key=KEY, sender="world_sim"), Wire(key=KEY, sender="sensor_3.00000000")
    text = w.encode(w.topic("sensors/s3/rx"), "rx", {k: v for k, v in rx.items() if k != "schema"})
    assert reader.decode(reader.topic("sensors/s3/rx"), "rx", to_cdr(text)) == rx


def test_a_hello_with_a_host_longer_than_64_characters_is_refused():
    w = Wire(key=None, sender="sensor_3.00000000")
    with pytest.raises(MessageError, match=r"^belief/1: host: must be at most 64 characters, got 65$"):
        w.encode(w.topic("sensors/s3/tx"), "belief", {"sender": 3, "epoch": 0, "belief": 0.0, "host": "h" * 65})


@pytest.mark.parametrize("kind", ["belief", "rx", "detect"])
def test_canonical_body_of_several_targets_payloads(kind):
    """With K > 1 targets the per-epoch kinds carry K values; their string-formatted bodies stay canonical."""
    more = st.lists(st.floats(0, 1), min_size=1, max_size=6)
    payloads = {
        "belief": st.fixed_dictionaries({"sender": st.integers(0, 10**6), "epoch": st.integers(0, 10**6),
                                         "belief": st.floats(0, 1), "more_beliefs": more}),
        "rx": st.fixed_dictionaries({"epoch": st.integers(0, 10**6), "messages": st.lists(st.fixed_dictionaries(
            {"sender": st.integers(0, 10**6), "belief": st.floats(0, 1), "more_beliefs": more}), max_size=8)}),
        "detect": st.fixed_dictionaries({"epoch": st.integers(0, 10**6), "detected": st.booleans(),
                                         "more_detected": st.lists(st.booleans(), min_size=1, max_size=6)}),
    }[kind]

    @SETTINGS
    @given(payloads)
    def run(payload):
        obj = {**payload, "schema": f"{kind}/1"}
        assert fast_valid(kind, obj) and validate(kind, obj) == obj
        assert canonical_body(kind, obj) == canonical_json(obj)[1:-1]
        text = Wire(key=SwarmKey(b"k" * 32), sender="x").encode(Wire(key=None, sender="y").topic("t"), kind, payload)
        assert decode(kind, text) == obj

    run()


def test_several_targets_fields_are_bounded_and_named():
    with pytest.raises(MessageError, match=r"belief/1: more_beliefs\[1\]: must be in \[0, 1\], got 1.5"):
        encode("belief", {"sender": 1, "epoch": 2, "belief": 0.5, "more_beliefs": [0.1, 1.5]})
    with pytest.raises(MessageError, match=r"neighbours/1: unvisited\[0\]: must be <= 63, got 64"):
        encode("neighbours", {"epoch": 1, "pose": [0.0, 0.0, 0.0], "sensors": [], "unvisited": [64]})
    with pytest.raises(MessageError, match=r"detect/1: more_detected: must have at most 63 entries, got 64"):
        encode("detect", {"epoch": 1, "detected": True, "more_detected": [False] * 64})


def test_a_node_with_its_own_topic_keys_talks_to_the_world_and_cannot_sign_for_anyone_else():
    """Least privilege: sensor 5 holds its tx, rx and detect keys only. With the world (the swarm key) its
    messages go both ways byte for byte as under the swarm key; signed with its keys on sensor 7's topics,
    or on the robot's, they are forgeries; and it cannot even open a topic it holds no key for."""
    from msgs_json import AuthError
    from msgs_json.keys import keys_for

    world = Wire(key=KEY, sender="world_sim")
    mine = keys_for(KEY, "sensor:5")
    s5 = Wire(key=mine, sender="sensor_5.abcd")
    rx = world.encode(world.topic("sensors/s5/rx"), "rx", PAYLOADS["rx"])
    assert s5.decode(s5.topic("sensors/s5/rx"), "rx", rx) == decode("rx", encode("rx", PAYLOADS["rx"]))
    tx = s5.encode(s5.topic("sensors/s5/tx"), "belief", {"sender": 5, "epoch": 7, "belief": 0.25})
    assert world.decode(world.topic("sensors/s5/tx"), "belief", tx)["belief"] == 0.25
    assert s5.report()["key_fingerprint"] == world.report()["key_fingerprint"] == KEY.fingerprint
    # A rogue with sensor 5's keys signs with them for topics that are not its own: every one a forgery.
    rogue_key = topic_key(mine, "sensors/s5/tx")
    for topic, kind in (("sensors/s7/tx", "belief"), ("robot/cmd", "cmd"), ("robot/neighbours", "neighbours"),
                        ("sensors/s7/rx", "rx"), ("sensors/s7/detect", "detect")):
        payload = {"sender": 7, "epoch": 7, "belief": 1.0} if kind == "belief" else PAYLOADS[kind]
        forged = sign(rogue_key, kind, payload, sender="sensor_7.dead", epoch=7)
        assert world.decode(world.topic(topic), kind, forged) is None, topic
    assert world.rejected == {"tx:forged": 1, "cmd:forged": 1, "neighbours:forged": 1, "rx:forged": 1,
                              "detect:forged": 1}
    with pytest.raises(AuthError, match=r"^topic keys: holds no key for topic sensors/s7/rx \(it holds the keys "
                                        r"of sensor:5\)$"):
        s5.topic("sensors/s7/rx")


@given(st.text(max_size=300).filter(lambda t: "\x00" not in t))
@SETTINGS
def test_string_bytes_is_the_cdr_string_undecoded(text):
    """The fast path reads the CDR string as bytes: exactly what from_cdr decodes."""
    assert string_bytes(to_cdr(text)) == text.encode("utf-8") == from_cdr(to_cdr(text)).encode("utf-8")


@pytest.mark.parametrize("raw, match", [
    (b"", r"bad CDR header"), (b"\x00\x01\x00\x00\x09\x00\x00\x00abc\x00", r"bad string length"),
    (b"\x00\x01\x00\x00\x01", r"bad CDR header"), (b"\x00\x01\x00\x00\x00\x00\x00\x00\x00", r"bad string length"),
    (b"\x00\x01\x00\x00\x01\x00\x00\x00a\x00\x00\x00\x00\x00", r"bad string length"),
])
def test_string_bytes_refuses_what_from_cdr_refuses(raw, match):
    with pytest.raises(MessageError, match=match):
        string_bytes(raw)
    with pytest.raises(MessageError, match=match):
        from_cdr(raw)


def _signed_by_hand(body: str, epoch: int = 7, nonce: str = "ab", sender: str = "s") -> str:
    """A text a key holder MACs as the fast path checks it (the text less its mac field), however odd its body."""
    unsigned = f'{{"auth":{{"epoch":{epoch},"nonce":"{nonce}","sender":"{sender}"}},{body}}}'
    mac = topic_key(KEY, "t").mac(unsigned.encode("ascii"))
    return f'{{"auth":{{"epoch":{epoch},"mac":"{mac}","nonce":"{nonce}","sender":"{sender}"}},{body}}}'


def test_a_second_auth_key_is_judged_by_the_strict_path():
    """The parser keeps the last of two "auth" keys: such a text never passes the fast path, however signed."""
    body = ('"auth":{"epoch":9,"mac":"' + "0" * 64 + '","nonce":"ff","sender":"z"},'
            '"belief":0.5,"epoch":7,"schema":"belief/1","sender":3')
    text = _signed_by_hand(body)
    w = Wire(key=KEY, sender="me")
    assert w.decode(w.topic("t"), "belief", to_cdr(text)) is None
    assert w.fast == 0 and w.strict == 1 and w.rejected == {"tx:message": 1}
    with pytest.raises(MessageError, match="duplicate key"):
        Codec(key=topic_key(KEY, "t"), sender="me").decode("belief", text)


def test_a_string_auth_in_the_payload_gives_the_same_payload_by_the_strict_path():
    payload = {"epoch": 7, "state": "navigating", "waypoint_belief": 0.5, "waypoint": None, "message": "auth"}
    text = sign(topic_key(KEY, "t"), "status", payload, sender="s", epoch=7)
    w = Wire(key=KEY, sender="me")
    assert w.decode(w.topic("t"), "status", to_cdr(text)) == decode("status", encode("status", payload))
    assert w.fast == 0 and w.strict == 1
    assert w.decode(w.topic("t"), "status", to_cdr(text)) is None  # and the copy is a replay all the same
    assert w.rejected == {"status:replayed": 1}


@pytest.mark.parametrize("kind", ["belief", "rx", "detect"])
def test_the_fast_path_gives_the_same_for_bytes_a_string_and_its_text(kind):
    text = sign(topic_key(KEY, "t"), kind, PAYLOADS[kind], sender="someone", epoch=7)
    got = []
    for msg in (to_cdr(text), String(data=text), text):
        w = Wire(key=KEY, sender="me")
        got.append(w.decode(w.topic("t"), kind, msg))
        assert (w.fast, w.strict) == (1, 0)
    assert got[0] == got[1] == got[2] == decode(kind, encode(kind, PAYLOADS[kind]))
