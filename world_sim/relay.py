"""A radio relay: the world's end of some sensors' topics, in a process of its own.

The world's participant would otherwise hold 2N endpoints (each sensor's rx writer and tx reader), and
Fast DDS pairs every endpoint it discovers against every local one of the other kind: discovery grows with
N² in one process, and the world's one core publishes and takes 2N messages per epoch. With R relays each
holds the endpoints of N/R sensors (contiguous shares, :func:`msgs_json.batch.relay_shares`) and talks to the world over two
topics, ``world/radio/r<k>/down`` (the world's rx and detect for its sensors) and ``world/radio/r<k>/up``
(their tx, and the relay's status), in batches (:mod:`msgs_json.batch`).

A relay forwards the sensors' serialized messages as they are: it holds no key, cannot read a signed
message's secret nor forge one, and the world verifies every tx against the sensor's own topic as it does
without relays; a relay can only delay or drop, which the world's supervision sees as silent sensors. The
sensors are unchanged: each is its own node on its own topics, and cannot tell a relay from the world.

``swarmnav launch --relays R`` starts them itself; beside a world node run on its own (``-p relays:=R``),
start relay K of R with ``ros2 run world_sim radio_relay --sensors N --relays R --shard K`` (or
``python -m world_sim.relay``; the domain is ``$ROS_DOMAIN_ID``'s, or ``--domain-id``).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Sequence

from rclpy.node import Node
from std_msgs.msg import String, UInt8MultiArray

from msgs_json.batch import DETECT, RX, TxBatcher, pack_batch, relay_shares, status_record, unpack_batch
from msgs_json.domain import domain_from_env
from msgs_json.ids import format_ids
from msgs_json.jsontext import MessageError
from msgs_json.ros import SENSOR_QOS
from msgs_json.topics import radio_topic, sensor_topic

__all__ = ["RadioRelayNode", "run_relay", "main"]

#: Seconds a tx may wait in a relay for the rest of its batch.
TX_DELAY = 0.002
#: How often a relay checks its sensors' subscriptions while some are missing, and after all are there.
STATUS_PERIOD, STATUS_PERIOD_SETTLED = 0.1, 1.0


class RadioRelayNode(Node):
    """The rx/detect publishers and tx subscriptions of sensors ``ids``, batched to and from the world.

    Parameters
    ----------
    ids : sequence of int
        The relay's sensors (one of :func:`msgs_json.batch.relay_shares`).
    shard : int
        Its index k: its topics are ``world/radio/r<k>/*``.
    detect_in_rx : bool
        The world sends each detection inside the rx: no detect publishers.
    context : rclpy Context, optional
    """

    def __init__(self, ids: Sequence[int], shard: int, *, detect_in_rx: bool = True, context: Any = None) -> None:
        super().__init__(f"radio_relay_{int(shard)}", context=context, start_parameter_services=False)
        self.ids = [int(i) for i in ids]
        self.shard = int(shard)
        self.dropped = 0  # down records refused: malformed, or for a sensor not of this relay
        self._batcher = TxBatcher(len(self.ids), TX_DELAY)
        self._flush_timer = self.create_timer(TX_DELAY, self._on_flush_timer)
        self._flush_timer.cancel()
        self._rx = {i: self.create_publisher(String, sensor_topic(i, "rx"), SENSOR_QOS) for i in self.ids}
        self._detect = {} if detect_in_rx else {
            i: self.create_publisher(String, sensor_topic(i, "detect"), SENSOR_QOS) for i in self.ids}
        self._tx = [self.create_subscription(String, sensor_topic(i, "tx"), self._tx_callback(i), SENSOR_QOS,
                                             raw=True) for i in self.ids]
        self._up = self.create_publisher(UInt8MultiArray, radio_topic(shard, "up"), SENSOR_QOS)
        self.create_subscription(UInt8MultiArray, radio_topic(shard, "down"), self._on_down, SENSOR_QOS, raw=True)
        self._subscribed: set[int] = set()
        self._status_at = 0.0
        self._status_timer = self.create_timer(STATUS_PERIOD, self._status)

    def _tx_callback(self, i: int) -> Any:
        batcher, clock = self._batcher, time.perf_counter

        def on_tx(raw: bytes) -> None:
            first = batcher.held == 0
            if batcher.take(i, raw, clock()):
                self._flush()
            elif first:
                self._flush_timer.reset()

        return on_tx

    def _flush(self) -> None:
        self._flush_timer.cancel()
        batch = self._batcher.flush()
        if batch is not None:
            self._up.publish(batch)

    def _on_flush_timer(self) -> None:
        if self._batcher.due(time.perf_counter()):
            self._flush()

    def _on_down(self, raw: bytes) -> None:
        try:
            records = unpack_batch(raw)
        except MessageError as exc:
            self.dropped += 1
            self.get_logger().warning(f"dropped a batch from the world: {exc}", throttle_duration_sec=5.0)
            return
        for i, kind, payload in records:
            pub = (self._rx if kind == RX else self._detect if kind == DETECT else {}).get(i)
            if pub is None:
                self.dropped += 1
                continue
            pub.publish(payload)

    def _status(self) -> None:
        now = time.monotonic()
        settled = len(self._subscribed) == len(self.ids)
        if settled and now - self._status_at < STATUS_PERIOD_SETTLED:
            return
        self._status_at = now
        for i in self.ids:
            if self._rx[i].get_subscription_count() > 0 and (
                    not self._detect or self._detect[i].get_subscription_count() > 0):
                self._subscribed.add(i)
        twice = [i for i, sub in zip(self.ids, self._tx) if sub.get_publisher_count() > 1]
        record = status_record(self.shard, subscribed=format_ids(sorted(self._subscribed)),
                               twice=format_ids(twice))
        self._up.publish(pack_batch([record]))


def run_relay(n: int, relays: int, shard: int, domain_id: int, *, detect_in_rx: bool = True,
              parent_pid: int | None = None) -> int:
    """Relay shard ``shard`` of ``relays`` for ``n`` sensors on ``domain_id`` until SIGINT/SIGTERM; exit status."""
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    from msgs_json.ros import close_ros, hosted_context, spin_until

    shares = relay_shares(n, relays)
    if not isinstance(shard, int) or not 0 <= shard < len(shares):
        raise ValueError(f"shard: must be in [0, {len(shares) - 1}], got {shard!r}")
    if not isinstance(domain_id, int) or not 0 <= domain_id <= 232:
        raise ValueError(f"domain_id: must be an integer in [0, 232], got {domain_id!r}")
    ctx, stopped = hosted_context(domain_id, parent_pid=parent_pid)
    node = executor = None
    try:
        node = RadioRelayNode(shares[shard], shard, detect_in_rx=detect_in_rx, context=ctx)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        spin_until(executor, context=ctx, stop=lambda: bool(stopped))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        close_ros(executor, [node] if node is not None else [], ctx)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m world_sim.relay", description=__doc__.split("\n\n")[0])
    parser.add_argument("--sensors", type=int, required=True, help="N, the mission's sensors")
    parser.add_argument("--relays", type=int, required=True, help="R, the relays the world uses")
    parser.add_argument("--shard", type=int, required=True, help="which relay this is, 0..R-1")
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS domain (default: $ROS_DOMAIN_ID, else 0, as any ROS 2 program)")
    parser.add_argument("--detect-in-rx", choices=("on", "off"), default="on",
                        help="the world sends each detection inside the rx (default on, as the world's default)")
    parser.add_argument("--parent-pid", type=int, default=None, help="exit when this process exits")
    args = parser.parse_args(argv)
    try:
        domain = args.domain_id
        if domain is None:
            from_env = domain_from_env()
            domain = 0 if from_env is None else from_env
        return run_relay(args.sensors, args.relays, args.shard, domain,
                         detect_in_rx=args.detect_in_rx == "on", parent_pid=args.parent_pid)
    except ValueError as exc:
        print(f"world_sim.relay: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
