"""Ranging: only relative, body-frame positions of the sensors in range reach the robot."""

import numpy as np
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from world_sim.sim.ranging import hear_sensors


@given(seed=st.integers(0, 10_000), yaw=st.floats(-np.pi, np.pi))
@settings(max_examples=40, deadline=None)
def test_rel_rotated_back_is_the_offset_and_only_in_range(seed, yaw):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 500, size=(150, 2))
    beliefs = rng.random(150)
    pose = (250.0, 250.0, yaw)
    h = hear_sensors(pos, beliefs, np.ones(150, bool), pose, robot_range=150.0, noise=0.0, rng=rng)
    inside = np.flatnonzero(np.hypot(pos[:, 0] - 250, pos[:, 1] - 250) <= 150)
    assert_array_equal(h.ids, inside)
    c, s = np.cos(yaw), np.sin(yaw)
    back = np.column_stack([c * h.rel[:, 0] - s * h.rel[:, 1], s * h.rel[:, 0] + c * h.rel[:, 1]])
    assert_allclose(back + [250.0, 250.0], pos[inside], atol=1e-9)
    assert_array_equal(h.beliefs, beliefs[inside])


def test_noise_has_the_stated_sigma_and_no_bias():
    pos = np.full((20000, 2), 260.0)
    h = hear_sensors(pos, np.zeros(20000), np.ones(20000, bool), (250.0, 250.0, 0.0), robot_range=150,
                     noise=10.0, rng=np.random.default_rng(1))
    assert_allclose(h.rel.mean(axis=0), [10.0, 10.0], atol=0.3)
    assert_allclose(h.rel.std(axis=0), [10.0, 10.0], rtol=0.03)


def test_failed_sensors_are_silent():
    pos = np.array([[10.0, 10.0], [20.0, 10.0]])
    h = hear_sensors(pos, np.array([0.3, 0.4]), np.array([True, False]), (0.0, 0.0, 0.0), robot_range=50,
                     noise=0.0, rng=np.random.default_rng(0))
    assert_array_equal(h.ids, [0])


def test_nobody_in_range():
    h = hear_sensors(np.array([[400.0, 400.0]]), np.array([1.0]), np.ones(1, bool), (0.0, 0.0, 0.0),
                     robot_range=10, noise=1.0, rng=np.random.default_rng(0))
    assert h.rel.shape == (0, 2) and h.beliefs.shape == (0,)
