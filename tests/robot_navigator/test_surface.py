"""Properties of the implicit surface (Eq. 6, Table 1): interpolation, kernels, well-posedness."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from robot_navigator.surface import KERNELS, fit_surface
from tests.robot_navigator.surface_cases import SIGMA, disc_points, sensor_data


@pytest.fixture
def data():
    return sensor_data()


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
def test_scaling_beliefs_scales_surface(kernel, smoothing, c, data):
    pts, nu = data
    x = disc_points(np.random.default_rng(4), 40)
    f1 = fit_surface(pts, nu, kernel=kernel, sigma=SIGMA, smoothing=smoothing)
    fc = fit_surface(pts, c * nu, kernel=kernel, sigma=SIGMA, smoothing=smoothing)
    assert_allclose(fc(x), c * f1(x), rtol=1e-9, atol=1e-12 * c)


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


def test_all_zero_beliefs_give_a_flat_surface(data):
    pts, _ = data
    f = fit_surface(pts, np.zeros(len(pts)), kernel="imq", sigma=SIGMA)
    assert_array_equal(f(pts), 0.0)


def test_surface_call_validation(data):
    pts, nu = data
    f = fit_surface(pts, nu, kernel="imq", sigma=SIGMA)
    with pytest.raises(ValueError, match=r"^x: expected shape \(K, 2\), got \(2,\)$"):
        f(np.zeros(2))
