"""Properties of the vectorised gossip (Eq. 4, Algorithm 1) and the closed form (Eq. 2)."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from sensor_agent.gossip import (PLAUSIBILITY_SLACK, Links, _beta_sums, beta_of, closed_form, edge_weights,
                                 gossip_step, interaction_matrix, plausible_links, rate_bound)


def random_network(rng, n, p=0.15, d_bar=None, symmetric=True):
    a = rng.random((n, n)) < p
    if symmetric:
        a = np.triu(a, 1)
        a = a | a.T
    np.fill_diagonal(a, False)
    if d_bar is not None:
        for i in range(n):
            idx = np.flatnonzero(a[i])
            a[i, idx[d_bar:]] = False
    return sp.csr_matrix(a.astype(np.int8))


@given(seed=st.integers(0, 10_000), gossip=st.sampled_from(["biased", "unbiased"]),
       weighting=st.sampled_from(["beta", "degree"]))
@settings(max_examples=40, deadline=None)
def test_interaction_matrix_is_row_stochastic_and_nonnegative(seed, gossip, weighting):
    rng = np.random.default_rng(seed)
    n, d_bar = 30, 6
    adj = random_network(rng, n, d_bar=d_bar)
    belief = rng.random(n)
    pi = interaction_matrix(belief, adj, d_bar=d_bar, gossip=gossip, weighting=weighting).toarray()
    assert (pi >= -1e-15).all()
    assert_allclose(pi.sum(axis=1), 1.0, atol=1e-12)


def test_biased_keeps_only_strictly_higher_neighbours():
    adj = sp.csr_matrix(np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]], dtype=np.int8))
    belief = np.array([0.5, 0.5, 0.9])
    pi = interaction_matrix(belief, adj, d_bar=2, gossip="biased").toarray()
    b = beta_of(2)
    # Sensor 0 ignores the equal sensor 1 and listens to 2; sensor 2 has nobody higher.
    assert_allclose(pi, [[1 - b, 0, b], [0, 1 - b, b], [0, 0, 1]])


def test_degree_weighting_uses_one_over_degree():
    adj = sp.csr_matrix(np.array([[0, 1, 1], [1, 0, 0], [1, 0, 0]], dtype=np.int8))
    belief = np.array([0.1, 0.5, 0.9])
    pi = interaction_matrix(belief, adj, d_bar=5, gossip="biased", weighting="degree").toarray()
    assert_allclose(pi[0], [0.0, 0.5, 0.5])
    assert_allclose(pi[1], [0.0, 1.0, 0.0])


def test_unbiased_is_identity_minus_beta_laplacian():
    rng = np.random.default_rng(3)
    adj = random_network(rng, 20, d_bar=5)
    a = adj.toarray().astype(float)
    lap = np.diag(a.sum(axis=1)) - a
    pi = interaction_matrix(rng.random(20), adj, d_bar=5, gossip="unbiased").toarray()
    assert_allclose(pi, np.eye(20) - beta_of(5) * lap, atol=1e-15)


@given(seed=st.integers(0, 10_000), gossip=st.sampled_from(["biased", "unbiased"]))
@settings(max_examples=30, deadline=None)
def test_step_equals_matrix_form(seed, gossip):
    rng = np.random.default_rng(seed)
    n, d_bar, theta = 25, 5, 0.2
    adj = random_network(rng, n, d_bar=d_bar)
    belief = rng.random(n)
    chi = rng.random(n) < 0.1
    pi = interaction_matrix(belief, adj, d_bar=d_bar, gossip=gossip)
    expected = (1 - theta) * (pi @ belief) + theta * chi
    assert_allclose(gossip_step(belief, chi, adj, theta=theta, d_bar=d_bar, gossip=gossip), expected,
                    atol=1e-14)


@given(seed=st.integers(0, 10_000), theta=st.floats(0.01, 0.99))
@settings(max_examples=30, deadline=None)
def test_beliefs_stay_in_unit_interval(seed, theta):
    rng = np.random.default_rng(seed)
    n = 30
    belief = np.zeros(n)
    for _ in range(20):
        adj = random_network(rng, n, d_bar=6)
        belief = gossip_step(belief, rng.random(n) < 0.1, adj, theta=theta, d_bar=6)
        assert ((belief >= 0) & (belief <= 1 + 1e-12)).all()


def test_unbiased_gossip_on_frozen_network_converges_to_closed_form():
    rng = np.random.default_rng(7)
    n, d_bar, theta = 40, 8, 0.1
    adj = random_network(rng, n, p=0.2, d_bar=d_bar)
    chi = np.zeros(n)
    chi[[3, 17]] = 1.0
    belief = np.zeros(n)
    for _ in range(600):
        belief = gossip_step(belief, chi.astype(bool), adj, theta=theta, d_bar=d_bar, gossip="unbiased")
    pi = interaction_matrix(belief, adj, d_bar=d_bar, gossip="unbiased")
    assert_allclose(belief, closed_form(pi, chi, theta), rtol=1e-10, atol=1e-12)


def test_closed_form_is_a_convex_combination_of_chi():
    rng = np.random.default_rng(2)
    adj = random_network(rng, 15, d_bar=4)
    pi = interaction_matrix(np.zeros(15), adj, d_bar=4, gossip="unbiased")
    nu = closed_form(pi, np.ones(15), 0.3)
    assert_allclose(nu, 1.0)  # Remark 2.1.2: the weights theta (1 - theta)^k sum to one


def test_biased_gradient_points_to_the_detecting_sensor_on_a_chain():
    # A path graph 0 - 1 - ... - 9, sensor 9 detects: beliefs must increase along the chain.
    n = 10
    a = np.zeros((n, n), dtype=np.int8)
    for i in range(n - 1):
        a[i, i + 1] = a[i + 1, i] = 1
    adj = sp.csr_matrix(a)
    chi = np.zeros(n, dtype=bool)
    chi[-1] = True
    belief = np.zeros(n)
    for _ in range(400):
        belief = gossip_step(belief, chi, adj, theta=0.02, d_bar=2)
    assert (np.diff(belief) > 0).all()


def test_isolated_undetecting_sensor_decays():
    adj = sp.csr_matrix((2, 2), dtype=np.int8)
    out = gossip_step(np.array([0.5, 0.2]), np.array([False, True]), adj, theta=0.1, d_bar=3)
    assert_array_equal(out, [0.9 * 0.5, 0.9 * 0.2 + 0.1])


@pytest.mark.parametrize("kwargs, match", [
    (dict(theta=0.0), r"theta: must be in \(0, 1\)"),
    (dict(theta=1.0), r"theta: must be in \(0, 1\)"),
    (dict(d_bar=0), r"d_bar: must be an integer >= 1"),
    (dict(gossip="random"), r"gossip: must be 'biased' or 'unbiased'"),
    (dict(weighting="x"), r"weighting: must be 'beta' or 'degree'"),
])
def test_bad_arguments_are_named(kwargs, match):
    adj = sp.csr_matrix((3, 3), dtype=np.int8)
    args = dict(theta=0.5, d_bar=2, gossip="biased", weighting="beta") | kwargs
    with pytest.raises(ValueError, match=match):
        gossip_step(np.zeros(3), np.zeros(3, dtype=bool), adj, **args)


def test_shape_errors_are_named():
    with pytest.raises(ValueError, match=r"adjacency: expected shape \(3, 3\)"):
        gossip_step(np.zeros(3), np.zeros(3, dtype=bool), sp.csr_matrix((4, 4)), theta=0.5, d_bar=2)
    with pytest.raises(ValueError, match=r"detected: expected shape \(3,\)"):
        gossip_step(np.zeros(3), np.zeros(2, dtype=bool), sp.csr_matrix((3, 3)), theta=0.5, d_bar=2)
    with pytest.raises(ValueError, match="more than d_bar=1"):
        gossip_step(np.zeros(3), np.zeros(3, dtype=bool), sp.csr_matrix(np.ones((3, 3)) - np.eye(3)),
                    theta=0.5, d_bar=1)


# ----------------------------------------------------------------------
# Links: the world's CSR structure, handed to the update without a scipy matrix.

@given(seed=st.integers(0, 10_000), gossip=st.sampled_from(["biased", "unbiased"]),
       weighting=st.sampled_from(["beta", "degree"]), theta=st.sampled_from([0.02, 0.3]))
@settings(max_examples=40, deadline=None)
def test_links_give_the_update_of_the_matrix_bit_for_bit(seed, gossip, weighting, theta):
    rng = np.random.default_rng(seed)
    n, d_bar = 35, 6
    adj = random_network(rng, n, p=rng.uniform(0.02, 0.3), d_bar=d_bar, symmetric=bool(seed % 2))
    links = Links.from_matrix(adj)
    # Quantised beliefs make ties (equal neighbours are not "higher") common.
    belief = np.round(rng.random(n), 1) if seed % 3 == 0 else rng.random(n)
    chi = rng.random(n) < 0.1
    kw = dict(d_bar=d_bar, gossip=gossip, weighting=weighting)
    assert_array_equal(gossip_step(belief, chi, links, theta=theta, **kw),
                       gossip_step(belief, chi, adj, theta=theta, **kw))
    for a, b in zip(edge_weights(belief, links, **kw), edge_weights(belief, adj, **kw)):
        assert_array_equal(a, b)
    assert_array_equal(interaction_matrix(belief, links, **kw).toarray(),
                       interaction_matrix(belief, adj, **kw).toarray())


@given(seed=st.integers(0, 10_000))
@settings(max_examples=30, deadline=None)
def test_plausible_links_keeps_the_kind_and_the_result(seed):
    rng = np.random.default_rng(seed)
    n = 30
    adj = random_network(rng, n, p=0.2, d_bar=8)
    belief, cmax = rng.random(n), rng.random(n) * 0.5
    out_m, max_m, rej_m = plausible_links(belief, adj, cmax, theta=0.2)
    out_l, max_l, rej_l = plausible_links(belief, Links.from_matrix(adj), cmax, theta=0.2)
    assert isinstance(out_l, Links) and sp.issparse(out_m)
    assert_array_equal(out_l.tocsr().toarray(), out_m.toarray())
    assert_array_equal(max_l, max_m)
    assert rej_l == rej_m
    # The trusted Links it builds is consistent: re-validating it changes nothing.
    again = Links(out_l.indptr, out_l.indices, rows=out_l.rows, degree=out_l.degree)
    assert_array_equal(again.rows, out_l.rows)


def test_links_round_trip_and_derived_arrays():
    a = np.array([[0, 1, 1, 0], [1, 0, 0, 0], [0, 0, 0, 0], [1, 1, 1, 0]], dtype=np.int8)
    links = Links.from_matrix(sp.csr_matrix(a))
    assert links.shape == (4, 4) and links.nnz == 6 and links.n == 4
    assert_array_equal(links.rows, [0, 0, 1, 3, 3, 3])
    assert_array_equal(links.degree, [2, 1, 0, 3])
    assert_array_equal(links.tocsr().toarray(), a)
    assert links.tocsr().has_sorted_indices
    # Unsorted and duplicated entries in the matrix: sorted, and a duplicate is one link.
    messy = sp.csr_matrix((np.ones(4), np.array([1, 0, 1, 0]), np.array([0, 3, 4])), shape=(2, 2))
    clean = Links.from_matrix(messy)
    assert_array_equal(clean.indptr, [0, 2, 3])
    assert_array_equal(clean.indices, [0, 1, 0])


@pytest.mark.parametrize("indptr, indices, kw, match", [
    ([0, 1], [0.5], {}, r"indices: expected a 1-D integer array"),
    ([[0, 1]], [0], {}, r"indptr: expected a 1-D integer array"),
    ([1, 1], [0], {}, r"indptr: must run from 0 to len\(indices\) = 1"),
    ([0, 2], [0], {}, r"indptr: must run from 0 to len\(indices\) = 1"),
    ([0, 2, 1, 2], [1, 2], {}, r"indptr: must not decrease"),
    ([0, 1, 1], [2], {}, r"indices: must be in \[0, 2\)"),
    ([0, 2, 2], [1, 1], {}, r"indices: each row must list its neighbours in strictly ascending order"),
    ([0, 2, 2], [1, 0], {}, r"indices: each row must list its neighbours in strictly ascending order"),
    ([0, 1, 2], [1, 0], {"rows": np.array([0, 0])}, r"rows: must be the row of each entry"),
    ([0, 1, 2], [1, 0], {"degree": np.array([2, 0])}, r"degree: must be the row lengths"),
])
def test_bad_links_are_named(indptr, indices, kw, match):
    with pytest.raises(ValueError, match=match):
        Links(np.asarray(indptr), np.asarray(indices), **kw)


def test_a_new_row_may_start_lower():
    links = Links(np.array([0, 1, 2]), np.array([1, 0]))
    assert_array_equal(links.rows, [0, 1])


def test_links_errors_in_the_update_are_named():
    links = Links(np.array([0, 2, 3, 4]), np.array([1, 2, 0, 0]))
    with pytest.raises(ValueError, match=r"adjacency: expected shape \(4, 4\), got \(3, 3\)"):
        gossip_step(np.zeros(4), np.zeros(4, dtype=bool), links, theta=0.5, d_bar=2)
    with pytest.raises(ValueError, match="a sensor has 2 neighbours, more than d_bar=1"):
        gossip_step(np.zeros(3), np.zeros(3, dtype=bool), links, theta=0.5, d_bar=1)
    # Degree weighting has no bound to check.
    gossip_step(np.zeros(3), np.zeros(3, dtype=bool), links, theta=0.5, d_bar=1, weighting="degree")
    with pytest.raises(ValueError, match="adjacency: expected a scipy.sparse matrix or Links, got list"):
        gossip_step(np.zeros(3), np.zeros(3, dtype=bool), [[0]], theta=0.5, d_bar=1)
    with pytest.raises(ValueError, match=r"adjacency: expected a square scipy.sparse matrix"):
        Links.from_matrix(sp.csr_matrix((2, 3)))


@pytest.mark.parametrize("d_bar", [1, 2, 5, 11, 12, 40])
def test_beta_sums_are_what_bincount_accumulates(d_bar):
    counts = np.arange(d_bar + 1)
    rows = np.repeat(counts, counts)
    summed = np.bincount(rows, weights=np.full(rows.size, beta_of(d_bar)), minlength=d_bar + 1)
    assert_array_equal(_beta_sums(d_bar), summed)


def test_edge_weights_never_hand_out_the_links_arrays():
    links = Links(np.array([0, 1, 2]), np.array([1, 0]))
    rows, cols, _ = edge_weights(np.zeros(2), links, d_bar=2, gossip="unbiased")
    rows[:] = 7
    cols[:] = 7
    assert_array_equal(links.rows, [0, 1])
    assert_array_equal(links.indices, [1, 0])


def test_a_checked_links_bounds_its_rows_by_their_longest():
    assert Links(np.array([0, 2, 3, 4]), np.array([1, 2, 0, 0])).degree_bound == 2
    assert Links(np.array([0, 0]), np.array([], dtype=np.intp)).degree_bound == 0
    # A bound given with check=True is not trusted: it is recomputed.
    assert Links(np.array([0, 2, 3, 4]), np.array([1, 2, 0, 0]), degree_bound=1).degree_bound == 2



# ----------------------------------------------------------------------
# Several targets: K channels over one network.

@given(seed=st.integers(0, 10_000), k=st.integers(1, 5), gossip=st.sampled_from(["biased", "unbiased"]),
       weighting=st.sampled_from(["beta", "degree"]), theta=st.sampled_from([0.02, 0.3]),
       use_links=st.booleans(), epochs=st.integers(1, 6))
@settings(max_examples=60, deadline=None)
def test_k_channels_equal_k_single_channel_runs_bit_for_bit(seed, k, gossip, weighting, theta, use_links, epochs):
    rng = np.random.default_rng(seed)
    n, d_bar = 30, 5
    kw = dict(d_bar=d_bar, gossip=gossip, weighting=weighting, theta=theta)
    # Quantised beliefs make ties common; several epochs over changing networks.
    belief = np.round(rng.random((n, k)), 1) if seed % 3 == 0 else rng.random((n, k))
    single = [belief[:, c].copy() for c in range(k)]
    for _ in range(epochs):
        adj = random_network(rng, n, p=rng.uniform(0.02, 0.3), d_bar=d_bar, symmetric=bool(seed % 2))
        net = Links.from_matrix(adj) if use_links else adj
        chi = rng.random((n, k)) < 0.15
        belief = gossip_step(belief, chi, net, **kw)
        single = [gossip_step(single[c], chi[:, c], net, **kw) for c in range(k)]
        assert belief.shape == (n, k)
        assert_array_equal(belief, np.column_stack(single))


def test_channels_are_checked_like_one():
    adj = random_network(np.random.default_rng(0), 10, d_bar=3)
    with pytest.raises(ValueError, match=r"detected: expected shape \(10, 2\), got \(10,\)"):
        gossip_step(np.zeros((10, 2)), np.zeros(10, bool), adj, theta=0.1, d_bar=3)
    with pytest.raises(ValueError, match=r"adjacency: expected shape \(9, 9\), got \(10, 10\)"):
        gossip_step(np.zeros((9, 2)), np.zeros((9, 2), bool), adj, theta=0.1, d_bar=3)


def test_free_links_skip_the_bound_and_raise_the_credible_max():
    # 0 <- 1 (0.9, above the bound), 0 <- 2 (0.05): freeing the first keeps it and lifts 0's credible max.
    links = Links(np.array([0, 2, 2, 2]), np.array([1, 2]))
    belief, cmax = np.array([0.0, 0.9, 0.05]), np.zeros(3)
    kept, new_max, rejected = plausible_links(belief, links, cmax, theta=0.02)
    assert (kept.indices.tolist(), rejected, new_max[0]) == ([], 2, 0.0)
    kept, new_max, rejected = plausible_links(belief, links, cmax, theta=0.02, free=np.array([True, False]))
    assert (kept.indices.tolist(), rejected, new_max[0]) == ([1], 1, 0.9)
    with pytest.raises(ValueError, match=r"free: expected shape \(2,\), got \(1,\)"):
        plausible_links(belief, links, cmax, theta=0.02, free=np.array([True]))


@given(credible_max=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20), theta=st.floats(1e-3, 1 - 1e-3))
@settings(max_examples=50, deadline=None)
def test_the_rate_bound_of_one_sensor_is_its_element_of_the_vector(credible_max, theta):
    """One sensor's float and the swarm's array give the same bits, and it is the bound plausible_links applies."""
    vector = rate_bound(np.array(credible_max), theta)
    assert [float(rate_bound(c, theta)) for c in credible_max] == vector.tolist()
    assert vector.tolist() == [((1 - theta) * c + theta) * (1 + PLAUSIBILITY_SLACK) for c in credible_max]
    heard = Links(np.array([0, 1, 1]), np.array([1]))  # sensor 0 hears sensor 1
    for c, bound in zip(credible_max, vector):
        for claim, rejected in ((bound, 0), (np.nextafter(bound, 2.0), 1)):  # at the bound, and one float above
            if claim <= 1.0:
                assert plausible_links(np.array([0.0, claim]), heard, np.array([c, 0.0]), theta=theta)[2] == rejected
