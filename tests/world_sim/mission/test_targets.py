"""Several and moving targets: the book of visits, the shortest tour, and the core's rules with them."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from world_sim.mission.core import AskNavigator, EpochRecord, MissionCore, NextEpoch
from world_sim.mission.runner import run_mission
from world_sim.mission.summary import path_metrics
from world_sim.mission.targets import MAX_TOUR_TARGETS, TargetBook, shortest_tour
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission

THREE = ((150.0, 150.0), (40.0, 170.0), (170.0, 40.0))
SMALL = Scenario(n_sensors=40, area_width=200.0, area_height=200.0, targets=THREE, max_epochs=200, d_bar=5,
                 robot_range=100.0, seed=3)

points = st.tuples(st.floats(0, 500), st.floats(0, 500))


# ---------------------------------------------------------------------------- shortest_tour
@given(start=points, targets=st.lists(points, min_size=1, max_size=5), eps=st.floats(0, 30))
@settings(max_examples=60, deadline=None)
def test_the_shortest_tour_is_no_longer_than_any_order_and_ignores_the_order_given(start, targets, eps):
    tour = shortest_tour(start, targets, epsilon=eps)
    pts = np.asarray(targets)
    rng = np.random.default_rng(len(targets))
    for _ in range(5):
        order = rng.permutation(len(targets))
        path = np.vstack([start, pts[order]])
        assert tour <= max(np.linalg.norm(np.diff(path, axis=0), axis=1).sum() - eps, 0.0) + 1e-9
        assert_allclose(shortest_tour(start, pts[order], epsilon=eps), tour, rtol=1e-12, atol=1e-9)
    # Never shorter than the farthest target's straight line (less its ε circle).
    far = max(np.hypot(*(np.asarray(p) - np.asarray(start))) for p in targets)
    assert tour >= far - eps - 1e-9


@given(start=points, target=points, eps=st.floats(0, 30))
@settings(max_examples=30, deadline=None)
def test_one_target_s_tour_is_the_straight_line(start, target, eps):
    straight = path_metrics([start], robot_start=start, target=target, epsilon=eps)["straight_line"]
    assert_allclose(shortest_tour(start, [target], epsilon=eps), straight, atol=1e-9)


def test_the_tour_is_brute_force_over_every_order_up_to_its_limit():
    rng = np.random.default_rng(4)
    pts = rng.uniform(0, 100, size=(4, 2))
    best = min(np.linalg.norm(np.diff(np.vstack([[0, 0], pts[list(p)]]), axis=0), axis=1).sum()
               for p in itertools.permutations(range(4)))
    assert_allclose(shortest_tour((0, 0), pts, epsilon=5.0), best - 5.0)
    assert shortest_tour((0, 0), rng.uniform(0, 9, size=(MAX_TOUR_TARGETS + 1, 2)), epsilon=1.0) is None
    with pytest.raises(ValueError, match="targets: expected at least one target"):
        shortest_tour((0, 0), np.empty((0, 2)), epsilon=1.0)


# ---------------------------------------------------------------------------- TargetBook
def test_a_target_is_visited_once():
    book = TargetBook([(1, 1), (2, 2)])
    assert book.unvisited == (0, 1) and not book.done
    book.visit(1, epoch=7, path_length=12.5, position=(2, 2))
    assert book.unvisited == (0,)
    with pytest.raises(ValueError, match=r"target: 1 was visited already \(epoch 7\)"):
        book.visit(1, epoch=8, path_length=13.0, position=(2, 2))
    with pytest.raises(ValueError, match=r"target: must be in \[0, 1\], got 2"):
        book.visit(2, epoch=8, path_length=13.0, position=(2, 2))
    book.visit(0, epoch=9, path_length=20.0, position=(1, 1))
    assert book.done
    assert [e["visited_epoch"] for e in book.entries()] == [9, 7]


# ---------------------------------------------------------------------------- the core with targets
def _drive_core(scenario, decide):
    """Run a core to the end; ``decide(ask) -> decided kwargs``; return (core, the AskNavigator actions)."""
    setup = setup_mission(scenario)
    core = MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging)
    shape = (scenario.n_sensors, scenario.channels) if scenario.channels > 1 else (scenario.n_sensors,)
    asks, pending = [], list(core.start(np.zeros(shape)))
    while pending:
        a = pending.pop(0)
        if isinstance(a, AskNavigator):
            asks.append((a, core.book.unvisited))
            pending.extend(core.decided(**decide(a, core)))
        elif isinstance(a, NextEpoch):
            core.open_epoch()
            pending.extend(core.epoch_closed(np.zeros(shape)))
    return core, asks


def _straight_to(goal_of):
    """A navigator that cheats (it is the test's): drives straight at the goal it is handed."""
    def decide(a, core):
        x, y, yaw = a.pose
        gx, gy = goal_of(a, core)
        heading = np.arctan2(gy - y, gx - x)
        turn = (heading - yaw + np.pi) % (2 * np.pi) - np.pi
        dist = np.hypot(gx - x, gy - y)
        return {"waypoint": (gx, gy), "waypoint_belief": 0.5, "plan_exact": True,
                "controls": [[1e-9, turn / 1.0, 1.0], [5.0, 0.0, dist / 5.0]]}
    return decide


def test_the_core_tells_which_channels_remain_and_ends_when_all_are_visited():
    def nearest_unvisited(a, core):
        where = core.world.target_positions(core.world.epoch)
        return min((where[k] for k in a.unvisited), key=lambda p: np.hypot(*(p - a.pose[:2])))

    core, asks = _drive_core(SMALL, _straight_to(nearest_unvisited))
    r = core.results(wall_s=0.0)
    assert r["success"] and r["reason"] == "reached" and r["targets_visited"] == 3
    # Each decision point offers exactly the unvisited channels, and they only shrink.
    offered = [a.unvisited for a, _ in asks]
    assert all(u == book for (a, book), u in zip(asks, offered))
    assert all(set(b) <= set(a) for a, b in zip(offered, offered[1:]))
    assert len(offered[0]) == 3 and len(offered[-1]) == 1
    # The targets' entries agree with the trajectory: the last visit is the mission's path and epochs.
    entries = sorted(r["targets"], key=lambda e: e["visited_epoch"])
    assert [e["visited_epoch"] for e in entries] == sorted(e["visited_epoch"] for e in entries)
    assert np.all(np.diff([e["path_length"] for e in entries]) > 0)
    assert_allclose(entries[-1]["path_length"], r["path_length"])
    assert entries[-1]["visited_epoch"] == r["epochs"]
    for e in r["targets"]:
        assert np.hypot(*(np.asarray(e["visited_at"]) - e["start"])) == 0.0  # standing still
    assert_allclose(r["straight_line"], shortest_tour(SMALL.robot_start, THREE, epsilon=SMALL.epsilon))
    assert_allclose(r["path_ratio"], r["path_length"] / r["straight_line"])


def test_a_visited_target_is_never_offered_again():
    # Always aim at target 0 first; the straight line from the corner to (150, 150) crosses nothing else,
    # then the others are offered one by one.
    def lowest(a, core):
        return core.world.target_positions(core.world.epoch)[min(a.unvisited)]

    core, asks = _drive_core(SMALL, _straight_to(lowest))
    r = core.results(wall_s=0.0)
    assert r["success"]
    order = [min(a.unvisited) for a, _ in asks]
    assert order == sorted(set(order)) == [0, 1, 2]


def test_passing_another_target_on_the_way_visits_it_and_ends_the_leg_there():
    s = SMALL.replace(targets=((150.0, 150.0), (80.0, 80.0)))

    def farther(a, core):  # target 0 while it is unvisited
        return core.world.target_positions(core.world.epoch)[min(a.unvisited)]

    core, asks = _drive_core(s, _straight_to(farther))
    r = core.results(wall_s=0.0)
    assert r["success"]
    # The first leg aimed at target 0 (the farther) and stopped within ε of target 1 on the way.
    assert asks[0][0].unvisited == (0, 1) and asks[1][0].unvisited == (0,)
    first = r["targets"][1]
    stop = np.asarray(r["trajectory"])[:, :2]
    lengths = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(stop, axis=0).T))])
    at = stop[np.argmin(np.abs(lengths - first["path_length"]))]
    assert_allclose(np.hypot(*(at - (80.0, 80.0))), s.epsilon, atol=0.6)  # the first sample inside ε


def test_running_out_of_epochs_says_how_many_targets_were_visited():
    core, _ = _drive_core(SMALL.replace(max_epochs=12), lambda a, c: {"waypoint": None})
    r = core.results(wall_s=0.0)
    assert not r["success"] and r["reason"].endswith("(0 of 3 targets visited)")
    assert r["targets_visited"] == 0 and all(e["visited_epoch"] is None for e in r["targets"])


def test_beliefs_of_k_channels_are_k_columns():
    setup = setup_mission(SMALL)
    core = MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging)
    with pytest.raises(ValueError, match=r"beliefs: expected shape \(40, 3\), got \(40,\)"):
        core.start(np.zeros(40))


def test_a_start_on_a_target_visits_it_at_epoch_zero():
    s = SMALL.replace(robot_start=(45.0, 165.0))
    setup = setup_mission(s)
    core = MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging)
    [ask] = core.start(np.zeros((40, 3)))
    assert ask.unvisited == (0, 2)
    assert core.book.visited_epoch == [None, 0, None]


# ---------------------------------------------------------------------------- whole missions
def test_a_mission_with_three_targets_visits_every_one_and_the_navigator_never_learns_where():
    r = run_mission(Scenario(targets=((400.0, 200.0), (100.0, 400.0), (300.0, 450.0)), seed=1))
    assert r["success"], r["reason"]
    visits = [e["visited_epoch"] for e in r["targets"]]
    assert all(v is not None for v in visits) and max(visits) == r["epochs"]
    assert r["path_ratio"] >= 1.0  # no path beats the tour of a robot that knew the targets


def test_moving_targets_are_traced_and_reached_where_they_are(tmp_path):
    from world_sim.mission.results import read_trace

    s = Scenario(targets=((400.0, 200.0), (100.0, 400.0)), target_speed=2.0, seed=2)
    r = run_mission(s, trace_path=tmp_path / "t.jsonl")
    _, lines = read_trace(tmp_path / "t.jsonl")
    assert all(np.asarray(line["targets"]).shape == (2, 2) for line in lines)
    assert r["success"], r["reason"]
    traj = np.asarray(r["trajectory"])[:, :2]
    for k, e in enumerate(r["targets"]):
        where = np.asarray(lines[e["visited_epoch"] - 1]["targets"][k])
        assert_allclose(e["visited_at"], where, atol=1e-6)  # the trace rounds to 6 decimals
        assert np.min(np.hypot(*(traj - where).T)) <= s.epsilon  # came within ε of where it was then
        assert np.hypot(*(where - e["start"])) > 0  # and it had moved
    # A static mission's trace carries no targets.
    run_mission(Scenario(targets=((400.0, 200.0), (100.0, 400.0)), seed=2, max_epochs=3),
                trace_path=tmp_path / "s.jsonl")
    assert all("targets" not in line for line in read_trace(tmp_path / "s.jsonl")[1])


def test_epoch_records_of_k_channels_carry_k_columns():
    setup = setup_mission(SMALL.replace(max_epochs=2))
    core = MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging)
    core.start(np.zeros((40, 3)))
    core.decided(waypoint=None)
    core.open_epoch()
    record = core.epoch_closed(np.full((40, 3), 0.25))[0]
    assert isinstance(record, EpochRecord) and record.belief.shape == (40, 3)
    assert "targets" not in record.trace_fields()


@pytest.mark.parametrize("seed", [0, 1])
def test_one_target_given_as_targets_is_the_paper_s_mission(seed):
    paper = run_mission(Scenario(seed=seed))
    one = run_mission(Scenario(seed=seed, targets=((400.0, 200.0),)))
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory",
                "controls", "messages", "deliveries", "path_length", "straight_line", "path_ratio", "final_distance"):
        assert one[key] == paper[key], key
    assert one["targets"][0]["visited_epoch"] == paper["epochs"]
    assert one["targets"][0]["path_length"] == paper["path_length"]
