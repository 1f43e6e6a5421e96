"""What the bag has beyond the world's other topics, published live: the swarm cloud and the plan in ``world``.

:class:`LiveGraphView` observes the mission core's action stream in the world node (``see(action)``,
``close(results)``, as :class:`~world_sim.record.bag.BagRecorder` does) and publishes

=====================  ==============================  =========================================================
topic                  type                            when
=====================  ==============================  =========================================================
``world/swarm``        sensor_msgs/PointCloud2         each closed epoch: x, y, z = 0, belief (float32), frame
                                                       ``world``; the bag's ``/world/swarm``
``world/plan``         nav_msgs/Path (latched)         each navigating decision: the bag's ``/robot/plan``, in
                                                       frame ``world`` instead of ``odom``
=====================  ==============================  =========================================================

The messages are the bag's own (:mod:`world_sim.record.messages`, ``rosbags`` classes), serialized once and
published as CDR bytes, so the bag and the live graph cannot differ. Why ``world/plan``: a viewer needs
``world -> odom`` to draw the navigator's ``robot/plan`` beside the world's topics, and the registries serve
no tf2_msgs type support to publish ``/tf_static`` with; ``odom`` coincides with ``world`` in simulation, so
the same poses in ``world`` are what a viewer fixed on ``world`` needs. A message nobody subscribes to is
not built.
"""

from __future__ import annotations

from typing import Any, Mapping

from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from msgs_json.planar import shown_belief
from msgs_json.ros import LATCHED_QOS, STREAM_QOS
from robot_navigator.kinematics import rollout
from world_sim.mission.core import Decided, EpochRecord
from world_sim.record import messages as m
from world_sim.sim.scenario import Scenario

__all__ = ["LiveGraphView", "SWARM", "PLAN", "FRAME"]

#: Relative names, as every topic of :mod:`msgs_json.topics` (a namespace moves them too).
SWARM, PLAN = "world/swarm", "world/plan"
FRAME = "world"


class LiveGraphView:
    """The world node's publishers of ``world/swarm`` and ``world/plan`` (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
        The world node (its one DDS participant).
    scenario : Scenario
        The mission's (epoch duration: the stamps; plan step: the plan's samples).
    """

    def __init__(self, node: Node, scenario: Scenario) -> None:
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        self._swarm_pub = node.create_publisher(PointCloud2, SWARM, STREAM_QOS)
        self._plan_pub = node.create_publisher(Path, PLAN, LATCHED_QOS)
        #: Messages published per topic.
        self.sent = {SWARM: 0, PLAN: 0}

    def _ns(self, epoch: int) -> int:
        return m.stamp_ns(epoch * self.scenario.epoch_duration)

    def see(self, action: Any) -> None:
        """A closed epoch: the cloud (if heard); a navigating decision: the plan (latched: always)."""
        if isinstance(action, EpochRecord):
            if self._swarm_pub.get_subscription_count():
                e = action.epoch
                msg = m.cloud_msg(e.positions, shown_belief(action.belief), frame_id=FRAME, stamp=self._ns(e.index))
                self._swarm_pub.publish(m.serialize(msg))
                self.sent[SWARM] += 1
        elif isinstance(action, Decided) and action.waypoint is not None:
            t = self._ns(action.epoch)
            states = rollout(action.pose, action.controls, self.scenario.plan_step)
            self._plan_pub.publish(m.serialize(m.path_msg(states, frame_id=FRAME, stamps=[t] * len(states))))
            self.sent[PLAN] += 1

    def close(self, results: Mapping[str, Any] | None = None) -> None:  # noqa: ARG002 - the observers' shape
        """Nothing to end: the publishers go with the node."""
