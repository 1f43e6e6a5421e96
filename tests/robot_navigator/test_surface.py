"""Properties of the implicit surface (Eq. 6), the waypoint (Eq. 7) and the ML waypoint (§5)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.interpolate import RBFInterpolator

from robot_navigator import surface as sf
from robot_navigator.surface import (KERNELS, MLWaypoint, Waypoint, find_waypoint, fit_surface,
                                     ml_waypoint)

SIGMA = 50.0
RADIUS = 150.0
GRID = 5.0


def disc_points(rng: np.random.Generator, m: int, radius: float = RADIUS) -> np.ndarray:
    r = radius * np.sqrt(rng.random(m))
    a = rng.random(m) * 2 * np.pi
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def angle_deg(v: np.ndarray, u: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(v @ u / np.linalg.norm(v), -1.0, 1.0))))


def search(points, beliefs, kernel, **kw):
    kw = {"sigma": SIGMA, "radius": RADIUS, "grid": GRID, **kw}
    return find_waypoint(points, beliefs, kernel=kernel, **kw)


@pytest.fixture
def data():
    rng = np.random.default_rng(11)
    pts = disc_points(rng, 20)
    return pts, rng.random(20)


# ----------------------------------------------------------------------
# fit_surface

def test_kernel_names_are_the_scenario_kernels():
    from world_sim.sim.scenario import KERNELS as SCENARIO_KERNELS
    assert KERNELS == SCENARIO_KERNELS


@pytest.mark.parametrize("kernel", KERNELS)
def test_surface_interpolates_the_beliefs(kernel, data):
    pts, nu = data
    f = fit_surface(pts, nu, kernel=kernel, sigma=SIGMA)
    assert f.kernel == kernel
    assert_allclose(f(pts), nu, atol=1e-8)


@pytest.mark.parametrize("kernel,paper", [
    ("imq", lambda r: 1 / np.sqrt(r ** 2 + SIGMA ** 2)),
    ("gaussian", lambda r: np.exp(-r ** 2 / (2 * SIGMA ** 2))),
])
def test_single_centre_has_the_table_1_shape(kernel, paper):
    # One centre: F = w phi(r), so F(x) / F(x_1) is the paper's kernel up to its constant.
    c = np.array([[12.0, -7.0]])
    f = fit_surface(c, [0.3], kernel=kernel, sigma=SIGMA)
    r = np.array([0.0, 10.0, 50.0, 140.0])
    x = c + np.stack([r, np.zeros_like(r)], axis=1)
    assert_allclose(f(x), 0.3 * paper(r) / paper(0.0), rtol=1e-12)


def test_tps_reproduces_a_linear_field():
    # The linear term of tps (degree 1) makes linear data exact everywhere, not only at the data.
    rng = np.random.default_rng(2)
    pts = disc_points(rng, 12)
    lin = lambda x: 0.4 + 0.001 * x[:, 0] - 0.002 * x[:, 1]  # noqa: E731
    f = fit_surface(pts, lin(pts), kernel="tps", sigma=SIGMA)
    x = disc_points(rng, 50)
    assert_allclose(f(x), lin(x), atol=1e-10)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("smoothing", [0.0, 0.05])
@pytest.mark.parametrize("c", [1e-30, 1e-3, 7.0])
def test_scaling_beliefs_scales_surface_and_keeps_waypoint(kernel, smoothing, c, data):
    pts, nu = data
    x = disc_points(np.random.default_rng(4), 40)
    f1 = fit_surface(pts, nu, kernel=kernel, sigma=SIGMA, smoothing=smoothing)
    fc = fit_surface(pts, c * nu, kernel=kernel, sigma=SIGMA, smoothing=smoothing)
    assert_allclose(fc(x), c * f1(x), rtol=1e-9, atol=1e-12 * c)
    w1 = search(pts, nu, kernel, smoothing=smoothing)
    wc = search(pts, c * nu, kernel, smoothing=smoothing)
    assert_allclose(wc.xy, w1.xy, atol=1e-9)
    assert_allclose(wc.belief, c * w1.belief, rtol=1e-9)


def test_smoothing_relaxes_interpolation(data):
    pts, nu = data
    f = fit_surface(pts, nu, kernel="imq", sigma=SIGMA, smoothing=0.1)
    assert np.max(np.abs(f(pts) - nu)) > 1e-3


def test_coincident_sensors_are_merged_into_their_mean():
    pts = np.array([[10.0, 0.0], [10.0, 0.0], [-20.0, 30.0], [40.0, 40.0]])
    nu = np.array([0.2, 0.6, 0.1, 0.3])
    for kernel in KERNELS:
        f = fit_surface(pts, nu, kernel=kernel, sigma=SIGMA)
        assert f.points.shape == (3, 2)
        assert_allclose(f(pts[:1]), [0.4], atol=1e-10)
        assert_allclose(f(pts[2:]), nu[2:], atol=1e-10)


@pytest.mark.parametrize("pts,expected", [
    ([[30.0, 40.0]], "imq"),
    ([[30.0, 40.0], [-10.0, 5.0]], "imq"),
    ([[0.0, 0.0], [10.0, 10.0], [20.0, 20.0], [-30.0, -30.0]], "imq"),  # collinear
    ([[0.0, 0.0], [10.0, 10.0], [20.0, 0.0]], "tps"),
])
def test_tps_falls_back_to_imq_when_not_well_posed(pts, expected):
    pts = np.asarray(pts)
    nu = np.linspace(0.2, 0.8, len(pts))
    f = fit_surface(pts, nu, kernel="tps", sigma=SIGMA)
    assert f.kernel == expected
    assert_allclose(f(pts), nu, atol=1e-10)


def test_all_zero_beliefs_give_a_flat_surface_and_stay_put(data):
    pts, _ = data
    f = fit_surface(pts, np.zeros(len(pts)), kernel="imq", sigma=SIGMA)
    assert_array_equal(f(pts), 0.0)
    w = search(pts, np.zeros(len(pts)), "imq")
    assert_array_equal(w.xy, [0.0, 0.0])
    assert w.belief == 0.0


# ----------------------------------------------------------------------
# find_waypoint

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


# ----------------------------------------------------------------------
# Batched fits (ML path) against RBFInterpolator

@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("smoothing", [0.0, 1e-3])
def test_batched_fit_equals_rbfinterpolator(kernel, smoothing):
    rng = np.random.default_rng(21)
    centres = np.stack([disc_points(rng, 18) for _ in range(4)])
    values = rng.random(18)
    batch = sf._Batch(centres=centres, values=values, kernel=kernel, sigma=SIGMA,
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
    assert np.hypot(*(sf._kde_mode(w) - [50.0, 0.0])) < 5.0


def test_kde_mode_degenerate_sets():
    assert_array_equal(sf._kde_mode(np.tile([3.0, 4.0], (9, 1))), [3.0, 4.0])
    # Collinear: the 2-D covariance is singular, the 1-D density along the line decides.
    t = np.concatenate([np.full(6, 10.0), [11.0, 12.0, 40.0, 80.0]])
    line = np.stack([t, 2.0 * t], axis=1)
    mode = sf._kde_mode(line)
    assert mode[0] <= 12.0 and mode[1] == 2.0 * mode[0]


# ----------------------------------------------------------------------
# Validation

GOOD = {"kernel": "imq", "sigma": SIGMA, "radius": RADIUS, "grid": GRID}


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


def test_surface_call_validation(data):
    pts, nu = data
    f = fit_surface(pts, nu, kernel="imq", sigma=SIGMA)
    with pytest.raises(ValueError, match=r"^x: expected shape \(K, 2\), got \(2,\)$"):
        f(np.zeros(2))
