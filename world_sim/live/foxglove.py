"""The mission served live over the Foxglove WebSocket protocol (``--foxglove PORT``), with ``foxglove-sdk``.

:class:`FoxgloveView` observes the mission core's action stream (``see(action)`` for every action,
``close(results)`` at the end) and logs what a person watches to typed Foxglove channels, which the SDK's
WebSocket server (subprotocol ``foxglove.sdk.v1``, protobuf payloads) serves to Foxglove or Lichtblick:

==================== ====================== =========  ===========================================================
topic                schema                 frame      what
==================== ====================== =========  ===========================================================
``/world/swarm``     foxglove.PointCloud    world      every sensor: x, y, z = 0 and ``belief`` (float32)
``/world/robot_pose`` foxglove.PoseInFrame  world      the robot's true pose at the end of the epoch
``/world/scene``     foxglove.SceneUpdate   world      area, target and its ε circle, obstacles, the driven trail;
                                                       several or moving targets: each where it is this epoch,
                                                       red until visited, then green
``/robot/plan``      foxglove.PosesInFrame  odom       the leg being driven: the plan's controls rolled out from
                                                       the decision's pose (empty while waiting)
``/robot/waypoints`` foxglove.SceneUpdate   odom       every waypoint so far, joined in order
``/tf``              foxglove.FrameTransforms          world → odom (identity: in simulation the odometry frame
                                                       coincides with the world frame), odom → base_link
``/mission/status``  foxglove.Log                      each decision, and how the mission ended
==================== ====================== =========  ===========================================================

Every message is stamped in sim time (epoch × epoch duration), and the server broadcasts that time
(capability ``time``), as ``/clock`` does over ROS. The WebSocket protocol keeps nothing for a client that
joins late, so every epoch carries the whole picture. With ``epoch_rate_hz`` the view paces the mission:
:meth:`see` sleeps after each epoch so that epochs pass at that rate (``swarmnav run --foxglove``).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

import foxglove
import numpy as np
from foxglove import channels as fc
from foxglove import messages as fm
from foxglove.websocket import Capability, StatusLevel

from msgs_json.planar import CLOUD_DTYPE, CLOUD_FIELDS, cloud_points, shown_belief
from robot_navigator.kinematics import rollout
from world_sim.errors import InputError
from world_sim.mission.core import Decided, EpochRecord, Finish
from world_sim.sim.scenario import Scenario

__all__ = ["FoxgloveView", "ViewError", "TOPICS", "POINT_FIELDS", "check_port", "open_view"]

#: topic -> schema name of every channel the view serves.
TOPICS = {
    "/world/swarm": "foxglove.PointCloud",
    "/world/robot_pose": "foxglove.PoseInFrame",
    "/world/scene": "foxglove.SceneUpdate",
    "/robot/plan": "foxglove.PosesInFrame",
    "/robot/waypoints": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransforms",
    "/mission/status": "foxglove.Log",
}

#: The float32 fields of each point of ``/world/swarm``, in order.
POINT_FIELDS = CLOUD_FIELDS
_POINT_FIELDS = [fm.PackedElementField(name=name, offset=4 * i, type=fm.PackedElementFieldNumericType.Float32)
                 for i, name in enumerate(POINT_FIELDS)]
_RED = fm.Color(r=0.85, g=0.1, b=0.1, a=1.0)
_GREY = fm.Color(r=0.5, g=0.5, b=0.5, a=0.8)
_BLACK = fm.Color(r=0.1, g=0.1, b=0.1, a=1.0)
_ORANGE = fm.Color(r=1.0, g=0.55, b=0.0, a=1.0)
_AREA = fm.Color(r=0.3, g=0.3, b=0.8, a=1.0)
_GREEN = fm.Color(r=0.1, g=0.7, b=0.2, a=1.0)
_CIRCLE_POINTS = 64


class ViewError(InputError):
    """The view cannot serve (the port is taken, or cannot be bound): one line naming the address."""


def check_port(port: object, name: str = "port") -> int:
    """``port`` as a TCP port in [0, 65535] (0: the system picks a free one); else a one-line ValueError."""
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise ValueError(f"{name}: expected an integer in [0, 65535] (0 = any free port), got {port!r}")
    return port


def _stamp(seconds: float) -> fm.Timestamp:
    sec = int(math.floor(seconds))
    return fm.Timestamp(sec, int(round((seconds - sec) * 1e9)) % 1_000_000_000)


def _yaw(yaw: float) -> fm.Quaternion:
    """A rotation by ``yaw`` about z."""
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def _pose(x: float, y: float, yaw: float = 0.0, z: float = 0.0) -> fm.Pose:
    """A planar pose (the SDK's messages have no getters, hence :func:`_yaw` apart)."""
    return fm.Pose(position=fm.Vector3(x=float(x), y=float(y), z=float(z)), orientation=_yaw(yaw))


def _circle(cx: float, cy: float, r: float, color: fm.Color, thickness: float = 1.0) -> fm.LinePrimitive:
    a = np.linspace(0.0, 2.0 * math.pi, _CIRCLE_POINTS, endpoint=False)
    return fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineLoop, thickness=thickness, color=color,
                            points=[fm.Point3(x=float(cx + r * c), y=float(cy + r * s)) for c, s in
                                    zip(np.cos(a), np.sin(a))])


def _strip(xy: np.ndarray, color: fm.Color, thickness: float) -> fm.LinePrimitive:
    return fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, thickness=thickness, color=color,
                            points=[fm.Point3(x=float(x), y=float(y)) for x, y in xy])


class FoxgloveView:
    """A mission served live on ``ws://host:port`` (see the module docstring for the channels).

    Parameters
    ----------
    port : int
        TCP port in [0, 65535]; 0 picks a free one (:attr:`port` says which).
    scenario : Scenario
        The mission's scenario (area, target, ε, obstacles, epoch duration, plan step).
    epoch_rate_hz : float, optional
        Pace the mission: :meth:`see` of an epoch returns no sooner than 1 / rate after the last one.
        None: no pacing (a driver with its own clock, such as ``launch``).
    host : str
        Address to listen on (default loopback only).
    linger_s : float
        Seconds :meth:`close` keeps serving after the last messages, so that they reach the clients.
    sleep, clock : callable
        ``time.sleep`` and ``time.monotonic`` (tests pass fakes).

    Raises
    ------
    ValueError
        A bad argument (one line naming it).
    ViewError
        The server cannot listen on ``host:port`` (in use, or not allowed).
    """

    def __init__(self, *, port: int, scenario: Scenario, epoch_rate_hz: float | None = None,
                 host: str = "127.0.0.1", linger_s: float = 0.5, sleep: Callable[[float], None] = time.sleep,
                 clock: Callable[[], float] = time.monotonic) -> None:
        check_port(port)
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
        if epoch_rate_hz is not None and not (isinstance(epoch_rate_hz, (int, float)) and epoch_rate_hz > 0):
            raise ValueError(f"epoch_rate_hz: must be > 0 (or None: no pacing), got {epoch_rate_hz!r}")
        if not (isinstance(linger_s, (int, float)) and linger_s >= 0):
            raise ValueError(f"linger_s: must be >= 0, got {linger_s!r}")
        self.scenario = scenario
        self.period = None if epoch_rate_hz is None else 1.0 / float(epoch_rate_hz)
        self.linger_s = float(linger_s)
        self._sleep, self._clock = sleep, clock
        # A context of its own: the channels are served by this server only, and go when it stops.
        self._ctx = foxglove.Context()
        try:
            self.server = foxglove.start_server(name="swarmnav", host=host, port=port, context=self._ctx,
                                                capabilities=[Capability.Time])
        except (RuntimeError, OverflowError) as exc:
            reason = str(exc).removeprefix("FoxgloveError: ")
            raise ViewError(f"cannot serve the live view on {host}:{port}: {reason}") from None
        self.host = host
        #: The port listened on (the one picked when ``port`` was 0).
        self.port: int = self.server.port
        ctx = self._ctx
        self._swarm = fc.PointCloudChannel("/world/swarm", context=ctx)
        self._pose = fc.PoseInFrameChannel("/world/robot_pose", context=ctx)
        self._scene = fc.SceneUpdateChannel("/world/scene", context=ctx)
        self._plan = fc.PosesInFrameChannel("/robot/plan", context=ctx)
        self._waypoints = fc.SceneUpdateChannel("/robot/waypoints", context=ctx)
        self._tf = fc.FrameTransformsChannel("/tf", context=ctx)
        self._status = fc.LogChannel("/mission/status", context=ctx)
        self._static = self._static_entities()
        self._plan_poses: list[fm.Pose] = []
        self._waypoint_xy: list[tuple[float, float]] = []
        self._trail: list[tuple[float, float]] = [(float(scenario.robot_start[0]), float(scenario.robot_start[1]))]
        self._epoch = 0
        self._due: float | None = None
        self.closed = False
        #: Messages logged per topic (what was built and handed to the server).
        self.sent: dict[str, int] = dict.fromkeys(TOPICS, 0)

    @property
    def url(self) -> str:
        """``ws://host:port`` to open in a viewer."""
        return f"ws://{self.host}:{self.port}"

    # ------------------------------------------------------------------ the action stream
    def see(self, action: Any) -> None:
        """Take one action of the mission core (others than Decided, EpochRecord and Finish show nothing)."""
        if self.closed:
            return
        if isinstance(action, EpochRecord):
            self._epoch_closed(action)
        elif isinstance(action, Decided):
            self._decided(action)
        elif isinstance(action, Finish):
            level = fm.LogLevel.Info if action.success else fm.LogLevel.Warning
            self._log(level, f"mission over after {self._epoch} epochs: {action.reason}")

    def close(self, results: dict[str, Any] | None = None) -> None:  # noqa: ARG002 - the observers' shape
        """Stop serving after ``linger_s`` (a no-op the second time). ``results``: the mission's, or None."""
        if self.closed:
            return
        self.closed = True
        # The SDK closes every connection without a close code (1005) and viewers then report a failed
        # connection; a status message first tells the person watching that the end was meant.
        ended = "broke off" if results is None else f"over after {results.get('epochs', self._epoch)} epochs"
        self.server.publish_status(f"swarmnav: the mission is {ended}; the live view stops serving",
                                   StatusLevel.Info, id="swarmnav-end")
        if self.linger_s:
            self._sleep(self.linger_s)
        self.server.stop()
        for ch in (self._swarm, self._pose, self._scene, self._plan, self._waypoints, self._tf, self._status):
            ch.close()

    # ------------------------------------------------------------------ what each action shows
    def _time(self, epoch: int) -> tuple[float, int]:
        t = epoch * self.scenario.epoch_duration
        return t, int(round(t * 1e9))

    def _log(self, level: fm.LogLevel, message: str) -> None:
        t, ns = self._time(self._epoch)
        self._status.log(fm.Log(timestamp=_stamp(t), level=level, message=message, name="world_sim"), log_time=ns)
        self.sent["/mission/status"] += 1

    def _decided(self, d: Decided) -> None:
        self._epoch = d.epoch
        if d.waypoint is None:
            self._plan_poses = []
            self._log(fm.LogLevel.Info, f"epoch {d.epoch}: no waypoint yet; the robot waits one epoch")
            return
        states = rollout(d.pose, np.asarray(d.controls, dtype=float).reshape(-1, 3), self.scenario.plan_step)
        self._plan_poses = [_pose(x, y, yaw) for x, y, yaw in states]
        wx, wy = float(d.waypoint[0]), float(d.waypoint[1])
        self._waypoint_xy.append((wx, wy))
        self._log(fm.LogLevel.Info, f"epoch {d.epoch}: waypoint ({wx:.1f}, {wy:.1f}), belief "
                                    f"{d.waypoint_belief:.3f}; plan of {len(d.controls)} controls, "
                                    f"{'exact' if d.plan_exact else 'approximate'}")

    def _epoch_closed(self, rec: EpochRecord) -> None:
        e = rec.epoch
        self._epoch = e.index
        x, y, yaw = (float(v) for v in rec.robot_pose)
        self._trail.append((x, y))
        t, ns = self._time(e.index)
        ts = _stamp(t)
        self.server.broadcast_time(ns)
        if self._swarm.has_sinks():
            pts = cloud_points(e.positions, shown_belief(rec.belief))  # several targets: the highest belief
            self._publish(self._swarm, "/world/swarm", ns, fm.PointCloud(
                timestamp=ts, frame_id="world", pose=_pose(0.0, 0.0), point_stride=CLOUD_DTYPE.itemsize,
                fields=_POINT_FIELDS, data=pts.tobytes()))
        self._publish(self._pose, "/world/robot_pose", ns,
                      fm.PoseInFrame(timestamp=ts, frame_id="world", pose=_pose(x, y, yaw)))
        self._publish(self._tf, "/tf", ns, fm.FrameTransforms(transforms=[
            fm.FrameTransform(timestamp=ts, parent_frame_id="world", child_frame_id="odom",
                              translation=fm.Vector3(), rotation=fm.Quaternion(w=1.0)),
            fm.FrameTransform(timestamp=ts, parent_frame_id="odom", child_frame_id="base_link",
                              translation=fm.Vector3(x=x, y=y), rotation=_yaw(yaw))]))
        self._publish(self._plan, "/robot/plan", ns,
                      fm.PosesInFrame(timestamp=ts, frame_id="odom", poses=self._plan_poses))
        if self._scene.has_sinks():
            trail = fm.SceneEntity(timestamp=ts, frame_id="world", id="trail",
                                   lines=[_strip(np.asarray(self._trail), _BLACK, 1.0)])
            moving = [] if rec.visited is None or e.targets is None else [fm.SceneEntity(
                timestamp=ts, frame_id="world", id="target", **self._targets_now(e.targets, rec.visited))]
            self._publish(self._scene, "/world/scene", ns, fm.SceneUpdate(
                entities=[fm.SceneEntity(timestamp=ts, frame_id="world", id=k, **v) for k, v in self._static]
                + moving + [trail]))
        if self._waypoints.has_sinks() and self._waypoint_xy:
            xy = np.asarray(self._waypoint_xy)
            spheres = [fm.SpherePrimitive(pose=_pose(wx, wy), size=fm.Vector3(x=6.0, y=6.0, z=6.0), color=_ORANGE)
                       for wx, wy in xy]
            self._publish(self._waypoints, "/robot/waypoints", ns, fm.SceneUpdate(entities=[fm.SceneEntity(
                timestamp=ts, frame_id="odom", id="waypoints", spheres=spheres,
                lines=[_strip(xy, _ORANGE, 0.5)] if len(xy) > 1 else None)]))
        self._pace()

    def _publish(self, channel: Any, topic: str, ns: int, msg: Any) -> None:
        if channel.has_sinks():  # the SDK drops a message nobody subscribed to; do not count it
            channel.log(msg, log_time=ns)
            self.sent[topic] += 1

    def _pace(self) -> None:
        if self.period is None:
            return
        now = self._clock()
        # One period after the last epoch's deadline; a slow epoch resets the schedule rather than bursting.
        self._due = now if self._due is None else max(self._due + self.period, now)
        if self._due > now:
            self._sleep(self._due - now)

    def _targets_now(self, where: Any, visited: Any) -> dict[str, Any]:
        """The ``target`` entity's primitives: each target and its ε circle at ``where`` (K, 2), by ``visited``."""
        eps = float(self.scenario.epsilon)
        pts = [(float(x), float(y), _GREEN if seen else _RED) for (x, y), seen in zip(np.asarray(where), visited)]
        return {"spheres": [fm.SpherePrimitive(pose=_pose(tx, ty), size=fm.Vector3(x=8.0, y=8.0, z=8.0), color=c)
                            for tx, ty, c in pts],
                "lines": [_circle(tx, ty, eps, c) for tx, ty, c in pts]}

    def _static_entities(self) -> list[tuple[str, dict[str, Any]]]:
        """The world's fixed entities (frame world): area bounds, the one target and its ε circle, obstacles.

        Several or moving targets are drawn each epoch where they are instead (:meth:`_targets_now`).
        """
        s = self.scenario
        w, h = float(s.area_width), float(s.area_height)
        area = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineLoop, thickness=1.0, color=_AREA,
                                points=[fm.Point3(x=px, y=py) for px, py in ((0, 0), (w, 0), (w, h), (0, h))])
        out: list[tuple[str, dict[str, Any]]] = [("area", {"lines": [area]})]
        if not (s.targets or s.target_speed > 0):
            out.append(("target", self._targets_now(s.target_points, (False,))))
        obstacles = np.asarray(s.obstacles, dtype=float).reshape(-1, 3)
        if obstacles.size:
            out.append(("obstacles", {"cylinders": [
                fm.CylinderPrimitive(pose=_pose(ox, oy, z=1.0), size=fm.Vector3(x=2 * r, y=2 * r, z=2.0),
                                     bottom_scale=1.0, top_scale=1.0, color=_GREY) for ox, oy, r in obstacles]}))
        return out


def open_view(port: int, scenario: Scenario, *, epoch_rate_hz: float | None = None, option: str = "--foxglove",
              stream: Any = None) -> FoxgloveView:
    """The command line's view: started before any work, its address said on ``stream`` (default stderr).

    Raises
    ------
    ViewError
        A bad port, or one in use (one line naming ``option``).
    """
    import sys

    try:
        view = FoxgloveView(port=check_port(port, option), scenario=scenario, epoch_rate_hz=epoch_rate_hz)
    except ValueError as exc:
        message = str(exc)
        raise ViewError(message if message.startswith(option) else f"{option}: {message}") from None
    stream = sys.stderr if stream is None else stream
    pace = f", {epoch_rate_hz:g} epochs/s" if epoch_rate_hz else ""
    stream.write(f"foxglove: serving the mission live on {view.url}{pace} (Foxglove WebSocket, subprotocol "
                 f"foxglove.sdk.v1: open it in Foxglove, or Lichtblick >= 1.22.1)\n")
    stream.flush()
    return view
