"""Implicit belief surface (§4.2, Eq. 6, Table 1).

The robot fits

    F(x) = sum_i w_i phi(||x - x_i||)                                  (Eq. 6)

to the beliefs nu_i of the sensors it hears, at their positions x_i relative
to the robot. :mod:`robot_navigator.waypoint` searches F for the waypoint
(Eq. 7), :mod:`robot_navigator.ml_waypoint` for the maximum-likely waypoint
under localisation noise (§5).

Kernels (Table 1) and how they map onto ``scipy.interpolate.RBFInterpolator``:

=========  ============================  ======================  =======
name       paper                         scipy kernel, epsilon   degree
=========  ============================  ======================  =======
imq        1 / sqrt(r^2 + sigma^2)       inverse_multiquadric,   -1
                                         1 / sigma
gaussian   exp(-r^2 / (2 sigma^2))       gaussian,               -1
                                         1 / (sigma sqrt 2)
tps        r^2 log r                     thin_plate_spline, 1    1
=========  ============================  ======================  =======

scipy's imq is ``1/sqrt(1 + (r/sigma)^2) = sigma / sqrt(r^2 + sigma^2)``: the
paper's kernel times the constant sigma, which the weights absorb, so F is the
same function. imq and gaussian are strictly positive definite, so Eq. 6 with
no polynomial (degree -1) is uniquely solvable for distinct points. tps is only
conditionally positive definite and needs its linear polynomial, hence at
least three non-collinear points.

Well-posedness rules:

* Sensors closer together than ``1e-4 * sigma`` are one sensor at their mean
  position with their mean belief: coincident points make the interpolation
  matrix singular, and two beliefs at one place cannot both be interpolated.
* ``tps`` with fewer than three points, or with (numerically) collinear
  points, falls back to ``imq`` with the same sigma. With one sensor the imq
  surface peaks at that sensor, which is where the robot should go.
* Beliefs are divided by their maximum before the solve and F is scaled back,
  so the solve sees values in [0, 1] whatever the magnitude (beliefs are
  ~1e-30 early in a mission). ``smoothing`` acts on that normalised problem.
  All-zero beliefs give F = 0 everywhere.
* ``smoothing="auto"`` picks the smoothing of that normalised problem, after
  merging and the tps fallback, by leave-one-out cross-validation
  (:func:`robot_navigator.smoothing.loocv_smoothing`); ``Surface.smoothing``
  is the value chosen (0 with all-zero beliefs, where there is nothing to fit).

The argument checks here (``_points_beliefs``, ``_kernel``, ``_positive``,
``_non_negative``) and the well-posedness helpers are shared with the waypoint
and ML-waypoint modules, so every entry point validates alike.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import RBFInterpolator
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from robot_navigator.checks import one_of, points_and_values
from robot_navigator.smoothing import AUTO, loocv_smoothing

__all__ = ["KERNELS", "Surface", "fit_surface"]

#: Kernel names of Table 1, as in ``world_sim.sim.scenario.KERNELS``.
KERNELS = ("imq", "gaussian", "tps")

_SCIPY_KERNEL = {"imq": "inverse_multiquadric", "gaussian": "gaussian", "tps": "thin_plate_spline"}
_DEGREE = {"imq": -1, "gaussian": -1, "tps": 1}

# Sensors nearer than this many sigmas are merged: the 2x2 block of two points
# at distance d has smallest eigenvalue ~ (d/sigma)^2 / 2, so 1e-4 keeps the
# condition number from merging alone below ~1e8.
_MERGE = 1e-4
# tps needs [1, x, y] of full column rank; below this singular-value ratio the
# linear part is too ill-conditioned to trust and imq is used instead.
_COLLINEAR = 1e-6


# ----------------------------------------------------------------------
# Validation

def _points_beliefs(points: ArrayLike, beliefs: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    return points_and_values(points, beliefs, name="beliefs", nonnegative=True)


def _kernel(kernel: str) -> str:
    return one_of("kernel", kernel, KERNELS)


def _positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number > 0, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name}: must be finite and > 0, got {value!r}")
    return v


def _smoothing(value: float | str) -> float | str:
    """A smoothing >= 0, or ``"auto"``."""
    if isinstance(value, str) and value.strip().lower() == AUTO:
        return AUTO
    if isinstance(value, str):
        raise ValueError(f"smoothing: expected a number >= 0 or {AUTO!r}, got {value!r}")
    return _non_negative("smoothing", value)


def _non_negative(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number >= 0, got {value!r}") from None
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"{name}: must be finite and >= 0, got {value!r}")
    return v


# ----------------------------------------------------------------------
# Well-posedness

def _merge(points: np.ndarray, beliefs: np.ndarray, sigma: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Merge sensors closer than _MERGE * sigma (transitively) into their mean."""
    if len(points) < 2:
        return points, beliefs
    pairs = cKDTree(points).query_pairs(_MERGE * sigma, output_type="ndarray")
    if len(pairs) == 0:
        return points, beliefs
    m = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    n, labels = connected_components(graph, directed=False)
    counts = np.bincount(labels, minlength=n)
    merged = np.stack([np.bincount(labels, points[:, k], n) for k in range(2)], axis=1)
    return merged / counts[:, None], np.bincount(labels, beliefs, n) / counts


def _poly_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """RBFInterpolator's polynomial shift and scale; points (S, M, 2) -> (S, 2), (S, 2)."""
    lo, hi = points.min(axis=1), points.max(axis=1)
    scale = (hi - lo) / 2
    return (hi + lo) / 2, np.where(scale == 0.0, 1.0, scale)


def _tps_posed(points: np.ndarray) -> np.ndarray:
    """Whether tps with a linear term is well posed; points (S, M, 2) -> bool (S,)."""
    s, m, _ = points.shape
    if m < 3:
        return np.zeros(s, dtype=bool)
    shift, scale = _poly_frame(points)
    pmat = np.concatenate([np.ones((s, m, 1)), (points - shift[:, None]) / scale[:, None]], axis=2)
    sv = np.linalg.svd(pmat, compute_uv=False)
    return sv[:, -1] > _COLLINEAR * sv[:, 0]


def _epsilon(kernel: str, sigma: float) -> float:
    if kernel == "imq":
        return 1.0 / sigma
    if kernel == "gaussian":
        return 1.0 / (sigma * math.sqrt(2.0))
    return 1.0  # tps is scale-free given its linear term


# ----------------------------------------------------------------------
# The surface

class Surface:
    """F of Eq. 6 fitted to one set of sensors (a callable).

    Parameters
    ----------
    points : ndarray, shape (M, 2)
        Sensor positions relative to the robot.
    beliefs : ndarray, shape (M,)
        Their beliefs, >= 0.
    kernel : {'imq', 'gaussian', 'tps'}
    sigma : float
        sigma of Table 1 (also the length scale of the merge tolerance).
    smoothing : float or "auto"
        RBFInterpolator smoothing of the normalised problem; 0 interpolates; "auto" chooses it by
        leave-one-out cross-validation.

    Attributes
    ----------
    points, beliefs : ndarray, shapes (M', 2), (M',)
        The data actually fitted, after merging coincident sensors.
    kernel : str
        The kernel actually used ('imq' if 'tps' was not well posed).
    scale : float
        max(beliefs); F is fitted to beliefs / scale and multiplied back.
    smoothing : float
        The smoothing used (the one chosen, with "auto").
    auto : bool
        Whether it was chosen by cross-validation.
    """

    def __init__(self, *, points: ArrayLike, beliefs: ArrayLike, kernel: str, sigma: float,
                 smoothing: float | str = 0.0) -> None:
        p, b = _points_beliefs(points, beliefs)
        kernel = _kernel(kernel)
        sigma = _positive("sigma", sigma)
        smoothing = _smoothing(smoothing)
        p, b = _merge(p, b, sigma)
        if kernel == "tps" and not _tps_posed(p[None])[0]:
            kernel = "imq"
        self.points, self.beliefs, self.kernel = p, b, kernel
        self.scale = float(b.max())
        self.auto = smoothing == AUTO
        if self.auto:
            smoothing = loocv_smoothing(p, b / self.scale, kernel=kernel, sigma=sigma) if self.scale > 0 else 0.0
        self.sigma, self.smoothing = sigma, float(smoothing)
        self._rbf: Optional[RBFInterpolator] = None
        if self.scale > 0:
            self._rbf = RBFInterpolator(p, b / self.scale, kernel=_SCIPY_KERNEL[kernel],
                                        epsilon=_epsilon(kernel, sigma), degree=_DEGREE[kernel],
                                        smoothing=smoothing)

    def __call__(self, x: ArrayLike) -> np.ndarray:
        """F at ``x``, shape (K, 2) -> (K,)."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != 2:
            raise ValueError(f"x: expected shape (K, 2), got {x.shape}")
        if self._rbf is None:
            return np.zeros(len(x))
        return self._rbf(x) * self.scale


def fit_surface(points: ArrayLike, beliefs: ArrayLike, *, kernel: str, sigma: float,
                smoothing: float | str = 0.0) -> Surface:
    """Fit F of Eq. 6 with ``scipy.interpolate.RBFInterpolator``.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        Sensor positions relative to the robot, M >= 1.
    beliefs : array_like, shape (M,)
        Beliefs nu_i >= 0 (any magnitude; the fit is normalised by the max).
    kernel : {'imq', 'gaussian', 'tps'}
        Table 1 kernel; see the module docstring for the scipy mapping and
        the tps fallback.
    sigma : float
        sigma of Table 1, > 0.
    smoothing : float or "auto", optional
        >= 0; 0 interpolates, F(x_i) = nu_i; "auto": chosen by leave-one-out cross-validation
        (:func:`robot_navigator.smoothing.loocv_smoothing`), reported as ``Surface.smoothing``.

    Returns
    -------
    Surface
        Callable mapping ndarray (K, 2) -> ndarray (K,).
    """
    return Surface(points=points, beliefs=beliefs, kernel=kernel, sigma=sigma,
                   smoothing=smoothing)
