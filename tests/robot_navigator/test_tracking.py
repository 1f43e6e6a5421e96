"""Kanayama's tracker and the inflation: by property (limits, zero error, Lyapunov decrease, scaling)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from robot_navigator.kinematics import propagate
from robot_navigator.tracking import (INFLATION_SIGMAS, gains_for, inflation, track_command, tracking_sigma)

LIMITS = dict(v_min=2.0, v_max=10.0, omega_max=0.5)
GAINS = gains_for(v_max=10.0, omega_max=0.5)
_coord = st.floats(-100, 100)
_yaw = st.floats(-math.pi, math.pi)


@given(_coord, _coord, _yaw, _coord, _coord, _yaw, st.floats(-20, 20), st.floats(-2, 2))
def test_the_command_is_always_within_the_limits(x, y, yaw, xr, yr, yawr, v_ref, w_ref):
    v, w = track_command((x, y, yaw), (xr, yr, yawr), v_ref, w_ref, gains=GAINS, **LIMITS)
    assert 2.0 <= v <= 10.0 and -0.5 <= w <= 0.5


@given(_coord, _coord, _yaw, st.floats(2, 10), st.floats(-0.5, 0.5))
def test_no_error_gives_the_reference_command(x, y, yaw, v_ref, w_ref):
    v, w = track_command((x, y, yaw), (x, y, yaw), v_ref, w_ref, gains=GAINS, **LIMITS)
    assert_allclose([v, w], [v_ref, w_ref], atol=1e-12)


def _lyapunov(pose, ref, k_y):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = ref[0] - pose[0], ref[1] - pose[1]
    ex, ey = c * dx + s * dy, -s * dx + c * dy
    return 0.5 * (ex * ex + ey * ey) + (1.0 - math.cos(ref[2] - pose[2])) / k_y


@settings(max_examples=40, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-0.5, 0.5), st.floats(-0.3, 0.3))
def test_kanayamas_lyapunov_function_never_grows_without_saturation(ex, ey, eyaw, w_ref):
    # Kanayama et al. 1990: dV/dt = -K_x e_x^2 - v_r K_yaw sin^2(e_yaw) / K_y <= 0 while unsaturated; with
    # wide limits and a fine step the discrete loop keeps it (to the integration's error).
    wide = dict(v_min=-1e9, v_max=1e9, omega_max=1e9)
    ref, pose, dt = (0.0, 0.0, 0.0), (-ex, -ey, -eyaw), 1e-3
    v_ref = 10.0
    values = []
    for _ in range(2000):
        values.append(_lyapunov(pose, ref, GAINS.k_y))
        v, w = track_command(pose, ref, v_ref, w_ref, gains=GAINS, **wide)
        pose = propagate(*pose, v, w, dt)
        ref = propagate(*ref, v_ref, w_ref, dt)
    assert np.all(np.diff(values) <= 1e-9 * (1 + values[0]))
    assert values[-1] <= values[0] + 1e-12


def test_the_gains_are_critically_damped_at_the_robots_turn_rate():
    g = gains_for(v_max=10.0, omega_max=0.5)
    # e_y'' = -v^2 K_y e_y - v K_yaw e_y': natural frequency v sqrt(K_y), damping K_yaw / (2 sqrt(K_y)).
    assert_allclose(10.0 * math.sqrt(g.k_y), 0.5)
    assert_allclose(g.k_yaw / (2 * math.sqrt(g.k_y)), 1.0)
    assert_allclose(g.k_x, 0.5)


@settings(deadline=None)
@given(st.floats(0.001, 0.5), st.floats(1.5, 4.0), st.floats(0, 500))
def test_the_tracking_sigma_is_proportional_to_the_noise(noise, factor, leg):
    one = tracking_sigma(actuation_noise=noise, v_max=10.0, omega_max=0.5, step=0.5, leg_length=leg)
    more = tracking_sigma(actuation_noise=noise * factor, v_max=10.0, omega_max=0.5, step=0.5, leg_length=leg)
    assert one > 0 and math.isclose(more, factor * one, rel_tol=1e-9)


def test_the_inflation_adds_its_parts_in_variance():
    assert tracking_sigma(actuation_noise=0.0, v_max=10, omega_max=0.5, step=0.5, leg_length=300) == 0.0
    assert inflation(actuation_noise=0.0, odometry_sigma=0.0, v_max=10, omega_max=0.5, step=0.5,
                     leg_length=300) == 0.0
    got = inflation(actuation_noise=0.1, odometry_sigma=4.0, v_max=10, omega_max=0.5, step=0.5, leg_length=300)
    track = tracking_sigma(actuation_noise=0.1, v_max=10, omega_max=0.5, step=0.5, leg_length=300)
    assert_allclose(got, INFLATION_SIGMAS * math.hypot(4.0, track))
    assert_allclose(inflation(actuation_noise=0.1, odometry_sigma=4.0, v_max=10, omega_max=0.5, step=0.5,
                              leg_length=300, sigmas=2.0), 2.0 * math.hypot(4.0, track))
    along = tracking_sigma(actuation_noise=0.1, v_max=10, omega_max=0.5, step=0.5, leg_length=300)
    across = tracking_sigma(actuation_noise=0.1, v_max=10, omega_max=0.5, step=0.5, leg_length=0)
    assert_allclose(along ** 2 - across ** 2, 0.01 * 300 * 10 * 0.5)


@pytest.mark.parametrize("kwargs, message", [
    (dict(actuation_noise=-0.1), "actuation_noise: must be >= 0, got -0.1"),
    (dict(odometry_sigma=float("nan")), "odometry_sigma: must be >= 0, got nan"),
    (dict(leg_length=-5.0), "leg_length: must be >= 0, got -5.0"),
    (dict(sigmas=0.0), "sigmas: must be > 0, got 0.0"),
])
def test_bad_inflation_arguments_are_named(kwargs, message):
    args = dict(actuation_noise=0.1, odometry_sigma=0.0, v_max=10.0, omega_max=0.5, step=0.5, leg_length=100.0)
    with pytest.raises(ValueError, match=f"^{message}$"):
        inflation(**{**args, **kwargs})


def test_bad_limits_are_named():
    with pytest.raises(ValueError, match="^omega_max: must be > 0, got 0.0$"):
        gains_for(v_max=10.0, omega_max=0.0)
