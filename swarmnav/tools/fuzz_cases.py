"""Fuzz cases for the swarm's subscribers: random garbage, and structure-aware mutants of signed texts.

Hypothesis strategies, shared by the fuzz tests (tests/support.py re-exports them) and by
``python -m swarmnav.tools.fuzz``, which runs them at volume against real nodes. Nothing here imports
rclpy (std_msgs' String class is imported where one is built; it does not load rclpy), so the pure
pieces are tested without ROS.

* :func:`garbage`: what a subscription of a topic might be handed that it must not act on (random text
  and bytes, bad CDR, JSON near the schema, mutated payloads plain, unsigned, forged, under a wrong key
  or genuinely signed).
* :func:`signed_mutant`: the structure-aware fuzz of the signed fast path. The fuzzer holds the topic key:
  a mutated payload signed afresh, a genuine signed text mutated byte-wise with its MAC recomputed the
  way the fast path checks it (:func:`resign`), or the same mutation with the MAC left as it was.
* :func:`genuinely_signed`: the oracle, whether a text carries a MAC the key made for it (under the fast
  path's rule or the strict path's), independent of how the case was made.

Needs hypothesis (the ``test`` extra).
"""

from __future__ import annotations

import copy
import json
import re
import secrets as _secrets
from typing import Any

from hypothesis import strategies as st

from msgs_json import MAX_MESSAGE_BYTES, SwarmKey, canonical_json, schema_id

__all__ = ["JSON", "WRONG_KEY", "sign_raw", "garbage", "mutated_payload", "mutate_text", "resign",
           "genuinely_signed", "signed_mutant", "MUTANT_KINDS"]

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
def mutated_payload(draw: Any, obj: dict) -> dict:
    """A copy of the payload ``obj`` (with ``schema``) with one thing wrong: schema, a field, the epoch, a number."""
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
            obj = draw(mutated_payload(obj))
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




# ----------------------------------------------------------------------------
# Structure-aware mutants of signed texts.
# The mac field as the fast path finds it (msgs_json.wire._SIGNED_HEAD): the MAC covers the text without it.
_MAC_FIELD = re.compile(r'"mac":"([0-9a-f]{64})",')
# Characters that break or bend JSON, its numbers and its strings.
_JSONISH = st.sampled_from(list('0123456789.-+eE"{}[],: \\tfnulrsaxE') + ["\u00e9", "\ud800", "\x00", "\n", "1e999",
                                                                           "NaN", "-0", "true", "null", '\\u0022'])
MUTANT_KINDS = ("payload:resigned", "text:resigned", "text:kept-mac")


def resign(key: SwarmKey, text: str) -> str:
    """``text`` with its first ``"mac":"<hex>",`` field set to the MAC of the rest of the text under ``key``.

    The fast path's rule (the MAC covers the bytes as received, less that field), applied to any text: a
    text without such a field, or not ASCII, is returned unchanged.
    """
    m = _MAC_FIELD.search(text)
    if m is None or not text.isascii():
        return text
    mac = key.mac((text[:m.start()] + text[m.end():]).encode("ascii"))
    return f"{text[:m.start(1)]}{mac}{text[m.end(1):]}"


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise ValueError("duplicate key")
    return out


def genuinely_signed(key: SwarmKey, text: Any) -> bool:
    """Whether ``text`` carries a MAC that ``key`` made for it.

    True if its ``auth.mac`` is the MAC of the text less its mac field (the fast path's rule, see
    :func:`resign`), or of the canonical message without ``auth.mac`` (the strict path's, as
    :func:`msgs_json.auth.sign` makes it; duplicate keys, NaN or infinity: no canonical form). Only the
    key's holder can make either, so what is not genuine and yet accepted is a forgery.
    """
    if type(text) is not str:
        return False
    m = _MAC_FIELD.search(text)
    if m is not None and text.isascii() and resign(key, text) == text:
        return True
    try:
        obj = json.loads(text, object_pairs_hook=_no_duplicates)
        auth = obj["auth"]
        mac = auth.pop("mac")
        return type(mac) is str and key.mac(canonical_json(obj).encode("ascii")) == mac
    except (ValueError, TypeError, KeyError, AttributeError, RecursionError):
        return False


@st.composite
def mutate_text(draw: Any, text: str) -> str:
    """``text`` after 1 to 3 character-level edits: replace, delete, insert or duplicate a span, bump a digit,
    swap neighbours, change case, add white space, or truncate. May return ``text`` itself (an edit that
    undoes another); callers that need a change check."""
    for _ in range(draw(st.integers(1, 3))):
        n = len(text)
        if n == 0:
            return draw(_JSONISH)
        i = draw(st.integers(0, n - 1))
        op = draw(st.sampled_from(["replace", "delete", "insert", "duplicate", "digit", "swap", "case", "space",
                                   "truncate"]))
        if op == "replace":
            text = text[:i] + draw(_JSONISH | st.characters()) + text[i + 1:]
        elif op == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 8)):]
        elif op == "insert":
            text = text[:i] + draw(_JSONISH | st.text(max_size=4)) + text[i:]
        elif op == "duplicate":
            j = min(n, i + draw(st.integers(1, 40)))
            text = text[:j] + text[i:j] + text[j:]
        elif op == "digit":
            digits = [k for k, c in enumerate(text) if c in "0123456789"]  # not isdigit: "³" is one
            if digits:
                k = draw(st.sampled_from(digits))
                text = text[:k] + str((int(text[k]) + draw(st.integers(1, 9))) % 10) + text[k + 1:]
        elif op == "swap" and i + 1 < n:
            text = text[:i] + text[i + 1] + text[i] + text[i + 2:]
        elif op == "case":
            text = text[:i] + text[i].swapcase() + text[i + 1:]
        elif op == "space":
            text = text[:i] + draw(st.sampled_from([" ", "\n", "\t", "\r"])) + text[i:]
        else:
            text = text[:i]
    return text


@st.composite
def signed_mutant(draw: Any, kind: str, base: Any, *, key: SwarmKey, sender: str) -> tuple[str, Any]:
    """(label, msg): a structure-aware fuzz case of the signed fast path of a ``kind`` topic under ``key``.

    Labels (:data:`MUTANT_KINDS`): ``payload:resigned`` (a :func:`mutated_payload` of ``base`` signed by
    ``key``: a valid MAC over an invalid payload), ``text:resigned`` (a genuine signed text of ``base``,
    mutated by :func:`mutate_text`, its MAC recomputed by :func:`resign`: a valid MAC over mangled
    bytes) and ``text:kept-mac`` (the same mutation with the original MAC, which no longer fits unless the
    mutation only re-formatted the text). ``msg`` is a std_msgs/String or its CDR bytes, as in
    :func:`garbage`. Whether a case is genuinely signed is :func:`genuinely_signed`'s to say.
    """
    from std_msgs.msg import String

    from msgs_json.cdr import to_cdr

    label = draw(st.sampled_from(MUTANT_KINDS))
    obj = base(draw)
    epoch = obj["epoch"]
    # The nonce is drawn, not random: the text is then a function of the draws, which hypothesis requires
    # of the draws that follow (the mutations depend on the text).
    nonce = draw(st.binary(min_size=16, max_size=16)).hex()
    if label == "payload:resigned":
        text = sign_raw(key, draw(mutated_payload(obj)), sender=sender, epoch=epoch, nonce=nonce)
    else:
        text = draw(mutate_text(sign_raw(key, obj, sender=sender, epoch=epoch, nonce=nonce)))
        if label == "text:resigned":
            text = resign(key, text)
    if draw(st.booleans()):
        try:
            return label, to_cdr(text)
        except UnicodeEncodeError:  # a lone surrogate: no CDR form, but a String can still hold it
            pass
    return label, String(data=text)
