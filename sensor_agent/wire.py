"""What the swarm's nodes put on the wire and take off it: per-topic keys, codecs, rejection bookkeeping.

Every JSON topic of a node gets its own :class:`msgs_json.auth.Codec`. With a swarm key configured each
codec signs and verifies with a *topic key* derived from the swarm key (:func:`topic_key`), so a message
is authentic on the one topic it was signed for: a captured rx of sensor 3 re-published on sensor 5's rx
topic fails its MAC like any forgery (the payload of rx and detect does not name its recipient, so the
swarm key alone would let an outsider cross-replay them). Without a key the codecs are plain
(:func:`msgs_json.decode`), as before.

:class:`Wire` counts what it drops, by reason (``"rx:unsigned"``, ``"rx:forged"``, ``"rx:replayed"``,
``"rx:messages"``, ...) and by the :class:`~msgs_json.auth.Verifier` outcome, and rate-limits its
warnings: at most one per kind of message per ``warn_period`` seconds, the rest are only counted.

Nothing here imports rclpy.
"""

from __future__ import annotations

import math
import re
import secrets
import time
from collections import Counter
from typing import Any, Callable, Mapping

from msgs_json import MessageError, SwarmKey, canonical_json, encode, schema_id
from msgs_json.auth import Codec

__all__ = ["Wire", "topic_key", "reject_reason", "COUNTER_KEYS", "add_counters"]

#: The outcome counters of :attr:`msgs_json.auth.Codec.counters`.
COUNTER_KEYS = ("accepted", "rejected_unsigned", "rejected_forged", "rejected_replayed", "rejected_invalid")
# Counter keys name the topic leaf: a belief message travels on sensors/s<id>/tx.
_LABELS = {"belief": "tx"}
_AUTH_REASONS = {"rejected_unsigned": "unsigned", "rejected_forged": "forged", "rejected_replayed": "replayed"}
# Domain separation: a topic key is never equal to an HMAC the swarm key produces for a message.
_TOPIC_LABEL = b"swarmnav topic key/1\x00"


def topic_key(key: SwarmKey, topic: str) -> SwarmKey:
    """The key that signs ``topic``'s messages: HMAC-SHA256(swarm key, label + topic), 32 bytes.

    ``topic`` is the node's relative topic name (``"sensors/s3/rx"``, ``"robot/cmd"``), the same for
    sender and receiver whatever the namespace.
    """
    if not isinstance(key, SwarmKey):
        raise ValueError(f"key: expected a SwarmKey, got {type(key).__name__}")
    if not isinstance(topic, str) or not topic:
        raise ValueError(f"topic: expected a non-empty string, got {topic!r}")
    return SwarmKey(bytes.fromhex(key.mac(_TOPIC_LABEL + topic.encode("utf-8"))))


def reject_reason(kind: str, exc: Exception) -> str:
    """A bounded counter key for a dropped message: ``"<kind>:<field>"``, or ``"<kind>:message"``.

    The field is the first path element a :class:`MessageError` names (``"rx/1: messages[0].belief: ..."``
    -> ``"rx:messages"``); unparsable text, duplicate keys and the like count as ``message``.
    """
    parts = str(exc).split(": ")
    field = parts[1].split("[")[0].split(".")[0] if len(parts) > 2 else ""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,39}", field):
        field = "message"
    return f"{kind}:{field}"


def add_counters(*blocks: Mapping[str, int]) -> dict[str, int]:
    """Key-wise sum of outcome counter dicts (missing keys count 0)."""
    return {k: int(sum(int(b.get(k, 0)) for b in blocks)) for k in COUNTER_KEYS}


class Wire:
    """The codecs of one node (one per topic) and what the node dropped.

    Parameters
    ----------
    key : SwarmKey or None
        The swarm key; None = plain, unsigned messages.
    sender : str
        The name this node signs with (replay state is kept per sender).
    log : callable, optional
        ``log(text)`` for a warning; called at most once per message kind per ``warn_period``.
    warn_period : float
        Seconds between two warnings about the same kind of message.
    window : int
        Replay window of the verifiers, in epochs.

    Attributes
    ----------
    rejected : Counter
        Dropped messages by reason, e.g. ``{"rx:unsigned": 4, "detect:detected": 1}``.
    warnings, suppressed : int
        Warnings logged, and rejections not logged because of the rate limit.
    """

    def __init__(self, *, key: SwarmKey | None, sender: str, log: Callable[[str], None] | None = None,
                 warn_period: float = 5.0, window: int = 2) -> None:
        if key is not None and not isinstance(key, SwarmKey):
            raise ValueError(f"key: expected a SwarmKey or None, got {type(key).__name__}")
        if not warn_period >= 0:
            raise ValueError(f"warn_period: must be >= 0, got {warn_period!r}")
        self.key = key
        self.sender = sender
        self.window = window
        self._log = log
        self.warn_period = float(warn_period)
        self.rejected: Counter[str] = Counter()
        self.warnings = 0
        self.suppressed = 0
        self._codecs: dict[str, Codec] = {}
        self._seen: dict[int, dict[str, int]] = {}  # id(codec) -> rejected_* counts already attributed
        self._last_warn: dict[str, float] = {}

    @property
    def signed(self) -> bool:
        """Whether this node signs and verifies."""
        return self.key is not None

    @property
    def fingerprint(self) -> str | None:
        return None if self.key is None else self.key.fingerprint

    def codec(self, topic: str) -> Codec:
        """The codec of ``topic`` (made on first use)."""
        c = self._codecs.get(topic)
        if c is None:
            key = None if self.key is None else topic_key(self.key, topic)
            c = self._codecs[topic] = Codec(key=key, sender=self.sender, window=self.window)
        return c

    # ------------------------------------------------------------------
    def encode(self, codec: Codec, kind: str, payload: Mapping[str, Any]) -> str:
        """``payload`` as a ``kind`` message for ``codec``'s topic; a fresh nonce every call when signed.

        A re-send must be encoded again: the receiver rejects a repeated nonce as a replay.
        """
        return codec.encode(kind, payload)

    def decode(self, codec: Codec, kind: str, text: Any) -> dict[str, Any] | None:
        """The payload of an accepted message, or None (counted, maybe logged) for a rejected one."""
        try:
            return codec.decode(kind, text)
        except MessageError as exc:
            self._count(codec, _LABELS.get(kind, kind), exc)
            return None

    def reject(self, kind: str, exc: Exception | str, reason: str | None = None) -> None:
        """Count (and maybe log) a message the node itself refuses after decoding it."""
        self.rejected[reason or reject_reason(kind, exc if isinstance(exc, Exception) else MessageError(exc))] += 1
        self._warn(kind, str(exc))

    def _count(self, codec: Codec, kind: str, exc: MessageError) -> None:
        reason = None
        if codec.signed:
            now = codec.counters
            seen = self._seen.setdefault(id(codec), {})
            for name, label in _AUTH_REASONS.items():
                if now[name] != seen.get(name, 0):
                    reason = f"{kind}:{label}"
                    seen[name] = now[name]
        self.rejected[reason or reject_reason(kind, exc)] += 1
        self._warn(kind, str(exc))

    def _warn(self, kind: str, text: str) -> None:
        now = time.monotonic()
        last = self._last_warn.get(kind)
        if last is not None and now - last < self.warn_period:
            self.suppressed += 1
            return
        self._last_warn[kind] = now
        self.warnings += 1
        if self._log is not None:
            self._log(f"dropped a {kind} message: {text[:300]}")

    # ------------------------------------------------------------------
    @property
    def counters(self) -> dict[str, int]:
        """The verifier outcomes summed over this node's topics (keys :data:`COUNTER_KEYS`)."""
        return add_counters(*(c.counters for c in self._codecs.values()))

    def report(self) -> dict[str, Any]:
        """Counters, reasons and warning counts as plain JSON values."""
        return {"auth": self.signed, "key_fingerprint": self.fingerprint, **self.counters,
                "reasons": dict(sorted(self.rejected.items())), "warnings": self.warnings,
                "warnings_suppressed": self.suppressed}
