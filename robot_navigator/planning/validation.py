"""Input checks of the planner: each raises a one-line ``ValueError`` naming the argument."""

from __future__ import annotations

import math
from numbers import Integral

import numpy as np

__all__ = ["finite_numbers", "finite_number", "int_at_least", "obstacle_discs"]


def finite_numbers(name: str, value: object, n: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` finite floats.

    Raises
    ------
    ValueError
        ``value`` is not numeric, not of shape (n,), or not finite.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {n} numbers, got {value!r}") from None
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {tuple(arr.tolist())}")
    return tuple(float(a) for a in arr)


def finite_number(name: str, value: object) -> float:
    """``value`` as a finite float."""
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {out!r}")
    return out


def int_at_least(name: str, value: object, minimum: int) -> int:
    """``value`` as an int >= ``minimum``; bools and floats are refused."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ValueError(f"{name}: expected an int, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {value!r}")
    return int(value)


def obstacle_discs(value: object) -> tuple[tuple[float, float, float], ...]:
    """Obstacles as ``(x, y, r)`` float triples, ``r > 0``.

    Parameters
    ----------
    value : array-like, shape (M, 3), or empty
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"obstacles: expected (x, y, r) triples, got {value!r}") from None
    if arr.size == 0:
        return ()
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"obstacles: expected shape (M, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("obstacles: must be finite")
    if np.any(arr[:, 2] <= 0):
        raise ValueError(f"obstacles: radii must be > 0, got min {arr[:, 2].min()!r}")
    return tuple((float(x), float(y), float(r)) for x, y, r in arr)
