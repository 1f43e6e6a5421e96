"""Kinodynamic shortcutting of the RRT's path: never longer, exact checks, near Dubins in the open."""

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from robot_navigator.kinematics import propagate
from robot_navigator.planning import dubins_length, plan_path
from robot_navigator.planning.dubins import Steer
from robot_navigator.planning.geometry import end_if_clear
from tests.robot_navigator.planning.cases import BLOCKING, GOAL, KW, POSTS, START, WALL, dense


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
    traj = dense(plan)
    assert np.all((traj[:, :2] >= 0.0) & (traj[:, :2] <= 200.0))



def test_direct_steer_reaches_the_goal_the_budget_did_not():
    plan = plan_path(START, GOAL, seed=0, **{**KW, "iterations": 1})
    assert plan.iterations == 1 and not plan.rrt_exact
    assert plan.exact and plan.method == "rrt+shortcut"
    assert plan.goal_distance < 1e-6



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



def test_wall_across_the_direct_route():
    steer = Steer(v_min=KW["v_min"], v_max=KW["v_max"], omega_max=KW["omega_max"],
                  max_duration=KW["max_steps"] * KW["step"])
    # Every direct steer from the start to the goal hits the wall ...
    cands = steer.to_point(START, GOAL)
    assert cands
    assert all(end_if_clear(START, c, KW["bounds"], WALL) is None for _, c, _ in cands)
    for seed in range(3):
        plan = plan_path(START, GOAL, obstacles=WALL, seed=seed, **KW)
        # ... so the plan is built on the RRT's way around it, still exact and valid.
        assert plan.method == "rrt+shortcut" and plan.exact and plan.rrt_exact
        assert plan.goal_distance <= KW["goal_tolerance"]
        traj = dense(plan)
        walls = np.asarray(WALL)
        dist = np.hypot(traj[:, None, 0] - walls[None, :, 0], traj[:, None, 1] - walls[None, :, 1])
        assert np.all(dist > walls[None, :, 2])
        assert plan.length <= plan.rrt_length + 1e-9



def test_shortcut_is_deterministic():
    a = plan_path(START, GOAL, obstacles=POSTS, seed=5, **KW)
    b = plan_path(START, GOAL, obstacles=POSTS, seed=5, **KW)
    assert_array_equal(a.controls, b.controls)

