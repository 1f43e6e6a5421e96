"""The shared argument checks: one line naming the argument, the same for the surface and its smoothing."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from robot_navigator.checks import one_of, points_and_values
from robot_navigator.smoothing import loocv_smoothing
from robot_navigator.surface import fit_surface


def test_points_and_values_returns_float_arrays_unchanged():
    p, f = points_and_values([[0, 1], [2, 3]], [-1, 2])
    assert p.dtype == f.dtype == np.float64
    assert_array_equal(p, [[0.0, 1.0], [2.0, 3.0]]) and assert_array_equal(f, [-1.0, 2.0])


@pytest.mark.parametrize("points, values, kwargs, message", [
    ([[0.0, "x"]], [1.0], {}, r"^points, values: expected arrays of numbers$"),
    ([0.0, 1.0], [1.0], {}, r"^points: expected shape \(M, 2\) with M >= 1, got \(2,\)$"),
    (np.zeros((0, 2)), [], {}, r"^points: expected shape \(M, 2\) with M >= 1, got \(0, 2\)$"),
    ([[np.inf, 0.0]], [1.0], {}, r"^points: must be finite$"),
    ([[0.0, 0.0]], [1.0, 2.0], {"name": "beliefs"}, r"^beliefs: expected shape \(1,\) to match points, got \(2,\)$"),
    ([[0.0, 0.0]], [np.nan], {}, r"^values: must be finite$"),
    ([[0.0, 0.0]], [-0.5], {"name": "beliefs", "nonnegative": True}, r"^beliefs: must be finite and >= 0$"),
])
def test_points_and_values_names_what_is_wrong(points, values, kwargs, message):
    with pytest.raises(ValueError, match=message):
        points_and_values(points, values, **kwargs)


def test_one_of_names_the_argument_and_the_choices():
    assert one_of("kernel", "imq", ("imq", "tps")) == "imq"
    with pytest.raises(ValueError, match=r"^kernel: expected one of \('imq', 'tps'\), got 'gauss'$"):
        one_of("kernel", "gauss", ("imq", "tps"))


def test_the_surface_and_its_smoothing_refuse_alike():
    for fit, name in ((lambda p, v: fit_surface(p, v, kernel="imq", sigma=10.0), "beliefs"),
                      (lambda p, v: loocv_smoothing(p, v, kernel="imq", sigma=10.0), "values")):
        with pytest.raises(ValueError, match=r"^points: must be finite$"):
            fit([[np.nan, 0.0]], [1.0])
        with pytest.raises(ValueError, match=rf"^{name}: expected shape \(1,\) to match points, got \(2,\)$"):
            fit([[0.0, 0.0]], [1.0, 2.0])
