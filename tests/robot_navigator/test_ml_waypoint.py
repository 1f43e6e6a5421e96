"""Properties of the ML waypoint (§5, Fig. 9): batched fits against RBFInterpolator, KDE mode, validation."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.interpolate import RBFInterpolator

from robot_navigator import ml_waypoint as mw
from robot_navigator import surface as sf
from robot_navigator.ml_waypoint import MLWaypoint, ml_waypoint
from robot_navigator.surface import KERNELS, fit_surface
from tests.robot_navigator.surface_cases import GOOD, GRID, RADIUS, SIGMA, disc_points, search, sensor_data


@pytest.fixture
def data():
    return sensor_data()


# ----------------------------------------------------------------------
# Batched fits (ML path) against RBFInterpolator

@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("smoothing", [0.0, 1e-3])
def test_batched_fit_equals_rbfinterpolator(kernel, smoothing):
    rng = np.random.default_rng(21)
    centres = np.stack([disc_points(rng, 18) for _ in range(4)])
    values = rng.random(18)
    batch = mw._Batch(centres=centres, values=values, kernel=kernel, sigma=SIGMA,
                      smoothing=smoothing)
    axis = np.arange(-30, 31) * GRID
    gx, gy = np.meshgrid(axis, axis, indexing="ij")
    grid_xy = np.stack([gx.ravel(), gy.ravel()], axis=1)
    x = np.stack([disc_points(rng, 40) for _ in range(4)])
    on_grid, at = batch.on_grid(axis), batch.at(x)
    for s in range(4):
        ref = RBFInterpolator(centres[s], values, kernel=sf._SCIPY_KERNEL[kernel],
                              epsilon=sf._epsilon(kernel, SIGMA), degree=sf._DEGREE[kernel],
                              smoothing=smoothing)
        assert_allclose(on_grid[s].ravel(), ref(grid_xy), atol=1e-8)
        assert_allclose(at[s], ref(x[s]), atol=1e-8)


# ----------------------------------------------------------------------
# ml_waypoint

def ml(points, beliefs, kernel, *, noise, samples=64, seed=0, **kw):
    kw = {"sigma": SIGMA, "radius": RADIUS, "grid": GRID, **kw}
    return ml_waypoint(points, beliefs, noise=noise, samples=samples,
                       rng=np.random.default_rng(seed), kernel=kernel, **kw)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("noise", [0.0, 1e-9])
def test_ml_without_noise_is_find_waypoint(kernel, noise, data):
    pts, nu = data
    free = lambda xy: xy[:, 1] > -60.0  # noqa: E731
    m = ml(pts, nu, kernel, noise=noise, samples=16, free=free)
    w = search(pts, nu, kernel, free=free)
    assert isinstance(m, MLWaypoint)
    assert m.samples.shape == (16, 2)
    assert_allclose(m.samples, np.broadcast_to(w.xy, (16, 2)), atol=1e-6)
    assert_allclose(m.xy, w.xy, atol=1e-6)
    assert_allclose(m.belief, w.belief, rtol=1e-6)


@pytest.mark.parametrize("pts,nu", [
    ([[37.3, -81.1]], [0.25]),
    ([[60.0, 10.0], [-60.0, 10.0]], [1e-5, 5e-6]),
])
def test_ml_few_neighbours_tps_without_noise_is_find_waypoint(pts, nu):
    m = ml(np.asarray(pts), np.asarray(nu), "tps", noise=0.0, samples=4)
    w = search(np.asarray(pts), np.asarray(nu), "tps")
    assert_allclose(m.xy, w.xy, atol=1e-9)


@pytest.mark.parametrize("kernel", KERNELS)
def test_ml_is_deterministic_for_a_seed(kernel, data):
    pts, nu = data
    a = ml(pts, nu, kernel, noise=10.0, seed=5)
    b = ml(pts, nu, kernel, noise=10.0, seed=5)
    c = ml(pts, nu, kernel, noise=10.0, seed=6)
    assert_array_equal(a.samples, b.samples)
    assert_array_equal(a.xy, b.xy)
    assert a.belief == b.belief
    assert not np.array_equal(a.samples, c.samples)


@pytest.mark.parametrize("kernel", KERNELS)
def test_ml_waypoint_is_a_free_sample_with_the_unperturbed_belief(kernel, data):
    pts, nu = data
    free = lambda xy: xy[:, 0] < 80.0  # noqa: E731
    m = ml(pts, 1e-20 * nu, kernel, noise=10.0, free=free)
    assert np.all(np.hypot(*m.samples.T) <= RADIUS)
    assert np.all(free(m.samples))
    assert np.any(np.all(m.samples == m.xy, axis=1))
    assert len(np.unique(m.samples, axis=0)) > 1  # the noise does move the waypoints
    f = fit_surface(pts, 1e-20 * nu, kernel=kernel, sigma=SIGMA)
    assert_allclose(m.belief, f(m.xy[None])[0], rtol=1e-12)


def test_ml_all_zero_beliefs_stay_put(data):
    pts, _ = data
    m = ml(pts, np.zeros(len(pts)), "imq", noise=10.0, samples=8)
    assert_array_equal(m.samples, 0.0)
    assert_array_equal(m.xy, [0.0, 0.0])
    assert m.belief == 0.0


def test_ml_no_free_point_raises(data):
    pts, nu = data
    with pytest.raises(ValueError, match=r"^free: no free point within radius$"):
        ml(pts, nu, "imq", noise=5.0, samples=4, free=lambda xy: np.zeros(len(xy), dtype=bool))


def test_kde_mode_takes_the_densest_cluster():
    rng = np.random.default_rng(3)
    w = np.concatenate([rng.normal([50.0, 0.0], 2.0, (70, 2)),
                        rng.normal([-50.0, 20.0], 2.0, (30, 2))])
    assert np.hypot(*(mw._kde_mode(w) - [50.0, 0.0])) < 5.0


def test_kde_mode_degenerate_sets():
    assert_array_equal(mw._kde_mode(np.tile([3.0, 4.0], (9, 1))), [3.0, 4.0])
    # Collinear: the 2-D covariance is singular, the 1-D density along the line decides.
    t = np.concatenate([np.full(6, 10.0), [11.0, 12.0, 40.0, 80.0]])
    line = np.stack([t, 2.0 * t], axis=1)
    mode = mw._kde_mode(line)
    assert mode[0] <= 12.0 and mode[1] == 2.0 * mode[0]


@pytest.mark.parametrize("kw,match", [
    ({"noise": -1.0}, r"^noise: must be finite and >= 0, got -1.0$"),
    ({"samples": 0}, r"^samples: expected an int >= 1, got 0$"),
    ({"samples": 2.5}, r"^samples: expected an int >= 1, got 2.5$"),
    ({"rng": 42}, r"^rng: expected a numpy.random.Generator, got int$"),
    ({"kernel": "cubic"}, r"^kernel: expected one of"),
])
def test_ml_waypoint_validation(kw, match):
    args = {**GOOD, "noise": 1.0, "samples": 4, "rng": np.random.default_rng(0), **kw}
    with pytest.raises(ValueError, match=match):
        ml_waypoint([[0.0, 1.0]], [0.5], **args)
