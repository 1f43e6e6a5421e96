"""Dubins words and point steers of the control set, and the OMPL Dubins reference length."""

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from robot_navigator.planning import dubins_length, plan_path
from robot_navigator.planning.dubins import Steer
from robot_navigator.planning.geometry import end_if_clear
from tests.robot_navigator.planning.cases import BLOCKING, GOAL, KW, START, ang_diff


@settings(max_examples=200, deadline=None)
@given(st.floats(-50.0, 50.0), st.floats(-50.0, 50.0), st.floats(-math.pi, math.pi),
       st.floats(-math.pi, math.pi), st.sampled_from([0.1, 1.0, 3.0]))
@example(30.0, 0.0, 0.0, 0.0, 1.0)  # dead ahead: LSL and RSR are the straight line
@example(1.0, 0.0, 3.0, -5.960464477539063e-08, 0.1)  # OMPL's length is 1.1e-6 (8e-9 relative) shorter
@example(40.0, 40.0, -6.195921577625332e-14, 0.0, 1.0)  # two quarter turns: LSR's straight rounds below 0
def test_dubins_words_reach_their_target_and_match_ompl(x, y, yaw0, yaw1, scale):
    # OMPL rounds the distance between (nearly) coincident poses to 0 (its DUBINS_EPS).
    assume(math.hypot(x, y) * scale > 1e-3)
    steer = Steer(v_min=2.0, v_max=10.0, omega_max=0.5, max_duration=5.0)
    start = (0.0, 0.0, yaw0)
    target = np.array([[scale * x, scale * y, yaw1]])
    lengths, segs = steer.to_poses(start, target)
    assert np.isfinite(lengths[0, :2]).all()  # LSL and RSR always exist
    for w in np.flatnonzero(np.isfinite(lengths[0])):
        controls = steer.word_controls(int(w), segs[0, w])
        end = end_if_clear(start, controls, (-1e4, -1e4, 1e4, 1e4), ())
        assert_allclose(end[:2], target[0, :2], atol=1e-6)
        assert ang_diff(end[2], yaw1) < 1e-6
        assert sum(v * d for v, _, d in controls) == pytest.approx(lengths[0, w], abs=1e-6)
        assert all(0 < d <= 5.0 for _, _, d in controls)
    # OMPL solves the words in its own floating-point order: agree to 1e-8 of the length (or 1e-6 absolute).
    assert np.nanmin(lengths[0]) == pytest.approx(dubins_length(start, tuple(target[0]), 20.0),
                                                  rel=1e-8, abs=1e-6)
    if (x, y, yaw0, yaw1) == (30.0, 0.0, 0.0, 0.0):
        assert lengths[0, 0] == pytest.approx(30.0) and lengths[0, 1] == pytest.approx(30.0)



@settings(max_examples=200, deadline=None)
@given(st.floats(-80.0, 80.0), st.floats(-80.0, 80.0), st.floats(-math.pi, math.pi),
       st.sampled_from([2.0, 0.0]))
@example(0.0, 0.0, 3.0, 2.0)  # the start itself: on both turning circles, up to rounding
@example(30.0, 0.0, 0.0, 2.0)  # dead ahead: no turn, not a full circle
def test_point_steer_turns_then_drives_straight_to_the_point(x, y, yaw, v_min):
    steer = Steer(v_min=v_min, v_max=10.0, omega_max=0.5, max_duration=5.0)
    start = (0.0, 0.0, yaw)
    cands = steer.to_point(start, (x, y))
    if math.hypot(x, y - 20.0) >= 20.0 or math.hypot(x, y + 20.0) >= 20.0:
        assert cands  # outside one of the v_max turning circles
    if (x, y) == (30.0, 0.0) and yaw == 0.0:
        assert cands[0][0] == pytest.approx(30.0)
    for length, controls, _ in cands:
        end = end_if_clear(start, controls, (-1e4, -1e4, 1e4, 1e4), ())
        assert_allclose(end[:2], (x, y), atol=1e-6)
        assert sum(v * d for v, _, d in controls) == pytest.approx(length, abs=1e-6)
        # One turn direction, then straight: the omegas never change sign.
        omegas = [w for _, w, _ in controls if w != 0.0]
        assert len(set(np.sign(omegas))) <= 1



def test_dubins_straight_and_u_turn():
    assert dubins_length((0.0, 0.0, 0.0), (30.0, 0.0, 0.0), 4.0) == pytest.approx(30.0)
    # A left U-turn onto the parallel lane 2r away is half a circle.
    assert dubins_length((0.0, 0.0, 0.0), (0.0, 8.0, math.pi), 4.0) == pytest.approx(4.0 * math.pi)



def test_plan_is_no_shorter_than_dubins():
    plan = plan_path(START, GOAL, obstacles=BLOCKING, seed=1, **KW)
    end = plan.states[-1]
    # The slowest turn has the smallest radius: v_min / omega_max.
    assert plan.length >= dubins_length(START, tuple(end), KW["v_min"] / KW["omega_max"]) - 1e-9



def test_dubins_rejects_bad_radius():
    with pytest.raises(ValueError, match=r"^turning_radius: must be > 0, got 0\.0$"):
        dubins_length((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.0)

