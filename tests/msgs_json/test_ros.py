"""msgs_json.ros: the QoS profiles both ends use, and run_node, the body of every node's main."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from msgs_json.ros import LATCHED_QOS, SENSOR_QOS, STREAM_QOS, run_node
from tests.support import fresh_domain_id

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
    ("robot_navigator.node", ["-p", "bounds:=[0.0,0.0,1.0]"],
     "robot_navigator: bounds: expected 4 numbers xmin, ymin, xmax, ymax, got 3"),
])
def test_node_mains_exit_2_on_a_bad_parameter(module, params, message):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROS_DOMAIN_ID": str(fresh_domain_id())}
    env.pop("SWARMNAV_KEY", None)
    out = subprocess.run([sys.executable, "-m", module, "--ros-args", *params], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=60)
    assert out.returncode == 2
    assert out.stderr.splitlines()[-1] == message  # one line, after whatever rcl itself may warn about
