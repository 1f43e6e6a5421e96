"""The world: random walk, detection model, proximity network, the d_bar cap."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial import cKDTree

from sensor_agent.gossip import Links, gossip_step
from world_sim.sim.scenario import Scenario
from world_sim.sim.world import World, detection_probability, estimate_d_bar, random_walk_step


def make_world(seed=0, **kw):
    s = Scenario(**kw)
    rngs = [np.random.default_rng([seed, i]) for i in range(3)]
    return World(scenario=s, d_bar=kw.get("d_bar") or 10, motion_rng=rngs[0], detect_rng=rngs[1],
                 channel_rng=rngs[2])


def test_detection_probability_matches_the_model():
    p = detection_probability(np.array([0.0, 20.0, 45.0, 100.0]), p_d_max=0.9, r_hs=20.0)
    assert_allclose(p, [0.9, 0.5, 0.0, 0.0], atol=1e-12)


@given(seed=st.integers(0, 10_000))
@settings(max_examples=30, deadline=None)
def test_random_walk_constant_speed_inside_area(seed):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(10, 490, size=(200, 2))
    moved = random_walk_step(pos, rng, speed=5.0, dt=1.0, width=500, height=500)
    assert_allclose(np.linalg.norm(moved - pos, axis=1), 5.0, atol=1e-9)
    edge = rng.uniform(0, 500, size=(200, 2))
    moved = random_walk_step(edge, rng, speed=5.0, dt=1.0, width=500, height=500)
    assert ((moved >= 0) & (moved <= 500)).all()


def test_same_seed_same_world():
    a, b = make_world(3), make_world(3)
    for _ in range(5):
        ea, eb = a.step_epoch(), b.step_epoch()
        assert_array_equal(ea.positions, eb.positions)
        assert_array_equal(ea.detected, eb.detected)
        assert (ea.adjacency != eb.adjacency).nnz == 0


def test_neighbours_are_within_range_at_some_step_of_the_epoch():
    w = make_world(1, message_lifetime=3)
    before = w.positions.copy()
    # Re-simulate the epoch's steps with a copy of the motion stream to get every intermediate position.
    rng = np.random.default_rng([1, 0])
    rng.uniform((0, 0), (500, 500), size=(150, 2))
    steps, pos = [], before
    for _ in range(3):
        pos = random_walk_step(pos, rng, speed=5.0, dt=1.0, width=500, height=500)
        steps.append(pos)
    e = w.step_epoch()
    assert_allclose(steps[-1], e.positions)
    a = e.adjacency.toarray().astype(bool)
    within = np.zeros_like(a)
    for p in steps:
        d = np.linalg.norm(p[:, None] - p[None], axis=2)
        within |= d <= 50.0
    np.fill_diagonal(within, False)
    assert not (a & ~within).any()  # no neighbour that was never in range
    assert (a.sum(axis=1) <= 10).all()
    # Uncapped rows equal exactly the in-range set.
    full = within.sum(axis=1) <= 10
    assert_array_equal(a[full], within[full])


def test_cap_keeps_the_closest():
    w = make_world(0, n_sensors=6, d_bar=2, area_width=40.0, area_height=40.0, target=(20.0, 20.0),
                   robot_start=(1.0, 1.0), sensor_speed=0.001)
    w.positions = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [30, 30], [35, 30]], dtype=float)
    e = w.step_epoch()
    assert e.neighbour_lists()[0] == [1, 2]
    assert e.capped >= 1 and e.dropped >= 1
    assert w.capped_total == e.capped


def test_packet_loss_drops_deliveries_from_the_channel_stream_only():
    a, b = make_world(5), make_world(5, packet_loss=0.5)
    ea, eb = a.step_epoch(), b.step_epoch()
    assert_array_equal(ea.positions, eb.positions)
    assert_array_equal(ea.detected, eb.detected)
    assert eb.adjacency.nnz < ea.adjacency.nnz
    assert not (eb.adjacency.toarray() & ~ea.adjacency.toarray().astype(bool)).any()
    assert eb.lost == ea.adjacency.nnz - eb.adjacency.nnz


def test_failed_sensors_stop_and_go_silent():
    w = make_world(2, failure_fraction=0.2, failure_epoch=2)
    w.step_epoch()
    assert w.alive.all()
    e = w.step_epoch()
    dead = np.flatnonzero(~w.alive)
    assert len(dead) == 30
    assert e.adjacency[dead].nnz == 0 and e.adjacency[:, dead].nnz == 0
    assert not e.detected[dead].any()
    frozen = w.positions[dead].copy()
    w.step_epoch()
    assert_array_equal(w.positions[dead], frozen)


def test_estimate_d_bar_is_the_tail_quantile():
    s = Scenario(d_bar_epochs=100)
    d_bar, stats = estimate_d_bar(s, np.random.default_rng(0))
    assert stats["tail_at_d_bar"] <= s.d_bar_tail
    # The mean degree of the paper's density: about (N-1) pi R_s^2 / A minus border losses.
    assert 3.5 < stats["mean_degree"] < 149 * np.pi * 50**2 / 500**2
    assert stats["mean_degree"] < d_bar <= stats["max_degree"]
    # One less would leave a heavier tail.
    smaller, _ = estimate_d_bar(s.replace(d_bar_tail=0.05), np.random.default_rng(0))
    assert smaller < d_bar


def _reference_estimate_d_bar(s, rng):
    """estimate_d_bar as first written: a set of pair tuples per epoch, degrees by np.add.at."""
    from world_sim.sim.world import _close_pairs, _initial_positions, _unblocked, _walk, shadow_discs

    discs = shadow_discs(s)
    pos = _initial_positions(s, rng, discs)
    degrees = []
    for _ in range(s.d_bar_epochs):
        adj = set()
        for _ in range(s.message_lifetime):
            pos = _walk(pos, rng, s, discs)
            adj.update(map(tuple, _unblocked(_close_pairs(pos, s.sensor_range), pos, discs).tolist()))
        deg = np.zeros(s.n_sensors, dtype=np.int64)
        if adj:
            arr = np.asarray(sorted(adj))
            np.add.at(deg, arr[:, 0], 1)
            np.add.at(deg, arr[:, 1], 1)
        degrees.append(deg)
    deg = np.concatenate(degrees)
    tail = 1.0 - np.cumsum(np.bincount(deg)) / deg.size
    d_bar = max(int(np.argmax(tail <= s.d_bar_tail)), 1)
    return d_bar, {"mean_degree": float(deg.mean()), "max_degree": int(deg.max()), "samples": int(deg.size),
                   "tail_at_d_bar": float(tail[min(d_bar, tail.size - 1)])}


SHADOWS = ((200.0, 130.0, 35.0), (300.0, 190.0, 30.0), (120.0, 60.0, 20.0), (380.0, 300.0, 40.0))


@pytest.mark.parametrize("kw", [
    {}, {"n_sensors": 400, "seed": 3}, {"message_lifetime": 3}, {"n_sensors": 12, "area_width": 2000.0},
    {"obstacles": SHADOWS, "obstacles_block_radio": True},
    {"obstacles": SHADOWS, "obstacles_block_radio": True, "message_lifetime": 2, "n_sensors": 300},
    {"sensor_range": 1.0, "n_sensors": 5}, {"d_bar_tail": 0.2, "sensor_range": 80.0},
], ids=lambda kw: ",".join(f"{k}={'shadows' if k == 'obstacles' else v}" for k, v in kw.items()) or "default")
def test_estimate_d_bar_equals_the_estimate_as_first_written(kw):
    s = Scenario(d_bar_epochs=30, **kw)
    a, b = np.random.default_rng([7, s.n_sensors]), np.random.default_rng([7, s.n_sensors])
    got, want = estimate_d_bar(s, a), _reference_estimate_d_bar(s, b)
    assert got == want  # d_bar and every statistic, to the last bit
    assert a.bit_generator.state == b.bit_generator.state  # the same draws, no more, no fewer


# ----------------------------------------------------------------------
# The vectorised epoch against the epoch as first written: the same bits, every stream.

def _reference_walk(positions, rng, *, speed, dt, width, height):
    """random_walk_step as first written, one axis at a time."""
    heading = rng.uniform(0.0, 2.0 * np.pi, size=positions.shape[0])
    moved = positions + speed * dt * np.column_stack([np.cos(heading), np.sin(heading)])
    for axis, size in ((0, width), (1, height)):
        col = moved[:, axis]
        col = np.where(col < 0.0, -col, col)
        col = np.where(col > size, 2.0 * size - col, col)
        moved[:, axis] = np.clip(col, 0.0, size)
    return moved


def _reference_epoch(w):
    """World.step_epoch as first written (scipy matrix, distances of every pair, cap by lexsort)."""
    s = w.scenario
    w.epoch += 1
    if w._failures.size and w.epoch == s.failure_epoch:
        w.alive[w._failures] = False
    n = s.n_sensors
    pair_parts, dist_parts = [], []
    for _ in range(s.message_lifetime):
        moved = _reference_walk(w.positions, w._motion, speed=s.sensor_speed, dt=s.dt, width=s.area_width,
                                height=s.area_height)
        w.positions = np.where(w.alive[:, None], moved, w.positions)
        pairs = cKDTree(w.positions).query_pairs(s.sensor_range, output_type="ndarray")
        if pairs.size == 0:
            pairs = np.empty((0, 2), dtype=np.intp)
        pair_parts.append(pairs)
        dist_parts.append(np.linalg.norm(w.positions[pairs[:, 0]] - w.positions[pairs[:, 1]], axis=1))
    pairs, dist = np.concatenate(pair_parts), np.concatenate(dist_parts)
    if pairs.size and not w.alive.all():
        live = w.alive[pairs[:, 0]] & w.alive[pairs[:, 1]]
        pairs, dist = pairs[live], dist[live]
    if pairs.size and len(pair_parts) > 1:
        key = pairs[:, 0].astype(np.int64) * n + pairs[:, 1]
        order = np.lexsort((dist, key))
        key, dist = key[order], dist[order]
        first = np.concatenate([[True], key[1:] != key[:-1]])
        key, dist = key[first], dist[first]
        pairs = np.column_stack([key // n, key % n])
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.intp)
    cols = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.intp)
    dd = np.concatenate([dist, dist])
    counts = np.bincount(rows, minlength=n)
    capped = dropped = 0
    if (counts > w.d_bar).any():
        order = np.lexsort((cols, dd, rows))
        r = rows[order]
        rank = np.arange(r.size) - np.searchsorted(r, r)
        keep = np.ones(rows.size, dtype=bool)
        keep[order[rank >= w.d_bar]] = False
        capped, dropped = int(np.count_nonzero(counts > w.d_bar)), int(rows.size - keep.sum())
        rows, cols = rows[keep], cols[keep]
    lost = 0
    if s.packet_loss > 0 and rows.size:
        keep = w._channel.random(rows.size) >= s.packet_loss
        lost = int(rows.size - np.count_nonzero(keep))
        rows, cols = rows[keep], cols[keep]
    adjacency = sp.csr_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(n, n))
    p = detection_probability(np.linalg.norm(w.positions - w.target, axis=1), p_d_max=s.p_d_max, r_hs=s.r_hs)
    detected = (w._detect.random(n) < p) & w.alive
    return w.positions.copy(), detected, adjacency, capped, dropped, lost


@pytest.mark.parametrize("kw", [
    {},
    {"message_lifetime": 3},
    {"packet_loss": 0.3},
    {"failure_fraction": 0.3, "failure_epoch": 4},
    {"d_bar": 3},
    {"d_bar": 2, "message_lifetime": 2, "packet_loss": 0.2, "failure_fraction": 0.2, "failure_epoch": 3},
    {"n_sensors": 40, "sensor_range": 5.0},  # sparse: epochs without any link
    {"n_sensors": 60, "area_width": 120.0, "area_height": 80.0, "target": (60.0, 40.0), "d_bar": 4},  # capped
])
def test_epoch_is_bit_identical_to_the_reference(kw):
    new, ref = make_world(4, **kw), make_world(4, **kw)
    for _ in range(12):
        e = new.step_epoch()
        positions, detected, adjacency, capped, dropped, lost = _reference_epoch(ref)
        assert_array_equal(e.positions, positions)
        assert_array_equal(e.detected, detected)
        assert (e.capped, e.dropped, e.lost) == (capped, dropped, lost)
        a = e.adjacency
        assert_array_equal(a.indptr, adjacency.indptr)
        assert_array_equal(a.indices, adjacency.indices)
        assert a.dtype == np.int8 and a.has_sorted_indices
        # The Links the world hands to the gossip pass full validation and match the matrix.
        checked = Links(e.links.indptr, e.links.indices, rows=e.links.rows, degree=e.links.degree)
        assert_array_equal(checked.indptr, a.indptr)
        assert e.links.rows.dtype == e.links.indices.dtype == e.links.degree.dtype == np.intp
        assert e.neighbour_lists() == [a.indices[a.indptr[i]:a.indptr[i + 1]].tolist() for i in range(a.shape[0])]
    assert_array_equal(new.alive, ref.alive)


def test_adjacency_is_built_once_on_demand():
    e = make_world(0).step_epoch()
    assert "adjacency" not in vars(e)
    assert e.adjacency is e.adjacency
    assert e.adjacency.nnz == e.links.nnz


@given(seed=st.integers(0, 10_000), width=st.sampled_from([500.0, 37.5, 3.0]),
       height=st.sampled_from([500.0, 80.0, 2.0]), speed=st.sampled_from([5.0, 0.001, 4.0]))
@settings(max_examples=60, deadline=None)
def test_random_walk_is_bit_identical_to_the_per_axis_reference(seed, width, height, speed):
    rng = np.random.default_rng(seed)
    pos = rng.uniform((0.0, 0.0), (width, height), size=(50, 2))
    pos[:4] = [[0.0, 0.0], [width, height], [0.0, height], [width, 0.0]]  # on the walls
    a = random_walk_step(pos, np.random.default_rng([seed, 1]), speed=speed, dt=1.0, width=width, height=height)
    b = _reference_walk(pos, np.random.default_rng([seed, 1]), speed=speed, dt=1.0, width=width, height=height)
    assert_array_equal(a, b)
    assert not np.signbit(a).any()


def test_the_world_bounds_its_links_by_d_bar_and_the_update_trusts_that():
    s = Scenario(n_sensors=400, d_bar=3, seed=2)
    rngs = [np.random.default_rng([2, k]) for k in range(3)]
    world = World(scenario=s, d_bar=3, motion_rng=rngs[0], detect_rng=rngs[1], channel_rng=rngs[2])
    e = world.step_epoch()
    assert e.links.degree_bound == 3 and e.links.degree.max() <= 3
    # The same update as from the matrix, where the bound is checked.
    b = np.random.default_rng(0).random(400)
    assert_array_equal(gossip_step(b, e.detected, e.links, theta=0.1, d_bar=3),
                       gossip_step(b, e.detected, e.adjacency, theta=0.1, d_bar=3))


# ---------------------------------------------------------------------------- several and moving targets
def _world(s):
    from world_sim.sim.setup import setup_mission

    return setup_mission(s).world


def test_several_targets_detect_per_target_and_leave_the_walk_alone():
    one = _world(Scenario(n_sensors=80, d_bar=8, seed=4))
    three = _world(Scenario(n_sensors=80, d_bar=8, seed=4, targets=((400.0, 200.0), (100.0, 100.0), (250, 400))))
    for _ in range(5):
        a, b = one.step_epoch(), three.step_epoch()
        assert_array_equal(a.positions, b.positions)  # the sensors' walk and network do not change
        assert_array_equal(a.links.indices, b.links.indices)
        assert a.detected.shape == (80,) and b.detected.shape == (80, 3)
        assert_array_equal(b.targets, three.target_positions(0))


@given(seed=st.integers(0, 500), speed=st.sampled_from([0.5, 2.0, 30.0]),
       motion=st.sampled_from(["random_walk", "heading"]))
@settings(max_examples=25, deadline=None)
def test_moving_targets_stay_in_the_area_and_out_of_obstacles(seed, speed, motion):
    obstacles = ((200.0, 130.0, 35.0), (300.0, 190.0, 30.0), (380.0, 220.0, 15.0))
    s = Scenario(n_sensors=20, d_bar=5, seed=seed, targets=((400.0, 200.0), (150.0, 150.0)), target_speed=speed,
                 obstacles=obstacles, message_lifetime=2, target_motion=motion)
    w = _world(s)
    path = np.stack([w.target_positions(k) for k in range(60)])  # (E, K, 2)
    assert ((path >= 0) & (path <= 500)).all()
    for x, y, r in obstacles:
        assert (np.hypot(path[..., 0] - x, path[..., 1] - y) > r).all()
    step = np.hypot(*np.diff(path, axis=0).T)
    assert (step <= 2 * speed * s.dt + 1e-9).all() and step.max() > 0  # two fast steps per epoch
    # The same seed walks the same way, and asking ahead draws nothing else.
    again = _world(s)
    assert_array_equal(again.target_positions(59), path[59])
    assert_array_equal(again.positions, w.positions)


@given(seed=st.integers(0, 10_000), speed=st.sampled_from([2.0, 20.0]))
@settings(max_examples=25, deadline=None)
def test_a_heading_target_drives_straight_and_turns_only_at_edges_and_obstacles(seed, speed):
    from world_sim.sim.world import drive_targets

    obstacles = np.array([(200.0, 130.0, 35.0), (300.0, 190.0, 30.0)])
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 500, size=(3, 2))
    pos = pos[(np.hypot(pos[:, None, 0] - obstacles[:, 0], pos[:, None, 1] - obstacles[:, 1])
               > obstacles[:, 2] + 1).all(axis=1)]
    head = rng.uniform(0, 2 * np.pi, size=pos.shape[0])
    turns = 0
    for _ in range(300):
        nxt, new = drive_targets(pos, head, speed=speed, dt=1.0, steps=1, width=500, height=500,
                                 obstacles=tuple(map(tuple, obstacles)))
        assert ((nxt >= 0) & (nxt <= 500)).all()
        assert (np.hypot(nxt[:, None, 0] - obstacles[:, 0], nxt[:, None, 1] - obstacles[:, 1]) > obstacles[:, 2]).all()
        straight = np.isclose(np.cos(new), np.cos(head), atol=1e-12) & np.isclose(np.sin(new), np.sin(head), atol=1e-12)
        # Without a turn: exactly speed x dt along the same heading.
        want = pos + speed * np.column_stack((np.cos(head), np.sin(head)))
        assert_allclose(nxt[straight], want[straight], atol=1e-9)
        # A turn only where the straight step would have left the area or entered a disc.
        into = np.hypot(want[:, None, 0] - obstacles[:, 0], want[:, None, 1] - obstacles[:, 1]) <= obstacles[:, 2]
        out = ((want < 0) | (want > 500)).any(axis=1) | into.any(axis=1)
        assert (out[~straight]).all()
        turns += int((~straight).sum())
        pos, head = nxt, new
    assert turns > 0  # 300 steps at >= 2 in 500 x 500: every target meets an edge


def test_heading_targets_are_seeded_and_leave_the_other_streams_alone():
    s = Scenario(n_sensors=40, d_bar=6, seed=3, targets=((400.0, 200.0), (100.0, 400.0)), target_speed=20.0,
                 target_motion="heading")
    a, b, walk = _world(s), _world(s), _world(s.replace(target_motion="random_walk"))
    assert_array_equal(a.target_positions(30), b.target_positions(30))
    assert not np.array_equal(a.target_positions(30), walk.target_positions(30))
    for _ in range(3):
        ea, ew = a.step_epoch(), walk.step_epoch()
        assert_array_equal(ea.positions, ew.positions)  # the sensors' walk does not change
    assert s.to_dict()["target_motion"] == "heading" and "target_motion" not in Scenario().to_dict()


def test_detection_follows_a_moving_target():
    s = Scenario(n_sensors=600, d_bar=20, seed=1, target=(250.0, 250.0), target_speed=20.0, p_d_max=1.0)
    w = _world(s)
    for _ in range(30):
        e = w.step_epoch()
        d = np.hypot(*(e.positions - e.targets[0]).T)
        assert not e.detected[d > s.p_d_zero_radius].any()
    assert np.hypot(*(e.targets[0] - (250.0, 250.0))) > s.p_d_zero_radius  # it went far enough to tell


def test_a_moving_target_needs_its_stream():
    from world_sim.sim.setup import Streams

    st_ = Streams.from_seed(0)
    with pytest.raises(ValueError, match="target_rng: needed when target_speed > 0"):
        World(scenario=Scenario(d_bar=5, target_speed=1.0), d_bar=5, motion_rng=st_.motion, detect_rng=st_.detect,
              channel_rng=st_.channel)
