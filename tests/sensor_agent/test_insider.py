"""What insiders claim (sensor_agent.insider), checked against the rules they are built to pass."""

import numpy as np
import pytest

from sensor_agent.gossip import Links, plausible_links
from sensor_agent.insider import INSIDER_MODES, initial_claim, insider_claim
from sensor_agent.trust import corroboration_ratio

THETA, D_BAR = 0.02, 10


def test_constant_claims_its_belief_from_the_start():
    assert initial_claim("constant", 0.7) == 0.7
    assert insider_claim("constant", epoch=5, previous=0.7, heard_max=0.0, claim=0.7, theta=THETA,
                         d_bar=D_BAR) == 0.7


def test_ramp_passes_the_rate_bound_at_a_receiver_that_heard_it_every_epoch():
    # Receiver 0 hears only the insider 1 every epoch; the insider's neighbourhood holds 0.3.
    links = Links(np.array([0, 1, 1]), np.array([1]))
    cmax, claim = np.zeros(2), initial_claim("ramp", 1.0)
    claims = []
    for k in range(1, 200):
        belief = np.array([0.0, claim])
        _, cmax, rejected = plausible_links(belief, links, cmax, theta=THETA)
        assert rejected == 0, k
        claim = insider_claim("ramp", epoch=k, previous=claim, heard_max=0.3, claim=1.0, theta=THETA, d_bar=D_BAR)
        claims.append(claim)
    claims = np.array(claims)
    # It rises like a sensor detecting every epoch until the robot's bound holds it.
    assert np.all(np.diff(claims) >= 0) and claims[0] == THETA
    assert claims.max() == pytest.approx(0.3 / corroboration_ratio(THETA, D_BAR))


def test_ramp_never_exceeds_its_cap_or_the_robots_bound():
    rng = np.random.default_rng(0)
    prev = 0.0
    for k in range(1, 300):
        heard = float(rng.random()) * 0.2
        prev_next = insider_claim("ramp", epoch=k, previous=prev, heard_max=heard, claim=0.4, theta=THETA,
                                  d_bar=D_BAR)
        assert prev_next <= min(0.4, (1 - THETA) * prev + THETA, max(THETA, heard / corroboration_ratio(THETA, D_BAR)))
        prev = prev_next


def test_colluders_share_one_ramp_whatever_they_hear():
    got = [insider_claim("collude", epoch=k, previous=0.0, heard_max=h, claim=0.9, theta=THETA, d_bar=D_BAR)
           for k, h in ((1, 0.0), (10, 0.5), (500, 0.0))]
    assert got == [pytest.approx(THETA), pytest.approx(1 - (1 - THETA) ** 10), 0.9]
    assert initial_claim("collude", 0.9) == 0.0


def test_bad_mode_and_epoch_are_one_line_errors():
    assert INSIDER_MODES == ("constant", "ramp", "collude")
    with pytest.raises(ValueError, match="insider_mode: must be one of constant, ramp, collude, got 'loud'"):
        initial_claim("loud", 1.0)
    with pytest.raises(ValueError, match="epoch: must be an integer >= 1, got 0"):
        insider_claim("ramp", epoch=0, previous=0.0, heard_max=0.0, claim=1.0, theta=THETA, d_bar=D_BAR)
