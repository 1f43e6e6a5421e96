"""Leave-one-out smoothing (rbf_smoothing auto): Rippa's closed form against refitting, and what LOOCV picks."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.interpolate import RBFInterpolator

from robot_navigator.ml_waypoint import ml_waypoint
from robot_navigator.navigator import Navigator, NavigatorConfig
from robot_navigator.smoothing import RELATIVE_GRID, kernel_matrix, loo_residuals, loocv_cost, loocv_smoothing
from robot_navigator.surface import _DEGREE, _SCIPY_KERNEL, KERNELS, _epsilon, fit_surface
from tests.robot_navigator.surface_cases import GOOD, SIGMA, disc_points, sensor_data


def _refit_residuals(pts, f, kernel, lam):
    """f_k minus RBFInterpolator fitted to the other points with smoothing lam, at x_k."""
    out = []
    for k in range(len(pts)):
        rest = np.arange(len(pts)) != k
        fit = RBFInterpolator(pts[rest], f[rest], kernel=_SCIPY_KERNEL[kernel], epsilon=_epsilon(kernel, SIGMA),
                              degree=_DEGREE[kernel], smoothing=lam)
        out.append(f[k] - fit(pts[k:k + 1])[0])
    return np.array(out)


@pytest.mark.parametrize("kernel", KERNELS)
def test_rippas_closed_form_equals_refitting_without_each_point(kernel):
    pts, f = sensor_data()
    lams = [1e-4, 0.05, 2.0]
    e = loo_residuals(pts, f, kernel=kernel, sigma=SIGMA, smoothing=lams)
    assert e.shape == (3, len(pts))
    for row, lam in zip(e, lams):
        assert_allclose(row, _refit_residuals(pts, f, kernel, lam), atol=1e-9)


@pytest.mark.parametrize("kernel", ["imq", "gaussian"])
def test_kernel_matrix_is_rbfinterpolators(kernel):
    # Weights solved from kernel_matrix reproduce RBFInterpolator's F off the data (tps: the test above).
    pts, f = sensor_data()
    fit = RBFInterpolator(pts, f, kernel=_SCIPY_KERNEL[kernel], epsilon=_epsilon(kernel, SIGMA),
                          degree=_DEGREE[kernel])
    x = disc_points(np.random.default_rng(5), 7)
    both = kernel_matrix(np.vstack([pts, x]), kernel=kernel, sigma=SIGMA)
    w = np.linalg.solve(both[:len(pts), :len(pts)], f)
    assert_allclose(both[len(pts):, :len(pts)] @ w, fit(x), atol=1e-8)


def _smooth_field(x):
    return 0.6 + 0.3 * np.cos(x[:, 0] / 60.0) * np.sin(x[:, 1] / 80.0)


def test_noise_calls_for_more_smoothing():
    rng = np.random.default_rng(3)
    pts = disc_points(rng, 120)
    clean = _smooth_field(pts)
    noisy = clean + rng.normal(0.0, 0.1, len(pts))
    lam_clean = loocv_smoothing(pts, clean, kernel="imq", sigma=SIGMA)
    lam_noisy = loocv_smoothing(pts, noisy, kernel="imq", sigma=SIGMA)
    assert lam_noisy > 100 * lam_clean


@pytest.mark.parametrize("kernel", KERNELS)
def test_the_choice_is_no_worse_than_any_grid_value(kernel):
    rng = np.random.default_rng(8)
    pts = disc_points(rng, 60)
    f = np.clip(_smooth_field(pts) + rng.normal(0.0, 0.05, len(pts)), 0.0, None)
    lam = loocv_smoothing(pts, f, kernel=kernel, sigma=SIGMA)
    s_max = np.linalg.eigvalsh(kernel_matrix(pts, kernel=kernel, sigma=SIGMA)).max() if kernel != "tps" else None
    if s_max is not None:
        assert RELATIVE_GRID[0] * s_max * (1 - 1e-9) <= lam <= RELATIVE_GRID[-1] * s_max * (1 + 1e-9)
    grid_lams = np.geomspace(lam * 1e-3, lam * 1e3, 25)
    cost = loocv_cost(pts, f, kernel=kernel, sigma=SIGMA, smoothing=np.append(grid_lams, lam))
    assert cost[-1] <= cost[:-1].min() * (1 + 1e-6)


def test_too_few_points_leave_nothing_to_cross_validate():
    assert loocv_smoothing([[1.0, 2.0]], [0.5], kernel="imq", sigma=SIGMA) == 0.0
    four = [[0.0, 0.0], [30.0, 0.0], [0.0, 30.0], [30.0, 30.0]]
    assert loocv_smoothing(four, [0.1, 0.2, 0.3, 0.5], kernel="tps", sigma=SIGMA) == 0.0
    assert loocv_smoothing(four, [0.1, 0.2, 0.3, 0.5], kernel="imq", sigma=SIGMA) > 0.0


@pytest.mark.parametrize("call, message", [
    (lambda: loocv_smoothing([[0.0, 0.0], [1.0, 1.0]], [0.1, 0.2], kernel="imq", sigma=SIGMA, grid=[1e-3, 1e-4]),
     r"^grid: expected increasing values$"),
    (lambda: loo_residuals([[0.0, 0.0], [1.0, 1.0]], [0.1, 0.2], kernel="imq", sigma=SIGMA, smoothing=[0.0]),
     r"^smoothing: expected finite values > 0, got \[0.0\]$"),
    (lambda: loocv_smoothing([0.0, 1.0], [0.1, 0.2], kernel="imq", sigma=SIGMA),
     r"^points: expected shape \(M, 2\) with M >= 1, got \(2,\)$"),
    (lambda: loocv_smoothing([[0.0, 0.0]], [0.1, 0.2], kernel="imq", sigma=SIGMA),
     r"^values: expected shape \(1,\) to match points, got \(2,\)$"),
    (lambda: loocv_smoothing([[0.0, 0.0]], [0.1], kernel="cubic", sigma=SIGMA),
     r"^kernel: expected one of \('imq', 'gaussian', 'tps'\), got 'cubic'$"),
])
def test_bad_arguments_are_named(call, message):
    with pytest.raises(ValueError, match=message):
        call()


# ---------------------------------------------------------------------------- through the surface
@pytest.mark.parametrize("kernel", KERNELS)
def test_auto_surface_is_the_fit_with_the_chosen_smoothing(kernel):
    pts, nu = sensor_data()
    auto = fit_surface(pts, nu, kernel=kernel, sigma=SIGMA, smoothing="auto")
    lam = loocv_smoothing(pts, nu / nu.max(), kernel=kernel, sigma=SIGMA)
    assert auto.auto and auto.smoothing == lam > 0
    fixed = fit_surface(pts, nu, kernel=kernel, sigma=SIGMA, smoothing=lam)
    x = disc_points(np.random.default_rng(6), 30)
    assert_allclose(auto(x), fixed(x), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("c", [1e-30, 7.0])
def test_auto_choice_does_not_depend_on_the_beliefs_magnitude(c):
    pts, nu = sensor_data()
    one = fit_surface(pts, nu, kernel="imq", sigma=SIGMA, smoothing="auto")
    scaled = fit_surface(pts, c * nu, kernel="imq", sigma=SIGMA, smoothing="auto")
    assert_allclose(scaled.smoothing, one.smoothing, rtol=1e-9)


def test_auto_with_all_zero_beliefs_is_flat_and_unsmoothed():
    pts, _ = sensor_data()
    f = fit_surface(pts, np.zeros(len(pts)), kernel="imq", sigma=SIGMA, smoothing="AUTO")
    assert f.auto and f.smoothing == 0.0
    assert np.all(f(pts) == 0.0)


def test_a_smoothing_word_other_than_auto_is_refused():
    pts, nu = sensor_data()
    with pytest.raises(ValueError, match=r"^smoothing: expected a number >= 0 or 'auto', got 'loo'$"):
        fit_surface(pts, nu, kernel="imq", sigma=SIGMA, smoothing="loo")


def test_ml_waypoint_fits_every_sample_with_the_unperturbed_choice():
    pts, nu = sensor_data()
    kw = {**GOOD, "noise": 2.0, "samples": 8}
    auto = ml_waypoint(pts, nu, rng=np.random.default_rng(1), **{**kw, "smoothing": "auto"})
    lam = fit_surface(pts, nu, kernel="imq", sigma=SIGMA, smoothing="auto").smoothing
    fixed = ml_waypoint(pts, nu, rng=np.random.default_rng(1), **{**kw, "smoothing": lam})
    assert auto.smoothing == fixed.smoothing == lam
    assert_allclose(auto.samples, fixed.samples)


def test_the_navigator_reports_its_choice_only_when_auto():
    pose = (100.0, 100.0, 0.3)
    pts, nu = sensor_data()
    fixed = Navigator(config=NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0), rbf_smoothing=0.0),
                      seed=0).decide(pose, pts, nu)
    auto = Navigator(config=NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0), rbf_smoothing="auto"),
                     seed=0).decide(pose, pts, nu)
    assert fixed.smoothing is None and auto.smoothing > 0
    # The navigator fits in odometry-aligned offsets: the body frame rotated by yaw, the same distances.
    assert_allclose(auto.smoothing, loocv_smoothing(pts, nu / nu.max(), kernel="imq", sigma=SIGMA), rtol=1e-6)
