"""``launch --lockstep`` equals ``swarmnav run``: results, on-disk results.json and trace, key by key of the
scenario (real multi-process ROS systems; the launch's process life: test_launcher)."""

import numpy as np
import pytest

from tests.ros_support import QUICK, assert_same_mission, launch_beside_run
from world_sim.mission.results import read_trace
from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission

pytestmark = pytest.mark.ros

MISSION = ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "controls", "messages",
           "deliveries")


def _insider_claims(s: Scenario, tmp_path) -> np.ndarray:
    """The insiders' claims of the reference trace, shape (epochs, insiders[, K])."""
    liars = setup_mission(s).world.insider_ids
    return np.array([np.asarray(line["belief"])[liars] for line in read_trace(tmp_path / "ref.jsonl")[1]])


def test_lockstep_launch_equals_run_mission_at_150_sensors(tmp_path):
    """At the defaults: rbf_smoothing auto, the detection inside the rx, the timeouts that scale."""
    ref, got = launch_beside_run(Scenario(n_sensors=150, max_epochs=60, seed=0), tmp_path)
    assert ref["waypoints"], "the scenario must reach a decision for the comparison to mean something"
    assert ref["scenario"]["rbf_smoothing"] == "auto" and len(ref["rbf_smoothing_chosen"]) == len(ref["waypoints"])
    assert_same_mission(ref, got, tmp_path, MISSION + ("distance_to_target", "first_aware_epoch", "path_length",
                                                       "d_bar", "rbf_smoothing_chosen", "scenario"))
    assert got["launch"]["processes"] == 2 and got["launch"]["failures"] == []
    assert got["launch"]["detect_in_rx"] is True
    t = got["transport"]
    assert t["dead_after_auto"] is True and t["dead_after"] == 10.0 and t["dead_total"] == 0  # N = 150: the floor
    assert [w["sensors"] for w in got["launch"]["workers"]] == ["0-74", "75-149"]
    # With authentication on (the default): every message signed, verified, none rejected.
    sec = got["security"]
    assert sec["auth"] and sec["key"]["source"] == "generated" and sec["sensors"]["reported_by"] == "2 of 2 workers"
    assert sec["sensors"]["accepted"] == 150 * got["epochs"]  # one rx per sensor and epoch, the detection in it
    assert sec["sensors"]["strict_path"] == sec["world"]["strict_path"] == 0  # all canonical: the fast path
    assert sum(v for k, v in sec["total"].items() if k.startswith("rejected_")) == 0


def test_lockstep_launch_with_closed_loop_tracking_equals_run_mission(tmp_path):
    s = Scenario(n_sensors=150, max_epochs=60, seed=0, actuation_noise=0.1, odometry_noise=0.1,
                 tracking="closed_loop", obstacles=((200.0, 130.0, 35.0), (120.0, 60.0, 20.0)))
    ref, got = launch_beside_run(s, tmp_path)
    assert ref["waypoints"] and ref["odometry_error"]["max"] > 0
    assert_same_mission(ref, got, tmp_path, MISSION + ("odometry", "tracking_error", "odometry_error", "collisions",
                                                       "path_length", "scenario"))


def test_lockstep_launch_with_the_tangent_escape_equals_run_mission(tmp_path):
    """Every key of closed-loop motion on, ``escape_turn: tangent`` and ``margin_sigmas`` included, on a
    mission where escapes happen (the same seed with the escape that points away, or the 3 sigma margin,
    drives another path)."""
    s = QUICK.replace(obstacles=((80.0, 80.0, 20.0), (150.0, 125.0, 8.0), (60.0, 140.0, 15.0)),
                      obstacles_block_radio=True, actuation_noise=0.15, odometry_noise=0.15, tracking="closed_loop",
                      escape_turn="tangent", margin_sigmas=2.5, rbf_smoothing="auto", seed=3)
    ref, got = launch_beside_run(s, tmp_path)
    away = run_mission(s.replace(escape_turn="away"))
    three = run_mission(s.replace(margin_sigmas=3.0))
    assert ref["success"] and ref["trajectory"] != away["trajectory"], "the key must bite"
    assert ref["trajectory"] != three["trajectory"], "margin_sigmas must bite"
    assert_same_mission(ref, got, tmp_path, MISSION + ("odometry", "tracking_error", "odometry_error", "collisions",
                                                       "shadows", "rbf_smoothing_chosen", "scenario"))


def test_lockstep_launch_with_the_landmark_sensor_equals_run_mission(tmp_path):
    """``landmark_range`` on (the robot corrects its odometry with the discs it sees) under closed-loop
    motion: the sensor's own stream gives launch the draws run makes."""
    s = QUICK.replace(obstacles=((80.0, 80.0, 20.0), (150.0, 125.0, 8.0), (60.0, 140.0, 15.0)),
                      actuation_noise=0.2, odometry_noise=0.2, tracking="closed_loop", landmark_range=60.0,
                      landmark_noise=2.0, rbf_smoothing="auto", seed=3)
    ref, got = launch_beside_run(s, tmp_path)
    blind = run_mission(s.replace(landmark_range=0.0))
    assert ref["trajectory"] != blind["trajectory"], "landmark_range must bite"
    assert_same_mission(ref, got, tmp_path, MISSION + ("odometry", "tracking_error", "odometry_error", "collisions",
                                                       "rbf_smoothing_chosen", "scenario"))


def test_robust_lockstep_launch_reports_the_implausible_rejections_of_run_mission(tmp_path):
    """With ``robust`` each sensor drops the claims its neighbourhood cannot explain; the launcher sums the
    sensors' counts into results.json exactly as ``run_mission`` counts the links ``plausible_links`` drops,
    insiders' own counts included (an insider's belief is its claim, as in ``run_mission``)."""
    ref, got = launch_beside_run(QUICK.replace(robust=True, insiders=2, max_epochs=30), tmp_path)
    assert ref["implausible_rejected"] > 0 and ref["waypoints"], "the comparison must mean something"
    assert_same_mission(ref, got, tmp_path, MISSION + ("implausible_rejected",))
    assert got["security"]["sensors"]["implausible_rejected"] == ref["implausible_rejected"]
    assert got["security"]["sensors"]["reported_by"] == "2 of 2 workers"


def test_lockstep_launch_with_auto_smoothing_equals_run_mission(tmp_path):
    """rbf_smoothing auto: the navigator node chooses at each decision as the in-process navigator does, and
    the choice reaches results.json through cmd/1."""
    ref, got = launch_beside_run(QUICK.replace(rbf_smoothing="auto"), tmp_path)
    assert ref["waypoints"] and len(ref["rbf_smoothing_chosen"]) == len(ref["waypoints"]), "must decide"
    assert_same_mission(ref, got, tmp_path, MISSION + ("rbf_smoothing_chosen",))


def test_shadows_lockstep_launch_equals_run_mission(tmp_path):
    """``obstacles_block_radio``: the world node delivers rx, detect and the robot's neighbours from the same
    World and MissionCore as ``run_mission``, so links, detections and ranging are shadowed alike."""
    s = QUICK.replace(obstacles=((80.0, 80.0, 20.0), (150.0, 125.0, 8.0), (125.0, 155.0, 8.0), (60.0, 140.0, 15.0)),
                      obstacles_block_radio=True)
    ref, got = launch_beside_run(s, tmp_path)
    shadows = ref["shadows"]
    assert shadows["blocked_pairs"] > 0 and shadows["blocked_detections"] > 0 and ref["success"], \
        "the shadows must bite for the comparison to mean something"
    assert_same_mission(ref, got, tmp_path, MISSION + ("first_aware_epoch", "d_bar", "shadows"))


def test_lockstep_launch_equals_run_mission_with_three_moving_targets(tmp_path):
    """Several targets through every message (K beliefs per tx, rx item, detect and heard sensor, the
    unvisited channels to the navigator, its channel back), moving, with robust sensors and an insider."""
    s = Scenario(n_sensors=60, area_width=250.0, area_height=250.0, robot_range=120.0, max_epochs=300, seed=0,
                 targets=((200.0, 100.0), (60.0, 200.0), (200.0, 220.0)), target_speed=2.0, robust=True,
                 insiders=1, packet_loss=0.1, plan_iterations=1000)
    ref, got = launch_beside_run(s, tmp_path)
    assert ref["success"] and ref["targets_visited"] == 3, "the comparison must cover every target"
    assert_same_mission(ref, got, tmp_path, MISSION + ("distance_to_target", "implausible_rejected", "targets",
                                                       "shortest_tour", "path_ratio"))
    sec = got["security"]
    assert sec["sensors"]["strict_path"] == sec["world"]["strict_path"] == 0  # K beliefs stay on the fast path
    assert sum(v for k, v in sec["total"].items() if k.startswith("rejected_")) == 0


def test_lockstep_launch_equals_run_mission_with_three_targets_keeping_their_heading(tmp_path):
    """``target_motion: heading`` (vehicles bouncing off the edges): the world node draws the same headings
    from the targets' stream and drives them the same way, so the visits and the mission are ``run``'s."""
    s = Scenario(n_sensors=60, area_width=250.0, area_height=250.0, robot_range=120.0, max_epochs=300, seed=1,
                 targets=((200.0, 100.0), (60.0, 200.0), (200.0, 220.0)), target_speed=5.0, target_motion="heading",
                 robust=True, insiders=1, packet_loss=0.1, plan_iterations=1000)
    ref, got = launch_beside_run(s, tmp_path)
    assert ref["success"] and ref["targets_visited"] == 3, "the comparison must cover every target"
    assert_same_mission(ref, got, tmp_path, MISSION + ("distance_to_target", "implausible_rejected", "targets",
                                                       "shortest_tour", "path_ratio", "scenario"))


def test_lockstep_launch_equals_run_mission_with_every_key_of_the_world_in_the_way(tmp_path):
    """The motion and shadow keys at once: discs that block radio and sensing, noisy motion tracked in closed loop from
    odometry, and the smoothing chosen by leave-one-out at each decision."""
    s = QUICK.replace(obstacles=((80.0, 80.0, 20.0), (150.0, 125.0, 8.0), (60.0, 140.0, 15.0)),
                      obstacles_block_radio=True, actuation_noise=0.1, odometry_noise=0.1, tracking="closed_loop",
                      rbf_smoothing="auto")
    ref, got = launch_beside_run(s, tmp_path)
    assert ref["waypoints"] and ref["shadows"]["blocked_pairs"] > 0 and ref["odometry_error"]["max"] > 0
    assert len(ref["rbf_smoothing_chosen"]) == len(ref["waypoints"]), "every key must bite"
    assert_same_mission(ref, got, tmp_path, MISSION + ("odometry", "tracking_error", "odometry_error", "collisions",
                                                       "shadows", "rbf_smoothing_chosen", "first_aware_epoch",
                                                       "scenario"))


def test_ramping_insiders_under_the_strengthened_robust_lockstep_launch_equals_run_mission(tmp_path):
    """``insider_mode=ramp`` with ``robust``: the insider nodes compute their claims with the same
    ``insider_claim`` from their rx as ``InProcessSwarm`` does from the links, and every sensor node the
    same second-source and rate rules, so the launch is ``run_mission``'s mission, drops included."""
    s = QUICK.replace(robust=True, insiders=3, insider_mode="ramp", max_epochs=40)
    ref, got = launch_beside_run(s, tmp_path)
    claims = _insider_claims(s, tmp_path)
    # The insiders' claims move (not a constant claim), and the rules drop some of what the sensors hear.
    assert np.unique(claims).size > 10 and 0 < claims.max() < s.insider_belief, "must mean something"
    assert ref["implausible_rejected"] > 0 and ref["waypoints"], "the comparison must mean something"
    assert_same_mission(ref, got, tmp_path, MISSION + ("implausible_rejected",))


def test_sparse_listeners_under_robust_lockstep_launch_equal_run_mission(tmp_path, monkeypatch):
    """A sparse swarm (about 1.5 neighbours heard per sensor) with ramping insiders and ``robust``: each sensor
    node counts what it hears and exempts itself from the second-source rule as ``InProcessSwarm`` does."""
    import sensor_agent.trust as trust

    s = Scenario(n_sensors=24, area_width=300.0, area_height=300.0, target=(230.0, 230.0), max_epochs=60,
                 plan_iterations=500, d_bar=6, robot_range=120.0, seed=1, robust=True, insiders=2,
                 insider_mode="ramp", trust="second_source")
    ref, got = launch_beside_run(s, tmp_path)
    with monkeypatch.context() as m:  # the exemption acts here: without it the sensors drop other claims
        m.setattr(trust, "SPARSE_HEARING", 0.0)
        strict = run_mission(s)
    assert strict["implausible_rejected"] != ref["implausible_rejected"], "the comparison must mean something"
    assert_same_mission(ref, got, tmp_path, MISSION + ("implausible_rejected",))


def test_ramping_insiders_on_two_targets_lockstep_launch_equals_run_mission(tmp_path):
    """K = 2 with ``insider_mode=ramp`` and ``robust``: each insider node claims per channel from that
    channel's rx, and every sensor node applies the second-source and rate rules per channel, as
    ``InProcessSwarm`` does column by column."""
    s = Scenario(n_sensors=50, area_width=220.0, area_height=220.0, robot_range=110.0, max_epochs=200, seed=0,
                 targets=((170.0, 90.0), (60.0, 170.0)), robust=True, insiders=2, insider_mode="ramp",
                 plan_iterations=800, d_bar=6)
    ref, got = launch_beside_run(s, tmp_path)
    claims = _insider_claims(s, tmp_path)
    # Claims that ramp, and differ between the channels (one claim per target, not one for all).
    assert claims.shape[2] == 2 and np.unique(claims).size > 10 and 0 < claims.max() < s.insider_belief
    assert (claims[:, :, 0] != claims[:, :, 1]).any(), "the channels' claims must differ"
    assert ref["implausible_rejected"] > 0 and ref["targets_visited"] == 2, "the comparison must mean something"
    assert_same_mission(ref, got, tmp_path, MISSION + ("implausible_rejected", "targets"))


def test_grounded_claims_under_robust_lockstep_launch_equal_run_mission(tmp_path, monkeypatch):
    """The robust option's grounded claims (free of the rate bound): every sensor node frees the same claims as
    ``InProcessSwarm``, so the launch is ``run_mission``'s mission, drops included."""
    import sensor_agent.trust as trust

    s = QUICK.replace(max_epochs=60, robust=True, insiders=2, insider_mode="collude", trust="second_source")
    ref, got = launch_beside_run(s, tmp_path)
    with monkeypatch.context() as m:  # grounding acts here: with nothing grounded the rate bound drops more
        m.setattr(trust, "grounded_claims", lambda heard, rows, own, **kw: np.zeros(np.shape(heard), dtype=bool))
        strict = run_mission(s)
    assert strict["implausible_rejected"] > ref["implausible_rejected"] > 0, "the comparison must mean something"
    assert_same_mission(ref, got, tmp_path, MISSION + ("implausible_rejected",))


def test_the_heard_trust_rule_lockstep_launch_equals_run_mission(tmp_path):
    """``trust=heard`` in the sparse swarm with ramping insiders: every sensor node keeps the longer detection memory
    and frees its claims from the rate bound as a sparse listener, as ``InProcessSwarm`` does."""
    s = Scenario(n_sensors=24, area_width=300.0, area_height=300.0, target=(230.0, 230.0), max_epochs=60,
                 plan_iterations=500, d_bar=6, robot_range=120.0, seed=2, robust=True, insiders=2,
                 insider_mode="ramp", trust="heard")
    ref, got = launch_beside_run(s, tmp_path)
    other = run_mission(s.replace(trust="second_source"))
    assert other["implausible_rejected"] != ref["implausible_rejected"], "the comparison must mean something"
    assert ref["scenario"]["trust"] == "heard"
    assert_same_mission(ref, got, tmp_path, MISSION + ("implausible_rejected", "scenario"))


def test_the_capped_trust_rule_lockstep_launch_equals_run_mission(tmp_path):
    """``trust=capped`` with ramping insiders: every sensor node hears a claim with no second source as the cap,
    as ``InProcessSwarm`` does, so the launch is ``run_mission``'s mission, the capped claims counted alike."""
    s = Scenario(n_sensors=24, area_width=300.0, area_height=300.0, target=(230.0, 230.0), max_epochs=60,
                 plan_iterations=500, d_bar=6, robot_range=120.0, seed=2, robust=True, insiders=2,
                 insider_mode="ramp", trust="capped")
    ref, got = launch_beside_run(s, tmp_path)
    other = run_mission(s.replace(trust="second_source"))
    assert ref["implausible_rejected"] > 0, "the comparison must mean something"
    assert (other["trajectory"] != ref["trajectory"]
            or other["implausible_rejected"] != ref["implausible_rejected"]), "the rule must change the mission"
    assert s.trust == "capped" == Scenario().trust  # the default: a results file names it only when it is another
    assert_same_mission(ref, got, tmp_path, MISSION + ("implausible_rejected", "scenario"))


def test_dead_ends_under_robust_lockstep_launch_equal_run_mission(tmp_path):
    """Colluding insiders on two targets, ``dead_end_decisions`` low enough to act: the navigator node keeps the
    same dead ends as ``run_mission``'s navigator, so the launch is the same mission, and here the dead ends are
    what lets it arrive."""
    s = Scenario(n_sensors=50, area_width=220.0, area_height=220.0, robot_range=110.0, max_epochs=150, seed=5,
                 targets=((170.0, 90.0), (60.0, 170.0)), robust=True, insiders=3, insider_mode="collude",
                 plan_iterations=800, d_bar=6, dead_end_decisions=4)
    ref, got = launch_beside_run(s, tmp_path)
    without = run_mission(s.replace(dead_end_decisions=0))
    assert ref["success"] and not without["success"], "the dead ends must change the mission"
    assert_same_mission(ref, got, tmp_path, MISSION + ("implausible_rejected", "scenario"))


@pytest.mark.parametrize("detect_in_rx", [True, False])
def test_lockstep_launch_through_radio_relays_equals_run_mission(tmp_path, detect_in_rx):
    """Three relays hold the sensors' topics for the world (one of them a share of 50 of 150): the same
    mission, every message signed end to end and verified by its receiver."""
    ref, got = launch_beside_run(Scenario(n_sensors=150, max_epochs=60, seed=0), tmp_path, relays=3,
                                 detect_in_rx=detect_in_rx)
    assert ref["waypoints"]
    assert_same_mission(ref, got, tmp_path, MISSION + ("distance_to_target", "path_length", "scenario"))
    assert got["launch"]["relays"] == 3 and got["launch"]["failures"] == []
    sec = got["security"]
    per_epoch = 1 if detect_in_rx else 2  # an rx, and a detect when the detection is not inside the rx
    assert sec["sensors"]["accepted"] == per_epoch * 150 * got["epochs"]
    assert sec["world"]["accepted"] >= 150 * got["epochs"]  # every tx, through a relay, verified by the world
    assert sum(v for k, v in sec["total"].items() if k.startswith("rejected_")) == 0
