"""A mission as a rosbag2 (MCAP storage, CDR, sim time), written from the mission core's action stream.

:class:`BagRecorder` sees every action :class:`~world_sim.mission.core.MissionCore` returns -- the same
stream in ``swarmnav run`` (:func:`world_sim.mission.runner.run_mission`) and in the world node of
``swarmnav launch`` (:class:`world_sim.node.WorldSimNode`) -- and writes the standard messages a ROS user's
tools show (``ros2 bag``, Foxglove, Lichtblick, PlotJuggler, ``rosbags``). Same seed, same actions, same
bag messages, byte for byte. Stamps and log times are sim time, epoch x ``epoch_duration``.

=====================  ==============================  =============================================
topic                  type                            when
=====================  ==============================  =============================================
``/tf_static``         tf2_msgs/TFMessage              once at 0: world -> odom, identity (below)
``/mission/status``    std_msgs/String (``status/1``)  each decision (waiting / navigating); the end
``/robot/waypoint``    geometry_msgs/PointStamped      each navigating decision, frame ``odom``
``/robot/plan``        nav_msgs/Path                   each navigating decision, frame ``odom``
``/clock``             rosgraph_msgs/Clock             each closed epoch
``/world/robot_pose``  geometry_msgs/PoseStamped       each closed epoch, frame ``world``
``/world/swarm``       sensor_msgs/PointCloud2         each closed epoch: x, y, z = 0, belief (float32)
``/world/markers``     visualization_msgs/MarkerArray  every ``marker_every`` epochs, and at the end
``/world/targets``     geometry_msgs/PoseArray         several or moving targets only: at 0 (the starts)
                                                       and each closed epoch, where each target is
=====================  ==============================  =============================================

The robot's odometry frame coincides with the world frame in simulation (it starts knowing its pose on
its own map), hence the identity transform. The plan is the decision's controls rolled out from the
decision's pose at ``plan_step`` (:func:`robot_navigator.kinematics.rollout`, the samples the world
drives, the plan's control ends among them), every pose stamped at the decision. The markers between
decisions draw the robot's pose of every epoch so far; the final ones the whole driven trajectory of
results.json. With several or moving targets the markers draw every target where it is (red until
visited, then green) instead of the one target, and ``/world/targets`` lets ``swarmnav replay`` judge the
visits again (:mod:`world_sim.record.replay`); a bag of the paper's one standing target has no such topic.
The scenario is in metadata.yaml's ``custom_data`` (``swarmnav/scenario``, JSON).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer

from msgs_json.planar import marker_layers, shown_belief
from msgs_json.schemas import encode
from robot_navigator.kinematics import rollout
from world_sim.mission.core import AskNavigator, Decided, EpochRecord
from world_sim.mission.results import to_jsonable
from world_sim.record import check_new_bag
from world_sim.record import messages as m
from world_sim.sim.scenario import Scenario
from world_sim.sim.world import blocked_links

__all__ = ["BagRecorder", "TOPICS", "TARGETS_TOPIC", "TARGETS_TYPE", "LATCHED", "SCENARIO_KEY", "BAG_SCHEMA_KEY",
           "BAG_SCHEMA"]

#: Every topic of a bag and its type.
TOPICS: dict[str, str] = {
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/mission/status": "std_msgs/msg/String",
    "/robot/waypoint": "geometry_msgs/msg/PointStamped",
    "/robot/plan": "nav_msgs/msg/Path",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/world/robot_pose": "geometry_msgs/msg/PoseStamped",
    "/world/swarm": "sensor_msgs/msg/PointCloud2",
    "/world/markers": "visualization_msgs/msg/MarkerArray",
}
#: Besides, only in the bags of missions with several or moving targets: where each target is.
TARGETS_TOPIC, TARGETS_TYPE = "/world/targets", "geometry_msgs/msg/PoseArray"
#: Offered as the live system offers them: latched (transient local, keep last 1) ...
LATCHED = frozenset({"/tf_static", "/mission/status", "/robot/waypoint", "/robot/plan", "/world/markers"})
# ... the rest reliable, volatile, keep last 10 (msgs_json.ros's STREAM_QOS).
_ZERO = QosTime(sec=0, nsec=0)
_QOS = {latched: Qos(QosHistory.KEEP_LAST, 1 if latched else 10, QosReliability.RELIABLE,
                     QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE, _ZERO, _ZERO,
                     QosLiveliness.AUTOMATIC, _ZERO, False) for latched in (True, False)}
SCENARIO_KEY = "swarmnav/scenario"
BAG_SCHEMA_KEY, BAG_SCHEMA = "swarmnav/bag", "bag/1"


class BagRecorder:
    """Writes a mission's rosbag2 from the core's actions: :meth:`see` each, :meth:`close` at the end.

    Parameters
    ----------
    path : str or Path
        The bag directory to create (metadata.yaml and one .mcap file); must not exist.
    scenario : Scenario
        Resolved (``d_bar`` set): stamps, the plan's step, the markers' target and obstacles.
    marker_every : int
        Epochs between marker arrays (>= 1; the world node's default).
    """

    def __init__(self, path: str | Path, scenario: Scenario, *, marker_every: int = 5) -> None:
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
        if isinstance(marker_every, bool) or not isinstance(marker_every, int) or marker_every < 1:
            raise ValueError(f"marker_every: must be an integer >= 1, got {marker_every!r}")
        self.path = check_new_bag(path)
        self.scenario = s = scenario
        self.marker_every = marker_every
        #: Several or moving targets (the mission keeps a target book): drawn and recorded where they are.
        self._many = bool(s.targets) or s.target_speed > 0
        topics = {**TOPICS, TARGETS_TOPIC: TARGETS_TYPE} if self._many else dict(TOPICS)
        self.counts: dict[str, int] = dict.fromkeys(topics, 0)
        self._dt = float(s.epoch_duration)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.set_custom_data(SCENARIO_KEY, json.dumps(to_jsonable(s.to_dict()), sort_keys=True))
        self._writer.set_custom_data(BAG_SCHEMA_KEY, BAG_SCHEMA)
        self._writer.open()
        self._conn = {topic: self._writer.add_connection(topic, msgtype, typestore=m.TYPESTORE,
                                                         offered_qos_profiles=[_QOS[topic in LATCHED]])
                      for topic, msgtype in topics.items()}
        self._closed = False
        self._heard = 0
        self._poses: list[tuple[float, float, float]] = [(float(s.robot_start[0]), float(s.robot_start[1]),
                                                          float(s.robot_yaw))]
        self._waypoints: list[list[float]] = []
        self._waypoint_belief = 0.0
        self._sensors: tuple[np.ndarray, np.ndarray] = (np.zeros((0, 2)), np.zeros(0))
        #: Where the targets are and which are visited (several or moving targets).
        self._targets = (np.asarray(s.target_points, dtype=float).reshape(-1, 2), (False,) * s.channels)
        self._write("/tf_static", 0, m.tf_static_msg("world", "odom", stamp=0))
        if self._many:
            self._write(TARGETS_TOPIC, 0, m.targets_msg(self._targets[0], frame_id="world", stamp=0))

    def _write(self, topic: str, ns: int, msg: Any) -> None:
        self._writer.write(self._conn[topic], ns, m.serialize(msg))
        self.counts[topic] += 1

    def _ns(self, epoch: int) -> int:
        return m.stamp_ns(epoch * self._dt)

    # ------------------------------------------------------------------ the action stream
    def see(self, action: Any) -> None:
        """Record what ``action`` shows (a decision, a closed epoch); other actions record nothing."""
        if self._closed:
            raise ValueError("action: the bag is closed")
        if isinstance(action, AskNavigator):
            self._heard = int(len(action.heard.beliefs))
        elif isinstance(action, Decided):
            self._decided(action)
        elif isinstance(action, EpochRecord):
            self._epoch(action)

    def _decided(self, d: Decided) -> None:
        t = self._ns(d.epoch)
        if d.waypoint is None:
            self._status(t, {"epoch": d.epoch, "state": "waiting", "waypoint_belief": 0.0, "waypoint": None,
                             "message": f"no positive belief among {self._heard} heard sensors"})
            return
        wp = [float(d.waypoint[0]), float(d.waypoint[1])]
        self._waypoints.append(wp)
        self._waypoint_belief = float(d.waypoint_belief)
        self._status(t, {"epoch": d.epoch, "state": "navigating", "waypoint_belief": self._waypoint_belief,
                         "waypoint": wp, "message": f"plan of {len(d.controls)} controls, "
                                                    f"{'exact' if d.plan_exact else 'approximate'}"})
        self._write("/robot/waypoint", t, m.point_msg(wp[0], wp[1], frame_id="odom", stamp=t))
        states = rollout(d.pose, d.controls, self.scenario.plan_step)
        self._write("/robot/plan", t, m.path_msg(states, frame_id="odom", stamps=[t] * len(states)))

    def _epoch(self, rec: EpochRecord) -> None:
        e = rec.epoch
        t = self._ns(e.index)
        self._poses.append(tuple(float(v) for v in rec.robot_pose))
        self._sensors = (e.positions, shown_belief(rec.belief))  # several targets: the highest belief
        self._write("/clock", t, m.clock_msg(t))
        self._write("/world/robot_pose", t, m.pose_msg(*rec.robot_pose, frame_id="world", stamp=t))
        self._write("/world/swarm", t, m.cloud_msg(e.positions, self._sensors[1], frame_id="world", stamp=t))
        if self._many:
            self._targets = (np.asarray(e.targets, dtype=float), rec.visited)
            self._write(TARGETS_TOPIC, t, m.targets_msg(self._targets[0], frame_id="world", stamp=t))
        if e.index % self.marker_every == 0:
            self._markers(t, np.asarray(self._poses), self._waypoints)

    def _status(self, t: int, payload: dict[str, Any]) -> None:
        self._write("/mission/status", t, m.string_msg(encode("status", payload)))

    def _markers(self, t: int, trajectory: np.ndarray, waypoints: Any, odometry: Any = None) -> None:
        s = self.scenario
        many = {"target": None, "targets": self._targets[0], "visited": self._targets[1]} if self._many \
            else {"target": s.target}
        layers = marker_layers(sensor_positions=self._sensors[0], beliefs=self._sensors[1], **many,
                               obstacles=np.asarray(s.obstacles, dtype=float).reshape(-1, 3),
                               trajectory=trajectory, waypoints=np.asarray(waypoints, dtype=float).reshape(-1, 2),
                               odometry=None if odometry is None else np.asarray(odometry, dtype=float),
                               blocked=blocked_links(self._sensors[0], s) if s.obstacles_block_radio else None)
        self._write("/world/markers", t, m.markers_msg(layers, frame_id="world", stamp=t))

    # ------------------------------------------------------------------ the end
    def close(self, results: Mapping[str, Any] | None = None) -> None:
        """Write the end (status reached / failed, the final markers) from ``results``, then metadata.yaml.

        ``results`` None (the mission broke off): only what was recorded. A second call does nothing.
        """
        if self._closed:
            return
        self._closed = True
        try:
            if results is not None:
                t = self._ns(int(results["epochs"]))
                if self._many and results.get("targets"):
                    self._targets = (self._targets[0], tuple(e["visited_epoch"] is not None
                                                             for e in results["targets"]))
                self._status(t, {"epoch": int(results["epochs"]),
                                 "state": "reached" if results["success"] else "failed",
                                 "waypoint_belief": self._waypoint_belief,
                                 "waypoint": self._waypoints[-1] if self._waypoints else None,
                                 "message": str(results["reason"])[:1000]})
                self._markers(t, np.asarray(results["trajectory"], dtype=float), results["waypoints"],
                              results.get("odometry"))
        finally:
            self._writer.close()

    def __enter__(self) -> "BagRecorder":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
