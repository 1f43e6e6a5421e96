"""Waypoint: the maximum of the implicit surface around the robot (§4.2, Eq. 7).

The robot heads for x_W = argmax F over its neighbourhood (Eq. 7): the disc
of ``radius`` around the robot, restricted to free space, where F is the
surface of Eq. 6 (:mod:`robot_navigator.surface`) fitted to the sensors it
hears.

Ties in F are broken towards the candidate nearest the robot, so a flat
surface keeps the robot where it is.

The search takes S surfaces at once through an evaluator with ``at(x (S, K, 2))
-> (S, K)`` and ``grid_values(axis (P,), valid (P, P)) -> (S, P, P)``: one
fitted :class:`~robot_navigator.surface.Surface` here, the batched perturbed
fits of :mod:`robot_navigator.ml_waypoint` there, so both find a waypoint with
the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from numpy.typing import ArrayLike

from robot_navigator.surface import Surface, _positive, fit_surface

__all__ = ["Waypoint", "find_waypoint"]

# Refinement around the best candidate: two levels of a 9x9 lattice, spans
# grid and grid/4, so the final resolution is grid/16.
_REFINE_SPANS = (1.0, 0.25)
_REFINE_N = 9
# Grid points per axis above which the grid is refused (memory and time).
_MAX_AXIS = 2001


# ----------------------------------------------------------------------
# Validation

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
# Search for argmax F (Eq. 7)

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

    ev : _One, or ml_waypoint's _Batch or _Zero; sensors (S, M, 2) -> (xy (S, 2), value (S,)).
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
# Public waypoint

@dataclass(frozen=True)
class Waypoint:
    """argmax of F (Eq. 7).

    Attributes
    ----------
    xy : ndarray, shape (2,)
        Relative to the robot (same frame as the points).
    belief : float
        F there (nu_W of Eq. 7).
    smoothing : float
        The surface's smoothing (the one chosen, with ``smoothing="auto"``).
    """

    xy: np.ndarray
    belief: float
    smoothing: float = 0.0


def _search_args(radius: float, grid: float) -> tuple[float, float]:
    return _positive("radius", radius), _positive("grid", grid)


def find_waypoint(points: ArrayLike, beliefs: ArrayLike, *, kernel: str, sigma: float,
                  smoothing: float | str = 0.0, radius: float, grid: float,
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
        As in :func:`~robot_navigator.surface.fit_surface`.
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
    return Waypoint(xy=xy[0].copy(), belief=float(v[0]), smoothing=surface.smoothing)
