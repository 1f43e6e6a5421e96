"""Tests of msgs_json.conversions: planar poses, paths and mission markers as ROS messages."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path as FsPath

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, PoseStamped, Quaternion
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from nav_msgs.msg import Path
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation
from visualization_msgs.msg import Marker, MarkerArray

from msgs_json.conversions import (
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

_coord = st.floats(-1e6, 1e6, allow_nan=False)
_yaw = st.floats(-100.0, 100.0, allow_nan=False)


def _angle_diff(a, b):
    return np.remainder(np.asarray(a) - np.asarray(b) + np.pi, 2 * np.pi) - np.pi


# ---------------------------------------------------------------------------- yaw
@settings(max_examples=200, deadline=None)
@given(_yaw)
def test_yaw_quaternion_round_trip(yaw):
    q = yaw_to_quaternion(yaw)
    assert_allclose(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0, rtol=1e-12)
    assert q.x == 0.0 and q.y == 0.0
    out = quaternion_to_yaw(q)
    assert -math.pi < out <= math.pi
    assert_allclose(_angle_diff(out, yaw), 0.0, atol=1e-9)


@pytest.mark.parametrize(("yaw", "wrapped"), [
    (0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi),
    (2 * math.pi + 0.5, 0.5), (-2 * math.pi - 0.5, -0.5), (7.0, 7.0 - 2 * math.pi),
])
def test_yaw_wraps_to_half_open_interval(yaw, wrapped):
    assert_allclose(quaternion_to_yaw(yaw_to_quaternion(yaw)), wrapped, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(_yaw, st.floats(-1.4, 1.4), st.floats(-3.0, 3.0), st.floats(0.1, 10.0))
def test_quaternion_to_yaw_matches_scipy_for_general_rotations(yaw, pitch, roll, scale):
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    q = Quaternion(x=scale * x, y=scale * y, z=scale * z, w=scale * w)  # not normalised on purpose
    assert_allclose(_angle_diff(quaternion_to_yaw(q), yaw), 0.0, atol=1e-9)


def test_bad_angles_and_quaternions():
    with pytest.raises(ValueError, match=r"^yaw: must be finite, got nan$"):
        yaw_to_quaternion(math.nan)
    with pytest.raises(ValueError, match=r"^q: has no defined yaw"):
        quaternion_to_yaw(Quaternion(x=0.0, y=0.0, z=0.0, w=0.0))
    with pytest.raises(ValueError, match=r"^q\.w: must be finite, got inf$"):
        quaternion_to_yaw(Quaternion(x=0.0, y=0.0, z=0.0, w=math.inf))


# ---------------------------------------------------------------------------- poses, points
@settings(max_examples=200, deadline=None)
@given(_coord, _coord, _yaw)
def test_pose_round_trip(x, y, yaw):
    msg = pose_to_msg(x, y, yaw, frame_id="odom")
    assert isinstance(msg, PoseStamped)
    assert msg.header.frame_id == "odom" and msg.pose.position.z == 0.0
    x1, y1, yaw1 = msg_to_pose(msg)
    assert_allclose([x1, y1], [x, y], rtol=0, atol=0)
    assert_allclose(_angle_diff(yaw1, yaw), 0.0, atol=1e-9)


def test_stamps():
    assert pose_to_msg(0, 0, 0, frame_id="map").header.stamp == Time(sec=0, nanosec=0)
    msg = pose_to_msg(1, 2, 0.5, frame_id="map", stamp=(12, 345))
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    t = Time(sec=5, nanosec=6)
    assert point_to_msg(1, 2, frame_id="map", stamp=t).header.stamp == t
    assert path_to_msg(np.zeros((2, 3)), frame_id="map", stamp=(np.int64(3), 0)).header.stamp.sec == 3
    for bad, match in [((1,), r"stamp: expected \(sec, nanosec\)"), ((1.5, 0), r"stamp: sec and nanosec must be integers"),
                       ((0, 10 ** 9), r"stamp: need int32 sec and 0 <= nanosec < 1e9"), ((2 ** 31, 0), r"need int32 sec"),
                       ("now", r"stamp: expected"), ((True, 0), r"must be integers")]:
        with pytest.raises(ValueError, match=match):
            pose_to_msg(0, 0, 0, frame_id="map", stamp=bad)


def test_bad_pose_inputs():
    with pytest.raises(ValueError, match=r"^x: must be a number, got 'a'$"):
        pose_to_msg("a", 0, 0, frame_id="map")
    with pytest.raises(ValueError, match=r"^y: must be finite, got inf$"):
        point_to_msg(0, math.inf, frame_id="map")
    with pytest.raises(ValueError, match=r"^frame_id: must be a string, got None$"):
        pose_to_msg(0, 0, 0, frame_id=None)
    with pytest.raises(ValueError, match=r"^msg: expected a PoseStamped, got PointStamped$"):
        msg_to_pose(PointStamped())
    with pytest.raises(ValueError, match=r"^msg: expected a PointStamped, got PoseStamped$"):
        msg_to_point(PoseStamped())


@settings(max_examples=100, deadline=None)
@given(_coord, _coord)
def test_point_round_trip(x, y):
    msg = point_to_msg(x, y, frame_id="base_link")
    assert msg.header.frame_id == "base_link" and msg.point.z == 0.0
    assert msg_to_point(msg) == (x, y)


# ---------------------------------------------------------------------------- paths
@settings(max_examples=50, deadline=None)
@given(arrays(float, st.tuples(st.integers(0, 30), st.just(3)),
              elements=st.floats(-1e4, 1e4, allow_nan=False)))
def test_path_round_trip(states):
    msg = path_to_msg(states, frame_id="odom", stamp=(1, 2))
    assert isinstance(msg, Path) and len(msg.poses) == len(states)
    assert all(p.header.frame_id == "odom" and p.header.stamp.sec == 1 for p in msg.poses)
    out = msg_to_path(msg)
    assert out.shape == (len(states), 3)
    assert_allclose(out[:, :2], states[:, :2], rtol=0, atol=0)
    assert_allclose(_angle_diff(out[:, 2], states[:, 2]), 0.0, atol=1e-9)
    assert np.all((out[:, 2] > -np.pi) & (out[:, 2] <= np.pi))


def test_empty_path_and_bad_shapes():
    assert msg_to_path(path_to_msg([], frame_id="odom")).shape == (0, 3)
    with pytest.raises(ValueError, match=r"^states: expected shape \(N, 3\), got \(4, 2\)$"):
        path_to_msg(np.zeros((4, 2)), frame_id="odom")
    with pytest.raises(ValueError, match=r"^states: expected shape \(N, 3\), got \(3,\)$"):
        path_to_msg(np.zeros(3), frame_id="odom")
    with pytest.raises(ValueError, match=r"^states: must be finite$"):
        path_to_msg([[0.0, 0.0, math.nan]], frame_id="odom")
    with pytest.raises(ValueError, match=r"^msg: expected a nav_msgs Path"):
        msg_to_path(PoseStamped())


# ---------------------------------------------------------------------------- markers
def test_belief_colors_follow_viridis():
    from matplotlib import colormaps  # reference only; the module itself avoids matplotlib

    b = np.linspace(0.0, 1.0, 1001)
    assert_allclose(belief_colors(b), colormaps["viridis"](b)[:, :3], atol=0.025)
    assert_allclose(belief_colors([-1.0, 2.0]), belief_colors([0.0, 1.0]))  # clipped


def _by_ns(array: MarkerArray) -> dict[str, Marker]:
    return {m.ns: m for m in array.markers}


def test_mission_markers_layers():
    rng = np.random.default_rng(0)
    sensors = rng.uniform(0, 500, (150, 2))
    beliefs = rng.uniform(0, 1, 150)
    obstacles = [(100.0, 100.0, 20.0), (300.0, 250.0, 35.0)]
    traj = rng.uniform(0, 500, (40, 3))
    wps = rng.uniform(0, 500, (5, 2))
    out = mission_markers(sensor_positions=sensors, beliefs=beliefs, target=(400.0, 200.0),
                          obstacles=obstacles, trajectory=traj, waypoints=wps, frame_id="map", stamp=(4, 0))
    assert isinstance(out, MarkerArray)
    assert [m.ns for m in out.markers] == ["sensors", "target", "obstacles", "trajectory", "waypoints"]
    assert all(m.id == 0 and m.action == Marker.ADD for m in out.markers)
    assert all(m.header.frame_id == "map" and m.header.stamp.sec == 4 for m in out.markers)
    m = _by_ns(out)
    assert m["sensors"].type == Marker.SPHERE_LIST
    assert_allclose([(p.x, p.y) for p in m["sensors"].points], sensors)
    assert_allclose([(c.r, c.g, c.b) for c in m["sensors"].colors], belief_colors(beliefs), atol=1e-6)
    assert m["target"].type == Marker.SPHERE
    assert (m["target"].pose.position.x, m["target"].pose.position.y) == (400.0, 200.0)
    assert m["trajectory"].type == Marker.LINE_STRIP
    assert_allclose([(p.x, p.y) for p in m["trajectory"].points], traj[:, :2])
    assert m["waypoints"].type == Marker.POINTS
    assert_allclose([(p.x, p.y) for p in m["waypoints"].points], wps)
    lines = m["obstacles"]
    assert lines.type == Marker.LINE_LIST and len(lines.points) == 2 * 32 * 2
    pts = np.array([(p.x, p.y) for p in lines.points]).reshape(2, -1, 2)
    for (cx, cy, r), ring in zip(obstacles, pts):
        assert_allclose(np.hypot(ring[:, 0] - cx, ring[:, 1] - cy), r, rtol=1e-12)
    segs = pts.reshape(2, 32, 2, 2)
    assert_allclose(segs[:, 1:, 0], segs[:, :-1, 1])  # consecutive segments join up: closed outline
    assert_allclose(segs[:, 0, 0], segs[:, -1, 1], atol=1e-9)
    assert all(mk.scale.x > 0 for mk in out.markers)
    assert all(mk.pose.orientation.w == 1.0 for mk in out.markers)


def test_empty_layers_are_deleted():
    out = mission_markers(sensor_positions=np.zeros((0, 2)), beliefs=[], frame_id="map",
                          trajectory=[[1.0, 2.0]], waypoints=np.zeros((0, 2)))
    assert [m.ns for m in out.markers] == ["sensors", "target", "obstacles", "trajectory", "waypoints"]
    assert all(m.action == Marker.DELETE for m in out.markers)


@pytest.mark.parametrize(("changes", "match"), [
    ({"sensor_positions": np.zeros((3, 3))}, r"^sensor_positions: expected shape \(N, 2\), got \(3, 3\)$"),
    ({"beliefs": np.zeros(4)}, r"^beliefs: expected shape \(3,\) to match sensor_positions, got \(4,\)$"),
    ({"target": (1.0, 2.0, 3.0)}, r"^target: expected shape \(2,\), got \(3,\)$"),
    ({"obstacles": [(1.0, 2.0)]}, r"^obstacles: expected shape \(N, 3\), got \(1, 2\)$"),
    ({"obstacles": [(1.0, 2.0, 0.0)]}, r"^obstacles: radii must be > 0$"),
    ({"trajectory": np.zeros((5, 4))}, r"^trajectory: expected shape \(P, 2\) or \(P, 3\), got \(5, 4\)$"),
    ({"waypoints": [[math.inf, 0.0]]}, r"^waypoints: must be finite$"),
    ({"sensor_size": 0.0}, r"^sensor_size: must be > 0, got 0\.0$"),
    ({"line_width": "wide"}, r"^line_width: must be a number, got 'wide'$"),
])
def test_mission_markers_validation(changes, match):
    args = dict(sensor_positions=np.zeros((3, 2)), beliefs=np.zeros(3), frame_id="map")
    with pytest.raises(ValueError, match=match):
        mission_markers(**{**args, **changes})


def test_conversions_never_import_rclpy():
    root = FsPath(__file__).resolve().parents[2]
    code = ("import sys; sys.path.insert(0, %r); import msgs_json, msgs_json.conversions; "
            "print('rclpy' in sys.modules, 'matplotlib' in sys.modules)") % str(root)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
