"""A Foxglove WebSocket client for the tests: the ws-protocol spec read with ``websockets``, payloads decoded.

The protocol (github.com/foxglove/ws-protocol, docs/spec.md): JSON text frames ``serverInfo``,
``advertise`` (channels: id, topic, encoding, schemaName, schema, schemaEncoding), ``subscribe`` from the
client; binary frames whose first byte is the opcode: 1 = message data (subscription id u32 LE, log time
u64 LE, payload), 2 = time (u64 LE). The SDK's typed channels are ``protobuf``: the schema is a
FileDescriptorSet (base64), the payload a protobuf message. No protobuf package is installed, so the wire
format (varints, length-delimited fields) is read here, and field names come from the advertised schema
(descriptor.proto's own field numbers), not from this file.
"""

from __future__ import annotations

import base64
import json
import struct
import time
from typing import Any

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"

# descriptor.proto: FileDescriptorSet.file = 1; FileDescriptorProto.package = 2, message_type = 4;
# DescriptorProto.name = 1, field = 2, nested_type = 3; FieldDescriptorProto.name = 1, number = 3,
# label = 4 (3 = repeated), type = 5, type_name = 6.
_REPEATED, _DOUBLE, _FLOAT, _MESSAGE, _STRING, _BYTES = 3, 1, 2, 11, 9, 12
_FIXED = {6: "<Q", 7: "<I", 15: "<i", 16: "<q"}  # fixed64, fixed32, sfixed32, sfixed64


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if b < 0x80:
            return value, i
        shift += 7


def wire_fields(buf: bytes) -> list[tuple[int, int, Any]]:
    """(field number, wire type, raw value) of every field of a protobuf message, in order."""
    out, i = [], 0
    while i < len(buf):
        key, i = _varint(buf, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(buf, i)
        elif wire == 1:
            value, i = buf[i:i + 8], i + 8
        elif wire == 2:
            n, i = _varint(buf, i)
            value, i = buf[i:i + n], i + n
        elif wire == 5:
            value, i = buf[i:i + 4], i + 4
        else:
            raise ValueError(f"wire type {wire} not expected")
        out.append((number, wire, value))
    return out


def message_types(schema: bytes) -> dict[str, dict[int, tuple[str, int, int, str]]]:
    """``{".pkg.Message": {number: (name, label, type, type_name)}}`` from a FileDescriptorSet."""
    types: dict[str, dict[int, tuple[str, int, int, str]]] = {}

    def message(buf: bytes, scope: str) -> None:
        name, fields = "", {}
        for number, _, value in wire_fields(buf):
            if number == 1:
                name = value.decode()
        for number, _, value in wire_fields(buf):
            if number == 2:
                f = {n: v for n, _, v in wire_fields(value)}
                fields[f[3]] = (f[1].decode(), f.get(4, 1), f[5], f.get(6, b"").decode())
            elif number == 3:
                message(value, f"{scope}.{name}")
        types[f"{scope}.{name}"] = fields

    for number, _, file in wire_fields(schema):
        if number == 1:
            package = next((v.decode() for n, _, v in wire_fields(file) if n == 2), "")
            for n, _, value in wire_fields(file):
                if n == 4:
                    message(value, f".{package}" if package else "")
    return types


def decode(buf: bytes, type_name: str, types: dict) -> dict[str, Any]:
    """A protobuf message as a dict (repeated fields as lists, nested messages as dicts)."""
    spec = types[type_name]
    out: dict[str, Any] = {name: [] for name, label, _, _ in spec.values() if label == _REPEATED}
    for number, wire, raw in wire_fields(buf):
        if number not in spec:
            continue
        name, label, kind, sub = spec[number]
        if kind == _MESSAGE:
            value = decode(raw, sub, types)
        elif kind == _DOUBLE:
            value = struct.unpack("<d", raw)[0]
        elif kind == _FLOAT:
            value = struct.unpack("<f", raw)[0]
        elif kind == _STRING:
            value = raw.decode()
        elif kind == _BYTES:
            value = bytes(raw)
        elif kind in _FIXED:
            value = struct.unpack(_FIXED[kind], raw)[0]
        else:
            value = raw  # varints: integers, enums, bools
        if label == _REPEATED:
            out[name].append(value)
        else:
            out[name] = value
    return out


class FoxgloveClient:
    """One connection (a context manager): the server's info and channels; :meth:`subscribe`, then
    :meth:`receive` decoded messages."""

    def __init__(self, url: str, *, timeout: float = 10.0) -> None:
        self._connection = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None)
        self.server_info: dict[str, Any] = {}
        #: topic -> the advertised channel (schema decoded into ``types``).
        self.channels: dict[str, dict[str, Any]] = {}
        self.times: list[int] = []
        #: The server's status messages (``op: status``), in order.
        self.statuses: list[dict[str, Any]] = []
        self._subs: dict[int, dict[str, Any]] = {}

    def __enter__(self) -> FoxgloveClient:
        self.ws = self._connection.__enter__()
        self.subprotocol = self.ws.subprotocol
        return self

    def __exit__(self, *exc: Any) -> None:
        self._connection.__exit__(*exc)

    def read_advertised(self, topics: set[str], timeout: float = 10.0) -> None:
        """Read until serverInfo came and every topic of ``topics`` was advertised."""
        deadline = time.monotonic() + timeout
        while not (self.server_info and topics <= set(self.channels)):
            self._handle(self.ws.recv(timeout=max(0.01, deadline - time.monotonic())))

    def subscribe(self, topics: list[str]) -> None:
        subs = []
        for i, topic in enumerate(topics, start=len(self._subs) + 1):
            self._subs[i] = self.channels[topic]
            subs.append({"id": i, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def receive(self, timeout: float = 20.0) -> list[tuple[str, int, dict[str, Any]]]:
        """(topic, log time ns, decoded message) of every message until the server closes the connection."""
        from websockets.exceptions import ConnectionClosed

        got: list[tuple[str, int, dict[str, Any]]] = []
        deadline = time.monotonic() + timeout
        try:
            while time.monotonic() < deadline:
                item = self._handle(self.ws.recv(timeout=max(0.01, deadline - time.monotonic())))
                if item is not None:
                    got.append(item)
        except ConnectionClosed:
            pass
        return got

    def _handle(self, frame: str | bytes) -> tuple[str, int, dict[str, Any]] | None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "serverInfo":
                self.server_info = msg
            elif msg["op"] == "status":
                self.statuses.append(msg)
            elif msg["op"] == "advertise":
                for ch in msg["channels"]:
                    ch = dict(ch)
                    if ch.get("schemaEncoding") == "protobuf":
                        ch["types"] = message_types(base64.b64decode(ch["schema"]))
                    self.channels[ch["topic"]] = ch
            return None
        if frame[0] == 2:
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])
            return None
        if frame[0] != 1:
            return None
        sub, log_time = struct.unpack_from("<IQ", frame, 1)
        ch = self._subs[sub]
        return ch["topic"], log_time, decode(frame[13:], "." + ch["schemaName"], ch["types"])
