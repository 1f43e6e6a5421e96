"""The world: random walk, detection model, proximity network, the d_bar cap."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from world_sim.scenario import Scenario
from world_sim.world import World, detection_probability, estimate_d_bar, random_walk_step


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
