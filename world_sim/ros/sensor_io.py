"""The world's DDS ends of every sensor's topics: rx and detect out, tx in, signed per topic.

:class:`SensorChannels` makes the publishers and subscriptions of N sensors (or, with radio relays, the
batch topics of each relay, :mod:`world_sim.relay`, which holds those of its share), says which sensors' rx
and detect topics have a subscriber yet (discovery), delivers an epoch's bodies and hands each authentic tx
to a callback as ``(sensor id, epoch, belief, d_bar, host)`` (``d_bar``, ``host``: what a hello says, else None; with K
targets ``belief`` is the list of K beliefs, and a tx without K is dropped, ``tx:channels``).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable

import numpy as np
from rclpy.node import Node
from std_msgs.msg import String, UInt8MultiArray

from msgs_json.batch import DETECT, RX, STATUS, TX, BatchBuilder, parse_status, relay_shares, unpack_batch
from msgs_json.cdr import to_cdr
from msgs_json.jsontext import MessageError
from msgs_json.ros import SENSOR_QOS
from msgs_json.topics import radio_topic, sensor_topic
from msgs_json.wire import Wire
from msgs_json.ids import parse_ids

__all__ = ["SensorChannels"]


class SensorChannels:
    """rx/detect publishers and tx subscriptions of sensors 0..n-1 on ``node``.

    ``on_tx(i, epoch, belief, d_bar, host)`` gets every tx that decodes and verifies on sensor i's topic and names i as
    its sender; ``max_epoch()`` bounds a signed tx's epoch (an honest sensor is never ahead of the world);
    ``on_sent(epoch)``, if given, is called once an epoch's :meth:`send_epoch` has published every body
    (after the latency, when there is one; not for re-sends). With ``detect_in_rx`` the world makes no
    detect publishers (each rx carries its detection) and a sensor counts as subscribed with its rx alone.
    With ``relays`` R >= 1 the node holds none of the sensors' topics: relay k (:func:`msgs_json.batch.relay_shares`)
    does, and a sensor counts as subscribed once its relay says so and takes the world's batches.
    """

    def __init__(self, node: Node, wire: Wire, n: int, *, on_tx: Callable[[int, int, float, int | None, str | None], None],
                 max_epoch: Callable[[], int], latency: float = 0.0, channels: int = 1,
                 on_sent: Callable[[int], None] | None = None, detect_in_rx: bool = False,
                 relays: int = 0) -> None:
        self.node = node
        self._on_sent = on_sent
        self.channels = int(channels)
        self.wire = wire
        self.latency = latency
        # Delivery in id order. Measured (N=150, 2 workers, signed, 3 runs each): interleaving the workers'
        # shares (bit-reversed ids) made the lockstep epoch slower, median 71 ms against 49 ms.
        self._order = range(n)
        self._in_flight: list[list[Any]] = []  # [timer, epoch, bodies] of deliveries held back by latency
        self._on_tx = on_tx
        self._max_epoch = max_epoch
        self._rx_topic = [wire.topic(sensor_topic(i, "rx")) for i in range(n)]
        self._detect_topic = [wire.topic(sensor_topic(i, "detect")) for i in range(n)]
        self._tx_topic = [wire.topic(sensor_topic(i, "tx")) for i in range(n)]
        self.subscribed = np.zeros(n, dtype=bool)  # rx and detect both have a subscriber
        self.relays = int(relays)
        if self.relays:
            self._make_relay_ends(n)
            return
        self._rx = [node.create_publisher(String, sensor_topic(i, "rx"), SENSOR_QOS) for i in range(n)]
        # N writers fewer to announce and match with detect_in_rx (the sensors' detect readers stay, unmatched).
        self._detect = [] if detect_in_rx else [node.create_publisher(String, sensor_topic(i, "detect"), SENSOR_QOS)
                                                for i in range(n)]
        # raw=True: the callbacks get the serialized String and decode it themselves (msgs_json.wire).
        self._subs = [node.create_subscription(String, sensor_topic(i, "tx"), self._tx_callback(i), SENSOR_QOS,
                                               raw=True) for i in range(n)]

    def _make_relay_ends(self, n: int) -> None:
        self.shares = relay_shares(n, self.relays)
        self._shard_of = np.concatenate([np.full(len(ids), k) for k, ids in enumerate(self.shares)]).tolist()
        self._on_raw_tx = [self._tx_callback(i) for i in range(n)]
        self._twice: set[int] = set()
        self._down = [self.node.create_publisher(UInt8MultiArray, radio_topic(k, "down"), SENSOR_QOS)
                      for k in range(len(self.shares))]
        self._ups = [self.node.create_subscription(UInt8MultiArray, radio_topic(k, "up"), self._up_callback(k),
                                                   SENSOR_QOS, raw=True) for k in range(len(self.shares))]
        self._relay_said = [np.zeros(len(ids), dtype=bool) for ids in self.shares]
        self._relay_heard = [False] * len(self.shares)

    def _up_callback(self, k: int) -> Callable[[bytes], None]:
        first, last = self.shares[k][0], self.shares[k][-1]
        on_raw_tx = self._on_raw_tx

        def on_up(raw: bytes) -> None:
            try:
                records = unpack_batch(raw)
            except MessageError as exc:
                self.wire.reject("tx", exc, reason="tx:batch")
                return
            for i, kind, payload in records:
                if kind == TX and first <= i <= last:
                    on_raw_tx[i](payload)
                elif kind == STATUS and i == k:
                    self._relay_status(k, payload)
                else:  # a relay speaks for its own sensors only
                    self.wire.reject("tx", f"batch: relay {k} sent kind {kind} for id {i}", reason="tx:batch")

        return on_up

    def _relay_status(self, k: int, payload: bytes) -> None:
        try:
            subscribed, twice = parse_status(payload)
            said = parse_ids(subscribed) if subscribed else []
            doubled = parse_ids(twice) if twice else []
        except (MessageError, ValueError) as exc:
            self.wire.reject("tx", f"batch: relay {k} status: {exc}", reason="tx:batch")
            return
        first, size = self.shares[k][0], len(self.shares[k])
        mask = np.zeros(size, dtype=bool)
        idx = np.asarray(said, dtype=np.int64) - first
        mask[idx[(idx >= 0) & (idx < size)]] = True
        self._relay_said[k] = mask
        self._relay_heard[k] = True
        self._twice = {i for i in self._twice if not first <= i < first + size} | {
            i for i in doubled if first <= i < first + size}

    def check_subscribers(self) -> bool:
        """Note the sensors whose rx and detect have a subscriber now; True when all have."""
        if self.relays:
            for k, ids in enumerate(self.shares):
                if self._down[k].get_subscription_count() > 0:  # else its first batch could go nowhere
                    self.subscribed[ids[0]:ids[-1] + 1] |= self._relay_said[k]
            return bool(self.subscribed.all())
        for i in np.flatnonzero(~self.subscribed):
            if self._rx[i].get_subscription_count() > 0 and (
                    not self._detect or self._detect[i].get_subscription_count() > 0):
                self.subscribed[i] = True
        return bool(self.subscribed.all())

    def relays_missing(self) -> str:
        """With relays, the ones the world has not reached both ways yet ("" if none, or without relays):
        what a discovery timeout adds to its reason."""
        if not self.relays:
            return ""
        unmatched = [k for k in range(len(self.shares)) if self._down[k].get_subscription_count() == 0]
        silent = [k for k in range(len(self.shares)) if not self._relay_heard[k]]
        parts = ([f"radio relays not matched: {', '.join(map(str, unmatched))}"] if unmatched else []) + (
            [f"radio relays not heard: {', '.join(map(str, silent))}"] if silent else [])
        return "; ".join(parts)

    def tx_publishers(self, i: int) -> int:
        """How many publishers the world's subscription to sensor i's tx is matched with now.

        With relays, as its relay last said: 2 when it saw two publishers or more, else 1.
        """
        if self.relays:
            return 2 if i in self._twice else 1
        return int(self._subs[i].get_publisher_count())

    def send_epoch(self, bodies: list[tuple[str, str]], epoch: int) -> None:
        """Deliver ``epoch`` to every sensor now, or after ``latency`` seconds."""
        if self.latency <= 0:
            self.deliver(self._order, bodies, epoch)
            self._sent(epoch)
            return
        # The channel delays; it does not drop: an epoch that closes first still gets delivered, late.
        entry: list[Any] = [None, epoch, bodies]
        entry[0] = self.node.create_timer(self.latency, lambda: self._deliver_delayed(entry))
        self._in_flight.append(entry)

    def in_flight(self, epoch: int) -> bool:
        """Whether a delivery of ``epoch`` is still held back by the latency."""
        return any(k == epoch for _, k, _ in self._in_flight)

    def cancel(self) -> None:
        """Drop every delivery still held back (the mission is over)."""
        for timer, _, _ in self._in_flight:
            self.node.destroy_timer(timer)
        self._in_flight = []

    def _deliver_delayed(self, entry: list[Any]) -> None:
        timer, epoch, bodies = entry
        self.node.destroy_timer(timer)
        if entry in self._in_flight:
            self._in_flight.remove(entry)
            self.deliver(self._order, bodies, epoch)
            self._sent(epoch)

    def _sent(self, epoch: int) -> None:
        if self._on_sent is not None:
            self._on_sent(epoch)

    def deliver(self, ids: Iterable[int], bodies: list[tuple[str, str]], epoch: int) -> None:
        """Publish sensor i's detect (unless it is "") and rx bodies of ``epoch`` for each i in ``ids``, signed afresh."""
        # Signed at each delivery: a re-send needs a fresh nonce.
        if self.relays:
            self._deliver_relayed(ids, bodies, epoch)
            return
        enc = self.wire.encode_body
        for i in ids:
            rx, det = bodies[i]
            if det:
                self._detect[i].publish(to_cdr(enc(self._detect_topic[i], epoch, det)))
            self._rx[i].publish(to_cdr(enc(self._rx_topic[i], epoch, rx)))

    def _deliver_relayed(self, ids: Iterable[int], bodies: list[tuple[str, str]], epoch: int) -> None:
        # A relay's batch goes out as soon as it is full: the relay publishes while the world signs the next.
        enc, shard_of = self.wire.encode_body, self._shard_of
        held = [BatchBuilder() for _ in self.shares]
        for i in ids:
            k = shard_of[i]
            rx, det = bodies[i]
            if det:
                held[k].add(i, DETECT, to_cdr(enc(self._detect_topic[i], epoch, det)))
            held[k].add(i, RX, to_cdr(enc(self._rx_topic[i], epoch, rx)))
            if held[k].full:
                self._down[k].publish(held[k].flush())
        for k, builder in enumerate(held):
            batch = builder.flush()
            if batch is not None:
                self._down[k].publish(batch)

    def _tx_callback(self, i: int) -> Callable[[bytes | String], None]:
        topic = self._tx_topic[i]
        wire = self.wire

        def on_tx(msg: bytes | String) -> None:
            m = wire.decode(topic, "belief", msg, max_epoch=self._max_epoch() if wire.signed else None)
            if m is None:
                return
            if m["sender"] != i:
                wire.reject("tx", f"belief/1: sender: expected {i} on this topic, got {m['sender']}",
                            reason="tx:sender")
                return
            if self.channels == 1:
                self._on_tx(i, m["epoch"], m["belief"], m.get("d_bar"), m.get("host"))
                return
            more = m.get("more_beliefs", ())
            if len(more) != self.channels - 1:
                wire.reject("tx", f"belief/1: more_beliefs: expected {self.channels - 1} values, got {len(more)}",
                            reason="tx:channels")
                return
            self._on_tx(i, m["epoch"], [m["belief"], *more], m.get("d_bar"), m.get("host"))

        return on_tx
