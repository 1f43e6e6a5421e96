"""Kinodynamic RRT of Algorithm 3 on OMPL's ``control::RRT``.

The robot is the unicycle of Eq. 9 with controls ``(v, omega)`` in
``[v_min, v_max] x [-omega_max, omega_max]``. Each tree edge applies one
control for ``min_steps .. max_steps`` propagation steps of ``step`` time
units. The state propagator is :func:`robot_navigator.kinematics.propagate`
(the exact closed form), so the plan is exactly the motion world_sim
executes.

Motion validity is exact, not sampled: the propagator tests the arc of every
propagation step against the circular obstacles and the area bounds in
closed form, and marks a colliding step by returning a NaN state, which the
validity checker rejects. OMPL then truncates the edge at the last valid
step (``propagateWhileValid``). No obstacle inflation is needed, so a robot
may start close to a wall or an obstacle.

Determinism. Every OMPL sampler draws its seed from one process-wide seed
generator when it is constructed. ``ompl.util.RNG.setSeed`` reseeds that
generator even after sampling has started (OMPL logs an error saying it "will
not lead to deterministic sampling", which is only true of RNGs that already
exist). ``plan_path`` reseeds it and then builds every OMPL object afresh, so
all the planner's RNGs derive from ``seed`` alone, in-process and across
processes. The module lock keeps two threads from interleaving seed draws.

Interpreter exit. nanobind warns about "leaked" instances that are alive at
exit. All OMPL objects are locals of ``plan_path``/``dubins_length`` and the
Python callbacks handed to OMPL hold no OMPL object, so there is no reference
cycle through C++ (which the garbage collector cannot see) and everything is
freed on return.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from numbers import Integral
from typing import Sequence

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from robot_navigator import kinematics

__all__ = ["Plan", "plan_path", "dubins_length", "DEFAULT_GOAL_BIAS"]

# Planning runs hundreds of times per mission; OMPL's per-solve Info lines are noise.
ou.setLogLevel(ou.LOG_WARN)

#: Fraction of RRT samples drawn at the goal (OMPL's default is 0.05).
DEFAULT_GOAL_BIAS = 0.05

# Same threshold as kinematics.propagate for treating a step as straight.
_STRAIGHT = 1e-9
_TWO_PI = 2.0 * math.pi
_LOCK = threading.Lock()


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
        The last state is within ``goal_tolerance`` of the goal. Otherwise the
        plan is OMPL's approximate solution: the path to the tree vertex
        nearest the goal.
    goal_distance : float
        Euclidean distance from the last state to the goal.
    tree_edges : ndarray, shape (E, 2, 2)
        The RRT as line segments ``[[x0, y0], [x1, y1]]``; each tree edge is an
        arc, drawn as one or more chords. Empty unless ``with_tree``.
    iterations : int
        RRT iterations run (≤ the budget; fewer when the goal was reached).
    """

    controls: np.ndarray
    states: np.ndarray
    exact: bool
    goal_distance: float
    tree_edges: np.ndarray
    iterations: int

    @property
    def length(self) -> float:
        """Path length, the sum of ``v * duration``."""
        return float(np.sum(self.controls[:, 0] * self.controls[:, 2]))


# ----------------------------------------------------------------------
# Input validation

def _finite_tuple(name: str, value: object, n: int) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {n} numbers, got {value!r}") from None
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {tuple(arr.tolist())}")
    return tuple(float(a) for a in arr)


def _finite(name: str, value: object) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {out!r}")
    return out


def _int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ValueError(f"{name}: expected an int, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {value!r}")
    return int(value)


def _obstacles(value: object) -> tuple[tuple[float, float, float], ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"obstacles: expected (x, y, r) triples, got {value!r}") from None
    if arr.size == 0:
        return ()
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"obstacles: expected shape (M, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("obstacles: must be finite")
    if np.any(arr[:, 2] <= 0):
        raise ValueError(f"obstacles: radii must be > 0, got min {arr[:, 2].min()!r}")
    return tuple((float(x), float(y), float(r)) for x, y, r in arr)


# ----------------------------------------------------------------------
# Exact geometry of one propagation step

def _in_obstacle(x: float, y: float, obstacles: Sequence[tuple[float, float, float]]) -> bool:
    for cx, cy, r in obstacles:
        if (x - cx) ** 2 + (y - cy) ** 2 <= r * r:
            return True
    return False


def _angle_in_sweep(angle: float, a0: float, sweep: float) -> bool:
    """Whether ``angle`` lies on the arc of angles from ``a0`` over signed ``sweep``."""
    if abs(sweep) >= _TWO_PI:
        return True
    rel = math.fmod((angle - a0) * math.copysign(1.0, sweep), _TWO_PI)
    if rel < 0.0:
        rel += _TWO_PI
    return rel <= abs(sweep)


def _step_clear(x0: float, y0: float, yaw0: float, v: float, omega: float, duration: float,
                x1: float, y1: float, bounds: tuple[float, float, float, float],
                obstacles: Sequence[tuple[float, float, float]]) -> bool:
    """Whether the motion from (x0, y0, yaw0) under (v, omega) for ``duration``,
    which ends at (x1, y1), stays in ``bounds`` and out of every obstacle disc.

    Exact for obstacles. For bounds the start is assumed inside (it is a valid tree
    state), which with the end point and the arc's axis extremes decides.
    """
    xmin, ymin, xmax, ymax = bounds
    if not (xmin <= x1 <= xmax and ymin <= y1 <= ymax):
        return False
    reach = abs(v) * duration  # arc length: no point of the motion is further from the start
    if abs(omega) < _STRAIGHT or reach == 0.0:
        # Straight segment (or no motion): the box is convex, so the end points decide.
        dx, dy = x1 - x0, y1 - y0
        seg2 = dx * dx + dy * dy
        for cx, cy, r in obstacles:
            ox, oy = cx - x0, cy - y0
            if ox * ox + oy * oy > (r + reach) ** 2:
                continue
            t = 0.0 if seg2 == 0.0 else min(1.0, max(0.0, (ox * dx + oy * dy) / seg2))
            if (ox - t * dx) ** 2 + (oy - t * dy) ** 2 <= r * r:
                return False
        return True
    # Circular arc about the centre (px, py) with radius rad, swept from polar angle a0.
    turn_r = v / omega
    px, py = x0 - turn_r * math.sin(yaw0), y0 + turn_r * math.cos(yaw0)
    rad = abs(turn_r)
    a0 = math.atan2(y0 - py, x0 - px)
    sweep = omega * duration
    # The arc bulges beyond its end points only where it passes an axis-extreme angle.
    for ang, ex, ey in ((0.0, px + rad, py), (math.pi, px - rad, py),
                        (0.5 * math.pi, px, py + rad), (-0.5 * math.pi, px, py - rad)):
        if not (xmin <= ex <= xmax and ymin <= ey <= ymax) and _angle_in_sweep(ang, a0, sweep):
            return False
    for cx, cy, r in obstacles:
        ox, oy = cx - x0, cy - y0
        if ox * ox + oy * oy > (r + reach) ** 2:
            continue
        if ox * ox + oy * oy <= r * r or (x1 - cx) ** 2 + (y1 - cy) ** 2 <= r * r:
            return False
        qx, qy = cx - px, cy - py
        rho = math.hypot(qx, qy)
        # The nearest point of the full circle to the centre of the obstacle is on the ray
        # through it; if that point is on the arc it is the arc's nearest point, otherwise an
        # end point is (both checked above).
        if rho > 0.0 and _angle_in_sweep(math.atan2(qy, qx), a0, sweep) and abs(rho - rad) <= r:
            return False
        if rho == 0.0 and rad <= r:
            return False
    return True


# ----------------------------------------------------------------------
# OMPL glue

class _PointGoal(ob.GoalSampleableRegion):
    """Disc of radius ``tolerance`` around (gx, gy), any heading.

    Samples the goal point with heading ``yaw`` so that goal-biased RRT
    samples pull the tree towards it.
    """

    def __init__(self, si: oc.SpaceInformation, gx: float, gy: float, yaw: float,
                 tolerance: float) -> None:
        super().__init__(si)
        self._gx, self._gy, self._yaw = gx, gy, yaw
        self.setThreshold(tolerance)

    def distanceGoal(self, state: ob.State) -> float:  # noqa: N802 (OMPL's name)
        return math.hypot(state.getX() - self._gx, state.getY() - self._gy)

    def sampleGoal(self, state: ob.State) -> None:  # noqa: N802
        state.setXY(self._gx, self._gy)
        state.setYaw(self._yaw)

    def maxSampleCount(self) -> int:  # noqa: N802
        return 1


def _ompl_seed(seed: int) -> int:
    # OMPL's seed is a 32-bit unsigned int and 0 means "random"; mixing through
    # SeedSequence also decorrelates neighbouring seeds.
    s = int(np.random.SeedSequence(seed).generate_state(1, dtype=np.uint32)[0])
    return s if s != 0 else 1


def _set_ompl_seed(seed: int) -> None:
    level = ou.getLogLevel()
    # Reseeding after the first RNG exists logs an error that does not apply here:
    # every RNG the plan uses is created after this call (see module docstring).
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level)


def _arc_chords(parent: tuple[float, float, float], child: tuple[float, float],
                max_turn: float = 0.25) -> list[list[list[float]]]:
    """Chords of the constant-curvature arc that leaves ``parent`` along its heading and ends
    at ``child`` (every tree edge is such an arc)."""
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


def _tree_edges(planner: oc.RRT, si: oc.SpaceInformation) -> np.ndarray:
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    poses = []
    for i in range(data.numVertices()):
        st = data.getVertex(i).getState()
        poses.append((st.getX(), st.getY(), st.getYaw()))
    segs: list[list[list[float]]] = []
    for i in range(len(poses)):
        for j in data.getEdges(i):
            segs.extend(_arc_chords(poses[i], poses[j][:2]))
    return np.asarray(segs, dtype=float).reshape(-1, 2, 2)


def _chain(start: tuple[float, float, float], controls: np.ndarray) -> np.ndarray:
    out = [start]
    x, y, yaw = start
    for v, omega, duration in controls:
        x, y, yaw = kinematics.propagate(x, y, yaw, v, omega, duration)
        out.append((x, y, yaw))
    return np.asarray(out, dtype=float).reshape(-1, 3)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# ----------------------------------------------------------------------

def plan_path(start: tuple[float, float, float], goal: tuple[float, float], *,
              bounds: tuple[float, float, float, float],
              obstacles: Sequence[tuple[float, float, float]] = (),
              v_min: float, v_max: float, omega_max: float, step: float,
              min_steps: int, max_steps: int, iterations: int, goal_tolerance: float,
              seed: int, with_tree: bool = False, goal_bias: float = DEFAULT_GOAL_BIAS,
              sample_margin: float | None = None) -> Plan:
    """Control sequence from ``start`` to within ``goal_tolerance`` of ``goal`` (Algorithm 3).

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
        Propagation step (time units); controls last a whole number of steps.
    min_steps, max_steps : int
        Duration range of one control, in steps.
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

    Returns
    -------
    Plan
        ``K = 0`` (``states`` is just the start) if the start is already within
        ``goal_tolerance``. If the goal is not reached within the budget, the
        plan to the tree vertex nearest the goal, with ``exact=False``.

    Raises
    ------
    ValueError
        One line naming the offending argument.
    """
    start_t = _finite_tuple("start", start, 3)
    goal_t = _finite_tuple("goal", goal, 2)
    bounds_t = _finite_tuple("bounds", bounds, 4)
    xmin, ymin, xmax, ymax = bounds_t
    if not (xmin < xmax and ymin < ymax):
        raise ValueError(f"bounds: expected xmin < xmax and ymin < ymax, got {bounds_t}")
    obs = _obstacles(obstacles)
    v_min = _finite("v_min", v_min)
    v_max = _finite("v_max", v_max)
    if v_min < 0:
        raise ValueError(f"v_min: must be >= 0, got {v_min!r}")
    if v_max <= 0:
        raise ValueError(f"v_max: must be > 0, got {v_max!r}")
    if v_min > v_max:
        raise ValueError(f"v_min: must be <= v_max ({v_max!r}), got {v_min!r}")
    omega_max = _finite("omega_max", omega_max)
    if omega_max < 0:
        raise ValueError(f"omega_max: must be >= 0, got {omega_max!r}")
    step = _finite("step", step)
    if step <= 0:
        raise ValueError(f"step: must be > 0, got {step!r}")
    min_steps = _int("min_steps", min_steps, 1)
    max_steps = _int("max_steps", max_steps, 1)
    if max_steps < min_steps:
        raise ValueError(f"max_steps: must be >= min_steps ({min_steps}), got {max_steps}")
    iterations = _int("iterations", iterations, 1)
    goal_tolerance = _finite("goal_tolerance", goal_tolerance)
    if goal_tolerance <= 0:
        raise ValueError(f"goal_tolerance: must be > 0, got {goal_tolerance!r}")
    seed = _int("seed", seed, 0)
    goal_bias = _finite("goal_bias", goal_bias)
    if not 0.0 <= goal_bias <= 1.0:
        raise ValueError(f"goal_bias: must be in [0, 1], got {goal_bias!r}")
    if sample_margin is not None:
        sample_margin = float(sample_margin)
        if not sample_margin >= 0:
            raise ValueError(f"sample_margin: must be >= 0 or None, got {sample_margin!r}")
    sx, sy, syaw = start_t
    syaw = kinematics.wrap_angle(syaw)
    start_t = (sx, sy, syaw)
    if not (xmin <= sx <= xmax and ymin <= sy <= ymax):
        raise ValueError(f"start: ({sx}, {sy}) is outside bounds {bounds_t}")
    if _in_obstacle(sx, sy, obs):
        raise ValueError(f"start: ({sx}, {sy}) is inside an obstacle")

    gx, gy = goal_t
    if math.hypot(gx - sx, gy - sy) <= goal_tolerance:
        return Plan(controls=_frozen(np.zeros((0, 3))), states=_frozen(np.asarray([start_t])),
                    exact=True, goal_distance=math.hypot(gx - sx, gy - sy),
                    tree_edges=_frozen(np.zeros((0, 2, 2))), iterations=0)

    margin = sample_margin if sample_margin is not None else max(
        0.25 * math.hypot(gx - sx, gy - sy), v_max * step * max_steps)
    with _LOCK:
        raw, _, exact, used, edges = _solve(
            start_t, goal_t, bounds_t, obs, v_min, v_max, omega_max, step, min_steps,
            max_steps, iterations, goal_tolerance, _ompl_seed(seed), with_tree, goal_bias,
            margin)

    controls = np.asarray(raw, dtype=float).reshape(-1, 3)
    # Re-chained over whole controls, exactly as world_sim will apply them; equal to
    # OMPL's step-by-step states up to rounding (tested).
    states = _chain(start_t, controls)
    goal_distance = math.hypot(states[-1, 0] - gx, states[-1, 1] - gy)
    return Plan(controls=_frozen(controls), states=_frozen(states), exact=bool(exact),
                goal_distance=goal_distance, tree_edges=_frozen(edges), iterations=used)


def _solve(start, goal, bounds, obs, v_min, v_max, omega_max, step, min_steps, max_steps,
           iterations, tolerance, ompl_seed, with_tree, goal_bias, margin):
    """One OMPL solve; returns plain Python/numpy values only, so every OMPL object
    dies with this frame."""
    xmin, ymin, xmax, ymax = bounds
    _set_ompl_seed(ompl_seed)

    space = ob.SE2StateSpace()
    sb = ob.RealVectorBounds(2)
    # RandConf draws (x, y) from the sampling window, not from the whole area: the
    # receding-horizon tree of §4.3 only needs the neighbourhood of the leg, and a
    # window this size reaches the goal far more often for the same budget.
    sb.setLow(0, max(xmin, min(start[0], goal[0]) - margin))
    sb.setHigh(0, min(xmax, max(start[0], goal[0]) + margin))
    sb.setLow(1, max(ymin, min(start[1], goal[1]) - margin))
    sb.setHigh(1, min(ymax, max(start[1], goal[1]) + margin))
    space.setBounds(sb)
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(0, v_min)
    cb.setHigh(0, v_max)
    cb.setLow(1, -omega_max)
    cb.setHigh(1, omega_max)
    cspace.setBounds(cb)

    # Callbacks capture only floats and tuples: no OMPL object, hence no C++ reference cycle.
    def is_valid(state) -> bool:
        x, y = state.getX(), state.getY()
        # NaN (a colliding step, see below) fails these comparisons.
        return xmin <= x <= xmax and ymin <= y <= ymax and not _in_obstacle(x, y, obs)

    propagate = kinematics.propagate

    def propagate_step(state, control, duration, result) -> None:
        x0, y0, yaw0 = state.getX(), state.getY(), state.getYaw()
        v, omega = control[0], control[1]
        x1, y1, yaw1 = propagate(x0, y0, yaw0, v, omega, duration)
        if not _step_clear(x0, y0, yaw0, v, omega, duration, x1, y1, bounds, obs):
            x1 = y1 = math.nan
        result.setXY(x1, y1)
        result.setYaw(yaw1)

    ss = oc.SimpleSetup(cspace)
    ss.setStateValidityChecker(is_valid)
    ss.setStatePropagator(propagate_step)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(step)
    si.setMinMaxControlDuration(min_steps, max_steps)

    st = space.allocState()
    st.setXY(start[0], start[1])
    st.setYaw(start[2])
    ss.setStartState(st)
    goal_yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
    goal_region = _PointGoal(si, goal[0], goal[1], goal_yaw, tolerance)
    ss.setGoal(goal_region)
    planner = oc.RRT(si)
    planner.setGoalBias(goal_bias)
    ss.setPlanner(planner)

    # RRT evaluates the condition once per iteration, so counting calls is an exact,
    # machine-independent budget.
    calls = [0]

    def budget_spent() -> bool:
        calls[0] += 1
        return calls[0] > iterations

    ss.solve(ob.PlannerTerminationCondition(budget_spent))
    used = min(calls[0], iterations)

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
    edges = _tree_edges(planner, si) if with_tree else np.zeros((0, 2, 2))
    return raw, ompl_states, exact, used, edges


def dubins_length(start: tuple[float, float, float], goal: tuple[float, float, float],
                  turning_radius: float) -> float:
    """Length of the shortest forward path of bounded curvature (Dubins) between two poses.

    Parameters
    ----------
    start, goal : (x, y, yaw)
    turning_radius : float
        Minimum turning radius, > 0 (``v / omega_max`` for the unicycle at speed ``v``).

    Returns
    -------
    float
        OMPL ``DubinsStateSpace`` distance.
    """
    s = _finite_tuple("start", start, 3)
    g = _finite_tuple("goal", goal, 3)
    turning_radius = _finite("turning_radius", turning_radius)
    if turning_radius <= 0:
        raise ValueError(f"turning_radius: must be > 0, got {turning_radius!r}")
    space = ob.DubinsStateSpace(turning_radius)
    a = space.allocState()
    b = space.allocState()
    a.setXY(s[0], s[1])
    a.setYaw(kinematics.wrap_angle(s[2]))
    b.setXY(g[0], g[1])
    b.setYaw(kinematics.wrap_angle(g[2]))
    out = float(space.distance(a, b))
    del a, b, space
    return out
