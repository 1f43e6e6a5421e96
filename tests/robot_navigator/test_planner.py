"""Tests of the OMPL kinodynamic RRT (Algorithm 3)."""

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from robot_navigator import planner
from robot_navigator.kinematics import propagate, rollout
from robot_navigator.planner import Plan, dubins_length, plan_path

REPO = Path(__file__).resolve().parents[2]

# Scenario defaults (world_sim.scenario.Scenario).
KW = dict(bounds=(0.0, 0.0, 500.0, 500.0), v_min=2.0, v_max=10.0, omega_max=0.5, step=0.5,
          min_steps=1, max_steps=10, iterations=3000, goal_tolerance=5.0)
START = (100.0, 100.0, 0.3)
GOAL = (220.0, 180.0)
# An obstacle on the straight line between start and goal.
BLOCKING = ((160.0, 140.0, 30.0),)


def _ang_diff(a, b):
    return np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)


def _digest(plan: Plan) -> str:
    return hashlib.sha256(plan.controls.tobytes() + plan.states.tobytes()).hexdigest()


def _dense(plan: Plan) -> np.ndarray:
    return rollout(tuple(plan.states[0]), plan.controls, 0.05)


# ----------------------------------------------------------------------
# Determinism

def test_same_seed_same_plan_in_process():
    a = plan_path(START, GOAL, obstacles=BLOCKING, seed=7, **KW)
    plan_path(START, GOAL, obstacles=BLOCKING, seed=8, **KW)  # other RNG use in between
    b = plan_path(START, GOAL, obstacles=BLOCKING, seed=7, **KW)
    assert_array_equal(a.controls, b.controls)
    assert_array_equal(a.states, b.states)
    assert a.iterations == b.iterations and a.exact == b.exact


def test_different_seeds_give_different_plans():
    digests = {_digest(plan_path(START, GOAL, seed=s, **KW)) for s in range(5)}
    assert len(digests) >= 4


_SCRIPT = """
import hashlib
from robot_navigator.planner import plan_path
kw = dict(bounds=(0.0, 0.0, 500.0, 500.0), v_min=2.0, v_max=10.0, omega_max=0.5, step=0.5,
          min_steps=1, max_steps=10, iterations=3000, goal_tolerance=5.0)
p = plan_path((100.0, 100.0, 0.3), (220.0, 180.0), obstacles=((160.0, 140.0, 30.0),), seed=7,
              with_tree=True, **kw)
print(hashlib.sha256(p.controls.tobytes() + p.states.tobytes()).hexdigest())
"""


def test_same_plan_across_processes_and_clean_exit():
    here = plan_path(START, GOAL, obstacles=BLOCKING, seed=7, **KW)
    out = subprocess.run([sys.executable, "-c", _SCRIPT], cwd=REPO, capture_output=True,
                         text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == _digest(here)
    # No nanobind "leaked" report at exit and no OMPL log lines (Info, or the reseed Error).
    assert out.stderr == ""


def test_tree_does_not_change_the_plan():
    a = plan_path(START, GOAL, obstacles=BLOCKING, seed=3, **KW)
    b = plan_path(START, GOAL, obstacles=BLOCKING, seed=3, with_tree=True, **KW)
    assert_array_equal(a.controls, b.controls)
    assert a.tree_edges.shape == (0, 2, 2)
    assert b.tree_edges.ndim == 3 and b.tree_edges.shape[1:] == (2, 2)
    assert len(b.tree_edges) >= len(b.controls)
    # The tree grows from the start.
    assert np.any(np.all(np.isclose(b.tree_edges[:, 0], START[:2]), axis=1))


# ----------------------------------------------------------------------
# Consistency with the closed form

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_states_match_ompl_and_chained_closed_form(seed):
    plan = plan_path(START, GOAL, obstacles=BLOCKING, seed=seed, **KW)
    raw, ompl_states, exact, used, _ = planner._solve(
        START, GOAL, KW["bounds"], BLOCKING, KW["v_min"], KW["v_max"], KW["omega_max"],
        KW["step"], KW["min_steps"], KW["max_steps"], KW["iterations"], KW["goal_tolerance"],
        planner._ompl_seed(seed), False, planner.DEFAULT_GOAL_BIAS,
        max(0.25 * math.hypot(GOAL[0] - START[0], GOAL[1] - START[1]), 50.0))
    assert_array_equal(plan.controls, np.asarray(raw).reshape(-1, 3))
    assert plan.states.shape == (len(plan.controls) + 1, 3)
    assert_allclose(plan.states[:, :2], ompl_states[:, :2], atol=1e-9, rtol=0)
    assert np.all(_ang_diff(plan.states[:, 2], ompl_states[:, 2]) < 1e-9)
    x, y, yaw = START
    for i, (v, omega, d) in enumerate(plan.controls):
        x, y, yaw = propagate(x, y, yaw, v, omega, d)
        assert_array_equal(plan.states[i + 1], (x, y, yaw))


@pytest.mark.parametrize("seed", range(4))
def test_controls_within_limits(seed):
    plan = plan_path(START, GOAL, obstacles=BLOCKING, seed=seed, **KW)
    v, omega, d = plan.controls.T
    assert np.all((v >= KW["v_min"]) & (v <= KW["v_max"]))
    assert np.all(np.abs(omega) <= KW["omega_max"])
    steps = d / KW["step"]
    assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.all((np.round(steps) >= KW["min_steps"]) & (np.round(steps) <= KW["max_steps"]))
    assert plan.length == pytest.approx(float(np.sum(v * d)))


# ----------------------------------------------------------------------
# Validity

@pytest.mark.parametrize("seed", range(6))
def test_dense_trajectory_never_enters_an_obstacle(seed):
    # The start is 1 unit from the first obstacle (closer than half a step at v_max),
    # and a second obstacle sits across the way.
    obstacles = ((160.0, 140.0, 30.0), (100.0, 112.0, 11.0), (200.0, 200.0, 15.0))
    plan = plan_path(START, GOAL, obstacles=obstacles, seed=seed, **KW)
    assert len(plan.controls) > 0
    traj = _dense(plan)
    for cx, cy, r in obstacles:
        assert np.min(np.hypot(traj[:, 0] - cx, traj[:, 1] - cy)) > r


# Posts thinner than one propagation step (v_max * step = 5): checking the states at
# the step ends alone would let the motion jump across them.
POSTS = tuple((x, y, 1.0) for x in np.arange(130.0, 200.0, 7.0)
              for y in np.arange(110.0, 180.0, 7.0))


@pytest.mark.parametrize("seed", range(4))
def test_dense_trajectory_never_crosses_thin_posts(seed):
    plan = plan_path(START, GOAL, obstacles=POSTS, seed=seed, **KW)
    assert len(plan.controls) > 0
    traj = _dense(plan)
    posts = np.asarray(POSTS)
    dist = np.hypot(traj[:, None, 0] - posts[None, :, 0], traj[:, None, 1] - posts[None, :, 1])
    assert np.all(dist > posts[None, :, 2])


@pytest.mark.parametrize("seed", range(6))
def test_dense_trajectory_stays_in_bounds(seed):
    # Start in the corner facing out of the area, as in the scenario (1, 1).
    bounds = (0.0, 0.0, 80.0, 80.0)
    plan = plan_path((1.0, 1.0, -2.4), (60.0, 60.0), **{**KW, "bounds": bounds}, seed=seed)
    assert len(plan.controls) > 0
    traj = _dense(plan)
    assert np.all((traj[:, 0] >= 0.0) & (traj[:, 0] <= 80.0))
    assert np.all((traj[:, 1] >= 0.0) & (traj[:, 1] <= 80.0))


def test_goal_reached_in_open_field_for_most_seeds():
    plans = [plan_path((50.0, 400.0, -1.0), (180.0, 330.0), seed=s, **KW) for s in range(10)]
    reached = [p.goal_distance <= KW["goal_tolerance"] for p in plans]
    assert sum(reached) >= 9
    for p in plans:
        end = p.states[-1]
        assert p.goal_distance == pytest.approx(math.hypot(end[0] - 180.0, end[1] - 330.0))
        assert p.exact == (p.goal_distance <= KW["goal_tolerance"])
        assert p.iterations <= KW["iterations"]


def test_unreachable_goal_spends_the_budget_and_returns_the_nearest_approach():
    # The goal is the centre of an obstacle: only an approximate plan exists.
    obstacles = ((220.0, 180.0, 20.0),)
    plan = plan_path(START, GOAL, obstacles=obstacles, seed=0, **{**KW, "iterations": 400})
    assert not plan.exact
    assert plan.iterations == 400
    assert 20.0 < plan.goal_distance < math.hypot(GOAL[0] - START[0], GOAL[1] - START[1])


def test_budget_of_one_iteration():
    plan = plan_path(START, GOAL, seed=0, with_tree=True, **{**KW, "iterations": 1})
    assert plan.iterations == 1
    assert len(plan.controls) <= 1
    assert len(plan.tree_edges) <= 2 * math.ceil(KW["max_steps"] * KW["step"] * KW["omega_max"]
                                                 / 0.25)


def test_empty_plan_when_already_at_goal():
    plan = plan_path(START, (START[0] + 3.0, START[1] + 4.0), seed=0, **KW)
    assert plan.controls.shape == (0, 3)
    assert_allclose(plan.states, [START])
    assert plan.exact and plan.iterations == 0
    assert plan.goal_distance == pytest.approx(5.0)
    assert plan.tree_edges.shape == (0, 2, 2)


def test_plan_arrays_are_read_only():
    plan = plan_path(START, GOAL, seed=0, **KW)
    with pytest.raises(ValueError, match="read-only"):
        plan.controls[0, 0] = 1.0


# ----------------------------------------------------------------------
# Exact step check against a dense rollout

@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 10.0),
       st.one_of(st.just(0.0), st.floats(-1.0, -1e-3), st.floats(1e-3, 1.0)),
       st.floats(0.1, 5.0), st.floats(-30.0, 30.0), st.floats(-30.0, 30.0),
       st.floats(0.5, 15.0))
def test_step_check_matches_dense_sampling(yaw, v, omega, d, cx, cy, r):
    x0, y0 = 0.0, 0.0
    if math.hypot(cx, cy) <= r:
        return  # a start inside the obstacle is never propagated
    x1, y1, _ = propagate(x0, y0, yaw, v, omega, d)
    clear = planner._step_clear(x0, y0, yaw, v, omega, d, x1, y1, (-1e3, -1e3, 1e3, 1e3),
                                ((cx, cy, r),))
    n = 2000
    pts = np.array([propagate(x0, y0, yaw, v, omega, d * i / n)[:2] for i in range(n + 1)])
    gap = np.min(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy)) - r
    spacing = v * d / n
    if gap < -1e-9:
        assert not clear
    if gap > spacing:
        assert clear


@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 10.0),
       st.one_of(st.just(0.0), st.floats(-1.0, -1e-3), st.floats(1e-3, 1.0)),
       st.floats(0.1, 5.0), st.floats(0.0, 20.0), st.floats(0.0, 20.0))
def test_step_check_bounds_match_dense_sampling(yaw, v, omega, d, x0, y0):
    bounds = (0.0, 0.0, 20.0, 20.0)
    x1, y1, _ = propagate(x0, y0, yaw, v, omega, d)
    clear = planner._step_clear(x0, y0, yaw, v, omega, d, x1, y1, bounds, ())
    n = 2000
    pts = np.array([propagate(x0, y0, yaw, v, omega, d * i / n)[:2] for i in range(n + 1)])
    outside = np.max(np.maximum(-pts, pts - 20.0))  # > 0: some sample leaves the box
    if outside > 1e-9:
        assert not clear
    if outside < -v * d / n:
        assert clear


# ----------------------------------------------------------------------
# Dubins reference length

def test_dubins_straight_and_u_turn():
    assert dubins_length((0.0, 0.0, 0.0), (30.0, 0.0, 0.0), 4.0) == pytest.approx(30.0)
    # A left U-turn onto the parallel lane 2r away is half a circle.
    assert dubins_length((0.0, 0.0, 0.0), (0.0, 8.0, math.pi), 4.0) == pytest.approx(4.0 * math.pi)


def test_plan_is_no_shorter_than_dubins():
    plan = plan_path(START, GOAL, obstacles=BLOCKING, seed=1, **KW)
    end = plan.states[-1]
    # The slowest turn has the smallest radius: v_min / omega_max.
    assert plan.length >= dubins_length(START, tuple(end), KW["v_min"] / KW["omega_max"]) - 1e-9


def test_dubins_rejects_bad_radius():
    with pytest.raises(ValueError, match=r"^turning_radius: must be > 0, got 0\.0$"):
        dubins_length((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.0)


# ----------------------------------------------------------------------
# Input validation

@pytest.mark.parametrize("change, message", [
    ({"start": (600.0, 100.0, 0.0)}, r"^start: \(600\.0, 100\.0\) is outside bounds"),
    ({"start": (160.0, 140.0, 0.0)}, r"^start: \(160\.0, 140\.0\) is inside an obstacle$"),
    ({"start": (math.nan, 100.0, 0.0)}, r"^start: must be finite"),
    ({"start": (1.0, 2.0)}, r"^start: expected shape \(3,\), got \(2,\)$"),
    ({"goal": (math.inf, 1.0)}, r"^goal: must be finite"),
    ({"bounds": (0.0, 0.0, -1.0, 500.0)}, r"^bounds: expected xmin < xmax and ymin < ymax"),
    ({"obstacles": ((1.0, 2.0),)}, r"^obstacles: expected shape \(M, 3\), got \(1, 2\)$"),
    ({"obstacles": ((1.0, 2.0, 0.0),)}, r"^obstacles: radii must be > 0"),
    ({"v_min": 11.0}, r"^v_min: must be <= v_max \(10\.0\), got 11\.0$"),
    ({"v_min": -1.0}, r"^v_min: must be >= 0, got -1\.0$"),
    ({"v_max": math.nan}, r"^v_max: must be finite, got nan$"),
    ({"omega_max": -0.1}, r"^omega_max: must be >= 0, got -0\.1$"),
    ({"step": 0.0}, r"^step: must be > 0, got 0\.0$"),
    ({"min_steps": 0}, r"^min_steps: must be >= 1, got 0$"),
    ({"max_steps": 2, "min_steps": 3}, r"^max_steps: must be >= min_steps \(3\), got 2$"),
    ({"iterations": 0}, r"^iterations: must be >= 1, got 0$"),
    ({"iterations": 10.5}, r"^iterations: expected an int, got 10\.5$"),
    ({"goal_tolerance": 0.0}, r"^goal_tolerance: must be > 0, got 0\.0$"),
    ({"seed": -1}, r"^seed: must be >= 0, got -1$"),
    ({"goal_bias": 1.5}, r"^goal_bias: must be in \[0, 1\], got 1\.5$"),
    ({"sample_margin": -1.0}, r"^sample_margin: must be >= 0 or None, got -1\.0$"),
])
def test_bad_inputs_raise_one_line_naming_the_argument(change, message):
    args = {"start": START, "goal": GOAL, "obstacles": BLOCKING, "seed": 0, **KW, **change}
    start, goal = args.pop("start"), args.pop("goal")
    with pytest.raises(ValueError, match=message) as info:
        plan_path(start, goal, **args)
    assert "\n" not in str(info.value)
