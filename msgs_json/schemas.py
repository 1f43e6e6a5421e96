"""Versioned JSON schemas of the messages the swarm exchanges over std_msgs/String.

Every message is a JSON object whose ``"schema"`` field is ``"<kind>/<version>"``.
The payload fields of each kind are described by a small table of field specs
(name -> type and range) that is checked on :func:`encode` and on every
:func:`decode`. No jsonschema dependency: the rules here are few and the error
messages must be one line naming the field.

Decoding is the boundary with untrusted input, so :func:`decode` raises nothing but
:class:`MessageError`, whatever the text: non-JSON, non-objects, NaN/Infinity
(which ``json.loads`` would otherwise accept), numbers that overflow to inf,
duplicate keys, deep nesting, oversized text, wrong or missing schema, missing or
extra fields, wrong types (a bool is not an int) and out-of-range values.

Nothing here imports rclpy.
"""

from __future__ import annotations

import contextlib
import json
import math
import numbers
from typing import Any, Callable, Iterator, Mapping

import numpy as np

__all__ = [
    "KINDS",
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

#: Largest message accepted or produced, in UTF-8 bytes.
MAX_MESSAGE_BYTES = 1 << 20
#: Longest list field (rx messages, neighbour sensors, controls).
MAX_LIST_LENGTH = 10_000
#: Longest free-text field (status message, epoch reason).
MAX_TEXT_LENGTH = 1000
#: Mission states of status/1.
STATES = ("waiting", "navigating", "reached", "failed")

# Epochs and ids travel as JSON integers; beyond int64 they cannot be a real
# epoch and would not fit a ROS integer field downstream.
_INT_MAX = 2**63 - 1


class MessageError(ValueError):
    """A message cannot be encoded or decoded.

    The message is one line, starts with the schema (``"belief/1: "``) and names
    the offending field.
    """


class _Invalid(Exception):
    """A field failed its spec; carries the field path and the complaint."""

    def __init__(self, path: str, problem: str) -> None:
        super().__init__(path, problem)
        self.path = path
        self.problem = problem


def _show(value: Any) -> str:
    """Short, one-line description of an offending value."""
    if isinstance(value, (dict, list, tuple, np.ndarray)) or value is None:
        return "null" if value is None else type(value).__name__
    try:
        text = repr(value)
    except Exception:  # e.g. an int too long to print: never fail while reporting
        return type(value).__name__
    if len(text) > 40:
        text = text[:37] + "..."
    text = text.replace("\n", "\\n")
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        return f"{text} ({type(value).__name__})"
    return text


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def _fmt(bound: float) -> str:
    return f"{bound:g}"


# ----------------------------------------------------------------------------
# Field specs. Each ``check`` returns the value normalised to plain Python types
# (so numpy scalars and arrays are accepted on encode) or raises _Invalid.
class _Spec:
    def check(self, value: Any, path: str) -> Any:  # pragma: no cover - interface
        raise NotImplementedError

    def emit(self, var: str, code: "_Code") -> None:  # pragma: no cover - interface
        """Append to ``code`` the statements that return False unless ``var`` is what :meth:`check`
        returns unchanged, as plain JSON types (see :func:`fast_valid`)."""
        raise NotImplementedError


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_))


class _Int(_Spec):
    def __init__(self, *, lo: int = 0, hi: int = _INT_MAX) -> None:
        self.lo, self.hi = lo, hi

    def check(self, value: Any, path: str) -> int:
        if _is_bool(value) or not isinstance(value, numbers.Integral):
            raise _Invalid(path, f"must be an integer, got {_show(value)}")
        value = int(value)
        if value < self.lo:
            raise _Invalid(path, f"must be >= {self.lo}, got {_show(value)}")
        if value > self.hi:
            raise _Invalid(path, f"must be <= {self.hi}, got {_show(value)}")
        return value

    def emit(self, var: str, code: "_Code") -> None:
        code.fail(f"type({var}) is not int or not {self.lo} <= {var} <= {self.hi}")


class _Float(_Spec):
    def __init__(self, *, lo: float = -math.inf, hi: float = math.inf) -> None:
        self.lo, self.hi = lo, hi

    def check(self, value: Any, path: str) -> float:
        if _is_bool(value) or not isinstance(value, numbers.Real):
            raise _Invalid(path, f"must be a number, got {_show(value)}")
        try:
            value = float(value)
        except (OverflowError, ValueError):  # an int too large for a double
            raise _Invalid(path, f"must be a finite number, got {_show(value)}") from None
        if not math.isfinite(value):
            raise _Invalid(path, f"must be finite, got {_show(value)}")
        if value < self.lo or value > self.hi:
            if math.isinf(self.hi):
                raise _Invalid(path, f"must be >= {_fmt(self.lo)}, got {_show(value)}")
            if math.isinf(self.lo):
                raise _Invalid(path, f"must be <= {_fmt(self.hi)}, got {_show(value)}")
            raise _Invalid(path, f"must be in [{_fmt(self.lo)}, {_fmt(self.hi)}], got {_show(value)}")
        return value

    def emit(self, var: str, code: "_Code") -> None:
        # A JSON float only (an int is valid but check() makes it a float); the chained comparison also
        # refuses NaN, and with an infinite bound infinity.
        lo = "-_inf <" if math.isinf(self.lo) else f"{self.lo!r} <="
        hi = "< _inf" if math.isinf(self.hi) else f"<= {self.hi!r}"
        code.fail(f"type({var}) is not float or not {lo} {var} {hi}")


class _Bool(_Spec):
    def check(self, value: Any, path: str) -> bool:
        if not _is_bool(value):
            raise _Invalid(path, f"must be a boolean, got {_show(value)}")
        return bool(value)

    def emit(self, var: str, code: "_Code") -> None:
        code.fail(f"type({var}) is not bool")


class _Str(_Spec):
    def __init__(self, *, max_len: int = MAX_TEXT_LENGTH) -> None:
        self.max_len = max_len

    def check(self, value: Any, path: str) -> str:
        if not isinstance(value, str):
            raise _Invalid(path, f"must be a string, got {_show(value)}")
        if len(value) > self.max_len:
            raise _Invalid(path, f"must be at most {self.max_len} characters, got {len(value)}")
        return str(value)

    def emit(self, var: str, code: "_Code") -> None:
        code.fail(f"type({var}) is not str or len({var}) > {self.max_len}")


class _Enum(_Spec):
    def __init__(self, values: tuple[str, ...]) -> None:
        self.values = values

    def check(self, value: Any, path: str) -> str:
        if not isinstance(value, str) or value not in self.values:
            raise _Invalid(path, f"must be one of {'|'.join(self.values)}, got {_show(value)}")
        return str(value)

    def emit(self, var: str, code: "_Code") -> None:
        code.fail(f"type({var}) is not str or {var} not in {self.values!r}")


def _as_sequence(value: Any, path: str, what: str) -> list | tuple | np.ndarray:
    if not isinstance(value, (list, tuple, np.ndarray)):
        raise _Invalid(path, f"must be {what}, got {_show(value)}")
    if isinstance(value, np.ndarray) and value.ndim == 0:
        raise _Invalid(path, f"must be {what}, got a 0-d array")
    return value


class _Tuple(_Spec):
    """Fixed-length list, e.g. [x, y, yaw]."""

    def __init__(self, *items: _Spec) -> None:
        self.items = items

    def check(self, value: Any, path: str) -> list:
        n = len(self.items)
        value = _as_sequence(value, path, f"a list of {n} numbers")
        if len(value) != n:
            raise _Invalid(path, f"must be a list of {n} numbers, got {len(value)} entries")
        return [spec.check(v, f"{path}[{i}]") for i, (spec, v) in enumerate(zip(self.items, value))]

    def emit(self, var: str, code: "_Code") -> None:
        code.fail(f"type({var}) is not list or len({var}) != {len(self.items)}")
        for i, spec in enumerate(self.items):
            item = code.name()
            code.line(f"{item} = {var}[{i}]")
            spec.emit(item, code)


class _List(_Spec):
    def __init__(self, item: _Spec, *, max_len: int = MAX_LIST_LENGTH) -> None:
        self.item, self.max_len = item, max_len

    def check(self, value: Any, path: str) -> list:
        value = _as_sequence(value, path, "a list")
        if len(value) > self.max_len:
            raise _Invalid(path, f"must have at most {self.max_len} entries, got {len(value)}")
        item = self.item
        return [item.check(v, f"{path}[{i}]") for i, v in enumerate(value)]

    def emit(self, var: str, code: "_Code") -> None:
        code.fail(f"type({var}) is not list or len({var}) > {self.max_len}")
        item = code.name()
        with code.block(f"for {item} in {var}:"):
            self.item.emit(item, code)


class _Nullable(_Spec):
    def __init__(self, inner: _Spec) -> None:
        self.inner = inner

    def check(self, value: Any, path: str) -> Any:
        return None if value is None else self.inner.check(value, path)

    def emit(self, var: str, code: "_Code") -> None:
        with code.block(f"if {var} is not None:"):
            self.inner.emit(var, code)


class _Object(_Spec):
    """A JSON object with exactly the listed fields: missing and extra both fail.

    ``optional`` fields may be absent (and are then absent from the result too); when present they
    are checked like the others.
    """

    def __init__(self, fields: Mapping[str, _Spec], optional: Mapping[str, _Spec] | None = None) -> None:
        self.fields = dict(fields)
        self.optional = dict(optional or {})
        self._all = {**self.fields, **self.optional}

    def check(self, value: Any, path: str) -> dict:
        if not isinstance(value, Mapping):
            raise _Invalid(path or "message", f"must be an object, got {_show(value)}")
        for name in self.fields:
            if name not in value:
                raise _Invalid(_join(path, name), "required field missing")
        if len(value) != len(self.fields):
            for name in value:
                if name not in self._all:
                    label = name if isinstance(name, str) else _show(name)
                    if len(label) > 40:
                        label = label[:37] + "..."
                    raise _Invalid(_join(path, label), "unexpected field")
        out = {name: spec.check(value[name], _join(path, name)) for name, spec in self.fields.items()}
        for name, spec in self.optional.items():
            if name in value:
                out[name] = spec.check(value[name], _join(path, name))
        return out

    def emit(self, var: str, code: "_Code", *, schema: str | None = None) -> None:
        # A missing field reads as _absent, which every spec refuses (a null too: it is not None); the
        # length check then leaves no room for an extra field. ``schema``: the top level's "schema" value.
        n = len(self.fields) + (schema is not None)
        if not self.optional:
            code.fail(f"type({var}) is not dict or len({var}) != {n}")
        else:
            code.fail(f"type({var}) is not dict")
        if schema is not None:
            code.fail(f"{var}.get('schema') != {schema!r}")
        for name, spec in self.fields.items():
            field = code.name()
            code.line(f"{field} = {var}.get({name!r}, _absent)")
            spec.emit(field, code)
        if self.optional:
            count = code.name()
            code.line(f"{count} = {n}")
            for name, spec in self.optional.items():
                field = code.name()
                code.line(f"{field} = {var}.get({name!r}, _absent)")
                with code.block(f"if {field} is not _absent:"):
                    code.line(f"{count} += 1")
                    spec.emit(field, code)
            code.fail(f"len({var}) != {count}")


class _Code:
    """Source text of one generated check function (see :func:`_compile_fast_check`)."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self._indent = 1
        self._names = 0

    def name(self) -> str:
        self._names += 1
        return f"v{self._names}"

    def line(self, text: str) -> None:
        self.lines.append("    " * self._indent + text)

    def fail(self, condition: str) -> None:
        self.line(f"if {condition}:")
        self.lines.append("    " * (self._indent + 1) + "return False")

    @contextlib.contextmanager
    def block(self, header: str) -> Iterator[None]:
        self.line(header)
        self._indent += 1
        try:
            yield
        finally:
            self._indent -= 1


_EPOCH = _Int()
_PROB = _Float(lo=0.0, hi=1.0)
_NUM = _Float()
_XY = _Tuple(_NUM, _NUM)

# kind -> (version, payload fields other than "schema").
_SCHEMAS: dict[str, tuple[int, _Object]] = {
    "belief": (1, _Object({"sender": _Int(), "epoch": _EPOCH, "belief": _PROB})),
    "rx": (1, _Object({
        "epoch": _EPOCH,
        "messages": _List(_Object({"sender": _Int(), "belief": _PROB})),
    })),
    "detect": (1, _Object({"epoch": _EPOCH, "detected": _Bool()})),
    "neighbours": (1, _Object({
        "epoch": _EPOCH,
        "pose": _Tuple(_NUM, _NUM, _NUM),
        "sensors": _List(_Object({"rel": _XY, "belief": _PROB})),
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
    })),
    "status": (1, _Object({
        "epoch": _EPOCH,
        "state": _Enum(STATES),
        "waypoint_belief": _Float(lo=0.0),
        "waypoint": _Nullable(_XY),
        "message": _Str(),
    })),
    "epoch": (1, _Object({"epoch": _EPOCH, "done": _Bool(), "reason": _Str()})),
}

#: Message kinds, in the order of the design document.
KINDS: tuple[str, ...] = tuple(_SCHEMAS)
_BY_SCHEMA = {f"{kind}/{version}": kind for kind, (version, _) in _SCHEMAS.items()}
#: Every name a message's top level may hold: the fields of every kind, "schema", and "auth" (signed).
TOP_LEVEL_FIELDS = frozenset({"schema", "auth"}.union(*(set(obj._all) for _, obj in _SCHEMAS.values())))


# ----------------------------------------------------------------------------
# The fast checks are generated from the same table as validate(): one description of every message.
# Straight-line code rather than a walk of the spec objects, because it runs on every message the nodes
# receive and send (an rx holds up to d_bar beliefs); the table is fixed, so this happens once, at import.
_absent = object()


def _compile_fast_check(kind: str) -> tuple[Callable[[Any], bool], str]:
    version, obj = _SCHEMAS[kind]
    code = _Code()
    obj.emit("p", code, schema=f"{kind}/{version}")
    code.line("return True")
    source = "\n".join([f"def fast_{kind}(p, _absent=_absent, _inf=_inf):", *code.lines])
    namespace: dict[str, Any] = {"_absent": _absent, "_inf": math.inf}
    exec(compile(source, f"<msgs_json.schemas fast check of {kind}>", "exec"), namespace)  # noqa: S102
    return namespace[f"fast_{kind}"], source


_FAST = {kind: _compile_fast_check(kind) for kind in _SCHEMAS}
_FAST_CHECKS: dict[str, Callable[[Any], bool]] = {kind: fn for kind, (fn, _) in _FAST.items()}
#: The generated source of each kind's fast check (to read what it does).
FAST_CHECK_SOURCE: dict[str, str] = {kind: src for kind, (_, src) in _FAST.items()}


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


def canonical_json(obj: Any) -> str:
    """Compact, key-sorted, ASCII JSON: the same value always gives the same bytes."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


# ----------------------------------------------------------------------------
# Parsing untrusted text.
class _Reject(Exception):
    """Raised from the json hooks; turned into a MessageError by parse()."""


def _reject_constant(name: str) -> Any:
    raise _Reject(f"{name} is not allowed")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 1e400 parses to inf
        raise _Reject(f"number {text[:40]} overflows to infinity")
    return value


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise _Reject(f"duplicate key {_show(key)}")
            seen.add(key)
    return out


def parse(text: Any, *, context: str = "message", max_bytes: int = MAX_MESSAGE_BYTES) -> dict[str, Any]:
    """Parse untrusted text into a JSON object, without checking any schema.

    Parameters
    ----------
    text : str or bytes
        The wire text (bytes must be UTF-8).
    context : str
        Prefix of error messages (the expected schema, e.g. ``"belief/1"``).
    max_bytes : int
        Largest accepted size in UTF-8 bytes.

    Returns
    -------
    dict
        The parsed object.

    Raises
    ------
    MessageError
        Whatever is wrong with ``text``; never anything else.
    """
    if isinstance(text, (bytes, bytearray, memoryview)):
        if len(text) > max_bytes:
            raise MessageError(f"{context}: message is {len(text)} bytes, limit {max_bytes}")
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise MessageError(f"{context}: not valid UTF-8 at byte {exc.start}") from None
    elif isinstance(text, str):
        # len() counts characters, a lower bound of the UTF-8 size: cheap first check.
        if len(text) > max_bytes:
            raise MessageError(f"{context}: message is over {max_bytes} bytes ({len(text)} characters)")
        try:
            size = len(text.encode("utf-8"))
        except UnicodeEncodeError:  # lone surrogates cannot have come off the wire
            raise MessageError(f"{context}: text is not encodable as UTF-8") from None
        if size > max_bytes:
            raise MessageError(f"{context}: message is {size} bytes, limit {max_bytes}")
    else:
        raise MessageError(f"{context}: text must be str or bytes, got {type(text).__name__}")
    try:
        obj = json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float,
                         object_pairs_hook=_unique_pairs)
    except _Reject as exc:
        raise MessageError(f"{context}: invalid JSON: {exc}") from None
    except json.JSONDecodeError as exc:
        raise MessageError(f"{context}: invalid JSON: {exc.msg} at char {exc.pos}") from None
    except RecursionError:
        raise MessageError(f"{context}: invalid JSON: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal beyond sys.get_int_max_str_digits()
        raise MessageError(f"{context}: invalid JSON: {str(exc).split(':')[0][:80]}") from None
    if not isinstance(obj, dict):
        raise MessageError(f"{context}: must be a JSON object, got {_json_type(obj)}")
    return obj


def _json_type(obj: Any) -> str:
    if obj is None:
        return "null"
    if isinstance(obj, bool):
        return "boolean"
    if isinstance(obj, (int, float)):
        return "number"
    if isinstance(obj, str):
        return "string"
    return "array" if isinstance(obj, list) else type(obj).__name__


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
