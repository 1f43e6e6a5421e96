"""The world's DDS end of the navigator: ``robot/neighbours`` out at a decision point, ``robot/cmd`` in.

The world sends the navigator only what the robot hears -- the epoch, the odometry pose and each heard
sensor's body-frame offset and belief (never the target or an absolute position) -- and turns the
navigator's answer into the mission core's ``decided`` event.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np
from rclpy.node import Node
from std_msgs.msg import String

from msgs_json import topics
from msgs_json.cdr import to_cdr
from msgs_json.ros import LATCHED_QOS
from msgs_json.wire import Wire
from world_sim.mission.core import AskNavigator

__all__ = ["NavigatorLink", "decision_of"]


def decision_of(cmd: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments of :meth:`MissionCore.decided` that a decoded ``cmd/1`` payload carries.

    An absent or null waypoint is no waypoint: the robot waits one epoch.
    """
    waypoint = cmd.get("waypoint")
    if waypoint is None:
        return {"waypoint": None}
    smoothing = cmd.get("smoothing")
    return {"waypoint": waypoint, "waypoint_belief": float(cmd.get("waypoint_belief", 0.0)),
            "plan_exact": bool(cmd.get("plan_exact", False)),
            "controls": np.asarray(cmd["controls"], dtype=float).reshape(-1, 3),
            "smoothing": None if smoothing is None else float(smoothing), "channel": cmd.get("channel")}


def _heard_sensors(a: AskNavigator) -> list[dict[str, Any]]:
    """The ``sensors`` of ``neighbours/1``: rel and belief, and with several targets ``more_beliefs``."""
    rel = [[float(r[0]), float(r[1])] for r in a.heard.rel]
    beliefs = a.heard.beliefs.tolist()
    if a.heard.beliefs.ndim == 1:
        return [{"rel": r, "belief": b} for r, b in zip(rel, beliefs)]
    return [{"rel": r, "belief": b[0], "more_beliefs": b[1:]} for r, b in zip(rel, beliefs)]


class NavigatorLink:
    """Publishes the decision point's neighbours (again on :meth:`resend`) and hands on each cmd.

    ``on_cmd(payload)`` gets every cmd that decodes and verifies; ``max_epoch()`` bounds a signed cmd's epoch.
    """

    def __init__(self, node: Node, wire: Wire, *, on_cmd: Callable[[dict[str, Any]], None],
                 max_epoch: Callable[[], int]) -> None:
        self.wire = wire
        self._on_cmd = on_cmd
        self._max_epoch = max_epoch
        #: The epoch of the last decision point (the cmd that answers it names it).
        self.cmd_epoch = -1
        self.sent_at = 0.0
        self._payload: dict[str, Any] = {}
        self._cmd_topic = wire.topic(topics.CMD)
        self._neigh_topic = wire.topic(topics.NEIGHBOURS)
        self._pub = node.create_publisher(String, topics.NEIGHBOURS, LATCHED_QOS)
        node.create_subscription(String, topics.CMD, self._on_raw_cmd, LATCHED_QOS, raw=True)

    def ask(self, a: AskNavigator) -> None:
        """Publish the decision point ``a``."""
        self.cmd_epoch = a.epoch
        self._payload = {"epoch": a.epoch, "pose": list(a.pose), "sensors": _heard_sensors(a)}
        if a.unvisited is not None:
            self._payload["unvisited"] = list(a.unvisited)
        if a.pose_cov is not None:  # the odometry's covariance, only when the robot has a motion model
            self._payload["pose_cov"] = [float(v) for v in np.asarray(a.pose_cov).reshape(9)]
        self.resend()

    def resend(self) -> None:
        """Publish the last decision point again, signed afresh."""
        self.sent_at = time.perf_counter()
        self._pub.publish(to_cdr(self.wire.encode(self._neigh_topic, "neighbours", self._payload)))

    def _on_raw_cmd(self, msg: bytes | String) -> None:
        m = self.wire.decode(self._cmd_topic, "cmd", msg, max_epoch=self._max_epoch() if self.wire.signed else None)
        if m is not None:
            self._on_cmd(m)
