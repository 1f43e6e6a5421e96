"""Helpers for the ROS tests: an isolated DDS domain per test and a Context per test (imports rclpy).

Real DDS on loopback. Each test gets its own ROS domain id (100-199, from the pid and a counter), so
test runs in parallel and other ROS systems on the machine do not hear each other.
"""

from __future__ import annotations

import json
import secrets as _secrets
import time
from typing import Any, Callable

import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

from msgs_json.ros import PrivateRos

# The pure helpers, re-exported for the ROS tests that import them from here.
from tests.support import FUZZ, JSON, QUICK, WRONG_KEY, feed, fresh_domain_id, garbage, sign_raw  # noqa: F401


class Ros(PrivateRos):
    """A :class:`msgs_json.ros.PrivateRos` for tests: helper nodes and spinning for a while."""

    def node(self, name: str) -> Any:
        """A bare helper node in this context."""
        return self.add(rclpy.create_node(name, context=self.context, start_parameter_services=False))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)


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


def start_worker(ids: str, domain: int, *extra: str) -> Any:
    """``swarmnav worker --ids IDS --domain-id DOMAIN [extra]`` started by hand, as on a remote host (this tree
    on its PYTHONPATH, no ROS_DOMAIN_ID of whoever runs the tests); stdout and stderr piped, as text."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    env.pop("ROS_DOMAIN_ID", None)
    return subprocess.Popen([sys.executable, "-m", "swarmnav.cli", "worker", "--ids", ids, "--domain-id",
                             str(domain), *extra], cwd=root, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def launch_beside_run(scenario: Any, tmp_path: Any, **options: Any) -> tuple[dict, dict]:
    """``run_mission`` of ``scenario`` (trace ref.jsonl) and its ``launch --lockstep`` in two worker processes
    on a fresh domain (results.json, trace ros.jsonl), with extra ``LaunchOptions`` fields in ``options``."""
    from world_sim.mission.runner import run_mission
    from swarmnav.launch.launcher import LaunchOptions, launch

    ref = run_mission(scenario, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(scenario, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id(), **options),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    return ref, got


def assert_same_mission(ref: dict, got: dict, tmp_path: Any, keys: tuple[str, ...]) -> None:
    """The launch's results (returned and on disk) equal ``run_mission``'s under ``keys``, and the traces are
    equal line for line (as :func:`launch_beside_run` wrote them)."""
    from world_sim.mission.results import read_trace

    on_disk = json.loads((tmp_path / "results.json").read_text())
    for key in keys:
        assert got[key] == ref[key], key
        assert on_disk[key] == json.loads(json.dumps(ref[key])), key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")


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

    from std_msgs.msg import String

    from msgs_json.ros import SENSOR_QOS, spin_until
    from msgs_json.topics import sensor_topic
    from msgs_json.cdr import from_cdr
    from msgs_json.ros import LATCHED_QOS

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
