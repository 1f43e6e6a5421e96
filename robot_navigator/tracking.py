"""The robot's onboard trajectory tracker: Kanayama et al. (1990), and the obstacle inflation it needs.

Kanayama, Kimura, Miyazaki and Noguchi, "A stable tracking control method for an autonomous mobile
robot", IEEE ICRA 1990, pp. 384-389. With the posture error of the reference ``(x_r, y_r, yaw_r)`` seen
from the robot's own estimate ``(x, y, yaw)`` in the robot's frame,

    e_x =  cos(yaw) (x_r - x) + sin(yaw) (y_r - y)
    e_y = -sin(yaw) (x_r - x) + cos(yaw) (y_r - y)
    e_yaw = yaw_r - yaw,

the command is

    v     = v_r cos(e_yaw) + K_x e_x
    omega = omega_r + v_r (K_y e_y + K_yaw sin(e_yaw)),

for which Kanayama et al. show V = (e_x^2 + e_y^2) / 2 + (1 - cos e_yaw) / K_y is a Lyapunov function
(dV/dt = -K_x e_x^2 - v_r K_yaw sin^2(e_yaw) / K_y <= 0, without saturation). Here the command is then
clipped to the robot's limits ``[v_min, v_max]`` and ``[-omega_max, omega_max]``, so the tracker never asks
for a motion the robot cannot make (and the guarantee is the unsaturated one's only while the limits are
not reached). The gains come from the robot's limits: the linearised lateral error obeys
``e_y'' = -v_r^2 K_y e_y - v_r K_yaw e_y'``; ``K_y = (omega_n / v_max)^2`` and ``K_yaw = 2 omega_n / v_max``
make it critically damped at the natural frequency ``omega_n = omega_max`` (the robot's own turn rate),
and ``K_x = omega_n`` gives the along-track error the same time constant.

The tracker sees only the odometry estimate (the robot cannot know its true pose), so it removes the
error of the executed motion (``actuation_noise``) but not the odometry's own drift: that shows up as the
map being off, and :func:`inflation` covers both.

Pure functions, no rclpy; world_sim's :func:`world_sim.sim.robot.drive` calls :func:`track_command` at
every control period of a leg, in ``swarmnav run`` and ``swarmnav launch`` alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["TRACKING_MODES", "Gains", "gains_for", "track_command", "tracking_sigma", "inflation",
           "INFLATION_SIGMAS"]

#: Values of the ``tracking`` scenario key.
TRACKING_MODES = ("open_loop", "closed_loop")
#: The inflation is this many standard deviations of the robot's position error (see :func:`inflation`).
INFLATION_SIGMAS = 3.0


@dataclass(frozen=True)
class Gains:
    """Kanayama's gains K_x (1/time), K_y (1/length^2), K_yaw (1/length)."""

    k_x: float
    k_y: float
    k_yaw: float


def gains_for(*, v_max: float, omega_max: float) -> Gains:
    """The gains of the module docstring: critically damped at omega_n = omega_max."""
    if not v_max > 0:
        raise ValueError(f"v_max: must be > 0, got {v_max!r}")
    if not omega_max > 0:
        raise ValueError(f"omega_max: must be > 0, got {omega_max!r}")
    wn = omega_max
    return Gains(k_x=wn, k_y=(wn / v_max) ** 2, k_yaw=2.0 * wn / v_max)


def track_command(pose: tuple[float, float, float], ref: tuple[float, float, float], v_ref: float,
                  omega_ref: float, *, gains: Gains, v_min: float, v_max: float, omega_max: float
                  ) -> tuple[float, float]:
    """Kanayama's command (v, omega) from the estimate ``pose`` toward the reference ``ref``, clipped.

    Parameters
    ----------
    pose, ref : (x, y, yaw)
        The robot's estimate (odometry) and the reference posture at the same time.
    v_ref, omega_ref : float
        The reference's speed and turn rate (the plan's control at that time).

    Returns
    -------
    (v, omega) : tuple of float
        Within ``[v_min, v_max]`` and ``[-omega_max, omega_max]``.
    """
    x, y, yaw = pose
    xr, yr, yr_yaw = ref
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = xr - x, yr - y
    ex, ey = c * dx + s * dy, -s * dx + c * dy
    eyaw = math.remainder(yr_yaw - yaw, 2.0 * math.pi)
    v = v_ref * math.cos(eyaw) + gains.k_x * ex
    omega = omega_ref + v_ref * (gains.k_y * ey + gains.k_yaw * math.sin(eyaw))
    return min(max(v, v_min), v_max), min(max(omega, -omega_max), omega_max)


def tracking_sigma(*, actuation_noise: float, v_max: float, omega_max: float, step: float,
                   leg_length: float) -> float:
    """Standard deviation of the closed loop's position error about the reference, under actuation noise.

    Across the track: the error dynamics of Kanayama's law linearised about a straight reference at
    v_max, ``(e_y, e_yaw)' = J (e_y, e_yaw) + w`` with ``J = [[0, v_max], [-v_max K_y, -v_max K_yaw]]``,
    held over one control period ``step`` (to first order, ``A = I + step J``) and driven per period by the
    executed turn rate's error (``actuation_noise * omega_max``); the stationary covariance solves the
    discrete Lyapunov equation ``S = A S A' + Q``. Along the track the law cannot catch up: the plans drive
    at v_max, so a robot that fell behind stays behind (v is clipped at v_max) and the speed errors
    (``actuation_noise * v_max`` per period) add up as a random walk over the leg,
    ``actuation_noise * sqrt(leg_length * v_max * step)``. The two add in variance; 0 without noise.
    """
    for name, value in (("actuation_noise", actuation_noise), ("leg_length", leg_length)):
        if not value >= 0:
            raise ValueError(f"{name}: must be >= 0, got {value!r}")
    if actuation_noise == 0:
        return 0.0
    from scipy.linalg import solve_discrete_lyapunov  # here: the scenario module imports this one at start-up

    g = gains_for(v_max=v_max, omega_max=omega_max)
    a = np.eye(2) + step * np.array([[0.0, v_max], [-v_max * g.k_y, -v_max * g.k_yaw]])
    sd_turn = actuation_noise * omega_max * step
    # A turn-rate error over a period turns the robot by sd_turn and moves it sideways by half that times a step.
    b = np.array([0.5 * v_max * step, 1.0]) * sd_turn
    across = solve_discrete_lyapunov(a, np.outer(b, b))[0, 0]
    along = actuation_noise ** 2 * leg_length * v_max * step
    return float(math.sqrt(across + along))


def inflation(*, actuation_noise: float, odometry_sigma: float, v_max: float, omega_max: float, step: float,
              leg_length: float, sigmas: float = INFLATION_SIGMAS) -> float:
    """How much the closed-loop planner grows every obstacle disc, in length units.

    ``sigmas`` (the ``margin_sigmas`` key; :data:`INFLATION_SIGMAS`, 3, by default) times the robot's position error over a leg of ``leg_length``, whose two parts
    are independent and add in variance: the tracker's (:func:`tracking_sigma`) and the odometry's,
    ``odometry_sigma`` (what the odometry predicts for the leg:
    :func:`robot_navigator.odometry.predicted_sigma`).
    """
    if not odometry_sigma >= 0:
        raise ValueError(f"odometry_sigma: must be >= 0, got {odometry_sigma!r}")
    if not sigmas > 0:
        raise ValueError(f"sigmas: must be > 0, got {sigmas!r}")
    track = tracking_sigma(actuation_noise=actuation_noise, v_max=v_max, omega_max=omega_max, step=step,
                           leg_length=leg_length)
    return sigmas * math.sqrt(track ** 2 + odometry_sigma ** 2)
