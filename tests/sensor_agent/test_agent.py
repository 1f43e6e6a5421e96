"""SensorBelief: one sensor from only what it received, equal to the vectorised update."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_array_equal

from sensor_agent.agent import SensorBelief
from sensor_agent.gossip import Links, gossip_step, plausible_links


def _network(rng, n, d_bar):
    a = np.triu(rng.random((n, n)) < 0.12, 1)
    a = a | a.T
    for i in range(n):
        idx = np.flatnonzero(a[i])
        a[i, idx[d_bar:]] = False
    return sp.csr_matrix(a.astype(np.int8))


@given(seed=st.integers(0, 100_000), gossip=st.sampled_from(["biased", "unbiased"]),
       weighting=st.sampled_from(["beta", "degree"]), theta=st.sampled_from([0.02, 0.2, 0.8]))
@settings(max_examples=25, deadline=None)
def test_n_agents_reproduce_the_vectorised_update_bit_for_bit(seed, gossip, weighting, theta):
    rng = np.random.default_rng(seed)
    n, d_bar = 40, 6
    agents = [SensorBelief(i, theta=theta, d_bar=d_bar, gossip=gossip, weighting=weighting) for i in range(n)]
    belief = np.zeros(n)
    for _ in range(30):
        adj = _network(rng, n, d_bar)
        chi = rng.random(n) < 0.08
        new = gossip_step(belief, chi, adj, theta=theta, d_bar=d_bar, gossip=gossip, weighting=weighting)
        # The world's path (Links, no scipy matrix) gives the same bits.
        assert_array_equal(gossip_step(belief, chi, Links.from_matrix(adj), theta=theta, d_bar=d_bar,
                                       gossip=gossip, weighting=weighting), new)
        for i, agent in enumerate(agents):
            row = adj.indices[adj.indptr[i]:adj.indptr[i + 1]]
            agent.step(bool(chi[i]), {int(j): float(belief[j]) for j in row})
        belief = new
        assert_array_equal([a.belief for a in agents], belief)


def test_first_epoch_from_zero():
    a = SensorBelief(0, theta=0.1, d_bar=3)
    assert a.belief == 0.0
    assert a.step(True, {}) == pytest.approx(0.1)
    assert a.epoch == 1


def test_over_cap_keeps_lowest_ids_and_counts():
    a = SensorBelief(0, theta=0.5, d_bar=2)
    a.step(False, {5: 1.0, 1: 0.2, 3: 0.4})
    assert a.dropped_over_cap == 1
    # Neighbours 1 and 3 used (both above 0): 0.5 * (beta * 0.2 + beta * 0.4), beta = 1/3.
    assert a.belief == pytest.approx(0.5 * (0.2 + 0.4) / 3)


def test_own_id_in_received_is_ignored():
    a = SensorBelief(4, theta=0.5, d_bar=2)
    a.step(False, {4: 1.0})
    assert a.belief == 0.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(sensor_id=-1), "sensor_id: must be an integer >= 0"),
    (dict(theta=1.5), r"theta: must be in \(0, 1\)"),
    (dict(d_bar=0), "d_bar: must be an integer >= 1"),
    (dict(gossip="x"), "gossip: must be"),
    (dict(weighting="x"), "weighting: must be"),
])
def test_constructor_errors(kwargs, match):
    args = dict(sensor_id=0, theta=0.1, d_bar=3) | kwargs
    sid = args.pop("sensor_id")
    with pytest.raises(ValueError, match=match):
        SensorBelief(sid, **args)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -0.1, 1.5, "0.3"])
def test_bad_received_belief_is_rejected_and_state_kept(value):
    a = SensorBelief(0, theta=0.5, d_bar=3)
    a.step(True, {})
    before = (a.belief, a.epoch)
    with pytest.raises(ValueError, match="received: belief of sender 2"):
        a.step(False, {2: value})
    assert (a.belief, a.epoch) == before


@given(seed=st.integers(0, 100_000), theta=st.sampled_from([0.02, 0.2, 0.8]))
@settings(max_examples=20, deadline=None)
def test_robust_agents_equal_the_vectorised_filter_bit_for_bit(seed, theta):
    rng = np.random.default_rng(seed)
    n, d_bar = 40, 6
    liar = 7
    agents = [SensorBelief(i, theta=theta, d_bar=d_bar, robust=True) for i in range(n)]
    belief = np.zeros(n)
    belief[liar] = 1.0
    cmax = np.zeros(n)
    rejected = 0
    for _ in range(25):
        adj = _network(rng, n, d_bar)
        chi = rng.random(n) < 0.08
        kept, cmax, r = plausible_links(belief, adj, cmax, theta=theta)
        rejected += r
        new = gossip_step(belief, chi, kept, theta=theta, d_bar=d_bar)
        for i, agent in enumerate(agents):
            row = adj.indices[adj.indptr[i]:adj.indptr[i + 1]]
            agent.step(bool(chi[i]), {int(j): float(belief[j]) for j in row})
        new[liar] = 1.0
        agents[liar].belief = 1.0
        belief = new
        honest = [i for i in range(n) if i != liar]
        assert_array_equal([agents[i].belief for i in honest], belief[honest])
    assert sum(a.rejected_implausible for i, a in enumerate(agents) if i != liar) <= rejected


def test_robust_sensor_never_accepts_a_belief_from_nowhere():
    a = SensorBelief(0, theta=0.02, d_bar=4, robust=True)
    for _ in range(100):
        a.step(False, {1: 1.0, 2: 0.0})
    assert a.belief == 0.0
    assert a.rejected_implausible == 100


def test_robust_sensor_accepts_an_honest_rise():
    # A neighbour that detects every epoch rises by at most theta per epoch above what we heard.
    theta = 0.1
    a = SensorBelief(0, theta=theta, d_bar=4, robust=True)
    honest = SensorBelief(1, theta=theta, d_bar=4)
    for _ in range(30):
        claim = honest.belief
        honest.step(True, {0: a.belief})
        a.step(False, {1: claim})
    assert a.rejected_implausible == 0
    assert a.belief > 0.3
