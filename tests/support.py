"""Helpers for tests that need no ROS: a fresh ROS domain id, and garbage for the subscribers.

Nothing here imports rclpy (std_msgs' message class is imported where a String is built, and it does not
import rclpy either), so pure tests can use it and ``pytest -m "not ros"`` never loads rclpy. The helpers
that need rclpy (a Context per test, an Inbox, the rogue node) are in tests/ros_support.py.
"""

from __future__ import annotations

import copy
import itertools
import json
import os
import secrets as _secrets
from typing import Any, Callable

from hypothesis import strategies as st

from msgs_json import MAX_MESSAGE_BYTES, SwarmKey, canonical_json, schema_id

_counter = itertools.count()


def fresh_domain_id() -> int:
    """A ROS domain id in [100, 199] not used earlier by this test process."""
    return 100 + (os.getpid() * 13 + next(_counter)) % 100


# ----------------------------------------------------------------------------
# Garbage for the subscribers (hypothesis strategies), and what a fuzz run counts.
#: Fuzz cases run and exceptions that escaped a callback, summed over the session's fuzz tests.
FUZZ = {"cases": 0, "crashes": 0}
#: A key nobody in the swarm holds.
WRONG_KEY = SwarmKey(b"\x5a" * 32)

JSON = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-2**70, max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12)
_BAD_EPOCHS = st.sampled_from([-1, -2**63, 2**63, 2**64, 1.5, 3.0, "3", True, False, None, [], {}])
_BAD_NUMBERS = st.sampled_from([float("nan"), float("inf"), -float("inf"), -0.1, 1.5, 2, -1, 1e308, True, "0.5",
                                None, [0.5]])


def sign_raw(key: SwarmKey, obj: dict, *, sender: str, epoch: Any, nonce: str | None = None,
             mac: str | None = None) -> str:
    """``obj`` with an ``auth`` block whose MAC is right for ``key`` (whatever the payload), or ``mac``."""
    o = dict(obj)
    o["auth"] = {"sender": sender, "epoch": epoch, "nonce": nonce or _secrets.token_hex(16)}
    try:
        o["auth"]["mac"] = mac or key.mac(canonical_json(o).encode("ascii"))
        return canonical_json(o)
    except (ValueError, TypeError):  # NaN or infinity: no canonical form, so no real MAC either
        o["auth"]["mac"] = mac or _secrets.token_hex(32)
        return json.dumps(o, allow_nan=True)


@st.composite
def _mutated(draw: Any, obj: dict) -> dict:
    obj = copy.deepcopy(obj)
    kind = obj["schema"].split("/")[0]
    fields = [k for k in obj if k not in ("schema", "epoch")]
    op = draw(st.sampled_from(["schema", "drop", "extra", "field", "epoch", "nested", "number"]))
    if op == "schema":
        bad = draw(st.sampled_from([None, 1, "", f"{kind}/2", f"{kind}/0", f"{kind}/1 ", "rx/1" if kind != "rx"
                                    else "detect/1", "DROP"]))
        if bad == "DROP":
            del obj["schema"]
        else:
            obj["schema"] = bad
    elif op == "drop":
        del obj[draw(st.sampled_from(sorted(obj)))]
    elif op == "extra":
        obj[draw(st.sampled_from(["extra", "auth", "Schema", "epoch2"]))] = draw(JSON)
    elif op == "field" and fields:
        obj[draw(st.sampled_from(fields))] = draw(JSON)
    elif op == "epoch":
        obj["epoch"] = draw(_BAD_EPOCHS)
    else:
        # Inside lists: an element's field, or a number, goes wrong.
        lists = [k for k in fields if isinstance(obj[k], list) and obj[k]]
        nums = [k for k in fields if isinstance(obj[k], float)]
        if lists and (op == "nested" or not nums):
            k = draw(st.sampled_from(lists))
            i = draw(st.integers(0, len(obj[k]) - 1))
            item = obj[k][i]
            if isinstance(item, dict):
                f = draw(st.sampled_from(sorted(item)))
                item[f] = draw(_BAD_NUMBERS | JSON)
            elif isinstance(item, list):
                item[draw(st.integers(0, len(item) - 1))] = draw(_BAD_NUMBERS)
            else:
                obj[k][i] = draw(_BAD_NUMBERS | JSON)
        elif nums:
            obj[draw(st.sampled_from(nums))] = draw(_BAD_NUMBERS)
        else:
            obj["schema"] = None
    return obj


_OVERSIZED: dict[str, str] = {}


def _oversized(kind: str) -> str:
    if kind not in _OVERSIZED:
        _OVERSIZED[kind] = json.dumps({"schema": schema_id(kind), "epoch": 1, "pad": "x" * (MAX_MESSAGE_BYTES + 10)})
    return _OVERSIZED[kind]


@st.composite
def garbage(draw: Any, kind: str, base: Any, *, key: SwarmKey | None, sender: str) -> tuple[str, Any]:
    """(label, msg): what a subscription of a ``kind`` topic might be handed that it must not act on.

    ``base`` draws a *valid* payload (with ``schema``) of an epoch the node must ignore (stale, repeated
    or from the future); ``key`` is the topic key (None: plain topics); ``sender`` the name the real
    sender signs with. ``msg`` is serialized bytes (a raw subscription's sample) or a std_msgs/String.
    """
    from std_msgs.msg import String

    from msgs_json.cdr import to_cdr

    case = draw(st.sampled_from(["text", "bytes", "cdr-garbage", "json", "oversized", "mutated", "mutated",
                                 "mutated", "wrong-epoch"]))
    if case == "bytes":
        return case, draw(st.binary(max_size=64))
    if case == "cdr-garbage":
        # A serialized String with a lying length, a missing terminator or bad UTF-8.
        body = draw(st.binary(min_size=0, max_size=24))
        n = draw(st.integers(0, 40))
        return case, b"\x00\x01\x00\x00" + n.to_bytes(4, "little") + body
    if case == "text":
        text = draw(st.text(max_size=200))
    elif case == "json":
        text = json.dumps(draw(JSON), allow_nan=True)
    elif case == "oversized":
        text = _oversized(kind)
    else:
        obj = base(draw)
        epoch = obj["epoch"]
        if case == "mutated":
            obj = draw(_mutated(obj))
        mode = draw(st.sampled_from(["unsigned", "forged", "wrong-key", "signed", "signed"])) if key else "plain"
        case = f"{case}:{mode}"
        if mode in ("plain", "unsigned"):
            text = json.dumps(obj, allow_nan=True, sort_keys=draw(st.booleans()))
        elif mode == "forged":
            text = sign_raw(key, obj, sender=sender, epoch=epoch, mac=_secrets.token_hex(32))
        elif mode == "wrong-key":
            text = sign_raw(WRONG_KEY, obj, sender=sender, epoch=epoch)
        else:
            text = sign_raw(key, obj, sender=sender, epoch=epoch)
    return case, (to_cdr(text) if draw(st.booleans()) else String(data=text))


def feed(callback: Callable[[Any], None], msg: Any) -> bool:
    """Hand ``msg`` to a subscription callback; True if an exception escaped (a crash), counted in FUZZ."""
    FUZZ["cases"] += 1
    try:
        callback(msg)
    except Exception:  # noqa: BLE001 - counting crashes is the point
        FUZZ["crashes"] += 1
        return True
    return False
