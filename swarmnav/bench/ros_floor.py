"""The bare-rclpy floor of an epoch: the mission's process layout and message sizes, no mission.

:func:`measure_floor` starts floor workers (``python -m swarmnav.bench.ros_epoch --floor-worker``) that
answer each rx with a tx, as sensors would, and times lockstep epochs; the ROS benchmarks measure the mission
beside it (:mod:`swarmnav.bench.ros_epoch`, :mod:`swarmnav.bench.ros_scale`).
:func:`swarmnav.bench.ros_realtime.measure_realtime_floor` runs the same messages on the clock, as a mission without ``--lockstep`` does: a timer closes each epoch and
opens the next whether every tx came or not, and it counts the tx that missed their epoch
(:mod:`swarmnav.bench.ros_realtime` measures the mission beside it).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["measure_floor", "floor_world_endpoints", "wait_discovered", "start_floor_workers", "stop_floor_workers",
           "floor_worker", "tag_span", "PLAIN_BYTES", "SIGNED_BYTES", "DETECTED_BYTES", "TAG_CHARS"]

# Sizes of typical mission messages (a 150-sensor epoch: ~5 neighbours per rx), unsigned and signed
# (the auth object adds ~140 bytes: epoch, 64-digit mac, nonce, sender): (rx, detect, tx).
PLAIN_BYTES = (260, 50, 70)
SIGNED_BYTES = (400, 190, 220)
#: What an rx grows by when it carries the detection (``"detected":false,``).
DETECTED_BYTES = 17
#: On the clock a floor rx starts with its epoch in this many digits, and the tx that answers it repeats them,
#: so that the world can tell a tx of the open epoch from a late one.
TAG_CHARS = 8
#: Where a String's characters start in its CDR bytes (encapsulation header, then the length).
_CDR_TEXT = 8


def tag_span(serialized: bool) -> slice:
    """Where a tagged floor message's epoch digits are: in its CDR bytes, or in its String's ``data``."""
    start = _CDR_TEXT if serialized else 0
    return slice(start, start + TAG_CHARS)


def floor_worker(ids: list[int], domain_id: int, parent_pid: int, serialized: bool = False,
                 tx_bytes: int = PLAIN_BYTES[2], merged: bool = False, tagged: bool = False) -> int:
    """Host floor nodes ``ids``: each answers its epoch's rx (and detect) with one tx of ``tx_bytes``.

    ``tagged``: the tx starts with the first :data:`TAG_CHARS` characters of the rx it answers (the real-time
    floor's epoch), else it is always the same message.
    """
    import rclpy
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import String

    from msgs_json.ros import SENSOR_QOS, close_ros, hosted_context, spin_until
    from msgs_json.topics import sensor_topic

    ctx, stopped = hosted_context(domain_id, parent_pid=parent_pid)
    nodes = []
    pubs = []
    started = [False]
    reply = String(data="0" * TAG_CHARS + "x" * max(0, tx_bytes - TAG_CHARS))
    if serialized:
        from msgs_json.cdr import to_cdr

        reply = to_cdr(reply.data)
    span = tag_span(serialized)
    head, tail = (reply[:span.start], reply[span.stop:]) if serialized else ("", reply.data[span.stop:])

    def answer(msg: Any) -> Any:
        """The tx for a tagged rx ``msg``: its epoch's tag in front."""
        if serialized:
            return head + msg[span] + tail
        return String(data=msg.data[span] + tail)

    for i in ids:
        node = rclpy.create_node(f"floor_{i}", context=ctx, start_parameter_services=False, enable_rosout=False)
        pub = node.create_publisher(String, sensor_topic(i, "tx"), SENSOR_QOS)
        got = [0]
        inputs = 1 if merged else 2

        def on(msg: Any, got=got, pub=pub) -> None:
            started[0] = True
            got[0] += 1
            if got[0] == inputs:  # rx and detect of the epoch (or the rx that carries both): answer
                got[0] = 0
                pub.publish(reply)

        def on_tagged_rx(msg: Any, pub=pub) -> None:  # on the clock: the rx answers, whatever came with it
            started[0] = True
            pub.publish(answer(msg))

        def on_tagged_detect(msg: Any) -> None:
            started[0] = True

        node.create_subscription(String, sensor_topic(i, "rx"), on_tagged_rx if tagged else on, SENSOR_QOS,
                                 raw=serialized)
        if not merged:  # as a hosted sensor of a detect_in_rx launch: no detect reader
            node.create_subscription(String, sensor_topic(i, "detect"), on_tagged_detect if tagged else on,
                                     SENSOR_QOS, raw=serialized)
        nodes.append(node)
        pubs.append(pub)

    def hello() -> None:  # until the first epoch, so a late-matched subscriber still hears every node
        if not started[0]:
            for pub in pubs:
                pub.publish(reply)

    nodes[0].create_timer(0.5, hello)
    executor = EventsExecutor(context=ctx)
    for node in nodes:
        executor.add_node(node)

    try:
        spin_until(executor, context=ctx, stop=lambda: bool(stopped))
    finally:
        close_ros(executor, nodes, ctx)
    return 0


def start_floor_workers(n_sensors: int, processes: int, domain: int, tx_bytes: int, *, serialized: bool,
                        merged: bool, tagged: bool = False) -> list[subprocess.Popen]:
    """Floor workers hosting sensors 0..n_sensors-1 split over ``processes``, as a launch splits them."""
    import sensor_agent
    from msgs_json.ids import format_ids
    from swarmnav.launch.workers import split_ids

    env = dict(os.environ)
    root = str(Path(sensor_agent.__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    flags = (["--serialized"] if serialized else []) + (["--merged"] if merged else []) + (["--tagged"] if tagged else [])
    return [subprocess.Popen([sys.executable, "-m", "swarmnav.bench.ros_epoch", "--floor-worker", format_ids(ids),
                              "--domain-id", str(domain), "--parent-pid", str(os.getpid()),
                              "--tx-bytes", str(tx_bytes)] + flags, env=env,
                             stdin=subprocess.DEVNULL, start_new_session=True)
            for ids in split_ids(n_sensors, processes)]


def stop_floor_workers(procs: list[subprocess.Popen]) -> None:
    """Stop the workers of :func:`start_floor_workers` (SIGTERM, then SIGKILL after 5 s)."""
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=5)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def floor_world_endpoints(node: Any, n_sensors: int, *, merged: bool, serialized: bool,
                          on_tx: Any) -> tuple[list[Any], list[Any], np.ndarray]:
    """The floor world's endpoints on ``node``: rx (and detect) writers and tx readers of sensors 0..n-1.

    Returns the rx and detect publishers (none with ``merged``) and ``seen``, set for sensor i once a tx of
    i came; every tx goes on to ``on_tx(msg)``.
    """
    from std_msgs.msg import String

    from msgs_json.ros import SENSOR_QOS
    from msgs_json.topics import sensor_topic

    rx = [node.create_publisher(String, sensor_topic(i, "rx"), SENSOR_QOS) for i in range(n_sensors)]
    det = [] if merged else [node.create_publisher(String, sensor_topic(i, "detect"), SENSOR_QOS)
                             for i in range(n_sensors)]
    seen = np.zeros(n_sensors, dtype=bool)

    def reader(i: int) -> Any:
        def cb(msg: Any) -> None:
            seen[i] = True
            on_tx(msg)
        return cb

    for i in range(n_sensors):
        node.create_subscription(String, sensor_topic(i, "tx"), reader(i), SENSOR_QOS, raw=serialized)
    return rx, det, seen


def wait_discovered(executor: Any, seen: np.ndarray, publishers: list[Any], end: float) -> float:
    """Spin until every floor node was heard (``seen``) and hears ``publishers``; the time then.

    Then half a second more, so the hellos still in flight are taken before the first epoch.
    """
    from rclpy.task import Future

    while not (seen.all() and all(p.get_subscription_count() for p in publishers)):
        if time.perf_counter() > end:
            raise RuntimeError(f"floor: {int((~seen).sum())} of {seen.size} nodes not discovered")
        executor.spin_once(timeout_sec=0.05)
    done = time.perf_counter()
    executor.spin_until_future_complete(Future(), timeout_sec=0.5)  # drain the hellos
    return done


def measure_floor(n_sensors: int, epochs: int, processes: int, *, domain_id: int | None = None,
                  timeout: float = 120.0, serialized: bool = False, signed_sizes: bool = False,
                  merged: bool = False) -> dict[str, Any]:
    """Epoch time of bare rclpy in the mission's process layout (see the module docstring).

    ``signed_sizes``: messages of the sizes a signed mission sends, else of the unsigned ones.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from msgs_json.ros import close_ros
    from swarmnav.launch.launcher import pick_domain_id

    domain = pick_domain_id(n_sensors + 17) if domain_id is None else domain_id
    sizes = SIGNED_BYTES if signed_sizes else PLAIN_BYTES
    procs = start_floor_workers(n_sensors, processes, domain, sizes[2], serialized=serialized, merged=merged)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        node = rclpy.create_node("floor_world", context=ctx, start_parameter_services=False, enable_rosout=False)
        count = [0]

        def on_tx(msg: Any) -> None:
            count[0] += 1

        rx, det, seen = floor_world_endpoints(node, n_sensors, merged=merged, serialized=serialized, on_tx=on_tx)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        t0 = time.perf_counter()
        end = t0 + timeout
        discovery = wait_discovered(executor, seen, rx + det, end) - t0
        rx_msg, det_msg = String(data="x" * (sizes[0] + (DETECTED_BYTES if merged else 0))), String(data="x" * sizes[1])
        if serialized:
            from msgs_json.cdr import to_cdr

            rx_msg, det_msg = to_cdr(rx_msg.data), to_cdr(det_msg.data)
        times = []
        for _ in range(epochs):
            count[0] = 0
            start = time.perf_counter()
            for i in range(n_sensors):
                if det:
                    det[i].publish(det_msg)
                rx[i].publish(rx_msg)
            while count[0] < n_sensors:
                if time.perf_counter() > end + 60:
                    raise RuntimeError("floor: an epoch did not complete")
                executor.spin_once(timeout_sec=0.05)
            times.append(time.perf_counter() - start)
        return {"epoch_ms_median": 1000 * float(np.median(times)), "epoch_ms_p90": 1000 * float(np.percentile(times, 90)),
                "discovery_s": discovery, "epochs": epochs}
    finally:
        stop_floor_workers(procs)
        close_ros(executor, [] if node is None else [node], ctx)
