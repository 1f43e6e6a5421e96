"""The missions behind Figs. 4-9 and the data drawn from them: each mission is run once, with the
navigator's plan calls recorded (the planner is injected, ``run_mission(planner=...)``)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from robot_navigator.planning import Plan, plan_path
from robot_navigator.surface import fit_surface
from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import Scenario

__all__ = ["PlanCall", "PlanRecorder", "MissionCache", "progress_series", "surface_grid", "fitted_points",
           "trajectory_until", "outcome"]


@dataclass(frozen=True)
class PlanCall:
    """One call of ``plan_path`` by the navigator: its arguments and its result."""

    start: tuple
    goal: tuple
    kwargs: dict
    plan: Plan


class PlanRecorder:
    """A planner for ``Navigator(planner=...)`` that records every call: ``plan_path`` itself is called
    (not re-implemented), so the recorded arguments are exactly the ones the navigator used, whatever seed
    derivation or options it has.

    Parameters
    ----------
    planner : callable
        The planner called and recorded (default :func:`robot_navigator.planning.plan_path`).

    Attributes
    ----------
    calls : list of PlanCall
        Filled in call order.
    """

    def __init__(self, planner: Callable[..., Plan] = plan_path) -> None:
        self.planner = planner
        self.calls: list[PlanCall] = []

    def __call__(self, start, goal, **kwargs) -> Plan:
        plan = self.planner(start, goal, **kwargs)
        self.calls.append(PlanCall(start=tuple(start), goal=tuple(goal), kwargs=dict(kwargs), plan=plan))
        return plan


class MissionCache:
    """Missions by scenario, each run once; the navigator's plan calls recorded alongside.

    Attributes
    ----------
    wall_s : float
        Seconds spent running missions.
    """

    def __init__(self) -> None:
        self._done: dict[Scenario, tuple[dict, list[PlanCall]]] = {}
        self.wall_s = 0.0

    def get(self, scenario: Scenario) -> tuple[dict, list[PlanCall]]:
        """The results of the mission of ``scenario`` (with ``keep_decisions``) and its plan calls."""
        if scenario not in self._done:
            t0 = time.perf_counter()
            recorder = PlanRecorder()
            results = run_mission(scenario, keep_decisions=True, planner=recorder)
            self.wall_s += time.perf_counter() - t0
            self._done[scenario] = (results, recorder.calls)
        return self._done[scenario]


def progress_series(results: dict) -> dict[str, list]:
    """The data of Fig. 5 from one mission's results.

    Returns
    -------
    dict
        ``T`` (1-based waypoint index), ``nu_w`` (ν_W of each waypoint), ``waypoint_distance`` (the
        waypoint's distance to the target, results' ``distance_to_target``) and, when the results carry
        ``_decisions``, ``robot_distance`` (the robot's distance to the target when it chose waypoint T).
    """
    nu = [float(v) for v in results["waypoint_beliefs"]]
    out: dict[str, list] = {"T": list(range(1, len(nu) + 1)), "nu_w": nu,
                            "waypoint_distance": [float(v) for v in results["distance_to_target"]]}
    decisions = results.get("_decisions")
    if decisions is not None:
        tx, ty = results["scenario"]["target"]
        out["robot_distance"] = [float(math.hypot(d["pose"][0] - tx, d["pose"][1] - ty)) for d in decisions]
    return out


def surface_grid(points: np.ndarray, beliefs: np.ndarray, pose: Sequence[float], *, scenario: Scenario,
                 kernel: str, n: int) -> tuple[np.ndarray, np.ndarray, np.ma.MaskedArray, Callable]:
    """F of the robot at ``pose`` on a grid over its neighbourhood (world frame).

    The surface is fitted exactly as the navigator fits it: to the heard sensors' offsets from the robot,
    with the scenario's sigma and smoothing. Points outside the disc of ``robot_range``, outside the area
    or inside an obstacle (the robot's free space, §5) are masked.

    Parameters
    ----------
    points : ndarray, shape (M, 2)
        Heard sensor positions, world (= odometry) frame.
    beliefs : ndarray, shape (M,)
    pose : (x, y, yaw)
    n : int
        Grid points per axis.

    Returns
    -------
    X, Y : ndarray, shape (n, n)
    F : masked ndarray, shape (n, n)
    surface : callable
        The fitted F, taking offsets from the robot, (K, 2) -> (K,).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    origin = np.asarray(pose[:2], dtype=float)
    surface = fit_surface(pts - origin, beliefs, kernel=kernel, sigma=scenario.rbf_sigma,
                          smoothing=scenario.rbf_smoothing)
    r = scenario.robot_range
    axis = np.linspace(-r, r, int(n))
    dx, dy = np.meshgrid(axis, axis)
    offsets = np.column_stack([dx.ravel(), dy.ravel()])
    values = surface(offsets).reshape(dx.shape)
    X, Y = dx + origin[0], dy + origin[1]
    mask = (dx ** 2 + dy ** 2 > r ** 2) | (X < 0) | (X > scenario.area_width) | (Y < 0) | \
        (Y > scenario.area_height)
    for ox, oy, orad in scenario.obstacles:
        mask |= np.hypot(X - ox, Y - oy) <= orad
    return X, Y, np.ma.masked_array(values, mask=mask), surface


def fitted_points(decision: dict) -> tuple[np.ndarray, np.ndarray]:
    """The points and beliefs the navigator fitted at one decision (odometry frame)."""
    pts = np.asarray(decision["decision"].surface_points, dtype=float).reshape(-1, 2)
    return pts, np.asarray(decision["belief"], dtype=float)[np.asarray(decision["heard_ids"], dtype=int)]


def trajectory_until(results: dict, decision_index: int) -> np.ndarray:
    """The driven trajectory (Q, 2) up to the pose of decision ``decision_index``."""
    traj = np.asarray(results["trajectory"], dtype=float).reshape(-1, 3)
    pose = np.asarray(results["_decisions"][decision_index]["pose"], dtype=float)
    hit = np.flatnonzero(np.all(np.isclose(traj, pose, rtol=0, atol=1e-9), axis=1))
    return traj[: (hit[-1] + 1 if hit.size else 1), :2]


def outcome(results: dict) -> str:
    """'reached in K epochs' or 'failed (reason)'."""
    if results["success"]:
        return f"reached in {results['epochs']} epochs"
    return f"failed ({results['reason']})"
