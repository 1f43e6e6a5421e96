"""The swarm's messages: versioned JSON schemas, HMAC authentication, the wire, topic names, ROS glue.

``import msgs_json`` loads neither rclpy nor any ROS message package. The modules:

- ``schemas`` (the one table of every message's fields; ``encode``/``decode``), ``fields`` (the field specs),
  ``fastcheck`` (the fast checks generated from the table), ``jsontext`` (canonical JSON, the strict parser),
  ``auth`` (``sign``, ``Verifier``, ``Codec``), ``keys`` (the swarm key, key files), ``replay`` (the replay
  rule), ``wire`` (per-topic keys, the nodes' fast and strict codecs, reject counters), ``cdr``
  (std_msgs/String as bytes), ``topics`` (topic names), ``files`` (``atomic_write``): standard library, numpy
  and orjson only;
- ``conversions``: common_interfaces message classes <-> plain values, RViz markers (imports the message
  packages, never rclpy);
- ``ros``: QoS profiles, the rclpy session, spinning, key resolution, a node's ``main`` (the only module
  that imports rclpy).
"""

from .auth import AuthError, Codec, SwarmKey, Verifier, generate_key, load_key, sign, write_key
from .schemas import (
    KINDS,
    MAX_LIST_LENGTH,
    MAX_MESSAGE_BYTES,
    MAX_TEXT_LENGTH,
    STATES,
    MessageError,
    canonical_json,
    decode,
    decode_any,
    encode,
    schema_id,
)

__all__ = [
    "AuthError",
    "Codec",
    "KINDS",
    "MAX_LIST_LENGTH",
    "MAX_MESSAGE_BYTES",
    "MAX_TEXT_LENGTH",
    "MessageError",
    "STATES",
    "SwarmKey",
    "Verifier",
    "canonical_json",
    "decode",
    "decode_any",
    "encode",
    "generate_key",
    "load_key",
    "schema_id",
    "sign",
    "write_key",
]
