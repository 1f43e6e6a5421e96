"""plan_path: valid plans (obstacles, bounds, dead ends), the Plan result and input validation."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from robot_navigator.planning import plan_path
from robot_navigator.planning.geometry import end_if_clear
from tests.robot_navigator.planning.cases import BLOCKING, GOAL, KW, POSTS, START, dense


@pytest.mark.parametrize("seed", range(6))
def test_dense_trajectory_never_enters_an_obstacle(seed):
    # The start is 1 unit from the first obstacle (closer than half a step at v_max),
    # and a second obstacle sits across the way.
    obstacles = ((160.0, 140.0, 30.0), (100.0, 112.0, 11.0), (200.0, 200.0, 15.0))
    plan = plan_path(START, GOAL, obstacles=obstacles, seed=seed, **KW)
    assert plan.method == "rrt+shortcut" and plan.exact
    traj = dense(plan)
    for cx, cy, r in obstacles:
        assert np.min(np.hypot(traj[:, 0] - cx, traj[:, 1] - cy)) > r



@pytest.mark.parametrize("seed", range(4))
def test_dense_trajectory_never_crosses_thin_posts(seed):
    plan = plan_path(START, GOAL, obstacles=POSTS, seed=seed, **KW)
    assert plan.method == "rrt+shortcut"
    traj = dense(plan)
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
    traj = dense(plan)
    assert np.all((traj[:, 0] >= 0.0) & (traj[:, 0] <= 80.0))
    assert np.all((traj[:, 1] >= 0.0) & (traj[:, 1] <= 80.0))



def test_plans_end_where_the_robot_can_keep_moving():
    # Goals hugging an obstacle: the plan must not arrive facing into it.
    obstacles = ((150.0, 80.0, 40.0),)
    for seed, goal in enumerate([(111.0, 71.0), (109.1, 71.6), (112.0, 60.0), (111.5, 92.0)]):
        plan = plan_path((1.0, 1.0, 0.79), goal, obstacles=obstacles, seed=seed,
                         **{**KW, "bounds": (0.0, 0.0, 500.0, 500.0)})
        assert plan.exact
        end = tuple(plan.states[-1])
        # A full circle at v_min (radius 4) one way or the other is free.
        assert any(end_if_clear(end, [(KW["v_min"], s * KW["omega_max"], 4 * math.pi)],
                                   KW["bounds"], obstacles) is not None for s in (1.0, -1.0))



def test_goal_reached_in_open_field_for_most_seeds():
    plans = [plan_path((50.0, 400.0, -1.0), (180.0, 330.0), seed=s, **KW) for s in range(10)]
    reached = [p.goal_distance <= KW["goal_tolerance"] for p in plans]
    assert sum(reached) >= 9
    for p in plans:
        end = p.states[-1]
        assert p.goal_distance == pytest.approx(math.hypot(end[0] - 180.0, end[1] - 330.0))
        assert p.exact == (p.goal_distance <= KW["goal_tolerance"])
        assert p.iterations <= KW["iterations"]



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

