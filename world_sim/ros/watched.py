"""The world's topics for people and their tools: the epoch tick, sim time, the true pose, the markers.

:class:`WatchedTopics` publishes what a closed epoch and the mission's end show (``world/epoch``, ``/clock``,
``world/robot_pose``, ``world/markers``, ``mission/status``); a message nobody subscribes to is not built.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from msgs_json import topics
from msgs_json.cdr import to_cdr
from msgs_json.conversions import mission_markers, pose_to_msg
from msgs_json.planar import shown_belief
from msgs_json.ros import LATCHED_QOS, STREAM_QOS
from msgs_json.wire import Wire
from world_sim.mission.core import EpochRecord, MissionCore
from world_sim.sim.world import blocked_links

__all__ = ["WatchedTopics", "stamp"]

def stamp(seconds: float) -> Time:
    """A builtin_interfaces/Time of ``seconds`` of sim time."""
    sec = int(math.floor(seconds))
    return Time(sec=sec, nanosec=int(round((seconds - sec) * 1e9)) % 1_000_000_000)


class WatchedTopics:
    """The world node's publishers of what people watch; ``marker_every`` epochs between marker updates."""

    def __init__(self, node: Node, wire: Wire, core: MissionCore, *, marker_every: int) -> None:
        self.core = core
        self.wire = wire
        self.marker_every = marker_every
        self._status_topic = wire.topic(topics.STATUS)
        self._epoch_topic = wire.topic(topics.EPOCH)
        self._status_pub = node.create_publisher(String, topics.STATUS, LATCHED_QOS)
        self._epoch_pub = node.create_publisher(String, topics.EPOCH, LATCHED_QOS)
        self._clock_pub = node.create_publisher(Clock, topics.CLOCK, STREAM_QOS)
        self._pose_pub = node.create_publisher(PoseStamped, topics.ROBOT_POSE, STREAM_QOS)
        self._marker_pub = node.create_publisher(MarkerArray, topics.MARKERS, LATCHED_QOS)

    def epoch(self, rec: EpochRecord) -> None:
        """A closed epoch: the tick always; sim time, the pose and (every ``marker_every``) the markers if heard."""
        t = stamp(rec.epoch.index * self.core.scenario.epoch_duration)
        if self._clock_pub.get_subscription_count():
            self._clock_pub.publish(Clock(clock=t))
        self._epoch_pub.publish(to_cdr(self.wire.encode(self._epoch_topic, "epoch",
                                                        {"epoch": rec.epoch.index, "done": False, "reason": ""})))
        if self._pose_pub.get_subscription_count():
            self._pose_pub.publish(pose_to_msg(*rec.robot_pose, frame_id="world", stamp=t))
        if self.marker_every > 0 and rec.epoch.index % self.marker_every == 0 \
                and self._marker_pub.get_subscription_count():
            self.markers(t)

    def markers(self, t: Time) -> None:
        """Sensors by belief, target, obstacles, trajectory and waypoints, frame ``world``.

        With several or moving targets: sensors by their highest belief, and the targets where they are
        now, visited or not, instead of the one target. With ``obstacles_block_radio``: the links in range
        that the discs block.
        """
        core, out = self.core, self.core.out
        book = core.book
        extra = {} if book is None else {
            "targets": core.world.target_positions(core.world.epoch),
            "visited": [e is not None for e in book.visited_epoch]}
        self._marker_pub.publish(mission_markers(
            sensor_positions=core.world.positions, beliefs=shown_belief(core.belief),
            target=core.target if book is None else None, **extra,
            obstacles=np.asarray(core.scenario.obstacles, dtype=float).reshape(-1, 3),
            trajectory=np.asarray(out["trajectory"], dtype=float),
            waypoints=np.asarray(out["waypoints"], dtype=float).reshape(-1, 2), frame_id="world", stamp=t,
            odometry=np.asarray(out["odometry"], dtype=float) if "odometry" in out else None,
            blocked=blocked_links(core.world.positions, core.scenario) if core.scenario.obstacles_block_radio
            else None))

    def end(self, results: dict[str, Any]) -> None:
        """The mission is over: status reached/failed, the last tick with ``done: true``, the markers."""
        core = self.core
        epoch, reason = core.world.epoch, str(results["reason"])[:1000]
        self._status_pub.publish(to_cdr(self.wire.encode(self._status_topic, "status", {
            "epoch": epoch, "state": "reached" if results["success"] else "failed",
            "waypoint_belief": core.waypoint_belief, "waypoint": core.waypoint, "message": reason})))
        self._epoch_pub.publish(to_cdr(self.wire.encode(self._epoch_topic, "epoch", {
            "epoch": epoch, "done": True, "reason": reason})))
        self.markers(stamp(epoch * core.scenario.epoch_duration))
