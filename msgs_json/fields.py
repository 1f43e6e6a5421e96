"""The field specs of the message schemas: validation with one-line complaints, and fast-check code.

Each spec describes one field of a message (type and range). :meth:`_Spec.check` is the strict
validation: it returns the value normalised to plain Python types, or raises :class:`_Invalid` naming
the field. :meth:`_Spec.emit` writes, into a :class:`_Code`, straight-line statements that return False
unless a value is what ``check`` returns unchanged; :mod:`msgs_json.fastcheck` compiles them. Both
are written next to each other so that a rule cannot change in one and not in the other.

The table of message kinds built from these specs is :data:`msgs_json.schemas._SCHEMAS`.
Nothing here imports rclpy.
"""

from __future__ import annotations

import contextlib
import math
import numbers
from typing import Any, Iterator, Mapping

import numpy as np

__all__ = ["MAX_LIST_LENGTH", "MAX_TEXT_LENGTH"]

#: Longest list field (rx messages, neighbour sensors, controls).
MAX_LIST_LENGTH = 10_000
#: Longest free-text field (status message, epoch reason).
MAX_TEXT_LENGTH = 1000

# Epochs and ids travel as JSON integers; beyond int64 they cannot be a real
# epoch and would not fit a ROS integer field downstream.
_INT_MAX = 2**63 - 1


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
    """Source text of one generated check function (see :func:`msgs_json.fastcheck.compile_fast_checks`)."""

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
