"""The robot's odometry: dead reckoning from measured increments, and the covariance it carries.

Per control period the odometry measures how far the robot drove and how much it turned, ``(ds, dyaw)``,
with relative errors of standard deviation ``odometry_noise`` on each (the model of wheel-scale and
wheel-base errors: an error in proportion to the increment). It integrates them with the unicycle's
exact arc (:func:`robot_navigator.kinematics.propagate`) and propagates its pose covariance as an
extended Kalman filter's prediction step does (Thrun, Burgard and Fox, *Probabilistic Robotics*, 2005,
§5.4: ``P <- F P F' + G Q G'``, linearised at the arc's mid heading). With no correction (GPS-denied:
no absolute fix), the covariance only grows; :func:`position_sigma` is what the planner inflates the
obstacle discs by (:func:`robot_navigator.tracking.inflation`).

A robot that sees its map's obstacle discs (the ``landmark_range`` scenario key: a range sensor that finds
a disc of known radius and reports where its centre is, relative to the robot) corrects the estimate with
:func:`landmark_update`, the extended Kalman filter's update step for a known landmark (Thrun et al.,
§7.4, with the offset in the robot's frame instead of range and bearing). Only what the robot measures
relative to itself enters it: no absolute position.

This is what the robot can know: its own increments, what it sees of its own map, and its own noise
models, never the true pose.
"""

from __future__ import annotations

import math

import numpy as np

from robot_navigator.kinematics import propagate

__all__ = ["odometry_update", "landmark_update", "position_sigma", "predicted_sigma"]


def odometry_update(pose: tuple[float, float, float], cov: np.ndarray, ds: float, dyaw: float, *,
                    odometry_noise: float) -> tuple[tuple[float, float, float], np.ndarray]:
    """Dead-reckon one measured increment.

    Parameters
    ----------
    pose : (x, y, yaw)
        The odometry estimate before the increment.
    cov : ndarray, shape (3, 3)
        Its covariance.
    ds, dyaw : float
        The measured distance and turn of the increment.
    odometry_noise : float
        Relative standard deviation of each measured increment.

    Returns
    -------
    pose : (x, y, yaw)
    cov : ndarray, shape (3, 3)
    """
    cov = np.asarray(cov, dtype=float)
    if cov.shape != (3, 3):
        raise ValueError(f"cov: expected shape (3, 3), got {cov.shape}")
    if not odometry_noise >= 0:
        raise ValueError(f"odometry_noise: must be >= 0, got {odometry_noise!r}")
    x, y, yaw = pose
    new = propagate(x, y, yaw, ds, dyaw, 1.0)
    if odometry_noise == 0:
        return new, cov
    mid = yaw + 0.5 * dyaw
    c, s = math.cos(mid), math.sin(mid)
    f = np.array([[1.0, 0.0, -ds * s], [0.0, 1.0, ds * c], [0.0, 0.0, 1.0]])
    g = np.array([[c, -0.5 * ds * s], [s, 0.5 * ds * c], [0.0, 1.0]])
    q = np.diag([(odometry_noise * ds) ** 2, (odometry_noise * dyaw) ** 2])
    return new, f @ cov @ f.T + g @ q @ g.T


def landmark_update(pose: tuple[float, float, float], cov: np.ndarray, offset: tuple[float, float],
                    centre: tuple[float, float], *, noise: float) -> tuple[tuple[float, float, float], np.ndarray]:
    """Correct the estimate with one landmark seen relative to the robot (an EKF update).

    Parameters
    ----------
    pose : (x, y, yaw)
        The odometry estimate.
    cov : ndarray, shape (3, 3)
        Its covariance.
    offset : (forward, left)
        Where the landmark was measured, in the robot's frame.
    centre : (x, y)
        Where the landmark is on the robot's map.
    noise : float
        Standard deviation of each component of ``offset`` (> 0).

    Returns
    -------
    pose : (x, y, yaw)
    cov : ndarray, shape (3, 3)
        Updated in Joseph form, so it stays symmetric and positive semi-definite.
    """
    cov = np.asarray(cov, dtype=float)
    if cov.shape != (3, 3):
        raise ValueError(f"cov: expected shape (3, 3), got {cov.shape}")
    if not (noise > 0 and math.isfinite(noise)):
        raise ValueError(f"noise: must be > 0 and finite, got {noise!r}")
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = centre[0] - x, centre[1] - y
    predicted = np.array([c * dx + s * dy, -s * dx + c * dy])
    h = np.array([[-c, -s, predicted[1]], [s, -c, -predicted[0]]])
    r = noise ** 2 * np.eye(2)
    gain = cov @ h.T @ np.linalg.inv(h @ cov @ h.T + r)
    step = gain @ (np.asarray(offset, dtype=float) - predicted)
    keep = np.eye(3) - gain @ h
    new_cov = keep @ cov @ keep.T + gain @ r @ gain.T
    new_yaw = math.atan2(math.sin(yaw + step[2]), math.cos(yaw + step[2]))
    return (float(x + step[0]), float(y + step[1]), new_yaw), 0.5 * (new_cov + new_cov.T)


def position_sigma(cov: np.ndarray) -> float:
    """sqrt(P_xx + P_yy) of a pose covariance, shape (3, 3): the odometry's position error, one sigma."""
    cov = np.asarray(cov, dtype=float)
    if cov.shape != (3, 3):
        raise ValueError(f"cov: expected shape (3, 3), got {cov.shape}")
    return float(math.sqrt(max(cov[0, 0] + cov[1, 1], 0.0)))


def predicted_sigma(pose: tuple[float, float, float], cov: np.ndarray, controls: np.ndarray, *, step: float,
                    odometry_noise: float) -> float:
    """The largest :func:`position_sigma` the odometry will have along ``controls`` driven from ``pose``.

    The covariance propagated over the planned increments (each control split as the world drives it,
    into equal periods of at most ``step``), as :func:`odometry_update` will propagate it over the
    measured ones: what the robot can predict of its odometry's error over a leg before driving it.

    Parameters
    ----------
    cov : ndarray, shape (3, 3)
        The covariance at ``pose``.
    controls : ndarray, shape (K, 3)
        Rows (v, omega, duration).
    """
    controls = np.asarray(controls, dtype=float).reshape(-1, 3)
    best = position_sigma(cov)
    for v, omega, duration in controls:
        n = max(1, int(math.ceil(duration / step - 1e-9)))
        dt = duration / n
        for _ in range(n):
            pose, cov = odometry_update(pose, cov, v * dt, omega * dt, odometry_noise=odometry_noise)
        best = max(best, position_sigma(cov))
    return best
