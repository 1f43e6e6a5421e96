"""Plain values <-> common_interfaces messages (geometry_msgs, nav_msgs, visualization_msgs).

Only message classes are imported here, never rclpy, so the conversions are
testable without a ROS context. Poses are planar: (x, y, yaw) with z = 0 and a
quaternion rotating about z only. Stamps are ``builtin_interfaces/Time`` given
as ``(sec, nanosec)``, an existing ``Time``, or None (zero: "latest" for tf).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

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

# viridis sampled at 17 evenly spaced points (from matplotlib's table); linear
# interpolation stays within 0.021 of matplotlib's 256-entry map on every channel,
# while importing matplotlib's colormaps in a node only to colour markers costs ~0.12 s
# (numpy already loaded) plus matplotlib's start-up files.
_VIRIDIS = np.array([
    (0.2670, 0.0049, 0.3294),
    (0.2823, 0.0950, 0.4173),
    (0.2788, 0.1755, 0.4834),
    (0.2590, 0.2515, 0.5247),
    (0.2297, 0.3224, 0.5457),
    (0.1994, 0.3876, 0.5546),
    (0.1727, 0.4488, 0.5579),
    (0.1490, 0.5081, 0.5573),
    (0.1276, 0.5669, 0.5506),
    (0.1206, 0.6258, 0.5335),
    (0.1579, 0.6838, 0.5017),
    (0.2461, 0.7389, 0.4520),
    (0.3692, 0.7889, 0.3829),
    (0.5160, 0.8312, 0.2943),
    (0.6785, 0.8637, 0.1895),
    (0.8456, 0.8873, 0.0997),
    (0.9932, 0.9062, 0.1439),
])
_VIRIDIS_X = np.linspace(0.0, 1.0, len(_VIRIDIS))

# Segments per obstacle circle of the LINE_LIST: the chord error at 32 is 0.5 % of r.
_CIRCLE_SEGMENTS = 32
_INT32 = 2**31


# ----------------------------------------------------------------------------
def _finite(value: Any, name: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return out


def _array(value: Any, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (None: any length)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be numeric, got {type(value).__name__}") from None
    if arr.size == 0 and len(shape) == 2 and shape[0] is None:
        arr = arr.reshape(0, 2 if shape[1] is None else shape[1])
    want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + (",)" if len(shape) == 1 else ")")
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite")
    return arr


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


def _wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    out = math.remainder(angle, 2.0 * math.pi)
    return math.pi if out == -math.pi else out


# ----------------------------------------------------------------------------
def yaw_to_quaternion(yaw: float) -> Quaternion:
    """Unit quaternion of a rotation by ``yaw`` about z."""
    half = 0.5 * _finite(yaw, "yaw")
    return Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def quaternion_to_yaw(q: Quaternion) -> float:
    """Yaw (ZYX Euler) of ``q`` in (-pi, pi].

    ``q`` need not be normalised nor a pure rotation about z: the formula used is
    invariant to the quaternion's scale and returns the heading of its x axis.
    """
    x, y, z, w = (_finite(getattr(q, k), f"q.{k}") for k in "xyzw")
    num = 2.0 * (w * z + x * y)
    den = w * w + x * x - y * y - z * z
    if num == 0.0 and den == 0.0:
        raise ValueError(f"q: has no defined yaw, got {(x, y, z, w)}")
    return _wrap(math.atan2(num, den))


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
def belief_colors(beliefs: np.ndarray) -> np.ndarray:
    """viridis colours of beliefs in [0, 1] (clipped).

    Parameters
    ----------
    beliefs : ndarray, shape (N,)

    Returns
    -------
    ndarray, shape (N, 3)
        RGB in [0, 1].
    """
    b = np.clip(_array(beliefs, "beliefs", (None,)), 0.0, 1.0)
    return np.stack([np.interp(b, _VIRIDIS_X, _VIRIDIS[:, k]) for k in range(3)], axis=1)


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


def _deleted(header: Header, ns: str, kind: int) -> Marker:
    # Same ns/id with DELETE so a layer that is now empty disappears from RViz
    # instead of keeping its last drawing; RViz also rejects LINE_STRIPs of < 2 points.
    return Marker(header=header, ns=ns, id=0, type=kind, action=Marker.DELETE)


def _circles(obstacles: np.ndarray) -> np.ndarray:
    """LINE_LIST endpoints of obstacle outlines: ndarray (O * 2 * segments, 2)."""
    t = np.linspace(0.0, 2.0 * np.pi, _CIRCLE_SEGMENTS + 1)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)  # (S+1, 2)
    pts = obstacles[:, None, :2] + obstacles[:, None, 2:3] * ring[None]  # (O, S+1, 2)
    seg = np.stack([pts[:, :-1], pts[:, 1:]], axis=2)  # (O, S, 2, 2)
    return seg.reshape(-1, 2)


def mission_markers(*, sensor_positions: np.ndarray, beliefs: np.ndarray,
                    target: np.ndarray | None = None,
                    obstacles: Sequence[Sequence[float]] | np.ndarray = (),
                    trajectory: np.ndarray | None = None,
                    waypoints: np.ndarray | None = None,
                    frame_id: str,
                    stamp: tuple[int, int] | Time | None = None,
                    sensor_size: float = 4.0,
                    line_width: float = 1.0) -> MarkerArray:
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

    Returns
    -------
    MarkerArray
        Namespaces ``sensors`` (SPHERE_LIST), ``target`` (SPHERE), ``obstacles``
        (LINE_LIST), ``trajectory`` (LINE_STRIP), ``waypoints`` (POINTS), in that order.
    """
    header = _header(frame_id, stamp)
    size = _finite(sensor_size, "sensor_size")
    width = _finite(line_width, "line_width")
    if size <= 0:
        raise ValueError(f"sensor_size: must be > 0, got {sensor_size!r}")
    if width <= 0:
        raise ValueError(f"line_width: must be > 0, got {line_width!r}")
    pos = _array(sensor_positions, "sensor_positions", (None, 2))
    bel = _array(beliefs, "beliefs", (None,))
    if len(bel) != len(pos):
        raise ValueError(f"beliefs: expected shape ({len(pos)},) to match sensor_positions, got {bel.shape}")
    obs = _array(obstacles, "obstacles", (None, 3))
    if np.any(obs[:, 2] <= 0):
        raise ValueError("obstacles: radii must be > 0")
    traj = None if trajectory is None else _array(trajectory, "trajectory", (None, None))
    if traj is not None and traj.shape[1] not in (2, 3):
        raise ValueError(f"trajectory: expected shape (P, 2) or (P, 3), got {traj.shape}")
    wps = None if waypoints is None else _array(waypoints, "waypoints", (None, 2))
    tgt = None if target is None else _array(target, "target", (2,))

    markers: list[Marker] = []
    if len(pos):
        m = _marker(header, "sensors", Marker.SPHERE_LIST, scale=(size, size, size),
                    color=_color(1.0, 1.0, 1.0), points=_points(pos))
        m.colors = [_color(float(r), float(g), float(b)) for r, g, b in belief_colors(bel)]
        markers.append(m)
    else:
        markers.append(_deleted(header, "sensors", Marker.SPHERE_LIST))

    if tgt is not None:
        m = _marker(header, "target", Marker.SPHERE, scale=(2 * size, 2 * size, 2 * size),
                    color=_color(0.85, 0.1, 0.1))
        m.pose.position.x, m.pose.position.y = float(tgt[0]), float(tgt[1])
        markers.append(m)
    else:
        markers.append(_deleted(header, "target", Marker.SPHERE))

    if len(obs):
        markers.append(_marker(header, "obstacles", Marker.LINE_LIST, scale=(width, 0.0, 0.0),
                               color=_color(0.3, 0.3, 0.3), points=_points(_circles(obs))))
    else:
        markers.append(_deleted(header, "obstacles", Marker.LINE_LIST))

    if traj is not None and len(traj) >= 2:
        markers.append(_marker(header, "trajectory", Marker.LINE_STRIP, scale=(width, 0.0, 0.0),
                               color=_color(0.95, 0.5, 0.05), points=_points(traj[:, :2])))
    else:
        markers.append(_deleted(header, "trajectory", Marker.LINE_STRIP))

    if wps is not None and len(wps):
        markers.append(_marker(header, "waypoints", Marker.POINTS, scale=(size, size, 0.0),
                               color=_color(0.1, 0.4, 0.95), points=_points(wps)))
    else:
        markers.append(_deleted(header, "waypoints", Marker.POINTS))
    return MarkerArray(markers=markers)
