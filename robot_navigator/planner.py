"""Kinodynamic RRT of Algorithm 3 on OMPL's ``control::RRT``, then kinodynamic shortcutting.

The robot is the unicycle of Eq. 9 with controls ``(v, omega)`` in
``[v_min, v_max] x [-omega_max, omega_max]``. Each tree edge applies one
control for ``min_steps .. max_steps`` propagation steps of ``step`` time
units. The state propagator is :func:`robot_navigator.kinematics.propagate`
(the exact closed form), so the plan is exactly the motion world_sim
executes.

Motion validity is exact, not sampled: the propagator tests the arc of every
propagation step against the circular obstacles and the area bounds in
closed form, and marks a colliding step by returning a NaN state, which the
validity checker rejects. OMPL then truncates the edge at the last valid
step (``propagateWhileValid``). No obstacle inflation is needed, so a robot
may start close to a wall or an obstacle.

Pipeline. ``plan_path`` always runs the RRT first: it is what finds a feasible
trajectory (Algorithm 3), and it runs at every call with its full budget
semantics, so ``iterations``, ``tree_edges`` and ``rrt_exact`` always describe a
real RRT. The RRT's random controls make its path wiggly (median 1.2-1.4 times the
Dubins length in the open field), so the found control path is then post-processed
by deterministic greedy *kinodynamic shortcutting* (``Plan.method ==
"rrt+shortcut"``). Its steering functions use the same control set:

- to a later state of the path, heading included: the Dubins words (LSL, RSR, LSR,
  RSL, RLR, LRL) of turns at ``v_max`` and ``+-omega_max`` (radius
  ``v_max / omega_max``) and straights at ``v_max``;
- to the goal point, heading free: turn at ``v_max`` and ``+-omega_max`` until the
  heading points at the goal, then straight; turns at ``v_min`` too, which are the
  short way to a goal inside the ``v_max`` turning circle; the shortest valid one wins.

From the current state (first the start) the goal is tried first, then the path's
later states (every propagation step), farthest first; a steer is taken only if
every one of its controls passes the RRT's own exact bounds and obstacle check and
it is strictly shorter than the piece of path it replaces (a steer to the goal: not
longer than the rest of the path). So the first candidate of all is the direct steer
from the start to the goal, and a shortcut path is never longer than the RRT's
exact path. If nothing is taken, the rest of the current control is kept. Up to
three passes run, each on the previous pass's path. When the RRT's path is only
approximate, a valid steer to the goal is taken whatever its length: it turns the
plan exact.

The direct steer is tried after the RRT, never instead of it. Skipping the RRT
whenever the direct steer is valid would save the RRT's time (median 5-13 ms per
mission waypoint, depending on machine load), but in an open field the paper's planner
would then never run; with the RRT first, a plan is always "Algorithm 3 plus a
post-processing step", within the time budget (shortcutting itself: median 0.2 ms in
the open field, ~1-5 ms around obstacles). ``shortcut=False`` returns the RRT's path
unchanged.

Dead ends. The robot never stops (``v >= v_min``), so a plan must not end in a state
from which every motion collides: the next plan would find no motion at all and the
robot would wait forever. A plan may therefore end only where a full circle at
``v_min`` and ``+-omega_max`` is free (a sufficient test, :func:`_escapable`). The
RRT's goal region is the goal disc without such states, and they never become its
approximate solution either; a steer to the goal must end in such a state too.

Controls of a steer: each Dubins segment becomes controls of ``max_steps`` whole
steps plus one remainder control shorter than that, so a steered control may last a
fraction of a step (and less than ``min_steps`` steps); none lasts longer than
``max_steps * step``. The RRT's own controls are whole numbers of steps in
``[min_steps, max_steps]``; a control entered mid-way by a shortcut keeps the
whole steps that remain. ``Plan.states`` is always the exact chain of
:func:`~robot_navigator.kinematics.propagate` over ``Plan.controls``, and every
control is checked from the state the chain actually reaches.

Determinism. Every OMPL sampler draws its seed from one process-wide seed
generator when it is constructed. ``ompl.util.RNG.setSeed`` reseeds that
generator even after sampling has started (OMPL logs an error saying it "will
not lead to deterministic sampling", which is only true of RNGs that already
exist). ``plan_path`` reseeds it and then builds every OMPL object afresh, so
all the planner's RNGs derive from ``seed`` alone, in-process and across
processes. The module lock keeps two threads from interleaving seed draws.

Interpreter exit. nanobind warns about "leaked" instances that are alive at
exit. All OMPL objects are locals of ``plan_path``/``dubins_length`` and the
Python callbacks handed to OMPL hold no OMPL object, so there is no reference
cycle through C++ (which the garbage collector cannot see) and everything is
freed on return.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from numbers import Integral
from typing import Sequence

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from robot_navigator import kinematics

__all__ = ["Plan", "plan_path", "dubins_length", "DEFAULT_GOAL_BIAS"]

# Planning runs hundreds of times per mission; OMPL's per-solve Info lines are noise.
ou.setLogLevel(ou.LOG_WARN)

#: Fraction of RRT samples drawn at the goal (OMPL's default is 0.05).
DEFAULT_GOAL_BIAS = 0.05

# Below this heading change the arc is within 1e-13 of its chord (sagitta = length * sweep / 8),
# and the step is checked as the straight segment between its end points.
_STRAIGHT_SWEEP = 1e-12
_TWO_PI = 2.0 * math.pi
_LOCK = threading.Lock()


@dataclass(frozen=True, eq=False)
class Plan:
    """Result of :func:`plan_path`.

    Attributes
    ----------
    controls : ndarray, shape (K, 3)
        Rows of ``(v, omega, duration)``, applied in order.
    states : ndarray, shape (K + 1, 3)
        ``(x, y, yaw)``: the start, then the end of each control, chained with
        :func:`robot_navigator.kinematics.propagate` over ``controls``.
    exact : bool
        The last state is within ``goal_tolerance`` of the goal and is no dead end
        (a full circle at ``v_min`` is free from it, so the robot, which never stops,
        can still move). Otherwise the plan ends at the RRT vertex nearest the goal
        (OMPL's approximate solution).
    goal_distance : float
        Euclidean distance from the last state to the goal.
    tree_edges : ndarray, shape (E, 2, 2)
        The RRT as line segments ``[[x0, y0], [x1, y1]]``; each tree edge is an
        arc, drawn as one or more chords. Empty unless ``with_tree``.
    iterations : int
        RRT iterations run (≤ the budget; fewer when the goal was reached).
    method : str
        ``"rrt"``: the controls are the RRT's path as OMPL returned it (shortcutting
        off, or it found nothing shorter); ``"rrt+shortcut"``: the RRT's path after
        kinodynamic shortcutting; ``"none"``: the start was already within
        ``goal_tolerance`` and nothing was planned.
    rrt_length : float
        Length of the RRT's own path, before shortcutting.
    rrt_exact : bool
        Whether the RRT's own path reached the goal disc. ``exact and not rrt_exact``
        means the shortcut's steer reached a goal the RRT's budget did not.
    """

    controls: np.ndarray
    states: np.ndarray
    exact: bool
    goal_distance: float
    tree_edges: np.ndarray
    iterations: int
    method: str
    rrt_length: float
    rrt_exact: bool

    @property
    def length(self) -> float:
        """Path length, the sum of ``v * duration``."""
        return float(np.sum(self.controls[:, 0] * self.controls[:, 2]))


# ----------------------------------------------------------------------
# Input validation

def _finite_tuple(name: str, value: object, n: int) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {n} numbers, got {value!r}") from None
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {tuple(arr.tolist())}")
    return tuple(float(a) for a in arr)


def _finite(name: str, value: object) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {out!r}")
    return out


def _int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ValueError(f"{name}: expected an int, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {value!r}")
    return int(value)


def _obstacles(value: object) -> tuple[tuple[float, float, float], ...]:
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


# ----------------------------------------------------------------------
# Exact geometry of one propagation step

def _in_obstacle(x: float, y: float, obstacles: Sequence[tuple[float, float, float]]) -> bool:
    for cx, cy, r in obstacles:
        if (x - cx) ** 2 + (y - cy) ** 2 <= r * r:
            return True
    return False


def _angle_in_sweep(angle: float, a0: float, sweep: float) -> bool:
    """Whether ``angle`` lies on the arc of angles from ``a0`` over signed ``sweep``."""
    if abs(sweep) >= _TWO_PI:
        return True
    rel = math.fmod((angle - a0) * math.copysign(1.0, sweep), _TWO_PI)
    if rel < 0.0:
        rel += _TWO_PI
    return rel <= abs(sweep)


def _step_clear(x0: float, y0: float, yaw0: float, v: float, omega: float, duration: float,
                x1: float, y1: float, bounds: tuple[float, float, float, float],
                obstacles: Sequence[tuple[float, float, float]]) -> bool:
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
    if abs(sweep) <= _STRAIGHT_SWEEP or reach == 0.0:
        # Straight segment (or no motion): the box is convex, so the end points decide.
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
    turn_r = v / omega  # signed: > 0 when the centre is on the left of the start heading
    rad = abs(turn_r)
    side = 1.0 if turn_r > 0 else -1.0
    # Polar angle of the start about the centre; the polar angle changes by omega * t.
    a0 = yaw0 - side * 0.5 * math.pi
    # The arc bulges beyond its end points only where it passes an axis-extreme polar angle;
    # that point is propagated from the start, not computed from the (possibly far) centre.
    for ang in (0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi):
        rel = math.fmod((ang - a0) * math.copysign(1.0, sweep), _TWO_PI)
        if rel < 0.0:
            rel += _TWO_PI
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
        if abs(gap) <= r and _angle_in_sweep(rel, 0.0, sweep):
            return False
    return True


# ----------------------------------------------------------------------
# Steering with the control set: Dubins curves at v_max, turn-then-straight to a point

#: Dubins words; L and R turn at +omega_max and -omega_max, S drives straight.
_WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
_TURN = {"L": 1.0, "R": -1.0, "S": 0.0}
# A segment shorter than this (in time) is dropped; the end state moves by < v * 1e-9,
# and the plan's states are chained from the controls actually kept.
_MIN_DURATION = 1e-9
# Shortcutting passes at most: each pass runs on the previous one's path, whose turn and
# tangent points are new places to steer to. A third pass rarely changes anything.
_PASSES = 3


def _mod2pi(a: np.ndarray) -> np.ndarray:
    out = np.mod(a, _TWO_PI)
    # A zero turn must not come out as a full circle through rounding.
    return np.where(out > _TWO_PI - 1e-9, 0.0, out)


def _dubins_words(start: tuple[float, float, float], ends: np.ndarray, radius: float
                  ) -> np.ndarray:
    """Segment lengths of the six Dubins words from ``start`` to every pose of ``ends``.

    Parameters
    ----------
    start : (x, y, yaw)
    ends : ndarray, shape (N, 3)
    radius : float
        Turning radius, > 0.

    Returns
    -------
    ndarray, shape (N, 6, 3)
        For each end pose and word of ``_WORDS``, the (t, p, q) lengths of its three
        segments over ``radius`` (turn angles for turns); NaN where the word does not exist.
        Closed forms of Shkel & Lumelsky (2001), as in A. Walker's dubins.c.
    """
    x0, y0, yaw0 = start
    dx, dy = ends[:, 0] - x0, ends[:, 1] - y0
    d = np.hypot(dx, dy) / radius
    theta = np.where(d > 0, np.arctan2(dy, dx), 0.0)
    a = np.mod(yaw0 - theta, _TWO_PI)
    b = np.mod(ends[:, 2] - theta, _TWO_PI)
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    cab = np.cos(a - b)
    d2 = d * d
    out = np.full((len(ends), 6, 3), np.nan)
    with np.errstate(invalid="ignore"):
        # LSL
        p2 = 2 + d2 - 2 * cab + 2 * d * (sa - sb)
        tmp = np.arctan2(cb - ca, d + sa - sb)
        out[:, 0] = np.where((p2 >= 0)[:, None],
                             np.stack([_mod2pi(tmp - a), np.sqrt(p2), _mod2pi(b - tmp)], 1), np.nan)
        # RSR
        p2 = 2 + d2 - 2 * cab + 2 * d * (sb - sa)
        tmp = np.arctan2(ca - cb, d - sa + sb)
        out[:, 1] = np.where((p2 >= 0)[:, None],
                             np.stack([_mod2pi(a - tmp), np.sqrt(p2), _mod2pi(tmp - b)], 1), np.nan)
        # LSR
        p2 = -2 + d2 + 2 * cab + 2 * d * (sa + sb)
        p = np.sqrt(p2)
        tmp = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, p)
        out[:, 2] = np.where((p2 >= 0)[:, None],
                             np.stack([_mod2pi(tmp - a), p, _mod2pi(tmp - b)], 1), np.nan)
        # RSL
        p2 = -2 + d2 + 2 * cab - 2 * d * (sa + sb)
        p = np.sqrt(p2)
        tmp = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, p)
        out[:, 3] = np.where((p2 >= 0)[:, None],
                             np.stack([_mod2pi(a - tmp), p, _mod2pi(b - tmp)], 1), np.nan)
        # RLR
        c6 = (6 - d2 + 2 * cab + 2 * d * (sa - sb)) / 8
        phi = np.arctan2(ca - cb, d - sa + sb)
        p = _mod2pi(_TWO_PI - np.arccos(c6))
        t = _mod2pi(a - phi + _mod2pi(p / 2))
        out[:, 4] = np.where((np.abs(c6) <= 1)[:, None],
                             np.stack([t, p, _mod2pi(a - b - t + p)], 1), np.nan)
        # LRL
        c6 = (6 - d2 + 2 * cab + 2 * d * (sb - sa)) / 8
        phi = np.arctan2(ca - cb, d + sa - sb)
        p = _mod2pi(_TWO_PI - np.arccos(c6))
        t = _mod2pi(-a - phi + p / 2)
        out[:, 5] = np.where((np.abs(c6) <= 1)[:, None],
                             np.stack([t, p, _mod2pi(b - a - t + p)], 1), np.nan)
    return out


def _point_words(start: tuple[float, float, float], point: tuple[float, float], radius: float
                 ) -> list[tuple[float, float, float]]:
    """Turn-then-straight paths from ``start`` to a point, any heading at the end.

    Returns
    -------
    list of (turn sign, turn angle, straight length)
        Left (+1) and right (-1) turns of ``radius`` (0 turns on the spot) until the
        heading points at ``point``, then straight to it; a side is missing when the point
        is inside its turning circle.
    """
    x0, y0, yaw0 = start
    out = []
    for side in (1.0, -1.0):
        cx, cy = x0 - side * radius * math.sin(yaw0), y0 + side * radius * math.cos(yaw0)
        ox, oy = point[0] - cx, point[1] - cy
        rem = ox * ox + oy * oy - radius * radius
        if rem < -1e-9 * radius * radius:
            continue
        # A point on the circle (up to rounding) is reached by the turn alone.
        straight = math.sqrt(max(rem, 0.0))
        # The straight leaves the circle on a tangent: the point is at angle atan2(r, L)
        # beyond the final heading, seen from the centre.
        heading = math.atan2(oy, ox) + side * math.atan2(radius, straight)
        turn = float(_mod2pi(np.float64(side * (heading - yaw0))))
        out.append((side, turn, straight))
    return out


def _split(v: float, omega: float, duration: float, max_duration: float
           ) -> list[tuple[float, float, float]]:
    """One segment as controls of ``max_duration`` (whole steps), then the remainder."""
    full = int(duration // max_duration)
    rest = duration - full * max_duration
    out = [(v, omega, max_duration)] * full
    if rest > _MIN_DURATION:
        out.append((v, omega, rest))
    return out


def _follow(state: tuple[float, float, float], controls: Sequence[tuple[float, float, float]],
            bounds: tuple[float, float, float, float],
            obstacles: Sequence[tuple[float, float, float]]) -> tuple[float, float, float] | None:
    """End state of ``controls`` from ``state``, or None if any motion leaves ``bounds`` or
    touches an obstacle (the planner's exact check, over each whole control)."""
    x, y, yaw = state
    for v, omega, duration in controls:
        x1, y1, yaw1 = kinematics.propagate(x, y, yaw, v, omega, duration)
        if not _step_clear(x, y, yaw, v, omega, duration, x1, y1, bounds, obstacles):
            return None
        x, y, yaw = x1, y1, yaw1
    return (x, y, yaw)


def _near(state: tuple[float, float, float], aim: Sequence[float], heading: bool = False,
          tol: float = 1e-6) -> bool:
    """Whether a steer ended where it was aimed (a guard against degenerate closed forms;
    the chained end state, not the aim, is what the plan continues from)."""
    if math.hypot(state[0] - aim[0], state[1] - aim[1]) > tol:
        return False
    return not heading or abs(kinematics.wrap_angle(state[2] - aim[2])) <= tol


def _escapable(state: tuple[float, float, float], v_min: float, omega_max: float,
               bounds: tuple[float, float, float, float],
               obstacles: Sequence[tuple[float, float, float]]) -> bool:
    """Whether the robot can keep moving from ``state`` forever: a full circle at
    ``v_min`` and ``+-omega_max`` is free (sufficient; v_min = 0 can always turn on the spot;
    omega_max = 0 is not checked).

    A plan must not end where every motion collides: the robot never stops (v >= v_min), so
    such an end state would leave the next plan with no motion at all.
    """
    if v_min == 0.0 or omega_max == 0.0:
        return True  # can stop turning on the spot / can never turn: no circle to test
    circle = _TWO_PI / omega_max
    return any(_follow(state, [(v_min, side * omega_max, circle)], bounds, obstacles) is not None
               for side in (1.0, -1.0))


class _Steer:
    """Steering functions of the control space: Dubins words at v_max to a pose, and
    turn-then-straight to a point (v_max turns first, turns at v_min only as a fallback)."""

    def __init__(self, v_min: float, v_max: float, omega_max: float, max_duration: float) -> None:
        self.v_min, self.v_max, self.omega_max = v_min, v_max, omega_max
        self.radius = v_max / omega_max
        self.max_duration = max_duration

    def _controls(self, segments) -> list[tuple[float, float, float]]:
        out: list[tuple[float, float, float]] = []
        for v, turn, duration in segments:
            if duration > _MIN_DURATION:
                out.extend(_split(v, turn * self.omega_max, duration, self.max_duration))
        return out

    def to_point(self, start: tuple[float, float, float], point: tuple[float, float]
                 ) -> list[tuple[float, list[tuple[float, float, float]], bool]]:
        """(length, controls, slow) candidates, shortest first, turns at v_max and at v_min
        (``slow`` True) alike: a slow turn is the short way to a point inside the fast
        turning circle."""
        out = []
        for v_turn in ((self.v_max, self.v_min) if self.v_min < self.v_max else (self.v_max,)):
            cands = []
            for side, turn, straight in _point_words(start, point, v_turn / self.omega_max):
                length = v_turn * turn / self.omega_max + straight
                segs = ((v_turn, side, turn / self.omega_max), (self.v_max, 0.0, straight / self.v_max))
                cands.append((length, self._controls(segs), v_turn < self.v_max))
            out.extend(cands)
        return sorted(out, key=lambda c: c[0])

    def to_poses(self, start: tuple[float, float, float], ends: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Lengths (N, 6) of the Dubins words to every end pose (NaN: no such word) and their
        segments (N, 6, 3), see :func:`_dubins_words`."""
        segs = _dubins_words(start, ends, self.radius)
        return self.radius * segs.sum(axis=2), segs

    def word_controls(self, word: int, segs: np.ndarray) -> list[tuple[float, float, float]]:
        r = self.radius
        return self._controls((self.v_max, _TURN[ch], r * seg / self.v_max)
                              for ch, seg in zip(_WORDS[word], segs))


def _shortcut(start: tuple[float, float, float], controls: np.ndarray, goal: tuple[float, float],
              rrt_exact: bool, step: float, steer: _Steer,
              bounds: tuple[float, float, float, float],
              obstacles: Sequence[tuple[float, float, float]]
              ) -> list[tuple[float, float, float]] | None:
    """Greedy kinodynamic shortcutting of the RRT's control path (deterministic).

    From the current state, in order, the first valid candidate is taken:

    1. turn-then-straight to the goal point (and, if the RRT path is exact, to the RRT path's
       end point), not longer than what remains of the path when the path is exact, and
       ending where a full circle at v_min is free (see :func:`_escapable`); the shortest
       valid one, turning at v_max or at v_min;
    2. a Dubins word to a later state of the path (every propagation step is a candidate),
       farthest first, each end's words shortest first, strictly shorter than the part of
       the path it replaces;
    3. otherwise the rest of the path's current control, re-checked from the current state.

    Returns the new controls, or None when a re-check fails (the caller keeps the RRT path).
    """
    # The path's states at every propagation step, with the controls they lie in.
    nodes = [start]
    cum = [0.0]
    where: list[tuple[int, int, int]] = [(-1, 0, 0)]  # (control, steps done, steps in control)
    x, y, yaw = start
    for c, (v, omega, duration) in enumerate(controls):
        n = max(1, int(round(duration / step)))
        sub = duration / n
        for k in range(1, n + 1):
            x, y, yaw = kinematics.propagate(x, y, yaw, v, omega, sub)
            nodes.append((x, y, yaw))
            cum.append(cum[-1] + v * sub)
            where.append((c, k, n))
    node_poses = np.asarray(nodes, dtype=float)
    last = len(nodes) - 1
    points = [goal] + ([tuple(nodes[last][:2])] if rrt_exact else [])

    out: list[tuple[float, float, float]] = []
    if last == 0:
        # The RRT found no motion at all: only the direct steer can help.
        for _, cand, _ in steer.to_point(start, goal):
            end = _follow(start, cand, bounds, obstacles)
            if (end is not None and _near(end, goal)
                    and _escapable(end, steer.v_min, steer.omega_max, bounds, obstacles)):
                return cand
        return []
    cur, i = start, 0
    while i < last:
        remaining = cum[last] - cum[i]
        taken = None
        for point in points:
            for length, cand, _slow in steer.to_point(cur, point):
                end = _follow(cur, cand, bounds, obstacles)
                if (end is None or not _near(end, point)
                        or not _escapable(end, steer.v_min, steer.omega_max, bounds, obstacles)):
                    continue
                if not rrt_exact or length <= remaining + 1e-9:
                    taken = (cand, end, last)
                    break
            if taken:
                break
        if taken is None:
            lengths, segs = steer.to_poses(cur, node_poses[i + 1:])
            for j in range(last, i, -1):
                budget = cum[j] - cum[i] - 1e-9
                row = lengths[j - i - 1]
                for w in np.argsort(row):  # NaN sorts last
                    if not row[w] < budget:
                        break
                    cand = steer.word_controls(int(w), segs[j - i - 1, w])
                    end = _follow(cur, cand, bounds, obstacles)
                    if end is not None and _near(end, nodes[j], heading=True):
                        taken = (cand, end, j)
                        break
                if taken:
                    break
        if taken is None:
            c, k, n = where[i + 1]
            v, omega, duration = controls[c]
            # The rest of control c: from node i (k - 1 steps into it) to its end.
            rest = [(float(v), float(omega),
                     float(duration) if k == 1 else float(duration) * (n - k + 1) / n)]
            end = _follow(cur, rest, bounds, obstacles)
            if end is None:
                return None
            taken = (rest, end, i + n - k + 1)
        cand, cur, i = taken
        out.extend(cand)
    return out


# ----------------------------------------------------------------------
# OMPL glue

class _PointGoal(ob.GoalSampleableRegion):
    """Disc of radius ``tolerance`` around (gx, gy), any heading, without dead ends.

    A dead end is a state from which no full circle at ``v_min`` is free (see
    :func:`_escapable`): the robot never stops, so a plan ending there would leave the
    next plan nothing to do. Its distance is reported as infinite, so it neither
    satisfies the goal nor becomes the approximate solution (the tree vertex nearest the
    goal), which would otherwise lead the robot into a corner it cannot leave.

    The check runs only where it can matter: in the disc, and for states nearer than
    every escapable state seen so far (RRT keeps the nearest as its approximate
    solution). Samples the goal point with heading ``yaw`` so that goal-biased RRT
    samples pull the tree towards it.
    """

    def __init__(self, si: oc.SpaceInformation, gx: float, gy: float, yaw: float,
                 tolerance: float, v_min: float, omega_max: float,
                 bounds: tuple[float, float, float, float],
                 obstacles: tuple[tuple[float, float, float], ...]) -> None:
        super().__init__(si)
        self._gx, self._gy, self._yaw = gx, gy, yaw
        self._tol = tolerance
        self._escape = (v_min, omega_max, bounds, obstacles)
        self._best = math.inf
        self.setThreshold(tolerance)

    def distanceGoal(self, state: ob.State) -> float:  # noqa: N802 (OMPL's name)
        x, y = state.getX(), state.getY()
        d = math.hypot(x - self._gx, y - self._gy)
        if d <= self._tol or d < self._best:
            if not _escapable((x, y, state.getYaw()), *self._escape):
                return math.inf
            self._best = min(self._best, d)
        return d

    def sampleGoal(self, state: ob.State) -> None:  # noqa: N802
        state.setXY(self._gx, self._gy)
        state.setYaw(self._yaw)

    def maxSampleCount(self) -> int:  # noqa: N802
        return 1


def _ompl_seed(seed: int) -> int:
    # OMPL's seed is a 32-bit unsigned int and 0 means "random"; mixing through
    # SeedSequence also decorrelates neighbouring seeds.
    s = int(np.random.SeedSequence(seed).generate_state(1, dtype=np.uint32)[0])
    return s if s != 0 else 1


def _set_ompl_seed(seed: int) -> None:
    level = ou.getLogLevel()
    # Reseeding after the first RNG exists logs an error that does not apply here:
    # every RNG the plan uses is created after this call (see module docstring).
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level)


def _arc_chords(parent: tuple[float, float, float], child: tuple[float, float],
                max_turn: float = 0.25) -> list[list[list[float]]]:
    """Chords of the constant-curvature arc that leaves ``parent`` along its heading and ends
    at ``child`` (every tree edge is such an arc)."""
    x0, y0, yaw0 = parent
    dx, dy = child[0] - x0, child[1] - y0
    chord = math.hypot(dx, dy)
    if chord == 0.0:
        return []
    # The chord bisects the heading change of a circular arc.
    half = math.atan2(math.cos(yaw0) * dy - math.sin(yaw0) * dx,
                      math.cos(yaw0) * dx + math.sin(yaw0) * dy)
    turn = 2.0 * half
    length = chord if abs(half) < 1e-12 else chord * half / math.sin(half)
    n = max(1, int(math.ceil(abs(turn) / max_turn)))
    pts = [(x0, y0)] + [kinematics.propagate(x0, y0, yaw0, length, turn, i / n)[:2]
                        for i in range(1, n)] + [(child[0], child[1])]
    return [[list(pts[i]), list(pts[i + 1])] for i in range(n)]


def _tree_edges(planner: oc.RRT, si: oc.SpaceInformation) -> np.ndarray:
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    poses = []
    for i in range(data.numVertices()):
        st = data.getVertex(i).getState()
        poses.append((st.getX(), st.getY(), st.getYaw()))
    segs: list[list[list[float]]] = []
    for i in range(len(poses)):
        for j in data.getEdges(i):
            segs.extend(_arc_chords(poses[i], poses[j][:2]))
    return np.asarray(segs, dtype=float).reshape(-1, 2, 2)


def _chain(start: tuple[float, float, float], controls: np.ndarray) -> np.ndarray:
    out = [start]
    x, y, yaw = start
    for v, omega, duration in controls:
        x, y, yaw = kinematics.propagate(x, y, yaw, v, omega, duration)
        out.append((x, y, yaw))
    return np.asarray(out, dtype=float).reshape(-1, 3)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# ----------------------------------------------------------------------

def plan_path(start: tuple[float, float, float], goal: tuple[float, float], *,
              bounds: tuple[float, float, float, float],
              obstacles: Sequence[tuple[float, float, float]] = (),
              v_min: float, v_max: float, omega_max: float, step: float,
              min_steps: int, max_steps: int, iterations: int, goal_tolerance: float,
              seed: int, with_tree: bool = False, goal_bias: float = DEFAULT_GOAL_BIAS,
              sample_margin: float | None = None, shortcut: bool = True) -> Plan:
    """Control sequence from ``start`` to within ``goal_tolerance`` of ``goal``: the RRT of
    Algorithm 3, then kinodynamic shortcutting of its path (see the module docstring).

    Parameters
    ----------
    start : (x, y, yaw)
        Pose of the robot; must be inside ``bounds`` and outside every obstacle.
    goal : (x, y)
        Any heading at the goal is accepted.
    bounds : (xmin, ymin, xmax, ymax)
        The robot's area; states and the whole motion stay inside.
    obstacles : sequence of (x, y, r)
        Closed discs the motion must not touch.
    v_min, v_max : float
        Speed range, ``0 <= v_min <= v_max``, ``v_max > 0``.
    omega_max : float
        Turn rates are in ``[-omega_max, omega_max]``, ``omega_max >= 0``.
    step : float
        Propagation step (time units); the RRT's controls last a whole number of steps.
    min_steps, max_steps : int
        Duration range of one RRT control, in steps. Steered controls last at most
        ``max_steps`` steps, possibly a fraction of a step.
    iterations : int
        RRT iteration budget K; planning stops earlier once the goal is reached.
    goal_tolerance : float
        Radius of the goal disc, > 0.
    seed : int
        Non-negative; the same seed and inputs give the same plan.
    with_tree : bool
        Also return the tree as segments in ``Plan.tree_edges``.
    goal_bias : float
        Probability in [0, 1] that an RRT sample is the goal.
    sample_margin : float or None
        RRT samples positions in the bounding box of ``start`` and ``goal`` grown by
        this margin, clipped to ``bounds``; ``math.inf`` samples all of ``bounds``.
        None: ``max(0.25 * |goal - start|, v_max * step * max_steps)`` (a quarter of
        the leg, at least the longest single control).
    shortcut : bool
        Post-process the RRT's path by kinodynamic shortcutting (see the module
        docstring). False returns the RRT's path as OMPL found it.

    Returns
    -------
    Plan
        ``K = 0`` (``states`` is just the start, ``method="none"``) if the start is
        already within ``goal_tolerance``. If neither the RRT within its budget nor a
        steer reaches the goal, the plan to the tree vertex nearest the goal that is no
        dead end, with ``exact=False`` (``K = 0`` if every vertex is a dead end).

    Raises
    ------
    ValueError
        One line naming the offending argument.
    """
    start_t = _finite_tuple("start", start, 3)
    goal_t = _finite_tuple("goal", goal, 2)
    bounds_t = _finite_tuple("bounds", bounds, 4)
    xmin, ymin, xmax, ymax = bounds_t
    if not (xmin < xmax and ymin < ymax):
        raise ValueError(f"bounds: expected xmin < xmax and ymin < ymax, got {bounds_t}")
    obs = _obstacles(obstacles)
    v_min = _finite("v_min", v_min)
    v_max = _finite("v_max", v_max)
    if v_min < 0:
        raise ValueError(f"v_min: must be >= 0, got {v_min!r}")
    if v_max <= 0:
        raise ValueError(f"v_max: must be > 0, got {v_max!r}")
    if v_min > v_max:
        raise ValueError(f"v_min: must be <= v_max ({v_max!r}), got {v_min!r}")
    omega_max = _finite("omega_max", omega_max)
    if omega_max < 0:
        raise ValueError(f"omega_max: must be >= 0, got {omega_max!r}")
    step = _finite("step", step)
    if step <= 0:
        raise ValueError(f"step: must be > 0, got {step!r}")
    min_steps = _int("min_steps", min_steps, 1)
    max_steps = _int("max_steps", max_steps, 1)
    if max_steps < min_steps:
        raise ValueError(f"max_steps: must be >= min_steps ({min_steps}), got {max_steps}")
    iterations = _int("iterations", iterations, 1)
    goal_tolerance = _finite("goal_tolerance", goal_tolerance)
    if goal_tolerance <= 0:
        raise ValueError(f"goal_tolerance: must be > 0, got {goal_tolerance!r}")
    seed = _int("seed", seed, 0)
    goal_bias = _finite("goal_bias", goal_bias)
    if not 0.0 <= goal_bias <= 1.0:
        raise ValueError(f"goal_bias: must be in [0, 1], got {goal_bias!r}")
    if not isinstance(shortcut, bool):
        raise ValueError(f"shortcut: expected a bool, got {shortcut!r}")
    if sample_margin is not None:
        sample_margin = float(sample_margin)
        if not sample_margin >= 0:
            raise ValueError(f"sample_margin: must be >= 0 or None, got {sample_margin!r}")
    sx, sy, syaw = start_t
    syaw = kinematics.wrap_angle(syaw)
    start_t = (sx, sy, syaw)
    if not (xmin <= sx <= xmax and ymin <= sy <= ymax):
        raise ValueError(f"start: ({sx}, {sy}) is outside bounds {bounds_t}")
    if _in_obstacle(sx, sy, obs):
        raise ValueError(f"start: ({sx}, {sy}) is inside an obstacle")

    gx, gy = goal_t
    if math.hypot(gx - sx, gy - sy) <= goal_tolerance:
        return Plan(controls=_frozen(np.zeros((0, 3))), states=_frozen(np.asarray([start_t])),
                    exact=True, goal_distance=math.hypot(gx - sx, gy - sy),
                    tree_edges=_frozen(np.zeros((0, 2, 2))), iterations=0, method="none",
                    rrt_length=0.0, rrt_exact=True)

    margin = sample_margin if sample_margin is not None else max(
        0.25 * math.hypot(gx - sx, gy - sy), v_max * step * max_steps)
    with _LOCK:
        raw, _, exact, used, edges = _solve(
            start_t, goal_t, bounds_t, obs, v_min, v_max, omega_max, step, min_steps,
            max_steps, iterations, goal_tolerance, _ompl_seed(seed), with_tree, goal_bias,
            margin)

    controls = np.asarray(raw, dtype=float).reshape(-1, 3)
    rrt_exact = bool(exact)
    rrt_length = float(np.sum(controls[:, 0] * controls[:, 2]))
    method = "rrt"
    if shortcut and omega_max > 0.0:
        steer = _Steer(v_min, v_max, omega_max, max_steps * step)
        path_exact = rrt_exact
        for _ in range(_PASSES):
            short = _shortcut(start_t, controls, goal_t, path_exact, step, steer, bounds_t, obs)
            if short is None:
                break
            short_c = np.asarray(short, dtype=float).reshape(-1, 3)
            if short_c.shape == controls.shape and np.array_equal(short_c, controls):
                break
            controls, method = short_c, "rrt+shortcut"
            end = tuple(_chain(start_t, controls)[-1])
            path_exact = (math.hypot(end[0] - gx, end[1] - gy) <= goal_tolerance
                          and _escapable(end, v_min, omega_max, bounds_t, obs))
    # Re-chained over whole controls, exactly as world_sim will apply them; for the RRT's
    # own path equal to OMPL's step-by-step states up to rounding (tested).
    states = _chain(start_t, controls)
    goal_distance = math.hypot(states[-1, 0] - gx, states[-1, 1] - gy)
    if method != "rrt":
        exact = goal_distance <= goal_tolerance and _escapable(
            tuple(states[-1]), v_min, omega_max, bounds_t, obs)
    return Plan(controls=_frozen(controls), states=_frozen(states), exact=bool(exact),
                goal_distance=goal_distance, tree_edges=_frozen(edges), iterations=used,
                method=method, rrt_length=rrt_length, rrt_exact=rrt_exact)


def _solve(start, goal, bounds, obs, v_min, v_max, omega_max, step, min_steps, max_steps,
           iterations, tolerance, ompl_seed, with_tree, goal_bias, margin):
    """One OMPL solve; returns plain Python/numpy values only, so every OMPL object
    dies with this frame."""
    xmin, ymin, xmax, ymax = bounds
    _set_ompl_seed(ompl_seed)

    space = ob.SE2StateSpace()
    sb = ob.RealVectorBounds(2)
    # RandConf draws (x, y) from the sampling window, not from the whole area: the
    # receding-horizon tree of §4.3 only needs the neighbourhood of the leg, and a
    # window this size reaches the goal far more often for the same budget.
    sb.setLow(0, max(xmin, min(start[0], goal[0]) - margin))
    sb.setHigh(0, min(xmax, max(start[0], goal[0]) + margin))
    sb.setLow(1, max(ymin, min(start[1], goal[1]) - margin))
    sb.setHigh(1, min(ymax, max(start[1], goal[1]) + margin))
    space.setBounds(sb)
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(0, v_min)
    cb.setHigh(0, v_max)
    cb.setLow(1, -omega_max)
    cb.setHigh(1, omega_max)
    cspace.setBounds(cb)

    # Callbacks capture only floats and tuples: no OMPL object, hence no C++ reference cycle.
    def is_valid(state) -> bool:
        x, y = state.getX(), state.getY()
        # NaN (a colliding step, see below) fails these comparisons.
        return xmin <= x <= xmax and ymin <= y <= ymax and not _in_obstacle(x, y, obs)

    propagate = kinematics.propagate

    def propagate_step(state, control, duration, result) -> None:
        x0, y0, yaw0 = state.getX(), state.getY(), state.getYaw()
        v, omega = control[0], control[1]
        x1, y1, yaw1 = propagate(x0, y0, yaw0, v, omega, duration)
        if not _step_clear(x0, y0, yaw0, v, omega, duration, x1, y1, bounds, obs):
            x1 = y1 = math.nan
        result.setXY(x1, y1)
        result.setYaw(yaw1 if yaw1 < math.pi else -math.pi)

    ss = oc.SimpleSetup(cspace)
    ss.setStateValidityChecker(is_valid)
    ss.setStatePropagator(propagate_step)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(step)
    si.setMinMaxControlDuration(min_steps, max_steps)

    st = space.allocState()
    st.setXY(start[0], start[1])
    # OMPL's SO2 bounds are [-pi, pi) and wrap_angle's range is (-pi, pi]: a start heading
    # of exactly pi would be an invalid start state.
    st.setYaw(start[2] if start[2] < math.pi else -math.pi)
    ss.setStartState(st)
    goal_yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
    goal_region = _PointGoal(si, goal[0], goal[1], goal_yaw, tolerance, v_min, omega_max,
                             bounds, obs)
    ss.setGoal(goal_region)
    planner = oc.RRT(si)
    planner.setGoalBias(goal_bias)
    ss.setPlanner(planner)

    # RRT evaluates the condition once per iteration, so counting calls is an exact,
    # machine-independent budget.
    calls = [0]

    def budget_spent() -> bool:
        calls[0] += 1
        return calls[0] > iterations

    ss.solve(ob.PlannerTerminationCondition(budget_spent))
    used = min(calls[0], iterations)

    raw: list[tuple[float, float, float]] = []
    ompl_states = np.asarray([start], dtype=float)
    exact = False
    if ss.haveSolutionPath():
        exact = ss.haveExactSolutionPath()
        path = ss.getSolutionPath()
        for i in range(path.getControlCount()):
            c = path.getControl(i)
            raw.append((c[0], c[1], path.getControlDuration(i)))
        ompl_states = np.asarray(
            [(s.getX(), s.getY(), s.getYaw())
             for s in (path.getState(i) for i in range(path.getStateCount()))], dtype=float)
    edges = _tree_edges(planner, si) if with_tree else np.zeros((0, 2, 2))
    return raw, ompl_states, exact, used, edges


def dubins_length(start: tuple[float, float, float], goal: tuple[float, float, float],
                  turning_radius: float) -> float:
    """Length of the shortest forward path of bounded curvature (Dubins) between two poses.

    Parameters
    ----------
    start, goal : (x, y, yaw)
    turning_radius : float
        Minimum turning radius, > 0 (``v / omega_max`` for the unicycle at speed ``v``).

    Returns
    -------
    float
        OMPL ``DubinsStateSpace`` distance.
    """
    s = _finite_tuple("start", start, 3)
    g = _finite_tuple("goal", goal, 3)
    turning_radius = _finite("turning_radius", turning_radius)
    if turning_radius <= 0:
        raise ValueError(f"turning_radius: must be > 0, got {turning_radius!r}")
    space = ob.DubinsStateSpace(turning_radius)
    a = space.allocState()
    b = space.allocState()
    a.setXY(s[0], s[1])
    a.setYaw(kinematics.wrap_angle(s[2]))
    b.setXY(g[0], g[1])
    b.setYaw(kinematics.wrap_angle(g[2]))
    out = float(space.distance(a, b))
    del a, b, space
    return out
