"""What the swarm's nodes put on the wire and take off it: per-topic keys, codecs, rejection bookkeeping.

Every JSON topic of a node is a :class:`Topic` wrapping its own :class:`msgs_json.auth.Codec`. With a key
configured each topic signs and verifies with a *topic key* derived from the swarm key (:func:`topic_key`),
so a message is authentic on the one topic it was signed for: a captured rx of sensor 3 re-published on
sensor 5's rx topic fails its MAC like any forgery (rx and detect payloads do not name their recipient, so
the swarm key alone would let an outsider cross-replay them). The node's key is the swarm key (the world:
it derives every topic's) or a :class:`~msgs_json.keys.TopicKeys` holding its own topics' keys only (every
other node); :meth:`Wire.topic` refuses a topic the node holds no key for, so a node with the wrong key file
fails at its start, naming the topic. Without a key the topics are plain (:func:`msgs_json.decode`).

The wire format is exactly that of :func:`msgs_json.auth.sign` / :func:`msgs_json.encode` (canonical JSON,
``auth`` = sender, epoch, nonce, mac). What the nodes send every epoch takes a fast path:

- *encode*: the payload is checked by its kind's fast check (:func:`~msgs_json.schemas.fast_valid`,
  generated from the schema table) and serialised once; the MAC is spliced into the canonical text.
  Anything the check does not accept goes through the Codec (which raises a one-line
  :class:`~msgs_json.MessageError`).
- *decode*, signed: a text is accepted on the fast path only if it is ASCII, opens with the canonical ``auth``
  object and holds no second ``"auth"``, the MAC matches the received text less its ``mac`` field, the
  payload passes the fast check and it is not a replay. The path reads the CDR string as bytes
  (:func:`msgs_json.cdr.string_bytes`: parsed, matched and hashed without decoding it to a str or
  encoding it back) and takes ``auth`` from the parse (no second key, so the parse's is the head's).
  The MAC is checked over the bytes as received rather than over a re-formatted payload: sign() MACs
  the canonical text and an honest sender's text *is* that text, so the two inputs are the same bytes —
  and re-formatting every belief of an rx cost more than the hash. Only a key holder can make a text
  whose own bytes verify but which is not canonical; the fast path accepts it (the strict path would
  call it forged), which admits nothing such a sender could not sign canonically.
- *decode*, plain (no key): accepted on the fast path only if the text is the canonical serialisation of
  what it parses to (so no NaN, no duplicate keys, no re-formatting) and passes the fast check.

Everything else — garbage, forgeries, unsigned or re-formatted messages, payloads the check is not sure
about — goes through the strict :meth:`Codec.decode <msgs_json.auth.Codec.decode>`, which classifies and
words the rejection. The fast check only accepts what :func:`msgs_json.schemas.validate` accepts
unchanged (property-tested), so both paths give an honest sender's message the same payload. Replay state
(:class:`~msgs_json.replay.ReplayState`, the rule of the :class:`~msgs_json.auth.Verifier`) is kept by the
:class:`Topic` for both paths, so a replay is caught whichever path its copy takes.

:class:`Wire` counts every outcome (``accepted``, ``rejected_unsigned|forged|replayed|invalid``) and every
dropped message by reason (``"rx:unsigned"``, ``"rx:forged"``, ``"rx:replayed"``, ``"rx:messages"``, ...),
and rate-limits its warnings: at most one per kind of message per ``warn_period`` seconds.

The nodes publish and subscribe their JSON topics *serialized* (``publish(bytes)``, ``raw=True``
subscriptions): :meth:`Wire.decode` takes the CDR bytes of a std_msgs/String (:mod:`msgs_json.cdr`). The
canonical bodies (:func:`rx_item`, :func:`rx_body`, :func:`detect_body`, :func:`canonical_body`) live in
:mod:`msgs_json.bodies` and are re-exported here. What each step costs: ``docs/scripts/wire_costs.py``.

Nothing here imports rclpy.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import re
import secrets
import time
from collections import Counter
from typing import Any, Callable, Mapping

import orjson

from .auth import Codec
from .keys import NodeKey, SwarmKey, TopicKeys
from .replay import FutureEpochError, ReplayState, future_epoch
from .bodies import canonical_body, detect_body, rx_body, rx_item
from .cdr import from_cdr, string_bytes
from .jsontext import MAX_MESSAGE_BYTES, MessageError
from .schemas import KINDS, TOP_LEVEL_FIELDS, fast_valid, schema_id

__all__ = ["Wire", "Topic", "topic_key", "reject_reason", "canonical_body", "rx_item", "rx_body",
           "detect_body", "COUNTER_KEYS", "add_counters"]

#: The outcome counters (the keys of :attr:`msgs_json.auth.Codec.counters`).
COUNTER_KEYS = ("accepted", "rejected_unsigned", "rejected_forged", "rejected_replayed", "rejected_invalid")
_REJECTED = COUNTER_KEYS[1:]
_AUTH_REASONS = {"rejected_unsigned": "unsigned", "rejected_forged": "forged", "rejected_replayed": "replayed"}
# Counter keys name the topic leaf: a belief message travels on sensors/s<id>/tx.
_LABELS = {"belief": "tx"}
_INT_MAX = 2**63 - 1
_MAX_SENDER = 128
# The canonical auth object that opens every signed message (keys sorted; mac, then the rest of the message),
# matched on the text's bytes (the fast path reads ASCII texts as bytes: no decoding, no re-encoding to hash).
_SIGNED_HEAD = re.compile(rb'\{"auth":\{"epoch":(0|[1-9][0-9]{0,18}),"mac":"([0-9a-f]{64})",'
                          rb'"nonce":"([0-9a-fA-F]{1,64})","sender":"([A-Za-z0-9_./-]{1,128})"\},')
# Senders whose JSON form is the name in quotes (no escaping): every name the swarm's nodes sign with.
_PLAIN_NAME = re.compile(r"[A-Za-z0-9_./-]{1,128}")


def topic_key(key: NodeKey, topic: str) -> SwarmKey:
    """The key that signs ``topic``'s messages: HMAC-SHA256(swarm key, label + topic), 32 bytes.

    ``topic`` is the node's relative topic name (``"sensors/s3/rx"``, ``"robot/cmd"``), the same for
    sender and receiver whatever the namespace. ``key`` the swarm key (:meth:`SwarmKey.topic_secret
    <msgs_json.keys.SwarmKey.topic_secret>`) or a node's :class:`~msgs_json.keys.TopicKeys` (an
    :class:`~msgs_json.AuthError` naming the topic if it holds none for it).
    """
    if not isinstance(key, (SwarmKey, TopicKeys)):
        raise ValueError(f"key: expected a SwarmKey or TopicKeys, got {type(key).__name__}")
    if not isinstance(topic, str) or not topic:
        raise ValueError(f"topic: expected a non-empty string, got {topic!r}")
    return SwarmKey(key.topic_secret(topic))


def reject_reason(kind: str, exc: Exception) -> str:
    """A bounded counter key for a dropped message: ``"<kind>:<field>"``, or ``"<kind>:message"``.

    The field is the first path element a :class:`MessageError` names (``"rx/1: messages[0].belief: ..."``
    -> ``"rx:messages"``); unparsable text, duplicate keys and the like count as ``message``, a field no
    schema has as ``unexpected`` (so a sender cannot grow the counter with made-up names).
    """
    parts = str(exc).split(": ")
    field = parts[1].split("[")[0].split(".")[0] if len(parts) > 2 else ""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,39}", field):
        field = "message"
    elif field not in TOP_LEVEL_FIELDS:
        field = "unexpected"  # a name the sender made up: never a counter key of its own
    return f"{kind}:{field}"


def add_counters(*blocks: Mapping[str, int]) -> dict[str, int]:
    """Key-wise sum of outcome counter dicts (missing keys count 0)."""
    return {k: int(sum(int(b.get(k, 0)) for b in blocks)) for k in COUNTER_KEYS}


_SCHEMA_IDS = {kind: schema_id(kind) for kind in KINDS}



# ----------------------------------------------------------------------------
class Topic:
    """One JSON topic of a node: its :class:`~msgs_json.auth.Codec`, replay state and outcome counters.

    Made by :meth:`Wire.topic`; pass it to :meth:`Wire.encode` / :meth:`Wire.decode`.
    """

    __slots__ = ("name", "codec", "key", "counters", "replay", "_nonce_prefix", "_nonce_count", "_inner", "_outer")

    def __init__(self, name: str, key: NodeKey | None, sender: str, window: int) -> None:
        self.name = name
        secret = None if key is None else key.topic_secret(name)  # TopicKeys: refused here if not held
        self.key = None if secret is None else SwarmKey(secret)
        # HMAC-SHA256 (RFC 2104) with the key's inner and outer pads hashed once: a message then costs two
        # hash copies and two short hashes. Measured against the standard library's own precomputed state,
        # hmac.new(secret, digestmod=sha256).copy() per message: 1.18 us vs 0.73 us per MAC (150 bytes),
        # +18-25 % on a signed belief or detect; the one-shot hmac.digest is slower still (1.6 us).
        if secret is not None:
            block = secret.ljust(64, b"\x00")
            self._inner = hashlib.sha256(bytes(b ^ 0x36 for b in block))
            self._outer = hashlib.sha256(bytes(b ^ 0x5C for b in block))
        self.codec = Codec(key=self.key, sender=sender, window=window)
        self.counters = dict.fromkeys(COUNTER_KEYS, 0)
        #: Newest epoch and recent nonces per sender, of what either path accepted.
        self.replay = ReplayState(window)
        # 64 random bits per topic and process, then a counter: unique within any replay window.
        self._nonce_prefix = secrets.token_hex(8)
        self._nonce_count = 0

    def mac(self, data: bytes) -> str:
        """``self.key.mac(data)``: HMAC-SHA256 of ``data`` under this topic's key, lower-case hex."""
        inner = self._inner.copy()
        inner.update(data)
        outer = self._outer.copy()
        outer.update(inner.digest())
        return outer.hexdigest()

    def mac_hex(self, data: bytes, more: bytes = b"") -> bytes:
        """:meth:`mac` of ``data + more`` as ASCII bytes: what the fast paths splice into, or find in, a message.

        In two parts so that neither a sender nor a receiver joins the bytes around the mac field to hash them.
        """
        inner = self._inner.copy()
        inner.update(data)
        if more:
            inner.update(more)
        outer = self._outer.copy()
        outer.update(inner.digest())
        return outer.hexdigest().encode("ascii")

    def next_nonce(self) -> str:
        self._nonce_count += 1
        return f"{self._nonce_prefix}{self._nonce_count:x}"


class Wire:
    """The topics of one node and what the node dropped.

    Parameters
    ----------
    key : SwarmKey, TopicKeys or None
        The swarm key (every topic's key derives from it), or the keys of the node's own topics
        (:meth:`topic` refuses any other); None = plain, unsigned messages.
    sender : str
        The name this node signs with (replay state is kept per sender).
    log : callable, optional
        ``log(text)`` for a warning; called at most once per message kind per ``warn_period``.
    warn_period : float
        Seconds between two warnings about the same kind of message.
    window : int
        Replay window, in epochs.

    Attributes
    ----------
    rejected : Counter
        Dropped messages by reason, e.g. ``{"rx:unsigned": 4, "detect:detected": 1}``.
    warnings, suppressed : int
        Warnings logged, and rejections not logged because of the rate limit.
    fast, strict : int
        Messages decoded on the fast path, and through the strict Codec.
    """

    def __init__(self, *, key: NodeKey | None, sender: str, log: Callable[[str], None] | None = None,
                 warn_period: float = 5.0, window: int = 2) -> None:
        if key is not None and not isinstance(key, (SwarmKey, TopicKeys)):
            raise ValueError(f"key: expected a SwarmKey, TopicKeys or None, got {type(key).__name__}")
        if not isinstance(sender, str) or not 1 <= len(sender) <= _MAX_SENDER:
            raise ValueError(f"sender: expected 1 to {_MAX_SENDER} characters, got {sender!r}")
        if not warn_period >= 0:
            raise ValueError(f"warn_period: must be >= 0, got {warn_period!r}")
        if isinstance(window, bool) or not isinstance(window, int) or window < 0:
            raise ValueError(f"window: must be an integer >= 0, got {window!r}")
        self.key = key
        self.sender = sender
        self.window = window
        self._log = log
        self.warn_period = float(warn_period)
        self.rejected: Counter[str] = Counter()
        self.warnings = 0
        self.suppressed = 0
        self.fast = 0
        self.strict = 0
        self._topics: dict[str, Topic] = {}
        self._last_warn: dict[str, float] = {}
        self._plain_name = _PLAIN_NAME.fullmatch(sender) is not None  # else encode through the Codec

    @property
    def signed(self) -> bool:
        """Whether this node signs and verifies."""
        return self.key is not None

    @property
    def fingerprint(self) -> str | None:
        return None if self.key is None else self.key.fingerprint

    def topic(self, name: str) -> Topic:
        """The :class:`Topic` ``name`` (made on first use).

        Raises
        ------
        msgs_json.AuthError
            If the node's :class:`~msgs_json.keys.TopicKeys` hold no key for ``name`` (naming it).
        """
        t = self._topics.get(name)
        if t is None:
            t = self._topics[name] = Topic(name, self.key, self.sender, self.window)
        return t

    # ------------------------------------------------------------------ sending
    def encode(self, topic: Topic, kind: str, payload: Mapping[str, Any]) -> str:
        """``payload`` as a ``kind`` message of ``topic``; a fresh nonce every call when signed.

        The same text as :meth:`Codec.encode <msgs_json.auth.Codec.encode>` (up to the nonce). A re-send
        must be encoded again: the receiver rejects a repeated nonce as a replay.

        Raises
        ------
        msgs_json.MessageError
            If the payload fails its schema.
        """
        obj = {"schema": _SCHEMA_IDS.get(kind), **payload} if "schema" not in payload else dict(payload)
        if not fast_valid(kind, obj) or not self._plain_name:
            return topic.codec.encode(kind, payload)  # validates, raises a one-line error if invalid
        body = canonical_body(kind, obj)
        if topic.key is None:
            return f"{{{body}}}"
        epoch, nonce, sender = obj["epoch"], topic.next_nonce(), self.sender
        # The MAC input is the canonical message without auth.mac; the message has it between epoch and nonce.
        mac = topic.mac(f'{{"auth":{{"epoch":{epoch},"nonce":"{nonce}","sender":"{sender}"}},{body}}}'.encode("ascii"))
        return f'{{"auth":{{"epoch":{epoch},"mac":"{mac}","nonce":"{nonce}","sender":"{sender}"}},{body}}}'

    def encode_body(self, topic: Topic, epoch: int, body: str) -> str:
        """A message from its canonical body (:func:`canonical_body`, :func:`rx_body`, :func:`detect_body`).

        The trusted path of a sender that builds its messages from values it has checked already (the
        world's rx from beliefs it accepted, its detect from the simulation): nothing is validated here.
        """
        if topic.key is None:
            return f"{{{body}}}"
        if not self._plain_name:
            obj = json.loads(f"{{{body}}}")
            return topic.codec.encode(obj["schema"].split("/")[0], obj)
        nonce, sender = topic.next_nonce(), self.sender
        mac = topic.mac(f'{{"auth":{{"epoch":{epoch},"nonce":"{nonce}","sender":"{sender}"}},{body}}}'.encode("ascii"))
        return f'{{"auth":{{"epoch":{epoch},"mac":"{mac}","nonce":"{nonce}","sender":"{sender}"}},{body}}}'

    # ------------------------------------------------------------------ receiving
    def decode(self, topic: Topic, kind: str, msg: Any, *, max_epoch: int | None = None) -> dict[str, Any] | None:
        """The payload of an accepted message (as :func:`msgs_json.decode` returns it), or None.

        ``msg`` is what a subscription delivers: serialized bytes (``raw=True``, see :func:`msgs_json.cdr.from_cdr`), a
        std_msgs/String, or its ``data`` text. A rejected message is counted (outcome and reason) and
        maybe logged; nothing is raised.

        ``max_epoch``: the newest epoch an honest sender can be at (the world knows it of every sender).
        A signed message claiming a later one is rejected (``"<kind>:future"``, counted invalid) *before*
        it enters the replay state: otherwise one such message from a key holder would make the real
        sender's next messages look like replays.
        """
        text: Any = None
        if type(msg) is bytes:
            try:
                data = string_bytes(msg)
                if not data.isascii():  # not what any canonical sender writes: the strict path words it
                    text, data = from_cdr(msg), None
            except MessageError as exc:
                topic.counters["rejected_invalid"] += 1
                label = _LABELS.get(kind, kind)
                self.rejected[f"{label}:message"] += 1
                self._warn(kind, f"{_SCHEMA_IDS.get(kind, kind)}: {exc}")
                return None
        else:
            text = getattr(msg, "data", msg)
            # Canonical JSON is ASCII (ensure_ascii), so the fast path accepts nothing else.
            data = text.encode("ascii") if type(text) is str and text.isascii() else None
        obj = None
        if data is not None and len(data) <= MAX_MESSAGE_BYTES:
            try:
                # orjson parses a message about four times faster than json; it refuses NaN, infinity
                # and lone surrogates and turns integers beyond 64 bits into floats, all of which
                # fast_valid then refuses, so such texts take the strict path, which parses with json.
                obj = orjson.loads(data)
            except ValueError:  # orjson.JSONDecodeError, also for nesting too deep
                obj = None
            if type(obj) is dict:
                out = self._fast(topic, kind, data, obj, max_epoch)
                if out is not None:
                    return out if out is not _DROPPED else None
        if text is None:
            text = data.decode("ascii")
        return self._strict(topic, kind, text, obj, max_epoch)

    def _fast(self, topic: Topic, kind: str, data: bytes, obj: dict, max_epoch: int | None) -> Any:
        """The payload, :data:`_DROPPED`, or None (not sure: take the strict path). ``data``: an ASCII text."""
        if topic.key is None:
            # fast_valid admits no NaN, no infinity, no extra key; equal to its canonical form = no re-formatting,
            # no duplicate key.
            if not fast_valid(kind, obj) or data != f"{{{canonical_body(kind, obj)}}}".encode("ascii"):
                return None
            topic.counters["accepted"] += 1
            self.fast += 1
            return obj
        head = _SIGNED_HEAD.match(data)
        # A second "auth" key (the parser keeps the last one) would make the parsed auth differ from the head;
        # without one, the parsed auth is the head's (canonical, so these exact four fields).
        if head is None or data.find(b'"auth"', head.end()) >= 0:
            return None
        # The MAC covers the received text less its mac field; an honest sender's text is the canonical
        # form sign() makes, so this is sign()'s MAC input without re-formatting the payload (which cost
        # more than the hash).
        if not hmac.compare_digest(topic.mac_hex(data[:head.start(2) - 7], data[head.end(2) + 2:]), head[2]):
            return None  # the strict path counts and words the forgery
        auth = obj.pop("auth")
        epoch, nonce, sender = auth["epoch"], auth["nonce"], auth["sender"]
        if epoch > _INT_MAX or not fast_valid(kind, obj):
            obj["auth"] = auth  # whole again for the strict path's replay bookkeeping
            return None
        if max_epoch is not None and self._future(topic, kind, max_epoch, epoch, obj):
            return _DROPPED
        if topic.replay.admit(sender, epoch, nonce) is not None:
            topic.counters["rejected_replayed"] += 1
            self.rejected[f"{_LABELS.get(kind, kind)}:replayed"] += 1
            self._warn(kind, f"{_SCHEMA_IDS[kind]}: auth.nonce: {nonce} from {sender!r} at epoch {epoch}: replay")
            return _DROPPED
        topic.counters["accepted"] += 1
        self.fast += 1
        return obj

    def _future(self, topic: Topic, kind: str, max_epoch: int | None, epoch: int, payload: dict) -> bool:
        future = future_epoch(_SCHEMA_IDS[kind], epoch, payload, max_epoch)
        if future is None:
            return False
        topic.counters["rejected_invalid"] += 1
        self.rejected[f"{_LABELS.get(kind, kind)}:future"] += 1
        self._warn(kind, str(future))
        return True

    def _strict(self, topic: Topic, kind: str, text: Any, obj: dict | None,
                max_epoch: int | None) -> dict[str, Any] | None:
        self.strict += 1
        codec = topic.codec
        before = codec.counters
        try:
            # The codec refuses a future epoch before its own replay state records the message.
            out = codec.decode(kind, text, max_epoch=max_epoch if topic.key is not None else None)
        except MessageError as exc:
            after = codec.counters
            outcome = next((k for k in _REJECTED if after[k] != before[k]), "rejected_invalid")
            topic.counters[outcome] += 1
            label = _LABELS.get(kind, kind)
            if isinstance(exc, FutureEpochError):
                reason = f"{label}:future"
            elif outcome in _AUTH_REASONS:
                reason = f"{label}:{_AUTH_REASONS[outcome]}"
            else:
                reason = reject_reason(label, exc)
            self.rejected[reason] += 1
            self._warn(kind, str(exc))
            return None
        if topic.key is not None:
            # The codec saw only what came this way; the topic's replay state saw everything.
            if obj is None:
                try:
                    obj = json.loads(text)
                except (ValueError, TypeError):
                    obj = None
            auth = obj.get("auth") if isinstance(obj, dict) else None
            if (not isinstance(auth, dict)
                    or topic.replay.admit(auth["sender"], auth["epoch"], auth["nonce"]) is not None):
                topic.counters["rejected_replayed"] += 1
                self.rejected[f"{_LABELS.get(kind, kind)}:replayed"] += 1
                self._warn(kind, f"{_SCHEMA_IDS[kind]}: auth.nonce: replay (re-formatted copy)")
                return None
        topic.counters["accepted"] += 1
        return out

    # ------------------------------------------------------------------ bookkeeping
    def reject(self, kind: str, exc: Exception | str, reason: str | None = None) -> None:
        """Count (and maybe log) a message the node itself refuses after decoding it."""
        self.rejected[reason or reject_reason(kind, exc if isinstance(exc, Exception) else MessageError(exc))] += 1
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
            self._log(f"dropped a {_LABELS.get(kind, kind)} message: {text[:300]}")

    @property
    def counters(self) -> dict[str, int]:
        """The outcomes summed over this node's topics (keys :data:`COUNTER_KEYS`)."""
        return add_counters(*(t.counters for t in self._topics.values()))

    def report(self) -> dict[str, Any]:
        """Counters, reasons and warning counts as plain JSON values."""
        return {"auth": self.signed, "key_fingerprint": self.fingerprint, **self.counters,
                "reasons": dict(sorted(self.rejected.items())), "warnings": self.warnings,
                "warnings_suppressed": self.suppressed, "fast_path": self.fast, "strict_path": self.strict}


_DROPPED = object()
