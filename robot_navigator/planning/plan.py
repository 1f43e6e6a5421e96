"""The planner's result, :class:`Plan`, and its pipeline :func:`plan_path`: the RRT of Algorithm 3, then
kinodynamic shortcutting of its path (docs/PLANNING.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from robot_navigator import kinematics
from robot_navigator.planning.dubins import Steer
from robot_navigator.planning.geometry import Bounds, Discs, Pose, chain_states, escapable, in_obstacle
from robot_navigator.planning.rrt import DEFAULT_GOAL_BIAS, ompl_seed, solve
from robot_navigator.planning.shortcut import shortcut_passes
from robot_navigator.planning.validation import finite_number, finite_numbers, int_at_least, obstacle_discs

__all__ = ["Plan", "plan_path"]


@dataclass(frozen=True, eq=False)
class Plan:
    """Result of :func:`plan_path`.

    Attributes
    ----------
    controls : ndarray, shape (K, 3)
        Rows of ``(v, omega, duration)``, applied in order.
    states : ndarray, shape (K + 1, 3)
        ``(x, y, yaw)``: the start, then the end of each control, chained with
        :func:`robot_navigator.kinematics.propagate` over ``controls``.
    exact : bool
        The last state is within ``goal_tolerance`` of the goal and is no dead end
        (a full circle at ``v_min`` is free from it, so the robot, which never stops,
        can still move). Otherwise the plan ends at the RRT vertex nearest the goal
        (OMPL's approximate solution).
    goal_distance : float
        Euclidean distance from the last state to the goal.
    tree_edges : ndarray, shape (E, 2, 2)
        The RRT as line segments ``[[x0, y0], [x1, y1]]``; each tree edge is an
        arc, drawn as one or more chords. Empty unless ``with_tree``.
    iterations : int
        RRT iterations run (≤ the budget; fewer when the goal was reached).
    method : str
        ``"rrt"``: the controls are the RRT's path as OMPL returned it (shortcutting
        off, or it found nothing shorter); ``"rrt+shortcut"``: the RRT's path after
        kinodynamic shortcutting; ``"none"``: the start was already within
        ``goal_tolerance`` and nothing was planned. A closed-loop navigator suffixes
        ``"+cut"`` or ``"+escape"`` when it drives less than the plan, or an escape
        (:mod:`robot_navigator.clearance`).
    rrt_length : float
        Length of the RRT's own path, before shortcutting.
    rrt_exact : bool
        Whether the RRT's own path reached the goal disc. ``exact and not rrt_exact``
        means the shortcut's steer reached a goal the RRT's budget did not.
    """

    controls: np.ndarray
    states: np.ndarray
    exact: bool
    goal_distance: float
    tree_edges: np.ndarray
    iterations: int
    method: str
    rrt_length: float
    rrt_exact: bool

    @property
    def length(self) -> float:
        """Path length, the sum of ``v * duration``."""
        return float(np.sum(self.controls[:, 0] * self.controls[:, 2]))


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _checked_bounds(bounds: object) -> Bounds:
    bounds_t = finite_numbers("bounds", bounds, 4)
    xmin, ymin, xmax, ymax = bounds_t
    if not (xmin < xmax and ymin < ymax):
        raise ValueError(f"bounds: expected xmin < xmax and ymin < ymax, got {bounds_t}")
    return bounds_t


def _checked_speeds(v_min: object, v_max: object, omega_max: object) -> tuple[float, float, float]:
    v_min = finite_number("v_min", v_min)
    v_max = finite_number("v_max", v_max)
    if v_min < 0:
        raise ValueError(f"v_min: must be >= 0, got {v_min!r}")
    if v_max <= 0:
        raise ValueError(f"v_max: must be > 0, got {v_max!r}")
    if v_min > v_max:
        raise ValueError(f"v_min: must be <= v_max ({v_max!r}), got {v_min!r}")
    omega_max = finite_number("omega_max", omega_max)
    if omega_max < 0:
        raise ValueError(f"omega_max: must be >= 0, got {omega_max!r}")
    return v_min, v_max, omega_max


def _checked_steps(step: object, min_steps: object, max_steps: object) -> tuple[float, int, int]:
    step = finite_number("step", step)
    if step <= 0:
        raise ValueError(f"step: must be > 0, got {step!r}")
    min_steps = int_at_least("min_steps", min_steps, 1)
    max_steps = int_at_least("max_steps", max_steps, 1)
    if max_steps < min_steps:
        raise ValueError(f"max_steps: must be >= min_steps ({min_steps}), got {max_steps}")
    return step, min_steps, max_steps


def _checked_options(iterations: object, goal_tolerance: object, seed: object, goal_bias: object,
                     shortcut: object, sample_margin: object) -> tuple[int, float, int, float, bool, float | None]:
    iterations = int_at_least("iterations", iterations, 1)
    goal_tolerance = finite_number("goal_tolerance", goal_tolerance)
    if goal_tolerance <= 0:
        raise ValueError(f"goal_tolerance: must be > 0, got {goal_tolerance!r}")
    seed = int_at_least("seed", seed, 0)
    goal_bias = finite_number("goal_bias", goal_bias)
    if not 0.0 <= goal_bias <= 1.0:
        raise ValueError(f"goal_bias: must be in [0, 1], got {goal_bias!r}")
    if not isinstance(shortcut, bool):
        raise ValueError(f"shortcut: expected a bool, got {shortcut!r}")
    if sample_margin is not None:
        sample_margin = float(sample_margin)  # type: ignore[arg-type]
        if not sample_margin >= 0:
            raise ValueError(f"sample_margin: must be >= 0 or None, got {sample_margin!r}")
    return iterations, goal_tolerance, seed, goal_bias, shortcut, sample_margin


def _checked_start(start: tuple[float, ...], bounds: Bounds, obstacles: Discs) -> Pose:
    """The start with its yaw wrapped; it must lie in ``bounds`` and outside every obstacle."""
    sx, sy, syaw = start
    xmin, ymin, xmax, ymax = bounds
    if not (xmin <= sx <= xmax and ymin <= sy <= ymax):
        raise ValueError(f"start: ({sx}, {sy}) is outside bounds {bounds}")
    if in_obstacle(sx, sy, obstacles):
        raise ValueError(f"start: ({sx}, {sy}) is inside an obstacle")
    return (sx, sy, kinematics.wrap_angle(syaw))


def _already_there(start: Pose, goal_distance: float) -> Plan:
    """The plan of no controls, for a start within the goal tolerance."""
    return Plan(controls=_frozen(np.zeros((0, 3))), states=_frozen(np.asarray([start])),
                exact=True, goal_distance=goal_distance,
                tree_edges=_frozen(np.zeros((0, 2, 2))), iterations=0, method="none",
                rrt_length=0.0, rrt_exact=True)


def plan_path(start: tuple[float, float, float], goal: tuple[float, float], *,
              bounds: tuple[float, float, float, float],
              obstacles: Sequence[tuple[float, float, float]] = (),
              v_min: float, v_max: float, omega_max: float, step: float,
              min_steps: int, max_steps: int, iterations: int, goal_tolerance: float,
              seed: int, with_tree: bool = False, goal_bias: float = DEFAULT_GOAL_BIAS,
              sample_margin: float | None = None, shortcut: bool = True) -> Plan:
    """Control sequence from ``start`` to within ``goal_tolerance`` of ``goal``: the RRT of
    Algorithm 3, then kinodynamic shortcutting of its path (see docs/PLANNING.md).

    Parameters
    ----------
    start : (x, y, yaw)
        Pose of the robot; must be inside ``bounds`` and outside every obstacle.
    goal : (x, y)
        Any heading at the goal is accepted.
    bounds : (xmin, ymin, xmax, ymax)
        The robot's area; states and the whole motion stay inside.
    obstacles : sequence of (x, y, r)
        Closed discs the motion must not touch.
    v_min, v_max : float
        Speed range, ``0 <= v_min <= v_max``, ``v_max > 0``.
    omega_max : float
        Turn rates are in ``[-omega_max, omega_max]``, ``omega_max >= 0``.
    step : float
        Propagation step (time units); the RRT's controls last a whole number of steps.
    min_steps, max_steps : int
        Duration range of one RRT control, in steps. Steered controls last at most
        ``max_steps`` steps, possibly a fraction of a step.
    iterations : int
        RRT iteration budget K; planning stops earlier once the goal is reached.
    goal_tolerance : float
        Radius of the goal disc, > 0.
    seed : int
        Non-negative; the same seed and inputs give the same plan.
    with_tree : bool
        Also return the tree as segments in ``Plan.tree_edges``.
    goal_bias : float
        Probability in [0, 1] that an RRT sample is the goal.
    sample_margin : float or None
        RRT samples positions in the bounding box of ``start`` and ``goal`` grown by
        this margin, clipped to ``bounds``; ``math.inf`` samples all of ``bounds``.
        None: ``max(0.25 * |goal - start|, v_max * step * max_steps)`` (a quarter of
        the leg, at least the longest single control).
    shortcut : bool
        Post-process the RRT's path by kinodynamic shortcutting (docs/PLANNING.md).
        False returns the RRT's path as OMPL found it.

    Returns
    -------
    Plan
        ``K = 0`` (``states`` is just the start, ``method="none"``) if the start is
        already within ``goal_tolerance``. If neither the RRT within its budget nor a
        steer reaches the goal, the plan to the tree vertex nearest the goal that is no
        dead end, with ``exact=False`` (``K = 0`` if every vertex is a dead end).

    Raises
    ------
    ValueError
        One line naming the offending argument.
    """
    start_t = finite_numbers("start", start, 3)
    goal_t = finite_numbers("goal", goal, 2)
    bounds_t = _checked_bounds(bounds)
    obs = obstacle_discs(obstacles)
    v_min, v_max, omega_max = _checked_speeds(v_min, v_max, omega_max)
    step, min_steps, max_steps = _checked_steps(step, min_steps, max_steps)
    iterations, goal_tolerance, seed, goal_bias, shortcut, sample_margin = _checked_options(
        iterations, goal_tolerance, seed, goal_bias, shortcut, sample_margin)
    start_t = _checked_start(start_t, bounds_t, obs)

    sx, sy, _ = start_t
    gx, gy = goal_t
    if math.hypot(gx - sx, gy - sy) <= goal_tolerance:
        return _already_there(start_t, math.hypot(gx - sx, gy - sy))

    margin = sample_margin if sample_margin is not None else max(
        0.25 * math.hypot(gx - sx, gy - sy), v_max * step * max_steps)
    rrt = solve(start_t, goal_t, bounds=bounds_t, obstacles=obs, v_min=v_min, v_max=v_max,
                omega_max=omega_max, step=step, min_steps=min_steps, max_steps=max_steps,
                iterations=iterations, goal_tolerance=goal_tolerance, seed=ompl_seed(seed),
                with_tree=with_tree, goal_bias=goal_bias, margin=margin)

    controls = np.asarray(rrt.controls, dtype=float).reshape(-1, 3)
    rrt_exact = bool(rrt.exact)
    rrt_length = float(np.sum(controls[:, 0] * controls[:, 2]))
    exact = rrt.exact
    method = "rrt"
    if shortcut and omega_max > 0.0:
        steer = Steer(v_min=v_min, v_max=v_max, omega_max=omega_max, max_duration=max_steps * step)
        controls, method = shortcut_passes(start_t, controls, goal_t, rrt_exact=rrt_exact,
                                           goal_tolerance=goal_tolerance, step=step, steer=steer,
                                           bounds=bounds_t, obstacles=obs)
    # Re-chained over whole controls, exactly as world_sim will apply them; for the RRT's
    # own path equal to OMPL's step-by-step states up to rounding (tested).
    states = chain_states(start_t, controls)
    goal_distance = math.hypot(states[-1, 0] - gx, states[-1, 1] - gy)
    if method != "rrt":
        exact = goal_distance <= goal_tolerance and escapable(
            tuple(states[-1]), v_min, omega_max, bounds_t, obs)
    return Plan(controls=_frozen(controls), states=_frozen(states), exact=bool(exact),
                goal_distance=goal_distance, tree_edges=_frozen(rrt.tree_edges), iterations=rrt.iterations,
                method=method, rrt_length=rrt_length, rrt_exact=rrt_exact)
