"""The sensor_agent node over real DDS: rx + detect in, tx out, equal to SensorBelief."""

import json
import os
import re
import socket

import pytest
from numpy.testing import assert_allclose
from std_msgs.msg import String

from msgs_json import decode, encode
from msgs_json.ros import SENSOR_QOS
from msgs_json.topics import sensor_topic
from sensor_agent.agent import SensorBelief
from sensor_agent.insider import insider_claim
from sensor_agent.node import SensorAgentNode, host_tag, node_from_parameters
from tests.ros_support import Inbox, Ros, fresh_domain_id, ros  # noqa: F401 (fixture)

# Every test here runs real DDS (rclpy nodes on loopback).
pytestmark = pytest.mark.ros


def _rig(ros, sensor_id=3, **kw):
    agent = SensorBelief(sensor_id, theta=0.1, d_bar=4)
    node = ros.add(SensorAgentNode(agent=agent, context=ros.context, parameter_services=False, **kw))
    peer = ros.node("peer")
    rx = peer.create_publisher(String, sensor_topic(sensor_id, "rx"), SENSOR_QOS)
    det = peer.create_publisher(String, sensor_topic(sensor_id, "detect"), SENSOR_QOS)
    tx = Inbox(ros, peer, sensor_topic(sensor_id, "tx"), SENSOR_QOS)
    assert ros.spin_until(lambda: rx.get_subscription_count() and det.get_subscription_count() and tx.items)
    return node, rx, det, tx


def _send(pub, kind, payload):
    pub.publish(String(data=encode(kind, payload)))


def _epochs(tx):
    return [decode("belief", t) for t in tx.items]


def test_epoch_zero_tx_then_steps_equal_sensor_belief(ros):
    node, rx, det, tx = _rig(ros)
    first = decode("belief", tx.items[0])
    # The hello's d_bar and process (the same for every node of this process).
    assert first == {"schema": "belief/1", "sender": 3, "epoch": 0, "belief": 0.0, "d_bar": 4, "host": host_tag()}
    assert re.fullmatch(rf"{re.escape(socket.gethostname())}/{os.getpid()}-[0-9a-f]{{4}}", host_tag())
    twin = SensorBelief(3, theta=0.1, d_bar=4)
    inputs = [(True, {1: 0.0, 5: 0.0}), (False, {1: 0.3, 5: 0.05, 7: 0.2}), (True, {})]
    for k, (detected, received) in enumerate(inputs, start=1):
        want = twin.step(detected, received)
        # detect before rx on purpose: the node waits for both.
        _send(det, "detect", {"epoch": k, "detected": detected})
        _send(rx, "rx", {"epoch": k, "messages": [{"sender": s, "belief": b} for s, b in received.items()]})
        assert ros.spin_until(lambda: any(m["epoch"] == k for m in _epochs(tx)))
        got = [m for m in _epochs(tx) if m["epoch"] == k][0]["belief"]
        assert got == want  # bit for bit, through JSON
    assert node.agent.belief == twin.belief
    assert node.last_epoch == 3
    assert all("d_bar" not in m and "host" not in m for m in _epochs(tx) if m["epoch"] > 0)  # only the hello


def test_k_channels_step_k_sensor_beliefs_and_say_all_of_them(ros):
    node, rx, det, tx = _rig(ros, channels=3)
    assert decode("belief", tx.items[0])["more_beliefs"] == [0.0, 0.0]
    twins = [SensorBelief(3, theta=0.1, d_bar=4) for _ in range(3)]
    inputs = [((True, False, True), {1: (0.0, 0.2, 0.1)}), ((False, True, False), {1: (0.3, 0.0, 0.5), 7: (0.2, 0.1, 0.0)})]
    for k, (chis, received) in enumerate(inputs, start=1):
        want = [tw.step(chis[c], {s: b[c] for s, b in received.items()}) for c, tw in enumerate(twins)]
        _send(det, "detect", {"epoch": k, "detected": chis[0], "more_detected": list(chis[1:])})
        _send(rx, "rx", {"epoch": k, "messages": [{"sender": s, "belief": b[0], "more_beliefs": list(b[1:])}
                                                  for s, b in received.items()]})
        assert ros.spin_until(lambda: any(m["epoch"] == k for m in _epochs(tx)))
        got = [m for m in _epochs(tx) if m["epoch"] == k][0]
        assert [got["belief"], *got["more_beliefs"]] == want  # each channel bit for bit its own SensorBelief
    # An epoch whose messages lack a channel is dropped and counted; the sensor does not step.
    _send(det, "detect", {"epoch": 3, "detected": True})
    _send(rx, "rx", {"epoch": 3, "messages": []})
    assert ros.spin_until(lambda: node.rejected["detect:channels"] == 1)
    assert node.last_epoch == 2


def test_duplicates_resend_and_stale_epochs_drop(ros):
    node, rx, det, tx = _rig(ros)
    _send(det, "detect", {"epoch": 1, "detected": True})
    _send(rx, "rx", {"epoch": 1, "messages": []})
    assert ros.spin_until(lambda: any(m["epoch"] == 1 for m in _epochs(tx)))
    belief = node.agent.belief
    n = len(tx.items)
    _send(rx, "rx", {"epoch": 1, "messages": [{"sender": 1, "belief": 0.9}]})  # a repeat: re-send, no step
    assert ros.spin_until(lambda: len(tx.items) > n)
    assert decode("belief", tx.items[-1])["belief"] == belief
    assert node.duplicates == 1 and node.agent.belief == belief and node.agent.epoch == 1
    _send(det, "detect", {"epoch": 3, "detected": False})
    _send(rx, "rx", {"epoch": 3, "messages": []})  # epoch 2 never came: the node skips to 3
    assert ros.spin_until(lambda: node.last_epoch == 3)
    _send(rx, "rx", {"epoch": 2, "messages": []})
    assert ros.spin_until(lambda: node.stale == 1)
    assert node.last_epoch == 3 and node.agent.epoch == 2


@pytest.mark.parametrize("topic, text, reason", [
    ("rx", "not json", "rx:message"),
    ("rx", json.dumps({"schema": "rx/1", "epoch": 1, "messages": [{"sender": 1, "belief": 1.5}]}), "rx:messages"),
    ("rx", json.dumps({"schema": "detect/1", "epoch": 1, "detected": True}), "rx:schema"),
    ("detect", json.dumps({"schema": "detect/1", "epoch": 1, "detected": 1}), "detect:detected"),
    ("detect", json.dumps({"schema": "detect/1", "epoch": -1, "detected": True}), "detect:epoch"),
    ("detect", '{"schema": "detect/1", "epoch": 1, "detected": true, "detected": false}', "detect:message"),
])
def test_malformed_messages_are_counted_and_change_nothing(ros, topic, text, reason):
    node, rx, det, tx = _rig(ros)
    pub = rx if topic == "rx" else det
    pub.publish(String(data=text))
    assert ros.spin_until(lambda: sum(node.rejected.values()) == 1)
    assert node.rejected[reason] == 1, dict(node.rejected)
    assert node.agent.belief == 0.0 and node.last_epoch == 0
    # Still alive: a good epoch steps as usual.
    _send(det, "detect", {"epoch": 1, "detected": True})
    _send(rx, "rx", {"epoch": 1, "messages": []})
    assert ros.spin_until(lambda: node.last_epoch == 1)
    assert_allclose(node.agent.belief, 0.1)


def test_insider_always_claims_its_belief(ros):
    node, rx, det, tx = _rig(ros, insider_belief=1.0)
    assert decode("belief", tx.items[0])["belief"] == 1.0
    _send(det, "detect", {"epoch": 1, "detected": False})
    _send(rx, "rx", {"epoch": 1, "messages": []})
    assert ros.spin_until(lambda: any(m["epoch"] == 1 for m in _epochs(tx)))
    assert [m["belief"] for m in _epochs(tx) if m["epoch"] == 1] == [1.0]


def test_a_ramping_insider_claims_what_insider_claim_says_from_its_rx(ros):
    node, rx, det, tx = _rig(ros, insider_belief=1.0, insider_mode="ramp")
    assert decode("belief", tx.items[0])["belief"] == 0.0  # a careful liar starts where everyone does
    want = 0.0
    for epoch, heard in ((1, 0.0), (2, 0.05), (3, 0.3)):
        _send(det, "detect", {"epoch": epoch, "detected": False})
        _send(rx, "rx", {"epoch": epoch, "messages": [{"sender": 1, "belief": heard}]})
        assert ros.spin_until(lambda: any(m["epoch"] == epoch for m in _epochs(tx)))
        want = insider_claim("ramp", epoch=epoch, previous=want, heard_max=heard, claim=1.0, theta=0.1, d_bar=4)
        assert [m["belief"] for m in _epochs(tx) if m["epoch"] == epoch] == [want]
    assert 0.0 < want < 1.0


def test_a_bad_insider_mode_is_a_one_line_error(ros):
    with pytest.raises(ValueError, match="insider_mode: must be one of constant, ramp, collude, got 'loud'"):
        SensorAgentNode(agent=SensorBelief(2, theta=0.1, d_bar=4), context=ros.context, parameter_services=False,
                        insider_belief=1.0, insider_mode="loud")


def test_agent_from_parameters():
    r = Ros(fresh_domain_id(), args=["--ros-args", "-p", "sensor_id:=7", "-p", "d_bar:=5", "-p", "theta:=0.05",
                                     "-p", "gossip:=unbiased", "-p", "robust:=true", "-p", "trust:=heard"])
    try:
        node = r.add(SensorAgentNode(context=r.context))
        a = node.agent
        assert (a.sensor_id, a.d_bar, a.theta, a.gossip, a.weighting) == (7, 5, 0.05, "unbiased", "beta")
        assert a.robust and a.trust_rule.name == "heard"
        assert node.get_name() == "sensor_agent"
    finally:
        r.close()


def test_a_bad_trust_parameter_is_a_one_line_error():
    r = Ros(fresh_domain_id(), args=["--ros-args", "-p", "sensor_id:=7", "-p", "d_bar:=5", "-p", "trust:=strict"])
    try:
        with pytest.raises(ValueError, match="trust: must be one of second_source, heard, capped, got 'strict'"):
            SensorAgentNode(context=r.context)
    finally:
        r.close()


@pytest.mark.parametrize("extra, name, d_bar, gossip", [
    ([], "sensor_3", 5, "unbiased"),
    (["-r", "__node:=my_sensor"], "my_sensor", 7, "biased"),  # renamed: the sensor_agent section is not its own
])
def test_a_sensor_on_its_own_is_named_after_its_id_unless_remapped(tmp_path, extra, name, d_bar, gossip):
    params = tmp_path / "swarm.yaml"
    params.write_text("/**:\n  ros__parameters:\n    theta: 0.05\n    d_bar: 7\n"
                      "sensor_agent:\n  ros__parameters:\n    gossip: unbiased\n    d_bar: 5\n"
                      "world_sim:\n  ros__parameters:\n    n_sensors: 9\n")
    r = Ros(fresh_domain_id(), args=["--ros-args", "--params-file", str(params), "-p", "sensor_id:=3", *extra])
    try:
        node = r.add(node_from_parameters(r.context))
        a = node.agent
        assert node.get_name() == name
        # Its own section and /**, later winning, as rcl reads them for the name it was started as.
        assert (a.sensor_id, a.theta, a.d_bar, a.gossip) == (3, 0.05, d_bar, gossip)
        assert node.get_parameter("d_bar").value == d_bar
    finally:
        r.close()


def test_a_sensor_id_that_names_no_node_is_refused():
    r = Ros(fresh_domain_id(), args=["--ros-args", "-p", "sensor_id:=-1", "-p", "d_bar:=5"])
    try:
        with pytest.raises(ValueError, match=r"^sensor_id: must be an integer >= 0, got -1$"):
            node_from_parameters(r.context)
    finally:
        r.close()


def test_d_bar_parameter_is_required(ros):
    with pytest.raises(ValueError, match=r"d_bar: parameter must be set"):
        SensorAgentNode(context=ros.context)


# ---------------------------------------------------------------------------- authentication and fuzzing
import time  # noqa: E402

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from msgs_json import SwarmKey  # noqa: E402
from msgs_json.cdr import to_cdr  # noqa: E402
from msgs_json.wire import Wire, topic_key  # noqa: E402
from tests.ros_support import FUZZ, feed, garbage, sign_raw  # noqa: E402

KEY = SwarmKey(bytes(range(32)))
FUZZ_SETTINGS = settings(max_examples=250, deadline=None, derandomize=True, database=None,
                         suppress_health_check=list(HealthCheck))


def _callbacks(node):
    return {s.topic_name.rsplit("/", 1)[-1]: s.callback for s in node.subscriptions}


def _state(node):
    return (node.agent.belief, node.agent.epoch, node.last_epoch, node.stopped,
            repr(sorted(node.protocol.pending.items())))


def _handled(node):
    return sum(node.rejected.values()) + node.stale + node.duplicates


def _stepped_sensor(ros, key, epochs=3):
    """Sensor 3 after ``epochs`` good epochs fed straight into its callbacks."""
    node = ros.add(SensorAgentNode(agent=SensorBelief(3, theta=0.1, d_bar=4), context=ros.context,
                                   parameter_services=False, key=key))
    world = Wire(key=key, sender="world_sim")
    cb = _callbacks(node)
    for k in range(1, epochs + 1):
        cb["detect"](to_cdr(world.encode(world.topic(sensor_topic(3, "detect")), "detect",
                                          {"epoch": k, "detected": k % 2 == 1})))
        cb["rx"](to_cdr(world.encode(world.topic(sensor_topic(3, "rx")), "rx",
                                     {"epoch": k, "messages": [{"sender": 1, "belief": 0.3 * k / epochs}]})))
    assert node.last_epoch == epochs and sum(node.rejected.values()) == 0
    return node, world, cb


def _rx_base(draw):
    msgs = draw(st.lists(st.fixed_dictionaries({"sender": st.integers(0, 50), "belief": st.floats(0, 1)}), max_size=6))
    return {"schema": "rx/1", "epoch": draw(st.integers(1, 3)), "messages": msgs}


def _detect_base(draw):
    return {"schema": "detect/1", "epoch": draw(st.integers(1, 3)), "detected": draw(st.booleans())}


@pytest.mark.parametrize("auth", [False, True], ids=["plain", "signed"])
def test_fuzzed_rx_and_detect_never_crash_nor_change_the_sensor(ros, auth, capfd):
    node, _, cb = _stepped_sensor(ros, KEY if auth else None)
    state = _state(node)
    before_cases, before_crashes = FUZZ["cases"], FUZZ["crashes"]
    t0 = time.monotonic()
    for leaf, base in (("rx", _rx_base), ("detect", _detect_base)):
        tk = topic_key(KEY, sensor_topic(3, leaf)) if auth else None

        @FUZZ_SETTINGS
        @given(garbage(leaf, base, key=tk, sender="world_sim"))
        def run(case):
            label, msg = case
            handled = _handled(node)
            assert not feed(cb[leaf], msg), label
            assert _handled(node) == handled + 1, (label, msg)  # rejected, stale or a duplicate: counted once
            assert _state(node) == state, label

        run()
    elapsed = time.monotonic() - t0
    cases = FUZZ["cases"] - before_cases
    # At most one warning per message kind per warn_period; hundreds of rejections were counted.
    assert node.wire.warnings <= 2 * (1 + elapsed / node.wire.warn_period)
    assert node.wire.warnings + node.wire.suppressed == sum(node.rejected.values()) > 100
    assert FUZZ["crashes"] == before_crashes == 0
    with capfd.disabled():
        print(f"\nfuzz sensor_agent ({'signed' if auth else 'plain'}): {cases} cases, "
              f"{FUZZ['crashes'] - before_crashes} crashes, {node.wire.warnings} warnings logged, "
              f"rejected {dict(node.rejected)}, stale {node.stale}, duplicates {node.duplicates}")


def test_signed_sensor_rejects_unsigned_forged_replayed_and_cross_topic(ros):
    node, world, cb = _stepped_sensor(ros, KEY)
    rx4 = world.encode(world.topic(sensor_topic(3, "rx")), "rx", {"epoch": 4, "messages": []})
    plain = encode("rx", {"epoch": 4, "messages": [{"sender": 1, "belief": 1.0}]})
    forged = json.loads(rx4)
    forged["messages"] = [{"sender": 1, "belief": 1.0}]  # the old MAC no longer fits
    for_s5 = world.encode(world.topic(sensor_topic(5, "rx")), "rx", {"epoch": 4, "messages": []})
    other_key = sign_raw(SwarmKey(b"\x01" * 32), {"schema": "rx/1", "epoch": 4, "messages": []},
                         sender="world_sim", epoch=4)
    state = _state(node)
    for text in (plain, json.dumps(forged, sort_keys=True, separators=(",", ":")), for_s5, other_key):
        cb["rx"](String(data=text))
    assert dict(node.rejected) == {"rx:unsigned": 1, "rx:forged": 3} and _state(node) == state
    cb["rx"](String(data=rx4))  # the genuine one
    for copy in (rx4, json.dumps(json.loads(rx4), indent=1)):  # verbatim and re-formatted replays
        cb["rx"](String(data=copy))
    assert node.rejected["rx:replayed"] == 2 and node.wire.counters["accepted"] == 7
    cb["detect"](to_cdr(world.encode(world.topic(sensor_topic(3, "detect")), "detect", {"epoch": 4, "detected": True})))
    assert node.last_epoch == 4  # the replays did not stop the genuine epoch


def test_garbage_over_dds_is_counted_and_changes_nothing(ros):
    node, rx, det, tx = _rig(ros)
    state = _state(node)
    batch = ["", "{", "[1,2]", '{"schema":"rx/1"}', json.dumps({"schema": "rx/1", "epoch": 0, "messages": []}),
             json.dumps({"schema": "rx/2", "epoch": 9, "messages": []}), '{"schema":"rx/1","epoch":9,"messages":NaN}',
             "x" * 2_000_000]
    for text in batch:
        rx.publish(String(data=text))
        det.publish(String(data=text.replace("rx/", "detect/")))
    rx.publish(b"\x00\x01\x00\x00\xff\xff\xff\xffjunk")  # a sample that is not even a String
    assert ros.spin_until(lambda: _handled(node) == 2 * len(batch) + 1, timeout=10), (dict(node.rejected), node.stale)
    assert _state(node) == state
