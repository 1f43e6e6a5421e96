"""The swarm key: its type, how it is loaded from a file or the environment, and how a key file is written.

One shared HMAC-SHA256 key signs every message (:mod:`msgs_json.auth`). Errors name the key's source
and never echo its content, which is a secret.

Nothing here imports rclpy.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import secrets
from pathlib import Path

from .files import atomic_write
from .jsontext import MessageError

__all__ = ["AuthError", "KEY_ENV", "MAX_KEY_BYTES", "MIN_KEY_BYTES", "SwarmKey", "generate_key", "load_key",
           "write_key"]

#: Environment variable holding the hex key when no key file is given.
KEY_ENV = "SWARMNAV_KEY"
#: Shortest accepted key; HMAC-SHA256 gains nothing beyond 64 bytes.
MIN_KEY_BYTES = 16
MAX_KEY_BYTES = 64
_HEX = re.compile(r"[0-9a-fA-F]*")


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
