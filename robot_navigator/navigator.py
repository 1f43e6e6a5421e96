"""The robot's decision at each waypoint (Algorithm 2): fit, pick the waypoint, plan.

GPS-denied by construction: :class:`NavigatorConfig` holds only what a robot can know (its radio range,
its kinematic limits, its own obstacle map and the area bounds in its odometry frame, its localisation
noise model), and :meth:`Navigator.decide` takes only the robot's odometry pose, the sensors' positions
relative to the robot (body frame) and their beliefs. No target position or absolute sensor position
ever reaches this module.

Several targets: each heard sensor carries one belief per target (channel), and the world says which
channels are still unvisited (it judges arrival, as it does for one target). The navigator works on the
unvisited channel whose heard belief is highest and fits that channel's surface; a visited channel is
never its goal again.

With ``robust``, a peak where the robot stalls while the world says no target was visited becomes a dead end,
and the sensors heard near it no longer count (:meth:`Navigator._note_waypoint`): the robot learns where a
target is not, never where one is.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from robot_navigator.clearance import held_controls
from robot_navigator.planning import Plan, plan_path
from robot_navigator.planning.geometry import chain_states
from robot_navigator.ml_waypoint import ml_waypoint
from robot_navigator.odometry import predicted_sigma
from robot_navigator.tracking import inflation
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
    rbf_smoothing: float | str = "auto"  # leave-one-out cross-validation at each decision; 0: the paper's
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
    # The robot's own motion model: its tracker and noise levels (the inflation of the discs comes from them).
    tracking: str = "open_loop"
    actuation_noise: float = 0.0
    odometry_noise: float = 0.0
    escape_turn: str = "tangent"  # where closed_loop's escape turns (robot_navigator.clearance.ESCAPE_AIMS)
    margin_sigmas: float = 2.5  # closed_loop's margin k: k sigma of the predicted position error
    # With robust: this many navigating decisions in a row within sensor_range/2 of their mean, no target
    # visited meanwhile, make that mean a dead end (0: never).
    dead_end_decisions: int = 12

    #: Scenario keys a navigator takes; ``target`` and sensor positions are not among them.
    KEYS = ("obstacles", "robot_range", "kernel", "rbf_sigma", "rbf_smoothing", "waypoint_grid",
            "loc_noise", "ml_samples", "v_min", "v_max", "omega_max", "plan_iterations", "plan_step",
            "plan_min_steps", "plan_max_steps", "goal_tolerance", "robust", "theta", "sensor_range",
            "tracking", "actuation_noise", "odometry_noise", "escape_turn", "margin_sigmas", "dead_end_decisions")

    @classmethod
    def from_scenario(cls, scenario: Any) -> "NavigatorConfig":
        """The robot's share of a scenario (anything with the scenario's attribute names)."""
        values = {k: getattr(scenario, k) for k in cls.KEYS}
        values["obstacles"] = tuple(tuple(float(v) for v in o) for o in values["obstacles"])
        if getattr(scenario, "d_bar", None) is not None:
            values["d_bar"] = int(scenario.d_bar)
        return cls(bounds=(0.0, 0.0, float(scenario.area_width), float(scenario.area_height)), **values)


def _offsets(pose: tuple[float, float, float], rel: np.ndarray) -> np.ndarray:
    """Body-frame points ``rel`` (M, 2) as offsets from the robot in the odometry frame's axes, shape (M, 2)."""
    yaw = float(pose[2])
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.column_stack([cy * rel[:, 0] - sy * rel[:, 1], sy * rel[:, 0] + cy * rel[:, 1]])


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
    smoothing : float or None
        The surface's smoothing when ``rbf_smoothing`` is "auto" (the one chosen); None otherwise.
    channel : int or None
        With several targets: the channel (target) the decision worked on; None with one or while waiting.
    """

    state: str
    waypoint: np.ndarray | None
    waypoint_belief: float
    plan: Plan | None
    heard: int
    ml_samples: np.ndarray | None = None
    channel: int | None = None
    #: The discs (x, y, r) the plan avoids, odometry frame: the map's, inflated under closed_loop.
    obstacles: tuple = ()
    surface_points: np.ndarray | None = field(default=None, repr=False)  # odometry frame, for figures
    smoothing: float | None = None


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
        #: Odometry-frame points where the robot stalled with no target visited (robust; see _note_waypoint).
        self.dead_ends: list[tuple[float, float]] = []
        # (waypoint, unvisited) of the latest decisions since the last dead end, as many as a stall takes
        self._recent: deque[tuple[np.ndarray, tuple[int, ...]]] = deque(maxlen=config.dead_end_decisions)

    def _free(self, origin: np.ndarray, obstacles: tuple, bounds: tuple | None = None):
        xmin, ymin, xmax, ymax = self.config.bounds if bounds is None else bounds
        obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)

        def free(offsets: np.ndarray) -> np.ndarray:
            p = offsets + origin
            ok = (p[:, 0] >= xmin) & (p[:, 0] <= xmax) & (p[:, 1] >= ymin) & (p[:, 1] <= ymax)
            for ox, oy, r in obstacles:
                ok &= np.hypot(p[:, 0] - ox, p[:, 1] - oy) > r
            return ok

        return free

    def inflation_for(self, pose: tuple[float, float, float], pose_cov: np.ndarray,
                      controls: np.ndarray | None = None) -> float:
        """How much ``closed_loop`` grows the discs for a leg from ``pose`` (0 otherwise).

        :func:`robot_navigator.tracking.inflation` with the odometry's largest sigma along ``controls``
        (:func:`robot_navigator.odometry.predicted_sigma` from the covariance ``pose_cov`` (3, 3)), or,
        before there is a plan, along a straight leg of ``robot_range`` at v_max.
        """
        c = self.config
        if c.tracking != "closed_loop" or not c.obstacles:
            return 0.0
        if controls is None:
            controls = np.array([[c.v_max, 0.0, c.robot_range / c.v_max]])
        controls = np.asarray(controls, dtype=float).reshape(-1, 3)
        length = float(np.sum(controls[:, 0] * controls[:, 2]))
        sigma = predicted_sigma(pose, pose_cov, controls, step=c.plan_step, odometry_noise=c.odometry_noise)
        return inflation(actuation_noise=c.actuation_noise, odometry_sigma=sigma, v_max=c.v_max,
                         omega_max=c.omega_max, step=c.plan_step, leg_length=length, sigmas=c.margin_sigmas)

    def obstacles_for(self, pose: tuple[float, float, float], grow: float) -> tuple:
        """The discs a decision plans against: the map's, each radius grown by ``grow``.

        Never to within ``2 v_min / omega_max`` of the robot (the full circle at v_min it may need to turn
        away) and never below the map's radius. A disc that would hold the robot's own odometry position --
        it is not in an obstacle, whatever its drifted map says, and the planner needs a free start --
        shrinks to ``2 v_min / omega_max`` short of it (or goes, if none is left). The paper's exact robot
        (``grow`` 0) is never inside one, so its discs are the map's.
        """
        c = self.config
        if not c.obstacles:
            return c.obstacles
        turn = 2.0 * c.v_min / c.omega_max
        out = []
        for ox, oy, r in c.obstacles:
            dist = math.hypot(pose[0] - ox, pose[1] - oy)
            radius = min(r + grow, max(r, dist - turn)) if grow > 0 else r
            if dist - 1e-3 <= radius:
                radius = dist - turn - 1e-3
            if radius > 0:
                out.append((ox, oy, radius))
        out = tuple(out)
        return c.obstacles if out == tuple(c.obstacles) else out

    def _bounds_for(self, pose: tuple[float, float, float]) -> tuple[float, float, float, float]:
        # A noisy robot (or its odometry) may leave the area: the bounds then take it in, with room for a
        # full turn at v_max, so that it can plan its way back.
        c = self.config
        xmin, ymin, xmax, ymax = c.bounds
        x, y = pose[0], pose[1]
        if xmin <= x <= xmax and ymin <= y <= ymax:
            return c.bounds
        pad = 2.0 * c.v_max / c.omega_max
        return (min(xmin, x - pad), min(ymin, y - pad), max(xmax, x + pad), max(ymax, y + pad))

    def _plan(self, pose: tuple[float, float, float], waypoint: np.ndarray, discs: tuple, seed: int) -> Plan:
        c = self.config
        return self.planner(pose, (float(waypoint[0]), float(waypoint[1])), bounds=self._bounds_for(pose),
                            obstacles=discs, v_min=c.v_min, v_max=c.v_max, omega_max=c.omega_max, step=c.plan_step,
                            min_steps=c.plan_min_steps, max_steps=c.plan_max_steps, iterations=c.plan_iterations,
                            goal_tolerance=c.goal_tolerance, seed=seed)

    def _waypoint(self, offsets: np.ndarray, beliefs: np.ndarray, common: dict) -> tuple[Any, np.ndarray | None]:
        """The waypoint search (ML with ``loc_noise``) and its ML samples (offsets, or None)."""
        c = self.config
        if c.loc_noise > 0:
            found = ml_waypoint(offsets, beliefs, noise=c.loc_noise, samples=c.ml_samples, rng=self._rng, **common)
            return found, found.samples
        return find_waypoint(offsets, beliefs, **common), None

    def _held(self, pose: tuple[float, float, float], cov: np.ndarray, plan: Plan, waypoint: np.ndarray) -> Plan:
        """The plan as far as :func:`robot_navigator.clearance.held_controls` lets the robot drive it (or its
        escape), with ``exact`` False and ``method`` suffixed ``+cut`` or ``+escape`` when not the whole plan."""
        c = self.config
        controls, how = held_controls(pose, cov, plan.controls, c.obstacles, step=c.plan_step,
                                      actuation_noise=c.actuation_noise, odometry_noise=c.odometry_noise,
                                      v_min=c.v_min, v_max=c.v_max, omega_max=c.omega_max,
                                      escape_length=c.robot_range, escape_aim=c.escape_turn,
                                      sigmas=c.margin_sigmas)
        if how == "whole":
            return plan
        states = chain_states(tuple(float(v) for v in pose), controls)
        for a in (controls, states):
            a.setflags(write=False)
        return dataclasses.replace(plan, controls=controls, states=states, exact=False,
                                   method=f"{plan.method}+{how}",
                                   goal_distance=math.hypot(states[-1, 0] - waypoint[0], states[-1, 1] - waypoint[1]))

    def decide(self, pose: tuple[float, float, float], rel_points: np.ndarray, beliefs: np.ndarray, *,
               epoch: int = 0, unvisited: Sequence[int] | None = None, pose_cov: Any = None) -> Decision:
        """Fit the belief surface, choose the waypoint and plan to it.

        Parameters
        ----------
        pose : (x, y, yaw)
            Odometry pose.
        rel_points : ndarray, shape (M, 2)
            Heard sensors relative to the robot, body frame.
        beliefs : ndarray, shape (M,), or (M, K) with several targets
        epoch : int
            Only for bookkeeping.
        unvisited : sequence of int, optional
            With (M, K) beliefs: the channels still to visit (all when None).
        pose_cov : array-like, shape (3, 3) or (9,), optional
            The odometry's covariance (None: exact); under ``closed_loop`` the discs are inflated by
            :meth:`inflation_for` it, and if the plan found needs more (its own turns and length), the leg
            is planned once more, with the same seed, against discs inflated for that plan.
        """
        rel = np.asarray(rel_points, dtype=float).reshape(-1, 2)
        beliefs = np.asarray(beliefs, dtype=float)
        if beliefs.ndim == 2:
            decision = self._decide_channels(pose, rel, beliefs, unvisited, pose_cov)
        else:
            beliefs = beliefs.reshape(-1)
            if rel.shape[0] != beliefs.shape[0]:
                raise ValueError(f"beliefs: expected {rel.shape[0]} values, got {beliefs.shape[0]}")
            decision = self._decide(pose, rel, beliefs, pose_cov=pose_cov)
        if decision.waypoint is not None:
            self._note_waypoint(decision.waypoint, () if unvisited is None else tuple(int(c) for c in unvisited))
        return decision

    def _note_waypoint(self, waypoint: np.ndarray, unvisited: tuple[int, ...]) -> None:
        """Record a navigating decision; a stall of ``dead_end_decisions`` of them becomes a dead end.

        A stall: that many waypoints in a row within ``sensor_range / 2`` of their mean while the same targets
        stay unvisited. The robot is circling a peak that no target explains (two insiders within R_s of each
        other are each other's second source, docs/RESULTS.md); from then on it ignores the sensors it hears
        within ``sensor_range`` of the stall (:meth:`_trusted`). The world's word on which targets are visited
        is the only evidence used; the robot still never learns where a target is.
        """
        c = self.config
        if not c.robust or c.dead_end_decisions == 0:
            return
        self._recent.append((np.asarray(waypoint, dtype=float), unvisited))
        if len(self._recent) < c.dead_end_decisions or any(u != unvisited for _, u in self._recent):
            return
        points = np.array([w for w, _ in self._recent])
        mean = points.mean(axis=0)
        if np.hypot(*(points - mean).T).max() <= 0.5 * c.sensor_range:
            self.dead_ends.append((float(mean[0]), float(mean[1])))
            self._recent.clear()

    def _decide_channels(self, pose: tuple[float, float, float], rel: np.ndarray, beliefs: np.ndarray,
                         unvisited: Sequence[int] | None, pose_cov: Any = None) -> Decision:
        """The decision with one belief per channel, shape (M, K): the best unvisited channel's."""
        m, k = beliefs.shape
        if m != rel.shape[0]:
            raise ValueError(f"beliefs: expected {rel.shape[0]} rows, got {m}")
        channels = list(range(k)) if unvisited is None else [int(c) for c in unvisited]
        if any(not 0 <= ch < k for ch in channels):
            raise ValueError(f"unvisited: channels must be in [0, {k - 1}], got {channels}")
        best, best_belief, trusted = None, 0.0, {}
        for ch in channels:  # ascending: a tie goes to the lower channel
            trusted[ch] = self._trusted(pose, rel, beliefs[:, ch])
            top = float(trusted[ch].max()) if m else 0.0
            if top > best_belief:
                best, best_belief = ch, top
        if best is None:
            return Decision(state="waiting", waypoint=None, waypoint_belief=0.0, plan=None, heard=m)
        decision = self._decide(pose, rel, trusted[best], trusted=True, pose_cov=pose_cov)
        return dataclasses.replace(decision, channel=best)

    def _trusted(self, pose: tuple[float, float, float], rel: np.ndarray, beliefs: np.ndarray) -> np.ndarray:
        """The heard beliefs as the robot believes them, shape (M,): with ``robust``, each clipped to what its
        heard neighbourhood explains (:func:`sensor_agent.trust.clipped_beliefs`), and 0 for a sensor heard
        within ``sensor_range`` of a dead end; else as heard."""
        c = self.config
        if not (c.robust and rel.shape[0]):
            return beliefs
        # A spike is flattened to what its heard neighbourhood explains (an insider's claim included).
        out = clipped_beliefs(rel, beliefs, theta=c.theta, d_bar=c.d_bar, sensor_range=c.sensor_range)
        if self.dead_ends:
            heard_at = _offsets(pose, rel) + np.array([float(pose[0]), float(pose[1])])
            for end in self.dead_ends:
                out[np.hypot(*(heard_at - end).T) <= c.sensor_range] = 0.0
        return out

    def _decide(self, pose: tuple[float, float, float], rel: np.ndarray, beliefs: np.ndarray, *,
                trusted: bool = False, pose_cov: Any = None) -> Decision:
        """One channel's decision: rel (M, 2), beliefs (M,); ``trusted``: the robust clip ran already;
        ``pose_cov`` as in :meth:`decide`."""
        c = self.config
        if not trusted:
            beliefs = self._trusted(pose, rel, beliefs)
        if rel.shape[0] == 0 or not np.any(beliefs > 0.0):
            return Decision(state="waiting", waypoint=None, waypoint_belief=0.0, plan=None, heard=rel.shape[0])
        x, y, yaw = (float(v) for v in pose)
        offsets = _offsets(pose, rel)  # the surface lives in offsets from the robot
        origin = np.array([x, y])
        cov = np.zeros((3, 3)) if pose_cov is None else np.asarray(pose_cov, dtype=float).reshape(3, 3)
        grow = self.inflation_for((x, y, yaw), cov)
        discs = self.obstacles_for((x, y, yaw), grow)
        common = dict(kernel=c.kernel, sigma=c.rbf_sigma, smoothing=c.rbf_smoothing, radius=c.robot_range,
                      grid=c.waypoint_grid, free=self._free(origin, discs))
        try:
            found, ml = self._waypoint(offsets, beliefs, common)
        except ValueError as exc:
            if discs == c.obstacles or not str(exc).startswith("free: no free point"):
                raise
            # Inflated discs may cover the whole disc of robot_range (an odometry error of a hundred or
            # more), or the robot may be far out of the area: the waypoint is then sought outside the map's
            # own discs, in the bounds the planner gets; the plan still avoids the inflated discs if it can.
            free = self._free(origin, c.obstacles, self._bounds_for((x, y, yaw)))
            found, ml = self._waypoint(offsets, beliefs, {**common, "free": free})
        ml = None if ml is None else ml + origin
        waypoint = origin + found.xy
        seed = int(self._rng.integers(0, 2**31 - 1))
        plan = self._plan((x, y, yaw), waypoint, discs, seed)
        if grow > 0 and len(plan.controls):
            need = self.inflation_for((x, y, yaw), cov, plan.controls)
            if need > grow:
                discs = self.obstacles_for((x, y, yaw), need)
                plan = self._plan((x, y, yaw), waypoint, discs, seed)
        if grow > 0:
            plan = self._held((x, y, yaw), cov, plan, waypoint)
        self.decisions += 1
        return Decision(state="navigating", waypoint=waypoint, waypoint_belief=float(found.belief), plan=plan,
                        heard=rel.shape[0], ml_samples=ml, obstacles=discs, surface_points=offsets + origin,
                        smoothing=found.smoothing if c.rbf_smoothing == "auto" else None)
