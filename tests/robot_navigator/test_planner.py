"""Tests of the OMPL kinodynamic RRT (Algorithm 3) and its kinodynamic shortcutting."""

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from robot_navigator import planner
from robot_navigator.kinematics import propagate, rollout
from robot_navigator.planner import Plan, dubins_length, plan_path

REPO = Path(__file__).resolve().parents[2]

# Scenario defaults (world_sim.sim.scenario.Scenario).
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


def test_different_seeds_give_different_rrt_paths():
    digests = {_digest(plan_path(START, GOAL, seed=s, shortcut=False, **KW)) for s in range(5)}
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
    plan = plan_path(START, GOAL, obstacles=BLOCKING, seed=seed, shortcut=False, **KW)
    assert plan.method == "rrt"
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
def test_rrt_controls_within_limits(seed):
    plan = plan_path(START, GOAL, obstacles=BLOCKING, seed=seed, shortcut=False, **KW)
    v, omega, d = plan.controls.T
    assert np.all((v >= KW["v_min"]) & (v <= KW["v_max"]))
    assert np.all(np.abs(omega) <= KW["omega_max"])
    steps = d / KW["step"]
    assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.all((np.round(steps) >= KW["min_steps"]) & (np.round(steps) <= KW["max_steps"]))
    assert plan.length == pytest.approx(float(np.sum(v * d)))
    assert plan.rrt_length == pytest.approx(plan.length)


@pytest.mark.parametrize("seed", range(4))
def test_shortcut_controls_within_limits_and_states_chained(seed):
    plan = plan_path(START, GOAL, obstacles=BLOCKING, seed=seed, **KW)
    assert plan.method == "rrt+shortcut"
    v, omega, d = plan.controls.T
    assert np.all((v >= KW["v_min"]) & (v <= KW["v_max"]))
    assert np.all(np.abs(omega) <= KW["omega_max"])
    # Steered controls may last a fraction of a step, never more than max_steps steps.
    assert np.all((d > 0) & (d <= KW["max_steps"] * KW["step"]))
    x, y, yaw = START
    for i, (vi, wi, di) in enumerate(plan.controls):
        x, y, yaw = propagate(x, y, yaw, vi, wi, di)
        assert_array_equal(plan.states[i + 1], (x, y, yaw))


# ----------------------------------------------------------------------
# Validity

@pytest.mark.parametrize("seed", range(6))
def test_dense_trajectory_never_enters_an_obstacle(seed):
    # The start is 1 unit from the first obstacle (closer than half a step at v_max),
    # and a second obstacle sits across the way.
    obstacles = ((160.0, 140.0, 30.0), (100.0, 112.0, 11.0), (200.0, 200.0, 15.0))
    plan = plan_path(START, GOAL, obstacles=obstacles, seed=seed, **KW)
    assert plan.method == "rrt+shortcut" and plan.exact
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
    assert plan.method == "rrt+shortcut"
    traj = _dense(plan)
    posts = np.asarray(POSTS)
    dist = np.hypot(traj[:, None, 0] - posts[None, :, 0], traj[:, None, 1] - posts[None, :, 1])
    assert np.all(dist > posts[None, :, 2])


@pytest.mark.parametrize("seed", range(6))
def test_dense_trajectory_stays_in_bounds(seed):
    # Start in the corner (1, 1) of the scenario, heading out of the area across y = 0: a
    # left turn at v_max (radius 20) would cross the wall, one at v_min (radius 4) does not.
    bounds = (0.0, 0.0, 80.0, 80.0)
    plan = plan_path((1.0, 1.0, -0.6), (60.0, 60.0), **{**KW, "bounds": bounds}, seed=seed)
    assert plan.exact and plan.method == "rrt+shortcut"
    traj = _dense(plan)
    assert np.all((traj[:, 0] >= 0.0) & (traj[:, 0] <= 80.0))
    assert np.all((traj[:, 1] >= 0.0) & (traj[:, 1] <= 80.0))


@pytest.mark.parametrize("seed", range(3))
def test_no_plan_into_a_dead_end(seed):
    # In the corner facing out: every forward motion, even the tightest turn (radius 4),
    # leaves the area within a few units. No state the RRT can reach is a goal or may end a
    # plan (the robot could never move again), so the plan is empty rather than a drive into
    # the corner.
    bounds = (0.0, 0.0, 80.0, 80.0)
    plan = plan_path((1.0, 1.0, -2.4), (60.0, 60.0), **{**KW, "bounds": bounds}, seed=seed)
    assert not plan.exact and plan.iterations == KW["iterations"]
    assert plan.controls.shape == (0, 3)
    raw = plan_path((1.0, 1.0, -2.4), (60.0, 60.0), **{**KW, "bounds": bounds}, seed=seed,
                    shortcut=False)
    assert raw.controls.shape == (0, 3)


def test_plans_end_where_the_robot_can_keep_moving():
    # Goals hugging an obstacle: the plan must not arrive facing into it.
    obstacles = ((150.0, 80.0, 40.0),)
    for seed, goal in enumerate([(111.0, 71.0), (109.1, 71.6), (112.0, 60.0), (111.5, 92.0)]):
        plan = plan_path((1.0, 1.0, 0.79), goal, obstacles=obstacles, seed=seed,
                         **{**KW, "bounds": (0.0, 0.0, 500.0, 500.0)})
        assert plan.exact
        end = tuple(plan.states[-1])
        # A full circle at v_min (radius 4) one way or the other is free.
        assert any(planner._follow(end, [(KW["v_min"], s * KW["omega_max"], 4 * math.pi)],
                                   KW["bounds"], obstacles) is not None for s in (1.0, -1.0))


@pytest.mark.parametrize("seed", range(3))
def test_slow_turn_when_a_v_max_turn_would_leave_the_area(seed):
    # Facing the wall x = 0 from 5 units away with the goal behind: both v_max turning
    # circles (radius 20) cross the wall, the v_min one (radius 4) does not.
    bounds = (0.0, 0.0, 200.0, 200.0)
    start, goal = (5.0, 100.0, math.pi), (100.0, 100.0)
    plan = plan_path(start, goal, **{**KW, "bounds": bounds}, seed=seed)
    assert plan.exact and plan.method == "rrt+shortcut"
    assert plan.controls[0, 0] == KW["v_min"] and abs(plan.controls[0, 1]) == KW["omega_max"]
    assert plan.length <= plan.rrt_length + 1e-9
    traj = _dense(plan)
    assert np.all((traj[:, :2] >= 0.0) & (traj[:, :2] <= 200.0))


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
    kw = {**KW, "iterations": 400}
    plan = plan_path(START, GOAL, obstacles=obstacles, seed=0, **kw)
    assert not plan.exact and not plan.rrt_exact
    assert plan.iterations == 400
    assert 20.0 < plan.goal_distance < math.hypot(GOAL[0] - START[0], GOAL[1] - START[1])
    # Shortcutting keeps the RRT's nearest approach and does not lengthen the way there.
    raw = plan_path(START, GOAL, obstacles=obstacles, seed=0, shortcut=False, **kw)
    assert plan.goal_distance == pytest.approx(raw.goal_distance, abs=1e-6)
    assert plan.length <= raw.length + 1e-9


def test_budget_of_one_iteration():
    plan = plan_path(START, GOAL, seed=0, with_tree=True, shortcut=False, **{**KW, "iterations": 1})
    assert plan.iterations == 1 and plan.method == "rrt"
    assert len(plan.controls) <= 1
    assert len(plan.tree_edges) <= 2 * math.ceil(KW["max_steps"] * KW["step"] * KW["omega_max"]
                                                 / 0.25)


def test_direct_steer_reaches_the_goal_the_budget_did_not():
    plan = plan_path(START, GOAL, seed=0, **{**KW, "iterations": 1})
    assert plan.iterations == 1 and not plan.rrt_exact
    assert plan.exact and plan.method == "rrt+shortcut"
    assert plan.goal_distance < 1e-6


def test_start_heading_of_exactly_pi_is_a_valid_start():
    # wrap_angle returns pi itself; OMPL's SO2 bounds are [-pi, pi).
    plan = plan_path((100.0, 100.0, math.pi), GOAL, seed=0, shortcut=False, **KW)
    assert plan.exact and plan.iterations > 0 and len(plan.controls) > 0


def test_empty_plan_when_already_at_goal():
    plan = plan_path(START, (START[0] + 3.0, START[1] + 4.0), seed=0, **KW)
    assert plan.controls.shape == (0, 3)
    assert_allclose(plan.states, [START])
    assert plan.exact and plan.iterations == 0 and plan.method == "none"
    assert plan.goal_distance == pytest.approx(5.0)
    assert plan.tree_edges.shape == (0, 2, 2)


def test_plan_arrays_are_read_only():
    plan = plan_path(START, GOAL, seed=0, **KW)
    with pytest.raises(ValueError, match="read-only"):
        plan.controls[0, 0] = 1.0


# ----------------------------------------------------------------------
# Kinodynamic shortcutting

@pytest.mark.parametrize("obstacles", [(), BLOCKING, POSTS], ids=["open", "blocking", "posts"])
@pytest.mark.parametrize("seed", range(3))
def test_shortcut_is_never_longer_than_the_rrt_path(obstacles, seed):
    plan = plan_path(START, GOAL, obstacles=obstacles, seed=seed, **KW)
    raw = plan_path(START, GOAL, obstacles=obstacles, seed=seed, shortcut=False, **KW)
    assert raw.exact and plan.exact and plan.rrt_exact
    # The same RRT ran underneath.
    assert plan.rrt_length == raw.length and plan.iterations == raw.iterations
    assert plan.length <= raw.length + 1e-9
    assert plan.method == "rrt+shortcut" and plan.length < raw.length


def test_open_field_plans_are_near_dubins():
    radius = KW["v_max"] / KW["omega_max"]
    starts = [(50.0, 400.0, -1.0), (250.0, 250.0, 3.0), (300.0, 100.0, 1.2), (120.0, 200.0, -2.5)]
    goals = [(180.0, 330.0), (150.0, 260.0), (420.0, 220.0), (160.0, 90.0)]
    ratios = []
    for seed in range(8):
        start, goal = starts[seed % 4], goals[seed % 4]
        plan = plan_path(start, goal, seed=seed, **KW)
        assert plan.exact
        ratios.append(plan.length / dubins_length(start, tuple(plan.states[-1]), radius))
        # Never below the optimum of the tightest turning radius the controls allow.
        tightest = KW["v_min"] / KW["omega_max"]
        assert plan.length >= dubins_length(start, tuple(plan.states[-1]), tightest) - 1e-9
    assert sum(r <= 1.05 for r in ratios) >= 7


# A row of discs across the whole straight route (gaps of 2 units between them).
WALL = tuple((160.0 + 12.0 * k * 0.6, 140.0 - 12.0 * k * 0.8, 5.0) for k in range(-6, 7))


def test_wall_across_the_direct_route():
    steer = planner._Steer(KW["v_min"], KW["v_max"], KW["omega_max"], KW["max_steps"] * KW["step"])
    # Every direct steer from the start to the goal hits the wall ...
    cands = steer.to_point(START, GOAL)
    assert cands
    assert all(planner._follow(START, c, KW["bounds"], WALL) is None for _, c, _ in cands)
    for seed in range(3):
        plan = plan_path(START, GOAL, obstacles=WALL, seed=seed, **KW)
        # ... so the plan is built on the RRT's way around it, still exact and valid.
        assert plan.method == "rrt+shortcut" and plan.exact and plan.rrt_exact
        assert plan.goal_distance <= KW["goal_tolerance"]
        traj = _dense(plan)
        walls = np.asarray(WALL)
        dist = np.hypot(traj[:, None, 0] - walls[None, :, 0], traj[:, None, 1] - walls[None, :, 1])
        assert np.all(dist > walls[None, :, 2])
        assert plan.length <= plan.rrt_length + 1e-9


def test_shortcut_is_deterministic():
    a = plan_path(START, GOAL, obstacles=POSTS, seed=5, **KW)
    b = plan_path(START, GOAL, obstacles=POSTS, seed=5, **KW)
    assert_array_equal(a.controls, b.controls)


@settings(max_examples=200, deadline=None)
@given(st.floats(-50.0, 50.0), st.floats(-50.0, 50.0), st.floats(-math.pi, math.pi),
       st.floats(-math.pi, math.pi), st.sampled_from([0.1, 1.0, 3.0]))
@example(30.0, 0.0, 0.0, 0.0, 1.0)  # dead ahead: LSL and RSR are the straight line
def test_dubins_words_reach_their_target_and_match_ompl(x, y, yaw0, yaw1, scale):
    # OMPL rounds the distance between (nearly) coincident poses to 0 (its DUBINS_EPS).
    assume(math.hypot(x, y) * scale > 1e-3)
    steer = planner._Steer(2.0, 10.0, 0.5, 5.0)
    start = (0.0, 0.0, yaw0)
    target = np.array([[scale * x, scale * y, yaw1]])
    lengths, segs = steer.to_poses(start, target)
    assert np.isfinite(lengths[0, :2]).all()  # LSL and RSR always exist
    for w in np.flatnonzero(np.isfinite(lengths[0])):
        controls = steer.word_controls(int(w), segs[0, w])
        end = planner._follow(start, controls, (-1e4, -1e4, 1e4, 1e4), ())
        assert_allclose(end[:2], target[0, :2], atol=1e-6)
        assert _ang_diff(end[2], yaw1) < 1e-6
        assert sum(v * d for v, _, d in controls) == pytest.approx(lengths[0, w], abs=1e-6)
        assert all(0 < d <= 5.0 for _, _, d in controls)
    assert np.nanmin(lengths[0]) == pytest.approx(dubins_length(start, tuple(target[0]), 20.0),
                                                  abs=1e-6)
    if (x, y, yaw0, yaw1) == (30.0, 0.0, 0.0, 0.0):
        assert lengths[0, 0] == pytest.approx(30.0) and lengths[0, 1] == pytest.approx(30.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-80.0, 80.0), st.floats(-80.0, 80.0), st.floats(-math.pi, math.pi),
       st.sampled_from([2.0, 0.0]))
@example(0.0, 0.0, 3.0, 2.0)  # the start itself: on both turning circles, up to rounding
@example(30.0, 0.0, 0.0, 2.0)  # dead ahead: no turn, not a full circle
def test_point_steer_turns_then_drives_straight_to_the_point(x, y, yaw, v_min):
    steer = planner._Steer(v_min, 10.0, 0.5, 5.0)
    start = (0.0, 0.0, yaw)
    cands = steer.to_point(start, (x, y))
    if math.hypot(x, y - 20.0) >= 20.0 or math.hypot(x, y + 20.0) >= 20.0:
        assert cands  # outside one of the v_max turning circles
    if (x, y) == (30.0, 0.0) and yaw == 0.0:
        assert cands[0][0] == pytest.approx(30.0)
    for length, controls, _ in cands:
        end = planner._follow(start, controls, (-1e4, -1e4, 1e4, 1e4), ())
        assert_allclose(end[:2], (x, y), atol=1e-6)
        assert sum(v * d for v, _, d in controls) == pytest.approx(length, abs=1e-6)
        # One turn direction, then straight: the omegas never change sign.
        omegas = [w for _, w, _ in controls if w != 0.0]
        assert len(set(np.sign(omegas))) <= 1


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


# Turn rates whose radius v / omega is 1e5 .. 1e13: nearly straight arcs, where a check built
# on the arc's centre would lose the digits that decide a grazing contact.
TINY = st.one_of(st.floats(1e-12, 1e-5), st.floats(-1e-5, -1e-12))


@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 10.0), TINY, st.floats(0.1, 5.0),
       st.floats(-1.0, 1.0), st.floats(0.0, 1.0), st.floats(0.5, 15.0))
def test_step_check_with_tiny_turn_rates_matches_dense_sampling(yaw, v, omega, d, side, along, r):
    # Obstacles placed to graze the motion: their edge within about 1e-6 of the path.
    x0, y0 = 0.0, 0.0
    px, py, _ = propagate(x0, y0, yaw, v, omega, along * d)
    off = r + side * 1e-6
    cx, cy = px - off * math.sin(yaw), py + off * math.cos(yaw)
    if math.hypot(cx, cy) <= r:
        return
    x1, y1, _ = propagate(x0, y0, yaw, v, omega, d)
    clear = planner._step_clear(x0, y0, yaw, v, omega, d, x1, y1, (-1e3, -1e3, 1e3, 1e3),
                                ((cx, cy, r),))
    n = 4000
    pts = np.array([propagate(x0, y0, yaw, v, omega, d * i / n)[:2] for i in range(n + 1)])
    gap = np.min(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy)) - r
    if gap < -1e-9:
        assert not clear
    # Between samples a near-straight path bows by at most ~ spacing^2 / r towards the centre.
    if gap > (v * d / n) ** 2 / r + 1e-9:
        assert clear


@settings(max_examples=300, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(0.5, 10.0), TINY, st.floats(0.1, 5.0),
       st.floats(-1e-6, 1e-6))
def test_step_check_bounds_with_tiny_turn_rates(dyaw, v, omega, d, margin):
    # Driving along the wall x = 20 (heading pi/2 + dyaw / 1e6): the arc's bulge decides.
    yaw = 0.5 * math.pi + dyaw * 1e-6
    bounds = (0.0, 0.0, 20.0, 100.0)
    x0 = 20.0 - margin if margin > 0 else 20.0
    x1, y1, _ = propagate(x0, 1.0, yaw, v, omega, d)
    clear = planner._step_clear(x0, 1.0, yaw, v, omega, d, x1, y1, bounds, ())
    n = 4000
    xs = np.array([propagate(x0, 1.0, yaw, v, omega, d * i / n)[0] for i in range(n + 1)])
    if xs.max() > 20.0 + 1e-12:
        assert not clear
    if xs.max() < 20.0 - 1e-9:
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
    ({"shortcut": 1}, r"^shortcut: expected a bool, got 1$"),
])
def test_bad_inputs_raise_one_line_naming_the_argument(change, message):
    args = {"start": START, "goal": GOAL, "obstacles": BLOCKING, "seed": 0, **KW, **change}
    start, goal = args.pop("start"), args.pop("goal")
    with pytest.raises(ValueError, match=message) as info:
        plan_path(start, goal, **args)
    assert "\n" not in str(info.value)
