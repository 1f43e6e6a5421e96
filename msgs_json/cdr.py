"""std_msgs/String in CDR: what the nodes publish (``publish(bytes)``) and take from ``raw=True`` subscriptions.

Publishing and subscribing serialized skips building a Python message object per sample (half the cost of
a publish here). Other subscribers and publishers of these topics see and send ordinary std_msgs/String.

Nothing here imports rclpy.
"""

from __future__ import annotations

import struct

from .jsontext import MessageError

__all__ = ["to_cdr", "from_cdr", "string_bytes"]

# Encapsulation header (XCDR1, little endian), uint32 length (with the NUL), UTF-8 bytes, NUL.
_CDR_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")


def to_cdr(text: str) -> bytes:
    """``text`` as a serialized std_msgs/String (what ``rclpy.serialization.serialize_message`` gives)."""
    data = text.encode("utf-8")
    return b"".join((_CDR_LE, _U32.pack(len(data) + 1), data, b"\x00"))


def from_cdr(raw: bytes) -> str:
    """The ``data`` of a serialized std_msgs/String (XCDR1 or plain XCDR2, either byte order).

    Raises
    ------
    msgs_json.MessageError
        If ``raw`` is not one (bad header, length or terminator, not UTF-8).
    """
    data = string_bytes(raw)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MessageError(f"message: string is not valid UTF-8 at byte {exc.start}") from None


def string_bytes(raw: bytes) -> bytes:
    """The string of a serialized std_msgs/String as its bytes, not decoded (:func:`from_cdr` less the UTF-8).

    The wire's fast path reads ASCII texts as bytes: parsing, matching and hashing them needs no str.

    Raises
    ------
    msgs_json.MessageError
        If ``raw`` is not one (bad header, length or terminator).
    """
    if len(raw) >= 9 and raw[:4] == _CDR_LE:  # what rclpy writes here, in one unpack: as below, sooner
        n = _U32.unpack_from(raw, 4)[0]
        if 0 < n and 0 <= len(raw) - 8 - n <= 3 and raw[7 + n] == 0:
            return raw[8:7 + n]
    if len(raw) < 9 or raw[0] != 0 or raw[1] not in (0, 1, 6, 7):
        raise MessageError("message: not a serialized std_msgs/String (bad CDR header)")
    n = int.from_bytes(raw[4:8], "little" if raw[1] & 1 else "big")
    # A serializer may pad the end to a multiple of 4; nothing else may follow the string.
    if n < 1 or 8 + n > len(raw) or len(raw) - (8 + n) > 3 or raw[7 + n] != 0:
        raise MessageError("message: not a serialized std_msgs/String (bad string length)")
    return raw[8:7 + n]
