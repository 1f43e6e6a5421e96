"""The geometry of the mission's standard messages as plain numbers: headings, colours, marker layers.

One definition for every message library: :mod:`msgs_json.conversions` builds the ROS Python message
classes from these (the live topics) and :mod:`world_sim.record.messages` builds the ``rosbags``
typestore's classes (the bags). Standard library and numpy only: no message package is imported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

__all__ = ["yaw_quaternion", "quaternion_yaw", "belief_colors", "shown_belief", "cloud_points", "CLOUD_FIELDS",
           "CLOUD_DTYPE", "MarkerLayer", "marker_layers",
           "SPHERE", "LINE_STRIP", "LINE_LIST", "SPHERE_LIST", "POINTS", "ADD", "DELETE"]

# visualization_msgs/Marker type and action constants (the message definition's values).
SPHERE, LINE_STRIP, LINE_LIST, SPHERE_LIST, POINTS = 2, 4, 5, 7, 8
ADD, DELETE = 0, 2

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


def finite(value: Any, name: str) -> float:
    """``value`` as a finite float, else a ValueError naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return out


def array(value: Any, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (None: any length), else a ValueError naming ``name``."""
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


def _wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    out = math.remainder(angle, 2.0 * math.pi)
    return math.pi if out == -math.pi else out


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the unit quaternion of a rotation by ``yaw`` about z."""
    half = 0.5 * finite(yaw, "yaw")
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (ZYX Euler) of the quaternion (x, y, z, w), in (-pi, pi].

    The quaternion need not be normalised nor a pure rotation about z: the formula used is
    invariant to its scale and returns the heading of its x axis.
    """
    x, y, z, w = (finite(v, f"q.{k}") for v, k in zip((x, y, z, w), "xyzw"))
    num = 2.0 * (w * z + x * y)
    den = w * w + x * x - y * y - z * z
    if num == 0.0 and den == 0.0:
        raise ValueError(f"q: has no defined yaw, got {(x, y, z, w)}")
    return _wrap(math.atan2(num, den))


def shown_belief(beliefs: np.ndarray) -> np.ndarray:
    """What a viewer shows of each sensor's belief: itself, or with several targets (N, K) the highest.

    Returns
    -------
    ndarray, shape (N,)
    """
    b = np.asarray(beliefs, dtype=float)
    return b.max(axis=1) if b.ndim == 2 and b.shape[1] else b


#: The swarm cloud's point layout (bag, live graph and Foxglove view alike): x, y, z (0) and belief, float32
#: little-endian, 16 bytes a point.
CLOUD_FIELDS = ("x", "y", "z", "belief")
CLOUD_DTYPE = np.dtype([(name, "<f4") for name in CLOUD_FIELDS])


def cloud_points(positions: np.ndarray, beliefs: np.ndarray) -> np.ndarray:
    """The swarm cloud's points: one record of :data:`CLOUD_DTYPE` per sensor (z = 0).

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
    beliefs : ndarray, shape (N,)

    Returns
    -------
    ndarray, shape (N,), dtype CLOUD_DTYPE
        ``.view(np.uint8)`` is a PointCloud2's ``data``, ``.tobytes()`` a foxglove.PointCloud's.
    """
    pos = array(positions, "positions", (None, 2))
    bel = array(beliefs, "beliefs", (None,))
    if len(bel) != len(pos):
        raise ValueError(f"beliefs: expected shape ({len(pos)},) to match positions, got {bel.shape}")
    pts = np.zeros(len(pos), dtype=CLOUD_DTYPE)
    pts["x"], pts["y"], pts["belief"] = pos[:, 0], pos[:, 1], bel
    return pts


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
    b = np.clip(array(beliefs, "beliefs", (None,)), 0.0, 1.0)
    return np.stack([np.interp(b, _VIRIDIS_X, _VIRIDIS[:, k]) for k in range(3)], axis=1)


def _circles(obstacles: np.ndarray) -> np.ndarray:
    """LINE_LIST endpoints of obstacle outlines: ndarray (O * 2 * segments, 2)."""
    t = np.linspace(0.0, 2.0 * np.pi, _CIRCLE_SEGMENTS + 1)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)  # (S+1, 2)
    pts = obstacles[:, None, :2] + obstacles[:, None, 2:3] * ring[None]  # (O, S+1, 2)
    seg = np.stack([pts[:, :-1], pts[:, 1:]], axis=2)  # (O, S, 2, 2)
    return seg.reshape(-1, 2)


@dataclass(frozen=True)
class MarkerLayer:
    """One visualization_msgs/Marker of the mission drawing, as plain values.

    Attributes
    ----------
    ns : str
        Namespace (id is always 0, so republishing replaces the drawing).
    kind : int
        Marker type (SPHERE, LINE_STRIP, ...).
    action : int
        ADD, or DELETE for an empty layer (the viewer then drops its last drawing).
    scale : (float, float, float)
    color : (r, g, b, a)
    position : (x, y)
        The marker's pose position (the target sphere); the origin otherwise.
    points : ndarray, shape (P, 2)
    colors : ndarray, shape (P, 3), or None
        One RGB per point (the sensors); None: ``color`` for all.
    """

    ns: str
    kind: int
    action: int = ADD
    scale: tuple[float, float, float] = (0.0, 0.0, 0.0)
    color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    position: tuple[float, float] = (0.0, 0.0)
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    colors: np.ndarray | None = None


def marker_layers(*, sensor_positions: np.ndarray, beliefs: np.ndarray, target: np.ndarray | None = None,
                  obstacles: Sequence[Sequence[float]] | np.ndarray = (), trajectory: np.ndarray | None = None,
                  waypoints: np.ndarray | None = None, sensor_size: float = 4.0,
                  line_width: float = 1.0, targets: np.ndarray | None = None,
                  visited: Sequence[bool] | None = None, odometry: np.ndarray | None = None,
                  blocked: np.ndarray | None = None) -> list[MarkerLayer]:
    """The mission drawing's layers: sensors by belief, target, obstacles, trajectory, waypoints.

    Parameters as :func:`msgs_json.conversions.mission_markers` (which builds its MarkerArray from these).
    With several or moving targets, ``targets`` (K, 2) (where they are) and ``visited`` (K,) add a layer.

    Returns
    -------
    list of MarkerLayer
        Namespaces ``sensors`` (SPHERE_LIST), ``target`` (SPHERE), ``obstacles`` (LINE_LIST),
        ``trajectory`` (LINE_STRIP), ``waypoints`` (POINTS), in that order; an empty or absent layer
        is a DELETE (viewers also reject LINE_STRIPs of < 2 points). With ``odometry`` (the robot's odometry
        positions, shape (P, 2) or (P, 3), for a robot with a motion model) a sixth, ``odometry``
        (LINE_STRIP); without it there is no such layer at all. With ``targets``, a layer
        ``targets`` (SPHERE_LIST): red while unvisited, green once visited. With ``blocked`` (segments,
        shape (B, 2, 2): the sensor pairs in radio range whose link a disc blocks, for a scenario whose
        obstacles block radio) a last layer ``blocked`` (LINE_LIST, red; a DELETE when B = 0).
    """
    size = finite(sensor_size, "sensor_size")
    width = finite(line_width, "line_width")
    if size <= 0:
        raise ValueError(f"sensor_size: must be > 0, got {sensor_size!r}")
    if width <= 0:
        raise ValueError(f"line_width: must be > 0, got {line_width!r}")
    pos = array(sensor_positions, "sensor_positions", (None, 2))
    bel = array(beliefs, "beliefs", (None,))
    if len(bel) != len(pos):
        raise ValueError(f"beliefs: expected shape ({len(pos)},) to match sensor_positions, got {bel.shape}")
    obs = array(obstacles, "obstacles", (None, 3))
    if np.any(obs[:, 2] <= 0):
        raise ValueError("obstacles: radii must be > 0")
    traj = None if trajectory is None else array(trajectory, "trajectory", (None, None))
    if traj is not None and traj.shape[1] not in (2, 3):
        raise ValueError(f"trajectory: expected shape (P, 2) or (P, 3), got {traj.shape}")
    odo = None if odometry is None else array(odometry, "odometry", (None, None))
    if odo is not None and odo.shape[1] not in (2, 3):
        raise ValueError(f"odometry: expected shape (P, 2) or (P, 3), got {odo.shape}")
    wps = None if waypoints is None else array(waypoints, "waypoints", (None, 2))
    tgt = None if target is None else array(target, "target", (2,))

    def gone(ns: str, kind: int) -> MarkerLayer:
        return MarkerLayer(ns=ns, kind=kind, action=DELETE)

    layers = [
        MarkerLayer(ns="sensors", kind=SPHERE_LIST, scale=(size, size, size), color=(1.0, 1.0, 1.0, 1.0),
                    points=pos, colors=belief_colors(bel)) if len(pos) else gone("sensors", SPHERE_LIST),
        MarkerLayer(ns="target", kind=SPHERE, scale=(2 * size, 2 * size, 2 * size), color=(0.85, 0.1, 0.1, 1.0),
                    position=(float(tgt[0]), float(tgt[1]))) if tgt is not None else gone("target", SPHERE),
        MarkerLayer(ns="obstacles", kind=LINE_LIST, scale=(width, 0.0, 0.0), color=(0.3, 0.3, 0.3, 1.0),
                    points=_circles(obs)) if len(obs) else gone("obstacles", LINE_LIST),
        MarkerLayer(ns="trajectory", kind=LINE_STRIP, scale=(width, 0.0, 0.0), color=(0.95, 0.5, 0.05, 1.0),
                    points=traj[:, :2]) if traj is not None and len(traj) >= 2 else gone("trajectory", LINE_STRIP),
        MarkerLayer(ns="waypoints", kind=POINTS, scale=(size, size, 0.0), color=(0.1, 0.4, 0.95, 1.0),
                    points=wps) if wps is not None and len(wps) else gone("waypoints", POINTS),
    ]
    if odo is not None:
        layers.append(MarkerLayer(ns="odometry", kind=LINE_STRIP, scale=(width, 0.0, 0.0),
                                  color=(0.2, 0.6, 0.95, 1.0), points=odo[:, :2]) if len(odo) >= 2
                      else gone("odometry", LINE_STRIP))
    if targets is not None:
        layers.append(_targets_layer(targets, visited, size))
    if blocked is not None:
        segments = array(blocked, "blocked", (None, 2, 2))
        layers.append(MarkerLayer(ns="blocked", kind=LINE_LIST, scale=(width, 0.0, 0.0), color=BLOCKED_COLOR,
                                  points=segments.reshape(-1, 2)) if len(segments) else gone("blocked", LINE_LIST))
    return layers


#: Colour of the ``blocked`` layer: the radio links a disc takes away.
BLOCKED_COLOR = (0.9, 0.15, 0.15, 0.8)


#: Colours of the ``targets`` layer: unvisited, visited.
TARGET_COLORS = ((0.85, 0.1, 0.1), (0.1, 0.7, 0.2))


def _targets_layer(targets: np.ndarray, visited: Sequence[bool] | None, size: float) -> MarkerLayer:
    pts = array(targets, "targets", (None, 2))
    seen = np.zeros(len(pts), dtype=bool) if visited is None else np.asarray(visited, dtype=bool).reshape(-1)
    if seen.shape != (len(pts),):
        raise ValueError(f"visited: expected shape ({len(pts)},) to match targets, got {seen.shape}")
    colors = np.asarray(TARGET_COLORS, dtype=float)[seen.astype(int)]
    return MarkerLayer(ns="targets", kind=SPHERE_LIST, scale=(2 * size, 2 * size, 2 * size),
                       color=(1.0, 1.0, 1.0, 1.0), points=pts, colors=colors)
