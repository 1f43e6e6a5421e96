"""Implicit belief surface and waypoint (§4.2, Eqs. 6-7, Table 1); ML waypoint (§5, Fig. 9).

The robot fits

    F(x) = sum_i w_i phi(||x - x_i||)                                  (Eq. 6)

to the beliefs nu_i of the sensors it hears, at their positions x_i relative
to the robot, and heads for x_W = argmax F over its neighbourhood (Eq. 7): the
disc of ``radius`` around the robot, restricted to free space.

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
  ml_waypoint merges the measured points before perturbing them; the
  perturbed sets are not merged again (Gaussian noise makes coincidence a
  null event).
* ``tps`` with fewer than three points, or with (numerically) collinear
  points, falls back to ``imq`` with the same sigma (in ml_waypoint, decided
  per perturbed set). With one sensor the imq surface peaks at that sensor,
  which is where the robot should go.
* Beliefs are divided by their maximum before the solve and F is scaled back,
  so the solve sees values in [0, 1] whatever the magnitude (beliefs are
  ~1e-30 early in a mission). ``smoothing`` acts on that normalised problem.
  All-zero beliefs give F = 0 everywhere.
* Ties in F are broken towards the candidate nearest the robot, so a flat
  surface keeps the robot where it is.

The ML waypoint solves S perturbed interpolation problems at once with batched
``numpy.linalg.solve`` on kernel matrices built with the same formulas as
``RBFInterpolator`` (verified against it in the tests), and evaluates them on
the grid in sample chunks, so memory stays bounded and nothing loops in Python
over grid points.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import RBFInterpolator
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.stats import gaussian_kde

__all__ = ["KERNELS", "Surface", "Waypoint", "MLWaypoint", "fit_surface", "find_waypoint",
           "ml_waypoint"]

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
# Refinement around the best candidate: two levels of a 9x9 lattice, spans
# grid and grid/4, so the final resolution is grid/16.
_REFINE_SPANS = (1.0, 0.25)
_REFINE_N = 9
# Grid points per axis above which the grid is refused (memory and time).
_MAX_AXIS = 2001
# Elements of a float64 temporary per block in the batched evaluation; 2 MB
# keeps the working set in cache, which measured ~2x faster than large blocks.
_BLOCK = 1 << 18


# ----------------------------------------------------------------------
# Validation

def _points_beliefs(points: ArrayLike, beliefs: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    try:
        p = np.asarray(points, dtype=float)
        b = np.asarray(beliefs, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("points, beliefs: expected arrays of numbers") from None
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
        raise ValueError(f"points: expected shape (M, 2) with M >= 1, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points: must be finite")
    if b.shape != (p.shape[0],):
        raise ValueError(f"beliefs: expected shape ({p.shape[0]},) to match points, got {b.shape}")
    if not np.all(np.isfinite(b)) or np.any(b < 0):
        raise ValueError("beliefs: must be finite and >= 0")
    return p, b


def _kernel(kernel: str) -> str:
    if kernel not in KERNELS:
        raise ValueError(f"kernel: expected one of {KERNELS}, got {kernel!r}")
    return kernel


def _positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number > 0, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name}: must be finite and > 0, got {value!r}")
    return v


def _non_negative(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number >= 0, got {value!r}") from None
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"{name}: must be finite and >= 0, got {value!r}")
    return v


def _free_mask(free: Optional[Callable[[np.ndarray], np.ndarray]], xy: np.ndarray) -> np.ndarray:
    """free(xy) checked, or all True; xy (..., 2) -> bool (...)."""
    flat = xy.reshape(-1, 2)
    if free is None or len(flat) == 0:
        return np.ones(xy.shape[:-1], dtype=bool)
    out = np.asarray(free(flat))
    if out.shape != (flat.shape[0],) or out.dtype != bool:
        raise ValueError(f"free: expected a bool array of shape ({flat.shape[0]},), "
                         f"got {out.dtype} {out.shape}")
    return out.reshape(xy.shape[:-1])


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
    smoothing : float
        RBFInterpolator smoothing of the normalised problem; 0 interpolates.

    Attributes
    ----------
    points, beliefs : ndarray, shapes (M', 2), (M',)
        The data actually fitted, after merging coincident sensors.
    kernel : str
        The kernel actually used ('imq' if 'tps' was not well posed).
    scale : float
        max(beliefs); F is fitted to beliefs / scale and multiplied back.
    """

    def __init__(self, *, points: ArrayLike, beliefs: ArrayLike, kernel: str, sigma: float,
                 smoothing: float = 0.0) -> None:
        p, b = _points_beliefs(points, beliefs)
        kernel = _kernel(kernel)
        sigma = _positive("sigma", sigma)
        smoothing = _non_negative("smoothing", smoothing)
        p, b = _merge(p, b, sigma)
        if kernel == "tps" and not _tps_posed(p[None])[0]:
            kernel = "imq"
        self.points, self.beliefs, self.kernel = p, b, kernel
        self.sigma, self.smoothing = sigma, smoothing
        self.scale = float(b.max())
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
                smoothing: float = 0.0) -> Surface:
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
    smoothing : float, optional
        >= 0; 0 interpolates, F(x_i) = nu_i.

    Returns
    -------
    Surface
        Callable mapping ndarray (K, 2) -> ndarray (K,).
    """
    return Surface(points=points, beliefs=beliefs, kernel=kernel, sigma=sigma,
                   smoothing=smoothing)


# ----------------------------------------------------------------------
# Batched surfaces (ML waypoint)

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


class _One:
    """A Surface seen through the batched interface (S = 1)."""

    def __init__(self, surface: Surface) -> None:
        self.surface = surface

    def at(self, x: np.ndarray) -> np.ndarray:
        return self.surface(x[0])[None]

    def grid_values(self, axis: np.ndarray, valid: np.ndarray) -> np.ndarray:
        gx, gy = np.meshgrid(axis, axis, indexing="ij")
        out = np.full(valid.shape, -np.inf)
        out[valid] = self.surface(np.stack([gx[valid], gy[valid]], axis=1))
        return out[None]


# ----------------------------------------------------------------------
# Search for argmax F (Eq. 7)

@dataclass(frozen=True)
class _Grid:
    axis: np.ndarray  # (P,)
    xy: np.ndarray  # (P*P, 2)
    norms: np.ndarray  # (P*P,) distance from the robot
    valid: np.ndarray  # (P, P) inside the disc and free


def _make_grid(radius: float, grid: float, free) -> _Grid:
    n = int(math.floor(radius / grid + 1e-9))
    if 2 * n + 1 > _MAX_AXIS:
        raise ValueError(f"grid: {grid!r} over radius {radius!r} gives {2 * n + 1} points "
                         f"per axis, at most {_MAX_AXIS}")
    # Anchored at the robot, so staying put is always a candidate.
    axis = np.arange(-n, n + 1) * grid
    gx, gy = np.meshgrid(axis, axis, indexing="ij")
    xy = np.stack([gx.ravel(), gy.ravel()], axis=1)
    norms = np.hypot(xy[:, 0], xy[:, 1])
    valid = norms <= radius
    valid[valid] = _free_mask(free, xy[valid])
    return _Grid(axis=axis, xy=xy, norms=norms, valid=valid.reshape(len(axis), len(axis)))


def _pick(values: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """Index of the max of values (S, K) per row; ties: smallest norms (K,) or (S, K), first."""
    top = values.max(axis=1, keepdims=True)
    return np.where(values == top, norms, np.inf).argmin(axis=1)


def _search(ev, sensors: np.ndarray, grid: _Grid, *, radius: float, spacing: float, free
            ) -> tuple[np.ndarray, np.ndarray]:
    """argmax of each of S surfaces over grid, sensor positions and a local refinement.

    ev : _Batch, _One or _Zero; sensors (S, M, 2) -> (xy (S, 2), value (S,)).
    """
    s = sensors.shape[0]
    rows = np.arange(s)
    vals = ev.grid_values(grid.axis, grid.valid).reshape(s, -1)
    i = _pick(vals, grid.norms)
    best_xy, best_v = grid.xy[i], vals[rows, i]

    def offer(cand: np.ndarray) -> None:
        # cand (S, K, 2): the candidates that are in the disc and free compete with the best so far.
        nonlocal best_xy, best_v
        ok = np.hypot(cand[..., 0], cand[..., 1]) <= radius
        ok[ok] = _free_mask(free, cand[ok])
        v = np.where(ok, ev.at(cand), -np.inf)
        allv = np.concatenate([best_v[:, None], v], axis=1)
        allxy = np.concatenate([best_xy[:, None], cand], axis=1)
        j = _pick(allv, np.hypot(allxy[..., 0], allxy[..., 1]))
        best_xy, best_v = allxy[rows, j], allv[rows, j]

    # The sensors themselves, so a grid coarser than the surface's structure still sees the data.
    offer(sensors)
    ticks = np.linspace(-1.0, 1.0, _REFINE_N)
    lattice = np.stack(np.meshgrid(ticks, ticks, indexing="ij"), axis=-1).reshape(-1, 2)
    for span in _REFINE_SPANS:
        offer(best_xy[:, None, :] + span * spacing * lattice[None])
    if not np.all(np.isfinite(best_v)):
        raise ValueError("free: no free point within radius")
    return best_xy, best_v


# ----------------------------------------------------------------------
# Public waypoints

@dataclass(frozen=True)
class Waypoint:
    """argmax of F (Eq. 7).

    Attributes
    ----------
    xy : ndarray, shape (2,)
        Relative to the robot (same frame as the points).
    belief : float
        F there (nu_W of Eq. 7).
    """

    xy: np.ndarray
    belief: float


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
    """

    xy: np.ndarray
    belief: float
    samples: np.ndarray


def _search_args(radius: float, grid: float) -> tuple[float, float]:
    return _positive("radius", radius), _positive("grid", grid)


def find_waypoint(points: ArrayLike, beliefs: ArrayLike, *, kernel: str, sigma: float,
                  smoothing: float = 0.0, radius: float, grid: float,
                  free: Optional[Callable[[np.ndarray], np.ndarray]] = None) -> Waypoint:
    """argmax of F over the free part of the disc of ``radius`` around the robot (Eq. 7).

    Candidates are the square grid of spacing ``grid`` anchored at the origin
    and clipped to the disc, plus the sensor positions; the best is refined on
    two 9x9 lattices (spans ``grid`` and ``grid/4``, final step ``grid/16``).
    Every candidate must be in the disc and free.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        Sensor positions relative to the robot.
    beliefs : array_like, shape (M,)
    kernel, sigma, smoothing
        As in :func:`fit_surface`.
    radius : float
        Neighbourhood radius (> 0).
    grid : float
        Grid spacing (> 0).
    free : callable, optional
        ``free(xy (K, 2)) -> bool (K,)``, True where the robot may be
        (inside the area, outside obstacles), in relative coordinates.

    Returns
    -------
    Waypoint

    Raises
    ------
    ValueError
        On invalid input, or "free: no free point within radius".
    """
    surface = fit_surface(points, beliefs, kernel=kernel, sigma=sigma, smoothing=smoothing)
    radius, grid = _search_args(radius, grid)
    g = _make_grid(radius, grid, free)
    xy, v = _search(_One(surface), surface.points[None], g, radius=radius, spacing=grid, free=free)
    return Waypoint(xy=xy[0].copy(), belief=float(v[0]))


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
                rng: np.random.Generator, kernel: str, sigma: float, smoothing: float = 0.0,
                radius: float, grid: float,
                free: Optional[Callable[[np.ndarray], np.ndarray]] = None) -> MLWaypoint:
    """Maximum-likely waypoint under Gaussian localisation noise (§5, Fig. 9).

    Draws ``samples`` position sets ``points + N(0, noise^2 I)`` (the measured
    points are the mean), finds each set's waypoint exactly as
    :func:`find_waypoint` does, and returns the densest waypoint under
    ``scipy.stats.gaussian_kde`` (evaluated at the sampled waypoints; a 1-D
    KDE along the line if they are collinear, the point itself if they all
    coincide). Coincident measured sensors are merged before perturbing, as
    in :func:`fit_surface`. With tps, the kernel falls back to imq per
    position set that is not well posed.

    Parameters
    ----------
    points, beliefs, kernel, sigma, smoothing, radius, grid, free
        As in :func:`find_waypoint`.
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
    return MLWaypoint(xy=mode, belief=float(surface(mode[None])[0]), samples=waypoints)


class _Zero:
    """F = 0 for S sets (all beliefs zero)."""

    def __init__(self, s: int) -> None:
        self.s = s

    def at(self, x: np.ndarray) -> np.ndarray:
        return np.zeros(x.shape[:2])

    def grid_values(self, axis: np.ndarray, valid: np.ndarray) -> np.ndarray:
        return np.where(valid, 0.0, -np.inf)[None].repeat(self.s, axis=0)


# ----------------------------------------------------------------------

def _bench() -> None:
    """Time ml_waypoint on §5-like inputs: ``python -m robot_navigator.surface``.

    Prints the best of 3 wall and CPU (process) times; CPU time is the fairer
    number on a shared machine.
    """
    rng = np.random.default_rng(0)
    for kernel in KERNELS:
        for m in (15, 30):
            r = 150 * np.sqrt(rng.random(m))
            a = rng.random(m) * 2 * np.pi
            pts = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
            bel = np.exp(-np.hypot(pts[:, 0] - 300, pts[:, 1] - 100) / 100) * 1e-20
            wall = cpu = math.inf
            for _ in range(3):
                t0, c0 = time.perf_counter(), time.process_time()
                ml_waypoint(pts, bel, noise=10.0, samples=1000, rng=np.random.default_rng(1),
                            kernel=kernel, sigma=50.0, radius=150.0, grid=5.0)
                wall = min(wall, time.perf_counter() - t0)
                cpu = min(cpu, time.process_time() - c0)
            t0 = time.perf_counter()
            find_waypoint(pts, bel, kernel=kernel, sigma=50.0, radius=150.0, grid=5.0)
            single = time.perf_counter() - t0
            print(f"{kernel:8s} M={m:2d}  ml_waypoint(samples=1000) wall {wall:.3f} s "
                  f"cpu {cpu:.3f} s   find_waypoint {single * 1e3:.1f} ms")


if __name__ == "__main__":
    _bench()
