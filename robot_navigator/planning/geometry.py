"""Exact geometry of the planner's motions: area bounds, disc obstacles and the dead-end test.

A motion is one control ``(v, omega)`` held for a duration: a straight segment or a circular arc. Every
check here is closed-form (no sampling along the motion); see docs/PLANNING.md.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from robot_navigator import kinematics

__all__ = ["TWO_PI", "STRAIGHT_SWEEP", "in_obstacle", "angle_in_sweep", "step_clear", "end_if_clear",
           "escapable", "chain_states"]

TWO_PI = 2.0 * math.pi
# Below this heading change the arc is within 1e-13 of its chord (sagitta = length * sweep / 8),
# and the step is checked as the straight segment between its end points.
STRAIGHT_SWEEP = 1e-12
# Axis-extreme polar angles: an arc bulges beyond its end points only where it passes one.
_AXIS_ANGLES = (0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi)

Pose = tuple[float, float, float]
Bounds = tuple[float, float, float, float]
Discs = Sequence[tuple[float, float, float]]


def in_obstacle(x: float, y: float, obstacles: Discs) -> bool:
    """Whether the point (x, y) lies in (or on) any closed disc ``(cx, cy, r)`` of ``obstacles``."""
    for cx, cy, r in obstacles:
        if (x - cx) ** 2 + (y - cy) ** 2 <= r * r:
            return True
    return False


def angle_in_sweep(angle: float, a0: float, sweep: float) -> bool:
    """Whether ``angle`` lies on the arc of angles from ``a0`` over signed ``sweep``."""
    if abs(sweep) >= TWO_PI:
        return True
    rel = math.fmod((angle - a0) * math.copysign(1.0, sweep), TWO_PI)
    if rel < 0.0:
        rel += TWO_PI
    return rel <= abs(sweep)


def step_clear(x0: float, y0: float, yaw0: float, v: float, omega: float, duration: float,
               x1: float, y1: float, bounds: Bounds, obstacles: Discs) -> bool:
    """Whether the motion from (x0, y0, yaw0) under (v, omega) for ``duration``,
    which ends at (x1, y1), stays in ``bounds`` and out of every obstacle disc.

    Exact for obstacles. For bounds the start is assumed inside (it is a valid tree
    state), which with the end point and the arc's axis extremes decides. Everything is
    computed in the start's frame, never from the arc's centre, so a radius ``v / omega``
    of 1e10 or more costs no precision.
    """
    xmin, ymin, xmax, ymax = bounds
    if not (xmin <= x1 <= xmax and ymin <= y1 <= ymax):
        return False
    reach = abs(v) * duration  # arc length: no point of the motion is further from the start
    sweep = omega * duration
    if abs(sweep) <= STRAIGHT_SWEEP or reach == 0.0:
        return _segment_clear(x0, y0, x1, y1, reach, obstacles)
    return _arc_clear(x0, y0, yaw0, v, omega, sweep, reach, x1, y1, bounds, obstacles)


def _segment_clear(x0: float, y0: float, x1: float, y1: float, reach: float, obstacles: Discs) -> bool:
    """Whether the straight segment (x0, y0)-(x1, y1) of length ``reach`` misses every disc (the box is
    convex, so its end points, checked by the caller, decide the bounds)."""
    dx, dy = x1 - x0, y1 - y0
    seg2 = dx * dx + dy * dy
    for cx, cy, r in obstacles:
        ox, oy = cx - x0, cy - y0
        if ox * ox + oy * oy > (r + reach) ** 2:
            continue
        t = 0.0 if seg2 == 0.0 else min(1.0, max(0.0, (ox * dx + oy * dy) / seg2))
        if (ox - t * dx) ** 2 + (oy - t * dy) ** 2 <= r * r:
            return False
    return True


def _arc_clear(x0: float, y0: float, yaw0: float, v: float, omega: float, sweep: float, reach: float,
               x1: float, y1: float, bounds: Bounds, obstacles: Discs) -> bool:
    """Whether the arc from (x0, y0, yaw0) turning by ``sweep`` (length ``reach``), ending at (x1, y1),
    stays in ``bounds`` (its end point is inside) and misses every disc."""
    xmin, ymin, xmax, ymax = bounds
    turn_r = v / omega  # signed: > 0 when the centre is on the left of the start heading
    rad = abs(turn_r)
    side = 1.0 if turn_r > 0 else -1.0
    # Polar angle of the start about the centre; the polar angle changes by omega * t.
    a0 = yaw0 - side * 0.5 * math.pi
    # The bulge point at an axis-extreme polar angle is propagated from the start, not computed from
    # the (possibly far) centre.
    for ang in _AXIS_ANGLES:
        rel = math.fmod((ang - a0) * math.copysign(1.0, sweep), TWO_PI)
        if rel < 0.0:
            rel += TWO_PI
        if rel <= abs(sweep):
            ex, ey, _ = kinematics.propagate(x0, y0, yaw0, v, omega, rel / abs(omega))
            if not (xmin <= ex <= xmax and ymin <= ey <= ymax):
                return False
    c, s = math.cos(yaw0), math.sin(yaw0)
    for cx, cy, r in obstacles:
        ox, oy = cx - x0, cy - y0
        o2 = ox * ox + oy * oy
        if o2 > (r + reach) ** 2:
            continue
        if o2 <= r * r or (x1 - cx) ** 2 + (y1 - cy) ** 2 <= r * r:
            return False
        # The obstacle centre in the start frame (forward f, left l); the arc's centre is (0, turn_r).
        f, lft = c * ox + s * oy, c * oy - s * ox
        rho = math.hypot(f, lft - turn_r)
        # Distance of the obstacle centre from the full circle, without cancellation:
        # rho^2 - rad^2 = |o|^2 - 2 turn_r l.
        gap = (o2 - 2.0 * turn_r * lft) / (rho + rad)
        # Polar angle of the obstacle centre about the arc's centre, relative to the start.
        rel = math.atan2(side * f, rad - side * lft)
        # The nearest point of the full circle to the obstacle centre is on the ray through it;
        # if that point is on the arc it is the arc's nearest point, otherwise an end point is
        # (both checked above). rho = 0 gives gap = -rad and rel = 0: every point is rad away.
        if abs(gap) <= r and angle_in_sweep(rel, 0.0, sweep):
            return False
    return True


def end_if_clear(state: Pose, controls: Sequence[tuple[float, float, float]], bounds: Bounds,
                 obstacles: Discs) -> Pose | None:
    """End state of ``controls`` (rows ``(v, omega, duration)``) from ``state``, or None if any motion
    leaves ``bounds`` or touches an obstacle (:func:`step_clear` over each whole control)."""
    x, y, yaw = state
    for v, omega, duration in controls:
        x1, y1, yaw1 = kinematics.propagate(x, y, yaw, v, omega, duration)
        if not step_clear(x, y, yaw, v, omega, duration, x1, y1, bounds, obstacles):
            return None
        x, y, yaw = x1, y1, yaw1
    return (x, y, yaw)


def escapable(state: Pose, v_min: float, omega_max: float, bounds: Bounds, obstacles: Discs) -> bool:
    """Whether the robot can keep moving from ``state`` forever: a full circle at
    ``v_min`` and ``+-omega_max`` is free (sufficient; v_min = 0 can always turn on the spot;
    omega_max = 0 is not checked).

    A plan must not end where every motion collides: the robot never stops (v >= v_min), so
    such an end state would leave the next plan with no motion at all.
    """
    if v_min == 0.0 or omega_max == 0.0:
        return True  # can stop turning on the spot / can never turn: no circle to test
    circle = TWO_PI / omega_max
    return any(end_if_clear(state, [(v_min, side * omega_max, circle)], bounds, obstacles) is not None
               for side in (1.0, -1.0))


def chain_states(start: Pose, controls: np.ndarray) -> np.ndarray:
    """The start, then the end of each control, chained with :func:`kinematics.propagate`.

    Parameters
    ----------
    start : (x, y, yaw)
    controls : ndarray, shape (K, 3)
        Rows ``(v, omega, duration)``.

    Returns
    -------
    ndarray, shape (K + 1, 3)
    """
    out = [start]
    x, y, yaw = start
    for v, omega, duration in controls:
        x, y, yaw = kinematics.propagate(x, y, yaw, v, omega, duration)
        out.append((x, y, yaw))
    return np.asarray(out, dtype=float).reshape(-1, 3)
