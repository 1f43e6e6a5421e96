"""The missions behind the figures: the navigator's planner injected and recorded, each mission run once."""

from numpy.testing import assert_allclose

from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import load_scenario
from swarmnav.figures.missions import PlanRecorder
from swarmnav.figures.missions import MissionCache

LIGHT = {"plan_iterations": "800", "max_epochs": "300"}


def test_plan_recorder_records_every_leg_and_patches_nothing():
    import robot_navigator.navigator as nav

    before = nav.plan_path
    s = load_scenario(None, LIGHT, seed=2)
    recorder = PlanRecorder()
    r = run_mission(s, keep_decisions=True, planner=recorder)
    calls = recorder.calls
    assert nav.plan_path is before
    assert len(calls) == len(r["_decisions"]) == len(r["waypoints"])
    for call, d in zip(calls, r["_decisions"]):
        assert_allclose(call.goal, d["decision"].waypoint)
        assert call.plan is d["decision"].plan
    # Recording changes nothing: the mission is the one run with the default planner.
    plain = run_mission(s)
    assert plain["trajectory"] == r["trajectory"] and plain["waypoints"] == r["waypoints"]


def test_mission_cache_runs_each_scenario_once():
    s = load_scenario(None, LIGHT, seed=2)
    cache = MissionCache()
    first = cache.get(s)
    spent = cache.wall_s
    assert spent > 0 and cache.get(s) is first and cache.wall_s == spent
    results, calls = first
    assert len(calls) == len(results["_decisions"])
