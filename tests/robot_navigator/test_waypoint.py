"""Properties of the waypoint (Eq. 7): argmax of F over the free disc, its search and validation."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from robot_navigator.surface import KERNELS, fit_surface
from robot_navigator.waypoint import Waypoint, find_waypoint
from tests.robot_navigator.surface_cases import GOOD, GRID, RADIUS, SIGMA, disc_points, search, sensor_data


def angle_deg(v: np.ndarray, u: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(v @ u / np.linalg.norm(v), -1.0, 1.0))))


@pytest.fixture
def data():
    return sensor_data()


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("smoothing", [0.0, 0.05])
@pytest.mark.parametrize("c", [1e-30, 1e-3, 7.0])
def test_scaling_beliefs_keeps_waypoint(kernel, smoothing, c, data):
    pts, nu = data
    w1 = search(pts, nu, kernel, smoothing=smoothing)
    wc = search(pts, c * nu, kernel, smoothing=smoothing)
    assert_allclose(wc.xy, w1.xy, atol=1e-9)
    assert_allclose(wc.belief, c * w1.belief, rtol=1e-9)


def test_all_zero_beliefs_stay_put(data):
    pts, _ = data
    w = search(pts, np.zeros(len(pts)), "imq")
    assert_array_equal(w.xy, [0.0, 0.0])
    assert w.belief == 0.0



@pytest.mark.parametrize("kernel", KERNELS)
def test_single_neighbour_waypoint_is_that_neighbour(kernel):
    w = search(np.array([[37.3, -81.1]]), np.array([0.25]), kernel)
    assert isinstance(w, Waypoint)
    assert_allclose(w.xy, [37.3, -81.1], atol=1e-12)
    assert_allclose(w.belief, 0.25, rtol=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_two_neighbours_waypoint_is_on_the_side_of_the_higher(kernel):
    pts = np.array([[60.0, 10.0], [-60.0, 10.0]])
    w = search(pts, np.array([1e-5, 5e-6]), kernel)
    assert w.xy[0] > 30.0
    assert w.belief >= 1e-5 * (1 - 1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_waypoint_is_in_the_disc_free_and_at_least_the_best_sensor(kernel, data):
    pts, nu = data
    obstacle = np.array([40.0, -20.0])
    free = lambda xy: np.hypot(*(xy - obstacle).T) > 30.0  # noqa: E731
    w = search(pts, nu, kernel, free=free)
    f = fit_surface(pts, nu, kernel=kernel, sigma=SIGMA)
    assert np.hypot(*w.xy) <= RADIUS
    assert free(w.xy[None])[0]
    assert_allclose(w.belief, f(w.xy[None])[0], rtol=1e-12)
    # Every free sensor inside the disc is a candidate and F interpolates it.
    ok = free(pts) & (np.hypot(*pts.T) <= RADIUS)
    assert w.belief >= nu[ok].max() - 1e-9


@pytest.mark.parametrize("kernel", KERNELS)
def test_free_mask_is_respected(kernel):
    rng = np.random.default_rng(8)
    pts = disc_points(rng, 25)
    nu = 0.5 + 0.4 * pts[:, 0] / RADIUS  # increasing in +x: the mask is what stops the robot
    assert search(pts, nu, kernel).xy[0] > 50.0
    w = search(pts, nu, kernel, free=lambda xy: xy[:, 0] <= 0.0)
    assert w.xy[0] <= 0.0


def test_refinement_beats_the_grid(data):
    pts, nu = data
    w = search(pts, nu, "imq")
    f = fit_surface(pts, nu, kernel="imq", sigma=SIGMA)
    ticks = np.arange(-RADIUS, RADIUS + 0.5, 0.5)
    gx, gy = np.meshgrid(ticks, ticks)
    dense = np.stack([gx.ravel(), gy.ravel()], axis=1)
    dense = dense[np.hypot(*dense.T) <= RADIUS]
    best_dense = f(dense).max()
    on_grid = np.isclose(np.mod(dense, GRID), 0.0) | np.isclose(np.mod(dense, GRID), GRID)
    coarse = dense[np.all(on_grid, axis=1)]
    assert w.belief >= f(coarse).max()
    # Within the grid/16 resolution of the refinement, the dense optimum is matched.
    assert w.belief >= best_dense - 1e-4 * np.ptp(nu)


def test_sensor_positions_are_candidates_when_the_grid_is_coarse():
    # A narrow peak at an off-grid sensor that a grid of spacing 40 never touches.
    pts = np.array([[17.0, 23.0], [-60.0, 50.0], [70.0, -70.0], [-90.0, -40.0]])
    nu = np.array([1.0, 0.1, 0.1, 0.1])
    w = find_waypoint(pts, nu, kernel="gaussian", sigma=3.0, radius=RADIUS, grid=40.0)
    assert_allclose(w.xy, [17.0, 23.0], atol=1e-9)
    assert_allclose(w.belief, 1.0, rtol=1e-9)


@pytest.mark.parametrize("kernel", KERNELS)
def test_waypoint_follows_a_linear_belief_ramp(kernel):
    rng = np.random.default_rng(1)
    errors = []
    for t in range(24):
        u = np.array([np.cos(2 * np.pi * t / 24), np.sin(2 * np.pi * t / 24)])
        pts = disc_points(rng, 30)
        w = search(pts, 0.5 + 0.4 * (pts @ u) / RADIUS, kernel)
        errors.append(angle_deg(w.xy, u))
    if kernel == "tps":
        # Its linear term extrapolates the ramp to the edge of the disc.
        assert max(errors) < 30.0
    else:
        # Without a polynomial the surface decays away from the data, so the waypoint sits near the
        # highest sensors and its direction error is that of the random sensor layout.
        assert np.median(errors) < 20.0
        assert max(errors) < 60.0


def test_no_free_point_raises(data):
    pts, nu = data
    with pytest.raises(ValueError, match=r"^free: no free point within radius$"):
        search(pts, nu, "imq", free=lambda xy: np.zeros(len(xy), dtype=bool))


def test_free_must_return_a_bool_per_point(data):
    pts, nu = data
    with pytest.raises(ValueError, match=r"^free: expected a bool array of shape \(\d+,\), got"):
        search(pts, nu, "imq", free=lambda xy: np.ones(len(xy)))
    with pytest.raises(ValueError, match=r"^free: expected a bool array"):
        search(pts, nu, "imq", free=lambda xy: np.ones((len(xy), 1), dtype=bool))



@pytest.mark.parametrize("points,beliefs,kw,match", [
    (np.zeros(3), np.zeros(3), {}, r"^points: expected shape \(M, 2\) with M >= 1, got \(3,\)$"),
    (np.zeros((0, 2)), np.zeros(0), {},
     r"^points: expected shape \(M, 2\) with M >= 1, got \(0, 2\)$"),
    ([[0.0, np.nan]], [0.5], {}, r"^points: must be finite$"),
    ([[0.0, 1.0]], [0.5, 0.2], {}, r"^beliefs: expected shape \(1,\) to match points, got \(2,\)$"),
    ([[0.0, 1.0]], [-0.1], {}, r"^beliefs: must be finite and >= 0$"),
    ([[0.0, 1.0]], [np.inf], {}, r"^beliefs: must be finite and >= 0$"),
    ([[0.0, 1.0]], [0.5], {"kernel": "multiquadric"},
     r"^kernel: expected one of \('imq', 'gaussian', 'tps'\), got 'multiquadric'$"),
    ([[0.0, 1.0]], [0.5], {"sigma": 0.0}, r"^sigma: must be finite and > 0, got 0.0$"),
    ([[0.0, 1.0]], [0.5], {"sigma": "wide"}, r"^sigma: expected a number > 0, got 'wide'$"),
    ([[0.0, 1.0]], [0.5], {"smoothing": -1.0}, r"^smoothing: must be finite and >= 0, got -1.0$"),
    ([[0.0, 1.0]], [0.5], {"radius": -5.0}, r"^radius: must be finite and > 0, got -5.0$"),
    ([[0.0, 1.0]], [0.5], {"grid": np.inf}, r"^grid: must be finite and > 0, got inf$"),
    ([[0.0, 1.0]], [0.5], {"grid": 0.01},
     r"^grid: 0.01 over radius 150.0 gives 30001 points per axis, at most 2001$"),
])
def test_find_waypoint_validation(points, beliefs, kw, match):
    with pytest.raises(ValueError, match=match):
        find_waypoint(points, beliefs, **{**GOOD, **kw})
