"""What one lockstep epoch costs over ROS 2, beside its floor.

Floor: bare rclpy in the same process layout with no logic. The main process has one node with N rx and
N detect publishers and N tx subscriptions; ``processes`` workers host N nodes in one Context each (two
subscriptions and one publisher apiece, like the sensors). Per epoch the main process publishes N rx and
N detect messages of the sizes the mission sends, each node answers with one tx of a belief's size once
it got both, and the epoch ends when all N tx are back. No JSON is parsed, nothing is validated, no
gossip step, world physics or trace.

Mission: ``swarmnav launch --lockstep`` of the same N for ``epochs`` epochs; the epoch time is the world
node's own measure from sending an epoch's rx/detect to receiving its last tx (decision points and
start-up excluded), so both numbers time the same span.

    python -m world_sim.ros_bench --sensors 150 --epochs 60 --processes 2
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

__all__ = ["measure_ros_epoch", "measure_floor", "main"]

# Payload sizes of a typical mission message (a 150-sensor epoch: ~5 neighbours per rx).
_RX_BYTES = 260
_DETECT_BYTES = 50
_TX_BYTES = 70


def _floor_worker(ids: list[int], domain_id: int, parent_pid: int) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from sensor_agent.host import _die_with_parent
    from sensor_agent.node import SENSOR_QOS, sensor_topic, spin_until

    _die_with_parent(parent_pid)
    stopped: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, f: stopped.append(s))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, args=[], signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    pubs = []
    started = [False]
    reply = String(data="x" * _TX_BYTES)
    for i in ids:
        node = rclpy.create_node(f"floor_{i}", context=ctx, start_parameter_services=False, enable_rosout=False)
        pub = node.create_publisher(String, sensor_topic(i, "tx"), SENSOR_QOS)
        got = [0]

        def on(msg: Any, got=got, pub=pub) -> None:
            started[0] = True
            got[0] += 1
            if got[0] == 2:  # rx and detect of the epoch: answer
                got[0] = 0
                pub.publish(reply)

        node.create_subscription(String, sensor_topic(i, "rx"), on, SENSOR_QOS)
        node.create_subscription(String, sensor_topic(i, "detect"), on, SENSOR_QOS)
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

    spin_until(executor, context=ctx, stop=lambda: bool(stopped))
    if ctx.ok():
        rclpy.shutdown(context=ctx)
    return 0


def measure_floor(n_sensors: int, epochs: int, processes: int, *, domain_id: int | None = None,
                  timeout: float = 120.0) -> dict[str, Any]:
    """Epoch time of bare rclpy in the mission's process layout (see the module docstring)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    import sensor_agent
    from sensor_agent.host import format_ids
    from sensor_agent.node import SENSOR_QOS, sensor_topic
    from world_sim.launcher import pick_domain_id, split_ids

    domain = pick_domain_id(n_sensors + 17) if domain_id is None else domain_id
    env = dict(os.environ)
    root = str(Path(sensor_agent.__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    procs = [subprocess.Popen([sys.executable, "-m", "world_sim.ros_bench", "--floor-worker", format_ids(ids),
                               "--domain-id", str(domain), "--parent-pid", str(os.getpid())], env=env,
                              stdin=subprocess.DEVNULL, start_new_session=True)
             for ids in split_ids(n_sensors, processes)]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("floor_world", context=ctx, start_parameter_services=False, enable_rosout=False)
        rx = [node.create_publisher(String, sensor_topic(i, "rx"), SENSOR_QOS) for i in range(n_sensors)]
        det = [node.create_publisher(String, sensor_topic(i, "detect"), SENSOR_QOS) for i in range(n_sensors)]
        seen = np.zeros(n_sensors, dtype=bool)
        count = [0]

        def on_tx(i: int):
            def cb(msg: Any) -> None:
                seen[i] = True
                count[0] += 1
            return cb

        for i in range(n_sensors):
            node.create_subscription(String, sensor_topic(i, "tx"), on_tx(i), SENSOR_QOS)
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
        rx_msg, det_msg = String(data="x" * _RX_BYTES), String(data="x" * _DETECT_BYTES)
        times = []
        for _ in range(epochs):
            count[0] = 0
            start = time.perf_counter()
            for i in range(n_sensors):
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
        if ctx.ok():
            rclpy.shutdown(context=ctx)


def measure_ros_epoch(n_sensors: int, epochs: int, processes: int) -> dict[str, Any]:
    """Lockstep epoch time of the mission at ``n_sensors`` beside the bare-rclpy floor.

    Returns
    -------
    dict
        ``mission_epoch_ms`` / ``floor_epoch_ms`` (medians), their p90s, ``ratio``, discovery times,
        ``mission_wall_s`` (whole mission incl. decisions), and the parameters.
    """
    from world_sim.launcher import launch, use_tuned_dds_profile
    from world_sim.scenario import Scenario

    use_tuned_dds_profile()  # the floor runs with the mission's DDS settings (before any participant here)
    if n_sensors < 1 or epochs < 1 or processes < 1:
        raise ValueError(f"n_sensors, epochs, processes: must be >= 1, got {n_sensors}, {epochs}, {processes}")
    floor = measure_floor(n_sensors, epochs, processes)
    r = launch(Scenario(n_sensors=n_sensors, max_epochs=epochs), lockstep=True, processes=processes,
               discovery_timeout=300.0, dds_profile="tuned")
    t = r["transport"]
    return {
        "n_sensors": n_sensors, "epochs": r["epochs"], "processes": processes,
        "mission_epoch_ms": t["epoch_ms_median"], "mission_epoch_ms_p90": t["epoch_ms_p90"],
        "floor_epoch_ms": floor["epoch_ms_median"], "floor_epoch_ms_p90": floor["epoch_ms_p90"],
        "ratio": t["epoch_ms_median"] / floor["epoch_ms_median"],
        "mission_discovery_s": t["discovery_s"], "floor_discovery_s": floor["discovery_s"],
        "mission_wall_s": r["wall_s"], "mission_reason": r["reason"], "dds_profile": r["launch"]["dds_profile"],
    }


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m world_sim.ros_bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--sensors", type=int, default=150)
    p.add_argument("--epochs", type=int, default=60)
    p.add_argument("--processes", type=int, default=2)
    p.add_argument("--floor-worker", metavar="IDS", help=argparse.SUPPRESS)
    p.add_argument("--domain-id", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.floor_worker:
        from sensor_agent.host import parse_ids

        return _floor_worker(parse_ids(args.floor_worker), args.domain_id, args.parent_pid)
    print(json.dumps(measure_ros_epoch(args.sensors, args.epochs, args.processes), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
