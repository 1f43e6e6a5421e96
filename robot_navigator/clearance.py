"""How far a noisy robot drives a plan: never toward a disc it may, by its own error, already be near.

Under ``closed_loop`` the navigator plans against discs inflated by k sigma (``margin_sigmas``, 2.5 by default)
of the robot's position error over the whole leg (:func:`robot_navigator.tracking.inflation`), but near the
robot a disc cannot be inflated past the robot itself: the planner needs a free start, so the disc is capped
just short of it, and a plan may then run along that cap, thinner than the error, for the whole leg
(docs/RESULTS.md, "Does closed-loop tracking keep a noisy robot off the obstacles?": every closed-loop
collision began so). Here the plan is checked sample by sample, as the world will drive it
(:func:`robot_navigator.kinematics.rollout` at ``plan_step`` from the odometry pose), against the *map's* discs
and the error the robot predicts at that sample (the odometry's covariance propagated over the planned
increments, as :func:`robot_navigator.odometry.odometry_update` will propagate it, and the tracker's part for
the distance driven so far): the *margin* ``q_kj`` is k sigma of the sample's clearance to disc j
(:func:`sample_margins`: the covariance seen along the direction to the disc, the only direction that moves the
clearance).

The rule (:func:`kept_samples`): a sample whose clearance ``c_kj = |p_k - o_j| - r_j`` to some disc is
within its margin (``c_kj <= q_kj``) must be strictly farther from that disc than the sample before; the
leg ends before the first sample that breaks it. So inside a margin the clearance only grows, and a leg
never runs into or along a margin. When that leaves nothing to drive (the robot, inside a margin, heads
in), the leg is an escape (:func:`escape_controls`): turn toward the direction away from that disc at
the tightest turn (``v_min``, ``omega_max`` -- the only loss of clearance the car cannot avoid, within
the turn's diameter ``2 v_min / omega_max``), then straight away until out of the margin (or until going
on gains no room). With ``escape_aim="tangent"`` (the ``escape_turn`` key) the turn is the least one that
stops the robot closing in, to :data:`TANGENT_ANGLE` off the direction to the disc's centre.

The guarantee, both aims (property-tested in tests/robot_navigator/test_clearance.py): at every sample k of
a leg the robot drives, past an escape's turn, and for every map disc j, either ``c_kj > q_kj`` or
``c_kj > c_(k-1)j``; an escape's turn loses at most its diameter ``2 v_min / omega_max`` of clearance. It is
a promise about the robot's *predicted* clearance, k sigma of the odometry's reported covariance: the
true pose lies outside it with a small probability per sample, and nothing bounds the covariance itself
over a mission (no position fix), so the guarantee keeps the robot off the discs, not on its way.

Pure functions, no rclpy: the navigator calls :func:`held_controls` in ``run`` and ``launch`` alike.
"""

from __future__ import annotations

import math

import numpy as np

from robot_navigator.kinematics import rollout
from robot_navigator.odometry import odometry_update
from robot_navigator.tracking import INFLATION_SIGMAS, tracking_sigma

__all__ = ["sample_margins", "clearances", "kept_samples", "cut_controls", "escape_controls", "held_controls",
           "ESCAPE_AIMS", "TANGENT_ANGLE"]

#: Where an escape turns (the ``escape_turn`` scenario key): ``away`` from the disc's centre, or only past the
#: ``tangent``.
ESCAPE_AIMS = ("away", "tangent")
#: A tangent escape turns until its heading makes this angle with the direction to the disc's centre: past
#: the right angle (where the clearance stops falling) by 20 degrees, so that the straight part gains room.
TANGENT_ANGLE = math.radians(110.0)


def _periods(controls: np.ndarray, step: float) -> list[tuple[float, float, float]]:
    """The controls split as the world drives them: (v, omega, dt) per period, dt <= step."""
    out = []
    for v, omega, duration in controls:
        n = max(1, int(math.ceil(duration / step - 1e-9)))
        out.extend([(float(v), float(omega), float(duration) / n)] * n)
    return out


def sample_margins(pose: tuple[float, float, float], cov: np.ndarray, controls: np.ndarray, discs: np.ndarray, *,
                   step: float, actuation_noise: float, odometry_noise: float, v_max: float, omega_max: float,
                   sigmas: float = INFLATION_SIGMAS) -> tuple[np.ndarray, np.ndarray]:
    """The samples of ``controls`` driven from ``pose`` and the margin the robot predicts at each, per disc.

    Parameters
    ----------
    pose : (x, y, yaw)
        The odometry pose at the start.
    cov : ndarray, shape (3, 3)
        The odometry's covariance there.
    controls : ndarray, shape (K, 3)
        Rows (v, omega, duration).
    discs : ndarray, shape (M, 3)
        (x, y, r).

    Returns
    -------
    samples : ndarray, shape (P, 3)
        (x, y, yaw) at the start and at the end of every period (:func:`robot_navigator.kinematics.rollout`).
    margins : ndarray, shape (P, M)
        ``sigmas`` (the ``margin_sigmas`` key, 3 by default) standard deviations of the sample's clearance to each disc: the odometry's
        position covariance ``P`` seen along the unit vector ``u`` from the sample to the disc's centre,
        ``u' P u`` (the clearance ``|p - o| - r`` moves by ``u . dp`` to first order), and the tracker's
        :func:`robot_navigator.tracking.tracking_sigma` for the length driven so far, added in variance.
    """
    controls = np.asarray(controls, dtype=float).reshape(-1, 3)
    discs = np.asarray(discs, dtype=float).reshape(-1, 3)
    cov = np.asarray(cov, dtype=float)
    if cov.shape != (3, 3):
        raise ValueError(f"cov: expected shape (3, 3), got {cov.shape}")
    if not sigmas > 0:
        raise ValueError(f"sigmas: must be > 0, got {sigmas!r}")
    samples = rollout(tuple(pose), controls, step)
    odo, length, covs, lengths = tuple(pose), 0.0, [cov[:2, :2]], [0.0]
    for v, omega, dt in _periods(controls, step):
        odo, cov = odometry_update(odo, cov, v * dt, omega * dt, odometry_noise=odometry_noise)
        length += v * dt
        covs.append(cov[:2, :2])
        lengths.append(length)
    lengths_a = np.asarray(lengths)
    # tracking_sigma's variance is affine in the leg's length (a stationary part plus a random walk).
    t0, t1 = (tracking_sigma(actuation_noise=actuation_noise, v_max=v_max, omega_max=omega_max, step=step,
                             leg_length=L) ** 2 for L in (0.0, max(length, 1.0)))
    track = t0 + (t1 - t0) * lengths_a / max(length, 1.0)
    u = discs[None, :, :2] - samples[:, None, :2]
    u /= np.maximum(np.linalg.norm(u, axis=2, keepdims=True), 1e-12)
    along = np.einsum("pmi,pij,pmj->pm", u, np.asarray(covs), u)
    return samples, sigmas * np.sqrt(track[:, None] + np.maximum(along, 0.0))


def clearances(points: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Distance of each point to each disc's boundary (negative inside).

    Parameters
    ----------
    points : ndarray, shape (P, 2) or (P, 3)
        Only the first two columns are used.
    discs : ndarray, shape (M, 3)
        (x, y, r).

    Returns
    -------
    ndarray, shape (P, M)
    """
    points = np.asarray(points, dtype=float)
    discs = np.asarray(discs, dtype=float).reshape(-1, 3)
    if points.ndim != 2 or points.shape[1] < 2:
        raise ValueError(f"points: expected shape (P, 2), got {points.shape}")
    return np.hypot(points[:, None, 0] - discs[None, :, 0], points[:, None, 1] - discs[None, :, 1]) - discs[None, :, 2]


def kept_samples(clearance: np.ndarray, margins: np.ndarray, *, exempt: int = 0) -> int:
    """How many periods of a leg the rule of the module docstring keeps.

    Parameters
    ----------
    clearance : ndarray, shape (P, M)
        :func:`clearances` of the leg's samples.
    margins : ndarray, shape (P, M)
        The margin at each sample, per disc.
    exempt : int
        The first ``exempt`` periods are kept whatever they do (an escape's unavoidable turn).

    Returns
    -------
    int
        K in [0, P - 1]: the leg is driven to sample K; K = P - 1 keeps it whole.
    """
    clearance = np.asarray(clearance, dtype=float)
    margins = np.asarray(margins, dtype=float)
    if clearance.shape != margins.shape or clearance.ndim != 2:
        raise ValueError(f"clearance: expected the margins' shape {margins.shape}, got {clearance.shape}")
    inside = clearance[1:] <= margins[1:]
    closer = clearance[1:] <= clearance[:-1]
    broken = np.flatnonzero(np.any(inside & closer, axis=1))
    broken = broken[broken >= exempt]
    return int(broken[0]) if broken.size else clearance.shape[0] - 1


def cut_controls(controls: np.ndarray, periods: int, *, step: float) -> np.ndarray:
    """The first ``periods`` periods of ``controls`` (split as the world drives them), shape (K', 3)."""
    controls = np.asarray(controls, dtype=float).reshape(-1, 3)
    out, left = [], int(periods)
    for v, omega, duration in controls:
        if left <= 0:
            break
        n = max(1, int(math.ceil(duration / step - 1e-9)))
        take = min(n, left)
        out.append((v, omega, duration if take == n else duration * take / n))
        left -= take
    return np.asarray(out, dtype=float).reshape(-1, 3)


def escape_controls(pose: tuple[float, float, float], disc: tuple[float, float, float], *, v_min: float,
                    v_max: float, omega_max: float, length: float, aim: str = "away") -> np.ndarray:
    """Turn toward the direction pointing away from ``disc``'s centre, then drive straight ``length``.

    The turn is at the tightest radius (``v_min``, ``omega_max``) toward the side the away direction lies
    on, through the angle between the heading and the away direction at the start (the car moves while
    it turns, so it ends pointing roughly, not exactly, away). Rows (v, omega, duration), shape (K, 3),
    K <= 2.

    With ``aim="tangent"`` the turn is the least that stops the robot closing in: on the side the heading
    already lies, until the heading makes :data:`TANGENT_ANGLE` with the direction to the centre (none if it
    makes that much already). Every radian turned adds to the odometry's heading variance (in proportion to
    the turn rate: :func:`robot_navigator.odometry.odometry_update`), which every later unit driven turns into
    cross-track error; pointing away costs up to pi, pointing past the tangent at most ``TANGENT_ANGLE``.
    """
    if aim not in ESCAPE_AIMS:
        raise ValueError(f"aim: must be one of {', '.join(ESCAPE_AIMS)}, got {aim!r}")
    x, y, yaw = pose
    away = math.atan2(y - disc[1], x - disc[0])
    turn = math.remainder(away - yaw, 2.0 * math.pi)
    if aim == "tangent":
        off = math.remainder(yaw - away, 2.0 * math.pi)  # heading from the away direction, in (-pi, pi]
        bearing = math.pi - abs(off)  # the heading's angle to the direction toward the centre
        turn = (-1.0 if off > 0 else 1.0) * max(0.0, TANGENT_ANGLE - bearing)  # toward away, the short way
    rows = []
    if omega_max > 0 and abs(turn) > 1e-9:
        rows.append((v_min, math.copysign(omega_max, turn), abs(turn) / omega_max))
    if length > 0:
        rows.append((v_max, 0.0, length / v_max))
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def held_controls(pose: tuple[float, float, float], cov: np.ndarray, controls: np.ndarray,
                  discs: tuple, *, step: float, actuation_noise: float, odometry_noise: float, v_min: float,
                  v_max: float, omega_max: float, escape_length: float, escape_aim: str = "away",
                  sigmas: float = INFLATION_SIGMAS) -> tuple[np.ndarray, str]:
    """The part of a plan the robot drives under the rule of the module docstring, or its escape.

    Parameters
    ----------
    pose, cov
        The odometry pose (x, y, yaw) and its covariance, shape (3, 3).
    controls : ndarray, shape (K, 3)
        The plan's rows (v, omega, duration).
    discs : sequence of (x, y, r)
        The map's discs (not inflated).
    escape_length : float
        The longest straight part of an escape.
    escape_aim : {"away", "tangent"}
        Where an escape turns (:func:`escape_controls`' ``aim``).
    sigmas : float
        The margin's multiple k of the clearance's standard deviation (:func:`sample_margins`), > 0.

    Returns
    -------
    controls : ndarray, shape (K', 3)
        The plan's rows unchanged when the rule keeps the whole plan.
    how : {"whole", "cut", "escape"}
        The whole plan, a part of it, or an escape (:func:`escape_controls`, cut by the rule after its turn).
    """
    controls = np.asarray(controls, dtype=float).reshape(-1, 3)
    discs_a = np.asarray(discs, dtype=float).reshape(-1, 3)
    if not len(controls) or not len(discs_a):
        return controls, "whole"
    common = dict(step=step, actuation_noise=actuation_noise, odometry_noise=odometry_noise, v_max=v_max,
                  omega_max=omega_max, sigmas=sigmas)
    samples, margins = sample_margins(pose, cov, controls, discs_a, **common)
    c = clearances(samples, discs_a)
    keep = kept_samples(c, margins)
    if keep == len(samples) - 1:
        return controls, "whole"
    if keep > 0:
        return cut_controls(controls, keep, step=step), "cut"
    return _escape(pose, cov, c[0] - margins[0], discs_a, v_min=v_min, escape_length=escape_length,
                   aim=escape_aim, **common), "escape"


def _escape(pose: tuple[float, float, float], cov: np.ndarray, slack: np.ndarray, discs: np.ndarray, *,
            v_min: float, escape_length: float, aim: str = "away", **common: float) -> np.ndarray:
    """The escape from the disc with the least room (clearance minus margin, ``slack`` (M,)): its turn,
    then straight until out of that disc's margin, and no farther than the rule allows for every disc."""
    step = common["step"]
    j = int(np.argmin(slack))
    rows = escape_controls(pose, tuple(discs[j]), v_min=v_min, v_max=common["v_max"],
                           omega_max=common["omega_max"], length=escape_length, aim=aim)
    samples, margins = sample_margins(pose, cov, rows, discs, **common)
    c = clearances(samples, discs)
    turn = len(_periods(rows[:1], step)) if len(rows) == 2 else 0
    room = c[turn:, j] - margins[turn:, j]
    # Out of the margin, or where going on gains no room (the margin grows as fast as the clearance: a
    # robot that lost its heading cannot outrun its own error, and running on only takes it away).
    out = np.flatnonzero((room[1:] > 0) | (room[1:] <= room[:-1]))
    end = turn + 1 + int(out[0]) if out.size else len(samples) - 1
    keep = min(end, kept_samples(c, margins, exempt=turn))
    return cut_controls(rows, max(keep, turn, 1), step=step)
