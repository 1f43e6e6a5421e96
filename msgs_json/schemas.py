"""Versioned JSON schemas of the messages the swarm exchanges over std_msgs/String.

Every message is a JSON object whose ``"schema"`` field is ``"<kind>/<version>"``.
The payload fields of each kind are described by one small table of field specs
(:mod:`msgs_json.fields`: name -> type and range) that is checked on :func:`encode` and
on every :func:`decode`, and from which the fast checks (:func:`fast_valid`,
:mod:`msgs_json.fastcheck`) are generated. No jsonschema dependency: the rules here are
few and the error messages must be one line naming the field.

Decoding is the boundary with untrusted input, so :func:`decode` raises nothing but
:class:`MessageError`, whatever the text: what :func:`msgs_json.jsontext.parse` refuses
(non-JSON, non-objects, NaN/Infinity, numbers that overflow to inf, duplicate keys, deep
nesting, oversized text), wrong or missing schema, missing or extra fields, wrong types
(a bool is not an int) and out-of-range values.

Nothing here imports rclpy.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from .fastcheck import compile_fast_checks
from .fields import (
    MAX_LIST_LENGTH,
    MAX_TEXT_LENGTH,
    _Bool,
    _Enum,
    _Float,
    _Int,
    _Invalid,
    _List,
    _Nullable,
    _Object,
    _show,
    _Str,
    _Tuple,
)
from .jsontext import MAX_MESSAGE_BYTES, MessageError, _json_type, canonical_json, parse

__all__ = [
    "KINDS",
    "MAX_CHANNELS",
    "MAX_LIST_LENGTH",
    "MAX_MESSAGE_BYTES",
    "MAX_TEXT_LENGTH",
    "STATES",
    "TOP_LEVEL_FIELDS",
    "MessageError",
    "canonical_json",
    "decode",
    "decode_any",
    "encode",
    "fast_valid",
    "kind_of",
    "parse",
    "schema_id",
    "validate",
]

#: Most targets (belief channels) a message carries.
MAX_CHANNELS = 64

#: Mission states of status/1.
STATES = ("waiting", "navigating", "reached", "failed")


_EPOCH = _Int()
_PROB = _Float(lo=0.0, hi=1.0)
_NUM = _Float()
_XY = _Tuple(_NUM, _NUM)
# Several targets (K > 1): a belief or a detection per target. Field ``belief`` / ``detected`` is target 0's,
# ``more_beliefs`` / ``more_detected`` hold targets 1..K-1's; absent with one target, so its messages are
# exactly the paper's.
_MORE_BELIEFS = _List(_PROB, max_len=MAX_CHANNELS - 1)

# kind -> (version, payload fields other than "schema").
_SCHEMAS: dict[str, tuple[int, _Object]] = {
    "belief": (1, _Object({"sender": _Int(), "epoch": _EPOCH, "belief": _PROB}, optional={
        # In the hello (epoch 0): the sensor's degree bound, so a world using another one can refuse it.
        "d_bar": _Int(lo=1),
        # In the hello: the sensor's process (host name / pid-token), so a world hearing one id from two
        # hosts in turn can say so.
        "host": _Str(max_len=64),
        "more_beliefs": _MORE_BELIEFS,
    })),
    "rx": (1, _Object({
        "epoch": _EPOCH,
        "messages": _List(_Object({"sender": _Int(), "belief": _PROB}, optional={"more_beliefs": _MORE_BELIEFS})),
    }, optional={
        # A world that sends the epoch's detection inside the rx (detect_in_rx): the detect/1 fields.
        "detected": _Bool(),
        "more_detected": _List(_Bool(), max_len=MAX_CHANNELS - 1),
    })),
    "detect": (1, _Object({"epoch": _EPOCH, "detected": _Bool()}, optional={
        "more_detected": _List(_Bool(), max_len=MAX_CHANNELS - 1),
    })),
    "neighbours": (1, _Object({
        "epoch": _EPOCH,
        "pose": _Tuple(_NUM, _NUM, _NUM),
        "sensors": _List(_Object({"rel": _XY, "belief": _PROB}, optional={"more_beliefs": _MORE_BELIEFS})),
    }, optional={
        # Several targets: the channels whose targets the robot has still to visit (the world's judgement).
        "unvisited": _List(_Int(hi=MAX_CHANNELS - 1), max_len=MAX_CHANNELS),
        # The odometry's covariance of (x, y, yaw), row-major 3 x 3: the closed-loop planner inflates by it.
        "pose_cov": _Tuple(*([_NUM] * 9)),
    })),
    "cmd": (1, _Object({
        "epoch": _EPOCH,
        "plan_id": _Int(),
        "controls": _List(_Tuple(_NUM, _NUM, _Float(lo=0.0))),
    }, optional={
        # The decision behind the controls, so the world can log what it executes (null while waiting).
        "waypoint": _Nullable(_XY),
        "waypoint_belief": _Float(lo=0.0),
        "plan_exact": _Bool(),
        # The surface's smoothing when the navigator chose it (rbf_smoothing auto), for results.json.
        "smoothing": _Float(lo=0.0),
        # Several targets: the channel the decision worked on.
        "channel": _Int(hi=MAX_CHANNELS - 1),
    })),
    "status": (1, _Object({
        "epoch": _EPOCH,
        "state": _Enum(STATES),
        "waypoint_belief": _Float(lo=0.0),
        "waypoint": _Nullable(_XY),
        "message": _Str(),
    })),
    "epoch": (1, _Object({"epoch": _EPOCH, "done": _Bool(), "reason": _Str()})),
    # The world's mission config, latched, for sensor hosts started by hand to check before they start:
    # a digest of the resolved scenario, its d_bar and size, and the key's fingerprint (never the key);
    # detect_in_rx (present only when true) says the world sends each detection inside the rx.
    "config": (1, _Object({"digest": _Str(max_len=64), "n_sensors": _Int(lo=1), "d_bar": _Int(lo=1),
                           "seed": _Int(), "key_fingerprint": _Nullable(_Str(max_len=64))},
                          optional={"detect_in_rx": _Bool()})),
}

#: Message kinds, in the order of the design document.
KINDS: tuple[str, ...] = tuple(_SCHEMAS)
_BY_SCHEMA = {f"{kind}/{version}": kind for kind, (version, _) in _SCHEMAS.items()}
#: Every name a message's top level may hold: the fields of every kind, "schema", and "auth" (signed).
TOP_LEVEL_FIELDS = frozenset({"schema", "auth"}.union(*(set(obj._all) for _, obj in _SCHEMAS.values())))

# The fast checks are generated from the same table as validate(): one description of every message.
_FAST_CHECKS: dict[str, Callable[[Any], bool]]
#: The generated source of each kind's fast check (to read what it does).
FAST_CHECK_SOURCE: dict[str, str]
_FAST_CHECKS, FAST_CHECK_SOURCE = compile_fast_checks(_SCHEMAS)


def fast_valid(kind: str, payload: Any) -> bool:
    """Whether ``payload`` (a parsed message including ``"schema"``) surely passes :func:`validate` unchanged.

    True only for plain JSON types that :func:`validate` returns as they are: a float field must hold a
    float (an int is valid, but validate makes it a float), an int field an int (no bool), lists are
    lists; no NaN, no infinity, no missing or extra field. False means "not sure" as well as "invalid":
    the caller then asks :func:`validate`. Generated from the same field table as :func:`validate`.
    """
    check = _FAST_CHECKS.get(kind)
    return check is not None and check(payload)


def _check_kind(kind: Any) -> str:
    if not isinstance(kind, str) or kind not in _SCHEMAS:
        raise MessageError(f"kind: must be one of {'|'.join(KINDS)}, got {_show(kind)}")
    return kind


def schema_id(kind: str) -> str:
    """The ``"schema"`` value of ``kind``, e.g. ``"belief/1"``."""
    kind = _check_kind(kind)
    return f"{kind}/{_SCHEMAS[kind][0]}"


def kind_of(obj: Mapping[str, Any]) -> str:
    """Kind named by the ``"schema"`` field of a parsed message.

    Raises
    ------
    MessageError
        If the field is missing, not a string, or names no known schema.
    """
    if "schema" not in obj:
        raise MessageError("message: schema: required field missing")
    schema = obj["schema"]
    if not isinstance(schema, str) or schema not in _BY_SCHEMA:
        raise MessageError(f"message: schema: must be one of {'|'.join(_BY_SCHEMA)}, got {_show(schema)}")
    return _BY_SCHEMA[schema]


def validate(kind: str, obj: Any) -> dict[str, Any]:
    """Check a parsed message against the schema of ``kind``.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    obj : Mapping
        The message, including its ``"schema"`` field.

    Returns
    -------
    dict
        The message normalised to plain Python types, including ``"schema"``.

    Raises
    ------
    MessageError
        Naming the first offending field.
    """
    sid = schema_id(kind)
    if not isinstance(obj, Mapping):
        raise MessageError(f"{sid}: must be a JSON object, got {_json_type(obj)}")
    if "schema" not in obj:
        raise MessageError(f"{sid}: schema: required field missing")
    if not isinstance(obj["schema"], str) or obj["schema"] != sid:
        raise MessageError(f"{sid}: schema: expected {sid!r}, got {_show(obj['schema'])}")
    body = {k: v for k, v in obj.items() if k != "schema"}
    try:
        out = _SCHEMAS[kind][1].check(body, "")
    except _Invalid as exc:
        raise MessageError(f"{sid}: {exc.path}: {exc.problem}") from None
    out["schema"] = sid
    return out


def encode(kind: str, payload: Mapping[str, Any], *, max_bytes: int = MAX_MESSAGE_BYTES) -> str:
    """Validate ``payload`` and serialise it as a ``kind`` message.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    payload : Mapping
        The payload fields; a ``"schema"`` field is optional and must then match.
        numpy scalars and arrays are accepted and written as plain JSON.
    max_bytes : int
        Largest message produced.

    Returns
    -------
    str
        Compact JSON with sorted keys (deterministic bytes), including ``"schema"``.

    Raises
    ------
    MessageError
        If a field is missing, extra, of the wrong type or out of range.
    """
    sid = schema_id(kind)
    if not isinstance(payload, Mapping):
        raise MessageError(f"{sid}: payload must be a mapping, got {type(payload).__name__}")
    obj = dict(payload)
    obj.setdefault("schema", sid)
    text = canonical_json(validate(kind, obj))
    if len(text) > max_bytes:  # ASCII output: characters are bytes
        raise MessageError(f"{sid}: message is {len(text)} bytes, limit {max_bytes}")
    return text


def decode(kind: str, text: str | bytes, *, max_bytes: int = MAX_MESSAGE_BYTES) -> dict[str, Any]:
    """Parse and validate a ``kind`` message.

    Parameters
    ----------
    kind : str
        The expected kind, one of :data:`KINDS`.
    text : str or bytes
        Untrusted wire text.
    max_bytes : int
        Largest accepted size in UTF-8 bytes.

    Returns
    -------
    dict
        The payload including ``"schema"``, as plain Python types.

    Raises
    ------
    MessageError
        For any bad input; never anything else.
    """
    sid = schema_id(kind)
    return validate(kind, parse(text, context=sid, max_bytes=max_bytes))


def decode_any(text: str | bytes, *, max_bytes: int = MAX_MESSAGE_BYTES) -> tuple[str, dict[str, Any]]:
    """Parse and validate a message of whatever kind its ``"schema"`` names.

    Returns
    -------
    (kind, payload)
        ``payload`` as :func:`decode` returns it.

    Raises
    ------
    MessageError
        For any bad input; never anything else.
    """
    obj = parse(text, max_bytes=max_bytes)
    kind = kind_of(obj)
    return kind, validate(kind, obj)
