"""The second-source rule (sensors) and the clipping (robot) of the robust option."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sensor_agent.gossip import PLAUSIBILITY_SLACK, Links
from sensor_agent.trust import (DETECTION_MEMORY, SPARSE_HEARING, clipped_beliefs, corroboration_ratio, grounded_claims,
                                near_target, rho_star, second_source_ok, second_sourced_links, sparse_listener)


def test_rho_star_is_the_steady_share_of_a_listener():
    theta, d_bar = 0.02, 10
    rho, beta = rho_star(theta, d_bar), 1.0 / (d_bar + 1)
    nu = 0.0
    for _ in range(2000):  # a sensor hearing a constant 0.5 under biased gossip
        nu = (1 - theta) * ((1 - beta) * nu + beta * 0.5)
    assert_allclose(nu, rho * 0.5, rtol=1e-9)
    assert_allclose(corroboration_ratio(theta, d_bar), rho / 2)


def test_a_listener_kept_at_the_bound_does_not_rise():
    # At 1/rho* times its own belief, what a lone liar may claim, a listener stays where it is.
    theta, d_bar = 0.02, 10
    beta = 1.0 / (d_bar + 1)
    nu = 0.2
    assert_allclose((1 - theta) * ((1 - beta) * nu + beta * nu / rho_star(theta, d_bar)), nu, rtol=1e-12)


def test_the_top_claim_needs_a_second_source():
    # One receiver (own 0.1) hears 0.9, 0.5, 0.05: 0.9 is more than 1/rho* times the 0.5 behind it.
    rows = np.zeros(3, dtype=np.intp)
    rho = rho_star(0.02, 10)
    ok = second_source_ok(np.array([0.9, 0.5, 0.05]), rows, np.array([0.1]), np.array([False]), theta=0.02,
                          d_bar=10)
    assert ok.tolist() == [False, True, True]
    ok = second_source_ok(np.array([0.5 / rho, 0.5]), rows[:2], np.array([0.1]), np.array([False]),
                          theta=0.02, d_bar=10)
    assert ok.tolist() == [True, True]
    # Two equal claims corroborate each other; a receiver that detected lately hears everything.
    assert second_source_ok(np.array([0.9, 0.9]), rows[:2], np.zeros(1), np.array([False]), theta=0.02,
                            d_bar=10).all()
    assert second_source_ok(np.array([0.9]), rows[:1], np.zeros(1), np.array([True]), theta=0.02, d_bar=10).all()


def test_rows_are_judged_apart_and_the_links_keep_their_order():
    # 0 <- 1, 2 ; 1 <- 0 ; 2 <- 0, 1
    links = Links(np.array([0, 2, 3, 5]), np.array([1, 2, 0, 0, 1]))
    belief = np.array([0.0, 0.8, 0.0])
    kept, grounded, dropped = second_sourced_links(belief, links, np.zeros(3, dtype=bool), theta=0.02, d_bar=10)
    # Sensor 1's lone 0.8 is dropped by 0 and by 2 (nobody else believes it); the zeros pass, grounded.
    assert dropped == 2
    assert grounded.tolist() == [True, True, True]
    assert_array_equal(kept.indptr, [0, 1, 2, 3])
    assert_array_equal(kept.indices, [2, 0, 0])
    assert_array_equal(kept.rows, [0, 1, 2])


def test_under_capped_a_lone_claim_is_heard_as_the_cap_and_not_grounded():
    from sensor_agent.gossip import gossip_step, plausible_links
    from sensor_agent.trust import LONE_CLAIM_CAP

    # The network above: sensor 1's lone 0.8 is kept at 0 and at 2, heard as the cap; nothing is dropped.
    links = Links(np.array([0, 2, 3, 5]), np.array([1, 2, 0, 0, 1]))
    belief = np.array([0.0, 0.8, 0.0])
    kept, grounded, capped = second_sourced_links(belief, links, np.zeros(3, dtype=bool), theta=0.02, d_bar=10,
                                                  lone_cap=LONE_CLAIM_CAP)
    assert capped == 2
    assert_array_equal(kept.indices, links.indices)
    assert_array_equal(kept.heard, [LONE_CLAIM_CAP, 0.0, 0.0, 0.0, LONE_CLAIM_CAP])
    assert grounded.tolist() == [False, True, True, True, False]
    # The cap is below any rate bound (theta), so it passes; the receivers take the cap, not 0.8.
    kept, cmax, rejected = plausible_links(belief, kept, np.zeros(3), theta=0.02, free=grounded)
    assert rejected == 0 and cmax.tolist() == [LONE_CLAIM_CAP, 0.8, LONE_CLAIM_CAP]
    after = gossip_step(belief, np.zeros(3, dtype=bool), kept, theta=0.02, d_bar=10)
    beta = 1.0 / 11
    assert_allclose(after[[0, 2]], 0.98 * beta * LONE_CLAIM_CAP)
    # A receiver that detected lately, or a claim a second believer explains, is heard as it is.
    kept, _, capped = second_sourced_links(belief, links, np.array([True, False, False]), theta=0.02, d_bar=10,
                                           lone_cap=LONE_CLAIM_CAP)
    assert capped == 1 and kept.heard.tolist() == [0.8, 0.0, 0.0, 0.0, LONE_CLAIM_CAP]
    # A claim at or under the cap is never changed.
    low = np.array([0.0, LONE_CLAIM_CAP / 2, 0.0])
    kept, _, capped = second_sourced_links(low, links, np.zeros(3, dtype=bool), theta=0.02, d_bar=10,
                                           lone_cap=LONE_CLAIM_CAP)
    assert_array_equal(kept.heard, low[links.indices])
    with pytest.raises(ValueError, match=r"lone_cap: must be in \[0, 1\], got -0.1"):
        second_sourced_links(belief, links, np.zeros(3, dtype=bool), theta=0.02, d_bar=10, lone_cap=-0.1)


def test_capped_has_no_sparse_listeners():
    from sensor_agent.trust import LONE_CLAIM_CAP, trust_rule

    rule = trust_rule("capped")
    assert (rule.detection_memory, rule.lone_cap) == (DETECTION_MEMORY, LONE_CLAIM_CAP)
    assert not sparse_listener(np.array([0, 1]), 100, rule).any()  # one neighbour in 100 epochs: still strict
    assert trust_rule("second_source").lone_cap == trust_rule("heard").lone_cap == 0.0


def test_links_refuse_heard_values_of_another_shape():
    with pytest.raises(ValueError, match=r"heard: expected shape \(2,\), got \(3,\)"):
        Links(np.array([0, 1, 2]), np.array([1, 0]), heard=np.zeros(3))


def test_a_pair_that_stands_alone_is_not_grounded():
    # Two equal claims far above the receiver's own belief and everything else it hears vouch for each other
    # (they pass the second-source rule) but neither is grounded: they keep the rate bound.
    rows = np.zeros(3, dtype=np.intp)
    own = np.array([0.1])
    pair = np.array([0.9, 0.9, 0.05])
    assert second_source_ok(pair, rows, own, np.array([False]), theta=0.02, d_bar=10).all()
    assert grounded_claims(pair, rows, own, theta=0.02, d_bar=10).tolist() == [False, False, True]


def test_a_claim_is_grounded_by_a_chain_to_a_third_value_or_the_receiver():
    rho = rho_star(0.02, 10)
    rows = np.zeros(3, dtype=np.intp)
    # 0.5 -> 0.5 rho -> 0.5 rho^2: each backed by the next; the lowest by the one above it, which the lowest
    # backs in turn through the third claim (a gradient, as an honest field is heard).
    chain = np.array([0.5, 0.5 * rho, 0.5 * rho ** 2])
    assert grounded_claims(chain, rows, np.zeros(1), theta=0.02, d_bar=10).all()
    # A claim within 1/rho* of the receiver's own belief needs nothing else.
    assert grounded_claims(np.array([0.5]), rows[:1], np.array([0.5 * rho]), theta=0.02, d_bar=10).all()
    # Two of them: the pair is grounded by the receiver's own belief.
    assert grounded_claims(np.array([0.5, 0.5 * rho]), rows[:2], np.array([0.5 * rho * rho]), theta=0.02,
                           d_bar=10).all()
    # Above 1/rho* of its voucher, or with an ungrounded voucher, not.
    assert not grounded_claims(np.array([0.5, 0.5 * rho * 0.99]), rows[:2], np.array([0.5 * rho ** 2 * 0.99]),
                               theta=0.02, d_bar=10)[0]


def test_grounding_is_per_row_and_matches_a_direct_count():
    rng = np.random.default_rng(4)
    rho = rho_star(0.02, 10)
    for _ in range(200):
        rows = np.sort(rng.integers(0, 4, size=rng.integers(0, 9)))
        heard = rng.choice([0.0, 0.3, 0.3 * rho, 0.3 * rho ** 2, 0.9, 1.0], size=rows.size)
        own = rng.choice([0.0, 0.2, 0.5], size=4)
        got = grounded_claims(heard, rows, own, theta=0.02, d_bar=10)
        for j in range(rows.size):
            mine = np.flatnonzero((rows == rows[j]) & (np.arange(rows.size) != j))
            o = own[rows[j]]

            def backed(value, by):  # value <= by / rho*, with the rule's slack
                return value <= by / rho * (1 + 1e-9)

            def grounded_voucher(k):
                third = [heard[m] for m in mine if m != k]
                return backed(heard[k], max([o] + third))
            want = backed(heard[j], o) or any(backed(heard[j], heard[k]) and grounded_voucher(k) for k in mine)
            assert got[j] == want, (heard, rows, own, j)


def test_second_source_arguments_are_checked():
    with pytest.raises(ValueError, match=r"rows: expected shape \(2,\), got \(1,\)"):
        second_source_ok(np.zeros(2), np.zeros(1, dtype=np.intp), np.zeros(1), np.zeros(1, dtype=bool),
                         theta=0.02, d_bar=3)
    with pytest.raises(ValueError, match=r"rows: must be ascending receivers in \[0, 1\)"):
        second_source_ok(np.zeros(2), np.array([0, 1]), np.zeros(1), np.zeros(1, dtype=bool), theta=0.02, d_bar=3)
    with pytest.raises(ValueError, match=r"near_target: expected shape \(1,\)"):
        second_source_ok(np.zeros(1), np.zeros(1, dtype=np.intp), np.zeros(1), np.zeros(2, dtype=bool),
                         theta=0.02, d_bar=3)
    with pytest.raises(ValueError, match=r"own: expected shape \(N,\)"):
        grounded_claims(np.zeros(1), np.zeros(1, dtype=np.intp), np.zeros((1, 1)), theta=0.02, d_bar=3)
    with pytest.raises(ValueError, match="theta: must be in"):
        rho_star(1.0, 3)
    with pytest.raises(ValueError, match="d_bar: must be an integer >= 1"):
        rho_star(0.02, 0)


def test_the_robot_flattens_a_lone_spike_and_keeps_an_honest_peak():
    pts = np.array([[0.0, 0.0], [30.0, 0.0], [60.0, 0.0], [200.0, 0.0], [215.0, 0.0], [400.0, 0.0]])
    # An honest peak at 0 with listeners near it; a liar at 200 among unbelievers; a lone sensor at 400, which
    # no heard neighbourhood can judge and which is kept as heard.
    beliefs = np.array([0.6, 0.45, 0.3, 1.0, 0.01, 0.2])
    got = clipped_beliefs(pts, beliefs, theta=0.02, d_bar=10, sensor_range=50.0)
    ratio = corroboration_ratio(0.02, 10)
    assert_allclose(got, [0.6, 0.45, 0.3, 0.01 / ratio, 0.01, 0.2])
    assert np.all(got <= beliefs)
    with pytest.raises(ValueError, match=r"beliefs: expected shape \(6,\), got \(5,\)"):
        clipped_beliefs(pts, beliefs[:5], theta=0.02, d_bar=10, sensor_range=50.0)
    with pytest.raises(ValueError, match=r"points: expected shape \(M, 2\), got \(6,\)"):
        clipped_beliefs(pts[:, 0], beliefs, theta=0.02, d_bar=10, sensor_range=50.0)


def test_a_sparse_listener_is_one_that_hears_fewer_than_the_bound_on_average():
    epochs = 10
    below = int(np.ceil(SPARSE_HEARING * epochs)) - 1
    got = sparse_listener(np.array([0, below, below + 1, 100]), epochs)
    assert got.tolist() == [True, True, False, False]
    # One sensor's count, as a node holds it, decides as its row of the vector does.
    assert [bool(sparse_listener(h, epochs)) for h in (0, below, below + 1, 100)] == got.tolist()


def test_sparse_listener_arguments_are_checked():
    with pytest.raises(ValueError, match="epochs: must be an integer >= 1, got 0"):
        sparse_listener(np.zeros(2, dtype=int), 0)
    with pytest.raises(ValueError, match="heard_total: must be integers >= 0"):
        sparse_listener(np.array([1.5]), 3)
    with pytest.raises(ValueError, match="heard_total: must be integers >= 0"):
        sparse_listener(np.array([-1]), 3)


def test_near_target_is_a_recent_detection_per_channel_or_a_sparse_listener_on_every_channel():
    epoch = 20
    heard = np.array([100, 100, 0])  # sensor 2 is a sparse listener
    last = np.array([[epoch - DETECTION_MEMORY + 1, epoch - DETECTION_MEMORY],
                     [-DETECTION_MEMORY, epoch],
                     [-DETECTION_MEMORY, -DETECTION_MEMORY]])
    got = near_target(epoch, last, heard)
    assert got.tolist() == [[True, False], [False, True], [True, True]]
    # One channel (N,) and one sensor's integers, as a node holds them, decide as their column and row do.
    assert near_target(epoch, last[:, 0], heard).tolist() == got[:, 0].tolist()
    assert [[bool(near_target(epoch, int(last[i, k]), int(heard[i]))) for k in range(2)] for i in range(3)] \
        == got.tolist()


def test_near_target_arguments_are_checked():
    with pytest.raises(ValueError, match="epochs: must be an integer >= 1, got 0"):
        near_target(0, np.zeros(2, dtype=int), np.zeros(2, dtype=int))
    with pytest.raises(ValueError, match=r"heard_total: expected shape \(2,\), got \(\)"):
        near_target(3, np.zeros((2, 2), dtype=int), 4)


def test_both_trust_bounds_use_the_one_slack():
    import sensor_agent.trust as trust

    assert not hasattr(trust, "_SLACK") and trust.PLAUSIBILITY_SLACK is PLAUSIBILITY_SLACK
    # A claim just inside the slack passes the second-source bound; one just outside does not.
    bound = 0.1 / rho_star(0.1, 4)
    inside, outside = bound * (1.0 + PLAUSIBILITY_SLACK), bound * (1.0 + 3 * PLAUSIBILITY_SLACK)
    ok = second_source_ok(np.array([0.1, inside, 0.1, outside]), np.array([0, 0, 1, 1]), np.zeros(2),
                          np.zeros(2, dtype=bool), theta=0.1, d_bar=4)
    assert ok.tolist() == [True, True, True, False]


def test_the_trust_rules_and_their_one_line_complaint():
    import sensor_agent.trust as trust
    from sensor_agent.trust import TRUST_RULES, trust_rule

    assert TRUST_RULES == ("second_source", "heard", "capped")
    old = trust_rule("second_source")
    assert (old.detection_memory, old.sparse_hearing, old.prior_epochs) == (DETECTION_MEMORY, SPARSE_HEARING, 0)
    new = trust_rule("heard")
    assert (new.detection_memory, new.sparse_hearing, new.prior_epochs, new.prior_hearing) == (DETECTION_MEMORY, 3.0,
                                                                                               50, 4)
    with pytest.raises(ValueError, match="trust: must be one of second_source, heard, capped, got 'strict'"):
        trust_rule("strict")
    # second_source reads the module's constants when asked (what a test that moves them relies on).
    assert trust.trust_rule("second_source").sparse_hearing is trust.SPARSE_HEARING


def test_under_heard_a_listener_is_sparse_once_its_hearing_outweighs_the_prior():
    from sensor_agent.trust import trust_rule

    heard = trust_rule("heard")  # sparse iff total + 4 * 50 < 3 * (k + 50)
    one = [bool(sparse_listener(k, k, heard)) for k in (1, 25, 26, 200)]  # one neighbour per epoch
    assert one == [False, False, True, True]
    assert not sparse_listener(250, 100, heard) and sparse_listener(250, 101, heard)  # 2.5 a epoch: after 100
    assert not sparse_listener(4 * 10_000, 10_000, heard)  # a dense swarm's 4 a epoch: never
    # Without the prior, one neighbour per epoch is sparse from the first epoch, as under second_source.
    assert sparse_listener(1, 1) and sparse_listener(1, 1, trust_rule("second_source"))
    assert sparse_listener(np.array([1, 27, 28]), 26, heard).tolist() == [True, True, False]


def test_near_target_follows_the_rule_it_is_given():
    from sensor_agent.trust import NEVER_DETECTED, trust_rule

    last = np.array([NEVER_DETECTED, 20])
    heard_total = np.array([26, 26 * 5])
    # Epoch 26, one neighbour a epoch for sensor 0: sparse under both rules; sensor 1 hears 5 and detected now.
    assert near_target(26, last, heard_total, trust_rule("heard")).tolist() == [True, True]
    assert near_target(20, last, np.array([20, 100]), trust_rule("heard")).tolist() == [False, True]
    assert near_target(20, last, np.array([20, 100])).tolist() == [True, True]
