"""The robot's decision at each waypoint (Algorithm 2): fit, pick the waypoint, plan.

GPS-denied by construction: :class:`NavigatorConfig` holds only what a robot can know (its radio range,
its kinematic limits, its own obstacle map and the area bounds in its odometry frame, its localisation
noise model), and :meth:`Navigator.decide` takes only the robot's odometry pose, the sensors' positions
relative to the robot (body frame) and their beliefs. No target position or absolute sensor position
ever reaches this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from robot_navigator.planning import Plan, plan_path
from robot_navigator.ml_waypoint import ml_waypoint
from robot_navigator.waypoint import find_waypoint
from sensor_agent.trust import clipped_beliefs

__all__ = ["NavigatorConfig", "Navigator", "Decision"]


@dataclass(frozen=True)
class NavigatorConfig:
    """What the robot knows. Build it with :meth:`from_scenario` or field by field (ROS parameters)."""

    bounds: tuple[float, float, float, float]  # area in the odometry frame: xmin, ymin, xmax, ymax
    obstacles: tuple[tuple[float, float, float], ...] = ()
    robot_range: float = 150.0
    kernel: str = "imq"
    rbf_sigma: float = 50.0
    rbf_smoothing: float = 0.0
    waypoint_grid: float = 5.0
    loc_noise: float = 0.0
    ml_samples: int = 1000
    v_min: float = 2.0
    v_max: float = 10.0
    omega_max: float = 0.5
    plan_iterations: int = 3000
    plan_step: float = 0.5
    plan_min_steps: int = 1
    plan_max_steps: int = 10
    goal_tolerance: float = 5.0
    # Network parameters the robot is told, for the robust option.
    robust: bool = False
    theta: float = 0.02
    sensor_range: float = 50.0
    d_bar: int = 10

    #: Scenario keys a navigator takes; ``target`` and sensor positions are not among them.
    KEYS = ("obstacles", "robot_range", "kernel", "rbf_sigma", "rbf_smoothing", "waypoint_grid",
            "loc_noise", "ml_samples", "v_min", "v_max", "omega_max", "plan_iterations", "plan_step",
            "plan_min_steps", "plan_max_steps", "goal_tolerance", "robust", "theta", "sensor_range")

    @classmethod
    def from_scenario(cls, scenario: Any) -> "NavigatorConfig":
        """The robot's share of a scenario (anything with the scenario's attribute names)."""
        values = {k: getattr(scenario, k) for k in cls.KEYS}
        values["obstacles"] = tuple(tuple(float(v) for v in o) for o in values["obstacles"])
        if getattr(scenario, "d_bar", None) is not None:
            values["d_bar"] = int(scenario.d_bar)
        return cls(bounds=(0.0, 0.0, float(scenario.area_width), float(scenario.area_height)), **values)


@dataclass(frozen=True)
class Decision:
    """One decision of the navigator.

    Attributes
    ----------
    state : {"waiting", "navigating"}
        ``waiting`` while no neighbour has a positive belief.
    waypoint : ndarray, shape (2,) or None
        Odometry frame.
    waypoint_belief : float
        nu_W = F(x_W); 0 while waiting.
    plan : Plan or None
    heard : int
        Number of sensors the decision used.
    ml_samples : ndarray, shape (S, 2) or None
        Odometry-frame waypoints of the ML samples, when loc_noise > 0.
    """

    state: str
    waypoint: np.ndarray | None
    waypoint_belief: float
    plan: Plan | None
    heard: int
    ml_samples: np.ndarray | None = None
    surface_points: np.ndarray | None = field(default=None, repr=False)  # odometry frame, for figures


class Navigator:
    """Receding-horizon navigator.

    Parameters
    ----------
    config : NavigatorConfig
    seed : int
        Seeds the planner and the ML sampling; the same seed and inputs give the same decisions.
    planner : callable
        Plans each leg; called as ``plan_path`` is, ``planner(start, goal, **keywords) -> Plan``
        (:func:`robot_navigator.planning.plan_path`, the default; the figures pass one that records its calls).
    """

    def __init__(self, *, config: NavigatorConfig, seed: int, planner: Callable[..., Plan] = plan_path) -> None:
        self.config = config
        self.planner = planner
        # Its own stream, independent of the world's, so the ROS node reproduces it from the seed alone.
        self._rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x6E6176]))
        self.decisions = 0

    def _free(self, origin: np.ndarray):
        c = self.config
        xmin, ymin, xmax, ymax = c.bounds
        obstacles = np.asarray(c.obstacles, dtype=float).reshape(-1, 3)

        def free(offsets: np.ndarray) -> np.ndarray:
            p = offsets + origin
            ok = (p[:, 0] >= xmin) & (p[:, 0] <= xmax) & (p[:, 1] >= ymin) & (p[:, 1] <= ymax)
            for ox, oy, r in obstacles:
                ok &= np.hypot(p[:, 0] - ox, p[:, 1] - oy) > r
            return ok

        return free

    def decide(self, pose: tuple[float, float, float], rel_points: np.ndarray, beliefs: np.ndarray, *,
               epoch: int = 0) -> Decision:
        """Fit the belief surface, choose the waypoint and plan to it.

        Parameters
        ----------
        pose : (x, y, yaw)
            Odometry pose.
        rel_points : ndarray, shape (M, 2)
            Heard sensors relative to the robot, body frame.
        beliefs : ndarray, shape (M,)
        epoch : int
            Only for bookkeeping.
        """
        c = self.config
        rel = np.asarray(rel_points, dtype=float).reshape(-1, 2)
        beliefs = np.asarray(beliefs, dtype=float).reshape(-1)
        if rel.shape[0] != beliefs.shape[0]:
            raise ValueError(f"beliefs: expected {rel.shape[0]} values, got {beliefs.shape[0]}")
        if c.robust and rel.shape[0]:
            # A spike is flattened to what its heard neighbourhood explains (an insider's claim included).
            beliefs = clipped_beliefs(rel, beliefs, theta=c.theta, d_bar=c.d_bar, sensor_range=c.sensor_range)
        if rel.shape[0] == 0 or not np.any(beliefs > 0.0):
            return Decision(state="waiting", waypoint=None, waypoint_belief=0.0, plan=None, heard=rel.shape[0])
        x, y, yaw = (float(v) for v in pose)
        cy, sy = math.cos(yaw), math.sin(yaw)
        # Body frame -> odometry-aligned offsets; the surface lives in offsets from the robot.
        offsets = np.column_stack([cy * rel[:, 0] - sy * rel[:, 1], sy * rel[:, 0] + cy * rel[:, 1]])
        origin = np.array([x, y])
        common = dict(kernel=c.kernel, sigma=c.rbf_sigma, smoothing=c.rbf_smoothing, radius=c.robot_range,
                      grid=c.waypoint_grid, free=self._free(origin))
        ml = None
        if c.loc_noise > 0:
            found = ml_waypoint(offsets, beliefs, noise=c.loc_noise, samples=c.ml_samples, rng=self._rng,
                                **common)
            ml = found.samples + origin
        else:
            found = find_waypoint(offsets, beliefs, **common)
        waypoint = origin + found.xy
        seed = int(self._rng.integers(0, 2**31 - 1))
        plan = self.planner((x, y, yaw), (float(waypoint[0]), float(waypoint[1])), bounds=c.bounds,
                            obstacles=c.obstacles, v_min=c.v_min, v_max=c.v_max, omega_max=c.omega_max,
                            step=c.plan_step, min_steps=c.plan_min_steps, max_steps=c.plan_max_steps,
                            iterations=c.plan_iterations, goal_tolerance=c.goal_tolerance, seed=seed)
        self.decisions += 1
        return Decision(state="navigating", waypoint=waypoint, waypoint_belief=float(found.belief), plan=plan,
                        heard=rel.shape[0], ml_samples=ml, surface_points=offsets + origin)
