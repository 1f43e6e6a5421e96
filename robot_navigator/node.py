"""The robot_navigator ROS 2 node: one :meth:`Navigator.decide` per ``robot/neighbours`` message.

Subscribes ``robot/neighbours`` (``neighbours/1``: the odometry pose, with the odometry's covariance
``pose_cov`` when the robot has a motion model, and the heard sensors as body-frame offsets with their
beliefs) and publishes

- ``robot/cmd`` (``cmd/1``): the plan's controls, empty while waiting; also the waypoint, its belief and
  whether the plan reached it, so the world can log the decision it executes,
- ``robot/waypoint`` (geometry_msgs/PointStamped, frame ``odom``),
- ``robot/plan`` (nav_msgs/Path of the planned states, frame ``odom``),
- ``mission/status`` (``status/1``: waiting / navigating).

A neighbours message of the epoch already decided is answered with the same cmd again (the world
re-sends when it hears nothing), never by deciding twice: a second decision would draw the planner's
random stream again and the mission would no longer be reproducible. A neighbours message older than
the last decision is counted in :attr:`RobotNavigatorNode.stale` and dropped.

With a key (``key``, the ``key_file`` parameter or ``$SWARMNAV_KEY``) every message is signed and verified
per topic (:mod:`msgs_json.wire`). The key is the robot's topic keys (``swarmnav keygen --for navigator``:
neighbours to verify, cmd and status to sign) or the swarm key; a key file without one of them ends the node
at its start, naming the topic. Unsigned, forged, replayed and malformed messages are
counted in :attr:`RobotNavigatorNode.rejected` by reason and dropped, with rate-limited warnings.

A node that starts in the middle of a mission (a restarted navigator) needs no state: it decides on the
next neighbours message it receives (the world's latched last one, or its next re-send).

Every parameter is checked at start-up (:func:`config_from_parameters`): a value of the wrong type or out
of range ends :func:`main` with one line naming it (exit status 2), in the words of the scenario's rules.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from msgs_json import topics
from msgs_json.keys import NodeKey
from msgs_json.cdr import to_cdr
from msgs_json.conversions import path_to_msg, point_to_msg
from msgs_json.ros import AUTO_KEY, LATCHED_QOS, declare_checked, resolve_key, run_node
from msgs_json.wire import Wire
from robot_navigator.navigator import Decision, Navigator, NavigatorConfig
from robot_navigator.smoothing import AUTO, AUTO_PARAMETER
from robot_navigator.surface import KERNELS
from robot_navigator.clearance import ESCAPE_AIMS
from robot_navigator.tracking import TRACKING_MODES

__all__ = ["RobotNavigatorNode", "declare_navigator_parameters", "config_from_parameters", "beliefs_of", "main"]


def declare_navigator_parameters(node: Node, config: NavigatorConfig, seed: int, *,
                                 ignore_override: bool = False) -> tuple[dict[str, Any], int]:
    """Declare ``seed`` and every :class:`NavigatorConfig` field on ``node``; return (values, seed).

    ``bounds`` is 4 floats, ``obstacles`` a flat float array ``[x, y, r, ...]``, ``rbf_smoothing`` a float
    with -1 for "auto" (:data:`~robot_navigator.smoothing.AUTO_PARAMETER`); the other fields keep the type of
    their value in ``config`` (bool, int, float or str).
    """
    values: dict[str, Any] = {}
    seed = int(declare_checked(node, "seed", int(seed), ignore_override=ignore_override))
    for f in dataclasses.fields(NavigatorConfig):
        value = getattr(config, f.name)
        if f.name == "obstacles":
            flat = [float(v) for o in value for v in o]
            # An empty list has no ROS type of its own; declare the type, leave it unset.
            given = declare_checked(node, f.name, flat if flat else Parameter.Type.DOUBLE_ARRAY,
                                    ignore_override=ignore_override)
            values[f.name] = list(given) if given is not None else []
            continue
        if f.name == "bounds":
            value = [float(v) for v in value]
        elif f.name == "rbf_smoothing":
            value = AUTO_PARAMETER if value == AUTO else float(value)
        elif isinstance(value, float):
            value = float(value)
        try:
            values[f.name] = declare_checked(node, f.name, value, ignore_override=ignore_override)
        except ValueError as exc:
            if f.name == "rbf_smoothing":  # e.g. -p rbf_smoothing:=auto, a string
                raise ValueError(f"{exc} (auto is -1 as a ROS parameter)") from None
            raise
    return values, seed


_POSITIVE = ("must be > 0", lambda v, c: v > 0)
_NON_NEGATIVE = ("must be >= 0", lambda v, c: v >= 0)
_AT_LEAST_1 = ("must be >= 1", lambda v, c: v >= 1)
#: What each NavigatorConfig field may hold: the rule of the scenario key of the same name, same words
#: (world_sim.sim.scenario; tests/robot_navigator/test_node.py holds the two to the same messages).
_RULES: dict[str, tuple[str, Any]] = {
    "robot_range": _POSITIVE, "kernel": (f"must be one of {', '.join(KERNELS)}", lambda v, c: v in KERNELS),
    "rbf_sigma": _POSITIVE,
    "rbf_smoothing": ("must be >= 0 or auto (-1 as a ROS parameter)", lambda v, c: v == AUTO_PARAMETER or v >= 0), "waypoint_grid": _POSITIVE, "loc_noise": _NON_NEGATIVE,
    "ml_samples": _AT_LEAST_1, "v_min": ("must be in [0, v_max]", lambda v, c: 0 <= v <= c["v_max"]),
    "v_max": _POSITIVE, "omega_max": _POSITIVE, "plan_iterations": _AT_LEAST_1, "plan_step": _POSITIVE,
    "plan_min_steps": _AT_LEAST_1,
    "plan_max_steps": ("must be >= plan_min_steps", lambda v, c: v >= c["plan_min_steps"]),
    "goal_tolerance": _POSITIVE, "theta": ("must be in (0, 1)", lambda v, c: 0 < v < 1),
    "sensor_range": _POSITIVE, "d_bar": _AT_LEAST_1,
    "tracking": (f"must be one of {', '.join(TRACKING_MODES)}", lambda v, c: v in TRACKING_MODES),
    "actuation_noise": _NON_NEGATIVE, "odometry_noise": _NON_NEGATIVE,
    "escape_turn": (f"must be one of {', '.join(ESCAPE_AIMS)}", lambda v, c: v in ESCAPE_AIMS),
    "margin_sigmas": _POSITIVE, "dead_end_decisions": _NON_NEGATIVE,
}


def config_from_parameters(values: dict[str, Any]) -> NavigatorConfig:
    """The :class:`NavigatorConfig` of :func:`declare_navigator_parameters`' values.

    Raises
    ------
    ValueError
        One line naming the first value out of range (``"kernel: must be one of imq, gaussian, tps, got
        'foo'"``), a number that is not finite, or ``bounds`` / ``obstacles`` of the wrong shape.
    """
    bounds = [float(v) for v in values["bounds"]]
    if len(bounds) != 4:
        raise ValueError(f"bounds: expected 4 numbers xmin, ymin, xmax, ymax, got {len(bounds)}")
    if not all(math.isfinite(v) for v in bounds) or not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
        raise ValueError(f"bounds: expected finite xmin < xmax and ymin < ymax, got {bounds!r}")
    flat = [float(v) for v in values["obstacles"]]
    if len(flat) % 3:
        raise ValueError(f"obstacles: expected a flat list [x, y, r, ...], got {len(flat)} numbers")
    for i in range(0, len(flat), 3):
        if not all(math.isfinite(v) for v in flat[i:i + 3]) or not flat[i + 2] > 0:
            raise ValueError(f"obstacles: radius must be > 0, got {flat[i:i + 3]!r}")
    for name, value in values.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{name}: must be finite, got {value!r}")
        if name in _RULES and not _RULES[name][1](value, values):
            raise ValueError(f"{name}: {_RULES[name][0]}, got {value!r}")
    rest = {k: v for k, v in values.items() if k not in ("bounds", "obstacles")}
    if rest.get("rbf_smoothing") == AUTO_PARAMETER:
        rest["rbf_smoothing"] = AUTO
    return NavigatorConfig(bounds=tuple(bounds), obstacles=tuple(tuple(flat[i:i + 3]) for i in range(0, len(flat), 3)),
                           **rest)


class RobotNavigatorNode(Node):
    """A ROS 2 node wrapping one :class:`Navigator`.

    Parameters
    ----------
    navigator : Navigator, optional
        When omitted it is built from the node's parameters (``seed`` and every NavigatorConfig field),
        which is what ``ros2 run`` does.
    seed : int
        The navigator's seed (shown as the ``seed`` parameter; used only when ``navigator`` is omitted).
    context : rclpy.context.Context, optional
    node_name : str
    parameter_services : bool
    key : SwarmKey, TopicKeys, None or "auto"
        The robot's topic keys or the swarm key (:func:`msgs_json.ros.resolve_key`); None = unsigned messages.
    """

    def __init__(self, *, navigator: Navigator | None = None, seed: int = 0, context: Any = None,
                 node_name: str = "robot_navigator", parameter_services: bool = True,
                 key: NodeKey | str | None = AUTO_KEY) -> None:
        if navigator is not None and not isinstance(navigator, Navigator):
            raise ValueError(f"navigator: expected a Navigator, got {type(navigator).__name__}")
        super().__init__(node_name, context=context, start_parameter_services=parameter_services)
        given = navigator is not None
        config = navigator.config if given else NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0))
        values, seed = declare_navigator_parameters(self, config, seed, ignore_override=given)
        if not given:
            navigator = Navigator(config=config_from_parameters(values), seed=seed)
        self.navigator = navigator
        #: Signing and verification per topic; what was dropped and why.
        self.wire = Wire(key=resolve_key(self, key), sender=node_name, log=self.get_logger().warning)
        self.rejected: Counter[str] = self.wire.rejected
        self.repeats = 0
        self.stale = 0
        self._destroyed = False
        self.last_epoch = -1
        self.last_decision: Decision | None = None
        self._cmd: dict[str, Any] | None = None
        self._neigh_topic = self.wire.topic(topics.NEIGHBOURS)
        self._cmd_topic = self.wire.topic(topics.CMD)
        self._status_topic = self.wire.topic(topics.STATUS)
        self._cmd_pub = self.create_publisher(String, topics.CMD, LATCHED_QOS)
        self._wp_pub = self.create_publisher(PointStamped, topics.WAYPOINT, LATCHED_QOS)
        self._plan_pub = self.create_publisher(Path, topics.PLAN, LATCHED_QOS)
        self._status_pub = self.create_publisher(String, topics.STATUS, LATCHED_QOS)
        # raw=True: the callback gets the serialized String and decodes it itself (msgs_json.wire).
        self.create_subscription(String, topics.NEIGHBOURS, self._on_neighbours, LATCHED_QOS, raw=True)

    def _publish_cmd(self) -> None:
        # Signed afresh every time: the world rejects a repeated nonce as a replay.
        self._cmd_pub.publish(to_cdr(self.wire.encode(self._cmd_topic, "cmd", self._cmd)))

    def destroy_node(self) -> None:
        self._destroyed = True  # an executor may still hand over samples queued before
        super().destroy_node()

    def _on_neighbours(self, msg: bytes | String) -> None:
        if self._destroyed:
            return
        m = self.wire.decode(self._neigh_topic, "neighbours", msg)
        if m is None:
            return
        epoch = m["epoch"]
        if epoch == self.last_epoch:
            self.repeats += 1
            self._publish_cmd()
            return
        if epoch < self.last_epoch:
            self.stale += 1  # an old decision point, answered already
            return
        pose = tuple(float(v) for v in m["pose"])
        rel = np.asarray([s["rel"] for s in m["sensors"]], dtype=float).reshape(-1, 2)
        try:
            beliefs, unvisited = beliefs_of(m)
            decision = self.navigator.decide(pose, rel, beliefs, epoch=epoch, unvisited=unvisited,
                                             pose_cov=m.get("pose_cov"))
        except ValueError as exc:
            self.wire.reject("neighbours", exc, reason="neighbours:navigator")
            return
        self.last_epoch = epoch
        self.last_decision = decision
        self._publish(epoch, decision)

    def _publish(self, epoch: int, d: Decision) -> None:
        stamp = self.get_clock().now().to_msg()
        if d.state == "waiting":
            cmd = {"epoch": epoch, "plan_id": self.navigator.decisions, "controls": [], "waypoint": None,
                   "waypoint_belief": 0.0, "plan_exact": False}
            status = {"epoch": epoch, "state": "waiting", "waypoint_belief": 0.0, "waypoint": None,
                      "message": f"no positive belief among {d.heard} heard sensors"}
        else:
            wp = [float(d.waypoint[0]), float(d.waypoint[1])]
            cmd = {"epoch": epoch, "plan_id": self.navigator.decisions,
                   "controls": np.asarray(d.plan.controls, dtype=float).reshape(-1, 3).tolist(),
                   "waypoint": wp, "waypoint_belief": float(d.waypoint_belief), "plan_exact": bool(d.plan.exact)}
            if d.smoothing is not None:
                cmd["smoothing"] = float(d.smoothing)
            if d.channel is not None:
                cmd["channel"] = int(d.channel)
            status = {"epoch": epoch, "state": "navigating", "waypoint_belief": float(d.waypoint_belief),
                      "waypoint": wp, "message": f"plan of {len(cmd['controls'])} controls, "
                                                 f"{'exact' if d.plan.exact else 'approximate'}"}
            self._wp_pub.publish(point_to_msg(wp[0], wp[1], frame_id="odom", stamp=stamp))
            self._plan_pub.publish(path_to_msg(np.asarray(d.plan.states, dtype=float).reshape(-1, 3),
                                               frame_id="odom", stamp=stamp))
        self._cmd = cmd
        self._publish_cmd()
        self._status_pub.publish(to_cdr(self.wire.encode(self._status_topic, "status", status)))


def beliefs_of(m: dict) -> tuple[np.ndarray, list[int] | None]:
    """The heard beliefs of a decoded ``neighbours/1``, shape (M,), or (M, K) with several targets, and
    the unvisited channels (None with one target).

    Raises
    ------
    ValueError
        If the sensors do not all carry the same number of beliefs.
    """
    sensors, unvisited = m["sensors"], m.get("unvisited")
    if unvisited is None and not any("more_beliefs" in s for s in sensors):
        return np.asarray([s["belief"] for s in sensors], dtype=float), None
    rows = [[s["belief"], *s.get("more_beliefs", ())] for s in sensors]
    k = len(rows[0]) if rows else 1 + max(unvisited or [0])
    if any(len(r) != k for r in rows):
        raise ValueError("neighbours/1: sensors: every sensor must carry the same number of beliefs")
    return np.asarray(rows, dtype=float).reshape(-1, k), unvisited


def main(args: list[str] | None = None) -> None:
    """``ros2 run robot_navigator robot_navigator --ros-args -p seed:=0 -p bounds:=[0.,0.,500.,500.]``."""
    run_node(RobotNavigatorNode, args, "robot_navigator")


if __name__ == "__main__":
    main()
