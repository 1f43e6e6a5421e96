"""Batches of sensor messages between the world and its radio relays, as std_msgs/UInt8MultiArray in CDR.

A radio relay (:mod:`world_sim.relay`) holds the world's end of some sensors' topics: it publishes their rx
(and detect) and takes their tx, so that the world's own participant has a few endpoints instead of 2N.
World and relay exchange the sensors' messages in batches, each record one message exactly as it travels on
the sensor's topic (a serialized std_msgs/String, signed by its sender): the relay forwards bytes and can
neither read nor forge a signed message, and the world verifies every tx as it would have on the topic.

A batch's ``data`` is a sequence of records ``<uint32 id><uint8 kind><uint32 length><length bytes>`` (little
endian): ``id`` the sensor, ``kind`` which of its topics (:data:`RX`, :data:`DETECT`, :data:`TX`), or
:data:`STATUS` with ``id`` the relay's shard and a JSON object as the bytes (:func:`status_record`).
:class:`TxBatcher` is the relay's rule of when to send what it took (no I/O). Nothing here imports rclpy.
"""

from __future__ import annotations

import json
import struct
from typing import Iterable, Sequence

from .jsontext import MessageError

__all__ = ["relay_shares", "RX", "DETECT", "TX", "STATUS", "MAX_BATCH_BYTES", "pack_batch", "unpack_batch",
           "BatchBuilder", "batches", "status_record", "parse_status", "TxBatcher"]

RX, DETECT, TX, STATUS = 0, 1, 2, 3
#: A batch's records are cut at about this many bytes: a batch then fits a shared-memory segment and
#: a relay publishes the first records of an epoch while the world still signs the next.
MAX_BATCH_BYTES = 48 * 1024

# CDR of std_msgs/UInt8MultiArray: encapsulation header (XCDR1, little endian), an empty layout (no dims,
# data_offset 0), then the data's uint32 length.
_HEAD = b"\x00\x01\x00\x00" + b"\x00" * 8
_U32 = struct.Struct("<I")
_RECORD = struct.Struct("<IBI")


def relay_shares(n: int, relays: int) -> list[list[int]]:
    """Sensor ids 0..n-1 in ``min(relays, n)`` contiguous, nearly equal shares: relay k's sensors."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n: must be an integer >= 1, got {n!r}")
    if isinstance(relays, bool) or not isinstance(relays, int) or relays < 1:
        raise ValueError(f"relays: must be an integer >= 1, got {relays!r}")
    count = min(relays, n)
    base, extra = divmod(n, count)
    out, start = [], 0
    for k in range(count):  # as numpy.array_split: the first n % count shares one longer
        size = base + (k < extra)
        out.append(list(range(start, start + size)))
        start += size
    return out


def pack_batch(records: Iterable[tuple[int, int, bytes]]) -> bytes:
    """``(id, kind, payload)`` records as one serialized std_msgs/UInt8MultiArray (``publish(bytes)``)."""
    pack = _RECORD.pack
    body = b"".join(b"".join((pack(i, kind, len(payload)), payload)) for i, kind, payload in records)
    return b"".join((_HEAD, _U32.pack(len(body)), body))


class BatchBuilder:
    """Records gathered for one batch: :meth:`add` them, and :meth:`flush` once :attr:`full` (about ``limit``
    bytes, a record never split) or when nothing more is coming."""

    def __init__(self, limit: int = MAX_BATCH_BYTES) -> None:
        self.limit = limit
        self._records: list[tuple[int, int, bytes]] = []
        self._bytes = 0

    def __len__(self) -> int:
        return len(self._records)

    @property
    def full(self) -> bool:
        return self._bytes >= self.limit

    def add(self, i: int, kind: int, payload: bytes) -> None:
        self._records.append((i, kind, payload))
        self._bytes += _RECORD.size + len(payload)

    def flush(self) -> bytes | None:
        """The records gathered as one batch, and none gathered any more (None when none were)."""
        if not self._records:
            return None
        out = pack_batch(self._records)
        self._records, self._bytes = [], 0
        return out


def batches(records: Sequence[tuple[int, int, bytes]], limit: int = MAX_BATCH_BYTES) -> list[bytes]:
    """``records`` packed into batches of about ``limit`` bytes each (a record is never split)."""
    builder, out = BatchBuilder(limit), []
    for record in records:
        builder.add(*record)
        if builder.full:
            out.append(builder.flush())
    last = builder.flush()
    return out if last is None else [*out, last]


def unpack_batch(raw: bytes) -> list[tuple[int, int, bytes]]:
    """The records of a serialized batch, in order.

    Raises
    ------
    msgs_json.MessageError
        If ``raw`` is no serialized UInt8MultiArray of whole records (one line saying what is wrong).
    """
    raw = bytes(raw)
    if len(raw) < 16 or raw[:12] != _HEAD:
        raise MessageError("batch: not a serialized std_msgs/UInt8MultiArray with an empty layout (bad header)")
    n = _U32.unpack_from(raw, 12)[0]
    end = 16 + n
    if not 0 <= len(raw) - end <= 3:  # a serializer may pad to a multiple of 4
        raise MessageError(f"batch: data length {n} does not match the message's {len(raw) - 16} bytes")
    records, at, head = [], 16, _RECORD.size
    unpack = _RECORD.unpack_from
    while at < end:
        if end - at < head:
            raise MessageError(f"batch: record at byte {at - 16} is cut short")
        i, kind, size = unpack(raw, at)
        at += head
        if kind > STATUS:
            raise MessageError(f"batch: record at byte {at - head - 16} has kind {kind}, expected 0..{STATUS}")
        if at + size > end:
            raise MessageError(f"batch: record at byte {at - head - 16} says {size} bytes, {end - at} are left")
        records.append((i, kind, raw[at:at + size]))
        at += size
    return records


def status_record(shard: int, *, subscribed: str, twice: str) -> tuple[int, int, bytes]:
    """A relay's status: the ids (``"0-9,12"``) whose rx (and detect) have a subscriber, and those whose tx
    has two publishers or more (two hosts answering for one id)."""
    text = json.dumps({"subscribed": subscribed, "twice": twice}, separators=(",", ":"))
    return int(shard), STATUS, text.encode("ascii")


def parse_status(payload: bytes) -> tuple[str, str]:
    """``(subscribed, twice)`` of a status record's payload.

    Raises
    ------
    msgs_json.MessageError
        If it is not a JSON object with those two strings.
    """
    try:
        status = json.loads(payload)
    except ValueError:
        raise MessageError("batch: status is not JSON") from None
    if not isinstance(status, dict) or not all(isinstance(status.get(k), str) for k in ("subscribed", "twice")):
        raise MessageError("batch: status: expected an object with the strings 'subscribed' and 'twice'")
    return status["subscribed"], status["twice"]


class TxBatcher:
    """When a relay sends the tx it took to the world: the relay's rule, without I/O.

    :meth:`take` holds a tx and says whether to send the held ones now: once ``size`` are held (the
    relay's share of an epoch: a lockstep epoch waits for all of them anyway) or about
    :data:`MAX_BATCH_BYTES` are; else the relay's timer sends them (:meth:`due`) ``delay`` seconds after the
    first was held, so that a tx never waits longer than that.

    Parameters
    ----------
    size : int
        Tx that make a full batch (the relay's sensors), >= 1.
    delay : float
        Seconds a held tx may wait, > 0.
    """

    def __init__(self, size: int, delay: float) -> None:
        if not isinstance(size, int) or size < 1:
            raise ValueError(f"size: must be an integer >= 1, got {size!r}")
        if not delay > 0:
            raise ValueError(f"delay: must be > 0, got {delay!r}")
        self.size, self.delay = size, float(delay)
        self._held = BatchBuilder()
        self._since: float | None = None

    @property
    def held(self) -> int:
        return len(self._held)

    def take(self, i: int, raw: bytes, now: float) -> bool:
        """Hold sensor ``i``'s tx; True when the held ones are to be sent now (:meth:`flush`)."""
        if self._since is None:
            self._since = now
        self._held.add(i, TX, raw)
        return len(self._held) >= self.size or self._held.full

    def due(self, now: float) -> bool:
        """Whether a held tx has waited ``delay`` seconds or longer."""
        return self._since is not None and now - self._since >= self.delay

    def flush(self) -> bytes | None:
        """The held tx as one batch, and none held any more (None when none were)."""
        self._since = None
        return self._held.flush()
