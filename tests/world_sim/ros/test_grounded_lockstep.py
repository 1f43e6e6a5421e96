"""The robust option's grounded claims (free of the rate bound) in a lockstep launch: every sensor node frees
the same claims as ``InProcessSwarm``, so the launch is ``run_mission``'s mission, drops included."""

import numpy as np
import pytest

from tests.ros_support import fresh_domain_id
from world_sim.mission.results import read_trace
from world_sim.mission.runner import run_mission
from world_sim.ros.launcher import LaunchOptions, launch
from world_sim.sim.scenario import Scenario

pytestmark = pytest.mark.ros

SCENARIO = Scenario(n_sensors=40, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=60,
                    plan_iterations=500, d_bar=6, robot_range=100.0, seed=3, robust=True, insiders=2,
                    insider_mode="collude")


def test_grounded_claims_under_robust_lockstep_launch_equal_run_mission(tmp_path, monkeypatch):
    import sensor_agent.trust as trust

    ref = run_mission(SCENARIO, trace_path=str(tmp_path / "ref.jsonl"))
    with monkeypatch.context() as m:  # grounding acts here: with nothing grounded the rate bound drops more
        m.setattr(trust, "grounded_claims", lambda heard, rows, own, **kw: np.zeros(np.shape(heard), dtype=bool))
        strict = run_mission(SCENARIO)
    assert strict["implausible_rejected"] > ref["implausible_rejected"] > 0, "the comparison must mean something"
    got = launch(SCENARIO, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "messages",
                "deliveries", "implausible_rejected"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
