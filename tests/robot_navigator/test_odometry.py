"""Dead reckoning: exact without noise; the propagated covariance matches the spread of noisy runs."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from robot_navigator.kinematics import propagate
from robot_navigator.odometry import odometry_update, position_sigma


@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-3, 3), st.floats(0, 10), st.floats(-0.5, 0.5))
def test_without_noise_it_is_the_arc_and_the_covariance_stays(x, y, yaw, ds, dyaw):
    cov = np.diag([1.0, 2.0, 0.1])
    pose, got = odometry_update((x, y, yaw), cov, ds, dyaw, odometry_noise=0.0)
    assert_allclose(pose, propagate(x, y, yaw, ds, dyaw, 1.0))
    assert_allclose(got, cov)


def test_the_covariance_is_the_spread_of_the_dead_reckoned_poses():
    # The robot's model (an EKF prediction) against Monte Carlo of the measurement errors it models.
    noise, steps = 0.1, 40
    increments = [(5.0, 0.2 if 10 <= k < 20 else 0.0) for k in range(steps)]
    cov, pose = np.zeros((3, 3)), (0.0, 0.0, 0.0)
    for ds, dyaw in increments:
        pose, cov = odometry_update(pose, cov, ds, dyaw, odometry_noise=noise)
    rng = np.random.default_rng(0)
    ends = []
    for _ in range(3000):
        p = (0.0, 0.0, 0.0)
        for ds, dyaw in increments:
            n = rng.standard_normal(2)
            p = propagate(*p, ds * (1 + noise * n[0]), dyaw * (1 + noise * n[1]), 1.0)
        ends.append(p[:2])
    spread = np.sqrt(np.trace(np.cov(np.asarray(ends).T)))
    assert_allclose(position_sigma(cov), spread, rtol=0.08)


def test_the_covariance_only_grows():
    cov, pose = np.zeros((3, 3)), (0.0, 0.0, 0.3)
    sigmas = []
    for k in range(30):
        pose, cov = odometry_update(pose, cov, 4.0, 0.1 * np.sin(k), odometry_noise=0.05)
        sigmas.append(position_sigma(cov))
        assert np.all(np.linalg.eigvalsh(cov) >= -1e-12)
    assert np.all(np.diff(sigmas) >= 0) and sigmas[-1] > 0


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match=r"^cov: expected shape \(3, 3\), got \(2, 2\)$"):
        odometry_update((0, 0, 0), np.zeros((2, 2)), 1.0, 0.0, odometry_noise=0.1)
    with pytest.raises(ValueError, match="^odometry_noise: must be >= 0, got -0.1$"):
        odometry_update((0, 0, 0), np.zeros((3, 3)), 1.0, 0.0, odometry_noise=-0.1)
    with pytest.raises(ValueError, match=r"^cov: expected shape \(3, 3\), got \(3,\)$"):
        position_sigma(np.zeros(3))


@given(st.floats(0, 0.3), st.floats(-0.5, 0.5), st.floats(0.5, 12.0))
def test_the_prediction_is_the_covariance_the_odometry_will_have(noise, omega, duration):
    from robot_navigator.odometry import predicted_sigma

    controls = np.array([[8.0, omega, duration], [6.0, -omega, 1.3]])
    pose, cov = (10.0, 20.0, 0.4), np.diag([1.0, 0.5, 0.02])
    sigmas = [position_sigma(cov)]
    for v, w, d in controls:
        n = max(1, int(np.ceil(d / 0.5 - 1e-9)))
        for _ in range(n):
            pose, cov = odometry_update(pose, cov, v * d / n, w * d / n, odometry_noise=noise)
        sigmas.append(position_sigma(cov))
    got = predicted_sigma((10.0, 20.0, 0.4), np.diag([1.0, 0.5, 0.02]), controls, step=0.5, odometry_noise=noise)
    assert_allclose(got, max(sigmas))


@given(turn=st.floats(0.1, 2 * np.pi), omega=st.floats(0.05, 0.5), noise=st.floats(0.01, 0.3))
def test_a_turn_adds_heading_variance_in_proportion_to_its_rate(turn, omega, noise):
    # A turn of `turn` rad at rate omega, measured in periods of 0.5: each increment's error is relative, so
    # the heading variance is noise^2 * turn * omega * 0.5 -- the turn budget of docs/RESULTS.md's drift bound.
    periods = max(1, int(np.ceil(turn / (omega * 0.5))))
    cov = np.zeros((3, 3))
    pose = (0.0, 0.0, 0.0)
    for _ in range(periods):
        pose, cov = odometry_update(pose, cov, 1.0, turn / periods, odometry_noise=noise)
    assert_allclose(cov[2, 2], noise ** 2 * turn ** 2 / periods, rtol=1e-9)
    assert cov[2, 2] <= noise ** 2 * turn * omega * 0.5 * (1 + 1e-9)


# ---------------------------------------------------------------------------- a landmark seen relative to the robot
from robot_navigator.odometry import landmark_update  # noqa: E402


def _seen(true, centre):
    c, s = np.cos(true[2]), np.sin(true[2])
    dx, dy = centre[0] - true[0], centre[1] - true[1]
    return (c * dx + s * dy, -s * dx + c * dy)


@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-3, 3), st.floats(-80, 80), st.floats(-80, 80),
       st.floats(0.1, 20))
def test_a_landmark_seen_where_the_estimate_predicts_it_moves_nothing_and_shrinks_the_covariance(x, y, yaw, cx, cy,
                                                                                                noise):
    cov = np.diag([25.0, 16.0, 0.04])
    pose, got = landmark_update((x, y, yaw), cov, _seen((x, y, yaw), (cx, cy)), (cx, cy), noise=noise)
    assert_allclose(pose[:2], (x, y), atol=1e-9)
    assert abs(np.angle(np.exp(1j * (pose[2] - yaw)))) < 1e-9
    assert_allclose(got, got.T)
    assert np.all(np.linalg.eigvalsh(got) >= -1e-9)
    assert np.all(np.linalg.eigvalsh(cov - got) >= -1e-9)  # never more uncertain than before
    assert position_sigma(got) < position_sigma(cov)


def test_seeing_landmarks_pulls_the_estimate_to_the_truth_within_its_covariance():
    rng = np.random.default_rng(3)
    true = (100.0, 50.0, 0.4)
    centres = [(140.0, 90.0), (60.0, 120.0), (150.0, 10.0)]
    errors, sigmas = [], []
    for _ in range(200):
        cov = np.diag([100.0, 100.0, 0.02])
        pose = tuple(np.asarray(true) + rng.multivariate_normal(np.zeros(3), cov))
        for k in range(5):  # a few looks at each, as the world gives one per control period
            for c in centres:
                z = np.asarray(_seen(true, c)) + 2.0 * rng.standard_normal(2)
                pose, cov = landmark_update(pose, cov, z, c, noise=2.0)
        errors.append(np.hypot(pose[0] - true[0], pose[1] - true[1]))
        sigmas.append(position_sigma(cov))
    assert np.median(errors) < 2.0  # from a prior of about 14
    # The filter is consistent: its sigma is the spread of its errors, to within sampling and linearisation.
    assert 0.6 < np.sqrt(np.mean(np.square(errors))) / np.median(sigmas) < 1.6


def test_a_landmark_update_names_bad_arguments():
    with pytest.raises(ValueError, match=r"^cov: expected shape \(3, 3\), got \(2, 2\)$"):
        landmark_update((0, 0, 0), np.zeros((2, 2)), (1.0, 0.0), (1.0, 0.0), noise=1.0)
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError, match=rf"^noise: must be > 0 and finite, got {bad}$"):
            landmark_update((0, 0, 0), np.eye(3), (1.0, 0.0), (1.0, 0.0), noise=bad)
