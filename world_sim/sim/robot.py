"""The robot's physics in the world: executing a control sequence with Eq. 9, epoch by epoch.

The world moves the robot along the controls it was sent, with the exact closed form, while the sensors
keep walking and gossiping: a leg of duration T lasts ceil(T / epoch_duration) epochs (at least one).
The leg ends at the first point within epsilon of the target; the robot stops there. With several or
moving targets (``targets``) the leg ends at the first point within epsilon of any of them, each judged at
where it is in the epoch that point falls in.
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
    target : int or None
        Which of the ``targets`` given to :func:`drive` was reached (0 with one ``target``).
    """

    trajectory: np.ndarray
    epochs: int
    reached: bool
    duration: float
    target: int | None = None


def drive(pose: tuple[float, float, float], controls: np.ndarray, *, step: float, epoch_duration: float,
          target: tuple[float, float] | None = None, epsilon: float, targets: np.ndarray | None = None) -> Leg:
    """Execute ``controls`` (rows v, omega, duration) from ``pose``; see the module docstring.

    Parameters
    ----------
    target : (x, y)
        The one target, standing still.
    targets : ndarray, shape (E, K, 2), instead of ``target``
        Row j: where K targets are in the leg's epoch j + 1 (the last row also holds for later epochs).
        A point at time t falls in epoch ceil(t / epoch_duration) (the start in the first).
    """
    if (target is None) == (targets is None):
        raise ValueError("target, targets: give exactly one")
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
    which = None
    if targets is None:
        d = np.hypot(traj[:, 0] - target[0], traj[:, 1] - target[1])
        hit = np.flatnonzero(d <= epsilon)
        which = 0 if hit.size else None
    else:
        hit, which = _first_arrival(traj, times, np.asarray(targets, dtype=float), epoch_duration, epsilon)
    reached = bool(hit.size)
    if reached:
        traj, times = traj[: hit[0] + 1], times[: hit[0] + 1]
    duration = float(times[-1])
    epochs = max(1, int(math.ceil(duration / epoch_duration - 1e-9)))
    return Leg(trajectory=traj, epochs=epochs, reached=reached, duration=duration, target=which)


def _first_arrival(traj: np.ndarray, times: np.ndarray, targets: np.ndarray, epoch_duration: float,
                   epsilon: float) -> tuple[np.ndarray, int | None]:
    """The samples within epsilon of a target in their epoch, and the nearest such target at the first."""
    if targets.ndim != 3 or targets.shape[2] != 2 or not targets.shape[0] or not targets.shape[1]:
        raise ValueError(f"targets: expected shape (E, K, 2), got {targets.shape}")
    epoch = np.ceil(times / epoch_duration - 1e-9).astype(np.intp) - 1
    where = targets[np.clip(epoch, 0, targets.shape[0] - 1)]  # (P, K, 2)
    d = np.hypot(traj[:, None, 0] - where[:, :, 0], traj[:, None, 1] - where[:, :, 1])
    near = d <= epsilon
    hit = np.flatnonzero(near.any(axis=1))
    if not hit.size:
        return hit, None
    return hit, int(np.argmin(np.where(near[hit[0]], d[hit[0]], np.inf)))
