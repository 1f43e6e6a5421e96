"""The navigator: waits before awareness, follows the belief gradient, knows only relative positions."""

import dataclasses
import math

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


# ---------------------------------------------------------------------------- several targets
def _channels(seed, pose, k=3, strong=1):
    """Heard sensors with k channels: channel ``strong`` rises towards +x, the others weaker towards -y."""
    rel, b = ramp(seed, pose)
    cols = [0.3 * np.clip(0.2 - 0.001 * rel[:, 1], 0, 1) for _ in range(k)]
    cols[strong] = b
    return rel, np.column_stack(cols)


def test_works_on_the_unvisited_channel_with_the_highest_heard_belief():
    pose = (200.0, 250.0, 0.0)
    rel, b = _channels(1, pose)
    d = Navigator(config=CFG, seed=0).decide(pose, rel, b, unvisited=(0, 1, 2))
    assert d.state == "navigating" and d.channel == 1
    # The same decision as the single channel's, drawn from the same stream.
    one = Navigator(config=CFG, seed=0).decide(pose, rel, b[:, 1])
    assert_allclose(d.waypoint, one.waypoint) and d.waypoint_belief == one.waypoint_belief
    # A visited channel is never the goal again, however high its beliefs.
    d = Navigator(config=CFG, seed=0).decide(pose, rel, b, unvisited=(0, 2))
    assert d.channel == 0 and d.waypoint_belief < one.waypoint_belief


def test_with_nothing_heard_on_the_unvisited_channels_it_waits():
    pose = (200.0, 250.0, 0.0)
    rel, b = _channels(1, pose)
    b[:, 0] = 0.0
    d = Navigator(config=CFG, seed=0).decide(pose, rel, b, unvisited=(0,))
    assert d.state == "waiting" and d.channel is None
    with pytest.raises(ValueError, match=r"unvisited: channels must be in \[0, 2\], got \[3\]"):
        Navigator(config=CFG, seed=0).decide(pose, rel, b, unvisited=(3,))
    with pytest.raises(ValueError, match=r"beliefs: expected 2 rows, got 3"):
        Navigator(config=CFG, seed=0).decide(pose, rel[:2], b[:3])



def test_robust_clips_each_channel_before_choosing_one():
    """With K channels each channel's heard beliefs are clipped on their own (clipped_beliefs): a lone spike
    on channel 0 no longer outbids channel 1's honest field, and the decision is channel 1's robust one."""
    from sensor_agent.trust import clipped_beliefs

    cfg = NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0), robust=True)
    pose = (200.0, 250.0, 0.0)
    rel, b = _channels(1, pose, k=2, strong=1)
    spike = np.zeros(rel.shape[0])
    # One far sensor claims 1.0 where its neighbours hold 0 (one with a heard neighbour: a sensor alone is kept).
    gaps = np.hypot(*(rel[:, None, :] - rel[None, :, :]).transpose(2, 0, 1)) + np.eye(rel.shape[0]) * 1e9
    judged = gaps.min(axis=1) <= cfg.sensor_range
    spike[np.flatnonzero(judged)[np.argmax(np.hypot(*rel[judged].T))]] = 1.0
    b[:, 0] = spike
    # Channel 1 has its own spike where its field is lowest, which the clip must flatten too.
    low = np.flatnonzero(judged)[np.argmin(b[judged, 1])]
    b[low, 1] = 0.99
    plain = Navigator(config=CFG, seed=0).decide(pose, rel, b)
    assert plain.channel == 0, "without robust the spike must win"
    d = Navigator(config=cfg, seed=0).decide(pose, rel, b)
    one = Navigator(config=cfg, seed=0).decide(pose, rel, b[:, 1])
    assert d.channel == 1 and d.heard == rel.shape[0]
    assert_allclose(d.waypoint, one.waypoint) and d.waypoint_belief == one.waypoint_belief
    clipped = clipped_beliefs(rel, b[:, 1], theta=cfg.theta, d_bar=cfg.d_bar, sensor_range=cfg.sensor_range)
    assert not np.array_equal(clipped, b[:, 1]), "the clip must act on the chosen channel too"


# ---------------------------------------------------------------- closed loop: inflated discs
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402



def _closed(noise, obstacles=((260.0, 250.0, 30.0),)):
    return NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0), obstacles=obstacles, tracking="closed_loop",
                           actuation_noise=noise, odometry_noise=noise, plan_iterations=400)


def test_closed_loop_inflates_by_the_odometrys_prediction_for_the_leg():
    from robot_navigator.odometry import predicted_sigma
    from robot_navigator.tracking import tracking_sigma

    nav = Navigator(config=_closed(0.1, ((260.0, 250.0, 30.0), (100.0, 400.0, 10.0))), seed=0)
    pose, cov = (150.0, 150.0, 0.3), np.diag([4.0, 1.0, 0.01])
    controls = np.array([[10.0, 0.3, 4.0], [10.0, 0.0, 6.0]])
    sigma = predicted_sigma(pose, cov, controls, step=0.5, odometry_noise=0.1)
    track = tracking_sigma(actuation_noise=0.1, v_max=10.0, omega_max=0.5, step=0.5, leg_length=100.0)
    k = nav.config.margin_sigmas
    assert_allclose(nav.inflation_for(pose, cov, controls), k * np.hypot(sigma, track))
    three = Navigator(config=dataclasses.replace(nav.config, margin_sigmas=3.0), seed=0)
    assert_allclose(three.inflation_for(pose, cov, controls), 3.0 * np.hypot(sigma, track))
    # Before a plan: a straight leg of robot_range; a heading error is a lever over it.
    straight = nav.inflation_for(pose, cov)
    assert straight > k * 150.0 * 0.1
    assert_allclose(np.asarray(nav.obstacles_for((150.0, 150.0, 0.0), 7.0))[:, 2], [37.0, 17.0])
    # The paper's open loop plans against the map itself.
    open_nav = Navigator(config=NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0), obstacles=((260.0, 250.0, 30.0),),
                                                actuation_noise=0.1, odometry_noise=0.1), seed=0)
    assert open_nav.inflation_for(pose, cov) == 0.0
    assert open_nav.obstacles_for(pose, 0.0) == ((260.0, 250.0, 30.0),)


def test_an_inflated_disc_stops_short_of_the_robot():
    nav = Navigator(config=_closed(0.2), seed=0)
    (disc,) = nav.obstacles_for((300.0, 250.0, 0.0), 50.0)  # 40 from the centre: inside the inflated disc
    assert_allclose(disc[2], 40.0 - 2 * 2.0 / 0.5)
    (disc,) = nav.obstacles_for((275.0, 250.0, 0.0), 50.0)  # within the map's disc (a drifted odometry)
    assert_allclose(disc[2], 15.0 - 8.0 - 1e-3)


@settings(max_examples=12, deadline=None)
@given(st.floats(0.0, 0.2), st.floats(0.0, 10.0), st.floats(210.0, 250.0), st.floats(-30.0, 30.0),
       st.floats(10.0, 35.0), st.integers(0, 5))
def test_a_closed_loop_trajectory_never_enters_an_inflated_disc(noise, sigma, ox, oy, r, seed):
    # sigma: the odometry's position error at the decision (its covariance, isotropic, heading exact).
    # The setting where it is guaranteed: the leg driven without noise (the tracker then drives the plan),
    # whatever the noise the robot's model assumes for the inflation and whatever the odometry's sigma.
    from world_sim.sim.robot import Motion, drive

    pose = (150.0, 250.0, 0.0)
    nav = Navigator(config=_closed(noise, ((ox, 250.0 + oy, r),)), seed=seed)
    rel, b = ramp(seed, np.asarray(pose))
    cov = np.diag([sigma ** 2 / 2, sigma ** 2 / 2, 0.0])
    d = nav.decide(pose, rel, b, pose_cov=cov)
    assert d.state == "navigating"
    # The discs of the plan driven: inflated at least for a straight leg, more if its own leg needed more.
    discs = np.asarray(d.obstacles)
    assert discs[0, 2] >= nav.obstacles_for(pose, nav.inflation_for(pose, cov))[0][2]
    assert np.all(discs[:, 2] >= r)
    leg = drive(pose, d.plan.controls, step=0.5, epoch_duration=1.0, target=(900.0, 900.0), epsilon=1.0,
                motion=Motion(tracking="closed_loop", actuation_noise=0.0, odometry_noise=0.0, v_min=2.0,
                              v_max=10.0, omega_max=0.5))
    for cx, cy, cr in discs:
        assert np.min(np.hypot(leg.trajectory[:, 0] - cx, leg.trajectory[:, 1] - cy)) >= cr - 1e-6
    # The waypoint was chosen outside the first (straight-leg) inflation.
    first = nav.obstacles_for(pose, nav.inflation_for(pose, cov))[0]
    assert np.hypot(d.waypoint[0] - first[0], d.waypoint[1] - first[1]) > first[2]


def _straight_planner(calls):
    """A planner whose every plan drives straight ahead for 50 units (into whatever is there)."""
    from robot_navigator.planning import Plan
    from robot_navigator.planning.geometry import chain_states

    def planner(start, goal, **kw):
        calls.append(kw["obstacles"])
        controls = np.array([[10.0, 0.0, 5.0]])
        return Plan(controls=controls, states=chain_states(tuple(start), controls), exact=True, goal_distance=0.0,
                    tree_edges=np.zeros((0, 2, 2)), iterations=1, method="rrt", rrt_length=50.0, rrt_exact=True)

    return planner


@pytest.mark.parametrize("var, yaw, how", [(200.0, 0.0, "escape"), (50.0, 0.0, "cut"), (200.0, math.pi, "whole"),
                                           (200.0, 0.5 * math.pi, "whole")])
def test_a_closed_loop_leg_near_a_disc_is_held_by_the_clearance_rule(var, yaw, how):
    from robot_navigator.clearance import clearances, held_controls, sample_margins

    # 30 from the disc's edge; k sigma of the clearance is k sqrt(var) (+ the tracker's), k the default 2.5 (or 3):
    # inside at 200, not at 50.
    disc = (260.0, 250.0, 30.0)
    pose, cov = (200.0, 250.0, yaw), np.diag([var, var, 1e-4])
    nav = Navigator(config=_closed(0.1, (disc,)), seed=0, planner=_straight_planner([]))
    rel, b = ramp(0, np.asarray(pose))
    d = nav.decide(pose, rel, b, pose_cov=cov)
    noise = dict(step=0.5, actuation_noise=0.1, odometry_noise=0.1, v_max=10.0, omega_max=0.5,
                 sigmas=nav.config.margin_sigmas)
    expected, rule = held_controls(pose, cov, np.array([[10.0, 0.0, 5.0]]), (disc,), v_min=2.0, escape_length=150.0,
                                   escape_aim=nav.config.escape_turn, **noise)
    assert rule == how
    assert_allclose(d.plan.controls, expected)
    assert_allclose(d.plan.states[-1, :2], _end(pose, d.plan.controls)[:2])
    samples, margins = sample_margins(pose, cov, d.plan.controls, [disc], **noise)
    c = clearances(samples, [disc])[:, 0]
    assert (c[0] <= margins[0, 0]) == (var == 200.0)
    if how == "whole":  # driven as planned
        assert d.plan.method == "rrt" and d.plan.exact and np.all(np.diff(c) > 0)
    else:
        assert d.plan.method == f"rrt+{how}" and not d.plan.exact
        assert np.all(c > margins[:, 0]) if how == "cut" else c[-1] > c[0]


def _end(pose, controls):
    from robot_navigator.kinematics import rollout

    return rollout(pose, controls, 0.5)[-1]


def test_a_robot_far_out_of_the_area_still_finds_a_waypoint():
    # Its odometry drifted 200 west of the area: no point of the area is within robot_range, so the waypoint
    # is sought in the bounds the planner gets (the area taken in with the robot), outside the map's discs.
    disc = (260.0, 250.0, 30.0)
    nav = Navigator(config=_closed(0.2, (disc,)), seed=0)
    pose = (-200.0, 250.0, 0.0)
    rel, b = ramp(0, np.asarray(pose))
    d = nav.decide(pose, rel, b, pose_cov=np.diag([400.0, 400.0, 0.01]))
    assert d.state == "navigating"
    assert np.hypot(d.waypoint[0] - pose[0], d.waypoint[1] - pose[1]) <= 150.0 + 1e-9
    # The paper's open loop, which never leaves the area, keeps its error for this.
    open_nav = Navigator(config=NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0), obstacles=(disc,)), seed=0)
    with pytest.raises(ValueError, match="free: no free point within radius"):
        open_nav.decide(pose, rel, b)


def _peak(pose, m=30, seed=4):
    """Sensors around ``pose`` (world frame) whose beliefs peak 40 east of it, as body-frame rel."""
    rng = np.random.default_rng(seed)
    world = np.asarray(pose[:2]) + rng.uniform(-120, 120, size=(m, 2))
    peak = np.asarray(pose[:2]) + (40.0, 0.0)
    beliefs = 0.5 * np.exp(-np.hypot(*(world - peak).T) / 60.0)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    off = world - pose[:2]
    return world, np.column_stack([c * off[:, 0] + s * off[:, 1], -s * off[:, 0] + c * off[:, 1]]), beliefs


def test_a_stall_with_no_target_visited_becomes_a_dead_end_that_the_robot_then_ignores():
    pose = (250.0, 250.0, 0.4)
    world, rel, beliefs = _peak(pose)
    cfg = dataclasses.replace(CFG, robust=True, dead_end_decisions=4, rbf_smoothing=0.0)
    nav = Navigator(config=cfg, seed=0)
    first = [nav.decide(pose, rel, beliefs) for _ in range(3)]
    assert nav.dead_ends == [] and all(d.state == "navigating" for d in first)
    fourth = nav.decide(pose, rel, beliefs)  # four in a row within sensor_range / 2 of their mean
    assert len(nav.dead_ends) == 1
    assert_allclose(nav.dead_ends[0], np.mean([d.waypoint for d in first + [fourth]], axis=0))
    # Every sensor within sensor_range of the dead end now counts as 0: the next waypoint is away from it.
    near = np.hypot(*(world - nav.dead_ends[0]).T) <= cfg.sensor_range
    assert near.any() and not near.all()
    after = nav.decide(pose, rel, beliefs)
    assert after.state == "navigating"
    assert np.hypot(*(after.waypoint - np.asarray(nav.dead_ends[0]))) > np.hypot(*(first[0].waypoint
                                                                                  - np.asarray(nav.dead_ends[0])))


@pytest.mark.parametrize("cfg, unvisited", [
    (dict(robust=False, dead_end_decisions=4), [None] * 6),  # only with robust
    (dict(robust=True, dead_end_decisions=0), [None] * 6),  # 0: never
    (dict(robust=True, dead_end_decisions=4), [(0, 1), (0, 1), (1,), (1,), (1,), None]),  # a target visited
])
def test_no_dead_end_without_robust_when_off_or_while_targets_are_visited(cfg, unvisited):
    pose = (250.0, 250.0, 0.4)
    _, rel, beliefs = _peak(pose)
    nav = Navigator(config=dataclasses.replace(CFG, rbf_smoothing=0.0, **cfg), seed=0)
    for u in unvisited:
        if u is None:
            nav.decide(pose, rel, beliefs)
        else:
            nav.decide(pose, rel, np.column_stack([beliefs, beliefs]), unvisited=u)
    assert nav.dead_ends == []
