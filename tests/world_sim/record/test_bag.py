"""Tests of world_sim.record.bag: a mission's bag, read back by rosbags and by the independent mcap decoder."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap_ros2.reader import read_ros2_messages
from numpy.testing import assert_allclose, assert_array_equal
from rosbags.rosbag2 import Reader

from world_sim.mission.results import read_trace
from world_sim.mission.runner import run_mission
from world_sim.record import messages as m
from world_sim.record.bag import TOPICS, BagRecorder
from world_sim.sim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[3]
# Seeded: 16 waiting decisions, then 3 plans; reaches the target after 62 epochs (0.4 s).
SCENARIO = Scenario(n_sensors=150, seed=7)


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    d = tmp_path_factory.mktemp("bag")
    results = run_mission(SCENARIO, bag_path=str(d / "bag"), trace_path=str(d / "trace.jsonl"))
    return results, d / "bag", read_trace(d / "trace.jsonl")[1]


def _rosbags(path):
    with Reader(path) as r:
        return [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in r.messages()]


def expected_counts(results):
    e, n = results["epochs"], len(results["waypoints"])
    return {"/tf_static": 1, "/mission/status": results["waiting_epochs"] + n + 1, "/robot/waypoint": n,
            "/robot/plan": n, "/clock": e, "/world/robot_pose": e, "/world/swarm": e, "/world/markers": e // 5 + 1}


def test_the_bag_holds_every_topic_at_its_count(mission):
    results, bag, _ = mission
    assert results["success"] and results["waiting_epochs"] > 0 and len(results["waypoints"]) == 3
    msgs = _rosbags(bag)
    counts = {t: sum(1 for x in msgs if x[0] == t) for t in TOPICS}
    assert counts == expected_counts(results)
    assert {x[0]: x[1] for x in msgs} == TOPICS
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == len(msgs)
    assert json.loads(info["custom_data"]["swarmnav/scenario"])["seed"] == 7


def test_stamps_are_sim_time_and_the_clouds_hold_the_trace(mission):
    results, bag, trace = mission
    dt = SCENARIO.epoch_duration
    msgs = _rosbags(bag)
    assert [t for *_, t, _ in msgs] == sorted(t for *_, t, _ in msgs)
    clouds = [(t, m.deserialize(raw, kind)) for topic, kind, t, raw in msgs if topic == "/world/swarm"]
    assert [t for t, _ in clouds] == [round(k * dt * 1e9) for k in range(1, results["epochs"] + 1)]
    for (t, cloud), line in zip(clouds, trace):
        assert cloud.header.stamp.sec * 10**9 + cloud.header.stamp.nanosec == t
        pos, bel = m.cloud_of(cloud)
        assert_array_equal(bel, np.asarray(line["belief"], dtype=np.float32))
        assert_allclose(pos, line["positions"], rtol=1e-6, atol=1e-6)  # float32 of the trace's 6 decimals
    clocks = [m.deserialize(raw, kind).clock for topic, kind, _, raw in msgs if topic == "/clock"]
    assert [c.sec for c in clocks] == list(range(1, results["epochs"] + 1))
    # Each plan at its decision's epoch, from the decision's pose; the plans' waypoints are results.json's.
    plans = [(t, m.path_of(m.deserialize(raw, kind))[0]) for topic, kind, t, raw in msgs if topic == "/robot/plan"]
    assert [t // 10**9 for t, _ in plans][0] == results["first_aware_epoch"]
    wps = [m.point_of(m.deserialize(raw, kind)) for topic, kind, _, raw in msgs if topic == "/robot/waypoint"]
    assert [list(w) for w in wps] == results["waypoints"]
    # The driven trajectory is the plans' samples, the last one cut where the robot reached the target.
    traj = np.asarray(results["trajectory"])
    driven = np.vstack([traj[:1]] + [p[1:] for _, p in plans])[: len(traj)]
    assert_array_equal(driven[:, :2], traj[:, :2])


def test_the_mcap_decoder_reads_the_same_messages(mission):
    results, bag, trace = mission
    ours = _rosbags(bag)
    theirs = list(read_ros2_messages(str(next(bag.glob("*.mcap")))))
    assert [(x.channel.topic, x.log_time_ns) for x in theirs] == [(topic, t) for topic, _, t, _ in ours]
    assert {x.channel.topic: x.schema.name for x in theirs} == TOPICS
    clouds = [x.ros_msg for x in theirs if x.channel.topic == "/world/swarm"]
    last = np.frombuffer(clouds[-1].data, dtype="<f4").reshape(-1, 4)
    assert_array_equal(last[:, 3], np.asarray(trace[-1]["belief"], dtype=np.float32))
    assert [f.name for f in clouds[-1].fields] == ["x", "y", "z", "belief"]
    tf = [x.ros_msg for x in theirs if x.channel.topic == "/tf_static"][0].transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id, tf.transform.rotation.w) == ("world", "odom", 1.0)
    final = json.loads([x.ros_msg.data for x in theirs if x.channel.topic == "/mission/status"][-1])
    assert (final["state"], final["message"], final["epoch"]) == ("reached", "reached", results["epochs"])
    pose = [x.ros_msg for x in theirs if x.channel.topic == "/world/robot_pose"][-1]
    assert (pose.header.frame_id, pose.pose.position.x) == ("world", results["trajectory"][-1][0])


def test_an_interrupted_mission_leaves_a_closed_bag_with_its_end(tmp_path):
    polls = iter(range(10**6))
    results = run_mission(SCENARIO, bag_path=str(tmp_path / "b"), should_stop=lambda: next(polls) >= 30)
    assert results["reason"] == "interrupted"
    msgs = _rosbags(tmp_path / "b")
    assert sum(1 for x in msgs if x[0] == "/clock") == results["epochs"] == 30
    final = json.loads(m.deserialize(msgs[-2][3], "std_msgs/msg/String").data)
    assert (final["state"], final["message"]) == ("failed", "interrupted")


def test_a_broken_off_mission_still_writes_metadata(tmp_path):
    def boom(progress):
        if progress["epoch"] == 3:
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        run_mission(SCENARIO, bag_path=str(tmp_path / "b"), progress=boom)
    msgs = _rosbags(tmp_path / "b")
    assert sum(1 for x in msgs if x[0] == "/clock") == 3
    assert not any(x[0] == "/mission/status" and b"failed" in x[3] for x in msgs)


def test_an_existing_bag_is_an_error_before_any_work(tmp_path):
    (tmp_path / "b").mkdir()
    with pytest.raises(ValueError, match="exists already"):
        BagRecorder(tmp_path / "b", SCENARIO)
    with pytest.raises(ValueError, match="parent directory .* does not exist"):
        BagRecorder(tmp_path / "no" / "b", SCENARIO)
    with pytest.raises(ValueError, match="marker_every: must be an integer >= 1"):
        BagRecorder(tmp_path / "c", SCENARIO, marker_every=0)
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-m", "swarmnav.cli", "run", "--quiet", "--bag", str(tmp_path / "b"),
                           "--out", str(tmp_path / "r.json")], capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"swarmnav: error: --bag: {tmp_path / 'b'} exists already "
                                                "(a bag is a new directory)"]
    assert not (tmp_path / "r.json").exists()


@pytest.mark.ros
def test_a_lockstep_launch_bag_equals_the_run_bag_message_for_message(mission, tmp_path):
    from swarmnav.launch.launcher import LaunchOptions, launch

    results, bag, _ = mission
    launched = launch(SCENARIO, LaunchOptions(lockstep=True, processes=2), bag=str(tmp_path / "lbag"))
    assert launched["success"] == results["success"] and launched["epochs"] == results["epochs"]
    assert _rosbags(tmp_path / "lbag") == _rosbags(bag)


def test_with_shadows_the_markers_draw_the_links_the_discs_block(tmp_path):
    s = Scenario(n_sensors=600, seed=7, max_epochs=10, obstacles=((250.0, 250.0, 60.0), (120.0, 300.0, 40.0)),
                 obstacles_block_radio=True)
    run_mission(s, bag_path=str(tmp_path / "bag"))
    layers = [{mk.ns: mk for mk in m.deserialize(raw, kind).markers}
              for topic, kind, _, raw in _rosbags(tmp_path / "bag") if topic == "/world/markers"]
    drawn = [ly["blocked"] for ly in layers if ly["blocked"].action == 0]  # ADD
    assert drawn, "some marker update must show blocked links"
    from world_sim.sim.shadows import as_discs, segments_blocked

    for mk in drawn:
        pts = np.array([[p.x, p.y] for p in mk.points]).reshape(-1, 2, 2)
        assert len(pts) and segments_blocked(pts[:, 0], pts[:, 1], as_discs(s.obstacles)).all()
        assert (np.linalg.norm(pts[:, 0] - pts[:, 1], axis=1) <= s.sensor_range + 1e-9).all()
    plain = tmp_path / "plain"
    run_mission(s.replace(obstacles_block_radio=False), bag_path=str(plain))
    assert all("blocked" not in {mk.ns for mk in m.deserialize(raw, kind).markers}
               for topic, kind, _, raw in _rosbags(plain) if topic == "/world/markers")
