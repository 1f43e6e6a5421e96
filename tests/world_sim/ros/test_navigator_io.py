"""The navigator's cmd as the mission core's decision."""

import numpy as np
import pytest

from world_sim.ros.navigator_io import decision_of

pytestmark = pytest.mark.ros  # the module holds the DDS end too (rclpy)


def test_no_waypoint_is_waiting_whatever_the_controls():
    assert decision_of({"epoch": 3, "plan_id": 1, "controls": []}) == {"waypoint": None}
    assert decision_of({"epoch": 3, "plan_id": 1, "controls": [[1.0, 0.0, 2.0]], "waypoint": None}) == \
        {"waypoint": None}


def test_a_plan_carries_its_waypoint_belief_and_controls():
    d = decision_of({"epoch": 3, "plan_id": 1, "controls": [[1.0, 0.1, 2.0], [2.0, 0.0, 0.5]],
                     "waypoint": [4.0, 5.0], "waypoint_belief": 0.3, "plan_exact": True})
    assert d["waypoint"] == [4.0, 5.0] and d["waypoint_belief"] == 0.3 and d["plan_exact"] is True
    np.testing.assert_array_equal(d["controls"], [[1.0, 0.1, 2.0], [2.0, 0.0, 0.5]])
    assert decision_of({"epoch": 0, "plan_id": 0, "controls": [], "waypoint": [1.0, 1.0]})["controls"].shape == (0, 3)
