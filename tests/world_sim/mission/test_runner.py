"""Whole missions in one process: seeded, per kernel, with obstacles, GPS-denied."""

import inspect
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from robot_navigator.navigator import Navigator, NavigatorConfig
from world_sim.mission.runner import run_mission
from world_sim.mission.results import read_trace
from world_sim.sim.scenario import Scenario


@pytest.mark.parametrize("kernel", ["imq", "gaussian", "tps"])
def test_a_whole_mission_per_kernel_reaches_the_target(kernel):
    r = run_mission(Scenario(kernel=kernel, seed=1))
    assert r["success"], r["reason"]
    assert r["final_distance"] <= 20.0
    assert r["first_aware_epoch"] is not None and r["waypoints"]
    assert len(r["waypoints"]) == len(r["waypoint_beliefs"]) == len(r["distance_to_target"])
    # The trajectory starts at the start and is continuous at the propagation step.
    traj = np.asarray(r["trajectory"])
    assert_allclose(traj[0, :2], [1.0, 1.0])
    assert np.max(np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1)) <= 10.0 * 0.5 + 1e-9
    assert r["path_length"] >= r["straight_line"]


def test_same_seed_same_mission_and_other_seed_differs():
    a, b, c = (run_mission(Scenario(seed=s)) for s in (4, 4, 5))
    for key in ("waypoints", "waypoint_beliefs", "trajectory", "controls", "epochs"):
        assert a[key] == b[key]
    assert a["trajectory"] != c["trajectory"]


def test_obstacles_between_start_and_target_are_never_entered():
    obstacles = ((150.0, 80.0, 40.0), (270.0, 150.0, 35.0), (330.0, 90.0, 30.0))
    for seed in (0, 1, 2):
        r = run_mission(Scenario(seed=seed, obstacles=obstacles))
        assert r["success"], r["reason"]
        traj = np.asarray(r["trajectory"])
        for x, y, rad in obstacles:
            assert np.min(np.hypot(traj[:, 0] - x, traj[:, 1] - y)) > rad
        for wx, wy in r["waypoints"]:
            assert all(math.hypot(wx - x, wy - y) > rad for x, y, rad in obstacles)


def test_trace_has_header_and_one_line_per_epoch(tmp_path):
    path = tmp_path / "trace.jsonl"
    r = run_mission(Scenario(seed=2, max_epochs=40), trace_path=str(path))
    header, lines = read_trace(path)
    assert header["scenario"]["d_bar"] == r["d_bar"] and header["scenario"]["theta"] == 0.02
    assert [ln["epoch"] for ln in lines] == list(range(1, r["epochs"] + 1))
    last = lines[-1]
    assert len(last["positions"]) == len(last["belief"]) == len(last["neighbours"]) == 150
    assert all(len(nb) <= r["d_bar"] for nb in last["neighbours"])


def test_epoch_budget_ends_a_failed_mission_with_a_reason():
    r = run_mission(Scenario(seed=3, max_epochs=5))
    assert not r["success"]
    assert r["reason"].startswith("max_epochs (5) reached")
    assert r["epochs"] == 5


def test_waiting_before_awareness_is_reported():
    r = run_mission(Scenario(seed=0, max_epochs=400))
    assert r["waiting_epochs"] >= 1
    assert r["first_aware_epoch"] == r["waiting_epochs"]


def test_interrupt_gives_reason_interrupted():
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 3

    r = run_mission(Scenario(seed=0), should_stop=stop)
    assert (r["success"], r["reason"], r["epochs"]) == (False, "interrupted", 3)


def test_localisation_noise_uses_the_ml_waypoint_and_still_arrives():
    r = run_mission(Scenario(seed=1, loc_noise=10.0, theta=0.8, ml_samples=200))
    assert r["success"], r["reason"]


def test_the_navigator_never_sees_the_target_or_absolute_sensor_positions():
    cfg = NavigatorConfig.from_scenario(Scenario(target=(321.0, 123.0)))
    assert "target" not in {f for f in cfg.__dataclass_fields__}
    assert 321.0 not in np.asarray(cfg.bounds)
    params = list(inspect.signature(Navigator.decide).parameters)
    assert params == ["self", "pose", "rel_points", "beliefs", "epoch", "unvisited", "pose_cov"]
    import ast

    import robot_navigator.navigator as nav
    import robot_navigator.planning as pl
    import robot_navigator.ml_waypoint as ml
    import robot_navigator.surface as su
    import robot_navigator.waypoint as wp
    from robot_navigator.planning import dubins, geometry, plan, rrt, shortcut, validation
    # No identifier in the navigator's code names the target (docstrings may say it is absent).
    import robot_navigator.odometry as odometry
    import robot_navigator.tracking as tracking
    for module in (nav, pl, dubins, geometry, plan, rrt, shortcut, validation, su, wp, ml, tracking, odometry):
        tree = ast.parse(inspect.getsource(module))
        names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        names |= {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
        names |= {n.arg for n in ast.walk(tree) if isinstance(n, ast.arg)}
        assert not [n for n in names if "target" in n.lower().split("_")], module.__name__


def test_the_readme_lists_every_field_of_results_json():
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[3] / "README.md").read_text()
    block = re.search(r"<!-- results-fields:begin -->\n(.*?)<!-- results-fields:end -->", readme, re.S).group(1)
    documented = [row.split("|")[1].strip(" `") for row in block.strip().splitlines()[2:]]
    r = run_mission(Scenario(n_sensors=30, area_width=200.0, area_height=200.0, target=(150.0, 150.0),
                             max_epochs=20, d_bar=5, seed=1))
    assert documented == list(r), "README's results.json table and run_mission's fields differ"


def test_auto_smoothing_is_reported_per_decision_and_only_when_asked_for():
    small = dict(n_sensors=60, area_width=250.0, area_height=250.0, target=(200.0, 180.0), max_epochs=200, d_bar=6,
                 seed=2)
    auto = run_mission(Scenario(**small, rbf_smoothing="auto"))
    assert auto["waypoints"], "the mission must decide for the check to mean something"
    chosen = auto["rbf_smoothing_chosen"]
    assert len(chosen) == len(auto["waypoints"]) and all(isinstance(v, float) and v >= 0 for v in chosen)
    assert auto["scenario"]["rbf_smoothing"] == "auto"
    assert "rbf_smoothing_chosen" not in run_mission(Scenario(**small, rbf_smoothing=0.0))
    assert Scenario().rbf_smoothing == "auto"  # the default


def test_the_runner_builds_the_swarm_from_the_scenario():
    from world_sim.mission.runner import swarm_of
    from world_sim.sim.setup import setup_mission

    setup = setup_mission(Scenario(n_sensors=30, robust=True, insiders=2, insider_mode="ramp", theta=0.1,
                                   targets=((100.0, 100.0), (200.0, 50.0)), gossip="unbiased", weighting="degree"))
    s, world = setup.scenario, setup.world
    swarm = swarm_of(s, world)
    assert (swarm.n_sensors, swarm.theta, swarm.d_bar, swarm.gossip, swarm.weighting, swarm.robust, swarm.channels,
            swarm.insider_mode, swarm.insider_belief) == (30, 0.1, s.d_bar, "unbiased", "degree", True, 2, "ramp",
                                                          s.insider_belief)
    assert swarm.insiders.tolist() == world.insider_ids.tolist() and len(swarm.insiders) == 2
