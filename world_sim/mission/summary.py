"""results.json: the mission's own fields, kept by the mission core, and the document assembled whole.

:class:`world_sim.mission.core.MissionCore` keeps its results with these functions (the dict started, each
decision, each leg and its motion, the summary at the end), so ``swarmnav run`` and ``swarmnav launch
--lockstep`` write those fields from one piece of code and can only differ if the missions themselves
differ. :func:`results_document` then puts the mission's fields and the blocks of whoever carried it
(the world node's transport and security, a launcher's security and launch) into one dict, in one order.

Nothing here imports rclpy.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from world_sim.sim.robot import Leg
from world_sim.sim.scenario import Scenario
from world_sim.sim.world import World

__all__ = ["new_results", "record_decision", "record_leg", "path_metrics", "finish_results", "results_document",
           "executed_controls", "new_motion_results", "record_motion", "motion_metrics", "obstacle_collisions"]

#: The blocks a mission's carriers add to results.json after the mission's own fields, in this order.
RESULT_BLOCKS = ("transport", "security", "launch")


def new_results(pose: tuple[float, float, float]) -> dict[str, Any]:
    """The results dict of a mission that has not started, the robot at ``pose`` (world frame)."""
    return {
        "success": False, "reason": "", "epochs": 0, "first_aware_epoch": None, "waypoints": [],
        "waypoint_beliefs": [], "distance_to_target": [], "trajectory": [list(pose)], "controls": [],
        "plan_exact": [], "messages": 0, "deliveries": 0, "waiting_epochs": 0,
    }


def record_decision(out: dict[str, Any], *, epoch: int, waypoint: np.ndarray, waypoint_belief: float,
                    plan_exact: bool, target: np.ndarray, waypoint_world: np.ndarray | None = None) -> None:
    """Note a navigating decision taken at ``epoch``.

    Parameters
    ----------
    waypoint : ndarray, shape (2,)
        As the navigator chose it: odometry frame (which starts as the world frame in simulation).
    target : ndarray, shape (2,)
    waypoint_world : ndarray, shape (2,), optional
        Where that waypoint lies in the world (the robot's odometry error carries it along); the
        ``distance_to_target`` is measured from it. None: ``waypoint`` (exact odometry).
    """
    if out["first_aware_epoch"] is None:
        out["first_aware_epoch"] = int(epoch)
    wp = np.asarray(waypoint, dtype=float).reshape(2)
    out["waypoints"].append([float(wp[0]), float(wp[1])])
    out["waypoint_beliefs"].append(float(waypoint_belief))
    at = wp if waypoint_world is None else np.asarray(waypoint_world, dtype=float).reshape(2)
    out["distance_to_target"].append(float(np.linalg.norm(at - np.asarray(target, dtype=float))))
    out["plan_exact"].append(bool(plan_exact))


def record_leg(out: dict[str, Any], *, controls: np.ndarray, leg: Leg,
               ends_mission: bool = True) -> tuple[float, float, float]:
    """Note a driven leg; return the robot's pose at its end.

    Parameters
    ----------
    controls : ndarray, shape (K, 3)
        The plan's controls (v, omega, duration); only the driven prefix is recorded.
    ends_mission : bool
        Whether reaching the target ends the mission (False with several targets: the core judges).
    """
    out["controls"].extend(executed_controls(controls, leg.duration).tolist())
    out["trajectory"].extend(leg.trajectory[1:].tolist())
    if leg.reached and ends_mission:
        out.update(success=True, reason="reached")
    return tuple(float(v) for v in leg.trajectory[-1])


def path_metrics(trajectory: Any, *, robot_start: Any, target: Any, epsilon: float) -> dict[str, Any]:
    """``path_length``, ``straight_line`` (start to the ε circle) and ``path_ratio`` of a trajectory.

    Parameters
    ----------
    trajectory : array-like, shape (P, 2) or (P, 3)
        World-frame poses, the start first (a yaw column is ignored).
    """
    traj = np.asarray(trajectory, dtype=float)[:, :2]
    length = float(np.sum(np.linalg.norm(np.diff(traj, axis=0), axis=1))) if len(traj) > 1 else 0.0
    straight = float(max(np.linalg.norm(np.asarray(target, dtype=float) - np.asarray(robot_start, dtype=float))
                         - epsilon, 0.0))
    return {"path_length": length, "straight_line": straight, "path_ratio": length / straight if straight > 0 else None}


def finish_results(out: dict[str, Any], *, scenario: Scenario, world: World, pose: tuple[float, float, float],
                   d_bar_stats: Mapping[str, Any], wall_s: float) -> dict[str, Any]:
    """Fill in the summary fields of ``out`` (in place) and return it."""
    s = scenario
    target = np.asarray(s.target, dtype=float)
    out["epochs"] = world.epoch
    out.update(path_metrics(out["trajectory"], robot_start=s.robot_start, target=target, epsilon=s.epsilon))
    out["final_distance"] = float(math.hypot(pose[0] - target[0], pose[1] - target[1]))
    out["waypoint_beliefs_monotone"] = bool(np.all(np.diff(out["waypoint_beliefs"]) >= 0))
    out["d_bar"] = s.d_bar
    out["d_bar_estimate"] = dict(d_bar_stats)
    out["cap"] = {"sensor_epochs_capped": world.capped_total, "links_dropped": world.dropped_total,
                  "fraction_capped": world.capped_total / max(1, world.epoch * s.n_sensors)}
    out["lost_deliveries"] = world.lost_total
    if s.obstacles_block_radio:
        # Only with shadows, so that results.json of every other mission keeps its fields.
        out["shadows"] = {"blocked_pairs": world.blocked_pairs_total,
                          "blocked_detections": world.blocked_detections_total}
    if "_motion" in out:
        out.update(motion_metrics(out, s.obstacles))
    out["wall_s"] = float(wall_s)
    out["scenario"] = s.to_dict()
    return out


def results_document(mission: Mapping[str, Any], *, transport: Mapping[str, Any] | None = None,
                     security: Mapping[str, Any] | None = None,
                     launch: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """results.json's content: the mission's own fields, then the blocks of whoever carried it.

    Parameters
    ----------
    mission : mapping
        The mission's results (:meth:`world_sim.mission.core.MissionCore.results`), or a document this
        function returned: a block given again keeps its place and takes the new content.
    transport : mapping, optional
        The world node's: how the epochs travelled over DDS (``swarmnav run`` has none).
    security : mapping, optional
        The signatures checked and what was dropped: the world node's ``world``; a launcher adds the
        navigator's, the sensors', their total and the key.
    launch : mapping, optional
        A launcher's: its processes, domain, discovery and workers.

    Returns
    -------
    dict
        A new dict (``mission`` is not changed); the blocks given follow :data:`RESULT_BLOCKS`' order.
    """
    out = dict(mission)
    for key, block in zip(RESULT_BLOCKS, (transport, security, launch)):
        if block is not None:
            out[key] = dict(block)
    return out


def executed_controls(controls: np.ndarray, duration: float) -> np.ndarray:
    """The prefix of ``controls`` actually driven in ``duration`` (the last one cut short on arrival).

    Parameters
    ----------
    controls : ndarray, shape (K, 3)

    Returns
    -------
    ndarray, shape (J, 3), J <= K
    """
    rows = []
    left = duration
    for v, omega, d in np.asarray(controls, dtype=float).reshape(-1, 3):
        if left <= 1e-12:
            break
        rows.append([v, omega, min(d, left)])
        left -= d
    return np.asarray(rows, dtype=float).reshape(-1, 3)


# ---------------------------------------------------------------------- noisy motion and tracking
# Only missions with a motion model (any of actuation_noise, odometry_noise, tracking set) carry these
# fields, so the paper's results.json is unchanged.

def new_motion_results(out: dict[str, Any], pose: tuple[float, float, float]) -> None:
    """Add the odometry track (starting at ``pose``) and the error accumulators to ``out``."""
    out["odometry"] = [list(pose)]
    out["_motion"] = {"track_sum": 0.0, "track_max": 0.0, "est_sum": 0.0, "est_max": 0.0, "samples": 0,
                      "odo_max": 0.0}


def record_motion(out: dict[str, Any], leg: Leg) -> None:
    """Note a driven leg's odometry and its errors: true vs plan (tracking), true vs odometry."""
    acc = out["_motion"]
    out["odometry"].extend(leg.odometry[1:].tolist())
    track = np.hypot(*(leg.trajectory[1:, :2] - leg.reference[1:, :2]).T)
    odo = np.hypot(*(leg.trajectory[1:, :2] - leg.odometry[1:, :2]).T)
    est = np.hypot(*(leg.odometry[1:, :2] - leg.reference[1:, :2]).T)
    if track.size:
        acc["track_sum"] += float(track.sum())
        acc["track_max"] = max(acc["track_max"], float(track.max()))
        acc["est_sum"] += float(est.sum())
        acc["est_max"] = max(acc["est_max"], float(est.max()))
        acc["samples"] += int(track.size)
        acc["odo_max"] = max(acc["odo_max"], float(odo.max()))


def motion_metrics(out: dict[str, Any], obstacles: Any) -> dict[str, Any]:
    """results.json's ``tracking_error``, ``odometry_error`` and ``collisions`` (pops the accumulators).

    ``tracking_error``: distance of the true position from the plan's state at the same time (the plan in
    the map frame, where the obstacles are), mean and max over every sample driven, and the same of the
    odometry's position (``estimate_mean``, ``estimate_max``: the error the tracker sees and removes);
    ``odometry_error``: distance of the true position from the odometry's, at the end and at most.
    """
    acc = out.pop("_motion")
    traj = np.asarray(out["trajectory"], dtype=float)
    odo = np.asarray(out["odometry"], dtype=float)
    n = max(acc["samples"], 1)
    return {"tracking_error": {"mean": acc["track_sum"] / n, "max": acc["track_max"],
                               "estimate_mean": acc["est_sum"] / n, "estimate_max": acc["est_max"]},
            "odometry_error": {"final": float(np.hypot(*(traj[-1, :2] - odo[-1, :2]))), "max": acc["odo_max"]},
            "collisions": obstacle_collisions(traj, obstacles)}


def obstacle_collisions(trajectory: Any, obstacles: Any) -> dict[str, Any]:
    """How the polyline ``trajectory``, shape (P, 2) or (P, 3), meets the obstacle discs ((x, y, r), ...).

    Returns ``entries`` (segments that enter a disc from outside it, counted per disc),
    ``segments_inside`` (segments that come closer to a centre than its radius) and ``min_clearance``
    (least distance from a segment to a disc's edge, negative inside; None without obstacles).
    """
    pts = np.asarray(trajectory, dtype=float)[:, :2]
    discs = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    if not discs.size or len(pts) < 2:
        return {"entries": 0, "segments_inside": 0, "min_clearance": None}
    a, b = pts[:-1], pts[1:]
    ab = b - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    entries = inside = 0
    clearance = math.inf
    for cx, cy, r in discs:
        c = np.array([cx, cy])
        t = np.clip(np.einsum("ij,ij->i", c - a, ab) / ab2, 0.0, 1.0)
        gap = np.hypot(*(a + t[:, None] * ab - c).T) - r
        hit = gap < 0
        start_out = np.hypot(*(a - c).T) >= r
        entries += int(np.count_nonzero(hit & start_out))
        inside += int(np.count_nonzero(hit))
        clearance = min(clearance, float(gap.min()))
    return {"entries": entries, "segments_inside": inside, "min_clearance": clearance}
