"""The OMPL control::RRT solve (Algorithm 3): seeded, consistent with the closed form, within its budget."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from robot_navigator.kinematics import propagate
from robot_navigator.planning import DEFAULT_GOAL_BIAS, plan_path
from robot_navigator.planning.rrt import ompl_seed, solve
from tests.robot_navigator.planning.cases import BLOCKING, GOAL, KW, REPO, START, ang_diff, digest


def test_same_seed_same_plan_in_process():
    a = plan_path(START, GOAL, obstacles=BLOCKING, seed=7, **KW)
    plan_path(START, GOAL, obstacles=BLOCKING, seed=8, **KW)  # other RNG use in between
    b = plan_path(START, GOAL, obstacles=BLOCKING, seed=7, **KW)
    assert_array_equal(a.controls, b.controls)
    assert_array_equal(a.states, b.states)
    assert a.iterations == b.iterations and a.exact == b.exact



def test_different_seeds_give_different_rrt_paths():
    digests = {digest(plan_path(START, GOAL, seed=s, shortcut=False, **KW)) for s in range(5)}
    assert len(digests) >= 4



_SCRIPT = """
import hashlib
from robot_navigator.planning import plan_path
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
    assert out.stdout.strip() == digest(here)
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



@pytest.mark.parametrize("seed", [0, 1, 2])
def test_states_match_ompl_and_chained_closed_form(seed):
    plan = plan_path(START, GOAL, obstacles=BLOCKING, seed=seed, shortcut=False, **KW)
    assert plan.method == "rrt"
    raw, ompl_states, exact, used, _ = solve(
        START, GOAL, bounds=KW["bounds"], obstacles=BLOCKING, v_min=KW["v_min"], v_max=KW["v_max"],
        omega_max=KW["omega_max"], step=KW["step"], min_steps=KW["min_steps"], max_steps=KW["max_steps"],
        iterations=KW["iterations"], goal_tolerance=KW["goal_tolerance"], seed=ompl_seed(seed),
        with_tree=False, goal_bias=DEFAULT_GOAL_BIAS,
        margin=max(0.25 * math.hypot(GOAL[0] - START[0], GOAL[1] - START[1]), 50.0))
    assert_array_equal(plan.controls, np.asarray(raw).reshape(-1, 3))
    assert plan.states.shape == (len(plan.controls) + 1, 3)
    assert_allclose(plan.states[:, :2], ompl_states[:, :2], atol=1e-9, rtol=0)
    assert np.all(ang_diff(plan.states[:, 2], ompl_states[:, 2]) < 1e-9)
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



def test_start_heading_of_exactly_pi_is_a_valid_start():
    # wrap_angle returns pi itself; OMPL's SO2 bounds are [-pi, pi).
    plan = plan_path((100.0, 100.0, math.pi), GOAL, seed=0, shortcut=False, **KW)
    assert plan.exact and plan.iterations > 0 and len(plan.controls) > 0

