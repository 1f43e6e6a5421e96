"""Tests of world_sim.record.replay: results and the figure from a bag alone; bad bags are one-line errors."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from numpy.testing import assert_allclose

from swarmnav.cli import main
from world_sim.mission.runner import run_mission
from world_sim.record.replay import BagError, read_bag, replay_results
from world_sim.sim.scenario import Scenario

SCENARIO = Scenario(n_sensors=150, seed=7)  # reaches the target in 62 epochs: waits, then 3 plans
EXACT = ("success", "reason", "epochs", "first_aware_epoch", "waypoints", "waypoint_beliefs", "plan_exact",
         "waiting_epochs", "path_length", "straight_line", "path_ratio", "final_distance", "scenario")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    results = run_mission(SCENARIO, bag_path=str(d / "bag"))
    return json.loads(json.dumps(results)), d / "bag"


def test_replay_equals_the_runs_results_where_a_bag_shows_them(recorded):
    results, bag = recorded
    got = replay_results(*read_bag(bag))
    for key in EXACT:
        assert got[key] == results[key], key
    traj, want = np.asarray(got["trajectory"]), np.asarray(results["trajectory"])
    assert traj.shape == want.shape
    assert np.array_equal(traj[:, :2], want[:, :2])  # float64 positions, as written
    assert_allclose(traj[:, 2], want[:, 2], atol=1e-12)  # headings through quaternions


def test_replay_of_an_interrupted_mission(tmp_path):
    polls = iter(range(10**6))
    results = run_mission(SCENARIO, bag_path=str(tmp_path / "b"), should_stop=lambda: next(polls) >= 40)
    got = replay_results(*read_bag(tmp_path / "b"))
    for key in ("success", "reason", "epochs", "waypoints", "path_length", "final_distance"):
        assert got[key] == results[key], key


def test_replay_cli_writes_results_and_the_figure(recorded, tmp_path, capsys):
    results, bag = recorded
    assert main(["replay", str(bag), "--out", str(tmp_path / "r.json"), "--figure", str(tmp_path / "f.png")]) == 0
    assert json.loads((tmp_path / "r.json").read_text())["epochs"] == results["epochs"]
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out.startswith("success=True reason=reached epochs=62 waypoints=3")


def _error(argv, capsys):
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    return lines[0]


def test_bad_bags_are_one_line_errors(recorded, tmp_path, capsys):
    _, bag = recorded
    assert _error(["replay", str(tmp_path / "missing")], capsys).endswith("missing: no such bag directory")
    (tmp_path / "empty").mkdir()
    assert "not a rosbag2 directory (no metadata.yaml)" in _error(["replay", str(tmp_path / "empty")], capsys)
    (tmp_path / "garbage").mkdir()
    (tmp_path / "garbage" / "metadata.yaml").write_text(": : :\n")
    assert "not a readable rosbag2" in _error(["replay", str(tmp_path / "garbage")], capsys)
    other = tmp_path / "other"
    shutil.copytree(bag, other)
    meta = (other / "metadata.yaml").read_text().replace("swarmnav/bag: bag/1", "x: y")
    (other / "metadata.yaml").write_text(meta)
    assert "not a swarmnav bag" in _error(["replay", str(other)], capsys)


def test_a_bag_with_an_unknown_topic_is_refused(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    from world_sim.record import messages as m
    from world_sim.record.bag import BAG_SCHEMA, BAG_SCHEMA_KEY, SCENARIO_KEY

    with Writer(tmp_path / "b", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.set_custom_data(BAG_SCHEMA_KEY, BAG_SCHEMA)
        w.set_custom_data(SCENARIO_KEY, json.dumps(SCENARIO.to_dict()))
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=m.TYPESTORE)
        w.write(c, 0, m.serialize(m.string_msg("hi")))
    with pytest.raises(BagError, match=r"unknown topic /chatter \(std_msgs/msg/String\)"):
        read_bag(tmp_path / "b")


THREE = ((400.0, 200.0), (100.0, 400.0), (300.0, 450.0))


@pytest.mark.parametrize("sets", [
    {"targets": THREE},
    {"targets": THREE, "target_speed": 2.0, "target_motion": "random_walk"},
    {"targets": THREE, "target_speed": 20.0, "target_motion": "random_walk"},
    {"targets": THREE, "target_speed": 2.0, "target_motion": "heading"},
    {"targets": THREE, "target_speed": 20.0, "target_motion": "heading", "seed": 1},
    {"target_speed": 10.0, "target_motion": "heading", "max_epochs": 40},  # one moving target, not reached
    # A leg ends at a visit and the next plan's first samples repeat the rest of its own: the leg's end is
    # where the next plan starts, not where the trajectory leaves the plan.
    {"targets": THREE, "target_speed": 20.0, "target_motion": "heading", "seed": 22},
], ids=["k3", "walk2", "walk20", "heading2", "heading20", "one_moving_short", "heading20_same_first_controls"])
def test_replay_of_several_and_moving_targets_equals_the_run(sets, tmp_path):
    s = Scenario(**{"seed": 0, **sets})
    results = json.loads(json.dumps(run_mission(s, bag_path=str(tmp_path / "bag"))))
    got = replay_results(*read_bag(tmp_path / "bag"))
    for key in (*EXACT, "targets", "targets_visited", "shortest_tour"):
        assert got[key] == results[key], key
    traj, want = np.asarray(got["trajectory"]), np.asarray(results["trajectory"])
    assert traj.shape == want.shape and np.array_equal(traj[:, :2], want[:, :2])
    assert_allclose(traj[:, 2], want[:, 2], atol=1e-12)
    if "targets" in sets:
        assert results["success"] == (results["targets_visited"] == 3)
    epochs = [ns for ns, _ in read_bag(tmp_path / "bag")[1]["/world/targets"]]
    assert len(epochs) == results["epochs"] + 1  # the starts, then where they are each closed epoch


def test_a_bag_of_the_one_standing_target_has_no_targets_topic(recorded):
    _, bag = recorded
    assert "/world/targets" not in (bag / "metadata.yaml").read_text()
