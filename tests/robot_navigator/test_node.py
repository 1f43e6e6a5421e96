"""The robot_navigator node over real DDS: neighbours in, the navigator's decision out."""

import dataclasses
import json
import re

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
from numpy.testing import assert_allclose
from std_msgs.msg import String

from msgs_json import MessageError, decode, encode
from msgs_json.conversions import msg_to_path
from msgs_json.ros import LATCHED_QOS
from robot_navigator.navigator import Navigator, NavigatorConfig
from robot_navigator.node import RobotNavigatorNode, config_from_parameters
from world_sim.sim.scenario import Scenario, ScenarioError
from tests.ros_support import Inbox, Ros, fresh_domain_id, ros  # noqa: F401 (fixture)

# Every test here runs real DDS (rclpy nodes on loopback).
pytestmark = pytest.mark.ros

CONFIG = NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0), plan_iterations=500)
POSE = (100.0, 120.0, 0.3)
REL = np.array([[10.0, 0.0], [40.0, 20.0], [60.0, -30.0], [-20.0, 50.0], [80.0, 10.0]])
BELIEFS = np.array([0.01, 0.05, 0.02, 0.0, 0.08])


def _rig(ros, config=CONFIG):
    node = ros.add(RobotNavigatorNode(navigator=Navigator(config=config, seed=4), seed=4, context=ros.context))
    peer = ros.node("world")
    pub = peer.create_publisher(String, "robot/neighbours", LATCHED_QOS)
    boxes = {t: Inbox(ros, peer, t, LATCHED_QOS, m) for t, m in
             (("robot/cmd", String), ("mission/status", String), ("robot/waypoint", PointStamped),
              ("robot/plan", Path))}
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    return node, pub, boxes


def _neighbours(epoch, rel, beliefs, pose=POSE):
    return String(data=encode("neighbours", {"epoch": epoch, "pose": list(pose), "sensors": [
        {"rel": list(map(float, r)), "belief": float(b)} for r, b in zip(rel, beliefs)]}))


def test_decision_equals_navigator_and_repeats_do_not_decide_again(ros):
    node, pub, boxes = _rig(ros)
    pub.publish(_neighbours(7, REL, BELIEFS))
    assert ros.spin_until(lambda: all(b.items for b in boxes.values()))
    want = Navigator(config=CONFIG, seed=4).decide(POSE, REL, BELIEFS, epoch=7)
    cmd = decode("cmd", boxes["robot/cmd"].items[-1])
    assert cmd["epoch"] == 7 and cmd["plan_id"] == 1
    assert cmd["controls"] == want.plan.controls.tolist()
    assert cmd["waypoint"] == want.waypoint.tolist() and cmd["waypoint_belief"] == want.waypoint_belief
    assert cmd["plan_exact"] == bool(want.plan.exact)
    wp = boxes["robot/waypoint"].items[-1]
    assert wp.header.frame_id == "odom"
    assert_allclose([wp.point.x, wp.point.y], want.waypoint)
    assert_allclose(msg_to_path(boxes["robot/plan"].items[-1])[:, :2], want.plan.states[:, :2])
    status = decode("status", boxes["mission/status"].items[-1])
    assert status["state"] == "navigating" and status["waypoint"] == want.waypoint.tolist()
    pub.publish(_neighbours(7, REL, BELIEFS))  # the world asking again
    assert ros.spin_until(lambda: len(boxes["robot/cmd"].items) == 2)
    assert boxes["robot/cmd"].items[1] == boxes["robot/cmd"].items[0]
    assert node.navigator.decisions == 1 and node.repeats == 1


def test_no_positive_belief_waits_with_empty_controls(ros):
    node, pub, boxes = _rig(ros)
    pub.publish(_neighbours(0, REL, np.zeros(len(REL))))
    assert ros.spin_until(lambda: boxes["robot/cmd"].items and boxes["mission/status"].items)
    cmd = decode("cmd", boxes["robot/cmd"].items[-1])
    assert cmd["controls"] == [] and cmd["waypoint"] is None
    assert decode("status", boxes["mission/status"].items[-1])["state"] == "waiting"


@pytest.mark.parametrize("text, reason", [
    ("{", "neighbours:message"),
    (json.dumps({"schema": "neighbours/1", "epoch": 1, "pose": [0, 0], "sensors": []}), "neighbours:pose"),
    (json.dumps({"schema": "neighbours/1", "epoch": 1, "pose": [0, 0, 0],
                 "sensors": [{"rel": [1, 2], "belief": float("nan")}]}), "neighbours:message"),
])
def test_malformed_neighbours_are_counted_not_answered(ros, text, reason):
    node, pub, boxes = _rig(ros)
    pub.publish(String(data=text))
    assert ros.spin_until(lambda: sum(node.rejected.values()) == 1)
    assert node.rejected[reason] == 1, dict(node.rejected)
    ros.spin_for(0.2)
    assert boxes["robot/cmd"].items == [] and node.navigator.decisions == 0


def test_navigator_from_parameters():
    r = Ros(fresh_domain_id(), args=["--ros-args", "-p", "seed:=9", "-p", "obstacles:=[50.0,60.0,5.0,80.0,90.0,7.5]",
                                     "-p", "bounds:=[0.0,0.0,300.0,200.0]", "-p", "kernel:=gaussian",
                                     "-p", "plan_iterations:=100"])
    try:
        node = r.add(RobotNavigatorNode(context=r.context))
        c = node.navigator.config
        assert c.obstacles == ((50.0, 60.0, 5.0), (80.0, 90.0, 7.5))
        assert c.bounds == (0.0, 0.0, 300.0, 200.0) and c.kernel == "gaussian" and c.plan_iterations == 100
        assert node.get_parameter("seed").value == 9
    finally:
        r.close()


def test_rbf_smoothing_auto_is_minus_one_and_the_cmd_carries_the_choice(ros):
    r = Ros(fresh_domain_id(), args=["--ros-args", "-p", "rbf_smoothing:=-1.0", "-p", "plan_iterations:=500"])
    try:
        node = r.add(RobotNavigatorNode(context=r.context, seed=4))
        assert node.navigator.config.rbf_smoothing == "auto"
        peer = r.node("world")
        pub = peer.create_publisher(String, "robot/neighbours", LATCHED_QOS)
        cmds = Inbox(r, peer, "robot/cmd", LATCHED_QOS, String)
        assert r.spin_until(lambda: pub.get_subscription_count() > 0)
        pub.publish(_neighbours(3, REL, BELIEFS))
        assert r.spin_until(lambda: cmds.items)
        want = Navigator(config=dataclasses.replace(node.navigator.config), seed=4).decide(POSE, REL, BELIEFS)
        assert decode("cmd", cmds.items[-1])["smoothing"] == want.smoothing > 0
    finally:
        r.close()
    node, pub, boxes = _rig(ros, dataclasses.replace(CONFIG, rbf_smoothing=0.0))  # fixed: no choice to report
    pub.publish(_neighbours(7, REL, BELIEFS))
    assert ros.spin_until(lambda: boxes["robot/cmd"].items)
    assert "smoothing" not in decode("cmd", boxes["robot/cmd"].items[-1])


def test_a_string_for_rbf_smoothing_is_refused_with_the_parameters_type():
    r = Ros(fresh_domain_id(), args=["--ros-args", "-p", "rbf_smoothing:=auto"])
    try:
        with pytest.raises(ValueError, match=r"^rbf_smoothing: expected a number, got 'auto' "
                                             r"\(auto is -1 as a ROS parameter\)$"):
            RobotNavigatorNode(context=r.context)
    finally:
        r.close()


def test_config_from_parameters_checks_shapes():
    with pytest.raises(ValueError, match=r"obstacles: expected a flat list"):
        config_from_parameters({"bounds": [0, 0, 1, 1], "obstacles": [1.0, 2.0]})
    with pytest.raises(ValueError, match=r"bounds: expected 4 numbers"):
        config_from_parameters({"bounds": [0, 0, 1], "obstacles": []})


def test_integers_are_taken_for_doubles():
    r = Ros(fresh_domain_id(), args=["--ros-args", "-p", "bounds:=[0, 0, 300, 200]", "-p", "plan_step:=1",
                                     "-p", "obstacles:=[50, 60, 5]"])
    try:
        c = r.add(RobotNavigatorNode(context=r.context)).navigator.config
        assert c.bounds == (0.0, 0.0, 300.0, 200.0) and c.plan_step == 1.0 and c.obstacles == ((50.0, 60.0, 5.0),)
        assert isinstance(c.plan_step, float)
    finally:
        r.close()


def _values(**changes):
    """CONFIG's fields as parameter values (rbf_smoothing auto, the default, is -1 there)."""
    config = {f.name: getattr(CONFIG, f.name) for f in dataclasses.fields(NavigatorConfig)}
    if config["rbf_smoothing"] == "auto":
        config["rbf_smoothing"] = -1.0
    return {**config, "bounds": list(CONFIG.bounds), "obstacles": [], **changes}


@pytest.mark.parametrize("key, bad", [
    ("kernel", "foo"), ("robot_range", 0.0), ("rbf_sigma", -1.0), ("rbf_smoothing", -0.5), ("waypoint_grid", 0.0),
    ("loc_noise", -1.0), ("ml_samples", 0), ("v_min", 20.0), ("v_max", 0.0), ("omega_max", 0.0),
    ("plan_iterations", 0), ("plan_step", 0.0), ("plan_min_steps", 0), ("plan_max_steps", 0),
    ("goal_tolerance", 0.0), ("theta", 1.0), ("sensor_range", 0.0), ("escape_turn", "sideways"),
    ("margin_sigmas", 0.0), ("dead_end_decisions", -1),
])
def test_values_are_checked_in_the_scenarios_words(key, bad):
    with pytest.raises(ScenarioError) as expected:
        Scenario(**{key: bad})
    with pytest.raises(ValueError, match=f"^{re.escape(str(expected.value))}$"):
        config_from_parameters(_values(**{key: bad}))


@pytest.mark.parametrize("changes, message", [
    ({"d_bar": 0}, "d_bar: must be >= 1, got 0"),
    ({"rbf_sigma": float("nan")}, "rbf_sigma: must be finite, got nan"),
    ({"bounds": [0.0, 0.0, -1.0, 5.0]}, "bounds: expected finite xmin < xmax and ymin < ymax, got [0.0, 0.0, -1.0, 5.0]"),
    ({"obstacles": [1.0, 2.0, 0.0]}, "obstacles: radius must be > 0, got [1.0, 2.0, 0.0]"),
])
def test_values_the_scenario_does_not_share_are_checked(changes, message):
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        config_from_parameters(_values(**changes))


def test_cmd_decision_fields_are_checked():
    base = {"epoch": 1, "plan_id": 0, "controls": []}
    assert decode("cmd", encode("cmd", base)) == {**base, "schema": "cmd/1"}
    with pytest.raises(MessageError, match=r"cmd/1: waypoint_belief: must be >= 0"):
        encode("cmd", {**base, "waypoint_belief": -0.1})
    with pytest.raises(MessageError, match=r"cmd/1: waypoint: must be a list of 2 numbers"):
        encode("cmd", {**base, "waypoint": [1.0]})
    with pytest.raises(MessageError, match=r"cmd/1: smoothing: must be >= 0"):
        encode("cmd", {**base, "smoothing": -1.0})
    assert decode("cmd", encode("cmd", {**base, "smoothing": 0.02}))["smoothing"] == 0.02


# ---------------------------------------------------------------------------- authentication and fuzzing
import time  # noqa: E402

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from msgs_json import SwarmKey  # noqa: E402
from msgs_json.cdr import to_cdr  # noqa: E402
from msgs_json.wire import Wire, topic_key  # noqa: E402
from tests.ros_support import FUZZ, feed, garbage  # noqa: E402

KEY = SwarmKey(bytes(range(32)))


def _state(node):
    return node.navigator.decisions, node.last_epoch, id(node.last_decision)


def _handled(node):
    return sum(node.rejected.values()) + node.stale + node.repeats


def _neighbours_base(draw):
    sensors = draw(st.lists(st.fixed_dictionaries({
        "rel": st.lists(st.floats(-150, 150), min_size=2, max_size=2), "belief": st.floats(0, 1)}), max_size=6))
    return {"schema": "neighbours/1", "epoch": draw(st.integers(0, 7)), "pose": [1.0, 2.0, 0.5], "sensors": sensors}


@pytest.mark.parametrize("auth", [False, True], ids=["plain", "signed"])
def test_fuzzed_neighbours_never_crash_nor_decide(ros, auth, capfd):
    key = KEY if auth else None
    node = ros.add(RobotNavigatorNode(navigator=Navigator(config=CONFIG, seed=4), context=ros.context,
                                      parameter_services=False, key=key))
    world = Wire(key=key, sender="world_sim")
    (cb,) = [s.callback for s in node.subscriptions if s.topic_name.endswith("robot/neighbours")]
    cb(to_cdr(world.encode(world.topic("robot/neighbours"), "neighbours", {
        "epoch": 7, "pose": list(POSE), "sensors": [{"rel": list(map(float, r)), "belief": float(b)}
                                                    for r, b in zip(REL, BELIEFS)]})))
    assert node.navigator.decisions == 1 and node.last_epoch == 7
    state = _state(node)
    before_cases, before_crashes = FUZZ["cases"], FUZZ["crashes"]
    t0 = time.monotonic()

    @settings(max_examples=300, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(garbage("neighbours", _neighbours_base, key=topic_key(KEY, "robot/neighbours") if auth else None,
                   sender="world_sim"))
    def run(case):
        label, msg = case
        handled = _handled(node)
        assert not feed(cb, msg), label
        assert _handled(node) == handled + 1, (label, msg)
        assert _state(node) == state, label

    run()
    elapsed = time.monotonic() - t0
    assert node.wire.warnings <= 1 + elapsed / node.wire.warn_period
    assert FUZZ["crashes"] == before_crashes == 0
    with capfd.disabled():
        print(f"\nfuzz robot_navigator ({'signed' if auth else 'plain'}): {FUZZ['cases'] - before_cases} cases, "
              f"{FUZZ['crashes'] - before_crashes} crashes, {node.wire.warnings} warnings logged, "
              f"rejected {sum(node.rejected.values())}, stale {node.stale}, repeats {node.repeats}")


def test_signed_navigator_answers_only_the_world(ros):
    node = ros.add(RobotNavigatorNode(navigator=Navigator(config=CONFIG, seed=4), context=ros.context,
                                      parameter_services=False, key=KEY))
    peer = ros.node("world")
    pub = peer.create_publisher(String, "robot/neighbours", LATCHED_QOS)
    cmd = Inbox(ros, peer, "robot/cmd", LATCHED_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    pub.publish(_neighbours(7, REL, BELIEFS))  # unsigned: an outsider
    assert ros.spin_until(lambda: node.rejected["neighbours:unsigned"] == 1)
    world = Wire(key=KEY, sender="world_sim")
    text = world.encode(world.topic("robot/neighbours"), "neighbours", json.loads(_neighbours(7, REL, BELIEFS).data))
    pub.publish(String(data=text))
    assert ros.spin_until(lambda: cmd.items)
    reply = Wire(key=KEY, sender="world_sim").decode(Wire(key=KEY, sender="w").topic("robot/cmd"), "cmd", cmd.items[0])
    assert reply is not None and reply["epoch"] == 7 and node.navigator.decisions == 1
    pub.publish(String(data=text))  # a replay of the world's message: not even a repeat
    assert ros.spin_until(lambda: node.rejected["neighbours:replayed"] == 1)
    assert node.repeats == 0 and len(cmd.items) == 1


def test_neighbours_with_several_targets_give_the_navigator_k_columns_and_the_unvisited():
    from robot_navigator.node import beliefs_of

    one, none = beliefs_of({"sensors": [{"rel": [1.0, 2.0], "belief": 0.5}]})
    assert one.shape == (1,) and none is None
    m = {"sensors": [{"rel": [1.0, 2.0], "belief": 0.5, "more_beliefs": [0.1, 0.2]},
                     {"rel": [3.0, 2.0], "belief": 0.0, "more_beliefs": [0.3, 0.0]}], "unvisited": [1, 2]}
    beliefs, unvisited = beliefs_of(m)
    assert_allclose(beliefs, [[0.5, 0.1, 0.2], [0.0, 0.3, 0.0]]) and unvisited == [1, 2]
    assert beliefs_of({"sensors": [], "unvisited": [0, 2]})[0].shape == (0, 3)
    m["sensors"][1]["more_beliefs"] = [0.3]
    with pytest.raises(ValueError, match="every sensor must carry the same number of beliefs"):
        beliefs_of(m)
