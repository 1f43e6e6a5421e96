"""Robot physics: a leg executes the controls exactly and stops on arrival."""

import numpy as np
from numpy.testing import assert_allclose

from robot_navigator.kinematics import propagate
from world_sim.sim.robot import drive


def test_leg_ends_where_the_closed_form_says():
    controls = np.array([[5.0, 0.1, 3.0], [8.0, -0.3, 2.0], [2.0, 0.0, 4.0]])
    leg = drive((10.0, 10.0, 0.3), controls, step=0.5, epoch_duration=1.0, target=(400, 400), epsilon=5)
    x, y, yaw = 10.0, 10.0, 0.3
    for v, w, d in controls:
        x, y, yaw = propagate(x, y, yaw, v, w, d)
    assert_allclose(leg.trajectory[-1], [x, y, yaw], atol=1e-9)
    assert leg.epochs == 9 and not leg.reached
    assert_allclose(leg.duration, 9.0)


def test_leg_stops_within_epsilon():
    leg = drive((0.0, 0.0, 0.0), np.array([[10.0, 0.0, 10.0]]), step=0.5, epoch_duration=1.0,
                target=(50.0, 0.0), epsilon=20.0)
    assert leg.reached
    assert_allclose(leg.trajectory[-1, 0], 30.0)
    assert leg.epochs == 3


def test_empty_plan_still_takes_one_epoch():
    leg = drive((0.0, 0.0, 0.0), np.zeros((0, 3)), step=0.5, epoch_duration=1.0, target=(50, 0), epsilon=1)
    assert leg.epochs == 1 and leg.trajectory.shape == (1, 3)


# ---------------------------------------------------------------------------- several or moving targets
def test_several_targets_the_leg_stops_at_the_first_within_epsilon_and_says_which():
    controls = np.array([[10.0, 0.0, 10.0]])
    kw = dict(step=0.5, epoch_duration=1.0, epsilon=5.0)
    leg = drive((0.0, 0.0, 0.0), controls, targets=np.array([[[80.0, 0.0], [40.0, 3.0]]]), **kw)
    assert leg.reached and leg.target == 1
    assert_allclose(leg.trajectory[-1, 0], 40.0)  # samples every 5: x = 35 is 5.8 from (40, 3), x = 40 is 3
    one = drive((0.0, 0.0, 0.0), controls, target=(40.0, 3.0), **kw)
    assert_allclose(one.trajectory, leg.trajectory) and one.target == 0
    miss = drive((0.0, 0.0, 0.0), controls, targets=np.array([[[80.0, 50.0]]]), **kw)
    assert not miss.reached and miss.target is None


def test_a_moving_target_is_judged_where_it_is_in_each_epoch():
    # The robot drives along x at 10; the target sits at x = 25 in epoch 1, then jumps to x = 95.
    controls = np.array([[10.0, 0.0, 10.0]])
    where = np.array([[[25.0, 30.0]], [[95.0, 0.0]]])  # epoch 1: out of reach (30 off the line), then ahead
    leg = drive((0.0, 0.0, 0.0), controls, targets=where, step=0.5, epoch_duration=1.0, epsilon=5.0)
    assert leg.reached and leg.target == 0
    assert_allclose(leg.trajectory[-1, 0], 90.0)  # in epoch 9 or later, at the later position
    # Had it stood at x = 25 on the line in epoch 3 (t in (2, 3]), the robot would have been at 20..30 then.
    where = np.array([[[95.0, 60.0]], [[95.0, 60.0]], [[25.0, 0.0]], [[95.0, 60.0]]])
    leg = drive((0.0, 0.0, 0.0), controls, targets=where, step=0.5, epoch_duration=1.0, epsilon=5.0)
    assert leg.reached and 20.0 <= leg.trajectory[-1, 0] <= 30.0


def test_drive_takes_one_target_or_the_targets():
    import pytest

    with pytest.raises(ValueError, match="target, targets: give exactly one"):
        drive((0.0, 0.0, 0.0), np.zeros((0, 3)), step=0.5, epoch_duration=1.0, epsilon=1.0)
    with pytest.raises(ValueError, match=r"targets: expected shape \(E, K, 2\), got \(2, 2\)"):
        drive((0.0, 0.0, 0.0), np.zeros((0, 3)), step=0.5, epoch_duration=1.0, epsilon=1.0,
              targets=np.zeros((2, 2)))
