"""The RBF smoothing of the belief surface, chosen from the heard data alone (``rbf_smoothing: auto``).

An interpolating surface (smoothing 0, the paper's) must pass through every heard belief; in a dense swarm
the robot hears hundreds of sensors, many close together with different beliefs, and F oscillates between
them (docs/RESULTS.md, "How dense may the swarm be, and which rbf_smoothing?"). A ridge ``lam`` on the kernel matrix
(``RBFInterpolator(smoothing=lam)``) removes that, but the right amount depends on what is heard. Here it is
chosen at each decision by leave-one-out cross-validation (LOOCV): the ``lam`` whose fit, refitted without
sensor k, best predicts sensor k's belief, summed over k.

Rippa's closed form (S. Rippa, "An algorithm for selecting a good value for the parameter c in radial
basis function interpolation", Adv. Comput. Math. 11, 1999) gives all M leave-one-out errors of one fit
without refitting: with ``B c = f``,

    e_k = f_k - s^(k)(x_k) = c_k / (B^-1)_kk.

The derivation needs only B symmetric and invertible, so it holds for the smoothed matrix B = A + lam I
(the ridge is not part of the prediction at a left-out point, and it is off the diagonal of no other row),
and, with a polynomial term, for the saddle-point matrix [[A + lam I, P], [P^T, 0]] with k in its first
block. That block of the inverse is ``Z (Z^T B Z)^-1 Z^T`` for an orthonormal basis Z of the null space
of P^T (Z = I without a polynomial), and ``Z^T B Z = Z^T A Z + lam I``. One eigendecomposition
``Z^T A Z = U diag(s) U^T`` therefore serves every candidate: with W = Z U and g = W^T f,

    c(lam) = W (g / (s + lam)),    (B^-1)_kk(lam) = sum_j W_kj^2 / (s_j + lam),

O(M^2) per candidate after one O(M^3) factorisation. The cost is the mean of e_k^2 over k. It is
minimised over a log grid of ``lam`` relative to the largest eigenvalue s_max (:data:`RELATIVE_GRID`, so
the grid means the same for every kernel and number of points: imq's s_max grows with M, tps's kernel
with the squared distances), then refined by a bounded scalar minimiser in log10 lam between the grid
neighbours of the best grid value.

``RBFInterpolator`` does not expose its kernel matrix, so :func:`kernel_matrix` builds it with scipy's
formulas (coordinates scaled by epsilon; imq 1/sqrt(1 + r^2), gaussian exp(-r^2), tps r^2 log r) and its
polynomial with scipy's shifted and scaled [1, x, y]; the tests check the closed form against refitting
``RBFInterpolator`` without each point.

Everything acts on the normalised problem of :mod:`robot_navigator.surface` (beliefs divided by their
maximum), so the chosen ``lam`` is on the scale of ``rbf_smoothing``. Nothing here imports rclpy.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize_scalar
from scipy.spatial.distance import cdist

from robot_navigator.checks import one_of, points_and_values

__all__ = ["AUTO", "AUTO_PARAMETER", "RELATIVE_GRID", "kernel_matrix", "loo_residuals", "loocv_cost", "loocv_smoothing"]

#: The value of ``rbf_smoothing`` (and of ``smoothing`` in the surface functions) that asks for LOOCV.
AUTO = "auto"
#: The same as a ROS parameter, which has one type (a double): ``-p rbf_smoothing:=-1.0``.
AUTO_PARAMETER = -1.0
#: Candidate smoothings as fractions of s_max, 4 per decade: 1e-12 (interpolation, for every purpose) to 1
#: (a ridge as large as the kernel's largest eigenvalue: a surface far flatter than the data).
RELATIVE_GRID = np.logspace(-12.0, 0.0, 49)

_EPSILON_OF = {"imq": lambda sigma: 1.0 / sigma, "gaussian": lambda sigma: 1.0 / (sigma * math.sqrt(2.0)),
               "tps": lambda sigma: 1.0}
# Fewer free coefficients than this (M, less 3 for tps's linear part) leave nothing to cross-validate.
_MIN_FREE = 2
# The refinement stops at this width in log10 lam (a factor of 1.02).
_XATOL = 0.01


def _kernel_name(kernel: str) -> str:
    return one_of("kernel", kernel, tuple(_EPSILON_OF))


def kernel_matrix(points: ArrayLike, *, kernel: str, sigma: float) -> np.ndarray:
    """RBFInterpolator's kernel matrix of ``points`` (no smoothing, no polynomial).

    Parameters
    ----------
    points : array_like, shape (M, 2)
    kernel : {'imq', 'gaussian', 'tps'}
    sigma : float
        sigma of Table 1 (:mod:`robot_navigator.surface` maps it to scipy's epsilon).

    Returns
    -------
    ndarray, shape (M, M)
    """
    kernel = _kernel_name(kernel)
    p = np.asarray(points, dtype=float) * _EPSILON_OF[kernel](float(sigma))
    r = cdist(p, p)
    if kernel == "imq":
        return 1.0 / np.sqrt(r * r + 1.0)
    if kernel == "gaussian":
        return np.exp(-r * r)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(r == 0.0, 0.0, r * r * np.log(r))


def _null_basis(points: np.ndarray, kernel: str) -> np.ndarray | None:
    """Orthonormal basis (M, M - 3) of the null space of P^T, P = scipy's [1, x^, y^] (tps); None otherwise."""
    if kernel != "tps":
        return None
    lo, hi = points.min(axis=0), points.max(axis=0)
    scale = np.where(hi == lo, 1.0, (hi - lo) / 2)
    pmat = np.column_stack([np.ones(len(points)), (points - (hi + lo) / 2) / scale])
    q, _ = np.linalg.qr(pmat, mode="complete")
    return q[:, 3:]


class _Spectrum:
    """Z^T A Z = U diag(s) U^T of one point set, with W = Z U and g = W^T f: the LOO errors for any lam."""

    def __init__(self, points: np.ndarray, values: np.ndarray, *, kernel: str, sigma: float) -> None:
        a = kernel_matrix(points, kernel=kernel, sigma=sigma)
        z = _null_basis(points, kernel)
        if z is not None:
            a = z.T @ a @ z
        s, u = np.linalg.eigh(a)
        # A (or Z^T A Z for tps) is positive definite; negative eigenvalues are round-off of tiny ones.
        self.s = np.maximum(s, 0.0)
        self.w = u if z is None else z @ u
        self.w2 = self.w * self.w
        self.g = self.w.T @ values

    def residuals(self, lam: np.ndarray) -> np.ndarray:
        """e_k for each lam (L,) -> (L, M)."""
        inv = 1.0 / (self.s[:, None] + lam[None, :])  # (M', L)
        coef = self.w @ (self.g[:, None] * inv)  # (M, L)
        diag = self.w2 @ inv  # (M, L)
        return (coef / diag).T


def _smoothings(name: str, smoothing: ArrayLike) -> np.ndarray:
    try:
        lam = np.atleast_1d(np.asarray(smoothing, dtype=float))
    except (TypeError, ValueError):
        lam = np.array([np.nan])
    if lam.ndim != 1 or not np.all(np.isfinite(lam)) or np.any(lam <= 0):
        raise ValueError(f"{name}: expected finite values > 0, got {smoothing!r}")
    return lam


def loo_residuals(points: ArrayLike, values: ArrayLike, *, kernel: str, sigma: float,
                  smoothing: ArrayLike) -> np.ndarray:
    """Rippa's leave-one-out errors e_k = f_k - s^(k)(x_k), for each of L smoothings.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        Distinct points (:mod:`robot_navigator.surface` merges coincident sensors first).
    values : array_like, shape (M,)
    kernel : {'imq', 'gaussian', 'tps'}
        tps needs M >= 4 points not on one line.
    sigma : float
    smoothing : array_like, shape (L,)
        Each > 0.

    Returns
    -------
    ndarray, shape (L, M)
        ``out[l, k]``: value k minus the fit with ``smoothing[l]`` to the other M - 1 points, at point k.
    """
    p, f = points_and_values(points, values)
    kernel = _kernel_name(kernel)
    lam = _smoothings("smoothing", smoothing)
    if len(p) - (3 if kernel == "tps" else 0) < 1:
        raise ValueError(f"points: {len(p)} points leave no free coefficient for kernel {kernel!r}")
    return _Spectrum(p, f, kernel=kernel, sigma=sigma).residuals(lam)


def loocv_cost(points: ArrayLike, values: ArrayLike, *, kernel: str, sigma: float,
               smoothing: ArrayLike) -> np.ndarray:
    """Mean squared leave-one-out error for each smoothing: (L,) -> (L,). Arguments as :func:`loo_residuals`."""
    return np.mean(loo_residuals(points, values, kernel=kernel, sigma=sigma, smoothing=smoothing) ** 2, axis=1)


def loocv_smoothing(points: ArrayLike, values: ArrayLike, *, kernel: str, sigma: float,
                    grid: ArrayLike = RELATIVE_GRID) -> float:
    """The smoothing of least leave-one-out cost: the best of ``grid``, refined between its neighbours.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        Distinct points.
    values : array_like, shape (M,)
    kernel : {'imq', 'gaussian', 'tps'}
    sigma : float
    grid : array_like, shape (L,), optional
        Increasing candidates > 0 as fractions of s_max, the largest eigenvalue of the kernel matrix
        (projected on the null space of the polynomial with tps); default :data:`RELATIVE_GRID`.

    Returns
    -------
    float
        0.0 when there is nothing to cross-validate (fewer than 2 free coefficients: M < 2, or M < 5
        with tps); otherwise a value in [grid[0], grid[-1]] * s_max. Ties go to the smallest smoothing.
    """
    p, f = points_and_values(points, values)
    kernel = _kernel_name(kernel)
    rel = _smoothings("grid", grid)
    if np.any(np.diff(rel) <= 0):
        raise ValueError("grid: expected increasing values")
    if len(p) - (3 if kernel == "tps" else 0) < _MIN_FREE:
        return 0.0
    spectrum = _Spectrum(p, f, kernel=kernel, sigma=sigma)
    if not spectrum.s[-1] > 0:
        return 0.0
    lam = rel * float(spectrum.s[-1])
    cost = np.mean(spectrum.residuals(lam) ** 2, axis=1)
    i = int(np.argmin(cost))
    if len(lam) < 3:
        return float(lam[i])
    lo, hi = math.log10(lam[max(i - 1, 0)]), math.log10(lam[min(i + 1, len(lam) - 1)])
    found = minimize_scalar(lambda t: float(np.mean(spectrum.residuals(np.array([10.0 ** t])) ** 2)),
                            bounds=(lo, hi), method="bounded", options={"xatol": _XATOL})
    # The minimiser may stop on a worse point of a flat or bumpy cost; keep the grid's best then.
    if found.success and found.fun < cost[i]:
        return float(10.0 ** found.x)
    return float(lam[i])
