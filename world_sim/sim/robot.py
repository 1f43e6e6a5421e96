"""The robot's physics in the world: executing a control sequence with Eq. 9, epoch by epoch.

The world moves the robot along the controls it was sent, with the exact closed form, while the sensors
keep walking and gossiping: a leg of duration T lasts ceil(T / epoch_duration) epochs (at least one).
The leg ends at the first point within epsilon of the target; the robot stops there. With several or
moving targets (``targets``) the leg ends at the first point within epsilon of any of them, each judged at
where it is in the epoch that point falls in.

With a :class:`Motion` (the scenario keys ``actuation_noise``, ``odometry_noise``, ``tracking``) a leg is
driven control period by control period (the samples of :func:`robot_navigator.kinematics.rollout`, at
most ``plan_step`` long). The plan's states, rolled out from the robot's odometry pose, are the reference.
Each period the robot's onboard controller commands (v, omega): the plan's own control (``open_loop``,
the paper) or Kanayama's tracker on the odometry estimate (``closed_loop``,
:func:`robot_navigator.tracking.track_command`). The world executes the command with relative errors,
``v (1 + actuation_noise n1)`` and ``omega + actuation_noise omega_max n2`` (the turn rate's error relative to
the robot's greatest turn rate, so that a commanded straight line drifts too), and moves the true pose by
that; the odometry measures the executed increments with relative errors ``odometry_noise`` each and
dead-reckons (:func:`robot_navigator.odometry.odometry_update`). n1 .. n4 are standard normal, drawn once
per leg from the mission's ``actuation`` and ``odometry`` streams, and only when their noise is > 0.
With ``landmark_range`` > 0 the robot also sees, each period, every obstacle disc of its map whose edge is
within that range of its true position: the disc's centre relative to the robot (its frame), with an error
of ``landmark_noise`` on each component, drawn from the mission's ``landmark`` stream (a leg's draws at
once, one pair per period and disc, only then); the odometry corrects itself with each
(:func:`robot_navigator.odometry.landmark_update`). Discs do not hide one another from this sensor.
Without a Motion, or with none of the keys set, the leg is the plan rolled out exactly, as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robot_navigator.kinematics import propagate, rollout
from robot_navigator.odometry import landmark_update, odometry_update
from robot_navigator.tracking import gains_for, track_command

__all__ = ["Leg", "Motion", "drive"]


@dataclass(frozen=True)
class Motion:
    """How the robot's motion departs from its plan (the scenario keys of the module docstring).

    ``actuation_rng`` and ``odometry_rng`` are the mission's streams (:class:`world_sim.sim.setup.Streams`);
    each is drawn from only when its noise is > 0.
    """

    tracking: str
    actuation_noise: float
    odometry_noise: float
    v_min: float
    v_max: float
    omega_max: float
    actuation_rng: np.random.Generator | None = None
    odometry_rng: np.random.Generator | None = None
    #: The map's discs (x, y, r), shape (K, 3), seen within ``landmark_range`` (0: never).
    landmarks: np.ndarray | None = None
    landmark_range: float = 0.0
    landmark_noise: float = 1.0
    landmark_rng: np.random.Generator | None = None

    def __post_init__(self) -> None:
        if self.actuation_noise > 0 and self.actuation_rng is None:
            raise ValueError("actuation_rng: needed when actuation_noise > 0")
        if self.odometry_noise > 0 and self.odometry_rng is None:
            raise ValueError("odometry_rng: needed when odometry_noise > 0")
        if self.sees_landmarks and self.landmark_rng is None:
            raise ValueError("landmark_rng: needed when landmark_range > 0")

    @property
    def sees_landmarks(self) -> bool:
        """Whether the odometry is corrected by discs it sees (a range, discs, and an error to correct)."""
        return (self.landmark_range > 0 and self.landmarks is not None and len(self.landmarks) > 0
                and self.odometry_noise > 0)

    @property
    def ideal(self) -> bool:
        """The paper's robot: open loop, exact motion and odometry."""
        return self.tracking == "open_loop" and self.actuation_noise == 0 and self.odometry_noise == 0


@dataclass(frozen=True)
class Leg:
    """One executed leg.

    Attributes
    ----------
    trajectory : ndarray, shape (P, 3)
        True (x, y, yaw) at every propagation step, the start included, world frame.
    epochs : int
        Epochs the leg took.
    reached : bool
        Whether the leg came within epsilon of the target (the trajectory then ends there).
    duration : float
        Time driven, in time units.
    target : int or None
        Which of the ``targets`` given to :func:`drive` was reached (0 with one ``target``).
    odometry : ndarray, shape (P, 3)
        The odometry estimate at the same samples (odometry frame; ``trajectory`` itself when exact).
    reference : ndarray, shape (P, 3)
        The plan's states at the same samples (odometry frame; ``trajectory`` itself when ideal).
    odometry_cov : ndarray, shape (3, 3)
        The odometry's covariance at the end of the leg.
    """

    trajectory: np.ndarray
    epochs: int
    reached: bool
    duration: float
    target: int | None = None
    odometry: np.ndarray | None = None
    reference: np.ndarray | None = None
    odometry_cov: np.ndarray | None = None


def _sample_times(controls: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Time stamps of the rollout's samples, shape (P,), and the control row of each period, shape (P-1,)."""
    times, rows = [0.0], []
    t = 0.0
    for k, (_, _, duration) in enumerate(controls):
        n = max(1, int(math.ceil(duration / step - 1e-9)))
        times.extend(t + duration * i / n for i in range(1, n + 1))
        rows.extend([k] * n)
        t += duration
    return np.asarray(times), np.asarray(rows, dtype=np.intp)


def drive(pose: tuple[float, float, float], controls: np.ndarray, *, step: float, epoch_duration: float,
          target: tuple[float, float] | None = None, epsilon: float, targets: np.ndarray | None = None,
          motion: Motion | None = None,
          odometry: tuple[tuple[float, float, float], np.ndarray] | None = None) -> Leg:
    """Execute ``controls`` (rows v, omega, duration) from the true ``pose``; see the module docstring.

    Parameters
    ----------
    target : (x, y)
        The one target, standing still.
    targets : ndarray, shape (E, K, 2), instead of ``target``
        Row j: where K targets are in the leg's epoch j + 1 (the last row also holds for later epochs).
        A point at time t falls in epoch ceil(t / epoch_duration) (the start in the first).
    odometry : ((x, y, yaw), ndarray of shape (3, 3)), optional
        The robot's estimate (pose, covariance) at the start, where the plan starts; None: exact
        (``pose``, zeros).
    """
    if (target is None) == (targets is None):
        raise ValueError("target, targets: give exactly one")
    controls = np.asarray(controls, dtype=float).reshape(-1, 3)
    odo_pose, cov = (tuple(pose), np.zeros((3, 3))) if odometry is None else (tuple(odometry[0]), odometry[1])
    times, rows = _sample_times(controls, step)
    if motion is None or motion.ideal:
        # Exact motion and odometry: the estimate is the true pose, and so is the plan's reference.
        traj = rollout(tuple(pose), controls, step)
        odo = ref = traj
    else:
        ref = rollout(odo_pose, controls, step)
        traj, odo, cov = _noisy(pose, odo_pose, cov, controls, ref, times, rows, motion)
    if targets is None:
        d = np.hypot(traj[:, 0] - target[0], traj[:, 1] - target[1])
        hit = np.flatnonzero(d <= epsilon)
        which = 0 if hit.size else None
    else:
        hit, which = _first_arrival(traj, times, np.asarray(targets, dtype=float), epoch_duration, epsilon)
    reached = bool(hit.size)
    if reached:
        end = hit[0] + 1
        traj, times, odo, ref = traj[:end], times[:end], odo[:end], ref[:end]
    duration = float(times[-1])
    epochs = max(1, int(math.ceil(duration / epoch_duration - 1e-9)))
    return Leg(trajectory=traj, epochs=epochs, reached=reached, duration=duration, target=which, odometry=odo,
               reference=ref, odometry_cov=cov)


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


def _noisy(pose, odo_pose, cov, controls, ref, times, rows, m: Motion):
    """The true and odometry samples, shape (P, 3) each, and the final covariance, of a noisy leg."""
    periods = len(rows)
    act = m.actuation_rng.standard_normal((periods, 2)) if m.actuation_noise > 0 else np.zeros((periods, 2))
    meas = m.odometry_rng.standard_normal((periods, 2)) if m.odometry_noise > 0 else np.zeros((periods, 2))
    if m.sees_landmarks:
        discs = np.asarray(m.landmarks, dtype=float).reshape(-1, 3)
        seen_error = m.landmark_noise * m.landmark_rng.standard_normal((periods, len(discs), 2))
    gains = gains_for(v_max=m.v_max, omega_max=m.omega_max)
    true, odo = tuple(pose), odo_pose
    traj, odos = [true], [odo]
    for i in range(periods):
        dt = times[i + 1] - times[i]
        v_ref, w_ref = controls[rows[i], 0], controls[rows[i], 1]
        if m.tracking == "closed_loop":
            v, w = track_command(odo, tuple(ref[i]), v_ref, w_ref, gains=gains, v_min=m.v_min, v_max=m.v_max,
                                 omega_max=m.omega_max)
        else:
            v, w = v_ref, w_ref
        # Increments of the executed motion over the period (the true pose moves by exactly these).
        ds = v * (1.0 + m.actuation_noise * act[i, 0]) * dt
        dyaw = (w + m.actuation_noise * m.omega_max * act[i, 1]) * dt
        true = propagate(*true, ds, dyaw, 1.0)
        odo, cov = odometry_update(odo, cov, ds * (1.0 + m.odometry_noise * meas[i, 0]),
                                   dyaw + m.odometry_noise * abs(dyaw) * meas[i, 1], odometry_noise=m.odometry_noise)
        if m.sees_landmarks:
            odo, cov = _see_landmarks(true, odo, cov, discs, seen_error[i], m)
        traj.append(true)
        odos.append(odo)
    return np.asarray(traj, dtype=float), np.asarray(odos, dtype=float), cov


def _see_landmarks(true, odo, cov, discs: np.ndarray, error: np.ndarray, m: Motion):
    """The odometry corrected by every disc whose edge is within ``landmark_range`` of the true pose."""
    x, y, yaw = true
    c, s = math.cos(yaw), math.sin(yaw)
    for j, (cx, cy, r) in enumerate(discs):
        dx, dy = cx - x, cy - y
        if math.hypot(dx, dy) - r > m.landmark_range:
            continue
        offset = (c * dx + s * dy + error[j, 0], -s * dx + c * dy + error[j, 1])
        odo, cov = landmark_update(odo, cov, offset, (cx, cy), noise=m.landmark_noise)
    return odo, cov
