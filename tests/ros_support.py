"""Helpers for the ROS tests: an isolated DDS domain per test and a Context per test.

Real DDS on loopback. Each test gets its own ROS domain id (100-199, from the pid and a counter), so
test runs in parallel and other ROS systems on the machine do not hear each other.
"""

from __future__ import annotations

import itertools
import os
import time
from typing import Any, Callable

import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

_counter = itertools.count()


def fresh_domain_id() -> int:
    """A ROS domain id in [100, 199] not used earlier by this test process."""
    return 100 + (os.getpid() * 13 + next(_counter)) % 100


class Ros:
    """A Context on a fresh domain with an EventsExecutor; :meth:`spin_until` drives it."""

    def __init__(self, domain_id: int, args: list[str] | None = None) -> None:
        self.domain_id = domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, args=args or [],
                   signal_handler_options=SignalHandlerOptions.NO)
        self.executor = EventsExecutor(context=self.context)
        self.nodes: list[Any] = []

    def add(self, node: Any) -> Any:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str) -> Any:
        """A bare helper node in this context."""
        return self.add(rclpy.create_node(name, context=self.context, start_parameter_services=False))

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``predicate()`` is true; False on timeout."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        for node in self.nodes:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - already destroyed with its context
                pass
        if self.context.ok():
            rclpy.shutdown(context=self.context)


@pytest.fixture
def ros():
    """A :class:`Ros` on its own domain, shut down after the test."""
    r = Ros(fresh_domain_id())
    yield r
    r.close()


class Inbox:
    """Collects the String messages of a topic (their ``data``)."""

    def __init__(self, ros: Ros, node: Any, topic: str, qos: Any, msg_type: Any = None) -> None:
        from std_msgs.msg import String

        self.items: list[Any] = []
        msg_type = String if msg_type is None else msg_type
        self.sub = node.create_subscription(msg_type, topic, self._on, qos)

    def _on(self, msg: Any) -> None:
        self.items.append(msg.data if hasattr(msg, "data") and isinstance(msg.data, str) else msg)


# ----------------------------------------------------------------------------
# Garbage for the subscribers (hypothesis strategies), and what a fuzz run counts.
import copy  # noqa: E402
import json  # noqa: E402
import secrets as _secrets  # noqa: E402

from hypothesis import strategies as st  # noqa: E402

from msgs_json import MAX_MESSAGE_BYTES, SwarmKey, canonical_json, schema_id  # noqa: E402

#: Fuzz cases run and exceptions that escaped a callback, summed over the session's fuzz tests.
FUZZ = {"cases": 0, "crashes": 0}
#: A key nobody in the swarm holds.
WRONG_KEY = SwarmKey(b"\x5a" * 32)

JSON = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-2**70, max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12)
_BAD_EPOCHS = st.sampled_from([-1, -2**63, 2**63, 2**64, 1.5, 3.0, "3", True, False, None, [], {}])
_BAD_NUMBERS = st.sampled_from([float("nan"), float("inf"), -float("inf"), -0.1, 1.5, 2, -1, 1e308, True, "0.5",
                                None, [0.5]])


def sign_raw(key: SwarmKey, obj: dict, *, sender: str, epoch: Any, nonce: str | None = None,
             mac: str | None = None) -> str:
    """``obj`` with an ``auth`` block whose MAC is right for ``key`` (whatever the payload), or ``mac``."""
    o = dict(obj)
    o["auth"] = {"sender": sender, "epoch": epoch, "nonce": nonce or _secrets.token_hex(16)}
    try:
        o["auth"]["mac"] = mac or key.mac(canonical_json(o).encode("ascii"))
        return canonical_json(o)
    except (ValueError, TypeError):  # NaN or infinity: no canonical form, so no real MAC either
        o["auth"]["mac"] = mac or _secrets.token_hex(32)
        return json.dumps(o, allow_nan=True)


@st.composite
def _mutated(draw: Any, obj: dict) -> dict:
    obj = copy.deepcopy(obj)
    kind = obj["schema"].split("/")[0]
    fields = [k for k in obj if k not in ("schema", "epoch")]
    op = draw(st.sampled_from(["schema", "drop", "extra", "field", "epoch", "nested", "number"]))
    if op == "schema":
        bad = draw(st.sampled_from([None, 1, "", f"{kind}/2", f"{kind}/0", f"{kind}/1 ", "rx/1" if kind != "rx"
                                    else "detect/1", "DROP"]))
        if bad == "DROP":
            del obj["schema"]
        else:
            obj["schema"] = bad
    elif op == "drop":
        del obj[draw(st.sampled_from(sorted(obj)))]
    elif op == "extra":
        obj[draw(st.sampled_from(["extra", "auth", "Schema", "epoch2"]))] = draw(JSON)
    elif op == "field" and fields:
        obj[draw(st.sampled_from(fields))] = draw(JSON)
    elif op == "epoch":
        obj["epoch"] = draw(_BAD_EPOCHS)
    else:
        # Inside lists: an element's field, or a number, goes wrong.
        lists = [k for k in fields if isinstance(obj[k], list) and obj[k]]
        nums = [k for k in fields if isinstance(obj[k], float)]
        if lists and (op == "nested" or not nums):
            k = draw(st.sampled_from(lists))
            i = draw(st.integers(0, len(obj[k]) - 1))
            item = obj[k][i]
            if isinstance(item, dict):
                f = draw(st.sampled_from(sorted(item)))
                item[f] = draw(_BAD_NUMBERS | JSON)
            elif isinstance(item, list):
                item[draw(st.integers(0, len(item) - 1))] = draw(_BAD_NUMBERS)
            else:
                obj[k][i] = draw(_BAD_NUMBERS | JSON)
        elif nums:
            obj[draw(st.sampled_from(nums))] = draw(_BAD_NUMBERS)
        else:
            obj["schema"] = None
    return obj


_OVERSIZED: dict[str, str] = {}


def _oversized(kind: str) -> str:
    if kind not in _OVERSIZED:
        _OVERSIZED[kind] = json.dumps({"schema": schema_id(kind), "epoch": 1, "pad": "x" * (MAX_MESSAGE_BYTES + 10)})
    return _OVERSIZED[kind]


@st.composite
def garbage(draw: Any, kind: str, base: Any, *, key: SwarmKey | None, sender: str) -> tuple[str, Any]:
    """(label, msg): what a subscription of a ``kind`` topic might be handed that it must not act on.

    ``base`` draws a *valid* payload (with ``schema``) of an epoch the node must ignore (stale, repeated
    or from the future); ``key`` is the topic key (None: plain topics); ``sender`` the name the real
    sender signs with. ``msg`` is serialized bytes (a raw subscription's sample) or a std_msgs/String.
    """
    from std_msgs.msg import String

    from msgs_json.cdr import to_cdr

    case = draw(st.sampled_from(["text", "bytes", "cdr-garbage", "json", "oversized", "mutated", "mutated",
                                 "mutated", "wrong-epoch"]))
    if case == "bytes":
        return case, draw(st.binary(max_size=64))
    if case == "cdr-garbage":
        # A serialized String with a lying length, a missing terminator or bad UTF-8.
        body = draw(st.binary(min_size=0, max_size=24))
        n = draw(st.integers(0, 40))
        return case, b"\x00\x01\x00\x00" + n.to_bytes(4, "little") + body
    if case == "text":
        text = draw(st.text(max_size=200))
    elif case == "json":
        text = json.dumps(draw(JSON), allow_nan=True)
    elif case == "oversized":
        text = _oversized(kind)
    else:
        obj = base(draw)
        epoch = obj["epoch"]
        if case == "mutated":
            obj = draw(_mutated(obj))
        mode = draw(st.sampled_from(["unsigned", "forged", "wrong-key", "signed", "signed"])) if key else "plain"
        case = f"{case}:{mode}"
        if mode in ("plain", "unsigned"):
            text = json.dumps(obj, allow_nan=True, sort_keys=draw(st.booleans()))
        elif mode == "forged":
            text = sign_raw(key, obj, sender=sender, epoch=epoch, mac=_secrets.token_hex(32))
        elif mode == "wrong-key":
            text = sign_raw(WRONG_KEY, obj, sender=sender, epoch=epoch)
        else:
            text = sign_raw(key, obj, sender=sender, epoch=epoch)
    return case, (to_cdr(text) if draw(st.booleans()) else String(data=text))


def feed(callback: Callable[[Any], None], msg: Any) -> bool:
    """Hand ``msg`` to a subscription callback; True if an exception escaped (a crash), counted in FUZZ."""
    FUZZ["cases"] += 1
    try:
        callback(msg)
    except Exception:  # noqa: BLE001 - counting crashes is the point
        FUZZ["crashes"] += 1
        return True
    return False


# ----------------------------------------------------------------------------
# A rogue node without the key: python -m tests.ros_support --domain D --sensors N
def rogue_main(argv: list[str] | None = None) -> int:
    """Publish belief 1.0 everywhere (unsigned and with made-up MACs), detect true, fake cmd and neighbours,
    and replay every genuine signed message it overhears, until the world announces the end of the mission;
    then print what it sent as JSON and exit. Counts with the prefix ``mission_`` are of what it sent once
    the world's first epoch was out (every receiver alive by then)."""
    import argparse
    import collections
    import signal
    import sys

    from std_msgs.msg import String

    from msgs_json.cdr import from_cdr
    from msgs_json.ros import LATCHED_QOS, SENSOR_QOS, spin_until
    from msgs_json.topics import sensor_topic

    p = argparse.ArgumentParser()
    p.add_argument("--domain", type=int, required=True)
    p.add_argument("--sensors", type=int, required=True)
    p.add_argument("--period", type=float, default=0.2)
    p.add_argument("--seconds", type=float, default=120.0)
    args = p.parse_args(argv)
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, f: stop.append(s))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=args.domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("rogue", context=ctx, start_parameter_services=False, enable_rosout=False)
    n = args.sensors
    pubs: dict[str, Any] = {}
    for i in range(n):
        for leaf in ("tx", "rx", "detect"):
            pubs[sensor_topic(i, leaf)] = node.create_publisher(String, sensor_topic(i, leaf), SENSOR_QOS)
    for topic in ("robot/cmd", "robot/neighbours"):
        pubs[topic] = node.create_publisher(String, topic, LATCHED_QOS)
    sent: collections.Counter[str] = collections.Counter()
    epoch = [0]
    running = [False]  # the world's epochs are coming
    heard: collections.deque = collections.deque(maxlen=4 * n)
    replayed: set[bytes] = set()

    def overhear(topic: str) -> Callable[[bytes], None]:
        def cb(raw: bytes) -> None:
            try:
                obj = json.loads(from_cdr(raw))
            except (ValueError, TypeError):
                return
            auth = obj.get("auth") if isinstance(obj, dict) else None
            # Only genuine signed traffic; not its own forgeries (nonce "dead...") nor its own replays.
            if isinstance(auth, dict) and not str(auth.get("nonce", "")).startswith("dead") and raw not in replayed:
                heard.append((time.monotonic(), topic, raw))
        return cb

    for topic in pubs:
        qos = LATCHED_QOS if topic.startswith("robot/") else SENSOR_QOS
        node.create_subscription(String, topic, overhear(topic), qos, raw=True)

    def on_epoch(msg: Any) -> None:
        try:
            m = json.loads(msg.data)
            epoch[0] = int(m["epoch"])
        except (ValueError, KeyError, TypeError):
            return
        running[0] = not m.get("done")
        if m.get("done"):
            stop.append(0)

    node.create_subscription(String, "world/epoch", on_epoch, LATCHED_QOS)

    rounds = [0]

    def send(topic: str, obj: dict, sender: str, what: str) -> None:
        forged = {**obj, "auth": {"sender": sender, "epoch": obj["epoch"], "nonce": "dead" + _secrets.token_hex(6),
                                  "mac": _secrets.token_hex(32)}}
        # A latched topic's reader keeps one sample: back to back, the second would replace the first.
        kinds = (("unsigned", obj), ("forged", forged)) if not topic.startswith("robot/") else \
            ((("unsigned", obj), ("forged", forged))[rounds[0] % 2],)
        for label, o in kinds:
            pubs[topic].publish(String(data=json.dumps(o)))
            for prefix in ("", "mission_") if running[0] else ("",):
                sent[f"{prefix}{label}_{what}"] += 1

    matched = [False]

    def attack() -> None:
        # Its own overhearing subscription counts one; the real subscriber makes two.
        rounds[0] += 1
        if not matched[0] and all(p.get_subscription_count() >= 2 for p in pubs.values()):
            matched[0] = True
            print("matched", flush=True)  # every topic it attacks has its real subscriber by now
        k = epoch[0]
        for i in range(n):
            send(sensor_topic(i, "tx"), {"schema": "belief/1", "sender": i, "epoch": k + 1, "belief": 1.0},
                 f"sensor_{i}", "tx")
            send(sensor_topic(i, "rx"), {"schema": "rx/1", "epoch": k + 1, "messages": [
                {"sender": j, "belief": 1.0} for j in range(n) if j != i][:6]}, "world_sim", "rx")
            send(sensor_topic(i, "detect"), {"schema": "detect/1", "epoch": k + 1, "detected": True},
                 "world_sim", "detect")
        send("robot/cmd", {"schema": "cmd/1", "epoch": k, "plan_id": 99, "controls": [[10.0, 0.5, 5.0]],
                           "waypoint": [0.0, 0.0], "waypoint_belief": 1.0, "plan_exact": True},
             "robot_navigator", "cmd")
        send("robot/neighbours", {"schema": "neighbours/1", "epoch": k, "pose": [0.0, 0.0, 0.0],
                                  "sensors": [{"rel": [10.0, 0.0], "belief": 1.0}]}, "world_sim", "neighbours")
        now = time.monotonic()
        while heard and now - heard[0][0] > 0.3:  # replay what it heard a moment ago, once each
            _, topic, raw = heard.popleft()
            replayed.add(raw)
            pubs[topic].publish(raw)
            for prefix in ("", "mission_") if running[0] else ("",):
                sent[prefix + "replayed_" + topic.rsplit("/", 1)[-1]] += 1

    node.create_timer(args.period, attack)
    executor = EventsExecutor(context=ctx)
    executor.add_node(node)
    print("ready", flush=True)
    end = time.monotonic() + args.seconds
    spin_until(executor, context=ctx, stop=lambda: bool(stop) or time.monotonic() > end)
    print(json.dumps(dict(sent)), flush=True)
    rclpy.shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(rogue_main())
