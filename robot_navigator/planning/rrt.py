"""One kinodynamic RRT solve (Algorithm 3) on OMPL's ``control::RRT``, seeded, with an exact motion check.

The propagator is :func:`robot_navigator.kinematics.propagate`; a propagation step that leaves the area or
touches an obstacle (:func:`~robot_navigator.planning.geometry.step_clear`) returns a NaN state, which the
validity checker rejects, so OMPL truncates the edge at the last valid step. Seeding and the lifetime of
the OMPL objects: docs/PLANNING.md.
"""

from __future__ import annotations

import math
import threading
from typing import Callable, NamedTuple

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from robot_navigator import kinematics
from robot_navigator.planning.geometry import Bounds, Discs, Pose, escapable, in_obstacle, step_clear

__all__ = ["DEFAULT_GOAL_BIAS", "RrtSolution", "PointGoal", "ompl_seed", "arc_chords", "tree_edges", "solve"]

# Planning runs hundreds of times per mission; OMPL's per-solve Info lines are noise.
ou.setLogLevel(ou.LOG_WARN)

#: Fraction of RRT samples drawn at the goal (OMPL's default is 0.05).
DEFAULT_GOAL_BIAS = 0.05

# OMPL's seed generator is process-wide: one solve at a time reseeds it and draws from it.
_LOCK = threading.Lock()


class RrtSolution(NamedTuple):
    """What one :func:`solve` found, in plain Python/numpy values.

    Attributes
    ----------
    controls : list of (v, omega, duration)
        The solution path's controls (empty without a solution path).
    states : ndarray, shape (S, 3)
        OMPL's states of that path, ``(x, y, yaw)`` (just the start without a solution path).
    exact : bool
        The path reached the goal region.
    iterations : int
        RRT iterations run.
    tree_edges : ndarray, shape (E, 2, 2)
        The tree as chords (empty unless asked for).
    """

    controls: list
    states: np.ndarray
    exact: bool
    iterations: int
    tree_edges: np.ndarray


class PointGoal(ob.GoalSampleableRegion):
    """Disc of radius ``tolerance`` around (gx, gy), any heading, without dead ends.

    A dead end is a state from which no full circle at ``v_min`` is free (see
    :func:`~robot_navigator.planning.geometry.escapable`): the robot never stops, so a plan ending there
    would leave the next plan nothing to do. Its distance is reported as infinite, so it neither
    satisfies the goal nor becomes the approximate solution (the tree vertex nearest the
    goal), which would otherwise lead the robot into a corner it cannot leave.

    The check runs only where it can matter: in the disc, and for states nearer than
    every escapable state seen so far (RRT keeps the nearest as its approximate
    solution). Samples the goal point with heading ``yaw`` so that goal-biased RRT
    samples pull the tree towards it.
    """

    def __init__(self, si: oc.SpaceInformation, gx: float, gy: float, yaw: float,
                 tolerance: float, v_min: float, omega_max: float,
                 bounds: Bounds, obstacles: tuple[tuple[float, float, float], ...]) -> None:
        super().__init__(si)
        self._gx, self._gy, self._yaw = gx, gy, yaw
        self._tol = tolerance
        self._escape = (v_min, omega_max, bounds, obstacles)
        self._best = math.inf
        self.setThreshold(tolerance)

    def distanceGoal(self, state: ob.State) -> float:  # noqa: N802 (OMPL's name)
        x, y = state.getX(), state.getY()
        d = math.hypot(x - self._gx, y - self._gy)
        if d <= self._tol or d < self._best:
            if not escapable((x, y, state.getYaw()), *self._escape):
                return math.inf
            self._best = min(self._best, d)
        return d

    def sampleGoal(self, state: ob.State) -> None:  # noqa: N802
        state.setXY(self._gx, self._gy)
        state.setYaw(self._yaw)

    def maxSampleCount(self) -> int:  # noqa: N802
        return 1


def ompl_seed(seed: int) -> int:
    """OMPL's seed (a 32-bit unsigned int, never 0) for the non-negative planner ``seed``."""
    # 0 means "random" to OMPL; mixing through SeedSequence also decorrelates neighbouring seeds.
    s = int(np.random.SeedSequence(seed).generate_state(1, dtype=np.uint32)[0])
    return s if s != 0 else 1


def _reseed_ompl(seed: int) -> None:
    level = ou.getLogLevel()
    # Reseeding after the first RNG exists logs an error that does not apply here:
    # every RNG the plan uses is created after this call (docs/PLANNING.md, "Determinism").
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level)


def arc_chords(parent: Pose, child: tuple[float, float], max_turn: float = 0.25) -> list[list[list[float]]]:
    """Chords of the constant-curvature arc that leaves ``parent`` along its heading and ends
    at ``child`` (every tree edge is such an arc), each turning by at most ``max_turn``.

    Returns
    -------
    list of [[x0, y0], [x1, y1]]
        Empty when ``child`` is the parent's position.
    """
    x0, y0, yaw0 = parent
    dx, dy = child[0] - x0, child[1] - y0
    chord = math.hypot(dx, dy)
    if chord == 0.0:
        return []
    # The chord bisects the heading change of a circular arc.
    half = math.atan2(math.cos(yaw0) * dy - math.sin(yaw0) * dx,
                      math.cos(yaw0) * dx + math.sin(yaw0) * dy)
    turn = 2.0 * half
    length = chord if abs(half) < 1e-12 else chord * half / math.sin(half)
    n = max(1, int(math.ceil(abs(turn) / max_turn)))
    pts = [(x0, y0)] + [kinematics.propagate(x0, y0, yaw0, length, turn, i / n)[:2]
                        for i in range(1, n)] + [(child[0], child[1])]
    return [[list(pts[i]), list(pts[i + 1])] for i in range(n)]


def tree_edges(planner: oc.RRT, si: oc.SpaceInformation) -> np.ndarray:
    """The planner's tree as chords of its arcs, shape (E, 2, 2)."""
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    poses = []
    for i in range(data.numVertices()):
        st = data.getVertex(i).getState()
        poses.append((st.getX(), st.getY(), st.getYaw()))
    segs: list[list[list[float]]] = []
    for i in range(len(poses)):
        for j in data.getEdges(i):
            segs.extend(arc_chords(poses[i], poses[j][:2]))
    return np.asarray(segs, dtype=float).reshape(-1, 2, 2)


def _set_sampling_window(space: ob.SE2StateSpace, start: Pose, goal: tuple[float, float], bounds: Bounds,
                         margin: float) -> None:
    """Positions are sampled in the box of start and goal grown by ``margin``, clipped to ``bounds``."""
    xmin, ymin, xmax, ymax = bounds
    sb = ob.RealVectorBounds(2)
    # RandConf draws (x, y) from the sampling window, not from the whole area: the
    # receding-horizon tree of §4.3 only needs the neighbourhood of the leg, and a
    # window this size reaches the goal far more often for the same budget.
    sb.setLow(0, max(xmin, min(start[0], goal[0]) - margin))
    sb.setHigh(0, min(xmax, max(start[0], goal[0]) + margin))
    sb.setLow(1, max(ymin, min(start[1], goal[1]) - margin))
    sb.setHigh(1, min(ymax, max(start[1], goal[1]) + margin))
    space.setBounds(sb)


def _set_control_bounds(cspace: oc.RealVectorControlSpace, v_min: float, v_max: float,
                        omega_max: float) -> None:
    cb = ob.RealVectorBounds(2)
    cb.setLow(0, v_min)
    cb.setHigh(0, v_max)
    cb.setLow(1, -omega_max)
    cb.setHigh(1, omega_max)
    cspace.setBounds(cb)


# The callbacks capture only floats and tuples: no OMPL object, hence no C++ reference cycle.

def _validity_checker(bounds: Bounds, obstacles: Discs) -> Callable[[ob.State], bool]:
    xmin, ymin, xmax, ymax = bounds

    def is_valid(state) -> bool:
        x, y = state.getX(), state.getY()
        # NaN (a colliding step, see _step_propagator) fails these comparisons.
        return xmin <= x <= xmax and ymin <= y <= ymax and not in_obstacle(x, y, obstacles)

    return is_valid


def _step_propagator(bounds: Bounds, obstacles: Discs) -> Callable[..., None]:
    propagate = kinematics.propagate

    def propagate_step(state, control, duration, result) -> None:
        x0, y0, yaw0 = state.getX(), state.getY(), state.getYaw()
        v, omega = control[0], control[1]
        x1, y1, yaw1 = propagate(x0, y0, yaw0, v, omega, duration)
        if not step_clear(x0, y0, yaw0, v, omega, duration, x1, y1, bounds, obstacles):
            x1 = y1 = math.nan
        result.setXY(x1, y1)
        result.setYaw(yaw1 if yaw1 < math.pi else -math.pi)

    return propagate_step


def _solve_within(ss: oc.SimpleSetup, iterations: int) -> int:
    """Run the planner for at most ``iterations`` iterations; the number run."""
    # RRT evaluates the condition once per iteration, so counting calls is an exact,
    # machine-independent budget.
    calls = [0]

    def budget_spent() -> bool:
        calls[0] += 1
        return calls[0] > iterations

    ss.solve(ob.PlannerTerminationCondition(budget_spent))
    return min(calls[0], iterations)


def _solution_path(ss: oc.SimpleSetup, start: Pose) -> tuple[list, np.ndarray, bool]:
    """(controls, states (S, 3), exact) of the solution path; no controls and the start alone without
    one."""
    raw: list[tuple[float, float, float]] = []
    ompl_states = np.asarray([start], dtype=float)
    exact = False
    if ss.haveSolutionPath():
        exact = ss.haveExactSolutionPath()
        path = ss.getSolutionPath()
        for i in range(path.getControlCount()):
            c = path.getControl(i)
            raw.append((c[0], c[1], path.getControlDuration(i)))
        ompl_states = np.asarray(
            [(s.getX(), s.getY(), s.getYaw())
             for s in (path.getState(i) for i in range(path.getStateCount()))], dtype=float)
    return raw, ompl_states, exact


def solve(start: Pose, goal: tuple[float, float], *, bounds: Bounds,
          obstacles: tuple[tuple[float, float, float], ...], v_min: float, v_max: float, omega_max: float,
          step: float, min_steps: int, max_steps: int, iterations: int, goal_tolerance: float,
          seed: int, with_tree: bool, goal_bias: float, margin: float) -> RrtSolution:
    """One OMPL ``control::RRT`` solve from ``start`` towards the goal disc; every OMPL object dies with
    this frame.

    Parameters
    ----------
    start : (x, y, yaw)
        Inside ``bounds``, outside every obstacle, yaw in (-pi, pi].
    goal : (x, y)
    seed : int
        OMPL's seed (see :func:`ompl_seed`).
    margin : float
        Growth of the sampling window around start and goal.

    The other parameters are those of :func:`robot_navigator.planning.plan_path`, already validated.
    """
    with _LOCK:
        _reseed_ompl(seed)
        space = ob.SE2StateSpace()
        _set_sampling_window(space, start, goal, bounds, margin)
        cspace = oc.RealVectorControlSpace(space, 2)
        _set_control_bounds(cspace, v_min, v_max, omega_max)
        is_valid = _validity_checker(bounds, obstacles)
        propagate_step = _step_propagator(bounds, obstacles)
        ss = oc.SimpleSetup(cspace)
        ss.setStateValidityChecker(is_valid)
        ss.setStatePropagator(propagate_step)
        si = ss.getSpaceInformation()
        si.setPropagationStepSize(step)
        si.setMinMaxControlDuration(min_steps, max_steps)

        st = space.allocState()
        st.setXY(start[0], start[1])
        # OMPL's SO2 bounds are [-pi, pi) and wrap_angle's range is (-pi, pi]: a start heading
        # of exactly pi would be an invalid start state.
        st.setYaw(start[2] if start[2] < math.pi else -math.pi)
        ss.setStartState(st)
        goal_yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
        goal_region = PointGoal(si, goal[0], goal[1], goal_yaw, goal_tolerance, v_min, omega_max,
                                bounds, obstacles)
        ss.setGoal(goal_region)
        planner = oc.RRT(si)
        planner.setGoalBias(goal_bias)
        ss.setPlanner(planner)

        used = _solve_within(ss, iterations)
        raw, ompl_states, exact = _solution_path(ss, start)
        edges = tree_edges(planner, si) if with_tree else np.zeros((0, 2, 2))
    return RrtSolution(raw, ompl_states, exact, used, edges)
