"""Tests of world_sim.record.messages: each conversion survives CDR and comes back as it went in."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from msgs_json.planar import marker_layers
from world_sim.record import messages as m

_coord = st.floats(-1e6, 1e6, allow_nan=False)
_yaw = st.floats(-3.1, 3.1, allow_nan=False)


def _again(msg):
    """msg through CDR bytes and back."""
    return m.deserialize(m.serialize(msg), msg.__msgtype__)


@given(_coord, _coord, _yaw, st.integers(0, 10**12))
@settings(max_examples=50, deadline=None)
def test_pose_round_trip(x, y, yaw, t):
    back = _again(m.pose_msg(x, y, yaw, frame_id="world", stamp=t))
    bx, by, byaw = m.pose_of(back)
    assert (bx, by) == (x, y)  # float64 on the wire
    assert_allclose(byaw, yaw, atol=1e-12)
    assert back.header.frame_id == "world"
    assert back.header.stamp.sec * 10**9 + back.header.stamp.nanosec == t


def test_point_round_trip_and_checks():
    assert m.point_of(_again(m.point_msg(1.5, -2.25, frame_id="odom", stamp=3))) == (1.5, -2.25)
    with pytest.raises(ValueError, match="x: must be finite"):
        m.point_msg(float("nan"), 0.0, frame_id="odom", stamp=0)
    with pytest.raises(ValueError, match="frame_id: must be a string"):
        m.point_msg(0.0, 0.0, frame_id=None, stamp=0)


def test_path_round_trip_with_stamps():
    states = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [3.0, 1.0, -2.0]])
    back_states, stamps = m.path_of(_again(m.path_msg(states, frame_id="odom", stamps=[5, 6, 7])))
    assert_array_equal(back_states[:, :2], states[:, :2])
    assert_allclose(back_states[:, 2], states[:, 2], atol=1e-15)
    assert_array_equal(stamps, [5, 6, 7])
    with pytest.raises(ValueError, match="stamps: expected 3 stamps"):
        m.path_msg(states, frame_id="odom", stamps=[1])
    with pytest.raises(ValueError, match=r"states: expected shape \(N, 3\)"):
        m.path_msg(states[:, :2], frame_id="odom", stamps=[1, 2, 3])


def test_cloud_round_trip_is_float32_of_the_input():
    rng = np.random.default_rng(0)
    pos, bel = rng.random((40, 2)) * 500, rng.random(40)
    msg = _again(m.cloud_msg(pos, bel, frame_id="world", stamp=10))
    assert [f.name for f in msg.fields] == ["x", "y", "z", "belief"]
    assert (msg.width, msg.height, msg.point_step, msg.row_step) == (40, 1, 16, 640)
    back_pos, back_bel = m.cloud_of(msg)
    assert_array_equal(back_pos, pos.astype(np.float32))
    assert_array_equal(back_bel, bel.astype(np.float32))
    z = np.frombuffer(bytes(msg.data), dtype="<f4").reshape(40, 4)[:, 2]
    assert_array_equal(z, 0.0)
    with pytest.raises(ValueError, match=r"beliefs: expected shape \(40,\)"):
        m.cloud_msg(pos, bel[:3], frame_id="world", stamp=0)


def test_markers_round_trip_keep_each_layer():
    layers = marker_layers(sensor_positions=np.array([[1.0, 2.0], [3.0, 4.0]]), beliefs=np.array([0.1, 0.9]),
                           target=np.array([7.0, 8.0]), trajectory=np.array([[0.0, 0.0], [1.0, 1.0]]),
                           waypoints=np.array([[5.0, 5.0]]))
    msg = _again(m.markers_msg(layers, frame_id="world", stamp=4))
    got = m.markers_of(msg)
    assert set(got) == {"sensors", "target", "trajectory", "waypoints"}  # no obstacles: a DELETE
    assert_array_equal(got["sensors"], [[1.0, 2.0], [3.0, 4.0]])
    assert_array_equal(got["target"], [[7.0, 8.0]])
    assert_array_equal(got["trajectory"], [[0.0, 0.0], [1.0, 1.0]])
    assert [mk.ns for mk in msg.markers] == [x.ns for x in layers]
    assert len(msg.markers[0].colors) == 2


def test_tf_static_is_identity_world_to_odom_and_clock_keeps_its_stamp():
    tf = _again(m.tf_static_msg("world", "odom", stamp=0)).transforms
    assert len(tf) == 1 and (tf[0].header.frame_id, tf[0].child_frame_id) == ("world", "odom")
    r, t = tf[0].transform.rotation, tf[0].transform.translation
    assert (r.x, r.y, r.z, r.w, t.x, t.y, t.z) == (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    c = _again(m.clock_msg(2_500_000_001)).clock
    assert (c.sec, c.nanosec) == (2, 500_000_001)
    assert _again(m.string_msg("{}")).data == "{}"


def test_stamp_ns_of_sim_time():
    assert m.stamp_ns(61 * 1.0) == 61_000_000_000
    assert m.stamp_ns(0.5) == 500_000_000
    with pytest.raises(ValueError, match="seconds: must be >= 0"):
        m.stamp_ns(-1.0)
