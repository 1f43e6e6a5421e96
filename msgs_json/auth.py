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

Nothing here imports rclpy.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import secrets
from pathlib import Path
from typing import Any, Mapping

from .files import atomic_write
from .fields import _show
from .jsontext import MessageError, canonical_json, parse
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

#: Environment variable holding the hex key when no key file is given.
KEY_ENV = "SWARMNAV_KEY"
#: Shortest accepted key; HMAC-SHA256 gains nothing beyond 64 bytes.
MIN_KEY_BYTES = 16
MAX_KEY_BYTES = 64
_MAX_SENDER = 128
_MAX_NONCE_HEX = 64
_HEX = re.compile(r"[0-9a-fA-F]*")
_MAC_HEX = re.compile(r"[0-9a-f]{64}")
_AUTH_FIELDS = ("sender", "epoch", "nonce", "mac")
_EPOCH_MAX = 2**63 - 1


class FutureEpochError(MessageError):
    """An authentic message from an epoch its receiver knows no honest sender has reached."""


def future_epoch(sid: str, epoch: int, payload: Mapping[str, Any], max_epoch: int | None) -> FutureEpochError | None:
    """The error for a message whose ``auth.epoch`` or payload ``epoch`` is beyond ``max_epoch``, else None."""
    claimed = max(epoch, payload.get("epoch", 0))
    if max_epoch is None or claimed <= max_epoch:
        return None
    return FutureEpochError(f"{sid}: epoch: {claimed} is beyond the newest possible, {max_epoch}")


class ReplayState:
    """The replay rule, per sender: the newest epoch accepted and the nonces seen within the window.

    Used by :class:`Verifier` and by every topic of :class:`msgs_json.wire.Wire`, so the rule is written
    once. A message is a replay if its epoch is below the newest accepted from its sender minus
    ``window``, or if its nonce was seen already. Nonces of older epochs are pruned now and then (the
    epoch rule rejects them anyway), so the memory per sender stays bounded.

    Parameters
    ----------
    window : int
        Epochs of slack, >= 0.
    """

    __slots__ = ("window", "_newest", "_nonces")

    def __init__(self, window: int) -> None:
        if isinstance(window, bool) or not isinstance(window, int) or window < 0:
            raise ValueError(f"window: must be an integer >= 0, got {window!r}")
        self.window = window
        self._newest: dict[str, int] = {}
        # sender -> nonce -> epoch
        self._nonces: dict[str, dict[str, int]] = {}

    def newest(self, sender: str) -> int | None:
        """The newest epoch accepted from ``sender``, None before the first."""
        return self._newest.get(sender)

    def remembered(self, sender: str) -> int:
        """How many of ``sender``'s nonces are kept."""
        return len(self._nonces.get(sender, ()))

    def admit(self, sender: str, epoch: int, nonce: str) -> str | None:
        """None, and the message is recorded, if it is no replay; else why: ``"epoch"`` or ``"nonce"``."""
        newest = self._newest.get(sender)
        if newest is not None and epoch < newest - self.window:
            return "epoch"
        seen = self._nonces.get(sender)
        if seen is None:
            seen = self._nonces[sender] = {}
        elif nonce in seen:
            return "nonce"
        seen[nonce] = epoch
        if newest is None or epoch > newest:
            self._newest[sender] = epoch
            floor = epoch - self.window
            if len(seen) > 4 * (self.window + 1):  # prune now and then, not on every message
                for old in [n for n, e in seen.items() if e < floor]:
                    del seen[old]
        return None


class AuthError(MessageError):
    """A key cannot be loaded, or a message is unsigned, forged or replayed.

    One line, naming the key source or the message field. A subclass of
    :class:`~msgs_json.schemas.MessageError` so one ``except`` drops any bad message.
    """


class SwarmKey:
    """The swarm's shared HMAC key.

    Parameters
    ----------
    secret : bytes
        16 to 64 bytes.
    """

    __slots__ = ("_secret",)

    def __init__(self, secret: bytes) -> None:
        if not isinstance(secret, (bytes, bytearray)):
            raise AuthError(f"secret: must be bytes, got {type(secret).__name__}")
        if not MIN_KEY_BYTES <= len(secret) <= MAX_KEY_BYTES:
            raise AuthError(f"secret: must be {MIN_KEY_BYTES} to {MAX_KEY_BYTES} bytes, got {len(secret)}")
        self._secret = bytes(secret)

    @classmethod
    def from_hex(cls, text: str, *, source: str = "key") -> "SwarmKey":
        """Key from its hex form (surrounding whitespace ignored).

        Raises
        ------
        AuthError
            Naming ``source``; the content itself is never echoed, it is a secret.
        """
        if not isinstance(text, str):
            raise AuthError(f"{source}: expected hex text, got {type(text).__name__}")
        text = text.strip()
        if not text:
            raise AuthError(f"{source}: is empty, expected hex digits")
        if _HEX.fullmatch(text) is None:
            raise AuthError(f"{source}: expected hex digits, got non-hex content ({len(text)} characters)")
        if len(text) % 2:
            raise AuthError(f"{source}: expected an even number of hex digits, got {len(text)}")
        n = len(text) // 2
        if not MIN_KEY_BYTES <= n <= MAX_KEY_BYTES:
            raise AuthError(f"{source}: key must be {MIN_KEY_BYTES} to {MAX_KEY_BYTES} bytes, got {n}")
        return cls(bytes.fromhex(text))

    @property
    def fingerprint(self) -> str:
        """First 8 hex digits of SHA-256 of the key: tells keys apart without revealing them."""
        return hashlib.sha256(self._secret).hexdigest()[:8]

    def mac(self, data: bytes) -> str:
        """HMAC-SHA256 of ``data``, lower-case hex."""
        return hmac.new(self._secret, data, hashlib.sha256).hexdigest()

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SwarmKey) and hmac.compare_digest(self._secret, other._secret)

    def __hash__(self) -> int:
        return hash(self.fingerprint)

    def __repr__(self) -> str:
        return f"SwarmKey(<{len(self._secret)} bytes, fingerprint {self.fingerprint}>)"


def generate_key() -> str:
    """A new random 32-byte key, as 64 hex digits."""
    return secrets.token_hex(32)


def load_key(path: str | os.PathLike[str] | None = None, env: str | None = KEY_ENV) -> SwarmKey | None:
    """The configured swarm key, or None when none is configured.

    Parameters
    ----------
    path : path-like, optional
        File holding the key as hex. When given it is the only source consulted.
    env : str, optional
        Environment variable holding the key as hex, consulted when ``path`` is None;
        unset or empty means no key. ``None`` disables it.

    Returns
    -------
    SwarmKey or None

    Raises
    ------
    AuthError
        If the file cannot be read or either source does not hold a valid hex key.
    """
    if path is not None:
        source = f"key file {os.fspath(path)}"
        try:
            with open(path, "rb") as fh:
                raw = fh.read(4 * MAX_KEY_BYTES + 64)  # a key file is tiny; never slurp a huge one
        except OSError as exc:
            raise AuthError(f"{source}: cannot read: {exc.strerror or exc}") from None
        try:
            text = raw.decode("ascii")
        except UnicodeDecodeError:
            raise AuthError(f"{source}: expected hex digits, got non-ASCII content") from None
        return SwarmKey.from_hex(text, source=source)
    if env is None:
        return None
    value = os.environ.get(env, "")
    if not value.strip():
        return None
    return SwarmKey.from_hex(value, source=f"environment variable {env}")


def write_key(path: str | os.PathLike[str], *, overwrite: bool = False) -> SwarmKey:
    """Generate a key and write it as hex to ``path``, atomically, mode 0600.

    Through :func:`msgs_json.files.atomic_write` (a temporary file in the same directory,
    created 0600, flushed and renamed into place), so a reader sees either no key or the
    whole key, never a partial one.

    Parameters
    ----------
    path : path-like
        Destination file.
    overwrite : bool
        Replace an existing file. Off by default: replacing the key of a running
        swarm locks every node out.

    Returns
    -------
    SwarmKey
        The key written.

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is False.
    """
    target = Path(path)
    if target.exists() and not overwrite:
        raise FileExistsError(f"path: {target} exists (pass overwrite=True to replace it)")
    hex_key = generate_key()
    atomic_write(target, hex_key + "\n", mode=0o600, make_parents=False)
    return SwarmKey.from_hex(hex_key, source=str(target))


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
