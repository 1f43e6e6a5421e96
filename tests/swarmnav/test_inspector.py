"""swarmnav inspect against a live graph in another Context (another DDS participant)."""

import argparse
import io
import json

import pytest
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String

from msgs_json import encode
from msgs_json.conversions import pose_to_msg
from msgs_json.ros import LATCHED_QOS
from tests.ros_support import ros  # noqa: F401 (fixture)
from msgs_json.keys import keys_for, write_key, write_topic_keys
from msgs_json.wire import Wire
from swarmnav.inspector import (add_inspect_arguments, fold_topics, message_to_plain, message_type, run_inspect,
                                   signature_verdict)
from swarmnav.cli_common import CliError

# Every test here runs real DDS (rclpy nodes on loopback).
pytestmark = pytest.mark.ros


def _args(*argv):
    p = argparse.ArgumentParser()
    add_inspect_arguments(p)
    return p.parse_args(list(argv))


@pytest.fixture
def live(ros):
    node = ros.node("world_sim")
    status = node.create_publisher(String, "mission/status", LATCHED_QOS)
    status.publish(String(data=encode("status", {"epoch": 4, "state": "waiting", "waypoint_belief": 0.0,
                                                 "waypoint": None, "message": "hello"})))
    pose = node.create_publisher(PoseStamped, "world/robot_pose", LATCHED_QOS)
    pose.publish(pose_to_msg(3.0, 4.0, 0.5, frame_id="world"))
    for i in range(3):
        node.create_publisher(String, f"sensors/s{i}/tx", 10)
    return ros


def test_lists_nodes_and_folded_topics(live):
    out = io.StringIO()
    assert run_inspect(_args("--domain", str(live.domain_id), "--wait", "1.5"), out=out) == 0
    text = out.getvalue()
    assert "/world_sim" in text
    assert "/mission/status  std_msgs/msg/String  (pub 1, sub 0)" in text
    assert "/sensors/s{0-2}/tx  [3 topics]  std_msgs/msg/String" in text
    # The looker's own endpoints are not the graph's: only the world's /parameter_events publisher counts.
    assert "/parameter_events  rcl_interfaces/msg/ParameterEvent  (pub 1, sub 0)" in text
    assert "swarmnav_inspect" not in text and "nodes (1):" in text


def test_echo_decodes_json_and_typed_messages(live):
    out = io.StringIO()
    assert run_inspect(_args("--domain", str(live.domain_id), "--echo", "mission/status"), out=out) == 0
    body = out.getvalue().split("\n", 1)[1]
    assert json.loads(body)["message"] == "hello"
    out = io.StringIO()
    assert run_inspect(_args("--domain", str(live.domain_id), "--echo", "/world/robot_pose"), out=out) == 0
    pose = json.loads(out.getvalue().split("\n", 1)[1])
    assert pose["header"]["frame_id"] == "world" and pose["pose"]["position"] == {"x": 3.0, "y": 4.0, "z": 0.0}


def test_echo_of_an_absent_topic_fails(live):
    assert run_inspect(_args("--domain", str(live.domain_id), "--echo", "nothing/here", "--timeout", "0.3"),
                       out=io.StringIO()) == 1


def test_types_and_folding():
    assert message_type("geometry_msgs/msg/PoseStamped") is PoseStamped
    assert message_type("std_msgs/String") is String
    with pytest.raises(ValueError, match=r"type: nope/msg/X is not installed"):
        message_type("nope/msg/X")
    assert message_to_plain(String(data="x")) == {"data": "x"}
    assert fold_topics([("/sensors/s1/rx", ["a/msg/B"]), ("/sensors/s0/rx", ["a/msg/B"]), ("/clock", ["c"])]) == [
        ("/clock", "c"), ("/sensors/s{0-1}/rx  [2 topics]", "a/msg/B")]


STATUS = {"epoch": 4, "state": "waiting", "waypoint_belief": 0.0, "waypoint": None, "message": "signed"}


def test_the_verdict_is_what_a_receiver_would_make_of_the_message(tmp_path):
    key = write_key(tmp_path / "swarm.key")
    world = Wire(key=key, sender="world")
    text = world.encode(world.topic("mission/status"), "status", STATUS)
    checker = Wire(key=key, sender="inspect")
    assert signature_verdict(checker, "/mission/status", text) == "valid (sender world, epoch 4)"
    assert signature_verdict(checker, "/mission/status", text) == "rejected (status:replayed)"  # heard twice
    other = Wire(key=write_key(tmp_path / "other.key"), sender="inspect")
    assert signature_verdict(other, "/mission/status", text) == "rejected (status:forged)"
    assert signature_verdict(checker, "/mission/status", encode("status", STATUS)) == "unsigned"
    assert signature_verdict(checker, "/mission/status", "not json") == "not checked (not a swarmnav message)"
    sensor5 = Wire(key=keys_for(key, "sensor:5"), sender="inspect")
    assert signature_verdict(sensor5, "/mission/status", text).startswith("not checked (")
    assert "mission/status" in signature_verdict(sensor5, "/mission/status", text)


def test_echo_with_a_key_prints_each_signature_verdict(ros, tmp_path):
    key = write_key(tmp_path / "swarm.key")
    world = Wire(key=key, sender="world")
    node = ros.node("world_sim")
    pub = node.create_publisher(String, "mission/status", LATCHED_QOS)
    pub.publish(String(data=world.encode(world.topic("mission/status"), "status", STATUS)))
    out = io.StringIO()
    assert run_inspect(_args("--domain", str(ros.domain_id), "--echo", "mission/status", "--key",
                             str(tmp_path / "swarm.key")), out=out) == 0
    header, verdict, body = out.getvalue().split("\n", 2)
    assert header == "--- /mission/status [std_msgs/msg/String]"
    assert verdict == "signature: valid (sender world, epoch 4)"
    assert json.loads(body)["message"] == "signed"
    write_topic_keys(tmp_path / "s5.key", keys_for(key, "sensor:5"))
    out = io.StringIO()
    assert run_inspect(_args("--domain", str(ros.domain_id), "--echo", "mission/status", "--key",
                             str(tmp_path / "s5.key")), out=out) == 0
    assert out.getvalue().split("\n")[1].startswith("signature: not checked (")


def test_a_bad_key_option_is_one_line(tmp_path):
    with pytest.raises(CliError, match=r"^--key: checks the signatures of an echo; give --echo TOPIC too$"):
        run_inspect(_args("--key", str(tmp_path / "k")))
    (tmp_path / "bad.key").write_text("not a key\n")
    with pytest.raises(CliError, match=r"^--key: .*bad\.key"):
        run_inspect(_args("--echo", "mission/status", "--key", str(tmp_path / "bad.key")))


def test_a_bad_ros_domain_id_is_one_line(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "abc")
    with pytest.raises(CliError, match=r"^ROS_DOMAIN_ID: must be an integer in \[0, 232\], got 'abc'$"):
        run_inspect(_args())
