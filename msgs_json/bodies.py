"""Canonical message bodies by string formatting: what the nodes send every epoch, without a JSON encoder.

A *body* is ``canonical_json(payload)`` (:func:`msgs_json.canonical_json`) without its outer braces. Every
key of every schema sorts after ``"auth"``, so a signed message is ``'{"auth":{...},' + body + '}'`` and a
plain one ``'{' + body + '}'`` (:mod:`msgs_json.wire` puts them together). The world builds each epoch's rx
from :func:`rx_item` strings formatted once per belief (a belief goes into every neighbour's rx).

Nothing here imports rclpy.
"""

from __future__ import annotations

import json
from typing import Callable

from .jsontext import canonical_json

__all__ = ["canonical_body", "rx_item", "rx_body", "detect_body"]

# The canonical form of msgs_json.jsontext.canonical_json, as one encoder object.
_dumps = json.JSONEncoder(sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False).encode


# Canonical JSON (msgs_json.canonical_json) of a fast_valid payload, without the outer braces, built by
# string formatting for the kinds every epoch carries. float repr is what json writes for a float, and
# every key of every schema sorts after "auth", so a signed message is '{"auth":{...},' + body + '}'.
def _floats(values: list) -> str:
    return "[" + ",".join(repr(v) for v in values) + "]"


def _more(name: str, p: dict) -> str:
    """The several targets' field ``name`` with its comma (nothing with one target)."""
    return f'"{name}":{_floats(p[name])},' if name in p else ""


def _body_belief(p: dict) -> str:
    d_bar = f'"d_bar":{p["d_bar"]},' if "d_bar" in p else ""  # the hello's
    host = f'"host":{canonical_json(p["host"])},' if "host" in p else ""  # the hello's
    return (f'"belief":{p["belief"]!r},{d_bar}"epoch":{p["epoch"]},{host}{_more("more_beliefs", p)}'
            f'"schema":"belief/1","sender":{p["sender"]}')


def rx_item(sender: int, belief: float, more: list[float] | None = None) -> str:
    """One entry of an rx message's ``messages``, canonical: ``{"belief":<float>,"sender":<int>}``.

    ``more``: with several targets, the beliefs of targets 1..K-1 (``more_beliefs``).
    """
    if more is not None:
        return f'{{"belief":{belief!r},"more_beliefs":{_floats(more)},"sender":{sender}}}'
    return f'{{"belief":{belief!r},"sender":{sender}}}'


def rx_body(epoch: int, items: list[str], detected: bool | None = None, more: list[bool] | None = None) -> str:
    """The canonical body of an rx message whose ``messages`` are ``items`` (from :func:`rx_item`).

    ``detected`` (and ``more``, targets 1..K-1's): the epoch's detection carried in the rx (detect_in_rx).
    """
    if detected is None:
        return f'"epoch":{epoch},"messages":[{",".join(items)}],"schema":"rx/1"'
    return (f'"detected":{"true" if detected else "false"},"epoch":{epoch},"messages":[{",".join(items)}],'
            f'{_bools("more_detected", more)}"schema":"rx/1"')


def _bools(name: str, values: list[bool] | None) -> str:
    """The field ``name`` of booleans with its comma (nothing for None)."""
    return "" if values is None else f'"{name}":[' + ",".join("true" if d else "false" for d in values) + "],"


def detect_body(epoch: int, detected: bool, more: list[bool] | None = None) -> str:
    """The canonical body of a detect message (``more``: targets 1..K-1's, with several targets)."""
    return f'"detected":{"true" if detected else "false"},"epoch":{epoch},{_bools("more_detected", more)}"schema":"detect/1"'


def _body_rx(p: dict) -> str:
    return rx_body(p["epoch"], [rx_item(m["sender"], m["belief"], m.get("more_beliefs")) for m in p["messages"]],
                   p.get("detected"), p.get("more_detected"))


def _body_detect(p: dict) -> str:
    return detect_body(p["epoch"], p["detected"], p.get("more_detected"))


_BODIES: dict[str, Callable[[dict], str]] = {"belief": _body_belief, "rx": _body_rx, "detect": _body_detect}


def canonical_body(kind: str, payload: dict) -> str:
    """``canonical_json(payload)`` without its braces, for a payload :func:`~msgs_json.schemas.fast_valid` accepts."""
    body = _BODIES.get(kind)
    return body(payload) if body is not None else _dumps(payload)[1:-1]

