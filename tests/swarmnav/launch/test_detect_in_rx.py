"""launch --lockstep --detect-in-rx: the world sends each epoch's detection inside the sensor's rx (one message per
sensor and epoch instead of two, no detect writers), and the mission is still exactly swarmnav run's."""

import pytest

from tests.ros_support import assert_same_mission, launch_beside_run
from world_sim.sim.scenario import Scenario

pytestmark = pytest.mark.ros

SAME = ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory",
        "controls", "first_aware_epoch", "messages", "deliveries", "path_length", "d_bar")


def test_lockstep_launch_with_detect_in_rx_equals_run_mission_at_150_sensors(tmp_path):
    ref, got = launch_beside_run(Scenario(n_sensors=150, max_epochs=60, seed=0), tmp_path, detect_in_rx=True)
    assert ref["waypoints"], "the scenario must reach a decision for the comparison to mean something"
    assert_same_mission(ref, got, tmp_path, SAME)
    assert got["launch"]["detect_in_rx"] is True
    sec = got["security"]
    assert sec["sensors"]["accepted"] == 150 * got["epochs"]  # one rx per sensor and epoch, no detect
    assert sec["sensors"]["strict_path"] == sec["world"]["strict_path"] == 0  # still canonical: the fast path
    assert sum(v for k, v in sec["total"].items() if k.startswith("rejected_")) == 0


def test_lockstep_launch_with_detect_in_rx_equals_run_mission_with_three_moving_targets(tmp_path):
    """K = 3 detections (``detected`` and ``more_detected``) inside each rx."""
    s = Scenario(n_sensors=60, area_width=250.0, area_height=250.0, robot_range=120.0, max_epochs=300, seed=0,
                 targets=((200.0, 100.0), (60.0, 200.0), (200.0, 220.0)), target_speed=2.0, plan_iterations=1000)
    ref, got = launch_beside_run(s, tmp_path, detect_in_rx=True)
    assert ref["targets_visited"] >= 2, "the comparison must cover several targets"
    assert_same_mission(ref, got, tmp_path, ("success", "reason", "epochs", "waypoints", "trajectory", "messages",
                                             "targets"))
    assert got["security"]["sensors"]["accepted"] == 60 * got["epochs"]
