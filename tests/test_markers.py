"""The ros marker splits the suite: ``pytest -m "not ros"`` collects no file that needs ROS and never imports rclpy."""

import subprocess
import sys
from pathlib import Path

from tests.conftest import _marked_ros_throughout

ROOT = Path(__file__).resolve().parents[1]
ROS_FILES = {"tests/swarmnav/launch/test_launcher.py", "tests/swarmnav/test_inspector.py",
             "tests/sensor_agent/test_node.py", "tests/robot_navigator/test_node.py", "tests/world_sim/test_node.py",
             "tests/world_sim/ros/test_params.py",
             "tests/msgs_json/test_ros.py", "tests/world_sim/ros/test_navigator_io.py",
             "tests/world_sim/ros/test_captured_node.py",
             "tests/swarmnav/launch/test_worker_cli.py", "tests/swarmnav/launch/test_discovery.py",
             "tests/swarmnav/tools/test_netns.py", "tests/world_sim/ros/test_watched.py",
             "tests/swarmnav/launch/test_detect_in_rx.py", "tests/swarmnav/launch/test_lockstep_equals_run.py",
             "tests/swarmnav/launch/test_worker_detect_in_rx.py", "tests/swarmnav/tools/test_sweep_ros.py"}


def test_the_pure_run_collects_no_ros_file_and_never_imports_rclpy():
    pure = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", "-m",
                           "not ros", str(ROOT / "tests")], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    # The conftest fails a run that deselects ros and still finds rclpy in sys.modules.
    assert pure.returncode == 0, pure.stdout[-2000:] + pure.stderr[-2000:]
    files = {line.split("::")[0] for line in pure.stdout.splitlines() if "::" in line}
    assert not files & ROS_FILES
    assert {"tests/swarmnav/launch/test_options.py", "tests/swarmnav/launch/test_workers.py",
            "tests/msgs_json/test_wire.py", "tests/swarmnav/test_cli.py"} <= files


def test_whole_files_are_marked_by_a_module_level_pytestmark():
    marked = {str(p.relative_to(ROOT)) for p in (ROOT / "tests").rglob("test_*.py") if _marked_ros_throughout(p)}
    assert ROS_FILES <= marked
    assert "tests/swarmnav/launch/test_options.py" not in marked
    from tests.msgs_json.test_wire import test_cdr_is_what_rclpy_serializes

    assert "ros" in [m.name for m in test_cdr_is_what_rclpy_serializes.pytestmark]
