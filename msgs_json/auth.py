"""HMAC-SHA256 authentication of the swarm's own messages.

DDS-Security is not available to the PyPI rclpy wheels, so the swarm signs its
JSON messages at the application layer with one shared key. A signed message is
the plain message of :mod:`msgs_json.schemas` plus one ``"auth"`` field::

    {"schema": "belief/1", ..., "auth": {"sender": "sensor_3", "epoch": 7,
                                          "nonce": "<hex>", "mac": "<hex>"}}

where ``mac = HMAC-SHA256(key, canonical_json(message without auth.mac))``. The
:class:`Verifier` rejects unsigned, forged (bad MAC) and replayed messages (a
``(sender, nonce)`` already seen, or an epoch older than the newest epoch seen from
that sender minus ``window``), then validates the payload against its schema.

With no key configured (:class:`Codec` with ``key=None``) messages are plain and
:func:`msgs_json.schemas.decode` applies; a plain decoder rejects a signed message
(``auth`` is an unexpected field) and a verifier rejects a plain one, so a swarm
with mismatched configuration fails loudly instead of half-authenticating.

The key (:class:`SwarmKey`, :func:`load_key`, :func:`write_key`) is defined in :mod:`msgs_json.keys`
and the replay rule (:class:`ReplayState`) in :mod:`msgs_json.replay`; both are importable from here.

Nothing here imports rclpy.
"""

from __future__ import annotations

import hmac
import re
import secrets
from typing import Any, Mapping

from .fields import _show
from .jsontext import MessageError, canonical_json, parse
from .keys import _HEX, KEY_ENV, AuthError, SwarmKey, generate_key, load_key, write_key
from .replay import FutureEpochError, ReplayState, future_epoch
from .schemas import decode, encode, kind_of, schema_id, validate

__all__ = [
    "AuthError",
    "Codec",
    "FutureEpochError",
    "KEY_ENV",
    "ReplayState",
    "SwarmKey",
    "Verifier",
    "generate_key",
    "load_key",
    "sign",
    "write_key",
]

_MAX_SENDER = 128
_MAX_NONCE_HEX = 64
_MAC_HEX = re.compile(r"[0-9a-f]{64}")
_AUTH_FIELDS = ("sender", "epoch", "nonce", "mac")
_EPOCH_MAX = 2**63 - 1


# ----------------------------------------------------------------------------
def _mac_input(obj: Mapping[str, Any]) -> bytes:
    """Canonical bytes covered by the MAC: the whole message less ``auth.mac``."""
    auth = {k: v for k, v in obj["auth"].items() if k != "mac"}
    return canonical_json({**obj, "auth": auth}).encode("ascii")


def _check_sender(sender: Any, where: str) -> str:
    if not isinstance(sender, str) or not 1 <= len(sender) <= _MAX_SENDER:
        raise AuthError(f"{where}: must be a string of 1 to {_MAX_SENDER} characters, got {_show(sender)}")
    return sender


def _check_epoch(epoch: Any, where: str) -> int:
    if isinstance(epoch, bool) or not isinstance(epoch, int) or not 0 <= epoch <= _EPOCH_MAX:
        raise AuthError(f"{where}: must be an integer >= 0, got {_show(epoch)}")
    return int(epoch)


def _check_nonce(nonce: Any, where: str) -> str:
    if (not isinstance(nonce, str) or not 1 <= len(nonce) <= _MAX_NONCE_HEX
            or _HEX.fullmatch(nonce) is None):
        raise AuthError(f"{where}: must be 1 to {_MAX_NONCE_HEX} hex digits, got {_show(nonce)}")
    return nonce


def sign(key: SwarmKey, kind: str, payload: Mapping[str, Any], *, sender: str, epoch: int,
         nonce: str | None = None) -> str:
    """Validate ``payload`` and serialise it as a signed ``kind`` message.

    Parameters
    ----------
    key : SwarmKey
    kind : str
        One of :data:`~msgs_json.schemas.KINDS`.
    payload : Mapping
        As for :func:`~msgs_json.schemas.encode`; must not contain ``"auth"``.
    sender : str
        Who signs (e.g. ``"sensor_3"``); replay state is kept per sender.
    epoch : int
        Epoch of the message, >= 0.
    nonce : str, optional
        Hex nonce; 128 random bits by default. Tests pass one to get fixed bytes.

    Returns
    -------
    str
        Compact, key-sorted JSON including ``"schema"`` and ``"auth"``.
    """
    if not isinstance(key, SwarmKey):
        raise AuthError(f"key: must be a SwarmKey, got {type(key).__name__}")
    _check_sender(sender, "sender")
    _check_epoch(epoch, "epoch")
    nonce = secrets.token_hex(16) if nonce is None else _check_nonce(nonce, "nonce")
    sid = schema_id(kind)
    if isinstance(payload, Mapping) and "auth" in payload:
        raise MessageError(f"{sid}: auth: added by sign(), must not be in the payload")
    obj: dict[str, Any] = parse(encode(kind, payload), context=sid)
    obj["auth"] = {"sender": sender, "epoch": epoch, "nonce": nonce}
    obj["auth"]["mac"] = key.mac(_mac_input(obj))
    return canonical_json(obj)


class Verifier:
    """Checks signed messages: MAC, schema, and replay.

    Parameters
    ----------
    key : SwarmKey
    window : int
        Epochs of slack: a message from a sender whose epoch is below the newest
        epoch accepted from that sender minus ``window`` is a replay (or too late
        to matter). Messages within the window are told apart by their nonce.

    Attributes
    ----------
    accepted, rejected_unsigned, rejected_forged, rejected_replayed, rejected_invalid : int
        Counts of verified messages by outcome. ``rejected_invalid`` counts text that is
        not JSON or whose (authentic) payload fails its schema.
    """

    def __init__(self, key: SwarmKey, *, window: int = 2) -> None:
        if not isinstance(key, SwarmKey):
            raise AuthError(f"key: must be a SwarmKey, got {type(key).__name__}")
        #: The replay state of what this verifier accepted.
        self.replay = ReplayState(window)
        self._key = key
        self.window = window
        self.accepted = 0
        self.rejected_unsigned = 0
        self.rejected_forged = 0
        self.rejected_replayed = 0
        self.rejected_invalid = 0

    @property
    def counters(self) -> dict[str, int]:
        """The outcome counts as a dict."""
        return {"accepted": self.accepted, "rejected_unsigned": self.rejected_unsigned,
                "rejected_forged": self.rejected_forged, "rejected_replayed": self.rejected_replayed,
                "rejected_invalid": self.rejected_invalid}

    def verify(self, kind: str, text: str | bytes, *, max_epoch: int | None = None) -> dict[str, Any]:
        """Authenticate and validate a ``kind`` message.

        ``max_epoch``: the newest epoch an honest sender can be at, when the receiver knows it. An
        authentic message claiming a later one (in ``auth.epoch`` or the payload's ``epoch``) is refused
        as :class:`FutureEpochError` *before* it enters the replay state: otherwise one such message
        from a key holder would make the real sender's next messages look like replays.

        Returns
        -------
        dict
            The payload including ``"schema"`` (without ``"auth"``), as
            :func:`~msgs_json.schemas.decode` returns it.

        Raises
        ------
        AuthError
            Unsigned, forged or replayed.
        MessageError
            Not JSON, or a payload that fails its schema.
        """
        sid = schema_id(kind)
        try:
            obj = parse(text, context=sid)
        except MessageError:
            self.rejected_invalid += 1
            raise
        return self._verify_obj(kind, obj, max_epoch)

    def verify_any(self, text: str | bytes) -> tuple[str, dict[str, Any]]:
        """Authenticate and validate a message of whatever kind its schema names."""
        try:
            obj = parse(text)
            kind = kind_of(obj)
        except MessageError:
            self.rejected_invalid += 1
            raise
        return kind, self._verify_obj(kind, obj)

    def _verify_obj(self, kind: str, obj: dict[str, Any], max_epoch: int | None = None) -> dict[str, Any]:
        sid = schema_id(kind)
        if "auth" not in obj:
            self.rejected_unsigned += 1
            raise AuthError(f"{sid}: auth: missing (unsigned message)")
        try:
            sender, epoch, nonce, mac = self._auth_fields(sid, obj["auth"])
        except AuthError:
            self.rejected_forged += 1
            raise
        if not hmac.compare_digest(self._key.mac(_mac_input(obj)), mac):
            self.rejected_forged += 1
            raise AuthError(f"{sid}: auth.mac: does not match (forged, altered or signed with another key)")
        payload = {k: v for k, v in obj.items() if k != "auth"}
        try:
            out = validate(kind, payload)
        except MessageError:
            self.rejected_invalid += 1
            raise
        future = future_epoch(sid, epoch, out, max_epoch)
        if future is not None:
            self.rejected_invalid += 1
            raise future
        why = self.replay.admit(sender, epoch, nonce)
        if why is not None:
            self.rejected_replayed += 1
            if why == "epoch":
                raise AuthError(f"{sid}: auth.epoch: {epoch} from {sender!r} is older than newest "
                                f"{self.replay.newest(sender)} minus window {self.window}")
            raise AuthError(f"{sid}: auth.nonce: {nonce} from {sender!r} already seen (replay)")
        self.accepted += 1
        return out

    @staticmethod
    def _auth_fields(sid: str, auth: Any) -> tuple[str, int, str, str]:
        if not isinstance(auth, dict):
            raise AuthError(f"{sid}: auth: must be an object, got {_show(auth)}")
        for name in _AUTH_FIELDS:
            if name not in auth:
                raise AuthError(f"{sid}: auth.{name}: required field missing")
        if len(auth) != len(_AUTH_FIELDS):
            extra = next(k for k in auth if k not in _AUTH_FIELDS)
            label = extra[:40] if isinstance(extra, str) else _show(extra)
            raise AuthError(f"{sid}: auth.{label}: unexpected field")
        sender = _check_sender(auth["sender"], f"{sid}: auth.sender")
        epoch = _check_epoch(auth["epoch"], f"{sid}: auth.epoch")
        nonce = _check_nonce(auth["nonce"], f"{sid}: auth.nonce")
        mac = auth["mac"]
        if not isinstance(mac, str) or _MAC_HEX.fullmatch(mac) is None:
            raise AuthError(f"{sid}: auth.mac: must be 64 lower-case hex digits, got {_show(mac)}")
        return sender, epoch, nonce, mac


class Codec:
    """What a node uses to send and receive: signed when a key is configured, plain otherwise.

    Parameters
    ----------
    key : SwarmKey or None
        None: plain messages (:func:`~msgs_json.schemas.encode` / ``decode``).
    sender : str
        Name this node signs with (ignored when ``key`` is None).
    window : int
        Replay window of the :class:`Verifier`.

    Notes
    -----
    :meth:`decode` counts every outcome in :attr:`counters` and raises
    :class:`~msgs_json.schemas.MessageError` (or its subclass :class:`AuthError`);
    a node catches that one exception, drops the message and carries on.
    """

    def __init__(self, *, key: SwarmKey | None, sender: str, window: int = 2) -> None:
        _check_sender(sender, "sender")
        self.key = key
        self.sender = sender
        self._verifier = None if key is None else Verifier(key, window=window)
        self._accepted = 0
        self._invalid = 0

    @property
    def signed(self) -> bool:
        """Whether messages are signed and verified."""
        return self._verifier is not None

    def encode(self, kind: str, payload: Mapping[str, Any]) -> str:
        """Serialise ``payload``; signed with the payload's own ``epoch`` when keyed."""
        if self.key is None:
            return encode(kind, payload)
        epoch = payload.get("epoch") if isinstance(payload, Mapping) else None
        return sign(self.key, kind, payload, sender=self.sender, epoch=_check_epoch(epoch, f"{schema_id(kind)}: epoch"))

    def decode(self, kind: str, text: str | bytes, *, max_epoch: int | None = None) -> dict[str, Any]:
        """Parse, authenticate when keyed, and validate a ``kind`` message.

        ``max_epoch`` (keyed only): see :meth:`Verifier.verify`.
        """
        if self._verifier is not None:
            return self._verifier.verify(kind, text, max_epoch=max_epoch)
        try:
            out = decode(kind, text)
        except MessageError:
            self._invalid += 1
            raise
        self._accepted += 1
        return out

    @property
    def counters(self) -> dict[str, int]:
        """Outcome counts, with the keys of :attr:`Verifier.counters`."""
        if self._verifier is not None:
            return self._verifier.counters
        return {"accepted": self._accepted, "rejected_unsigned": 0, "rejected_forged": 0,
                "rejected_replayed": 0, "rejected_invalid": self._invalid}

    @property
    def rejected(self) -> int:
        """Total of rejected messages, whatever the reason."""
        c = self.counters
        return c["rejected_unsigned"] + c["rejected_forged"] + c["rejected_replayed"] + c["rejected_invalid"]
