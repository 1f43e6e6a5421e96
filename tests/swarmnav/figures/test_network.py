"""Fig. 2's frozen network: best-neighbour hops, seeded freezing."""

import numpy as np
import pytest

from world_sim.sim.scenario import load_scenario
from swarmnav.figures.network import best_neighbour_hops, frozen_network


def test_best_neighbour_hops_climb_to_the_maximum():
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0], [100.0, 0.0]])
    belief = np.array([0.1, 0.2, 0.15, 0.9, 1.0])
    # From 0: 1 is the only higher neighbour within 12; from 1, nothing within 12 is higher than 0.2.
    assert best_neighbour_hops(pos, belief, 0, radius=12.0).tolist() == [0, 1]
    # Within 25 the best neighbour of 1 is 3; 4 is out of range of everyone.
    assert best_neighbour_hops(pos, belief, 0, radius=25.0).tolist() == [0, 1, 3]



@pytest.mark.parametrize("kwargs, message", [
    (dict(positions=np.zeros(3), belief=np.zeros(3), start=0, radius=1.0), r"positions: expected shape \(N, 2\)"),
    (dict(positions=np.zeros((3, 2)), belief=np.zeros(2), start=0, radius=1.0), r"belief: expected shape \(3,\)"),
    (dict(positions=np.zeros((3, 2)), belief=np.zeros(3), start=3, radius=1.0), r"start: expected an index"),
    (dict(positions=np.zeros((3, 2)), belief=np.zeros(3), start=0, radius=0.0), r"radius: must be > 0"),
])
def test_best_neighbour_hops_rejects_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        best_neighbour_hops(**kwargs)



def test_frozen_network_is_seeded():
    s = load_scenario(None, {}, seed=4)
    a, b = frozen_network(s, epochs_after=5), frozen_network(s, epochs_after=5)
    assert a.epoch == b.epoch and a.epoch >= a.first_detection + 5
    assert np.array_equal(a.belief, b.belief) and np.array_equal(a.steady_belief, b.steady_belief)
    assert a.detected.any()

