"""The world_sim node over real DDS, all nodes in one process: lockstep, wall-clock epochs, robustness."""

import pytest
from std_msgs.msg import String

from msgs_json import decode, encode
from robot_navigator.navigator import Navigator, NavigatorConfig
from robot_navigator.node import RobotNavigatorNode
from sensor_agent.agent import SensorBelief
from sensor_agent.node import SENSOR_QOS, SensorAgentNode, sensor_topic
from tests.ros_support import Inbox, ros  # noqa: F401 (fixture)
from world_sim.mission import Streams, resolve_scenario, run_mission
from world_sim.node import WorldSimNode, declare_scenario_parameters, scenario_from_parameters
from world_sim.results import TraceWriter, read_trace
from world_sim.scenario import Scenario
from world_sim.world import World

QUICK = Scenario(n_sensors=40, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=120,
                 plan_iterations=500, d_bar=6, robot_range=100.0, seed=3)


def _system(ros, scenario, *, sensors=None, trace=None, **kw):
    streams = Streams.from_seed(scenario.seed)
    s, stats = resolve_scenario(scenario, streams)
    world = World(scenario=s, d_bar=s.d_bar, motion_rng=streams.motion, detect_rng=streams.detect,
                  channel_rng=streams.channel)
    node = ros.add(WorldSimNode(scenario=s, world=world, streams=streams, trace=trace, d_bar_stats=stats,
                                context=ros.context, parameter_services=False, **kw))
    ros.add(RobotNavigatorNode(navigator=Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed),
                               context=ros.context, parameter_services=False))
    for i in (range(s.n_sensors) if sensors is None else sensors):
        ros.add(SensorAgentNode(agent=SensorBelief(i, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip,
                                                   weighting=s.weighting, robust=s.robust),
                                context=ros.context, parameter_services=False))
    return node


@pytest.mark.parametrize("latency", [0.0, 0.02])
def test_lockstep_equals_run_mission(ros, tmp_path, latency):
    ref = run_mission(QUICK, trace_path=str(tmp_path / "ref.jsonl"))
    trace = TraceWriter(tmp_path / "ros.jsonl", QUICK.to_dict())
    node = _system(ros, QUICK, trace=trace, latency=latency)
    assert ros.spin_until(node.done.done, timeout=60)
    got = node.results
    assert ref["success"] and got["success"] and got["reason"] == "reached"
    for key in ("waypoints", "waypoint_beliefs", "distance_to_target", "trajectory", "controls", "epochs",
                "first_aware_epoch", "messages", "deliveries", "waiting_epochs", "path_length", "plan_exact",
                "d_bar", "scenario"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["transport"]["missed_tx"] == 0 and got["transport"]["rejected"] == {}
    if latency:  # every epoch waited for its delayed delivery
        assert got["transport"]["epoch_ms_median"] >= 1000 * latency


def test_discovery_timeout_names_the_missing_sensors(ros):
    node = _system(ros, QUICK.replace(n_sensors=3), sensors=[1], discovery_timeout=0.5)
    assert ros.spin_until(node.done.done, timeout=10)
    assert node.results["success"] is False
    assert node.results["reason"].startswith("discovery timeout: 2 of 3 sensors not heard after 0.5 s (ids 0, 2)")


def test_wall_clock_epochs_drop_a_silent_sensor(ros):
    tiny = Scenario(n_sensors=3, area_width=60.0, area_height=60.0, target=(30.0, 30.0), robot_start=(1.0, 1.0),
                    d_bar=2, max_epochs=8, plan_iterations=200, v_min=0.5, v_max=1.0, seed=1)
    node = _system(ros, tiny, sensors=[0, 1], lockstep=False, epoch_rate_hz=40.0)
    peer = ros.node("silent")
    # Sensor 2 announces itself and then never answers.
    tx2 = peer.create_publisher(String, sensor_topic(2, "tx"), SENSOR_QOS)
    rx0 = Inbox(ros, peer, sensor_topic(0, "rx"), SENSOR_QOS)
    heard2 = [Inbox(ros, peer, sensor_topic(2, leaf), SENSOR_QOS) for leaf in ("rx", "detect")]
    hello = String(data=encode("belief", {"sender": 2, "epoch": 0, "belief": 0.0}))
    assert ros.spin_until(lambda: tx2.publish(hello) or node.phase != "discovery", timeout=10)
    assert ros.spin_until(node.done.done, timeout=20)
    r = node.results
    assert r["epochs"] >= tiny.max_epochs
    assert r["transport"]["missed_tx"] >= r["epochs"]  # sensor 2, every epoch
    assert len(heard2[1].items) >= r["epochs"] - 1  # it was asked every epoch
    senders = [{m["sender"] for m in decode("rx", t)["messages"]} for t in rx0.items]
    assert len(senders) >= r["epochs"] - 1
    assert all(2 not in s for s in senders[1:])  # dropped once its first tx was missing


def test_bad_tx_is_counted_and_interrupt_ends_with_a_valid_trace(ros, tmp_path):
    trace = TraceWriter(tmp_path / "t.jsonl", QUICK.to_dict())
    node = _system(ros, QUICK.replace(max_epochs=100000, target=(199.0, 199.0)), trace=trace)
    peer = ros.node("liar")
    pub = peer.create_publisher(String, sensor_topic(0, "tx"), SENSOR_QOS)
    assert ros.spin_until(lambda: node.world.epoch >= 4, timeout=30)
    pub.publish(String(data="]"))
    pub.publish(String(data=encode("belief", {"sender": 5, "epoch": 1, "belief": 0.5})))
    assert ros.spin_until(lambda: sum(node.rejected.values()) == 2, timeout=10)
    assert dict(node.rejected) == {"tx:message": 1, "tx:sender": 1}
    node.interrupt()
    assert node.done.done() and node.results["reason"] == "interrupted" and node.results["success"] is False
    header, lines = read_trace(tmp_path / "t.jsonl")
    assert [ln["epoch"] for ln in lines] == list(range(1, len(lines) + 1)) and len(lines) >= 3


def test_scenario_parameters_round_trip(ros):
    s = Scenario(obstacles=((100.0, 100.0, 20.0), (300.0, 50.0, 5.0)), d_bar=None, target=(10.0, 20.0),
                 robust=True)
    node = ros.node("params")
    values = declare_scenario_parameters(node, s)
    assert list(node.get_parameter("obstacles").value) == [100.0, 100.0, 20.0, 300.0, 50.0, 5.0]
    assert node.get_parameter("d_bar").value == 0
    assert scenario_from_parameters(values) == s


def test_needs_a_resolved_scenario(ros):
    s = Scenario(n_sensors=5)
    streams = Streams.from_seed(0)
    world = World(scenario=s.replace(d_bar=3), d_bar=3, motion_rng=streams.motion, detect_rng=streams.detect,
                  channel_rng=streams.channel)
    with pytest.raises(ValueError, match=r"scenario: d_bar must be resolved"):
        WorldSimNode(scenario=s, world=world, streams=streams, context=ros.context)
