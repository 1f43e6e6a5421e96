"""Robot physics: a leg executes the controls exactly and stops on arrival."""

import dataclasses

import numpy as np
import pytest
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


# ---------------------------------------------------------------- noisy motion and closed-loop tracking
from robot_navigator.kinematics import rollout  # noqa: E402
from world_sim.sim.robot import Motion  # noqa: E402

CONTROLS = np.array([[10.0, 0.0, 6.0], [10.0, 0.4, 4.0], [8.0, -0.2, 5.0], [10.0, 0.0, 5.0]])
START = (20.0, 30.0, 0.4)


def _motion(tracking, actuation=0.0, odometry=0.0, seed=0):
    streams = np.random.SeedSequence(seed).spawn(2)
    return Motion(tracking=tracking, actuation_noise=actuation, odometry_noise=odometry, v_min=2.0, v_max=10.0,
                  omega_max=0.5, actuation_rng=np.random.default_rng(streams[0]),
                  odometry_rng=np.random.default_rng(streams[1]))


def _leg(motion, start=START):
    return drive(start, CONTROLS, step=0.5, epoch_duration=1.0, target=(900, 900), epsilon=5, motion=motion)


def test_the_ideal_motion_is_the_plan_and_the_odometry_is_the_truth():
    leg = _leg(_motion("open_loop"))
    assert_allclose(leg.trajectory, rollout(START, CONTROLS, 0.5), atol=0)
    assert leg.odometry is leg.trajectory and leg.reference is leg.trajectory


def test_closed_loop_without_noise_drives_the_plan():
    leg = _leg(_motion("closed_loop"))
    assert_allclose(leg.trajectory, rollout(START, CONTROLS, 0.5), atol=1e-9)
    assert_allclose(leg.odometry, leg.trajectory, atol=0)


def test_a_stream_is_drawn_only_when_its_noise_is_set():
    m = _motion("closed_loop", actuation=0.1)
    before = m.odometry_rng.bit_generator.state
    _leg(m)
    assert m.odometry_rng.bit_generator.state == before
    after = m.actuation_rng.bit_generator.state
    _leg(_motion("closed_loop", odometry=0.1))
    assert m.actuation_rng.bit_generator.state == after


def test_exact_odometry_measures_the_true_motion():
    leg = _leg(_motion("open_loop", actuation=0.2, seed=4))
    assert_allclose(leg.odometry, leg.trajectory, atol=0)
    assert np.max(np.hypot(*(leg.trajectory[:, :2] - leg.reference[:, :2]).T)) > 1.0
    assert_allclose(leg.odometry_cov, np.zeros((3, 3)))


def test_the_closed_loop_holds_the_odometry_to_the_plan_better_than_the_open_loop():
    errors = {}
    for tracking in ("open_loop", "closed_loop"):
        errors[tracking] = np.mean([np.mean(np.hypot(*(leg.odometry[:, :2] - leg.reference[:, :2]).T))
                                    for leg in (_leg(_motion(tracking, actuation=0.1, seed=k)) for k in range(20))])
    assert errors["closed_loop"] < 0.5 * errors["open_loop"]


def test_odometry_noise_separates_the_estimate_from_the_truth_and_grows_its_covariance():
    leg = _leg(_motion("closed_loop", odometry=0.1, seed=2))
    assert np.max(np.hypot(*(leg.odometry[:, :2] - leg.trajectory[:, :2]).T)) > 0.1
    assert np.trace(leg.odometry_cov) > 0
    # The tracker holds the estimate, not the truth, to the plan.
    est = np.hypot(*(leg.odometry[:, :2] - leg.reference[:, :2]).T)
    true = np.hypot(*(leg.trajectory[:, :2] - leg.reference[:, :2]).T)
    assert est.mean() < true.mean()


def test_the_plan_starts_at_the_odometry_pose():
    odo = ((25.0, 28.0, 0.5), np.zeros((3, 3)))
    leg = drive(START, CONTROLS, step=0.5, epoch_duration=1.0, target=(900, 900), epsilon=5,
                motion=_motion("closed_loop", actuation=0.01), odometry=odo)
    assert_allclose(leg.reference, rollout(odo[0], CONTROLS, 0.5))
    assert_allclose(leg.trajectory[0], START) and leg.odometry[0].tolist() == list(odo[0])


def test_a_noise_without_its_stream_is_refused():
    with pytest.raises(ValueError, match="^actuation_rng: needed when actuation_noise > 0$"):
        Motion(tracking="closed_loop", actuation_noise=0.1, odometry_noise=0.0, v_min=2, v_max=10, omega_max=0.5)


# ---------------------------------------------------------------- the map's discs seen relative to the robot
DISCS = np.array([[60.0, 60.0, 10.0], [130.0, 40.0, 15.0]])


def _seeing(seen_range, odometry=0.2, seed=0, landmark_seed=9):
    m = _motion("closed_loop", actuation=0.2, odometry=odometry, seed=seed)
    return dataclasses.replace(m, landmarks=DISCS, landmark_range=seen_range, landmark_noise=1.0,
                               landmark_rng=np.random.default_rng(landmark_seed))


def test_without_a_landmark_range_the_leg_is_the_one_without_the_sensor_and_its_stream_is_not_drawn():
    plain = _leg(_motion("closed_loop", actuation=0.2, odometry=0.2, seed=5))
    m = _seeing(0.0, seed=5)
    before = m.landmark_rng.bit_generator.state
    leg = _leg(m)
    assert m.landmark_rng.bit_generator.state == before
    assert_allclose(leg.trajectory, plain.trajectory, atol=0)
    assert_allclose(leg.odometry_cov, plain.odometry_cov, atol=0)


def test_seeing_the_discs_keeps_the_odometry_near_the_truth():
    def final_error(seen_range, seed):
        leg = _leg(_seeing(seen_range, seed=seed))
        return np.hypot(*(leg.odometry[-1, :2] - leg.trajectory[-1, :2])), leg.odometry_cov

    blind = [final_error(0.0, k) for k in range(20)]
    seeing = [final_error(200.0, k) for k in range(20)]
    assert np.median([e for e, _ in seeing]) < 0.25 * np.median([e for e, _ in blind])
    assert np.median([np.trace(c) for _, c in seeing]) < 0.1 * np.median([np.trace(c) for _, c in blind])


def test_a_disc_out_of_range_is_not_seen():
    # The leg stays within about 150 of START; a disc 1000 away is never within 100 of the robot.
    far = np.array([[1200.0, 1200.0, 10.0]])
    plain = _leg(_motion("closed_loop", actuation=0.2, odometry=0.2, seed=1))
    m = dataclasses.replace(_seeing(100.0, seed=1), landmarks=far)
    assert_allclose(_leg(m).odometry, plain.odometry, atol=0)


def test_a_landmark_range_without_its_stream_is_refused():
    with pytest.raises(ValueError, match="^landmark_rng: needed when landmark_range > 0$"):
        Motion(tracking="closed_loop", actuation_noise=0.0, odometry_noise=0.1, v_min=2, v_max=10, omega_max=0.5,
               odometry_rng=np.random.default_rng(0), landmarks=DISCS, landmark_range=50.0)
