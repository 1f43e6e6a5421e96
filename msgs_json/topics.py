"""The swarm's topic names (relative, so a namespace or a remapping moves them all), one place for both ends.

ROS forbids a name token that starts with a digit, hence the ``s`` before a sensor's id. Nothing here
imports rclpy.
"""

from __future__ import annotations

__all__ = ["sensor_topic", "SENSOR_LEAVES", "NEIGHBOURS", "CMD", "WAYPOINT", "PLAN", "STATUS", "EPOCH",
           "ROBOT_POSE", "MARKERS", "CLOCK", "CONFIG", "radio_topic"]

#: The leaves of a sensor's topics: its belief out (``tx``), its neighbours' beliefs and its detection in.
SENSOR_LEAVES = ("tx", "rx", "detect")
#: world -> navigator, ``neighbours/1``.
NEIGHBOURS = "robot/neighbours"
#: navigator -> world, ``cmd/1``.
CMD = "robot/cmd"
#: navigator, geometry_msgs/PointStamped.
WAYPOINT = "robot/waypoint"
#: navigator, nav_msgs/Path.
PLAN = "robot/plan"
#: navigator, and the world at the end, ``status/1``.
STATUS = "mission/status"
#: world, ``epoch/1``.
EPOCH = "world/epoch"
#: world, ``config/1`` (latched, unsigned): what a sensor host started by hand checks before it starts.
CONFIG = "world/config"
#: world, geometry_msgs/PoseStamped (the true pose).
ROBOT_POSE = "world/robot_pose"
#: world, visualization_msgs/MarkerArray.
MARKERS = "world/markers"
#: world, rosgraph_msgs/Clock (absolute: the one clock of the domain).
CLOCK = "/clock"


def sensor_topic(sensor_id: int, leaf: str) -> str:
    """``sensors/s<id>/<leaf>`` (relative topic name)."""
    return f"sensors/s{int(sensor_id)}/{leaf}"


def radio_topic(shard: int, leaf: str) -> str:
    """``world/radio/r<shard>/<leaf>``: a radio relay's ``down`` (world -> relay) or ``up`` (relay -> world)."""
    if leaf not in ("down", "up"):
        raise ValueError(f"leaf: expected 'down' or 'up', got {leaf!r}")
    return f"world/radio/r{int(shard)}/{leaf}"
