"""The bare-rclpy floor of a lockstep epoch: the mission's process layout and message sizes, no mission.

:func:`measure_floor` starts floor workers (``python -m swarmnav.bench.ros_epoch --floor-worker``) that
answer each rx with a tx, as sensors would, and times the epochs; the ROS benchmarks measure the mission
beside it (:mod:`swarmnav.bench.ros_epoch`, :mod:`swarmnav.bench.ros_scale`).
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

__all__ = ["measure_floor", "floor_worker", "PLAIN_BYTES", "SIGNED_BYTES", "DETECTED_BYTES"]

# Sizes of typical mission messages (a 150-sensor epoch: ~5 neighbours per rx), unsigned and signed
# (the auth object adds ~140 bytes: epoch, 64-digit mac, nonce, sender): (rx, detect, tx).
PLAIN_BYTES = (260, 50, 70)
SIGNED_BYTES = (400, 190, 220)
#: What an rx grows by when it carries the detection (``"detected":false,``).
DETECTED_BYTES = 17


def floor_worker(ids: list[int], domain_id: int, parent_pid: int, serialized: bool = False,
                  tx_bytes: int = PLAIN_BYTES[2], merged: bool = False) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from sensor_agent.host import die_with_parent
    from msgs_json.ros import SENSOR_QOS, close_ros, spin_until
    from msgs_json.topics import sensor_topic

    die_with_parent(parent_pid)
    stopped: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, f: stopped.append(s))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, args=[], signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    pubs = []
    started = [False]
    reply = String(data="x" * tx_bytes)
    if serialized:
        from msgs_json.cdr import to_cdr

        reply = to_cdr(reply.data)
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

        node.create_subscription(String, sensor_topic(i, "rx"), on, SENSOR_QOS, raw=serialized)
        if not merged:  # as a hosted sensor of a detect_in_rx launch: no detect reader
            node.create_subscription(String, sensor_topic(i, "detect"), on, SENSOR_QOS, raw=serialized)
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

    import sensor_agent
    from sensor_agent.host import format_ids
    from msgs_json.ros import SENSOR_QOS, close_ros
    from msgs_json.topics import sensor_topic
    from swarmnav.launch.launcher import pick_domain_id
    from swarmnav.launch.workers import split_ids

    domain = pick_domain_id(n_sensors + 17) if domain_id is None else domain_id
    sizes = SIGNED_BYTES if signed_sizes else PLAIN_BYTES
    env = dict(os.environ)
    root = str(Path(sensor_agent.__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    procs = [subprocess.Popen([sys.executable, "-m", "swarmnav.bench.ros_epoch", "--floor-worker", format_ids(ids),
                               "--domain-id", str(domain), "--parent-pid", str(os.getpid()),
                               "--tx-bytes", str(sizes[2])]
                              + (["--serialized"] if serialized else []) + (["--merged"] if merged else []), env=env,
                              stdin=subprocess.DEVNULL, start_new_session=True)
             for ids in split_ids(n_sensors, processes)]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        node = rclpy.create_node("floor_world", context=ctx, start_parameter_services=False, enable_rosout=False)
        rx = [node.create_publisher(String, sensor_topic(i, "rx"), SENSOR_QOS) for i in range(n_sensors)]
        det = [] if merged else [node.create_publisher(String, sensor_topic(i, "detect"), SENSOR_QOS)
                                 for i in range(n_sensors)]
        seen = np.zeros(n_sensors, dtype=bool)
        count = [0]

        def on_tx(i: int):
            def cb(msg: Any) -> None:
                seen[i] = True
                count[0] += 1
            return cb

        for i in range(n_sensors):
            node.create_subscription(String, sensor_topic(i, "tx"), on_tx(i), SENSOR_QOS, raw=serialized)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        t0 = time.perf_counter()
        end = t0 + timeout
        while not (seen.all() and all(p.get_subscription_count() for p in rx + det)):
            if time.perf_counter() > end:
                raise RuntimeError(f"floor: {int((~seen).sum())} of {n_sensors} nodes not discovered")
            executor.spin_once(timeout_sec=0.05)
        discovery = time.perf_counter() - t0
        executor.spin_until_future_complete(rclpy.task.Future(), timeout_sec=0.5)  # drain the hellos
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
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(timeout=5)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        close_ros(executor, [] if node is None else [node], ctx)
