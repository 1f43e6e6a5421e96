"""JSON text: the canonical form every sender emits, and the strict parser of untrusted text.

:func:`parse` is the first half of the untrusted boundary (the second is
:func:`msgs_json.schemas.validate`): whatever the text, it raises nothing but :class:`MessageError`:
non-JSON, non-objects, NaN/Infinity (which ``json.loads`` would otherwise accept), numbers that
overflow to inf, duplicate keys, deep nesting, oversized text or bytes that are not UTF-8.

Nothing here imports rclpy.
"""

from __future__ import annotations

import json
import math
from typing import Any

from .fields import _show

__all__ = ["MAX_MESSAGE_BYTES", "MessageError", "canonical_json", "parse"]

#: Largest message accepted or produced, in UTF-8 bytes.
MAX_MESSAGE_BYTES = 1 << 20


class MessageError(ValueError):
    """A message cannot be encoded or decoded.

    The message is one line, starts with the schema (``"belief/1: "``) and names
    the offending field.
    """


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
