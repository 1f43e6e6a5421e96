"""A noisy robot's leg never runs into, or along, the margin its predicted error asks of a disc."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from robot_navigator.clearance import (TANGENT_ANGLE, clearances, cut_controls, escape_controls, held_controls,
                                       kept_samples, sample_margins)
from robot_navigator.kinematics import rollout
from robot_navigator.odometry import predicted_sigma
from robot_navigator.tracking import inflation, tracking_sigma

LIMITS = dict(v_min=2.0, v_max=10.0, omega_max=0.5)
NOISE = dict(step=0.5, actuation_noise=0.1, odometry_noise=0.1, v_max=10.0, omega_max=0.5)
DISC = (250.0, 250.0, 30.0)


def test_the_margins_are_three_sigma_of_each_clearance():
    pose, cov = (100.0, 100.0, 0.2), np.diag([4.0, 9.0, 0.001])
    controls = np.array([[10.0, 0.3, 2.0], [6.0, -0.5, 1.2]])
    discs = np.array([DISC, (100.0, 300.0, 10.0)])
    samples, margins = sample_margins(pose, cov, controls, discs, **NOISE)
    assert_allclose(samples, rollout(pose, controls, 0.5))
    assert margins.shape == (len(samples), 2) and np.all(np.diff(margins[:, 1]) >= -1e-9)
    # At the start: the odometry's sigma along the direction to each centre, and the tracker's part.
    track = tracking_sigma(actuation_noise=0.1, v_max=10.0, omega_max=0.5, step=0.5, leg_length=0.0)
    u = np.array([150.0, 150.0]) / np.hypot(150.0, 150.0)
    assert_allclose(margins[0], 3.0 * np.sqrt(track ** 2 + np.array([u @ cov[:2, :2] @ u, 9.0])))
    # At the end: at most the inflation for the whole leg, which takes the largest sigma in any direction.
    sigma = predicted_sigma(pose, cov, controls, step=0.5, odometry_noise=0.1)
    length = float(np.sum(controls[:, 0] * controls[:, 2]))
    whole = inflation(actuation_noise=0.1, odometry_sigma=sigma, v_max=10.0, omega_max=0.5, step=0.5,
                      leg_length=length)
    assert np.all(margins[-1] <= whole + 1e-9)


@pytest.mark.parametrize("k", [0.5, 2.0, 2.5])
def test_the_margin_is_k_sigma_of_each_clearance(k):
    pose, cov = (100.0, 100.0, 0.2), np.diag([4.0, 9.0, 0.001])
    controls = np.array([[10.0, 0.3, 2.0], [6.0, -0.5, 1.2]])
    discs = np.array([DISC, (100.0, 300.0, 10.0)])
    _, three = sample_margins(pose, cov, controls, discs, **NOISE)
    _, got = sample_margins(pose, cov, controls, discs, sigmas=k, **NOISE)
    assert_allclose(got, three * k / 3.0)


def test_kept_samples_stops_before_the_first_approach_inside_a_margin():
    margins = np.full((6, 1), 10.0)
    # One disc: out of the margin and closing, then inside and still closing at sample 4.
    c = np.array([[30.0], [20.0], [12.0], [11.0], [9.0], [15.0]])
    assert kept_samples(c, margins) == 3
    # Inside from the start but moving away all along: the whole leg.
    assert kept_samples(np.array([[1.0], [2.0], [3.0], [4.0], [5.0], [5.5]]), margins) == 5
    # Keeping level inside a margin (running along it) is refused too; an exempt turn is not.
    level = np.array([[5.0], [4.0], [4.0], [6.0], [7.0], [8.0]])
    assert kept_samples(level, margins) == 0
    assert kept_samples(level, margins, exempt=2) == 5


def test_cut_controls_keeps_whole_periods_in_order():
    controls = np.array([[10.0, 0.0, 2.0], [5.0, 0.5, 0.9]])  # 4 periods, then 2 of 0.45
    assert_allclose(cut_controls(controls, 5, step=0.5), [[10.0, 0.0, 2.0], [5.0, 0.5, 0.45]])
    assert_allclose(cut_controls(controls, 3, step=0.5), [[10.0, 0.0, 1.5]])
    assert_allclose(cut_controls(controls, 6, step=0.5), controls)
    assert cut_controls(controls, 0, step=0.5).shape == (0, 3)


@pytest.mark.parametrize("yaw", [math.pi, 0.5 * math.pi, -2.5, 0.0])
def test_an_escape_turns_the_tightest_way_to_point_away_then_drives_straight(yaw):
    pose = (200.0, 250.0, yaw)  # west of the disc: away is pi
    rows = escape_controls(pose, DISC, length=40.0, **LIMITS)
    end = rollout(pose, rows, 0.5)
    turn = math.remainder(math.pi - yaw, 2 * math.pi)
    if abs(turn) > 1e-9:
        assert_allclose(rows[0], [2.0, math.copysign(0.5, turn), abs(turn) / 0.5])
    assert_allclose(rows[-1], [10.0, 0.0, 4.0])
    # The only loss of clearance is the tightest turn's: within its diameter, 2 v_min / omega_max.
    c = clearances(end, [DISC])[:, 0]
    assert c.min() >= c[0] - 2 * 2.0 / 0.5 - 1e-9 and c[-1] > c[0]


@pytest.mark.parametrize("yaw", [0.0, 0.3, -0.3, 1.0, -1.2, 0.5 * math.pi, 2.5, math.pi])
def test_a_tangent_escape_turns_the_least_that_stops_closing_in(yaw):
    pose = (200.0, 250.0, yaw)  # west of the disc: the centre lies at heading 0, away at pi
    rows = escape_controls(pose, DISC, length=40.0, aim="tangent", **LIMITS)
    bearing = abs(math.remainder(yaw, 2 * math.pi))  # the heading's angle to the direction to the centre
    turned = float(np.sum(rows[:, 1] * rows[:, 2]))
    away = escape_controls(pose, DISC, length=40.0, **LIMITS)
    assert abs(turned) <= abs(float(np.sum(away[:, 1] * away[:, 2]))) + 1e-9  # never more than pointing away
    if bearing >= TANGENT_ANGLE:
        assert_allclose(rows, [[10.0, 0.0, 4.0]])  # already past the tangent: straight on
    else:
        # Toward the away direction, the short way, until the heading is TANGENT_ANGLE off the centre.
        assert_allclose(abs(turned), TANGENT_ANGLE - bearing)
        assert rows[0, 0] == 2.0 and abs(rows[0, 1]) == 0.5
        assert abs(math.remainder(yaw + turned, 2 * math.pi)) == pytest.approx(TANGENT_ANGLE)
    end = rollout(pose, rows, 0.5)
    c = clearances(end, [DISC])[:, 0]
    assert c.min() >= c[0] - 2 * 2.0 / 0.5 - 1e-9 and c[-1] > c[0]


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match=r"^aim: must be one of away, tangent, got 'sideways'$"):
        escape_controls((0.0, 0.0, 0.0), DISC, length=1.0, aim="sideways", **LIMITS)
    with pytest.raises(ValueError, match=r"cov: expected shape \(3, 3\), got \(2, 2\)"):
        sample_margins((0.0, 0.0, 0.0), np.eye(2), np.array([[1.0, 0.0, 1.0]]), [DISC], **NOISE)
    with pytest.raises(ValueError, match=r"points: expected shape \(P, 2\), got \(3,\)"):
        clearances(np.zeros(3), [DISC])
    with pytest.raises(ValueError, match=r"clearance: expected the margins' shape \(4, 1\), got \(3, 1\)"):
        kept_samples(np.zeros((3, 1)), np.zeros((4, 1)))
    with pytest.raises(ValueError, match=r"^sigmas: must be > 0, got 0.0$"):
        held_controls((0.0, 0.0, 0.0), np.eye(3), np.array([[1.0, 0.0, 1.0]]), (DISC,), escape_length=1.0,
                      sigmas=0.0, **{**NOISE, "v_min": 2.0})


def test_a_leg_that_keeps_clear_of_every_margin_is_driven_whole():
    controls = np.array([[10.0, 0.0, 5.0]])
    held, how = held_controls((0.0, 0.0, 0.0), np.eye(3) * 1e-4, controls, (DISC,), escape_length=150.0,
                              v_min=2.0, **NOISE)
    assert how == "whole"
    assert_allclose(held, controls)


_controls = st.lists(st.tuples(st.floats(2.0, 10.0), st.floats(-0.5, 0.5), st.floats(0.3, 5.0)),
                     min_size=1, max_size=6)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.5, 60.0), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi), _controls,
       st.floats(0.0, 12.0), st.floats(0.02, 0.2), st.sampled_from(["away", "tangent"]),
       st.sampled_from([3.0, 1.0, 2.5]))
def test_inside_a_margin_the_clearance_of_a_held_leg_only_grows(clear, bearing, yaw, rows, sigma, noise, aim, k):
    # A robot at ``clear`` from the disc's edge, anywhere around it, any heading, any plan.
    r = DISC[2] + clear
    pose = (DISC[0] + r * math.cos(bearing), DISC[1] + r * math.sin(bearing), yaw)
    cov = np.diag([sigma ** 2 / 2, sigma ** 2 / 2, (noise * 0.1) ** 2])
    common = dict(step=0.5, actuation_noise=noise, odometry_noise=noise, v_max=10.0, omega_max=0.5, sigmas=k)
    held, how = held_controls(pose, cov, np.asarray(rows), (DISC,), v_min=2.0, escape_length=150.0,
                              escape_aim=aim, **common)
    assert len(held) > 0
    samples, margins = sample_margins(pose, cov, held, [DISC], **common)
    c, margins = clearances(samples, [DISC])[:, 0], margins[:, 0]
    turn = 0
    if how == "escape":
        # Its only loss is its first turn's (the car cannot turn on the spot): within the turn's diameter.
        assert c.min() >= c[0] - 2 * 2.0 / 0.5 - 1e-9
        turn = int(math.ceil(held[0, 2] / 0.5 - 1e-9)) if held[0, 1] != 0 else 0
    # Every sample within its margin (but an escape's turn) is farther out than the one before.
    k = np.arange(1, len(c))
    bad = (c[1:] <= margins[1:]) & (c[1:] <= c[:-1]) & (k > turn)
    assert not np.any(bad), (how, c, margins)
