"""Count the DDS endpoints a swarm announces, as a separate participant (a remote DDS client) discovers them.

    PYTHONPATH=<tree> python docs/scripts/sensor_endpoints.py host --sensors 150
    PYTHONPATH=<tree> python docs/scripts/sensor_endpoints.py launch --sensors 150

``host`` starts one worker (``python -m sensor_agent.host --ids 0-<N-1>``, unsigned) and counts what it
announces; ``launch`` starts a whole ``swarmnav launch`` (wall-clock epochs at 1 Hz, so the mission is still
running while it counts) and counts everything. The child runs the tree on ``PYTHONPATH``. Counting is by
the raw DDS topics (``no_demangle``): a service is a request reader and a reply writer, ``/rosout`` and
``/parameter_events`` are topics like any other. The counter's own endpoints, measured before the child
starts, are subtracted. It counts until the totals have not changed for ``--settle`` seconds, then prints
per-sensor endpoints (the graph API's view of ``sensor_0``) and the totals as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions


def _totals(node) -> tuple[int, int, Counter]:
    pubs = subs = 0
    kinds: Counter = Counter()
    for topic, _types in node.get_topic_names_and_types(no_demangle=True):
        p = len(node.get_publishers_info_by_topic(topic, no_mangle=True))
        s = len(node.get_subscriptions_info_by_topic(topic, no_mangle=True))
        pubs, subs = pubs + p, subs + s
        kind = topic.split("/", 1)[0] if topic[:3] in ("rt/", "rq/", "rr/") else topic
        if topic.startswith("rt/sensors/"):
            kind = "rt/sensors/*/" + topic.rsplit("/", 1)[1]
        elif topic[:3] in ("rq/", "rr/"):
            kind = topic[:3] + "*/" + topic.rsplit("/", 1)[1]
        else:
            kind = topic
        kinds[kind + " pub"] += p
        kinds[kind + " sub"] += s
    return pubs, subs, kinds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("host", "launch"))
    ap.add_argument("--sensors", type=int, default=150)
    ap.add_argument("--domain-id", type=int, default=180 + os.getpid() % 19)
    ap.add_argument("--settle", type=float, default=6.0)
    ap.add_argument("--timeout", type=float, default=120.0)
    args = ap.parse_args()
    n = args.sensors
    if args.what == "host":
        cmd = [sys.executable, "-m", "sensor_agent.host", "--ids", f"0-{n - 1}", "--no-auth",
               "--scenario-json", json.dumps({"theta": 0.02, "d_bar": 9}), "--domain-id", str(args.domain_id),
               "--parent-pid", str(os.getpid())]
    else:
        cmd = [sys.executable, "-m", "swarmnav.cli", "launch", "--no-lockstep", "--epoch-rate", "1",
               "--set", f"n_sensors={n}", "--set", "max_epochs=200", "--domain-id", str(args.domain_id),
               "--quiet"]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=args.domain_id, args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("endpoint_counter", context=ctx, start_parameter_services=False, enable_rosout=False)
    time.sleep(1.0)
    base_pubs, base_subs, base_kinds = _totals(node)
    child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, start_new_session=True)
    try:
        last, since, end = None, time.monotonic(), time.monotonic() + args.timeout
        while time.monotonic() < end:
            time.sleep(0.5)
            now = _totals(node)[:2]
            if now != last:
                last, since = now, time.monotonic()
            elif time.monotonic() - since >= args.settle and f"sensor_{n - 1}" in node.get_node_names():
                break
        pubs, subs, kinds = _totals(node)
        kinds.subtract(base_kinds)
        one = {"publishers": node.get_publisher_names_and_types_by_node("sensor_0", "/"),
               "subscriptions": node.get_subscriber_names_and_types_by_node("sensor_0", "/"),
               "services": node.get_service_names_and_types_by_node("sensor_0", "/"),
               "clients": node.get_client_names_and_types_by_node("sensor_0", "/")}
        report = {"what": args.what, "sensors": n, "publications": pubs - base_pubs,
                  "subscriptions": subs - base_subs,
                  "by_topic": {k: v for k, v in sorted(kinds.items()) if v},
                  "sensor_0": {k: [t for t, _ in v] for k, v in one.items()}}
        print(json.dumps(report, indent=1))
    finally:
        os.killpg(child.pid, signal.SIGINT)
        try:
            child.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(child.pid, signal.SIGKILL)
            child.wait()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
