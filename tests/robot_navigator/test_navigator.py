"""The navigator: waits before awareness, follows the belief gradient, knows only relative positions."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from robot_navigator.navigator import Navigator, NavigatorConfig

CFG = NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0))


def ramp(seed, pose, m=25):
    """Sensors around the robot with belief rising towards +x (world frame), as body-frame rel."""
    rng = np.random.default_rng(seed)
    world = np.asarray(pose[:2]) + rng.uniform(-140, 140, size=(m, 2))
    world = world[np.hypot(*(world - pose[:2]).T) <= 150]
    beliefs = np.clip(0.2 + 0.001 * (world[:, 0] - pose[0]), 0, 1)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    off = world - pose[:2]
    rel = np.column_stack([c * off[:, 0] + s * off[:, 1], -s * off[:, 0] + c * off[:, 1]])
    return rel, beliefs


def test_waits_until_some_neighbour_is_aware():
    nav = Navigator(config=CFG, seed=0)
    d = nav.decide((10.0, 10.0, 0.0), np.array([[5.0, 5.0]]), np.array([0.0]))
    assert d.state == "waiting" and d.plan is None and d.waypoint is None
    d = nav.decide((10.0, 10.0, 0.0), np.zeros((0, 2)), np.zeros(0))
    assert d.state == "waiting"


def test_waypoint_follows_the_gradient_and_plan_reaches_it():
    pose = np.array([200.0, 250.0, 1.0])
    rel, b = ramp(1, pose)
    d = Navigator(config=CFG, seed=0).decide(tuple(pose), rel, b)
    assert d.state == "navigating"
    step = d.waypoint - pose[:2]
    assert step[0] > 0 and abs(np.degrees(np.arctan2(step[1], step[0]))) < 35
    assert np.hypot(*step) <= 150 + 1e-9
    assert np.hypot(*(d.plan.states[-1, :2] - d.waypoint)) <= CFG.goal_tolerance + 1e-9


@pytest.mark.parametrize("yaw", [-2.5, 0.0, 0.7, 3.0])
def test_decision_depends_on_the_world_not_on_the_body_frame(yaw):
    base = np.array([200.0, 250.0, 0.0])
    rel0, b = ramp(2, base)
    turned = np.array([200.0, 250.0, yaw])
    rel1, b1 = ramp(2, turned)
    w0 = Navigator(config=CFG, seed=0).decide(tuple(base), rel0, b).waypoint
    w1 = Navigator(config=CFG, seed=0).decide(tuple(turned), rel1, b1).waypoint
    assert_allclose(w0, w1, atol=1e-6)


def test_same_seed_same_plan():
    pose = (100.0, 100.0, 0.3)
    rel, b = ramp(3, np.array(pose))
    p1 = Navigator(config=CFG, seed=5).decide(pose, rel, b).plan
    p2 = Navigator(config=CFG, seed=5).decide(pose, rel, b).plan
    assert_allclose(p1.controls, p2.controls)


def test_config_from_scenario_carries_no_target():
    from world_sim.sim.scenario import Scenario

    cfg = NavigatorConfig.from_scenario(Scenario(d_bar=9, obstacles=((300.0, 300.0, 20.0),)))
    assert cfg.d_bar == 9 and cfg.obstacles == ((300.0, 300.0, 20.0),)
    assert not hasattr(cfg, "target")


def test_robust_navigator_ignores_the_lone_spike():
    cfg = NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0), robust=True)
    rel = np.array([[-40.0, 0.0], [-20.0, 5.0], [0.0, -10.0], [100.0, 100.0], [120.0, 60.0]])
    b = np.array([0.3, 0.25, 0.2, 1.0, 0.0])
    d = Navigator(config=cfg, seed=0).decide((250.0, 250.0, 0.0), rel, b)
    # The spike is flattened (sensor_agent.trust.clipped_beliefs), not removed: all five are heard.
    assert d.heard == 5
    assert np.hypot(*(d.waypoint - [350.0, 350.0])) > 60
    plain = Navigator(config=NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0)), seed=0).decide(
        (250.0, 250.0, 0.0), rel, b)
    assert np.hypot(*(plain.waypoint - [350.0, 350.0])) < 30, "without robust the spike must win"


def test_mismatched_lengths():
    with pytest.raises(ValueError, match="beliefs: expected 2 values, got 1"):
        Navigator(config=CFG, seed=0).decide((0.0, 0.0, 0.0), np.zeros((2, 2)), np.zeros(1))


def test_injected_planner_plans_every_leg_with_the_default_arguments():
    from robot_navigator.planning import plan_path

    assert Navigator(config=CFG, seed=0).planner is plan_path
    calls = []

    def recording(start, goal, **kwargs):
        calls.append((start, goal, kwargs))
        return plan_path(start, goal, **kwargs)

    pose = (200.0, 250.0, 1.0)
    rel, b = ramp(1, np.array(pose))
    want = Navigator(config=CFG, seed=3).decide(pose, rel, b)
    got = Navigator(config=CFG, seed=3, planner=recording).decide(pose, rel, b)
    (start, goal, kwargs), = calls
    assert start == pose
    assert_allclose(goal, want.waypoint, rtol=0, atol=0)
    assert kwargs["bounds"] == CFG.bounds and kwargs["iterations"] == CFG.plan_iterations
    assert isinstance(kwargs["seed"], int)
    # The same seed from the navigator's stream: the recorded plan is the default navigator's.
    assert np.array_equal(got.plan.controls, want.plan.controls)
    assert np.array_equal(got.plan.states, want.plan.states)


def test_injected_planner_result_is_the_decisions_plan():
    sentinel = object()
    pose = (200.0, 250.0, 1.0)
    rel, b = ramp(1, np.array(pose))
    d = Navigator(config=CFG, seed=0, planner=lambda start, goal, **kw: sentinel).decide(pose, rel, b)
    assert d.state == "navigating" and d.plan is sentinel
