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
