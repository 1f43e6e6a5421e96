"""The mission core: its events and actions, by property, without any I/O."""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from world_sim.mission.core import (AskNavigator, Decided, Deliver, EpochRecord, Finish, MissionCore,
                                    MissionStateError, NextEpoch, Phase)
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission

SMALL = Scenario(n_sensors=30, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=40,
                 d_bar=5, robot_range=100.0, seed=1)


def _core(scenario=SMALL, **kw):
    setup = setup_mission(scenario)
    return MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging,
                       d_bar_stats=setup.d_bar_stats, **kw)


def _straight(v=5.0, duration=3.0):
    return np.array([[v, 0.0, duration]])


def _drive(core, decide, beliefs=None):
    """Run the core to the end, answering each AskNavigator with ``decide(action)``; log every action."""
    n = core.scenario.n_sensors
    log = []
    pending = list(core.start(np.zeros(n) if beliefs is None else beliefs))
    while pending:
        a = pending.pop(0)
        log.append(a)
        if isinstance(a, AskNavigator):
            pending.extend(core.decided(**decide(a)))
        elif isinstance(a, NextEpoch):
            d = core.open_epoch()
            log.append(d)
            pending.extend(core.epoch_closed(np.full(n, 0.01 * d.epoch.index)))
    return log


def test_the_core_imports_no_ros():
    code = ("import sys, world_sim.mission.core, world_sim.mission.runner; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'std_msgs', 'geometry_msgs')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_start_at_the_target_finishes_without_an_epoch():
    core = _core(SMALL.replace(robot_start=(140.0, 140.0)))
    assert core.start(np.zeros(30)) == [Finish(success=True, reason="reached")]
    r = core.results(wall_s=0.5)
    assert r["epochs"] == 0 and r["success"] is True and r["wall_s"] == 0.5


def test_waiting_runs_one_epoch_per_decision_until_max_epochs():
    core = _core()
    log = _drive(core, lambda a: {"waypoint": None})
    asks = [a for a in log if isinstance(a, AskNavigator)]
    records = [a for a in log if isinstance(a, EpochRecord)]
    assert [a.epoch for a in asks] == list(range(40))
    waits = [a for a in log if isinstance(a, Decided)]
    assert [d.epoch for d in waits] == list(range(40)) and all(d.waypoint is None for d in waits)
    assert all(d.controls.shape == (0, 3) for d in waits)
    assert [r.epoch.index for r in records] == list(range(1, 41))
    assert all(isinstance(a, NextEpoch) and a.first for a in log if isinstance(a, NextEpoch))
    assert log[-1] == Finish(success=False, reason=f"max_epochs (40) reached at distance {core.distance():.1f}")
    r = core.results(wall_s=0.0)
    assert r["waiting_epochs"] == 40 and r["epochs"] == 40 and r["waypoints"] == []
    assert r["messages"] == 40 * 30


@settings(max_examples=25, deadline=None)
@given(st.lists(st.one_of(st.none(), st.floats(0.01, 9.0)), min_size=1, max_size=12))
def test_a_leg_lasts_the_epochs_its_duration_needs(durations):
    """A decision with controls of duration T runs max(1, ceil(T / epoch)) epochs; no waypoint runs one."""
    core = _core(SMALL.replace(max_epochs=10_000))  # v = 1: never near the target in these legs
    pending = core.start(np.zeros(30))
    for t in durations:
        ask = pending[-1]
        assert isinstance(ask, AskNavigator) and ask.epoch == core.epoch
        if t is None:
            pending = core.decided(waypoint=None)
        else:
            pending = core.decided(waypoint=[1.0, 1.0], waypoint_belief=0.1, controls=[[1.0, 0.1, t]])
        epochs = 0
        while isinstance(pending[-1], NextEpoch):
            assert pending[-1].first == (epochs == 0)
            core.open_epoch()
            epochs += 1
            pending = core.epoch_closed(np.zeros(30))
            assert isinstance(pending[0], EpochRecord) and pending[0].epoch.index == core.epoch
        expected = 1 if t is None else max(1, int(np.ceil(t / SMALL.epoch_duration - 1e-9)))
        assert epochs == expected
    assert core.interrupt() == [Finish(success=False, reason="interrupted")]
    assert core.interrupt() == []
    r = core.results(wall_s=0.0)
    assert r["epochs"] == core.epoch and r["waiting_epochs"] == sum(t is None for t in durations)
    assert len(r["waypoints"]) == sum(t is not None for t in durations)


def test_navigating_records_the_decision_and_the_driven_leg():
    core = _core()
    ask = core.start(np.zeros(30))[0]
    actions = core.decided(waypoint=[10.0, 10.0], waypoint_belief=0.25, plan_exact=True, controls=_straight())
    decided, nxt = actions
    assert nxt == NextEpoch(first=True)
    assert (decided.epoch, decided.pose, decided.waypoint_belief, decided.plan_exact) == (0, ask.pose, 0.25, True)
    np.testing.assert_array_equal(decided.waypoint, [10.0, 10.0])
    np.testing.assert_array_equal(decided.controls, _straight())
    assert core.robot_state == "navigating" and core.waypoint == [10.0, 10.0]
    out = core.out
    assert out["first_aware_epoch"] == ask.epoch == 0
    assert out["waypoint_beliefs"] == [0.25] and out["plan_exact"] == [True]
    poses = []
    for _ in range(3):
        core.open_epoch()
        rec, nxt = core.epoch_closed(np.zeros(30))
        poses.append(rec.robot_pose)
        assert rec.progress["state"] == "navigating" and rec.progress["waypoint_belief"] == 0.25
    assert isinstance(nxt, AskNavigator) and nxt.epoch == 3
    # Along the leg at each epoch's end, and the leg's end is where the robot stands.
    np.testing.assert_allclose([p[0] for p in poses], 1.0 + np.cos(SMALL.robot_yaw) * np.array([5.0, 10.0, 15.0]),
                               atol=1e-9)
    assert core.pose == pytest.approx(poses[-1])
    assert out["controls"] == [[5.0, 0.0, 3.0]]


def test_reaching_the_target_on_a_leg_finishes_there():
    s = SMALL.replace(robot_start=(100.0, 150.0), robot_yaw=0.0)
    core = _core(s)
    core.start(np.zeros(30))
    core.decided(waypoint=[50.0, 0.0], controls=[[10.0, 0.0, 10.0]])
    actions = []
    while not actions or not isinstance(actions[-1], Finish):
        core.open_epoch()
        actions = core.epoch_closed(np.zeros(30))
    assert actions[-1] == Finish(success=True, reason="reached")
    r = core.results(wall_s=0.0)
    assert r["final_distance"] <= s.epsilon + 1e-9 and r["epochs"] == 3  # 30 units at v = 10


def test_dead_sensors_stop_and_are_never_heard_again():
    core = _core()
    ask = core.start(np.zeros(30))[0]
    heard = set(ask.heard.ids.tolist())
    assert heard, "the scenario should put sensors in the robot's range"
    dead = sorted(heard)[:3]
    assert core.sensors_dead(dead, "test").tolist() == dead
    assert core.sensors_dead(dead, "again").tolist() == []
    assert not core.world.alive[dead].any()
    core.decided(waypoint=None)
    core.open_epoch()
    _, ask2 = core.epoch_closed(np.zeros(30))
    assert not set(ask2.heard.ids.tolist()) & set(dead)
    assert core.dead_log == [{"epoch": 0, "ids": dead, "reason": "test"}]
    with pytest.raises(ValueError, match=r"ids: sensor ids must be in \[0, 29\], got 0\.\.30"):
        core.sensors_dead([0, 30], "bad")


def test_events_out_of_turn_are_refused():
    core = _core()
    with pytest.raises(MissionStateError, match=r"decided: not expected while the mission is ready"):
        core.decided(waypoint=None)
    with pytest.raises(MissionStateError, match=r"open_epoch: not expected while the mission is ready"):
        core.open_epoch()
    with pytest.raises(MissionStateError, match=r"results: the mission is still ready"):
        core.results(wall_s=0.0)
    core.start(np.zeros(30))
    with pytest.raises(MissionStateError, match=r"epoch_closed: not expected while the mission is deciding"):
        core.epoch_closed(np.zeros(30))
    core.decided(waypoint=None)
    assert isinstance(core.open_epoch(), Deliver)
    with pytest.raises(ValueError, match=r"beliefs: expected shape \(30,\), got \(29,\)"):
        core.epoch_closed(np.zeros(29))


def test_bad_construction_names_the_argument():
    setup = setup_mission(SMALL)
    with pytest.raises(ValueError, match=r"scenario: d_bar must be resolved first"):
        MissionCore(scenario=SMALL.replace(d_bar=None), world=setup.world, ranging_rng=setup.streams.ranging)
    with pytest.raises(ValueError, match=r"world: expected a World built from this scenario"):
        MissionCore(scenario=SMALL.replace(n_sensors=31), world=setup.world, ranging_rng=setup.streams.ranging)
    setup.world.step_epoch()
    with pytest.raises(ValueError, match=r"world: expected a fresh World \(epoch 0\), got epoch 1"):
        MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging)


def test_implausible_counts_are_summed_or_left_to_the_driver():
    for count, expected in ((True, 6), (False, None)):
        core = _core(count_implausible=count)
        core.start(np.zeros(30))
        for _ in range(3):
            core.decided(waypoint=None)
            core.open_epoch()
            core.epoch_closed(np.zeros(30), rejected=2)
        assert core.out["implausible_rejected"] == expected


def test_the_trace_record_is_the_epoch_and_the_beliefs():
    core = _core()
    log = _drive(core, lambda a: {"waypoint": None})
    rec = next(a for a in log if isinstance(a, EpochRecord))
    f = rec.trace_fields()
    assert f["epoch"] == 1 and f["belief"] is rec.belief
    np.testing.assert_array_equal(f["positions"], rec.epoch.positions)
    assert f["neighbours"] == rec.epoch.neighbour_lists()


def _noisy_core(**keys):
    setup = setup_mission(SMALL.replace(**keys))
    return MissionCore(scenario=setup.scenario, world=setup.world, d_bar_stats=setup.d_bar_stats,
                       **setup.streams.core_streams())


def test_the_navigator_is_given_the_odometry_and_hears_from_the_true_pose():
    core = _noisy_core(actuation_noise=0.1, odometry_noise=0.2, tracking="closed_loop")
    asks = []

    def decide(a):
        asks.append((a, core.pose, core.odometry_pose, core.odometry_cov.copy(), core.world.positions.copy()))
        return {"waypoint": [a.pose[0] + 20, a.pose[1] + 20], "controls": np.array([[8.0, 0.2, 2.0], [8.0, 0.0, 2.0]])}

    _drive(core, decide, beliefs=np.full(30, 0.5))
    assert len(asks) > 3
    for a, true, odo, cov, positions in asks[1:]:
        assert a.pose == odo and a.pose != true
        np.testing.assert_array_equal(a.pose_cov, cov)
        assert a.pose_cov[0, 0] > 0
        off = positions[a.heard.ids] - np.asarray(true[:2])
        c, s = np.cos(true[2]), np.sin(true[2])
        np.testing.assert_allclose(a.heard.rel, np.column_stack([c * off[:, 0] + s * off[:, 1],
                                                                 -s * off[:, 0] + c * off[:, 1]]), atol=1e-9)
    r = core.results(wall_s=0.0)
    assert len(r["odometry"]) == len(r["trajectory"]) and r["odometry"][0] == r["trajectory"][0]
    assert r["odometry_error"]["final"] > 0 and r["tracking_error"]["max"] >= r["tracking_error"]["mean"] > 0
    assert r["collisions"] == {"entries": 0, "segments_inside": 0, "min_clearance": None}


def test_the_paper_robot_carries_no_odometry_fields():
    core = _core()
    log = _drive(core, lambda a: {"waypoint": [a.pose[0] + 5, a.pose[1] + 5], "controls": _straight()},
                 beliefs=np.full(30, 0.5))
    assert all(a.pose_cov is None for a in log if isinstance(a, AskNavigator))
    assert not {"odometry", "tracking_error", "odometry_error", "collisions"} & set(core.results(wall_s=0.0))


def test_a_noise_needs_its_stream():
    setup = setup_mission(SMALL.replace(odometry_noise=0.1))
    with pytest.raises(ValueError, match="^odometry_rng: needed when odometry_noise > 0$"):
        MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging)


def test_distance_to_target_is_measured_from_where_the_odometrys_waypoint_truly_lies():
    core = _noisy_core(actuation_noise=0.1, odometry_noise=0.2, tracking="closed_loop")
    seen = []

    def decide(a):
        wp = np.array([a.pose[0] + 20, a.pose[1] + 20])
        seen.append((wp, core.pose, core.odometry_pose))
        return {"waypoint": wp, "controls": np.array([[8.0, 0.2, 2.0], [8.0, 0.0, 2.0]])}

    _drive(core, decide, beliefs=np.full(30, 0.5))
    r = core.results(wall_s=0.0)
    target = np.asarray(core.target, dtype=float)
    assert len(seen) > 3 and len(r["distance_to_target"]) == len(seen)
    for (wp, true, odo), got, recorded in zip(seen, r["distance_to_target"], r["waypoints"]):
        np.testing.assert_allclose(recorded, wp)  # the waypoint stays as the navigator chose it
        # The same offset from the robot, seen from the true pose with the true heading.
        turn = true[2] - odo[2]
        rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
        truly = np.asarray(true[:2]) + rot @ (wp - np.asarray(odo[:2]))
        np.testing.assert_allclose(got, np.linalg.norm(truly - target), rtol=1e-12)
    assert any(abs(got - np.linalg.norm(wp - target)) > 1.0 for (wp, _, _), got in zip(seen, r["distance_to_target"]))


def test_interrupted_with_an_epoch_open_counts_only_the_closed_epochs():
    core = _core()
    n = SMALL.n_sensors
    pending = core.start(np.zeros(n))
    pending = core.decided(waypoint=[1.0, 1.0], waypoint_belief=0.1, controls=[[1.0, 0.1, 5.0]])
    closed = 0
    for _ in range(3):
        assert isinstance(pending[-1], NextEpoch)
        core.open_epoch()
        pending = core.epoch_closed(np.zeros(n))
        closed += isinstance(pending[0], EpochRecord)
    core.open_epoch()  # the fourth epoch opens, and the mission is interrupted before it closes
    assert core.interrupt() == [Finish(success=False, reason="interrupted")]
    assert core.results(wall_s=0.0)["epochs"] == closed == 3


@pytest.mark.parametrize("count", [True, False])
def test_from_setup_takes_the_setups_world_streams_and_d_bar_statistics(count):
    setup = setup_mission(SMALL.replace(d_bar=None, odometry_noise=0.1, actuation_noise=0.1))
    core = MissionCore.from_setup(setup, count_implausible=count)
    assert core.scenario is setup.scenario and core.world is setup.world and core.scenario.d_bar is not None
    _drive(core, lambda a: {"waypoint": [a.pose[0] + 5, a.pose[1] + 5], "controls": _straight()},
           beliefs=np.full(30, 0.5))
    r = core.results(wall_s=0.0)
    assert r["d_bar_estimate"] == setup.d_bar_stats and r["d_bar_estimate"]["estimated"] is True
    assert r["implausible_rejected"] == (0 if count else None)
    assert r["odometry_error"]["final"] > 0  # the odometry stream came along


def test_from_setup_refuses_a_setup_already_stepped():
    setup = setup_mission(SMALL)
    setup.world.step_epoch()
    with pytest.raises(ValueError, match="^world: expected a fresh World"):
        MissionCore.from_setup(setup)


def test_the_phase_follows_the_events_and_names_itself_in_the_errors():
    core = _core()
    assert core.phase is Phase.READY
    phases = []
    pending = list(core.start(np.full(30, 0.5)))
    phases.append(core.phase)
    while pending:
        a = pending.pop(0)
        if isinstance(a, AskNavigator):
            assert core.phase is Phase.DECIDING
            pending.extend(core.decided(waypoint=[a.pose[0] + 5, a.pose[1] + 5], controls=_straight()))
        elif isinstance(a, NextEpoch):
            assert core.phase is Phase.ADVANCING
            core.open_epoch()
            assert core.phase is Phase.OPEN
            pending.extend(core.epoch_closed(np.full(30, 0.5)))
        phases.append(core.phase)
    assert core.phase is Phase.DONE and core.finished
    assert set(phases) == {Phase.DECIDING, Phase.ADVANCING, Phase.DONE}
    with pytest.raises(MissionStateError, match="^open_epoch: not expected while the mission is done$"):
        core.open_epoch()
    fresh = _core()
    with pytest.raises(MissionStateError, match="^results: the mission is still ready$"):
        fresh.results(wall_s=0.0)
