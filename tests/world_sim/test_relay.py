"""Radio relays over real DDS, in one process: the world, its relays and the sensors, as a launch has them."""

import os
import subprocess
import sys

import pytest
import rclpy
from std_msgs.msg import UInt8MultiArray

from msgs_json.batch import RX, TX, pack_batch, relay_shares
from msgs_json.ros import SENSOR_QOS
from msgs_json.topics import radio_topic
from tests.ros_support import QUICK, ros  # noqa: F401 (fixture)
from tests.world_sim.test_node import _system
from world_sim.mission.results import TraceWriter, read_trace
from world_sim.mission.runner import run_mission
from world_sim.relay import RadioRelayNode

pytestmark = pytest.mark.ros


def _relays(ros, n, count, **kw):
    return [ros.add(RadioRelayNode(ids, k, context=ros.context, **kw)) for k, ids in enumerate(relay_shares(n, count))]


@pytest.mark.parametrize("detect_in_rx", [True, False])
def test_lockstep_through_relays_equals_run_mission(ros, tmp_path, detect_in_rx):
    ref = run_mission(QUICK, trace_path=str(tmp_path / "ref.jsonl"))
    node = _system(ros, QUICK, trace=TraceWriter(tmp_path / "ros.jsonl", QUICK.to_dict()), relays=2,
                   detect_in_rx=detect_in_rx)
    relays = _relays(ros, QUICK.n_sensors, 2, detect_in_rx=detect_in_rx)
    assert ros.spin_until(node.done.done, timeout=60)
    got = node.results
    for key in ("success", "waypoints", "trajectory", "epochs", "messages", "deliveries", "path_length"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["transport"]["rejected"] == {} and got["transport"]["missed_tx"] == 0
    assert [r.dropped for r in relays] == [0, 0]
    assert node.count_publishers(radio_topic(0, "up")) == 1  # the world holds no sensor topic itself
    assert node.count_subscribers("sensors/s0/tx") == 1


def test_a_relay_speaks_for_its_own_sensors_only_and_a_malformed_batch_is_dropped(ros):
    node = _system(ros, QUICK, relays=2)
    _relays(ros, QUICK.n_sensors, 2)
    rogue = ros.add(rclpy.create_node("rogue_relay", context=ros.context))
    pub = rogue.create_publisher(UInt8MultiArray, radio_topic(0, "up"), SENSOR_QOS)
    last = QUICK.n_sensors - 1  # relay 1's sensor, said on relay 0's topic
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0 and node.phase != "discovery", timeout=30)
    pub.publish(pack_batch([(last, TX, b"\x00\x01\x00\x00")]))
    pub.publish(pack_batch([(0, RX, b"")]))  # the world's own kind, sent up
    pub.publish(b"\x00\x01\x00\x00garbage")
    assert ros.spin_until(lambda: node.rejected["tx:batch"] >= 3, timeout=10)
    assert ros.spin_until(node.done.done, timeout=60)
    assert node.results["success"] and node.rejected["tx:batch"] == 3


def test_the_relay_command_refuses_a_bad_shard_in_one_line():
    out = subprocess.run([sys.executable, "-m", "world_sim.relay", "--sensors", "10", "--relays", "2", "--shard", "2",
                          "--domain-id", "0"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip() == "world_sim.relay: error: shard: must be in [0, 1], got 2"


def test_a_discovery_timeout_names_the_relays_the_world_never_reached(ros):
    node = _system(ros, QUICK, relays=2, discovery_timeout=3.0)
    shares = relay_shares(QUICK.n_sensors, 2)
    ros.add(RadioRelayNode(shares[0], 0, context=ros.context))  # relay 1 never starts: its sensors go unheard
    assert ros.spin_until(node.done.done, timeout=30)
    first = shares[1][0]
    assert node.results["reason"] == (
        f"discovery timeout: {QUICK.n_sensors - first} of {QUICK.n_sensors} sensors not heard after 3 s (ids "
        + ", ".join(str(i) for i in range(first, first + 10)) + ", ...); radio relays not matched: 1; "
        "radio relays not heard: 1")


def test_the_relay_command_refuses_a_bad_ros_domain_id_in_one_line():
    env = {**os.environ, "ROS_DOMAIN_ID": "300"}
    out = subprocess.run([sys.executable, "-m", "world_sim.relay", "--sensors", "10", "--relays", "2", "--shard", "0"],
                         capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 2
    assert out.stderr.strip() == "world_sim.relay: error: ROS_DOMAIN_ID: must be an integer in [0, 232], got '300'"
