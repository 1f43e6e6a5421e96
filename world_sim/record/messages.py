"""Plain values <-> the bag's standard messages, as ``rosbags`` typestore (ROS 2 Jazzy) classes.

Why not the classes of :mod:`msgs_json.conversions`: those are the ROS Python message packages, which
serialize only through rclpy (``rclpy.serialization``) and load the DDS type support; a bag written by
``swarmnav run`` must not need rclpy. The ``rosbags`` classes are plain dataclasses that its own CDR
serializer writes, byte for byte what rclpy would, so the same functions serve ``run`` and the world
node. The geometry (headings, marker layers, colours) is :mod:`msgs_json.planar`'s, shared with the live
topics. Stamps are integer nanoseconds of sim time; poses are planar (z = 0, rotation about z only).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from rosbags.typesys import Stores, get_typestore

from msgs_json.planar import (ADD, CLOUD_DTYPE, CLOUD_FIELDS, DELETE, MarkerLayer, array, cloud_points, finite,
                              quaternion_yaw, yaw_quaternion)

__all__ = ["TYPESTORE", "serialize", "deserialize", "stamp_ns", "pose_msg", "pose_of", "point_msg", "point_of",
           "path_msg", "path_of", "cloud_msg", "cloud_of", "markers_msg", "markers_of", "tf_static_msg",
           "clock_msg", "string_msg", "targets_msg", "targets_of", "CLOUD_FIELDS"]

#: The Jazzy message definitions (every message of the bag is one of these).
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_T = TYPESTORE.types
Time, Duration = _T["builtin_interfaces/msg/Time"], _T["builtin_interfaces/msg/Duration"]
Header, String, ColorRGBA = _T["std_msgs/msg/Header"], _T["std_msgs/msg/String"], _T["std_msgs/msg/ColorRGBA"]
Point, Quaternion, Pose = _T["geometry_msgs/msg/Point"], _T["geometry_msgs/msg/Quaternion"], _T["geometry_msgs/msg/Pose"]
PoseStamped, PointStamped = _T["geometry_msgs/msg/PoseStamped"], _T["geometry_msgs/msg/PointStamped"]
PoseArray = _T["geometry_msgs/msg/PoseArray"]
Vector3, Transform = _T["geometry_msgs/msg/Vector3"], _T["geometry_msgs/msg/Transform"]
TransformStamped, TFMessage = _T["geometry_msgs/msg/TransformStamped"], _T["tf2_msgs/msg/TFMessage"]
Path, Clock = _T["nav_msgs/msg/Path"], _T["rosgraph_msgs/msg/Clock"]
PointCloud2, PointField = _T["sensor_msgs/msg/PointCloud2"], _T["sensor_msgs/msg/PointField"]
CompressedImage = _T["sensor_msgs/msg/CompressedImage"]
Marker, MarkerArray, MeshFile = (_T["visualization_msgs/msg/Marker"], _T["visualization_msgs/msg/MarkerArray"],
                                 _T["visualization_msgs/msg/MeshFile"])

_CLOUD_DTYPE = CLOUD_DTYPE
_CLOUD_FIELDS = [PointField(name=name, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                 for i, name in enumerate(CLOUD_FIELDS)]
_EMPTY_BYTES = np.zeros(0, dtype=np.uint8)


def serialize(msg: Any) -> bytes:
    """CDR (little-endian) bytes of a typestore message."""
    return bytes(TYPESTORE.serialize_cdr(msg, msg.__msgtype__))


def deserialize(raw: bytes, msgtype: str) -> Any:
    """The typestore message of ``msgtype`` (e.g. ``nav_msgs/msg/Path``) in CDR bytes ``raw``."""
    return TYPESTORE.deserialize_cdr(raw, msgtype)


def stamp_ns(seconds: float) -> int:
    """Integer nanoseconds of ``seconds`` of sim time (>= 0)."""
    ns = int(round(finite(seconds, "seconds") * 1e9))
    if ns < 0:
        raise ValueError(f"seconds: must be >= 0, got {seconds!r}")
    return ns


def _time(ns: int) -> Any:
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _header(frame_id: str, ns: int) -> Any:
    if not isinstance(frame_id, str):
        raise ValueError(f"frame_id: must be a string, got {frame_id!r}")
    return Header(stamp=_time(ns), frame_id=frame_id)


def _ns(t: Any) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _pose(x: float, y: float, yaw: float) -> Any:
    return Pose(position=Point(x=float(x), y=float(y), z=0.0), orientation=Quaternion(*yaw_quaternion(yaw)))


def _xy_yaw(p: Any) -> tuple[float, float, float]:
    q = p.orientation
    return float(p.position.x), float(p.position.y), quaternion_yaw(q.x, q.y, q.z, q.w)


# ----------------------------------------------------------------------------
def pose_msg(x: float, y: float, yaw: float, *, frame_id: str, stamp: int) -> Any:
    """Planar pose as a geometry_msgs/PoseStamped stamped ``stamp`` ns."""
    return PoseStamped(header=_header(frame_id, stamp),
                       pose=_pose(finite(x, "x"), finite(y, "y"), finite(yaw, "yaw")))


def pose_of(msg: Any) -> tuple[float, float, float]:
    """(x, y, yaw) of a PoseStamped, yaw in (-pi, pi]."""
    return _xy_yaw(msg.pose)


def point_msg(x: float, y: float, *, frame_id: str, stamp: int) -> Any:
    """Planar point as a geometry_msgs/PointStamped (z = 0)."""
    return PointStamped(header=_header(frame_id, stamp), point=Point(x=finite(x, "x"), y=finite(y, "y"), z=0.0))


def point_of(msg: Any) -> tuple[float, float]:
    """(x, y) of a PointStamped."""
    return float(msg.point.x), float(msg.point.y)


def path_msg(states: np.ndarray, *, frame_id: str, stamps: Sequence[int]) -> Any:
    """A trajectory as a nav_msgs/Path, each pose stamped when the robot is to be there.

    Parameters
    ----------
    states : ndarray, shape (P, 3)
        (x, y, yaw) rows, P >= 1.
    frame_id : str
    stamps : sequence of int, length P
        Nanoseconds of each state; the path's own stamp is the first.
    """
    arr = array(states, "states", (None, 3))
    if not len(arr):
        raise ValueError("states: expected at least one state, got 0")
    if len(stamps) != len(arr):
        raise ValueError(f"stamps: expected {len(arr)} stamps to match states, got {len(stamps)}")
    poses = [PoseStamped(header=_header(frame_id, t), pose=_pose(x, y, yaw)) for (x, y, yaw), t in zip(arr, stamps)]
    return Path(header=_header(frame_id, stamps[0]), poses=poses)


def path_of(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """(states (P, 3) of (x, y, yaw), stamps (P,) int64 ns) of a Path."""
    states = np.array([_xy_yaw(p.pose) for p in msg.poses], dtype=float).reshape(-1, 3)
    return states, np.array([_ns(p.header.stamp) for p in msg.poses], dtype=np.int64)


def targets_msg(points: np.ndarray, *, frame_id: str, stamp: int) -> Any:
    """Where the targets are, (K, 2), as a geometry_msgs/PoseArray (target k is pose k; identity orientation)."""
    arr = array(points, "points", (None, 2))
    return PoseArray(header=_header(frame_id, stamp), poses=[_pose(x, y, 0.0) for x, y in arr])


def targets_of(msg: Any) -> np.ndarray:
    """(K, 2) of a PoseArray of :func:`targets_msg`."""
    return np.array([(float(p.position.x), float(p.position.y)) for p in msg.poses], dtype=float).reshape(-1, 2)


def cloud_msg(positions: np.ndarray, beliefs: np.ndarray, *, frame_id: str, stamp: int) -> Any:
    """The swarm as a sensor_msgs/PointCloud2: one point per sensor, fields x, y, z = 0, belief (float32).

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
    beliefs : ndarray, shape (N,)
    """
    pts = cloud_points(positions, beliefs)
    return PointCloud2(header=_header(frame_id, stamp), height=1, width=len(pts), fields=_CLOUD_FIELDS,
                       is_bigendian=False, point_step=_CLOUD_DTYPE.itemsize,
                       row_step=_CLOUD_DTYPE.itemsize * len(pts), data=pts.view(np.uint8), is_dense=True)


def cloud_of(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 2) float32, beliefs (N,) float32) of a cloud :func:`cloud_msg` wrote."""
    names = tuple(f.name for f in msg.fields)
    if names != CLOUD_FIELDS or msg.point_step != _CLOUD_DTYPE.itemsize or msg.is_bigendian:
        raise ValueError(f"msg: expected a little-endian float32 cloud of fields {CLOUD_FIELDS}, got {names}")
    pts = np.frombuffer(np.asarray(msg.data, dtype=np.uint8).tobytes(), dtype=_CLOUD_DTYPE)
    return np.stack([pts["x"], pts["y"]], axis=1), pts["belief"].copy()


def _marker(header: Any, layer: MarkerLayer) -> Any:
    live = layer.action != DELETE
    colors = [] if layer.colors is None or not live else \
        [ColorRGBA(r=float(r), g=float(g), b=float(b), a=1.0) for r, g, b in layer.colors]
    return Marker(
        header=header, ns=layer.ns, id=0, type=layer.kind, action=ADD if live else DELETE,
        pose=Pose(position=Point(x=layer.position[0], y=layer.position[1], z=0.0),
                  orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        scale=Vector3(*layer.scale), color=ColorRGBA(*layer.color), lifetime=Duration(sec=0, nanosec=0),
        frame_locked=False, points=[Point(x=float(x), y=float(y), z=0.0) for x, y in layer.points] if live else [],
        colors=colors, texture_resource="",
        texture=CompressedImage(header=Header(stamp=_time(0), frame_id=""), format="", data=_EMPTY_BYTES),
        uv_coordinates=[], text="", mesh_resource="", mesh_file=MeshFile(filename="", data=_EMPTY_BYTES),
        mesh_use_embedded_materials=False)


def markers_msg(layers: Sequence[MarkerLayer], *, frame_id: str, stamp: int) -> Any:
    """A visualization_msgs/MarkerArray of :func:`msgs_json.planar.marker_layers`' layers."""
    header = _header(frame_id, stamp)
    return MarkerArray(markers=[_marker(header, layer) for layer in layers])


def markers_of(msg: Any) -> dict[str, np.ndarray]:
    """Each ADD marker's points (P, 2) by namespace (the target: its position, shape (1, 2))."""
    out = {}
    for m in msg.markers:
        if m.action != DELETE:
            pts = [(p.x, p.y) for p in m.points] or [(m.pose.position.x, m.pose.position.y)]
            out[m.ns] = np.array(pts, dtype=float).reshape(-1, 2)
    return out


def tf_static_msg(parent: str, child: str, *, stamp: int) -> Any:
    """tf2_msgs/TFMessage of one identity transform ``parent`` -> ``child``."""
    if not isinstance(child, str) or not child:
        raise ValueError(f"child: must be a non-empty string, got {child!r}")
    t = TransformStamped(header=_header(parent, stamp), child_frame_id=child,
                         transform=Transform(translation=Vector3(x=0.0, y=0.0, z=0.0),
                                             rotation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)))
    return TFMessage(transforms=[t])


def clock_msg(stamp: int) -> Any:
    """rosgraph_msgs/Clock of sim time ``stamp`` ns."""
    return Clock(clock=_time(stamp))


def string_msg(text: str) -> Any:
    """std_msgs/String."""
    if not isinstance(text, str):
        raise ValueError(f"text: must be a string, got {type(text).__name__}")
    return String(data=text)
