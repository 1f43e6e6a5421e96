"""Plain values <-> common_interfaces messages (geometry_msgs, nav_msgs, visualization_msgs).

Only message classes are imported here, never rclpy, so the conversions are
testable without a ROS context. Poses are planar: (x, y, yaw) with z = 0 and a
quaternion rotating about z only. Stamps are ``builtin_interfaces/Time`` given
as ``(sec, nanosec)``, an existing ``Time``, or None (zero: "latest" for tf).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from msgs_json.planar import array as _array
from msgs_json.planar import MarkerLayer, belief_colors, marker_layers, quaternion_yaw, yaw_quaternion
from msgs_json.planar import finite as _finite

__all__ = [
    "belief_colors",
    "mission_markers",
    "msg_to_path",
    "msg_to_point",
    "msg_to_pose",
    "path_to_msg",
    "point_to_msg",
    "pose_to_msg",
    "quaternion_to_yaw",
    "yaw_to_quaternion",
]

_INT32 = 2**31


# ----------------------------------------------------------------------------
def _stamp(stamp: Any) -> Time:
    if stamp is None:
        return Time()
    if isinstance(stamp, Time):
        return Time(sec=stamp.sec, nanosec=stamp.nanosec)
    try:
        sec, nanosec = stamp
    except (TypeError, ValueError):
        raise ValueError(f"stamp: expected (sec, nanosec), a Time or None, got {stamp!r}") from None
    if (isinstance(sec, bool) or not isinstance(sec, (int, np.integer))
            or isinstance(nanosec, bool) or not isinstance(nanosec, (int, np.integer))):
        raise ValueError(f"stamp: sec and nanosec must be integers, got {stamp!r}")
    if not -_INT32 <= sec < _INT32 or not 0 <= nanosec < 1_000_000_000:
        raise ValueError(f"stamp: need int32 sec and 0 <= nanosec < 1e9, got {stamp!r}")
    return Time(sec=int(sec), nanosec=int(nanosec))


def _header(frame_id: Any, stamp: Any) -> Header:
    if not isinstance(frame_id, str):
        raise ValueError(f"frame_id: must be a string, got {frame_id!r}")
    return Header(frame_id=frame_id, stamp=_stamp(stamp))


# ----------------------------------------------------------------------------
def yaw_to_quaternion(yaw: float) -> Quaternion:
    """Unit quaternion of a rotation by ``yaw`` about z."""
    x, y, z, w = yaw_quaternion(yaw)
    return Quaternion(x=x, y=y, z=z, w=w)


def quaternion_to_yaw(q: Quaternion) -> float:
    """Yaw (ZYX Euler) of ``q`` in (-pi, pi].

    ``q`` need not be normalised nor a pure rotation about z: the formula used is
    invariant to the quaternion's scale and returns the heading of its x axis.
    """
    return quaternion_yaw(*(getattr(q, k) for k in "xyzw"))


def pose_to_msg(x: float, y: float, yaw: float, *, frame_id: str,
                stamp: tuple[int, int] | Time | None = None) -> PoseStamped:
    """Planar pose as a ``geometry_msgs/PoseStamped`` (z = 0)."""
    return PoseStamped(header=_header(frame_id, stamp), pose=_pose(
        _finite(x, "x"), _finite(y, "y"), _finite(yaw, "yaw")))


def _pose(x: float, y: float, yaw: float) -> Pose:
    return Pose(position=Point(x=x, y=y, z=0.0), orientation=yaw_to_quaternion(yaw))


def msg_to_pose(msg: PoseStamped) -> tuple[float, float, float]:
    """(x, y, yaw) of a ``PoseStamped``, yaw in (-pi, pi]; z is dropped."""
    if not isinstance(msg, PoseStamped):
        raise ValueError(f"msg: expected a PoseStamped, got {type(msg).__name__}")
    p = msg.pose.position
    return float(p.x), float(p.y), quaternion_to_yaw(msg.pose.orientation)


def point_to_msg(x: float, y: float, *, frame_id: str,
                 stamp: tuple[int, int] | Time | None = None) -> PointStamped:
    """Planar point as a ``geometry_msgs/PointStamped`` (z = 0)."""
    return PointStamped(header=_header(frame_id, stamp),
                        point=Point(x=_finite(x, "x"), y=_finite(y, "y"), z=0.0))


def msg_to_point(msg: PointStamped) -> tuple[float, float]:
    """(x, y) of a ``PointStamped``."""
    if not isinstance(msg, PointStamped):
        raise ValueError(f"msg: expected a PointStamped, got {type(msg).__name__}")
    return float(msg.point.x), float(msg.point.y)


def path_to_msg(states: np.ndarray, *, frame_id: str,
                stamp: tuple[int, int] | Time | None = None) -> Path:
    """Trajectory as a ``nav_msgs/Path``.

    Parameters
    ----------
    states : ndarray, shape (P, 3)
        Rows of (x, y, yaw); P may be 0.
    frame_id : str
    stamp : (sec, nanosec), Time or None
        Stamp of the path and of every pose in it.
    """
    arr = _array(states, "states", (None, 3))
    header = _header(frame_id, stamp)
    poses = [PoseStamped(header=header, pose=_pose(float(x), float(y), float(yaw))) for x, y, yaw in arr]
    return Path(header=header, poses=poses)


def msg_to_path(msg: Path) -> np.ndarray:
    """States of a ``nav_msgs/Path``: ndarray (P, 3) of (x, y, yaw), yaw in (-pi, pi]."""
    if not isinstance(msg, Path):
        raise ValueError(f"msg: expected a nav_msgs Path, got {type(msg).__name__}")
    out = np.empty((len(msg.poses), 3))
    for i, ps in enumerate(msg.poses):
        p = ps.pose.position
        out[i] = (p.x, p.y, quaternion_to_yaw(ps.pose.orientation))
    return out


# ----------------------------------------------------------------------------
def _points(xy: np.ndarray, z: float = 0.0) -> list[Point]:
    return [Point(x=float(x), y=float(y), z=z) for x, y in xy]


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _marker(header: Header, ns: str, kind: int, *, scale: tuple[float, float, float],
            color: ColorRGBA, points: list[Point] | None = None) -> Marker:
    m = Marker(header=header, ns=ns, id=0, type=kind, action=Marker.ADD, color=color)
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = scale
    if points is not None:
        m.points = points
    return m


def mission_markers(*, sensor_positions: np.ndarray, beliefs: np.ndarray,
                    target: np.ndarray | None = None,
                    obstacles: Sequence[Sequence[float]] | np.ndarray = (),
                    trajectory: np.ndarray | None = None,
                    waypoints: np.ndarray | None = None,
                    frame_id: str,
                    stamp: tuple[int, int] | Time | None = None,
                    sensor_size: float = 4.0,
                    line_width: float = 1.0,
                    targets: np.ndarray | None = None,
                    visited: Sequence[bool] | None = None,
                    odometry: np.ndarray | None = None,
                    blocked: np.ndarray | None = None) -> MarkerArray:
    """RViz markers of a mission: sensors coloured by belief, target, obstacles, path, waypoints.

    One marker per layer, each with its own namespace and id 0, so republishing
    replaces the previous drawing. An empty or absent layer is sent as a DELETE.

    Parameters
    ----------
    sensor_positions : ndarray, shape (N, 2)
    beliefs : ndarray, shape (N,)
        Colour of each sensor (viridis over [0, 1]).
    target : ndarray, shape (2,), optional
    obstacles : array-like, shape (O, 3)
        Circles (x, y, radius), drawn as one LINE_LIST of outlines.
    trajectory : ndarray, shape (P, 2) or (P, 3), optional
        Robot positions (a yaw column is ignored), drawn as a LINE_STRIP.
    waypoints : ndarray, shape (W, 2), optional
        Drawn as POINTS.
    frame_id : str
    stamp : (sec, nanosec), Time or None
    sensor_size : float
        Sphere diameter of the sensors and point size of the waypoints (area units).
    line_width : float
        Width of the trajectory and obstacle outlines.
    targets : ndarray, shape (K, 2), optional
        Several or moving targets, where they are now (new: a ``targets`` layer).
    visited : sequence of bool, shape (K,), optional
        Which of ``targets`` the robot has visited (drawn green; the others red).
    odometry : ndarray, shape (P, 2) or (P, 3), optional
        The robot's odometry positions (a robot with a motion model), one more LINE_STRIP.
    blocked : ndarray, shape (B, 2, 2), optional
        The links in radio range that a disc blocks (``obstacles_block_radio``), a last LINE_LIST.

    Returns
    -------
    MarkerArray
        Namespaces ``sensors`` (SPHERE_LIST), ``target`` (SPHERE), ``obstacles``
        (LINE_LIST), ``trajectory`` (LINE_STRIP), ``waypoints`` (POINTS), in that order, then
        ``odometry`` (LINE_STRIP) when given, with ``targets`` a ``targets`` (SPHERE_LIST), and with
        ``blocked`` a last ``blocked`` (LINE_LIST).
    """
    header = _header(frame_id, stamp)
    layers = marker_layers(sensor_positions=sensor_positions, beliefs=beliefs, target=target, obstacles=obstacles,
                           trajectory=trajectory, waypoints=waypoints, sensor_size=sensor_size,
                           line_width=line_width, targets=targets, visited=visited, odometry=odometry,
                           blocked=blocked)
    return MarkerArray(markers=[_layer_marker(header, layer) for layer in layers])


def _layer_marker(header: Header, layer: MarkerLayer) -> Marker:
    if layer.action == Marker.DELETE:
        return Marker(header=header, ns=layer.ns, id=0, type=layer.kind, action=Marker.DELETE)
    m = _marker(header, layer.ns, layer.kind, scale=layer.scale, color=_color(*layer.color),
                points=_points(layer.points) if len(layer.points) else None)
    m.pose.position.x, m.pose.position.y = layer.position
    if layer.colors is not None:
        m.colors = [_color(float(r), float(g), float(b)) for r, g, b in layer.colors]
    return m
