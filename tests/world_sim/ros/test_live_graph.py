import numpy as np
import pytest
from nav_msgs.msg import Path
from sensor_msgs.msg import PointCloud2

from msgs_json.planar import shown_belief
from msgs_json.ros import LATCHED_QOS, STREAM_QOS
from tests.ros_support import QUICK, Inbox, ros  # noqa: F401 (fixture)
from tests.world_sim.test_node import _system
from world_sim.mission.core import Decided, EpochRecord
from world_sim.record import messages as m
from world_sim.ros.live_graph import LiveGraphView

pytestmark = pytest.mark.ros


class _Seen:
    """The core's actions as the world node's observers see them."""

    def __init__(self):
        self.actions = []

    def see(self, action):
        self.actions.append(action)

    def close(self, results):
        pass


def test_the_live_graph_carries_the_bags_swarm_cloud_and_the_plan_in_world(ros):
    seen = _Seen()
    node = _system(ros, QUICK, lockstep=True, observers=[seen])
    viewer = ros.node("viewer")
    clouds = Inbox(ros, viewer, "world/swarm", STREAM_QOS, PointCloud2)
    plans = Inbox(ros, viewer, "world/plan", LATCHED_QOS, Path)
    raw = []
    viewer.create_subscription(PointCloud2, "world/swarm", raw.append, STREAM_QOS, raw=True)
    assert ros.spin_until(node.done.done, timeout=60)
    ros.spin_for(0.5)
    records = [a for a in seen.actions if isinstance(a, EpochRecord)]
    assert clouds.items, "no world/swarm message"
    got = clouds.items[-1]
    assert got.header.frame_id == "world" and [f.name for f in got.fields] == ["x", "y", "z", "belief"]
    by_stamp = {m.stamp_ns(r.epoch.index * QUICK.epoch_duration): r for r in records}
    rec = by_stamp[got.header.stamp.sec * 1_000_000_000 + got.header.stamp.nanosec]
    assert [(f.offset, f.datatype, f.count) for f in got.fields] == [(0, 7, 1), (4, 7, 1), (8, 7, 1), (12, 7, 1)]
    assert (got.point_step, got.width, got.height, got.is_bigendian) == (16, QUICK.n_sensors, 1, False)
    pts = np.frombuffer(bytes(got.data), dtype="<f4").reshape(-1, 4)
    np.testing.assert_array_equal(pts[:, :2], rec.epoch.positions.astype(np.float32))
    np.testing.assert_array_equal(pts[:, 3], shown_belief(rec.belief).astype(np.float32))
    assert not pts[:, 2].any()
    # Byte for byte the bag's message (as sent: a re-serialization's padding bytes may differ).
    bag = m.cloud_msg(rec.epoch.positions, shown_belief(rec.belief), frame_id="world",
                      stamp=m.stamp_ns(rec.epoch.index * QUICK.epoch_duration))
    assert m.serialize(bag) in raw
    last = [a for a in seen.actions if isinstance(a, Decided) and a.waypoint is not None][-1]
    plan = plans.items[-1]
    assert plan.header.frame_id == "world" and all(p.header.frame_id == "world" for p in plan.poses)
    assert node.observers[-1].sent["world/plan"] == sum(isinstance(a, Decided) and a.waypoint is not None
                                                        for a in seen.actions)
    assert plan.header.stamp.sec * 1_000_000_000 + plan.header.stamp.nanosec == \
        m.stamp_ns(last.epoch * QUICK.epoch_duration)


def test_nothing_is_built_for_nobody_and_a_bad_scenario_is_named(ros):
    seen = _Seen()
    node = _system(ros, QUICK, lockstep=True, observers=[seen])
    assert ros.spin_until(node.done.done, timeout=60)
    view = node.observers[-1]
    assert isinstance(view, LiveGraphView) and view.sent["world/swarm"] == 0
    with pytest.raises(ValueError, match=r"^scenario: expected a Scenario, got dict$"):
        LiveGraphView(node, {})
