"""msgs_json.ros: the QoS profiles both ends use, and run_node, the body of every node's main."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from msgs_json import SwarmKey
from msgs_json.ros import (LATCHED_QOS, SENSOR_QOS, STREAM_QOS, RosArgumentError, declare_checked, ros_session,
                           run_node)
from tests.ros_support import Ros, fresh_domain_id

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.ros


def test_qos_profiles():
    assert (SENSOR_QOS.depth, SENSOR_QOS.durability) == (50, DurabilityPolicy.VOLATILE)
    assert (LATCHED_QOS.depth, LATCHED_QOS.durability) == (1, DurabilityPolicy.TRANSIENT_LOCAL)
    assert (STREAM_QOS.depth, STREAM_QOS.durability) == (10, DurabilityPolicy.VOLATILE)
    for qos in (SENSOR_QOS, LATCHED_QOS, STREAM_QOS):
        assert qos.reliability == ReliabilityPolicy.RELIABLE and qos.history == HistoryPolicy.KEEP_LAST


def test_run_node_spins_until_stop_then_finishes():
    seen = []

    def make() -> Node:
        node = Node("run_node_test", start_parameter_services=False, enable_rosout=False)
        node.ticks = 0

        def tick() -> None:
            node.ticks += 1
        node.create_timer(0.01, tick)
        return node

    def finish(node: Node) -> None:
        seen.append(node.ticks)
        node.destroy_node()

    run_node(make, [], "test", stop=lambda node: node.ticks >= 3, finish=finish)
    assert len(seen) == 1 and seen[0] >= 3


def test_run_node_reports_a_bad_parameter_in_one_line(capsys):
    def make() -> Node:
        raise ValueError("d_bar: must be >= 1, got 0")

    with pytest.raises(SystemExit) as exc:
        run_node(make, [], "some_node")
    assert exc.value.code == 2
    assert capsys.readouterr().err == "some_node: d_bar: must be >= 1, got 0\n"


@pytest.mark.parametrize("module, params, message", [
    ("sensor_agent.node", [], "sensor_agent: d_bar: parameter must be set to the world's degree bound (>= 1)"),
    ("sensor_agent.node", ["-p", "sensor_id:=abc", "-p", "d_bar:=3"],
     "sensor_agent: sensor_id: expected an integer, got 'abc'"),
    ("sensor_agent.node", ["-p", "sensor_id:=3", "-p", "d_bar:=3", "-p", "theta:=1"],
     "sensor_agent: theta: must be in (0, 1), got 1.0"),  # the integer taken as the number it is
    ("sensor_agent.node", ["--params-file", "/nonexistent/params.yaml"],
     "sensor_agent: --params-file /nonexistent/params.yaml: cannot read (No such file or directory)"),
    ("robot_navigator.node", ["-p", "bounds:=[0.0,0.0,1.0]"],
     "robot_navigator: bounds: expected 4 numbers xmin, ymin, xmax, ymax, got 3"),
    ("robot_navigator.node", ["-p", "kernel:=foo"],
     "robot_navigator: kernel: must be one of imq, gaussian, tps, got 'foo'"),
    ("robot_navigator.node", ["-p", "rbf_sigma:=0"], "robot_navigator: rbf_sigma: must be > 0, got 0.0"),
    ("robot_navigator.node", ["-p", "robust:=1"], "robot_navigator: robust: expected true or false, got 1"),
    ("robot_navigator.node", ["-p", "obstacles:=[1, 2.5]"],
     "robot_navigator: Couldn't parse parameter override rule: '-p obstacles:=[1, 2.5]'. Error: Sequence should "
     "be of same type. Value type 'double' do not belong at line_num 1"),
    ("world_sim.node", ["-p", "theta:=abc"], "world_sim: theta: expected a number, got 'abc'"),
    ("world_sim.node", ["-p", "kernel:=foo"], "world_sim: kernel: must be one of imq, gaussian, tps, got 'foo'"),
    ("world_sim.node", ["-p", "n_sensors:=5", "-p", "lockstep:=2"],
     "world_sim: lockstep: expected true or false, got 2"),
    # A misspelled name is refused, naming the one meant.
    ("world_sim.node", ["-p", "n_sensor:=5"], "world_sim: n_sensor: no such parameter of world_sim (did you mean "
                                             "n_sensors?)"),
    ("world_sim.node", ["-p", "lockstpe:=true"], "world_sim: lockstpe: no such parameter of world_sim (did you "
                                                "mean lockstep?)"),
    ("robot_navigator.node", ["-p", "kernal:=imq"], "robot_navigator: kernal: no such parameter of robot_navigator "
                                                   "(did you mean kernel?)"),
    ("sensor_agent.node", ["-p", "sensor_id:=3", "-p", "d_bar:=3", "-p", "gosip:=biased"],
     "sensor_agent: gosip: no such parameter of sensor_3 (did you mean gossip?)"),
    # Any name a plain -p gives the one node of a ros2 run process, close to its own or not.
    ("world_sim.node", ["-p", "foo:=1"], "world_sim: foo: no such parameter of world_sim"),
    ("sensor_agent.node", ["-p", "sensor_id:=3", "-p", "d_bar:=3", "-p", "sensor_speed:=2.0"],
     "sensor_agent: sensor_speed: no such parameter of sensor_3 (a parameter of another swarmnav node)"),
    ("robot_navigator.node", ["-p", "robot_navigator:kernal:=imq"],
     "robot_navigator: kernal: no such parameter of robot_navigator (did you mean kernel?)"),
    ("sensor_agent.node", ["-p", "sensor_id:=3", "-p", "d_bar:=3", "-p", "sensor_agent:weightng:=beta"],
     "sensor_agent: weightng: no such parameter of sensor_3 (did you mean weighting?)"),
    # The node's own section of a params file.
    ("world_sim.node", ["--params-file", "{yaml}"], "world_sim: nsensors: no such parameter of world_sim (did you "
                                                    "mean n_sensors?), in the world_sim section of {yaml}"),
    ("sensor_agent.node", ["--params-file", "{yaml}", "-p", "sensor_id:=2"], "sensor_agent: gosip: no such "
     "parameter of sensor_2 (did you mean gossip?), in the sensor_agent section of {yaml}"),
])
def test_node_mains_exit_2_on_a_bad_parameter(module, params, message, tmp_path):
    yaml = tmp_path / "p.yaml"
    yaml.write_text("/**:\n  ros__parameters:\n    d_bar: 3\nworld_sim:\n  ros__parameters:\n    nsensors: 3\n"
                    "sensor_agent:\n  ros__parameters:\n    gosip: biased\n")
    params, message = [p.format(yaml=yaml) for p in params], message.format(yaml=yaml)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROS_DOMAIN_ID": str(fresh_domain_id())}
    env.pop("SWARMNAV_KEY", None)
    out = subprocess.run([sys.executable, "-m", module, "--ros-args", *params], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=60)
    assert out.returncode == 2
    assert out.stderr == message + "\n"  # one line: no traceback, no rcl log lines
    assert out.stdout == ""


@pytest.mark.parametrize(("argv", "message"), [
    (["sensor_agent.node", "--ros-args", "-p", "sensor_id:=5", "-p", "d_bar:=6", "-p", "key_file:={s7}"],
     "sensor_agent: key file {s7}: holds no key for topic sensors/s5/tx (it holds the keys of sensor:7)"),
    (["robot_navigator.node", "--ros-args", "-p", "key_file:={s7}"],
     "robot_navigator: key file {s7}: holds no key for topic robot/neighbours (it holds the keys of sensor:7)"),
    (["world_sim.node", "--ros-args", "-p", "n_sensors:=5", "-p", "key_file:={nav}"],
     "world_sim: key file {nav}: holds no key for topic sensors/s0/rx (it holds the keys of navigator)"),
    (["sensor_agent.host", "--ids", "6-8", "--scenario-json", '{{"theta": 0.02, "d_bar": 6}}', "--domain-id", "0",
      "--key-file", "{s7}"],
     "sensor_agent.host: error: key file {s7}: holds no key for topic sensors/s6/tx (it holds the keys of sensor:7)"),
    (["sensor_agent.node", "--ros-args", "-p", "sensor_id:=7", "-p", "d_bar:=6", "-p", "key_file:={cut}"],
     "sensor_agent: key file {cut}: truncated or malformed topic keys (not one JSON object)"),
])
def test_a_node_without_the_keys_of_its_topics_fails_at_start_naming_the_topic(tmp_path, argv, message):
    from msgs_json.keys import keys_for, write_topic_keys

    files = {"s7": tmp_path / "s7.key", "nav": tmp_path / "nav.key", "cut": tmp_path / "cut.key"}
    swarm = SwarmKey(bytes(range(32)))
    write_topic_keys(files["s7"], keys_for(swarm, "sensor:7"))
    write_topic_keys(files["nav"], keys_for(swarm, "navigator"))
    files["cut"].write_text(files["s7"].read_text()[:100])
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROS_DOMAIN_ID": str(fresh_domain_id())}
    env.pop("SWARMNAV_KEY", None)
    out = subprocess.run([sys.executable, "-m", *[a.format(**files) for a in argv]], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=60)
    assert (out.returncode, out.stderr, out.stdout) == (2, message.format(**files) + "\n", "")


def test_declare_checked_takes_an_integer_for_a_double_and_names_a_wrong_type():
    r = Ros(fresh_domain_id(), args=["--ros-args", "-p", "theta:=1", "-p", "count:=3.0", "-p", "xs:=[1, 2]",
                                     "-p", "name:=7", "-p", "flag:=1", "-p", "half:=2.5", "-p", "kept:=2.5", "-p", "ok:=0.5"])
    try:
        node = r.node("checked")
        assert declare_checked(node, "theta", 0.5) == 1.0
        assert node.get_parameter("theta").type_ == Parameter.Type.DOUBLE  # still statically a double
        assert declare_checked(node, "count", 0) == 3
        assert declare_checked(node, "xs", Parameter.Type.DOUBLE_ARRAY) == [1.0, 2.0]
        assert declare_checked(node, "ok", 0.1) == 0.5 and declare_checked(node, "unset", 0.1) == 0.1
        assert declare_checked(node, "kept", 7.0, ignore_override=True) == 7.0
        for name, default, message in [("name", "x", "name: expected a string, got 7"),
                                       ("flag", False, "flag: expected true or false, got 1"),
                                       ("half", 0, "half: expected an integer, got 2.5")]:
            with pytest.raises(ValueError, match=f"^{message}$"):
                declare_checked(node, name, default)
            assert not node.has_parameter(name)
    finally:
        r.close()


def test_a_params_file_that_cannot_be_used_is_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1,\n")
    flat = tmp_path / "flat.yaml"
    flat.write_text("theta: 0.1\n")
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n")
    for path, message in [(tmp_path / "missing.yaml", "cannot read (No such file or directory)"),
                          (bad, "not valid YAML at line 2"),
                          (listed, "expected a mapping of node names to {ros__parameters: {...}}")]:
        with pytest.raises(RosArgumentError, match=f"^--params-file {path}: {re.escape(message)}$"):
            with ros_session(["--ros-args", "--params-file", str(path)]):
                pass
    # What rcl itself refuses comes in its words, on one line, without its source locations.
    with pytest.raises(RosArgumentError, match=r"^Couldn't parse params file: '--params-file .*flat.yaml'\. Error: "
                                               r"Cannot have a value before ros__parameters at line 1$"):
        with ros_session(["--ros-args", "--params-file", str(flat)]):
            pass


def test_a_shared_files_wildcard_section_and_another_nodes_rules_are_not_refused(tmp_path):
    # rcl gives every node the /** section: a sensor reads the world's sensor_speed and the robot's
    # sensor_range there silently, and a name no swarmnav node takes (a user's own node's, or a slip) with
    # one warning; a -p addressed to the world is not the sensor's business. The sensor runs.
    shared = tmp_path / "shared.yaml"
    shared.write_text("/**:\n  ros__parameters:\n    d_bar: 3\n    sensor_speed: 2.0\n    sensor_range: 50.0\n"
                      "    thetaa: 0.1\n    my_camera_rate: 30\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROS_DOMAIN_ID": str(fresh_domain_id())}
    env.pop("SWARMNAV_KEY", None)
    proc = subprocess.Popen([sys.executable, "-m", "sensor_agent.node", "--ros-args", "--params-file", str(shared),
                             "-p", "sensor_id:=3", "-p", "world_sim:foo:=1"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    with pytest.raises(subprocess.TimeoutExpired):
        proc.wait(timeout=8)
    proc.terminate()
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0 and out == ""
    assert err.splitlines() == [
        f"sensor_agent: warning: my_camera_rate: no swarmnav node takes this parameter, in the /** section of "
        f"{shared}; ignored",
        f"sensor_agent: warning: thetaa: no swarmnav node takes this parameter (did you mean theta?), in the /** "
        f"section of {shared}; ignored"]


def test_the_shipped_params_file_starts_every_node_silently_and_swarm_parameters_are_what_they_declare():
    import robot_navigator.node as navigator
    import sensor_agent.node as sensor
    import world_sim.node as world
    from msgs_json.ros import SWARM_PARAMETERS, check_parameters

    swarm = str(ROOT / "resource" / "world_sim" / "config" / "swarm.yaml")
    declared = set()
    for make, extra in ((world._node_from_parameters, []), (lambda _: navigator.RobotNavigatorNode(), []),
                        (lambda _: sensor.node_from_parameters(), ["-p", "sensor_id:=0"])):
        args = ["--ros-args", "--params-file", swarm, *extra]
        with ros_session(args):  # one node a process, as under ros2 run
            node = make(args)
            try:
                assert check_parameters(node, args, "test") == []
                declared |= set(node.list_parameters([], 0).names)
            finally:
                node.destroy_node()
    assert declared == SWARM_PARAMETERS
