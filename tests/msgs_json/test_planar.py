"""Tests of msgs_json.planar: headings as quaternions, viridis, the mission's marker layers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from msgs_json.planar import (DELETE, LINE_LIST, LINE_STRIP, SPHERE_LIST, belief_colors, marker_layers, quaternion_yaw,
                              yaw_quaternion)


@given(st.floats(-100.0, 100.0, allow_nan=False))
def test_yaw_survives_its_quaternion(yaw):
    q = yaw_quaternion(yaw)
    assert_allclose(np.linalg.norm(q), 1.0, rtol=1e-15)
    back = quaternion_yaw(*q)
    assert -math.pi < back <= math.pi
    assert_allclose(math.remainder(back - yaw, 2 * math.pi), 0.0, atol=1e-12)


def test_quaternion_yaw_is_scale_invariant_and_rejects_the_zero_quaternion():
    assert_allclose(quaternion_yaw(*(3.0 * np.array(yaw_quaternion(1.2)))), 1.2)
    with pytest.raises(ValueError, match="q: has no defined yaw"):
        quaternion_yaw(0.0, 0.0, 0.0, 0.0)


def test_belief_colors_are_viridis_ends_and_clip():
    c = belief_colors(np.array([-1.0, 0.0, 1.0, 2.0]))
    assert_allclose(c[0], c[1])
    assert_allclose(c[2], c[3])
    assert_allclose(c[1], [0.2670, 0.0049, 0.3294])


def test_marker_layers_in_order_and_empty_layers_deleted():
    layers = marker_layers(sensor_positions=np.array([[1.0, 2.0], [3.0, 4.0]]), beliefs=np.array([0.0, 1.0]),
                           obstacles=[(10.0, 10.0, 2.0)], trajectory=np.array([[0.0, 0.0, 0.5]]))
    assert [x.ns for x in layers] == ["sensors", "target", "obstacles", "trajectory", "waypoints"]
    assert layers[0].kind == SPHERE_LIST and layers[0].colors.shape == (2, 3)
    assert layers[2].kind == LINE_LIST and len(layers[2].points) == 64
    # No target, one trajectory point (a LINE_STRIP needs two), no waypoints: deleted.
    assert [x.action == DELETE for x in layers] == [False, True, False, True, True]
    with pytest.raises(ValueError, match=r"beliefs: expected shape \(2,\)"):
        marker_layers(sensor_positions=np.zeros((2, 2)), beliefs=np.zeros(3))


def test_several_targets_add_a_layer_coloured_by_visit_and_leave_the_paper_s_layers_alone():
    from msgs_json.planar import TARGET_COLORS, shown_belief

    pos, bel = np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([0.2, 0.7])
    paper = marker_layers(sensor_positions=pos, beliefs=bel, target=np.array([5.0, 5.0]))
    assert [layer.ns for layer in paper] == ["sensors", "target", "obstacles", "trajectory", "waypoints"]
    layers = marker_layers(sensor_positions=pos, beliefs=bel, targets=np.array([[5.0, 5.0], [9.0, 1.0]]),
                           visited=[False, True])
    assert [layer.ns for layer in layers] == ["sensors", "target", "obstacles", "trajectory", "waypoints", "targets"]
    last = layers[-1]
    assert last.kind == SPHERE_LIST and layers[1].action == DELETE
    assert_allclose(last.points, [[5.0, 5.0], [9.0, 1.0]])
    assert_allclose(last.colors, [TARGET_COLORS[0], TARGET_COLORS[1]])
    with pytest.raises(ValueError, match=r"visited: expected shape \(2,\) to match targets, got \(3,\)"):
        marker_layers(sensor_positions=pos, beliefs=bel, targets=np.zeros((2, 2)), visited=[True] * 3)
    assert_allclose(shown_belief(np.array([[0.1, 0.5], [0.3, 0.2]])), [0.5, 0.3])
    assert shown_belief(bel) is not None and np.array_equal(shown_belief(bel), bel)


def test_the_odometry_layer_is_there_only_when_given():
    common = dict(sensor_positions=np.zeros((0, 2)), beliefs=np.zeros(0),
                  trajectory=np.array([[0.0, 0.0], [1.0, 1.0]]))
    assert "odometry" not in [x.ns for x in marker_layers(**common)]
    layers = marker_layers(**common, odometry=np.array([[0.0, 0.0, 0.1], [1.5, 0.5, 0.2]]))
    assert layers[-1].ns == "odometry" and layers[-1].kind == LINE_STRIP
    np.testing.assert_allclose(layers[-1].points, [[0.0, 0.0], [1.5, 0.5]])
    assert marker_layers(**common, odometry=np.zeros((1, 3)))[-1].action == DELETE
    with pytest.raises(ValueError, match=r"^odometry: expected shape \(P, 2\) or \(P, 3\), got \(2, 4\)$"):
        marker_layers(**common, odometry=np.zeros((2, 4)))


def test_the_blocked_layer_is_there_only_when_given_and_draws_each_segment():
    common = dict(sensor_positions=np.zeros((0, 2)), beliefs=np.zeros(0))
    assert "blocked" not in [x.ns for x in marker_layers(**common)]
    segments = np.array([[[0.0, 0.0], [3.0, 4.0]], [[1.0, 1.0], [2.0, 5.0]]])
    layers = marker_layers(**common, blocked=segments)
    assert layers[-1].ns == "blocked" and layers[-1].kind == LINE_LIST
    assert_allclose(layers[-1].points, [[0.0, 0.0], [3.0, 4.0], [1.0, 1.0], [2.0, 5.0]])  # pairs of points
    assert marker_layers(**common, blocked=np.zeros((0, 2, 2)))[-1].action == DELETE
    with pytest.raises(ValueError, match=r"^blocked: expected shape \(N, 2, 2\), got \(2, 4\)$"):
        marker_layers(**common, blocked=np.zeros((2, 4)))
