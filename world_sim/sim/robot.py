"""The robot's physics in the world: executing a control sequence with Eq. 9, epoch by epoch.

The world moves the robot along the controls it was sent, with the exact closed form, while the sensors
keep walking and gossiping: a leg of duration T lasts ceil(T / epoch_duration) epochs (at least one).
The mission ends at the first point of the leg within epsilon of the target; the robot stops there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robot_navigator.kinematics import rollout

__all__ = ["Leg", "drive"]


@dataclass(frozen=True)
class Leg:
    """One executed leg.

    Attributes
    ----------
    trajectory : ndarray, shape (P, 3)
        (x, y, yaw) at every propagation step, the start included, world frame.
    epochs : int
        Epochs the leg took.
    reached : bool
        Whether the leg came within epsilon of the target (the trajectory then ends there).
    duration : float
        Time driven, in time units.
    """

    trajectory: np.ndarray
    epochs: int
    reached: bool
    duration: float


def drive(pose: tuple[float, float, float], controls: np.ndarray, *, step: float, epoch_duration: float,
          target: tuple[float, float], epsilon: float) -> Leg:
    """Execute ``controls`` (rows v, omega, duration) from ``pose``; see the module docstring."""
    controls = np.asarray(controls, dtype=float).reshape(-1, 3)
    traj = rollout(tuple(pose), controls, step)
    # Time stamps of the samples: rollout splits each control into equal sub-steps.
    times = [0.0]
    t = 0.0
    for _, _, duration in controls:
        n = max(1, int(math.ceil(duration / step - 1e-9)))
        times.extend(t + duration * i / n for i in range(1, n + 1))
        t += duration
    times = np.asarray(times)
    d = np.hypot(traj[:, 0] - target[0], traj[:, 1] - target[1])
    hit = np.flatnonzero(d <= epsilon)
    reached = bool(hit.size)
    if reached:
        traj, times = traj[: hit[0] + 1], times[: hit[0] + 1]
    duration = float(times[-1])
    epochs = max(1, int(math.ceil(duration / epoch_duration - 1e-9)))
    return Leg(trajectory=traj, epochs=epochs, reached=reached, duration=duration)
