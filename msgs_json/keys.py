"""The swarm key, the topic keys derived from it, and the key files that hold either.

Every message is signed with HMAC-SHA256 under the key of the topic it travels on (:mod:`msgs_json.wire`);
a topic key is derived from the one swarm key (:meth:`SwarmKey.topic_secret`). Least privilege: only the
world (the launch) holds the swarm key; every other node holds the keys of its own topics only
(:class:`TopicKeys`, :func:`keys_for`), so a captured sensor can sign as itself and nobody else. A key file
holds either a swarm key (64 hex digits, :func:`write_key`) or a set of topic keys (canonical JSON,
:func:`write_topic_keys`); :func:`load_key` is the one loader of both. Errors name the key's source and
never echo its content, which is a secret.

Nothing here imports rclpy.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import secrets
from pathlib import Path
from typing import Mapping, Union

from .files import atomic_write
from .jsontext import MessageError, canonical_json, parse
from .topics import CMD, NEIGHBOURS, SENSOR_LEAVES, STATUS, sensor_topic

__all__ = ["AuthError", "KEY_ENV", "MAX_KEY_BYTES", "MIN_KEY_BYTES", "NodeKey", "SwarmKey", "TopicKeys",
           "generate_key", "keys_for", "load_key", "load_swarm_key", "node_topics", "write_key",
           "write_topic_keys"]

#: Environment variable holding the hex key when no key file is given.
KEY_ENV = "SWARMNAV_KEY"
#: Shortest accepted key; HMAC-SHA256 gains nothing beyond 64 bytes.
MIN_KEY_BYTES = 16
MAX_KEY_BYTES = 64
_HEX = re.compile(r"[0-9a-fA-F]*")
# Domain separation: a topic key is never equal to an HMAC the swarm key produces for a message.
_TOPIC_LABEL = b"swarmnav topic key/1\x00"
#: The ``schema`` of a topic-key file.
TOPIC_KEYS_SCHEMA = "swarmnav-topic-keys/1"
# A topic-key file of 10^4 sensors is ~3 MB; never slurp an arbitrary file.
_MAX_KEY_FILE_BYTES = 16 * 2**20
_SPEC = re.compile(r"sensor:([0-9]+(?:-[0-9]+)?(?:,[0-9]+(?:-[0-9]+)?)*)|navigator")
_SECRET_HEX = re.compile(r"[0-9a-f]{64}")
_FINGERPRINT = re.compile(r"[0-9a-f]{8}")
# The robot's topics: the navigator verifies neighbours, signs cmd and its status.
_NAVIGATOR_TOPICS = (NEIGHBOURS, CMD, STATUS)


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

    def topic_secret(self, topic: str) -> bytes:
        """The secret that signs ``topic``'s messages: HMAC-SHA256(swarm key, label + topic), 32 bytes.

        ``topic`` is the relative topic name (``"sensors/s3/rx"``, ``"robot/cmd"``), the same for sender
        and receiver whatever the namespace. The swarm key derives every topic's.
        """
        if not isinstance(topic, str) or not topic:
            raise ValueError(f"topic: expected a non-empty string, got {topic!r}")
        return bytes.fromhex(self.mac(_TOPIC_LABEL + topic.encode("utf-8")))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SwarmKey) and hmac.compare_digest(self._secret, other._secret)

    def __hash__(self) -> int:
        return hash(self.fingerprint)

    def __repr__(self) -> str:
        return f"SwarmKey(<{len(self._secret)} bytes, fingerprint {self.fingerprint}>)"


class TopicKeys:
    """The keys of some topics only: what a node that is not the world holds.

    Made by :func:`keys_for` (from the swarm key) or read from a key file (:func:`load_key`). A
    :class:`~msgs_json.wire.Wire` asks it for each topic it uses (:meth:`topic_secret`); a topic it has no
    key for is refused then, at the node's start, naming the topic.

    Parameters
    ----------
    secrets : mapping of str to bytes
        Topic name -> its 32-byte secret.
    label : str
        Whose keys these are, as :func:`node_topics` reads it (``"sensor:0-49"``, ``"navigator"``).
    master_fingerprint : str
        :attr:`SwarmKey.fingerprint` of the swarm key they derive from (8 hex digits).
    source : str
        What to name in errors (``"key file s7.key"``).
    """

    __slots__ = ("_secrets", "label", "master_fingerprint", "source")

    def __init__(self, secrets: Mapping[str, bytes], *, label: str, master_fingerprint: str,
                 source: str = "topic keys") -> None:
        if not isinstance(secrets, Mapping) or not secrets:
            raise AuthError(f"{source}: secrets: expected a non-empty mapping of topic to key")
        for topic, secret in secrets.items():
            if not isinstance(topic, str) or not isinstance(secret, bytes) or len(secret) != 32:
                raise AuthError(f"{source}: the key of topic {topic!r}: expected 32 bytes")
        if not isinstance(master_fingerprint, str) or _FINGERPRINT.fullmatch(master_fingerprint) is None:
            raise AuthError(f"{source}: master: expected 8 lower-case hex digits")
        self._secrets = dict(secrets)
        self.label = label
        self.master_fingerprint = master_fingerprint
        self.source = source

    @property
    def topics(self) -> tuple[str, ...]:
        """The topics these keys sign, sorted."""
        return tuple(sorted(self._secrets))

    @property
    def fingerprint(self) -> str:
        """The swarm key's fingerprint: equal on every node of one swarm, whatever keys each holds."""
        return self.master_fingerprint

    def topic_secret(self, topic: str) -> bytes:
        """The secret of ``topic``; :class:`AuthError` naming the topic if these keys do not include it."""
        secret = self._secrets.get(topic)
        if secret is None:
            raise AuthError(f"{self.source}: holds no key for topic {topic} (it holds the keys of {self.label})")
        return secret

    def to_text(self) -> str:
        """The key file's content: canonical JSON (``schema``, ``for``, ``master``, ``keys``) and a newline."""
        keys = {t: s.hex() for t, s in sorted(self._secrets.items())}
        return canonical_json({"schema": TOPIC_KEYS_SCHEMA, "for": self.label, "master": self.master_fingerprint,
                               "keys": keys}) + "\n"

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, TopicKeys) and self.label == other.label and self._secrets.keys() == other._secrets.keys()
                and all(hmac.compare_digest(s, other._secrets[t]) for t, s in self._secrets.items()))

    def __hash__(self) -> int:
        return hash((self.label, self.master_fingerprint))

    def __repr__(self) -> str:
        return f"TopicKeys(<{len(self._secrets)} topics of {self.label}, master {self.master_fingerprint}>)"


#: What a node signs and verifies with: the swarm key (the world) or some topics' keys (everyone else).
NodeKey = Union[SwarmKey, TopicKeys]


def node_topics(label: str) -> tuple[str, ...]:
    """The topics a node needs the keys of: ``"sensor:<ids>"`` (each one's tx, rx, detect) or ``"navigator"``.

    ``<ids>`` as the sensor host's ``--ids``: ``7``, ``0-49``, ``0-9,20``. The navigator's are
    ``robot/neighbours`` (verified), ``robot/cmd`` and ``mission/status`` (signed).

    Raises
    ------
    ValueError
        A label of another form, or an empty or descending range, naming the label.
    """
    if not isinstance(label, str) or _SPEC.fullmatch(label) is None:
        raise ValueError(f"for: expected sensor:<ids> (e.g. sensor:7 or sensor:0-49) or navigator, got {label!r}")
    if label == "navigator":
        return _NAVIGATOR_TOPICS
    ids: set[int] = set()
    for part in label.split(":", 1)[1].split(","):
        lo, _, hi = part.partition("-")
        a, b = int(lo), int(hi or lo)
        if b < a:
            raise ValueError(f"for: descending range {part!r} in {label!r}")
        ids.update(range(a, b + 1))
    return tuple(sensor_topic(i, leaf) for i in sorted(ids) for leaf in SENSOR_LEAVES)


def keys_for(master: NodeKey, label: str) -> TopicKeys:
    """The topic keys the node ``label`` (:func:`node_topics`) holds, from the swarm key ``master``.

    ``master`` may also be topic keys that include all of ``label``'s (a remote worker hands each of its
    processes its share); one it lacks is an :class:`AuthError` naming the topic.
    """
    if not isinstance(master, (SwarmKey, TopicKeys)):
        raise AuthError(f"master: expected a swarm key, got {type(master).__name__}")
    topics = node_topics(label)
    return TopicKeys({t: master.topic_secret(t) for t in topics}, label=label,
                     master_fingerprint=master.fingerprint)


def generate_key() -> str:
    """A new random 32-byte key, as 64 hex digits."""
    return secrets.token_hex(32)


def load_key(path: str | os.PathLike[str] | None = None, env: str | None = KEY_ENV) -> NodeKey | None:
    """The configured key: a swarm key or a node's topic keys; None when none is configured.

    The one loader of key files: a file of hex digits is a swarm key, a file that opens with ``{`` the
    topic keys :func:`write_topic_keys` wrote (checked whole: its schema, its ``for`` label and exactly the
    keys that label needs, each 32 bytes).

    Parameters
    ----------
    path : path-like, optional
        The key file. When given it is the only source consulted.
    env : str, optional
        Environment variable holding a swarm key as hex, consulted when ``path`` is None;
        unset or empty means no key. ``None`` disables it.

    Returns
    -------
    SwarmKey, TopicKeys or None

    Raises
    ------
    AuthError
        If the file cannot be read, is truncated or malformed, or either source holds no valid key;
        one line naming the source, never its content.
    """
    if path is not None:
        source = f"key file {os.fspath(path)}"
        try:
            with open(path, "rb") as fh:
                raw = fh.read(_MAX_KEY_FILE_BYTES + 1)
        except OSError as exc:
            raise AuthError(f"{source}: cannot read: {exc.strerror or exc}") from None
        if len(raw) > _MAX_KEY_FILE_BYTES:
            raise AuthError(f"{source}: larger than {_MAX_KEY_FILE_BYTES} bytes, not a key file")
        try:
            text = raw.decode("ascii")
        except UnicodeDecodeError:
            raise AuthError(f"{source}: expected hex digits or topic keys, got non-ASCII content") from None
        if text.lstrip().startswith("{"):
            return _topic_keys_from_text(text, source)
        return SwarmKey.from_hex(text, source=source)
    if env is None:
        return None
    value = os.environ.get(env, "")
    if not value.strip():
        return None
    return SwarmKey.from_hex(value, source=f"environment variable {env}")


def load_swarm_key(path: str | os.PathLike[str]) -> SwarmKey:
    """The swarm key of the key file ``path``: what the world and ``keygen --master`` need.

    Raises
    ------
    AuthError
        As :func:`load_key`, and for a file of topic keys (naming whose they are).
    """
    key = load_key(path, env=None)
    if isinstance(key, TopicKeys):
        raise AuthError(f"key file {os.fspath(path)}: holds the topic keys of {key.label}, not the swarm key")
    return key


def _topic_keys_from_text(text: str, source: str) -> TopicKeys:
    """Parse and check a topic-key file; every complaint names ``source`` and a field, never a secret."""
    try:
        obj = parse(text, context=source, max_bytes=_MAX_KEY_FILE_BYTES)
    except MessageError:
        # The parser's message may quote the text, which holds secrets.
        raise AuthError(f"{source}: truncated or malformed topic keys (not one JSON object)") from None
    fields = ("schema", "for", "master", "keys")
    for name in fields:
        if name not in obj:
            raise AuthError(f"{source}: missing field {name} (a topic-key file has schema, for, master and keys)")
    extra = next((name for name in obj if name not in fields), None)
    if extra is not None:
        raise AuthError(f"{source}: unexpected field {extra[:40]!r} (a topic-key file has schema, for, master and keys)")
    if obj["schema"] != TOPIC_KEYS_SCHEMA:
        raise AuthError(f"{source}: schema: expected {TOPIC_KEYS_SCHEMA!r}")
    try:
        wanted = node_topics(obj["for"])
    except ValueError as exc:
        raise AuthError(f"{source}: {exc}") from None
    keys = obj["keys"]
    if not isinstance(keys, dict):
        raise AuthError(f"{source}: keys: expected an object of topic to 64 hex digits")
    missing = [t for t in wanted if t not in keys]
    if missing:
        raise AuthError(f"{source}: keys: no key for topic {missing[0]} ({len(missing)} of the "
                        f"{len(wanted)} topics of {obj['for']} missing)")
    extra = sorted(set(keys) - set(wanted))
    if extra:
        raise AuthError(f"{source}: keys: {str(extra[0])[:80]!r} is not a topic of {obj['for']}")
    for topic in wanted:
        if not isinstance(keys[topic], str) or _SECRET_HEX.fullmatch(keys[topic]) is None:
            raise AuthError(f"{source}: keys: the key of {topic}: expected 64 lower-case hex digits")
    if not isinstance(obj["master"], str) or _FINGERPRINT.fullmatch(obj["master"]) is None:
        raise AuthError(f"{source}: master: expected the swarm key's fingerprint, 8 lower-case hex digits")
    return TopicKeys({t: bytes.fromhex(keys[t]) for t in wanted}, label=obj["for"],
                     master_fingerprint=obj["master"], source=source)


def _check_new(target: Path, overwrite: bool) -> None:
    if target.exists() and not overwrite:
        raise FileExistsError(f"path: {target} exists (pass overwrite=True to replace it)")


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
    _check_new(target, overwrite)
    hex_key = generate_key()
    atomic_write(target, hex_key + "\n", mode=0o600, make_parents=False)
    return SwarmKey.from_hex(hex_key, source=str(target))


def write_topic_keys(path: str | os.PathLike[str], keys: TopicKeys, *, overwrite: bool = False) -> None:
    """Write ``keys`` (e.g. :func:`keys_for`) to ``path`` as :func:`load_key` reads them: atomically, mode 0600.

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is False.
    """
    if not isinstance(keys, TopicKeys):
        raise AuthError(f"keys: expected TopicKeys, got {type(keys).__name__}")
    target = Path(path)
    _check_new(target, overwrite)
    atomic_write(target, keys.to_text(), mode=0o600, make_parents=False)
