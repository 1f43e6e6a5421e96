"""Maximum-likely waypoint under localisation noise (§5, Fig. 9).

Sensor positions reach the robot with Gaussian error, so it draws S position
sets around the measured ones, finds each set's waypoint (Eq. 7) exactly as
:func:`robot_navigator.waypoint.find_waypoint` does, and heads for the
densest of those waypoints.

The well-posedness rules of :mod:`robot_navigator.surface` apply, with two
points specific to the perturbed sets:

* The measured points are merged before they are perturbed; the perturbed
  sets are not merged again (Gaussian noise makes coincidence a null event).
* The ``tps`` fallback to ``imq`` is decided per perturbed set.

The ML waypoint solves S perturbed interpolation problems at once with batched
``numpy.linalg.solve`` on kernel matrices built with the same formulas as
``RBFInterpolator`` (verified against it in the tests), and evaluates them on
the grid in sample chunks, so memory stays bounded and nothing loops in Python
over grid points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import gaussian_kde

from robot_navigator.surface import _epsilon, _non_negative, _poly_frame, _tps_posed, fit_surface
from robot_navigator.waypoint import _make_grid, _search, _search_args

__all__ = ["MLWaypoint", "ml_waypoint"]

# Elements of a float64 temporary per block in the batched evaluation; 2 MB
# keeps the working set in cache, which measured ~2x faster than large blocks.
_BLOCK = 1 << 18


@dataclass(frozen=True)
class MLWaypoint:
    """Mode of the waypoint distribution under localisation noise (§5, Fig. 9).

    Attributes
    ----------
    xy : ndarray, shape (2,)
        The densest of the sampled waypoints (gaussian_kde).
    belief : float
        F of the unperturbed fit at xy.
    samples : ndarray, shape (S, 2)
        The waypoint of each perturbed position set.
    smoothing : float
        The smoothing of every fit (with ``smoothing="auto"``, the one chosen for the unperturbed fit).
    """

    xy: np.ndarray
    belief: float
    samples: np.ndarray
    smoothing: float = 0.0


# ----------------------------------------------------------------------
# Batched surfaces

class _Batch:
    """S surfaces of one kernel with their own centres and shared normalised data.

    Built with RBFInterpolator's formulas: coordinates scaled by epsilon
    before distances; imq 1/sqrt(1+r^2), gaussian exp(-r^2), tps r^2 log r;
    tps adds [1, x^, y^] in RBFInterpolator's shifted and scaled frame.
    """

    def __init__(self, *, centres: np.ndarray, values: np.ndarray, kernel: str, sigma: float,
                 smoothing: float) -> None:
        s, m, _ = centres.shape
        self.kernel = kernel
        self.eps = _epsilon(kernel, sigma)
        self.ce = centres * self.eps
        sq = (self.ce[:, :, None, 0] - self.ce[:, None, :, 0]) ** 2
        sq += (self.ce[:, :, None, 1] - self.ce[:, None, :, 1]) ** 2
        phi = self._phi(sq)
        idx = np.arange(m)
        phi[:, idx, idx] += smoothing
        rhs = np.broadcast_to(values, (s, m))
        if kernel == "tps":
            self.shift, self.pscale = _poly_frame(centres)
            pmat = np.concatenate([np.ones((s, m, 1)),
                                   (centres - self.shift[:, None]) / self.pscale[:, None]], axis=2)
            lhs = np.zeros((s, m + 3, m + 3))
            lhs[:, :m, :m] = phi
            lhs[:, :m, m:] = pmat
            lhs[:, m:, :m] = pmat.transpose(0, 2, 1)
            rhs = np.concatenate([rhs, np.zeros((s, 3))], axis=1)
            coef = np.linalg.solve(lhs, rhs[..., None])[..., 0]
            self.w, self.c = coef[:, :m], coef[:, m:]
        else:
            self.w = np.linalg.solve(phi, rhs[..., None])[..., 0]
            self.c = None

    def _phi(self, sq: np.ndarray, *, plus_one: bool = False) -> np.ndarray:
        """Kernel of the squared scaled distance, in place (imq: sq may already hold 1 + r^2)."""
        if self.kernel == "imq":
            if not plus_one:
                sq += 1.0
            np.sqrt(sq, out=sq)
            return np.reciprocal(sq, out=sq)
        if self.kernel == "gaussian":
            np.negative(sq, out=sq)
            return np.exp(sq, out=sq)
        # r^2 log r = sq log(sq) / 2; sq == 0 gives 0 * log(tiny) = 0, as scipy's r == 0 case.
        out = np.maximum(sq, 1e-300)
        np.log(out, out=out)
        out *= sq
        out *= 0.5
        return out

    def _poly(self, x: np.ndarray, rows: slice) -> np.ndarray:
        """Linear part at x (s, K, 2) for samples ``rows`` -> (s, K)."""
        xh = (x - self.shift[rows, None]) / self.pscale[rows, None]
        c = self.c[rows]
        return c[:, None, 0] + c[:, None, 1] * xh[..., 0] + c[:, None, 2] * xh[..., 1]

    def at(self, x: np.ndarray) -> np.ndarray:
        """Normalised F of every sample at its own points x (S, K, 2) -> (S, K)."""
        s, k, _ = x.shape
        m = self.ce.shape[1]
        out = np.empty((s, k))
        step = max(1, _BLOCK // max(1, k * m))
        for i in range(0, s, step):
            rows = slice(i, i + step)
            xe = x[rows] * self.eps
            ce = self.ce[rows]
            sq = (xe[:, :, None, 0] - ce[:, None, :, 0]) ** 2
            sq += (xe[:, :, None, 1] - ce[:, None, :, 1]) ** 2
            out[rows] = (self._phi(sq) @ self.w[rows, :, None])[..., 0]
            if self.c is not None:
                out[rows] += self._poly(x[rows], rows)
        return out

    def on_grid(self, axis: np.ndarray) -> np.ndarray:
        """Normalised F on the square grid axis x axis: (P,) -> (S, P, P).

        ``out[s, i, j]`` is sample s at (axis[i], axis[j]).
        """
        s, m, _ = self.ce.shape
        p = len(axis)
        ae = axis * self.eps
        out = np.empty((s, p, p))
        if self.kernel == "gaussian":
            # exp(-(dx^2 + dy^2)) = exp(-dx^2) exp(-dy^2): the grid sum is one matmul per sample.
            step = max(1, _BLOCK // (p * m))
            for i in range(0, s, step):
                rows = slice(i, i + step)
                ce = self.ce[rows]
                gx = np.exp(-(ae[None, :, None] - ce[:, None, :, 0]) ** 2) * self.w[rows, None, :]
                gy = np.exp(-(ae[None, :, None] - ce[:, None, :, 1]) ** 2)
                out[rows] = gx @ gy.transpose(0, 2, 1)
            return out
        # imq, tps: squared distance dx^2 + dy^2 broadcast over (rows, P, M) blocks of one sample.
        block = max(1, _BLOCK // (p * m))
        imq = self.kernel == "imq"

        for k in range(s):
            dx = (ae[:, None] - self.ce[k, None, :, 0]) ** 2
            if imq:
                dx += 1.0
            dy = (ae[:, None] - self.ce[k, None, :, 1]) ** 2
            w = self.w[k]
            for i in range(0, p, block):
                sq = dx[i:i + block, None, :] + dy[None, :, :]
                out[k, i:i + block] = self._phi(sq, plus_one=imq) @ w
        if self.c is not None:
            # The linear part of _poly on the grid from per-axis terms, (S, P, 1) + (S, 1, P): the same
            # operations per point, in the same order, without S x P^2 x 2 coordinate arrays.
            xh = (axis[None, :] - self.shift[:, None, 0]) / self.pscale[:, None, 0]
            yh = (axis[None, :] - self.shift[:, None, 1]) / self.pscale[:, None, 1]
            c = self.c
            out += (c[:, None, None, 0] + c[:, None, None, 1] * xh[:, :, None]) + c[:, None, None, 2] * yh[:, None, :]
        return out

    def grid_values(self, axis: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """on_grid with -inf where not ``valid`` (P, P)."""
        out = self.on_grid(axis)
        out[:, ~valid] = -np.inf
        return out


class _Zero:
    """F = 0 for S sets (all beliefs zero)."""

    def __init__(self, s: int) -> None:
        self.s = s

    def at(self, x: np.ndarray) -> np.ndarray:
        return np.zeros(x.shape[:2])

    def grid_values(self, axis: np.ndarray, valid: np.ndarray) -> np.ndarray:
        return np.where(valid, 0.0, -np.inf)[None].repeat(self.s, axis=0)


# ----------------------------------------------------------------------
# The ML waypoint

def _kde_mode(w: np.ndarray) -> np.ndarray:
    """The densest of the points w (S, 2) under gaussian_kde."""
    if len(w) == 1 or np.all(w == w[0]):
        return w[0].copy()
    try:
        density = gaussian_kde(w.T)(w.T)
    except np.linalg.LinAlgError:
        # All waypoints on one line (singular 2-D covariance): use the density along the line.
        c = w - w.mean(axis=0)
        t = c @ np.linalg.svd(c, full_matrices=False)[2][0]
        density = gaussian_kde(t)(t)
    return w[int(np.argmax(density))].copy()


def ml_waypoint(points: ArrayLike, beliefs: ArrayLike, *, noise: float, samples: int,
                rng: np.random.Generator, kernel: str, sigma: float, smoothing: float | str = 0.0,
                radius: float, grid: float,
                free: Optional[Callable[[np.ndarray], np.ndarray]] = None) -> MLWaypoint:
    """Maximum-likely waypoint under Gaussian localisation noise (§5, Fig. 9).

    Draws ``samples`` position sets ``points + N(0, noise^2 I)`` (the measured
    points are the mean), finds each set's waypoint exactly as
    :func:`~robot_navigator.waypoint.find_waypoint` does, and returns the
    densest waypoint under ``scipy.stats.gaussian_kde`` (evaluated at the
    sampled waypoints; a 1-D KDE along the line if they are collinear, the
    point itself if they all coincide). Coincident measured sensors are merged
    before perturbing, as in :func:`~robot_navigator.surface.fit_surface`.
    With tps, the kernel falls back to imq per position set that is not well
    posed.

    Parameters
    ----------
    points, beliefs, kernel, sigma, smoothing, radius, grid, free
        As in :func:`~robot_navigator.waypoint.find_waypoint`.
    noise : float
        Standard deviation per axis of the position error, >= 0.
    samples : int
        Number of position sets S, >= 1.
    rng : numpy.random.Generator
        Source of the perturbations.

    Returns
    -------
    MLWaypoint
        ``belief`` is F of the unperturbed fit at ``xy``.
    """
    surface = fit_surface(points, beliefs, kernel=kernel, sigma=sigma, smoothing=smoothing)
    noise = _non_negative("noise", noise)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples: expected an int >= 1, got {samples!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    radius, grid = _search_args(radius, grid)
    g = _make_grid(radius, grid, free)

    p0 = surface.points
    sets = p0[None] + rng.normal(0.0, 1.0, size=(samples, *p0.shape)) * noise
    waypoints = np.empty((samples, 2))
    if surface.scale == 0:
        # F = 0 for every set: the waypoint depends on the sensor positions only through ties.
        kernels = np.array(["zero"] * samples)
    elif kernel == "tps":
        kernels = np.where(_tps_posed(sets), "tps", "imq")
    else:
        kernels = np.full(samples, surface.kernel)
    values = surface.beliefs / surface.scale if surface.scale > 0 else None
    chunk = max(1, (1 << 20) // (len(g.axis) ** 2))
    for name in dict.fromkeys(kernels.tolist()):
        idx = np.flatnonzero(kernels == name)
        for i in range(0, len(idx), chunk):
            sel = idx[i:i + chunk]
            if name == "zero":
                ev = _Zero(len(sel))
            else:
                ev = _Batch(centres=sets[sel], values=values, kernel=name, sigma=surface.sigma,
                            smoothing=surface.smoothing)
            waypoints[sel], _ = _search(ev, sets[sel], g, radius=radius, spacing=grid, free=free)
    mode = _kde_mode(waypoints)
    return MLWaypoint(xy=mode, belief=float(surface(mode[None])[0]), samples=waypoints,
                      smoothing=surface.smoothing)
