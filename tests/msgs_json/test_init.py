"""``import msgs_json``: the message layer loads no ROS code; only msgs_json.ros does."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ROS_MODULES = ("rclpy", "geometry_msgs", "nav_msgs", "visualization_msgs", "std_msgs", "builtin_interfaces",
               "rosgraph_msgs")


def _loaded(imports: str) -> list[str]:
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); import {imports}; "
            f"print(' '.join(m for m in {ROS_MODULES!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_the_message_layer_imports_no_ros_package():
    assert _loaded("msgs_json, msgs_json.wire, msgs_json.files, msgs_json.cdr, msgs_json.topics, msgs_json.fields, "
                   "msgs_json.fastcheck, msgs_json.jsontext, msgs_json.keys, msgs_json.replay") == []


@pytest.mark.parametrize("module, expected", [("msgs_json.conversions", ["builtin_interfaces"]),
                                              ("msgs_json.ros", ["rclpy"])])
def test_ros_code_comes_only_with_the_modules_that_need_it(module, expected):
    # conversions brings message classes but never rclpy; ros brings rclpy.
    got = _loaded(module)
    assert set(expected) <= set(got)
    assert ("rclpy" in got) == (module == "msgs_json.ros")
