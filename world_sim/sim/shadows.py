"""Radio and sensing shadows: what the scenario's obstacle discs do to links, detection and the walk.

With ``obstacles_block_radio`` the obstacle discs are opaque: a straight segment between two points that
passes through the interior of a disc carries no radio and no detection, and a sensor's random walk is
kept out of every disc by reflecting the step at the circle it would enter. The world
(:mod:`world_sim.sim.world`) and the robot's ranging (:mod:`world_sim.sim.ranging`) only call the
functions here, so every driver of a mission gets its shadows from this one module.

Conventions. A segment is *blocked* by a disc when its closest point to the centre lies strictly inside
the circle (a segment that only touches the circle passes). A point is *inside* a disc when it lies in
the closed disc, so a sensor kept "outside" is strictly outside every circle.

Every function is vectorised over points or segments (numpy broadcasting against the K discs) and pure;
nothing here imports rclpy.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["as_discs", "segments_blocked", "inside_discs", "reflect_off_discs", "place_outside", "NO_DISCS"]

#: No discs, shape (0, 3): what the world holds when shadows are off.
NO_DISCS = np.zeros((0, 3))
NO_DISCS.flags.writeable = False

#: Segments per block of the (M, K) broadcasts, so memory stays bounded at large N.
_BLOCK = 8192


def as_discs(obstacles: Any) -> np.ndarray:
    """Obstacles ``((x, y, r), ...)`` as a float array of shape (K, 3), K >= 0.

    Raises
    ------
    ValueError
        If the rows are not (x, y, r) with finite values and r > 0.
    """
    discs = np.asarray(obstacles, dtype=float).reshape(-1, 3) if len(obstacles) else NO_DISCS
    if discs.size and (not np.isfinite(discs).all() or (discs[:, 2] <= 0).any()):
        raise ValueError(f"obstacles: expected finite rows (x, y, r) with r > 0, got {discs.tolist()}")
    return discs


def _points(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name}: expected shape (M, 2), got {arr.shape}")
    return arr


def _check_discs(discs: Any) -> np.ndarray:
    arr = np.asarray(discs, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"discs: expected shape (K, 3), got {arr.shape}")
    return arr


def segments_blocked(a: np.ndarray, b: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Whether each segment a_i-b_i passes through the interior of some disc.

    Parameters
    ----------
    a, b : ndarray, shape (M, 2)
        The segments' ends.
    discs : ndarray, shape (K, 3)
        Rows (x, y, r).

    Returns
    -------
    ndarray of bool, shape (M,)
    """
    a, b = _points("a", a), _points("b", b)
    discs = _check_discs(discs)
    if a.shape != b.shape:
        raise ValueError(f"b: expected the shape of a, {a.shape}, got {b.shape}")
    out = np.zeros(a.shape[0], dtype=bool)
    if not discs.size or not a.size:
        return out
    cx, cy, r2 = discs[None, :, 0], discs[None, :, 1], (discs[:, 2] ** 2)[None, :]
    # x and y apart, (m, K) each: a sum over an axis of length 2 costs numpy more than the arithmetic.
    for lo in range(0, a.shape[0], _BLOCK):
        ax, ay = a[lo:lo + _BLOCK, 0:1], a[lo:lo + _BLOCK, 1:2]   # (m, 1)
        dx, dy = b[lo:lo + _BLOCK, 0:1] - ax, b[lo:lo + _BLOCK, 1:2] - ay
        fx, fy = cx - ax, cy - ay                                 # (m, K)
        dd = dx * dx + dy * dy
        # The closest point's parameter along the segment; a degenerate segment is its point.
        t = np.clip((fx * dx + fy * dy) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        gx, gy = fx - t * dx, fy - t * dy
        out[lo:lo + _BLOCK] = (gx * gx + gy * gy < r2).any(axis=1)
    return out


def inside_discs(points: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Whether each point lies in some closed disc.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
    discs : ndarray, shape (K, 3)

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    points, discs = _points("points", points), _check_discs(discs)
    if not discs.size or not points.size:
        return np.zeros(points.shape[0], dtype=bool)
    ox, oy = points[:, 0:1] - discs[None, :, 0], points[:, 1:2] - discs[None, :, 1]
    return (ox * ox + oy * oy <= (discs[:, 2] ** 2)[None, :]).any(axis=1)


def _first_entry(a: np.ndarray, b: np.ndarray, discs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where each move a -> b first enters a circle: its parameter t in [0, 1] (inf: never) and the disc.

    Only moves heading into a circle count (d . (a - c) < 0): a point on a circle moving away from it,
    where a reflection leaves it, does not re-enter that disc, whatever the rounding of its distance.
    """
    dx, dy = b[:, 0:1] - a[:, 0:1], b[:, 1:2] - a[:, 1:2]                       # (M, 1)
    fx, fy = a[:, 0:1] - discs[None, :, 0], a[:, 1:2] - discs[None, :, 1]       # (M, K)
    qa = dx * dx + dy * dy
    qb = dx * fx + dy * fy
    qc = (fx * fx + fy * fy) - (discs[:, 2] ** 2)[None, :]
    disc = qb * qb - qa * qc
    heading_in = (qb < 0) & (disc >= 0) & (qa > 0)
    t = np.where(heading_in, (-qb - np.sqrt(np.where(heading_in, disc, 0.0))) / np.where(qa > 0, qa, 1.0),
                 np.inf)
    t = np.where((t >= 0) & (t <= 1), t, np.inf)
    k = np.argmin(t, axis=1)
    return t[np.arange(a.shape[0]), k], k


def reflect_off_discs(old: np.ndarray, new: np.ndarray, discs: np.ndarray, *, width: float, height: float,
                      bounces: int = 4) -> np.ndarray:
    """The moves old -> new with every entry into a disc reflected at its circle.

    The part of a move beyond the point where it meets a circle is mirrored in the tangent there (the
    angle of incidence kept, the length kept), as the area's walls mirror the walk. A mirrored point lies
    beyond the tangent, hence outside that disc; it may meet another circle, so up to ``bounces``
    reflections are taken. A move whose end is still in a disc, or outside the area, after them stays at
    ``old`` (outside every disc), so a walk that starts outside never enters one.

    Parameters
    ----------
    old : ndarray, shape (N, 2)
        Positions before the step, outside every disc.
    new : ndarray, shape (N, 2)
        Positions after the step, as the walk without discs would take it.
    discs : ndarray, shape (K, 3)
    width, height : float
        The area [0, width] x [0, height].
    bounces : int
        Most reflections per move.

    Returns
    -------
    ndarray, shape (N, 2)
    """
    old, new, discs = _points("old", old), _points("new", new), _check_discs(discs)
    if old.shape != new.shape:
        raise ValueError(f"new: expected the shape of old, {old.shape}, got {new.shape}")
    if bounces < 0:
        raise ValueError(f"bounces: must be >= 0, got {bounces}")
    if not discs.size or not old.size:
        return new.copy()
    out = new.copy()
    start = old.copy()
    moving = np.arange(old.shape[0])
    for _ in range(bounces):
        t, k = _first_entry(start[moving], out[moving], discs)
        hit = np.isfinite(t)
        if not hit.any():
            break
        moving, t, k = moving[hit], t[hit], k[hit]
        a, b = start[moving], out[moving]
        contact = a + t[:, None] * (b - a)
        normal = (contact - discs[k, :2]) / discs[k, 2:3]
        depth = np.sum((b - contact) * normal, axis=1)  # < 0: how far past the tangent the move went
        out[moving] = b - 2.0 * depth[:, None] * normal
        start[moving] = contact
    stuck = inside_discs(out, discs) | (out[:, 0] < 0) | (out[:, 0] > width) | (out[:, 1] < 0) | (out[:, 1] > height)
    # A move that meets a circle again after ``bounces`` reflections would need more: it stays put too.
    if moving.size:
        t, _ = _first_entry(start[moving], out[moving], discs)
        stuck[moving[np.isfinite(t)]] = True
    out[stuck] = old[stuck]
    return out


def place_outside(positions: np.ndarray, discs: np.ndarray, rng: np.random.Generator, *, width: float,
                  height: float, tries: int = 1000) -> np.ndarray:
    """``positions`` with every point inside a disc redrawn uniformly over the area until it is outside.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
        Uniform draws over the area.
    discs : ndarray, shape (K, 3)
    rng : numpy.random.Generator
        Draws only for the points redrawn (none when no point is in a disc).
    width, height : float
    tries : int
        Most rounds of redraws.

    Raises
    ------
    ValueError
        If points are still inside after ``tries`` rounds (the discs cover (almost) the whole area).
    """
    out = _points("positions", positions).copy()
    discs = _check_discs(discs)
    inside = np.flatnonzero(inside_discs(out, discs))
    for _ in range(tries):
        if not inside.size:
            return out
        out[inside] = rng.uniform((0.0, 0.0), (width, height), size=(inside.size, 2))
        inside = inside[inside_discs(out[inside], discs)]
    raise ValueError(f"obstacles: {inside.size} sensors still inside a disc after {tries} draws "
                     "(do the discs cover the area?)")
