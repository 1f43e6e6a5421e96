"""launch --lockstep --detect-in-rx: the world sends each epoch's detection inside the sensor's rx (one message per
sensor and epoch instead of two, no detect writers), and the mission is still exactly swarmnav run's."""

import pytest

from tests.ros_support import fresh_domain_id
from world_sim.mission.results import read_trace
from world_sim.mission.runner import run_mission
from world_sim.ros.launcher import LaunchOptions, launch
from world_sim.sim.scenario import Scenario

pytestmark = pytest.mark.ros

SAME = ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory",
        "controls", "first_aware_epoch", "messages", "deliveries", "path_length", "d_bar")


def test_lockstep_launch_with_detect_in_rx_equals_run_mission_at_150_sensors(tmp_path):
    scenario = Scenario(n_sensors=150, max_epochs=60, seed=0)
    ref = run_mission(scenario, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(scenario, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id(), detect_in_rx=True),
                 trace=str(tmp_path / "ros.jsonl"))
    assert ref["waypoints"], "the scenario must reach a decision for the comparison to mean something"
    for key in SAME:
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["launch"]["detect_in_rx"] is True
    sec = got["security"]
    assert sec["sensors"]["accepted"] == 150 * got["epochs"]  # one rx per sensor and epoch, no detect
    assert sec["sensors"]["strict_path"] == sec["world"]["strict_path"] == 0  # still canonical: the fast path
    assert sum(v for k, v in sec["total"].items() if k.startswith("rejected_")) == 0


def test_lockstep_launch_with_detect_in_rx_equals_run_mission_with_three_moving_targets(tmp_path):
    """K = 3 detections (``detected`` and ``more_detected``) inside each rx."""
    s = Scenario(n_sensors=60, area_width=250.0, area_height=250.0, robot_range=120.0, max_epochs=300, seed=0,
                 targets=((200.0, 100.0), (60.0, 200.0), (200.0, 220.0)), target_speed=2.0, plan_iterations=1000)
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id(), detect_in_rx=True),
                 trace=str(tmp_path / "ros.jsonl"))
    assert ref["targets_visited"] >= 2, "the comparison must cover several targets"
    for key in ("success", "reason", "epochs", "waypoints", "trajectory", "messages", "targets"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["security"]["sensors"]["accepted"] == 60 * got["epochs"]
