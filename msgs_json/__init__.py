"""JSON messages of the swarm: versioned schemas, HMAC authentication, ROS type conversions.

``schemas`` and ``auth`` need nothing beyond the standard library and numpy;
``conversions`` imports the common_interfaces message classes (never rclpy).
"""

from .auth import AuthError, Codec, SwarmKey, Verifier, generate_key, load_key, sign, write_key
from .conversions import (
    belief_colors,
    mission_markers,
    msg_to_path,
    msg_to_point,
    msg_to_pose,
    path_to_msg,
    point_to_msg,
    pose_to_msg,
    quaternion_to_yaw,
    yaw_to_quaternion,
)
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
    "belief_colors",
    "canonical_json",
    "decode",
    "decode_any",
    "encode",
    "generate_key",
    "load_key",
    "mission_markers",
    "msg_to_path",
    "msg_to_point",
    "msg_to_pose",
    "path_to_msg",
    "point_to_msg",
    "pose_to_msg",
    "quaternion_to_yaw",
    "schema_id",
    "sign",
    "write_key",
    "yaw_to_quaternion",
]
