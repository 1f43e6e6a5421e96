"""Argument checks shared by the surface, its smoothing and the waypoint modules, so that every entry point
names a bad argument alike. Nothing here imports rclpy."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike


def points_and_values(points: ArrayLike, values: ArrayLike, *, name: str = "values",
                      nonnegative: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``points`` and the values at them as float arrays, checked.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        M >= 1 finite points.
    values : array_like, shape (M,)
        Finite values, one per point (``>= 0`` with ``nonnegative``).
    name : str
        The values' argument name in error messages.
    nonnegative : bool
        Whether negative values are refused.

    Returns
    -------
    points : ndarray, shape (M, 2)
    values : ndarray, shape (M,)

    Raises
    ------
    ValueError
        One line naming the argument that is wrong.
    """
    try:
        p = np.asarray(points, dtype=float)
        f = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"points, {name}: expected arrays of numbers") from None
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
        raise ValueError(f"points: expected shape (M, 2) with M >= 1, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points: must be finite")
    if f.shape != (p.shape[0],):
        raise ValueError(f"{name}: expected shape ({p.shape[0]},) to match points, got {f.shape}")
    if nonnegative and (not np.all(np.isfinite(f)) or np.any(f < 0)):
        raise ValueError(f"{name}: must be finite and >= 0")
    if not np.all(np.isfinite(f)):
        raise ValueError(f"{name}: must be finite")
    return p, f


def one_of(name: str, value: str, allowed: Sequence[str]) -> str:
    """``value`` if it is one of ``allowed``; else a ValueError naming ``name``."""
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {tuple(allowed)}, got {value!r}")
    return value
