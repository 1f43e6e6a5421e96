"""Tests of the closed-form unicycle (Eq. 9)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from robot_navigator.kinematics import propagate, rollout, wrap_angle

coord = st.floats(-100.0, 100.0)
yaw_s = st.floats(-math.pi, math.pi)
speed = st.floats(0.0, 10.0)
# Every turn rate, with the tiny ones (radius v / omega up to 1e10 and beyond) drawn on purpose:
# the chord form has no straight-line threshold.
tiny = st.one_of(st.floats(1e-12, 1e-6), st.floats(-1e-6, -1e-12))
rate = st.one_of(st.just(0.0), st.floats(-1.0, 1.0), tiny)
dur = st.floats(0.0, 5.0)


def _ang_diff(a, b):
    return np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)


def test_straight_line_along_heading():
    assert_allclose(propagate(1.0, 2.0, math.pi / 2, 3.0, 0.0, 2.0), (1.0, 8.0, math.pi / 2),
                    atol=1e-12)


def test_full_circle_returns_to_start():
    omega = 0.5
    x, y, yaw = propagate(10.0, -4.0, 0.3, 7.0, omega, 2 * math.pi / omega)
    assert_allclose((x, y), (10.0, -4.0), atol=1e-9)
    assert _ang_diff(yaw, 0.3) < 1e-9


def test_quarter_turn_left_has_radius_v_over_omega():
    # From the origin facing +x, turning left with radius 4 for a quarter turn ends at (4, 4).
    x, y, yaw = propagate(0.0, 0.0, 0.0, 2.0, 0.5, math.pi)
    assert_allclose((x, y, yaw), (4.0, 4.0, math.pi / 2), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(coord, coord, yaw_s, speed, rate, dur, dur)
def test_composition_of_durations(x, y, yaw, v, omega, d1, d2):
    a = propagate(*propagate(x, y, yaw, v, omega, d1), v, omega, d2)
    b = propagate(x, y, yaw, v, omega, d1 + d2)
    assert_allclose(a[:2], b[:2], atol=1e-9)
    assert _ang_diff(a[2], b[2]) < 1e-9


@settings(max_examples=200, deadline=None)
@given(yaw_s, speed, tiny, dur)
def test_tiny_turn_rates_match_the_taylor_series(yaw, v, omega, d):
    # |omega d| <= 5e-6: four terms of the series of v * integral (cos, sin)(yaw + omega s) ds
    # leave an error below 1e-20.
    u = omega * d
    c, s = math.cos(yaw), math.sin(yaw)
    ref = (v * d * (c - u / 2 * s - u * u / 6 * c + u ** 3 / 24 * s),
           v * d * (s + u / 2 * c - u * u / 6 * s - u ** 3 / 24 * c))
    x, y, _ = propagate(0.0, 0.0, yaw, v, omega, d)
    assert_allclose((x, y), ref, atol=1e-12, rtol=0)


@settings(max_examples=40, deadline=None)
@given(yaw_s, speed, rate, dur)
def test_matches_numerical_integration_of_eq9(yaw, v, omega, d):
    sol = solve_ivp(lambda t, q: [v * math.cos(q[2]), v * math.sin(q[2]), omega], (0.0, d),
                    [0.0, 0.0, yaw], method="DOP853", rtol=1e-13, atol=1e-13)
    x, y, yaw1 = propagate(0.0, 0.0, yaw, v, omega, d)
    assert_allclose((x, y), sol.y[:2, -1], atol=1e-9, rtol=0)
    assert _ang_diff(yaw1, sol.y[2, -1]) < 1e-9


@settings(max_examples=200, deadline=None)
@given(coord, coord, yaw_s, speed, rate, dur)
def test_satisfies_the_ode(x, y, yaw, v, omega, d):
    h = 1e-5
    x0, y0, yaw0 = propagate(x, y, yaw, v, omega, d)
    x1, y1, _ = propagate(x, y, yaw, v, omega, d + h)
    assert_allclose(((x1 - x0) / h, (y1 - y0) / h), (v * math.cos(yaw0), v * math.sin(yaw0)),
                    atol=1e-4)


def test_continuous_as_omega_goes_to_zero():
    # The end point moves by about v d^2 omega / 2 = 22.5 omega off the straight line.
    straight = propagate(0.0, 0.0, 0.4, 5.0, 0.0, 3.0)
    for omega in (1e-300, 1e-14, 1e-12, -1e-12, 1e-11):
        assert_allclose(propagate(0.0, 0.0, 0.4, 5.0, omega, 3.0), straight, atol=1e-9, rtol=0)


def test_straight_line_is_exact_for_zero_omega():
    assert propagate(1.0, 2.0, 0.0, 3.0, 0.0, 2.0) == (7.0, 2.0, 0.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-50.0, 50.0))
def test_wrap_angle_range_and_equivalence(a):
    w = wrap_angle(a)
    assert -math.pi <= w <= math.pi
    assert _ang_diff(w, a) < 1e-9


def test_rollout_samples_each_control_and_ends_where_propagate_does():
    controls = np.array([[5.0, 0.2, 1.0], [3.0, -0.4, 0.25], [8.0, 0.0, 2.0]])
    start = (1.0, 2.0, 0.5)
    traj = rollout(start, controls, 0.1)
    # 10 + 3 + 20 samples after the start.
    assert traj.shape == (34, 3)
    assert_allclose(traj[0], start)
    x, y, yaw = start
    for v, omega, d in controls:
        x, y, yaw = propagate(x, y, yaw, v, omega, d)
    assert_allclose(traj[-1], (x, y, yaw), atol=1e-12)
    # Consecutive samples are at most v * step apart.
    gaps = np.hypot(np.diff(traj[:, 0]), np.diff(traj[:, 1]))
    assert gaps.max() <= 8.0 * 0.1 + 1e-9


def test_rollout_without_controls_is_the_start():
    assert_allclose(rollout((3.0, 4.0, 0.0), np.zeros((0, 3)), 0.5), [[3.0, 4.0, 0.0]])


def test_rollout_rejects_bad_step():
    with pytest.raises(ValueError, match=r"^step: must be > 0, got 0\.0$"):
        rollout((0.0, 0.0, 0.0), np.zeros((1, 3)), 0.0)
