"""The in-process swarm, the vector twin of N sensors' SensorBelief: same rules, same bits."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st

from sensor_agent.agent import SensorBelief
from sensor_agent.gossip import Links
from sensor_agent.insider import initial_claim, insider_claim
from sensor_agent.swarm import InProcessSwarm


def _links(rng, n, d_bar, density):
    a = np.triu(rng.random((n, n)) < density, 1)
    a = a | a.T
    for i in range(n):
        a[i, np.flatnonzero(a[i])[d_bar:]] = False  # the d_bar cap keeps the lowest ids, as the world does
    return Links.from_matrix(sp.csr_matrix(a.astype(np.int8)))


def _twins_agree(seed, *, n, channels, robust, gossip="biased", weighting="beta", theta=0.2, d_bar=3,
                 insiders=(), mode="constant", claim=1.0, epochs=25, density=0.35, trust="second_source"):
    """Step one InProcessSwarm and N x K SensorBelief side by side (K per sensor, as the node keeps them),
    insiders claiming as the node does; assert the same bits every epoch. Returns the claims dropped."""
    rng = np.random.default_rng(seed)
    swarm = InProcessSwarm(n, theta=theta, d_bar=d_bar, gossip=gossip, weighting=weighting, robust=robust,
                           channels=channels, insider_ids=list(insiders), insider_mode=mode, insider_belief=claim,
                           trust=trust)
    agents = [[SensorBelief(i, theta=theta, d_bar=d_bar, gossip=gossip, weighting=weighting, robust=robust,
                            trust=trust)
               for _ in range(channels)] for i in range(n)]
    for i in insiders:
        for a in agents[i]:
            a.belief = initial_claim(mode, claim)
    shape = (n,) if channels == 1 else (n, channels)
    assert np.array_equal(swarm.belief, np.array([[a.belief for a in row] for row in agents]).reshape(shape))
    rejected = 0
    for k in range(1, epochs + 1):
        links = _links(rng, n, d_bar, density)
        detected = rng.random(shape) < 0.15
        chi = detected.reshape(n, channels)
        previous = np.array([[a.belief for a in row] for row in agents])  # (N, K): what each broadcast
        before = sum(a.rejected_implausible for row in agents for a in row)
        for i, row in enumerate(agents):
            heard = links.indices[links.indptr[i]:links.indptr[i + 1]]
            for c, a in enumerate(row):
                a.step(bool(chi[i, c]), {int(j): float(previous[j, c]) for j in heard})
                if i in insiders:
                    a.belief = insider_claim(mode, epoch=k, previous=float(previous[i, c]),
                                             heard_max=float(previous[heard, c].max()) if heard.size else 0.0,
                                             claim=claim, theta=theta, d_bar=d_bar)
        belief, dropped = swarm.step(k, detected, links)
        scalar = np.array([[a.belief for a in row] for row in agents]).reshape(shape)
        assert belief.shape == shape and belief.tobytes() == scalar.tobytes(), f"epoch {k}"
        assert dropped == sum(a.rejected_implausible for row in agents for a in row) - before, f"epoch {k}"
        rejected += dropped
    return rejected


@given(seed=st.integers(0, 100_000), n=st.integers(2, 12), channels=st.sampled_from([1, 3]),
       robust=st.booleans(), gossip=st.sampled_from(["biased", "unbiased"]),
       weighting=st.sampled_from(["beta", "degree"]), theta=st.sampled_from([0.02, 0.2, 0.8]),
       d_bar=st.integers(1, 4), n_insiders=st.integers(0, 2), mode=st.sampled_from(["constant", "ramp", "collude"]),
       density=st.sampled_from([0.15, 0.5]), trust=st.sampled_from(["second_source", "heard", "capped"]))
@settings(max_examples=80, deadline=None)
def test_the_vector_twin_is_n_scalar_twins_bit_for_bit(seed, n, channels, robust, gossip, weighting, theta, d_bar,
                                                       n_insiders, mode, density, trust):
    _twins_agree(seed, n=n, channels=channels, robust=robust, gossip=gossip, weighting=weighting, theta=theta,
                 d_bar=d_bar, insiders=tuple(range(min(n_insiders, n))), mode=mode, density=density, trust=trust)


@pytest.mark.parametrize("trust", ["second_source", "heard", "capped"])
@pytest.mark.parametrize("channels", [1, 3])
@pytest.mark.parametrize("mode", ["constant", "ramp", "collude"])
def test_the_twins_agree_where_both_robust_rules_drop_claims(channels, mode, trust):
    """The property above is not idle: here insiders lie and the rules drop claims on every channel count."""
    assert _twins_agree(3, n=12, channels=channels, robust=True, theta=0.1, insiders=(4, 5), mode=mode,
                        epochs=40, trust=trust) > 0


@pytest.mark.parametrize("channels", [1, 3])
def test_the_twins_agree_where_the_heard_rule_exempts_more_listeners(channels):
    """A sparse network under ``trust=heard``: the listeners stay strict while the prior outweighs what they heard,
    then more of them are exempt than under ``second_source``; alike in both twins, and the drops differ."""
    common = dict(n=12, channels=channels, robust=True, theta=0.1, insiders=(4,), mode="ramp", epochs=120,
                  density=0.25)
    heard = _twins_agree(5, trust="heard", **common)
    assert heard > 0 and heard != _twins_agree(5, trust="second_source", **common)


@pytest.mark.parametrize("mode", ["ramp", "collude", "constant"])
def test_each_channel_of_the_robust_swarm_with_insiders_is_the_one_channel_swarm(mode):
    """K targets, robust, insiders: every rule (second source, rate bound, the insider's claim) applies to each
    channel's column alone, so channel k is bit for bit the one-target swarm fed that channel's detections."""
    from world_sim.sim.scenario import Scenario
    from world_sim.sim.setup import setup_mission

    s = Scenario(n_sensors=60, area_width=220.0, area_height=220.0, seed=2, targets=((170.0, 90.0), (60.0, 170.0)),
                 robust=True, insiders=3, insider_mode=mode)
    setup = setup_mission(s)
    s, world = setup.scenario, setup.world  # d_bar resolved
    common = dict(theta=s.theta, d_bar=s.d_bar, robust=True, insider_ids=world.insider_ids, insider_mode=mode,
                  insider_belief=s.insider_belief)
    several = InProcessSwarm(s.n_sensors, channels=2, **common)
    ones = [InProcessSwarm(s.n_sensors, channels=1, **common) for _ in range(2)]
    rejected = 0
    for _ in range(80):
        e = world.step_epoch()
        belief, dropped = several.step(e.index, e.detected, e.links)
        alone = [one.step(e.index, e.detected[:, k], e.links) for k, one in enumerate(ones)]
        assert np.array_equal(belief, np.column_stack([b for b, _ in alone]))
        assert dropped == sum(d for _, d in alone)
        rejected += dropped
    claims = belief[world.insider_ids]
    assert rejected > 0 and e.detected.any(axis=0).all(), "both rules and both targets must act"
    # A ramping claim follows what the insider hears on each channel (constant and collude claim alike on all).
    assert mode != "ramp" or (claims[:, 0] != claims[:, 1]).any(), "the channels' claims must differ"


def test_initial_beliefs_are_zero_but_a_constant_insiders_claim():
    swarm = InProcessSwarm(5, theta=0.1, d_bar=2, channels=2, insider_ids=[1, 3], insider_mode="constant",
                           insider_belief=0.7)
    assert swarm.belief.shape == (5, 2)
    assert swarm.belief[[1, 3]].tolist() == [[0.7, 0.7], [0.7, 0.7]] and not swarm.belief[[0, 2, 4]].any()
    assert not InProcessSwarm(5, theta=0.1, d_bar=2, insider_ids=[1], insider_mode="ramp").belief.any()


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_sensors=0), r"n_sensors: must be an integer >= 1, got 0"),
    (dict(theta=1.0), r"theta: must be in \(0, 1\), got 1.0"),
    (dict(d_bar=0), r"d_bar: must be an integer >= 1, got 0"),
    (dict(d_bar=2.0), r"d_bar: must be an integer >= 1, got 2.0"),
    (dict(gossip="loud"), r"gossip: must be 'biased' or 'unbiased', got 'loud'"),
    (dict(weighting="x"), r"weighting: must be 'beta' or 'degree', got 'x'"),
    (dict(channels=0), r"channels: must be an integer >= 1, got 0"),
    (dict(insider_ids=[4]), r"insider_ids: must be sensor ids in \[0, 4\), got \[4\]"),
    (dict(insider_ids=[-1]), r"insider_ids: must be sensor ids in \[0, 4\), got \[-1\]"),
    (dict(insider_belief=1.5), r"insider_belief: must be in \[0, 1\], got 1.5"),
    (dict(insider_mode="sly"), r"insider_mode: must be one of constant, ramp, collude, got 'sly'"),
    (dict(trust="strict"), r"trust: must be one of second_source, heard, capped, got 'strict'"),
])
def test_constructor_errors_name_the_argument(kwargs, match):
    args = dict(n_sensors=4, theta=0.1, d_bar=2) | kwargs
    with pytest.raises(ValueError, match=match):
        InProcessSwarm(args.pop("n_sensors"), **args)


def test_step_rejects_detections_of_the_wrong_shape():
    swarm = InProcessSwarm(4, theta=0.1, d_bar=2, channels=2)
    links = _links(np.random.default_rng(0), 4, 2, 0.5)
    with pytest.raises(ValueError, match=r"detected: expected shape \(4, 2\), got \(4,\)"):
        swarm.step(1, np.zeros(4, dtype=bool), links)
    assert not swarm.belief.any()  # nothing stepped

