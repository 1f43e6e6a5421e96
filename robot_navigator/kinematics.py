"""Exact closed-form motion of the unicycle of Eq. 9.

    x' = v cos(phi),  y' = v sin(phi),  phi' = omega

with constant (v, omega) over a control's duration. The planner propagates
with this function and world_sim moves the robot with it, so a plan that the
planner found valid is the motion the world executes.

The displacement is written as the chord of the arc,

    (dx, dy) = v d sinc(omega d / 2) (cos, sin)(phi + omega d / 2),

with sinc(u) = sin(u) / u. Unlike the radius form ``(v / omega)(sin phi1 - sin phi0, ...)``,
which subtracts nearly equal numbers and multiplies the error by a huge radius when
omega is tiny, every factor here has full relative precision for every omega, and
omega = 0 is the straight line exactly, with no threshold.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["propagate", "rollout", "wrap_angle"]


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.remainder(a, 2.0 * math.pi)


def _sinc(u: float) -> float:
    # sin(u) / u keeps full relative precision down to subnormal u; only u = 0 needs care.
    return 1.0 if u == 0.0 else math.sin(u) / u


def propagate(x: float, y: float, yaw: float, v: float, omega: float, duration: float
              ) -> tuple[float, float, float]:
    """State after driving at (v, omega) for ``duration`` from (x, y, yaw).

    Parameters
    ----------
    x, y, yaw : float
        Start pose.
    v, omega : float
        Speed and turn rate, constant over the motion.
    duration : float
        Time driven.

    Returns
    -------
    (x, y, yaw) : tuple of float
        End pose, yaw wrapped to (-pi, pi].
    """
    half = 0.5 * omega * duration
    chord = v * duration * _sinc(half)
    mid = yaw + half
    return (x + chord * math.cos(mid), y + chord * math.sin(mid), wrap_angle(yaw + 2.0 * half))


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
