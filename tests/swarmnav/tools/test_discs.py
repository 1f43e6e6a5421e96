"""Random disc layouts: the coverage asked for, disjoint discs with passages, the start and target kept free."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from world_sim.sim.scenario import Scenario, ScenarioError
from swarmnav.tools.discs import (CLEARANCE, GAP, coverage_obstacles, covered_fraction, parse_coverage,
                                   random_discs)


@given(coverage=st.floats(0.0, 0.3), seed=st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_a_layout_covers_the_fraction_asked_with_disjoint_discs_clear_of_walls_start_and_target(coverage, seed):
    s = Scenario(seed=seed)
    discs = np.asarray(coverage_obstacles(s, coverage, seed)).reshape(-1, 3)
    smallest = 20.0 / 3.0
    got = covered_fraction(discs, width=500, height=500)
    assert coverage - math.pi * smallest ** 2 / 500 ** 2 <= got <= coverage + 1e-12
    x, y, r = discs.T
    assert ((x - r >= GAP) & (x + r <= 500 - GAP) & (y - r >= GAP) & (y + r <= 500 - GAP)).all()
    centre_gap = np.hypot(x[:, None] - x[None], y[:, None] - y[None]) - r[:, None] - r[None]
    assert (centre_gap[~np.eye(len(r), dtype=bool)] >= GAP).all()
    assert (np.hypot(x - 1.0, y - 1.0) - r >= CLEARANCE).all()
    assert (np.hypot(x - 400.0, y - 200.0) - r >= s.epsilon + GAP).all()
    # A valid scenario (the start outside every disc), and the same layout for the same seed.
    assert len(s.replace(obstacles=tuple(map(tuple, discs))).obstacles) == len(r)
    assert coverage_obstacles(s, coverage, seed) == tuple(map(tuple, discs.tolist()))


def test_coverage_zero_is_no_disc_and_seeds_differ():
    assert coverage_obstacles(Scenario(), 0.0, 3) == ()
    assert coverage_obstacles(Scenario(), 0.2, 3) != coverage_obstacles(Scenario(), 0.2, 4)


def test_bad_coverages_are_named():
    with pytest.raises(ScenarioError, match=r"^disc_coverage: must be in \[0, 0.4\], got '0.5'$"):
        parse_coverage("0.5")
    with pytest.raises(ScenarioError, match=r"^disc_coverage: expected a number, got 'lots'$"):
        parse_coverage("lots")
    with pytest.raises(ValueError, match=r"^coverage: could not place discs covering 0.3 of the area in 50 draws$"):
        random_discs(0.3, width=500, height=500, keep_free=[], rng=np.random.default_rng(0), tries=50)
