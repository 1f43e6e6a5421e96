"""Exact closed-form motion of the unicycle of Eq. 9.

    x' = v cos(phi),  y' = v sin(phi),  phi' = omega

with constant (v, omega) over a control's duration. The planner propagates
with this function and world_sim moves the robot with it, so a plan that the
planner found valid is the motion the world executes.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["propagate", "rollout", "wrap_angle"]

# Below this |omega| the arc formula loses precision; the straight line is exact to O(omega).
_STRAIGHT = 1e-9


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.remainder(a, 2.0 * math.pi)


def propagate(x: float, y: float, yaw: float, v: float, omega: float, duration: float
              ) -> tuple[float, float, float]:
    """State after driving at (v, omega) for ``duration`` from (x, y, yaw)."""
    if abs(omega) < _STRAIGHT:
        return (x + v * duration * math.cos(yaw), y + v * duration * math.sin(yaw), wrap_angle(yaw))
    yaw1 = yaw + omega * duration
    r = v / omega
    return (x + r * (math.sin(yaw1) - math.sin(yaw)),
            y - r * (math.cos(yaw1) - math.cos(yaw)),
            wrap_angle(yaw1))


def rollout(start: tuple[float, float, float], controls: np.ndarray, step: float) -> np.ndarray:
    """Dense trajectory of a control sequence.

    Parameters
    ----------
    start : (x, y, yaw)
    controls : ndarray, shape (K, 3)
        Rows of (v, omega, duration).
    step : float
        Sampling interval; every control is also sampled at its end.

    Returns
    -------
    ndarray, shape (P, 3)
        (x, y, yaw) at the start and at each sample, in order.
    """
    if step <= 0:
        raise ValueError(f"step: must be > 0, got {step!r}")
    controls = np.asarray(controls, dtype=float).reshape(-1, 3)
    out = [tuple(start)]
    x, y, yaw = start
    for v, omega, duration in controls:
        n = max(1, int(math.ceil(duration / step - 1e-9)))
        for i in range(1, n + 1):
            out.append(propagate(x, y, yaw, v, omega, duration * i / n))
        x, y, yaw = out[-1]
    return np.asarray(out, dtype=float)
