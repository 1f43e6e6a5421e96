"""Exact motion checks of the planner against a dense rollout."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from robot_navigator.kinematics import propagate
from robot_navigator.planning.geometry import step_clear


@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 10.0),
       st.one_of(st.just(0.0), st.floats(-1.0, -1e-3), st.floats(1e-3, 1.0)),
       st.floats(0.1, 5.0), st.floats(-30.0, 30.0), st.floats(-30.0, 30.0),
       st.floats(0.5, 15.0))
def test_step_check_matches_dense_sampling(yaw, v, omega, d, cx, cy, r):
    x0, y0 = 0.0, 0.0
    if math.hypot(cx, cy) <= r:
        return  # a start inside the obstacle is never propagated
    x1, y1, _ = propagate(x0, y0, yaw, v, omega, d)
    clear = step_clear(x0, y0, yaw, v, omega, d, x1, y1, (-1e3, -1e3, 1e3, 1e3),
                                ((cx, cy, r),))
    n = 2000
    pts = np.array([propagate(x0, y0, yaw, v, omega, d * i / n)[:2] for i in range(n + 1)])
    gap = np.min(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy)) - r
    spacing = v * d / n
    if gap < -1e-9:
        assert not clear
    if gap > spacing:
        assert clear



@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 10.0),
       st.one_of(st.just(0.0), st.floats(-1.0, -1e-3), st.floats(1e-3, 1.0)),
       st.floats(0.1, 5.0), st.floats(0.0, 20.0), st.floats(0.0, 20.0))
def test_step_check_bounds_match_dense_sampling(yaw, v, omega, d, x0, y0):
    bounds = (0.0, 0.0, 20.0, 20.0)
    x1, y1, _ = propagate(x0, y0, yaw, v, omega, d)
    clear = step_clear(x0, y0, yaw, v, omega, d, x1, y1, bounds, ())
    n = 2000
    pts = np.array([propagate(x0, y0, yaw, v, omega, d * i / n)[:2] for i in range(n + 1)])
    outside = np.max(np.maximum(-pts, pts - 20.0))  # > 0: some sample leaves the box
    if outside > 1e-9:
        assert not clear
    if outside < -v * d / n:
        assert clear



# Turn rates whose radius v / omega is 1e5 .. 1e13: nearly straight arcs, where a check built
# on the arc's centre would lose the digits that decide a grazing contact.
TINY = st.one_of(st.floats(1e-12, 1e-5), st.floats(-1e-5, -1e-12))



@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 10.0), TINY, st.floats(0.1, 5.0),
       st.floats(-1.0, 1.0), st.floats(0.0, 1.0), st.floats(0.5, 15.0))
def test_step_check_with_tiny_turn_rates_matches_dense_sampling(yaw, v, omega, d, side, along, r):
    # Obstacles placed to graze the motion: their edge within about 1e-6 of the path.
    x0, y0 = 0.0, 0.0
    px, py, _ = propagate(x0, y0, yaw, v, omega, along * d)
    off = r + side * 1e-6
    cx, cy = px - off * math.sin(yaw), py + off * math.cos(yaw)
    if math.hypot(cx, cy) <= r:
        return
    x1, y1, _ = propagate(x0, y0, yaw, v, omega, d)
    clear = step_clear(x0, y0, yaw, v, omega, d, x1, y1, (-1e3, -1e3, 1e3, 1e3),
                                ((cx, cy, r),))
    n = 4000
    pts = np.array([propagate(x0, y0, yaw, v, omega, d * i / n)[:2] for i in range(n + 1)])
    gap = np.min(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy)) - r
    if gap < -1e-9:
        assert not clear
    # Between samples a near-straight path bows by at most ~ spacing^2 / r towards the centre.
    if gap > (v * d / n) ** 2 / r + 1e-9:
        assert clear



@settings(max_examples=300, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(0.5, 10.0), TINY, st.floats(0.1, 5.0),
       st.floats(-1e-6, 1e-6))
def test_step_check_bounds_with_tiny_turn_rates(dyaw, v, omega, d, margin):
    # Driving along the wall x = 20 (heading pi/2 + dyaw / 1e6): the arc's bulge decides.
    yaw = 0.5 * math.pi + dyaw * 1e-6
    bounds = (0.0, 0.0, 20.0, 100.0)
    x0 = 20.0 - margin if margin > 0 else 20.0
    x1, y1, _ = propagate(x0, 1.0, yaw, v, omega, d)
    clear = step_clear(x0, 1.0, yaw, v, omega, d, x1, y1, bounds, ())
    n = 4000
    xs = np.array([propagate(x0, 1.0, yaw, v, omega, d * i / n)[0] for i in range(n + 1)])
    if xs.max() > 20.0 + 1e-12:
        assert not clear
    if xs.max() < 20.0 - 1e-9:
        assert clear

