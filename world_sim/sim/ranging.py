"""What the robot hears: the sensors within R_r, as relative positions in its body frame.

This is the only door through which sensor positions reach the navigator, and it only ever passes
offsets from the robot, rotated into the robot's body frame and blurred by the localisation noise d
(independent Gaussian per axis, §5). Failed sensors are silent, and so are sensors in a radio shadow:
with ``blockers`` (the obstacle discs under ``obstacles_block_radio``) a sensor whose segment to the robot
crosses a disc is not heard (:func:`world_sim.sim.shadows.segments_blocked`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from world_sim.sim.shadows import NO_DISCS, segments_blocked

__all__ = ["Heard", "hear_sensors"]


@dataclass(frozen=True)
class Heard:
    """The robot's view of its neighbourhood.

    Attributes
    ----------
    rel : ndarray, shape (M, 2)
        Sensor positions relative to the robot, body frame, with noise.
    beliefs : ndarray, shape (M,)
    ids : ndarray of int, shape (M,)
        Sensor ids (for the trace and the ROS messages; the navigator does not use them).
    """

    rel: np.ndarray
    beliefs: np.ndarray
    ids: np.ndarray


def hear_sensors(positions: np.ndarray, beliefs: np.ndarray, alive: np.ndarray,
                 pose: tuple[float, float, float], *, robot_range: float, noise: float,
                 rng: np.random.Generator, blockers: np.ndarray = NO_DISCS) -> Heard:
    """The sensors within ``robot_range`` of the robot at ``pose``.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
        World-frame sensor positions.
    beliefs : ndarray, shape (N,)
    alive : ndarray of bool, shape (N,)
    pose : (x, y, yaw)
        The robot's true pose, world frame.
    noise : float
        sigma per axis of the relative positions (0: exact).
    blockers : ndarray, shape (K, 3)
        Discs (x, y, r) the robot cannot hear through (none: every sensor in range is heard).
    """
    x, y, yaw = pose
    ids = np.asarray(sorted(cKDTree(positions).query_ball_point((x, y), robot_range)), dtype=np.intp)
    ids = ids[alive[ids]] if ids.size else ids
    if len(blockers) and ids.size:
        # Before the noise is drawn: the draws then depend on the sensors heard, as they do without shadows.
        ids = ids[~segments_blocked(positions[ids], np.broadcast_to((x, y), (ids.size, 2)), blockers)]
    offset = positions[ids] - np.array([x, y])
    c, s = np.cos(yaw), np.sin(yaw)
    rel = np.column_stack([c * offset[:, 0] + s * offset[:, 1], -s * offset[:, 0] + c * offset[:, 1]])
    if noise > 0 and ids.size:
        rel = rel + rng.normal(0.0, noise, size=rel.shape)
    return Heard(rel=rel.reshape(-1, 2), beliefs=np.asarray(beliefs, dtype=float)[ids], ids=ids)
