"""Several targets: which the robot has visited, when, after how much path, and the tour it could have driven.

The mission core keeps one :class:`TargetBook` when the scenario has ``targets`` or moving targets. The
world judges the visits (the navigator never learns where a target is): target k is visited at the first
point of a leg within epsilon of where k is in that epoch; a visited target is never a goal again, and the
mission succeeds when every target is visited. :func:`shortest_tour` is the yardstick of the path: the
shortest straight-line tour a robot that knew the targets would drive.

Nothing here imports rclpy.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

__all__ = ["TargetBook", "shortest_tour", "MAX_TOUR_TARGETS"]

#: Beyond this many targets :func:`shortest_tour` gives None (brute force over K! orders).
MAX_TOUR_TARGETS = 8


def shortest_tour(start: Any, targets: Any, *, epsilon: float) -> float | None:
    """The shortest straight-line tour from ``start`` through every target, ending on the last one's ε circle.

    Brute force over the K! visiting orders of the straight-line distances between the start and the
    targets' centres, less ``epsilon`` for the last leg (the mission ends within ε of it); for one target
    it is the straight line of :func:`world_sim.mission.summary.path_metrics`. Intermediate targets are
    visited at their centres, so this is a slight over-estimate of the true optimum by at most 2ε per
    intermediate target.

    Parameters
    ----------
    start : array-like, shape (2,)
    targets : array-like, shape (K, 2)
        K <= :data:`MAX_TOUR_TARGETS`; more gives None.
    """
    p0 = np.asarray(start, dtype=float).reshape(2)
    pts = np.asarray(targets, dtype=float).reshape(-1, 2)
    k = pts.shape[0]
    if k == 0:
        raise ValueError("targets: expected at least one target")
    if k > MAX_TOUR_TARGETS:
        return None
    nodes = np.vstack([p0, pts])
    dist = np.linalg.norm(nodes[:, None, :] - nodes[None, :, :], axis=2)
    best = math.inf
    for order in itertools.permutations(range(1, k + 1)):
        path = np.array((0, *order))
        best = min(best, float(dist[path[:-1], path[1:]].sum()))
    return max(best - epsilon, 0.0)


class TargetBook:
    """Per-target bookkeeping of one mission.

    Parameters
    ----------
    starts : array-like, shape (K, 2)
        Where the targets start.
    """

    def __init__(self, starts: Any) -> None:
        self.starts = np.asarray(starts, dtype=float).reshape(-1, 2)
        k = self.starts.shape[0]
        if k == 0:
            raise ValueError("starts: expected at least one target")
        #: Per target: the epoch it was visited in, or None.
        self.visited_epoch: list[int | None] = [None] * k
        #: Per target: the robot's path length when it arrived, or None.
        self.path_length: list[float | None] = [None] * k
        #: Per target: where it was when visited, or None.
        self.visited_at: list[list[float] | None] = [None] * k

    @property
    def k(self) -> int:
        return self.starts.shape[0]

    @property
    def unvisited(self) -> tuple[int, ...]:
        """The ids of the targets not visited yet, ascending."""
        return tuple(i for i, e in enumerate(self.visited_epoch) if e is None)

    @property
    def done(self) -> bool:
        """Every target visited."""
        return all(e is not None for e in self.visited_epoch)

    def visit(self, target: int, *, epoch: int, path_length: float, position: Any) -> None:
        """Target ``target`` was reached in ``epoch`` after ``path_length`` of path, where it stood at ``position``."""
        if not 0 <= target < self.k:
            raise ValueError(f"target: must be in [0, {self.k - 1}], got {target!r}")
        if self.visited_epoch[target] is not None:
            raise ValueError(f"target: {target} was visited already (epoch {self.visited_epoch[target]})")
        self.visited_epoch[target] = int(epoch)
        self.path_length[target] = float(path_length)
        p = np.asarray(position, dtype=float).reshape(2)
        self.visited_at[target] = [float(p[0]), float(p[1])]

    def nearest_unvisited(self, pose: Any, positions: np.ndarray) -> float:
        """Distance from ``pose`` to the nearest unvisited target at ``positions`` (K, 2); all when none is left."""
        ids = list(self.unvisited) or list(range(self.k))
        d = np.hypot(positions[ids, 0] - float(pose[0]), positions[ids, 1] - float(pose[1]))
        return float(d.min())

    def entries(self) -> list[dict[str, Any]]:
        """results.json's ``targets``: per target its start, the epoch it was visited, the path to it."""
        return [{"start": [float(x), float(y)], "visited_epoch": e, "path_length": length, "visited_at": at}
                for (x, y), e, length, at in zip(self.starts.tolist(), self.visited_epoch, self.path_length,
                                                  self.visited_at)]

    def summarise(self, out: dict[str, Any], *, robot_start: Any, epsilon: float, final_distance: float) -> None:
        """Fill results.json's target fields in ``out`` (in place).

        ``targets`` (:meth:`entries`), ``targets_visited``, ``shortest_tour``; ``straight_line`` becomes the
        shortest tour and ``path_ratio`` the path against it (for one target, what they always were).
        """
        tour = shortest_tour(robot_start, self.starts, epsilon=epsilon)
        out["targets"] = self.entries()
        out["targets_visited"] = sum(e is not None for e in self.visited_epoch)
        out["shortest_tour"] = tour
        if tour is not None:
            out["straight_line"] = tour
            out["path_ratio"] = out["path_length"] / tour if tour > 0 else None
        out["final_distance"] = float(final_distance)
