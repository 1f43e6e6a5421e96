"""SensorBelief: one sensor from only what it received, equal to the vectorised update."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_array_equal

from sensor_agent.agent import SensorBelief
from sensor_agent.gossip import Links, gossip_step, plausible_links
from sensor_agent.insider import initial_claim, insider_claim
from sensor_agent.trust import DETECTION_MEMORY, SPARSE_HEARING, second_sourced_links, sparse_listener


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
    (dict(d_bar=0), r"^d_bar: must be an integer >= 1, got 0$"),
    (dict(d_bar=2.0), r"^d_bar: must be an integer >= 1, got 2.0$"),
    (dict(gossip="x"), r"^gossip: must be 'biased' or 'unbiased', got 'x'$"),
    (dict(weighting="x"), r"^weighting: must be 'beta' or 'degree', got 'x'$"),
])
def test_constructor_errors(kwargs, match):
    args = dict(sensor_id=0, theta=0.1, d_bar=3) | kwargs
    sid = args.pop("sensor_id")
    with pytest.raises(ValueError, match=match):
        SensorBelief(sid, **args)


def test_a_numpy_integer_d_bar_is_the_int_it_is():
    """As the vector swarm and gossip_step take it (one rule: sensor_agent.gossip.check_gossip_parameters)."""
    import numpy as np

    a, b = SensorBelief(0, theta=0.1, d_bar=np.int64(3)), SensorBelief(0, theta=0.1, d_bar=3)
    assert type(a.d_bar) is int and a.d_bar == 3
    for agent in (a, b):
        agent.step(True, {1: 0.4, 2: 0.7})
    assert a.belief == b.belief


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -0.1, 1.5, "0.3"])
def test_bad_received_belief_is_rejected_and_state_kept(value):
    a = SensorBelief(0, theta=0.5, d_bar=3)
    a.step(True, {})
    before = (a.belief, a.epoch)
    with pytest.raises(ValueError, match="received: belief of sender 2"):
        a.step(False, {2: value})
    assert (a.belief, a.epoch) == before


@given(seed=st.integers(0, 100_000), theta=st.sampled_from([0.02, 0.2, 0.8]),
       mode=st.sampled_from(["constant", "ramp", "collude"]))
@settings(max_examples=20, deadline=None)
def test_robust_agents_equal_the_vectorised_rules_bit_for_bit(seed, theta, mode):
    """N agents, insiders among them, are the in-process swarm's pipeline: second source (with its
    exemptions, sparse listeners among them), rate bound (grounded claims free of it), gossip."""
    rng = np.random.default_rng(seed)
    n, d_bar = 40, 6
    liars = [7, 8]
    agents = [SensorBelief(i, theta=theta, d_bar=d_bar, robust=True, trust="second_source") for i in range(n)]
    belief = np.zeros(n)
    belief[liars] = initial_claim(mode, 1.0)
    for i in liars:
        agents[i].belief = belief[i]
    cmax = np.zeros(n)
    last = np.full(n, -DETECTION_MEMORY)
    heard = np.zeros(n, dtype=np.int64)
    rejected = 0
    for k in range(1, 26):
        adj = Links.from_matrix(_network(rng, n, d_bar))
        chi = rng.random(n) < 0.08
        last[chi] = k
        heard += adj.degree
        exempt = (k - last < DETECTION_MEMORY) | sparse_listener(heard, k)
        kept, grounded, dropped = second_sourced_links(belief, adj, exempt, theta=theta, d_bar=d_bar)
        kept, cmax, r = plausible_links(belief, kept, cmax, theta=theta, free=grounded)
        rejected += dropped + r
        new = gossip_step(belief, chi, kept, theta=theta, d_bar=d_bar)
        for i, agent in enumerate(agents):
            row = adj.indices[adj.indptr[i]:adj.indptr[i + 1]]
            agent.step(bool(chi[i]), {int(j): float(belief[j]) for j in row})
        for i in liars:
            row = adj.indices[adj.indptr[i]:adj.indptr[i + 1]]
            new[i] = agents[i].belief = insider_claim(mode, epoch=k, previous=float(belief[i]),
                                                      heard_max=float(belief[row].max()) if row.size else 0.0,
                                                      claim=1.0, theta=theta, d_bar=d_bar)
        belief = new
        assert_array_equal([a.belief for a in agents], belief)
    assert sum(a.rejected_implausible for a in agents) == rejected > 0


def test_robust_sensor_never_accepts_a_belief_from_nowhere():
    a = SensorBelief(0, theta=0.02, d_bar=4, robust=True, trust="second_source")
    for _ in range(100):
        a.step(False, {1: 1.0, 2: 0.0})
    assert a.belief == 0.0
    assert a.rejected_implausible == 100


def test_under_capped_a_belief_from_nowhere_is_heard_only_as_the_cap():
    from sensor_agent.trust import LONE_CLAIM_CAP, rho_star

    a = SensorBelief(0, theta=0.02, d_bar=4, robust=True)
    assert a.trust_rule.name == "capped"  # the default
    for _ in range(2000):
        a.step(False, {1: 1.0, 2: 0.0})
    # It settles where a listener of the cap settles, rho* times it, and every one of its claims was capped.
    assert 0.0 < a.belief <= rho_star(0.02, 4) * LONE_CLAIM_CAP * (1 + 1e-9)
    assert a.belief > 0.99 * rho_star(0.02, 4) * LONE_CLAIM_CAP
    assert a.rejected_implausible == 2000


def test_robust_sensor_accepts_an_honest_rise_it_can_corroborate():
    # Two neighbours that detect every epoch rise by at most theta per epoch above what we heard, and each
    # is the other's second source.
    theta = 0.1
    a = SensorBelief(0, theta=theta, d_bar=4, robust=True)
    honest = [SensorBelief(i, theta=theta, d_bar=4) for i in (1, 2)]
    for _ in range(30):
        claims = {h.sensor_id: h.belief for h in honest}
        for h in honest:
            h.step(True, {0: a.belief})
        a.step(False, claims)
    assert a.rejected_implausible == 0
    assert a.belief > 0.3


def test_a_lone_rising_neighbour_needs_the_receiver_near_the_target():
    """One neighbour that rises alone is dropped by a receiver that never detects and hears others too (not a
    sparse listener), heard by one that does detect, and by one that hears nobody else (a sparse listener)."""
    theta = 0.1
    far = SensorBelief(0, theta=theta, d_bar=4, robust=True, trust="second_source")
    near = SensorBelief(3, theta=theta, d_bar=4, robust=True, trust="second_source")
    sparse = SensorBelief(4, theta=theta, d_bar=4, robust=True, trust="second_source")
    lone = SensorBelief(1, theta=theta, d_bar=4)
    for k in range(30):
        claim = lone.belief
        lone.step(True, {})
        far.step(False, {1: claim, 5: 0.0, 6: 0.0})
        near.step(k % DETECTION_MEMORY == 0, {1: claim})
        sparse.step(False, {1: claim})
    assert far.belief == 0.0 and far.rejected_implausible == 29  # epoch 1: the claim is 0, nothing to drop
    assert near.rejected_implausible == 0 and near.belief > 0.3
    assert sparse.heard_total == 30 < SPARSE_HEARING * 30
    assert sparse.rejected_implausible == 0 and sparse.belief > 0.3


def test_channel_count_is_one_per_target_and_one_without_a_list():
    from sensor_agent.agent import channel_count
    from world_sim.sim.scenario import Scenario

    assert [channel_count(t) for t in (None, (), [], [[1, 2]], ((1, 2), (3, 4), (5, 6)))] == [1, 1, 1, 1, 3]
    # The scenario and a sensor host (from the scenario's dict) count alike.
    for s in (Scenario(), Scenario(targets=((100.0, 100.0), (200.0, 50.0)))):
        assert s.channels == channel_count(s.to_dict().get("targets")) == len(s.target_points)
