"""Shadows: the segment-disc geometry, the walk's reflection at the discs, and what the world does with them."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from world_sim.sim.ranging import hear_sensors
from world_sim.sim.scenario import Scenario, ScenarioError, load_scenario
from world_sim.sim.shadows import (NO_DISCS, as_discs, inside_discs, place_outside, reflect_off_discs,
                                   segments_blocked)
from world_sim.sim.world import World, blocked_links, estimate_d_bar, random_walk_step

disc = st.tuples(st.floats(0, 500), st.floats(0, 500), st.floats(3, 60))
discs_st = st.lists(disc, min_size=1, max_size=6).map(np.array)


def dense_min_gap(a, b, discs, samples=2001):
    """min over discs and over points sampled along each segment of |p - c| - r, shape (M,)."""
    t = np.linspace(0.0, 1.0, samples)[None, :, None]
    p = a[:, None, :] + t * (b - a)[:, None, :]                       # (M, S, 2)
    gap = np.linalg.norm(p[:, :, None, :] - discs[None, None, :, :2], axis=3) - discs[None, None, :, 2]
    return gap.min(axis=(1, 2))


@given(seed=st.integers(0, 10_000), discs=discs_st)
@settings(max_examples=60, deadline=None)
def test_a_segment_is_blocked_exactly_when_it_passes_inside_a_disc(seed, discs):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0, 500, (200, 2)), rng.uniform(0, 500, (200, 2))
    blocked = segments_blocked(a, b, discs)
    gap = dense_min_gap(a, b, discs)
    # Sampling finds a point inside -> blocked; blocked -> the segment comes within a sample spacing.
    assert blocked[gap < -1e-9].all()
    spacing = np.linalg.norm(b - a, axis=1) / 2000
    assert (gap[blocked] < spacing[blocked] + 1e-9).all()


def test_a_touching_or_degenerate_segment_and_no_discs():
    d = np.array([[0.0, 0.0, 1.0]])
    assert not segments_blocked(np.array([[-2.0, 1.0]]), np.array([[2.0, 1.0]]), d)[0]  # tangent
    assert segments_blocked(np.array([[-2.0, 0.99]]), np.array([[2.0, 0.99]]), d)[0]
    assert segments_blocked(np.array([[0.5, 0.0]]), np.array([[0.5, 0.0]]), d)[0]  # a point inside
    assert not segments_blocked(np.zeros((3, 2)), np.ones((3, 2)), NO_DISCS).any()
    assert segments_blocked(np.zeros((0, 2)), np.zeros((0, 2)), d).shape == (0,)


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match=r"^a: expected shape \(M, 2\), got \(3,\)$"):
        segments_blocked(np.zeros(3), np.zeros((3, 2)), NO_DISCS)
    with pytest.raises(ValueError, match=r"^discs: expected shape \(K, 3\), got \(2, 2\)$"):
        inside_discs(np.zeros((1, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"^new: expected the shape of old, \(2, 2\), got \(3, 2\)$"):
        reflect_off_discs(np.zeros((2, 2)), np.zeros((3, 2)), NO_DISCS, width=1, height=1)
    with pytest.raises(ValueError, match=r"^obstacles: expected finite rows \(x, y, r\) with r > 0"):
        as_discs(((1.0, 2.0, 0.0),))


@given(seed=st.integers(0, 10_000), discs=discs_st, speed=st.floats(0.5, 40))
@settings(max_examples=60, deadline=None)
def test_a_walk_that_starts_outside_never_enters_a_disc(seed, discs, speed):
    rng = np.random.default_rng(seed)
    try:
        pos = place_outside(rng.uniform(0, 500, (300, 2)), discs, rng, width=500, height=500)
    except ValueError:
        return  # the discs cover the area: nothing to walk in
    assert not inside_discs(pos, discs).any()
    for _ in range(20):
        moved = random_walk_step(pos, rng, speed=speed, dt=1.0, width=500, height=500)
        new = reflect_off_discs(pos, moved, discs, width=500, height=500)
        assert not inside_discs(new, discs).any()
        assert ((new >= 0) & (new <= 500)).all()
        # A reflection keeps the step's length along its broken path: the end is never farther away.
        assert (np.linalg.norm(new - pos, axis=1) <= speed + 1e-9).all()
        untouched = ~segments_blocked(pos, moved, discs) & ~inside_discs(moved, discs)
        assert_array_equal(new[untouched], moved[untouched])
        pos = new


def test_a_reflection_mirrors_the_move_in_the_tangent():
    d = np.array([[5.0, 5.0, 1.0]])
    new = reflect_off_discs(np.array([[2.0, 5.0]]), np.array([[4.5, 5.0]]), d, width=9, height=9)
    assert_allclose(new, [[3.5, 5.0]])  # meets the circle at x = 4 and goes back the 0.5 it had left
    oblique = reflect_off_discs(np.array([[3.0, 5.0]]), np.array([[5.0, 5.0]]),
                                np.array([[5.0, 6.0, np.sqrt(2.0)]]), width=9, height=9)
    assert_allclose(oblique, [[4.0, 4.0]], atol=1e-12)  # in at (4, 5) at 45 degrees, out at 45 degrees
    # Out of the area after the reflection: the sensor stays where it was.
    assert_array_equal(reflect_off_discs(np.array([[0.2, 5.0]]), np.array([[1.8, 5.0]]),
                                         np.array([[2.0, 5.0, 1.5]]), width=9, height=9), [[0.2, 5.0]])


def test_place_outside_draws_nothing_when_no_point_is_inside_and_refuses_a_covered_area():
    rng = np.random.default_rng(0)
    pos = np.array([[10.0, 10.0], [20.0, 20.0]])
    state = rng.bit_generator.state
    assert_array_equal(place_outside(pos, np.array([[100.0, 100.0, 5.0]]), rng, width=500, height=500), pos)
    assert rng.bit_generator.state == state
    with pytest.raises(ValueError, match=r"^obstacles: 2 sensors still inside a disc after 3 draws"):
        place_outside(pos, np.array([[250.0, 250.0, 400.0]]), rng, width=500, height=500, tries=3)


# --------------------------------------------------------------------------- the world with shadows
OBST = ((200.0, 130.0, 35.0), (300.0, 190.0, 30.0), (120.0, 60.0, 20.0), (380.0, 300.0, 40.0))


def world_of(seed=0, **kw):
    s = Scenario(**kw)
    rngs = [np.random.default_rng([seed, i]) for i in range(3)]
    return World(scenario=s, d_bar=s.d_bar or 10, motion_rng=rngs[0], detect_rng=rngs[1], channel_rng=rngs[2])


@given(seed=st.integers(0, 10_000), discs=st.lists(disc, min_size=1, max_size=5))
@settings(max_examples=15, deadline=None)
def test_no_link_no_detection_through_a_disc_and_no_sensor_inside_one(seed, discs):
    # A dense swarm so that many pairs are in range across discs, a target inside the crowd.
    try:
        w = world_of(seed, obstacles=tuple(discs), obstacles_block_radio=True, n_sensors=300, robot_start=(0, 0),
                     r_hs=60.0, target=(250.0, 250.0), d_bar=1000)
    except (ScenarioError, ValueError):
        return  # robot_start inside a disc, or the discs cover the area
    d = w.discs
    for _ in range(8):
        e = w.step_epoch()
        assert not inside_discs(e.positions, d).any()
        rows, cols = e.links.rows, e.links.indices
        assert not segments_blocked(e.positions[rows], e.positions[cols], d).any()
        assert (dense_min_gap(e.positions[rows], e.positions[cols], d, samples=201) >= -1e-9).all()
        seen = np.flatnonzero(e.detected)
        assert not segments_blocked(e.positions[seen], np.broadcast_to(w.target, (seen.size, 2)), d).any()


def test_blocked_pairs_are_removed_before_the_cap():
    w = world_of(3, obstacles=OBST, obstacles_block_radio=True, n_sensors=400, d_bar=4)
    e = w.step_epoch()
    pos = e.positions
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    cand = (dist <= w.scenario.sensor_range) & ~np.eye(pos.shape[0], dtype=bool)
    i, j = np.nonzero(cand)
    open_ = np.zeros_like(cand)
    open_[i, j] = ~segments_blocked(pos[i], pos[j], w.discs)
    assert (open_.sum(1) < cand.sum(1)).any() and (cand.sum(1) > 4).any(), "the test must exercise both"
    # Each row keeps min(d_bar, its unblocked candidates): a blocked link never takes a slot of the cap.
    assert_array_equal(e.links.degree, np.minimum(open_.sum(1), 4))
    assert w.blocked_pairs_total == int(np.count_nonzero(np.triu(cand & ~open_)))


def test_with_the_key_false_the_discs_change_nothing_in_the_world():
    plain = world_of(5, message_lifetime=2, packet_loss=0.1)
    off = world_of(5, message_lifetime=2, packet_loss=0.1, obstacles=OBST)
    none_on = world_of(5, message_lifetime=2, packet_loss=0.1, obstacles_block_radio=True)
    assert off.discs.shape == none_on.discs.shape == (0, 3)
    for _ in range(10):
        a, b, c = plain.step_epoch(), off.step_epoch(), none_on.step_epoch()
        for other in (b, c):
            assert_array_equal(a.positions, other.positions)
            assert_array_equal(a.detected, other.detected)
            assert_array_equal(a.links.indptr, other.links.indptr)
            assert_array_equal(a.links.indices, other.links.indices)
    s = Scenario(obstacles=OBST, d_bar_epochs=20)
    assert estimate_d_bar(s, np.random.default_rng(1)) == estimate_d_bar(Scenario(d_bar_epochs=20),
                                                                         np.random.default_rng(1))


@given(seed=st.integers(0, 10_000), discs=discs_st)
@settings(max_examples=40, deadline=None)
def test_the_robot_hears_no_sensor_behind_a_disc(seed, discs):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 500, (200, 2))
    pose = (float(rng.uniform(0, 500)), float(rng.uniform(0, 500)), 0.3)
    alive = np.ones(200, bool)
    shadowed = hear_sensors(pos, np.zeros(200), alive, pose, robot_range=150.0, noise=0.0, rng=rng, blockers=discs)
    everyone = hear_sensors(pos, np.zeros(200), alive, pose, robot_range=150.0, noise=0.0, rng=rng)
    behind = segments_blocked(pos[everyone.ids], np.broadcast_to(pose[:2], (everyone.ids.size, 2)), discs)
    assert_array_equal(shadowed.ids, everyone.ids[~behind])
    assert_array_equal(shadowed.rel, everyone.rel[~behind])


def test_the_key_reads_as_a_bool_and_says_so_when_it_is_not():
    assert load_scenario(overrides={"obstacles_block_radio": "true"}).obstacles_block_radio is True
    assert Scenario().obstacles_block_radio is False
    with pytest.raises(ScenarioError, match=r"^obstacles_block_radio: expected true or false, got 'maybe'$"):
        load_scenario(overrides={"obstacles_block_radio": "maybe"})


def test_a_mission_with_shadows_hears_no_sensor_behind_a_disc_and_counts_its_shadows():
    from world_sim.mission.runner import run_mission

    s = Scenario(obstacles=OBST, obstacles_block_radio=True, seed=1, max_epochs=80)
    r = run_mission(s, keep_decisions=True)
    assert r["_decisions"], "the mission must decide for the check to mean something"
    for d in r["_decisions"]:
        ids, pose = d["heard_ids"], d["pose"]
        assert not segments_blocked(d["positions"][ids], np.broadcast_to(pose[:2], (ids.size, 2)),
                                    as_discs(OBST)).any()
    assert r["shadows"]["blocked_pairs"] > 0
    assert "shadows" not in run_mission(s.replace(obstacles_block_radio=False, max_epochs=5))


def test_discs_that_leave_the_sensors_no_room_are_refused_only_with_the_key():
    covering = ((250.0, 250.0, 352.0),)
    assert Scenario(obstacles=covering).obstacles == covering  # the robot's map alone: any discs
    with pytest.raises(ScenarioError, match=r"^obstacles: with obstacles_block_radio they must leave at least 1 % "
                                            r"of the area free for the sensors, got 0 %$"):
        Scenario(obstacles=covering, obstacles_block_radio=True)


@given(seed=st.integers(0, 10_000), discs=discs_st)
@settings(max_examples=30, deadline=None)
def test_the_drawn_blocked_links_are_exactly_the_pairs_in_range_that_a_disc_crosses(seed, discs):
    pos = np.random.default_rng(seed).uniform(0, 500, (80, 2))
    try:
        s = Scenario(obstacles=tuple(map(tuple, discs)), obstacles_block_radio=True, sensor_range=90.0)
    except ScenarioError:
        return  # the robot's start or the target inside a disc
    got = blocked_links(pos, s)
    i, j = np.triu_indices(len(pos), 1)
    near = np.linalg.norm(pos[i] - pos[j], axis=1) <= s.sensor_range
    crossed = near & segments_blocked(pos[i], pos[j], as_discs(discs))
    want = np.stack([pos[i[crossed]], pos[j[crossed]]], axis=1)
    assert got.shape == want.shape
    key = lambda seg: sorted(map(tuple, seg.reshape(-1, 4).round(9)))  # noqa: E731 - order-free comparison
    assert key(got) == key(want)
    assert blocked_links(pos, s.replace(obstacles_block_radio=False)).shape == (0, 2, 2)


def test_blocked_links_names_bad_positions():
    with pytest.raises(ValueError, match=r"^positions: expected shape \(N, 2\), got \(3,\)$"):
        blocked_links(np.zeros(3), Scenario())
