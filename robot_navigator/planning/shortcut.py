"""Greedy kinodynamic shortcutting of the RRT's control path (deterministic).

Steers of the same control set (:class:`~robot_navigator.planning.dubins.Steer`) replace pieces of the
path when they pass the RRT's own exact check and are not longer; see docs/PLANNING.md.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from robot_navigator import kinematics
from robot_navigator.planning.dubins import Control, Steer
from robot_navigator.planning.geometry import Bounds, Discs, Pose, chain_states, end_if_clear, escapable

__all__ = ["PASSES", "reached", "shortcut", "shortcut_passes"]

# Shortcutting passes at most: each pass runs on the previous one's path, whose turn and
# tangent points are new places to steer to. A third pass rarely changes anything.
PASSES = 3


class _PathNodes(NamedTuple):
    """The path's states at every propagation step.

    ``poses`` (P + 1, 3) from the start; ``length[i]`` the path length up to node i; ``where[i]`` =
    (control, steps done, steps in control) of the control node i ends a step of ((-1, 0, 0) for the
    start).
    """

    poses: list[Pose]
    length: list[float]
    where: list[tuple[int, int, int]]


class _Taken(NamedTuple):
    """A piece of the new path: its controls, the state it ends in, and the path node it replaces up to."""

    controls: list[Control]
    end: Pose
    node: int


def reached(state: Pose, aim: Sequence[float], heading: bool = False, tol: float = 1e-6) -> bool:
    """Whether a steer ended where it was aimed (a guard against degenerate closed forms;
    the chained end state, not the aim, is what the plan continues from)."""
    if math.hypot(state[0] - aim[0], state[1] - aim[1]) > tol:
        return False
    return not heading or abs(kinematics.wrap_angle(state[2] - aim[2])) <= tol


def _path_nodes(start: Pose, controls: np.ndarray, step: float) -> _PathNodes:
    nodes = [start]
    cum = [0.0]
    where: list[tuple[int, int, int]] = [(-1, 0, 0)]
    x, y, yaw = start
    for c, (v, omega, duration) in enumerate(controls):
        n = max(1, int(round(duration / step)))
        sub = duration / n
        for k in range(1, n + 1):
            x, y, yaw = kinematics.propagate(x, y, yaw, v, omega, sub)
            nodes.append((x, y, yaw))
            cum.append(cum[-1] + v * sub)
            where.append((c, k, n))
    return _PathNodes(nodes, cum, where)


def _good_point_end(end: Pose | None, point: Sequence[float], steer: Steer, bounds: Bounds,
                    obstacles: Discs) -> bool:
    """A steer to a point is usable: clear, ending at the point, and no dead end."""
    return (end is not None and reached(end, point)
            and escapable(end, steer.v_min, steer.omega_max, bounds, obstacles))


def _direct_steer(start: Pose, goal: tuple[float, float], steer: Steer, bounds: Bounds,
                  obstacles: Discs) -> list[Control]:
    """The shortest usable steer from ``start`` to the goal, or no controls."""
    for _, cand, _ in steer.to_point(start, goal):
        end = end_if_clear(start, cand, bounds, obstacles)
        if _good_point_end(end, goal, steer, bounds, obstacles):
            return cand
    return []


def _steer_to_points(cur: Pose, points: Sequence[Sequence[float]], remaining: float, rrt_exact: bool,
                     last: int, steer: Steer, bounds: Bounds, obstacles: Discs) -> _Taken | None:
    """Candidate 1: turn-then-straight to the goal (or the exact path's end), shortest usable first;
    not longer than ``remaining`` when the path is exact."""
    for point in points:
        for length, cand, _slow in steer.to_point(cur, point):
            end = end_if_clear(cur, cand, bounds, obstacles)
            if not _good_point_end(end, point, steer, bounds, obstacles):
                continue
            if not rrt_exact or length <= remaining + 1e-9:
                return _Taken(cand, end, last)
    return None


def _steer_to_later_node(cur: Pose, i: int, nodes: _PathNodes, node_poses: np.ndarray, steer: Steer,
                         bounds: Bounds, obstacles: Discs) -> _Taken | None:
    """Candidate 2: a Dubins word to a later path node, farthest first, each node's words shortest first,
    strictly shorter than the piece of path it replaces."""
    last = len(nodes.poses) - 1
    cum = nodes.length
    lengths, segs = steer.to_poses(cur, node_poses[i + 1:])
    for j in range(last, i, -1):
        budget = cum[j] - cum[i] - 1e-9
        row = lengths[j - i - 1]
        for w in np.argsort(row):  # NaN sorts last
            if not row[w] < budget:
                break
            cand = steer.word_controls(int(w), segs[j - i - 1, w])
            end = end_if_clear(cur, cand, bounds, obstacles)
            if end is not None and reached(end, nodes.poses[j], heading=True):
                return _Taken(cand, end, j)
    return None


def _rest_of_control(cur: Pose, i: int, nodes: _PathNodes, controls: np.ndarray, bounds: Bounds,
                     obstacles: Discs) -> _Taken | None:
    """Candidate 3: the rest of the path's control through node i, re-checked from ``cur``; None if the
    re-check fails."""
    c, k, n = nodes.where[i + 1]
    v, omega, duration = controls[c]
    # The rest of control c: from node i (k - 1 steps into it) to its end.
    rest = [(float(v), float(omega),
             float(duration) if k == 1 else float(duration) * (n - k + 1) / n)]
    end = end_if_clear(cur, rest, bounds, obstacles)
    if end is None:
        return None
    return _Taken(rest, end, i + n - k + 1)


def shortcut(start: Pose, controls: np.ndarray, goal: tuple[float, float], rrt_exact: bool, step: float,
             steer: Steer, bounds: Bounds, obstacles: Discs) -> list[Control] | None:
    """One pass of greedy kinodynamic shortcutting of a control path.

    From the current state, in order, the first valid candidate is taken:

    1. turn-then-straight to the goal point (and, if the path is exact, to the path's
       end point), not longer than what remains of the path when the path is exact, and
       ending where a full circle at v_min is free (see
       :func:`~robot_navigator.planning.geometry.escapable`); the shortest valid one, turning at
       v_max or at v_min;
    2. a Dubins word to a later state of the path (every propagation step is a candidate),
       farthest first, each end's words shortest first, strictly shorter than the part of
       the path it replaces;
    3. otherwise the rest of the path's current control, re-checked from the current state.

    Parameters
    ----------
    start : (x, y, yaw)
    controls : ndarray, shape (K, 3)
        The path, rows ``(v, omega, duration)``.
    goal : (x, y)
    rrt_exact : bool
        Whether the path ends in the goal disc.
    step : float
        Propagation step; every step end of the path is a candidate end.

    Returns
    -------
    list of (v, omega, duration) or None
        The new controls, or None when a re-check fails (the caller keeps the path).
    """
    nodes = _path_nodes(start, controls, step)
    node_poses = np.asarray(nodes.poses, dtype=float)
    last = len(nodes.poses) - 1
    points = [goal] + ([tuple(nodes.poses[last][:2])] if rrt_exact else [])
    if last == 0:
        # The RRT found no motion at all: only the direct steer can help.
        return _direct_steer(start, goal, steer, bounds, obstacles)
    out: list[Control] = []
    cur, i = start, 0
    while i < last:
        remaining = nodes.length[last] - nodes.length[i]
        taken = _steer_to_points(cur, points, remaining, rrt_exact, last, steer, bounds, obstacles)
        if taken is None:
            taken = _steer_to_later_node(cur, i, nodes, node_poses, steer, bounds, obstacles)
        if taken is None:
            taken = _rest_of_control(cur, i, nodes, controls, bounds, obstacles)
            if taken is None:
                return None
        out.extend(taken.controls)
        cur, i = taken.end, taken.node
    return out


def shortcut_passes(start: Pose, controls: np.ndarray, goal: tuple[float, float], *, rrt_exact: bool,
                    goal_tolerance: float, step: float, steer: Steer, bounds: Bounds,
                    obstacles: Discs) -> tuple[np.ndarray, str]:
    """Up to :data:`PASSES` passes of :func:`shortcut`, each on the previous pass's path, until one
    changes nothing.

    Parameters
    ----------
    controls : ndarray, shape (K, 3)
        The RRT's path.

    Returns
    -------
    controls : ndarray, shape (K', 3)
    method : str
        ``"rrt+shortcut"`` if some pass changed the path, else ``"rrt"`` (``controls`` unchanged).
    """
    gx, gy = goal
    method = "rrt"
    path_exact = rrt_exact
    for _ in range(PASSES):
        short = shortcut(start, controls, goal, path_exact, step, steer, bounds, obstacles)
        if short is None:
            break
        short_c = np.asarray(short, dtype=float).reshape(-1, 3)
        if short_c.shape == controls.shape and np.array_equal(short_c, controls):
            break
        controls, method = short_c, "rrt+shortcut"
        end = tuple(chain_states(start, controls)[-1])
        path_exact = (math.hypot(end[0] - gx, end[1] - gy) <= goal_tolerance
                      and escapable(end, steer.v_min, steer.omega_max, bounds, obstacles))
    return controls, method
