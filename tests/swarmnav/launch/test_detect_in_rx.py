"""launch --lockstep --no-detect-in-rx: the two-message transport (each epoch an rx and a detect per sensor, a
detect writer per sensor), and the mission is still exactly swarmnav run's. The default, the detection inside
the rx, is what tests/swarmnav/launch/test_lockstep_equals_run.py launches."""

import pytest

from tests.ros_support import assert_same_mission, launch_beside_run
from world_sim.sim.scenario import Scenario

pytestmark = pytest.mark.ros

SAME = ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory",
        "controls", "first_aware_epoch", "messages", "deliveries", "path_length", "d_bar")


def test_lockstep_launch_with_the_two_message_transport_equals_run_mission_at_150_sensors(tmp_path):
    s = Scenario(n_sensors=150, max_epochs=60, seed=0, rbf_smoothing=0.0)  # the paper's surface, as it was
    ref, got = launch_beside_run(s, tmp_path, detect_in_rx=False, dead_after=10.0)
    assert ref["waypoints"], "the scenario must reach a decision for the comparison to mean something"
    assert_same_mission(ref, got, tmp_path, SAME)
    assert got["launch"]["detect_in_rx"] is False
    assert got["transport"]["dead_after"] == 10.0 and "dead_after_auto" not in got["transport"]
    sec = got["security"]
    assert sec["sensors"]["accepted"] == 2 * 150 * got["epochs"]  # an rx and a detect per sensor and epoch
    assert sec["sensors"]["strict_path"] == sec["world"]["strict_path"] == 0  # still canonical: the fast path
    assert sum(v for k, v in sec["total"].items() if k.startswith("rejected_")) == 0


def test_lockstep_launch_with_the_two_message_transport_equals_run_mission_with_three_moving_targets(tmp_path):
    """K = 3 detections in each detect (``detected`` and ``more_detected``)."""
    s = Scenario(n_sensors=60, area_width=250.0, area_height=250.0, robot_range=120.0, max_epochs=300, seed=0,
                 targets=((200.0, 100.0), (60.0, 200.0), (200.0, 220.0)), target_speed=2.0, plan_iterations=1000)
    ref, got = launch_beside_run(s, tmp_path, detect_in_rx=False)
    assert ref["targets_visited"] >= 2, "the comparison must cover several targets"
    assert_same_mission(ref, got, tmp_path, ("success", "reason", "epochs", "waypoints", "trajectory", "messages",
                                             "targets"))
    assert got["security"]["sensors"]["accepted"] == 2 * 60 * got["epochs"]
