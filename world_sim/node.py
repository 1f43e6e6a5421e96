"""The world_sim ROS 2 node: radio, physics, ranging, robot motion and the end of the mission.

It runs :func:`world_sim.mission.run_mission`'s loop as an event-driven state machine over ROS topics
(``docs/DESIGN.md``, "ROS 2 topics and the lockstep protocol"):

1. *discovery*: wait for every sensor's epoch-0 tx and for every rx/detect topic to have a subscriber;
2. *decision point*: publish ``robot/neighbours`` (what :func:`~world_sim.sim.ranging.hear_sensors` gives) and
   wait for ``robot/cmd``; empty controls (no waypoint) → one epoch, otherwise
   :func:`~world_sim.sim.robot.drive` the controls and run ``leg.epochs`` epochs;
3. *epoch k*: :meth:`World.step_epoch`, then to each sensor its ``rx`` (the beliefs of epoch k-1 of its
   neighbours of epoch k) and ``detect``; the epoch closes when every sensor's tx of epoch k arrived
   (lockstep) or at the next tick of a wall-clock timer (``epoch_rate_hz``);
4. back to 2 until ``drive`` reports the target reached or ``max_epochs`` is passed.

The sensors of failed sensors (``failure_fraction``) still get an empty rx and ``detected: false`` each
epoch: the failure is in the radio (nobody hears them, they hear nobody), and their belief then decays
exactly as in :func:`sensor_agent.gossip.gossip_step`, so the trace matches ``swarmnav run``.

With ``lockstep`` and the same seed, results.json and the trace equal those of ``run_mission``: the same
streams drive the world, the navigator gets bit-identical inputs (JSON carries floats as their repr) and
the same bookkeeping (:mod:`world_sim.mission.summary`) writes the results.

Authentication: with a swarm key every message is signed and verified per topic
(:mod:`sensor_agent.wire`); a re-send is signed again (a repeated nonce is a replay). What the world
dropped goes into results.json: ``security`` (verifier outcomes, reasons, warnings) and
``transport.rejected``.

Dead sensors: a sensor silent for ``dead_after`` seconds while the world waits for it (lockstep or not) is
marked dead (:meth:`WorldSimNode.mark_dead`, also called by a launcher that saw its process exit): the
world stops waiting for it, it stops moving and talking (``World.alive``), the robot no longer hears it,
and results.json lists it under ``transport.dead``. A mission with dead sensors goes on; in lockstep it
no longer equals ``run_mission`` from that epoch on.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from typing import Any, Callable

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from msgs_json.auth import SwarmKey
from msgs_json.cdr import to_cdr
from msgs_json.conversions import mission_markers, pose_to_msg
from msgs_json.ros import AUTO_KEY, LATCHED_QOS, SENSOR_QOS, STREAM_QOS, resolve_key, ros_session, spin_until
from msgs_json.topics import sensor_topic
from msgs_json.wire import Wire, detect_body, rx_body, rx_item
from world_sim.sim.setup import Streams, setup_mission
from world_sim.sim.ranging import hear_sensors
from world_sim.mission.results import TraceWriter
from world_sim.sim.robot import Leg, drive
from world_sim.sim.scenario import KINDS, Scenario, from_mapping
from world_sim.mission.summary import finish_results, new_results, record_decision, record_leg
from world_sim.sim.world import World

__all__ = ["WorldSimNode", "declare_scenario_parameters", "scenario_from_parameters", "main"]

_DISCOVERY, _DECIDING, _ADVANCING, _DONE = "discovery", "deciding", "advancing", "done"


# ----------------------------------------------------------------------
# Scenario <-> ROS parameters: one flat namespace, the scenario's own key names.

def _param_type(kind: str) -> Parameter.Type:
    return {"float": Parameter.Type.DOUBLE, "int": Parameter.Type.INTEGER, "bool": Parameter.Type.BOOL,
            "str": Parameter.Type.STRING, "point": Parameter.Type.DOUBLE_ARRAY,
            "circles": Parameter.Type.DOUBLE_ARRAY, "optional_int": Parameter.Type.INTEGER}[kind]


def _to_param_value(kind: str, value: Any) -> Any:
    if kind == "point":
        return [float(v) for v in value]
    if kind == "circles":
        return [float(v) for circle in value for v in circle]
    if kind == "optional_int":
        return 0 if value is None else int(value)  # 0 = estimate d_bar
    return value


def declare_scenario_parameters(node: Node, scenario: Scenario | None = None, *,
                                ignore_override: bool = False) -> dict[str, Any]:
    """Declare every scenario key as a parameter of ``node``; return the values in scenario form.

    Points are 2-float arrays, ``obstacles`` a flat float array ``[x, y, r, ...]`` and ``d_bar`` an
    integer with 0 meaning "estimate".
    """
    scenario = scenario if scenario is not None else Scenario()
    values: dict[str, Any] = {}
    for key, kind in KINDS.items():
        default = _to_param_value(kind, getattr(scenario, key))
        if kind == "circles" and not default:
            # An empty list has no ROS type of its own; declare the type, leave it unset.
            p = node.declare_parameter(key, Parameter.Type.DOUBLE_ARRAY, ignore_override=ignore_override)
            value = list(p.value) if p.value is not None else []
        else:
            p = node.declare_parameter(key, default, ignore_override=ignore_override)
            value = p.value
        values[key] = value
    return values


def scenario_from_parameters(values: dict[str, Any]) -> Scenario:
    """The scenario described by :func:`declare_scenario_parameters`' values."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        kind = KINDS[key]
        if kind == "circles":
            flat = [float(v) for v in value]
            if len(flat) % 3:
                raise ValueError(f"obstacles: expected a flat list [x, y, r, ...], got {len(flat)} numbers")
            value = [flat[i:i + 3] for i in range(0, len(flat), 3)]
        elif kind == "point":
            value = list(value)
        elif kind == "optional_int":
            value = None if int(value) == 0 else int(value)
        out[key] = value
    return from_mapping(out, source="parameters")


def _stamp(seconds: float) -> Time:
    sec = int(math.floor(seconds))
    return Time(sec=sec, nanosec=int(round((seconds - sec) * 1e9)) % 1_000_000_000)


# ----------------------------------------------------------------------
class WorldSimNode(Node):
    """The simulated world as a ROS 2 node.

    Parameters
    ----------
    scenario : Scenario
        Resolved (``d_bar`` set), e.g. by :func:`world_sim.mission.resolve_scenario`.
    world : World
        Built from ``scenario`` and ``streams`` (motion, detect, channel).
    streams : Streams
        Its ``ranging`` stream blurs what the robot hears.
    lockstep : bool
        Close an epoch when every sensor answered (deterministic) instead of on a wall-clock timer.
    trace : TraceWriter, optional
        Written one line per closed epoch; closed when the mission ends.
    d_bar_stats : dict, optional
        What :func:`resolve_scenario` returned, for results.json.
    progress : callable, optional
        Called after every epoch with ``epoch``, ``state``, ``waypoint_belief``, ``distance``.
    context : rclpy.context.Context, optional
    node_name : str
    parameter_services : bool
    epoch_rate_hz, latency, discovery_timeout, resend_period, marker_every, missing_tx, dead_after
        Defaults of the node parameters of the same names; ``latency`` defaults to the scenario's;
        ``dead_after`` (seconds, 0 = never) is how long a sensor may keep the world waiting before it is
        marked dead.
    key : SwarmKey, None or "auto"
        The swarm key (:func:`sensor_agent.node.resolve_key`); None = unsigned messages.
    """

    def __init__(self, *, scenario: Scenario, world: World, streams: Streams, lockstep: bool = True,
                 trace: TraceWriter | None = None, d_bar_stats: dict | None = None,
                 progress: Callable[[dict], None] | None = None, context: Any = None,
                 node_name: str = "world_sim", parameter_services: bool = True, epoch_rate_hz: float = 10.0,
                 latency: float | None = None, discovery_timeout: float = 60.0, resend_period: float = 2.0,
                 marker_every: int = 5, missing_tx: str = "drop", dead_after: float = 10.0,
                 key: SwarmKey | str | None = AUTO_KEY) -> None:
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
        if scenario.d_bar is None:
            raise ValueError("scenario: d_bar must be resolved first (world_sim.mission.resolve_scenario)")
        if not isinstance(world, World) or world.d_bar != scenario.d_bar \
                or world.positions.shape[0] != scenario.n_sensors:
            raise ValueError("world: expected a World built from this scenario")
        if world.epoch != 0:
            raise ValueError(f"world: expected a fresh World (epoch 0), got epoch {world.epoch}")
        super().__init__(node_name, context=context, start_parameter_services=parameter_services)
        self.scenario = s = scenario
        self.world = world
        self.streams = streams
        self.trace = trace
        self.progress = progress
        self._d_bar_stats = dict(d_bar_stats) if d_bar_stats is not None else {"estimated": False}
        declare_scenario_parameters(self, s, ignore_override=True)
        self.lockstep = bool(self.declare_parameter("lockstep", bool(lockstep)).value)
        self.epoch_rate_hz = float(self.declare_parameter("epoch_rate_hz", float(epoch_rate_hz)).value)
        # "latency" is a scenario key, declared above; the keyword overrides the scenario's value.
        self.latency = float(s.latency if latency is None else latency)
        if self.latency != s.latency:
            self.set_parameters([Parameter("latency", Parameter.Type.DOUBLE, self.latency)])
        self.discovery_timeout = float(self.declare_parameter("discovery_timeout", float(discovery_timeout)).value)
        self.resend_period = float(self.declare_parameter("resend_period", float(resend_period)).value)
        self.marker_every = int(self.declare_parameter("marker_every", int(marker_every)).value)
        self.missing_tx = str(self.declare_parameter("missing_tx", str(missing_tx)).value)
        self.dead_after = float(self.declare_parameter("dead_after", float(dead_after)).value)
        if not self.dead_after >= 0:
            raise ValueError(f"dead_after: must be >= 0 (0 = never), got {self.dead_after!r}")
        #: Signing and verification per topic; what was dropped and why.
        self.wire = Wire(key=resolve_key(self, key), sender=node_name, log=self.get_logger().warning)
        if not self.epoch_rate_hz > 0:
            raise ValueError(f"epoch_rate_hz: must be > 0, got {self.epoch_rate_hz!r}")
        if self.latency < 0:
            raise ValueError(f"latency: must be >= 0, got {self.latency!r}")
        if not self.resend_period > 0:
            raise ValueError(f"resend_period: must be > 0, got {self.resend_period!r}")
        if self.missing_tx not in ("drop", "last"):
            raise ValueError(f"missing_tx: must be 'drop' or 'last', got {self.missing_tx!r}")

        n = s.n_sensors
        self.n = n
        self.target = np.asarray(s.target, dtype=float)
        self.pose = (float(s.robot_start[0]), float(s.robot_start[1]), float(s.robot_yaw))
        self.results: dict[str, Any] | None = None
        self.out = new_results(self.pose)
        # Each sensor counts the beliefs it found implausible itself; the world never sees them (the
        # launcher fills in the sum its workers report).
        self.out["implausible_rejected"] = None
        #: Set to the results dict when the mission ends.
        self.done = Future()
        self.phase = _DISCOVERY
        self.robot_state = "waiting"
        self.rejected: Counter[str] = self.wire.rejected
        #: Authentic, well-formed messages that came too late or too early to matter, by kind.
        self.ignored: Counter[str] = Counter()
        self.late_tx = 0  # tx that arrived after their epoch was closed (non-lockstep)
        self.missed_tx = 0  # sensor-epochs closed without that sensor's tx
        self.resent = 0  # rx/detect or neighbours sent again because no answer came
        self.discovery_s: float | None = None
        #: Wall seconds from opening each epoch (rx/detect sent) to closing it (all tx in, or the tick).
        self.epoch_wall: list[float] = []
        # Start-to-start time of consecutive epochs within a leg: everything the world does per epoch
        # (physics, gossip bookkeeping, formatting, signing, the trace) besides the transport span above.
        self.epoch_cycle: list[float] = []
        self._cycle_from: float | None = None

        self.known = np.zeros(n)  # last belief heard from each sensor (nu_0 = 0)
        self.known_epoch = np.full(n, -1, dtype=np.int64)
        self._late_epoch = np.full(n, -1, dtype=np.int64)
        self.fresh = np.zeros(n, dtype=bool)  # tx of the last closed epoch arrived in time
        self.belief = np.zeros(n)  # the world's view of nu after the last closed epoch
        self._replied = np.zeros(n, dtype=bool)
        self._n_replied = 0
        self._open: Any = None  # the Epoch being gossiped, if any
        self._open_k = 0
        self._open_bodies: list[tuple[str, str]] = []  # canonical rx and detect bodies of the open epoch
        self._opened_at = 0.0
        self._opened_first = 0.0
        self._epochs_left = 0
        self._leg: tuple[np.ndarray, Leg] | None = None
        self._leg_epoch = 0
        self._cmd_epoch = -1
        self._neigh: dict[str, Any] = {}
        self._neigh_sent_at = 0.0
        self._last_wp: list[float] | None = None
        self._last_nu_w = 0.0
        self._t0 = time.perf_counter()
        self._mission_t0 = 0.0
        self._in_flight: list[list[Any]] = []  # [timer, epoch, texts] of deliveries held back by latency
        self._sub_ok = np.zeros(n, dtype=bool)
        #: Sensors marked dead (silent for dead_after seconds, or their host gone).
        self.dead = np.zeros(n, dtype=bool)
        self.dead_log: list[dict[str, Any]] = []
        self._n_live = n
        self._heard_at = np.zeros(n)  # perf_counter of each sensor's last authentic tx

        # Delivery in id order. Measured (N=150, 2 workers, signed, 3 runs each): interleaving the workers'
        # shares (bit-reversed ids) made the lockstep epoch slower, median 71 ms against 49 ms.
        self._order = range(n)
        w = self.wire
        self._rx_topic = [w.topic(sensor_topic(i, "rx")) for i in range(n)]
        self._detect_topic = [w.topic(sensor_topic(i, "detect")) for i in range(n)]
        self._tx_topic = [w.topic(sensor_topic(i, "tx")) for i in range(n)]
        self._cmd_topic = w.topic("robot/cmd")
        self._neigh_topic = w.topic("robot/neighbours")
        self._status_topic = w.topic("mission/status")
        self._epoch_topic = w.topic("world/epoch")
        self._rx = [self.create_publisher(String, sensor_topic(i, "rx"), SENSOR_QOS) for i in range(n)]
        self._detect = [self.create_publisher(String, sensor_topic(i, "detect"), SENSOR_QOS) for i in range(n)]
        # raw=True: the callbacks get the serialized String and decode it themselves (sensor_agent.wire).
        self._subs = [self.create_subscription(String, sensor_topic(i, "tx"), self._tx_callback(i), SENSOR_QOS,
                                               raw=True) for i in range(n)]
        self._neigh_pub = self.create_publisher(String, "robot/neighbours", LATCHED_QOS)
        self.create_subscription(String, "robot/cmd", self._on_cmd, LATCHED_QOS, raw=True)
        self._status_pub = self.create_publisher(String, "mission/status", LATCHED_QOS)
        self._epoch_pub = self.create_publisher(String, "world/epoch", LATCHED_QOS)
        self._clock_pub = self.create_publisher(Clock, "/clock", STREAM_QOS)
        self._pose_pub = self.create_publisher(PoseStamped, "world/robot_pose", STREAM_QOS)
        self._marker_pub = self.create_publisher(MarkerArray, "world/markers", LATCHED_QOS)
        self._seen0 = np.zeros(n, dtype=bool)
        self._discovery_timer = self.create_timer(0.05, self._check_discovery)
        self._resend_timer = self.create_timer(self.resend_period / 2.0, self._resend)
        self._tick_timer = None
        if not self.lockstep:
            self._tick_timer = self.create_timer(1.0 / self.epoch_rate_hz, self._tick)

    # ------------------------------------------------------------------ discovery
    def _check_discovery(self) -> None:
        if self.phase != _DISCOVERY:
            return
        todo = np.flatnonzero(~self._sub_ok)
        for i in todo:
            if self._rx[i].get_subscription_count() > 0 and self._detect[i].get_subscription_count() > 0:
                self._sub_ok[i] = True
        if self._sub_ok.all() and self._seen0.all():
            self.discovery_s = time.perf_counter() - self._t0
            self.destroy_timer(self._discovery_timer)
            self.get_logger().info(f"all {self.n} sensors discovered in {self.discovery_s:.1f} s; mission starts")
            self._start()
            return
        if self.discovery_timeout > 0 and time.perf_counter() - self._t0 > self.discovery_timeout:
            missing = np.flatnonzero(~(self._sub_ok & self._seen0))
            shown = ", ".join(str(i) for i in missing[:10]) + (", ..." if missing.size > 10 else "")
            self._finish(reason=f"discovery timeout: {missing.size} of {self.n} sensors not heard after "
                                f"{self.discovery_timeout:g} s (ids {shown})")

    def missing_sensors(self) -> np.ndarray:
        """Ids of sensors not discovered yet (during discovery) or not answered the open epoch."""
        if self.phase == _DISCOVERY:
            return np.flatnonzero(~(self._sub_ok & self._seen0))
        if self._open is not None:
            return np.flatnonzero(~self._replied)
        return np.empty(0, dtype=np.intp)

    # ------------------------------------------------------------------ sensors
    def _tx_callback(self, i: int) -> Callable[[String], None]:
        topic = self._tx_topic[i]
        wire = self.wire

        def on_tx(msg: bytes | String) -> None:
            # An honest sensor is never ahead of the world (see Wire.decode).
            m = wire.decode(topic, "belief", msg, max_epoch=self.world.epoch if wire.signed else None)
            if m is None:
                return
            if m["sender"] != i:
                wire.reject("tx", f"belief/1: sender: expected {i} on this topic, got {m['sender']}",
                            reason="tx:sender")
                return
            self._on_tx(i, m["epoch"], m["belief"])

        return on_tx

    def _on_tx(self, i: int, epoch: int, value: float) -> None:
        if epoch == 0:
            if self.phase == _DISCOVERY:
                self._seen0[i] = True
                self.known[i] = value  # nu_0: 0, or what an insider claims from the start
            else:
                self.ignored["tx:hello"] += 1
            return
        if epoch <= self.known_epoch[i]:
            self.ignored["tx:repeat"] += 1
            return
        if epoch > self.world.epoch:
            self.ignored["tx:future"] += 1  # no such epoch was sent: whoever signed it is confused
            return
        if self.dead[i]:
            self.ignored["tx:dead"] += 1
            return
        self._heard_at[i] = time.perf_counter()
        if self._open is not None and epoch == self._open_k:
            if not self._replied[i]:
                self._replied[i] = True
                self._n_replied += 1
            self.known[i] = value
            self.known_epoch[i] = epoch
            if self.lockstep and self._n_replied == self._n_live:
                self._close_epoch()
        else:
            # Its epoch closed without it. With "last" it still is i's newest belief.
            if epoch <= self._late_epoch[i]:
                return  # a repeat of a late one
            self._late_epoch[i] = epoch
            self.late_tx += 1
            if self.missing_tx == "last":
                self.known[i] = value
                self.known_epoch[i] = epoch

    # ------------------------------------------------------------------ mission flow
    def _start(self) -> None:
        self._mission_t0 = time.perf_counter()
        self._heard_at[:] = self._mission_t0
        self.fresh[:] = True
        self.known_epoch[:] = 0
        self.belief = self.known.copy()
        if self._dist() <= self.scenario.epsilon:
            self.out.update(success=True, reason="reached")
            self._finish()
            return
        self._decision_point()

    def _dist(self) -> float:
        return float(math.hypot(self.pose[0] - self.target[0], self.pose[1] - self.target[1]))

    def _decision_point(self) -> None:
        s = self.scenario
        if self.world.epoch >= s.max_epochs:
            self.out["reason"] = f"max_epochs ({s.max_epochs}) reached at distance {self._dist():.1f}"
            self._finish()
            return
        heard = hear_sensors(self.world.positions, self.belief, self.world.alive, self.pose,
                             robot_range=s.robot_range, noise=s.loc_noise, rng=self.streams.ranging)
        self._cmd_epoch = self.world.epoch
        self._neigh = {
            "epoch": self.world.epoch, "pose": list(self.pose),
            "sensors": [{"rel": [float(r[0]), float(r[1])], "belief": float(b)}
                        for r, b in zip(heard.rel, heard.beliefs)]}
        self.phase = _DECIDING
        self._publish_neighbours()

    def _publish_neighbours(self) -> None:
        self._neigh_sent_at = time.perf_counter()
        self._neigh_pub.publish(to_cdr(self.wire.encode(self._neigh_topic, "neighbours", self._neigh)))

    def _on_cmd(self, msg: bytes | String) -> None:
        m = self.wire.decode(self._cmd_topic, "cmd", msg, max_epoch=self.world.epoch if self.wire.signed else None)
        if m is None:
            return
        if self.phase != _DECIDING or m["epoch"] != self._cmd_epoch:
            self.ignored["cmd:stale"] += 1  # a repeat, or the answer to an earlier decision point
            return
        controls = np.asarray(m["controls"], dtype=float).reshape(-1, 3)
        waypoint = m.get("waypoint")
        navigating = waypoint is not None if "waypoint" in m else controls.shape[0] > 0
        if not navigating:
            self.out["waiting_epochs"] += 1
            self._leg = None
            self._advance(1)
            return
        s = self.scenario
        self.robot_state = "navigating"
        self._last_nu_w = float(m.get("waypoint_belief", 0.0))
        self._last_wp = [float(waypoint[0]), float(waypoint[1])]
        record_decision(self.out, epoch=self.world.epoch, waypoint=np.asarray(waypoint, dtype=float),
                        waypoint_belief=self._last_nu_w, plan_exact=bool(m.get("plan_exact", False)),
                        target=self.target)
        leg = drive(self.pose, controls, step=s.plan_step, epoch_duration=s.epoch_duration,
                    target=(float(self.target[0]), float(self.target[1])), epsilon=s.epsilon)
        self._leg = (controls, leg)
        self._leg_epoch = 0
        self._advance(leg.epochs)

    def _advance(self, epochs: int) -> None:
        self.phase = _ADVANCING
        self._heard_at[:] = time.perf_counter()  # the silence that counts starts when the world waits again
        self._epochs_left = epochs
        if self._tick_timer is not None:
            self._tick_timer.reset()  # a full period for this first epoch
        self._open_epoch()

    def _open_epoch(self, chained: bool = False) -> None:
        now = time.perf_counter()
        if chained and self._cycle_from is not None:
            self.epoch_cycle.append(now - self._cycle_from)
        self._cycle_from = now
        e = self.world.step_epoch()
        k = e.index
        a = e.adjacency
        use_fresh = self.missing_tx == "drop"
        fresh, detected = self.fresh.tolist(), e.detected.tolist()
        indptr, indices = a.indptr.tolist(), a.indices.tolist()
        # Each belief goes into every neighbour's rx: format it once (canonical JSON, see sensor_agent.wire).
        items = [rx_item(j, b) for j, b in enumerate(self.known.tolist())]
        det = (detect_body(k, False), detect_body(k, True))
        bodies = []
        for i in range(self.n):
            row = indices[indptr[i]:indptr[i + 1]]
            bodies.append((rx_body(k, [items[j] for j in row if not use_fresh or fresh[j]]), det[detected[i]]))
        self._open, self._open_k, self._open_bodies = e, k, bodies
        self._replied[:] = False
        self._n_replied = 0
        self._opened_at = self._opened_first = time.perf_counter()
        if self.latency > 0:
            # The channel delays; it does not drop: an epoch that closes first still gets delivered, late.
            entry: list[Any] = [None, k, bodies]
            entry[0] = self.create_timer(self.latency, lambda: self._deliver_delayed(entry))
            self._in_flight.append(entry)
        else:
            self._deliver(self._order)

    def _deliver_delayed(self, entry: list[Any]) -> None:
        timer, k, bodies = entry
        self.destroy_timer(timer)
        if entry in self._in_flight:
            self._in_flight.remove(entry)
        if self.phase != _DONE:
            self._deliver(self._order, bodies, k)

    def _deliver(self, ids, bodies: list[tuple[str, str]] | None = None, epoch: int | None = None) -> None:
        # Signed at each delivery: a re-send needs a fresh nonce.
        bodies, epoch = (self._open_bodies, self._open_k) if bodies is None else (bodies, epoch)
        enc = self.wire.encode_body
        for i in ids:
            rx, det = bodies[i]
            self._detect[i].publish(to_cdr(enc(self._detect_topic[i], epoch, det)))
            self._rx[i].publish(to_cdr(enc(self._rx_topic[i], epoch, rx)))

    def _tick(self) -> None:
        if self.phase == _ADVANCING and self._open is not None:
            self._close_epoch()

    def _close_epoch(self) -> None:
        e = self._open
        self._open = None
        self.epoch_wall.append(time.perf_counter() - self._opened_first)
        missed = int(self._n_live - self._n_replied)  # the dead are not expected to answer
        self.missed_tx += missed
        self.fresh[:] = self._replied
        self.belief = self.known.copy()
        out = self.out
        out["messages"] += int(np.count_nonzero(self.world.alive))
        out["deliveries"] += int(e.adjacency.nnz)
        if self.trace is not None:
            self.trace.epoch(epoch=e.index, positions=e.positions, detected=e.detected,
                             neighbours=e.neighbour_lists(), belief=self.belief)
        if self.progress is not None:
            self.progress({"epoch": e.index, "state": self.robot_state, "waypoint_belief": self._last_nu_w,
                           "distance": self._dist()})
        self._publish_epoch(e)
        self._epochs_left -= 1
        if self._leg is not None:
            self._leg_epoch += 1
        if self._epochs_left > 0:
            self._open_epoch(chained=True)
            return
        if self._leg is not None:
            controls, leg = self._leg
            self._leg = None
            self.pose = record_leg(out, controls=controls, leg=leg)
            if leg.reached:
                self._finish()
                return
        self._decision_point()

    def _publish_epoch(self, e: Any) -> None:
        s = self.scenario
        t = e.index * s.epoch_duration
        stamp = _stamp(t)
        # Nobody listening (the usual headless run): skip building messages nobody reads.
        if self._clock_pub.get_subscription_count():
            self._clock_pub.publish(Clock(clock=stamp))
        self._epoch_pub.publish(to_cdr(self.wire.encode(self._epoch_topic, "epoch",
                                                        {"epoch": e.index, "done": False, "reason": ""})))
        if self._pose_pub.get_subscription_count():
            pose = self.pose
            if self._leg is not None:
                # Where the robot is along the leg at this epoch's end (sampled trajectory).
                _, leg = self._leg
                frac = min(1.0, (self._leg_epoch + 1) * s.epoch_duration / max(leg.duration, 1e-12))
                idx = int(round(frac * (leg.trajectory.shape[0] - 1)))
                pose = tuple(float(v) for v in leg.trajectory[idx])
            self._pose_pub.publish(pose_to_msg(*pose, frame_id="world", stamp=stamp))
        if self.marker_every > 0 and e.index % self.marker_every == 0 and self._marker_pub.get_subscription_count():
            self._publish_markers(stamp)

    def _publish_markers(self, stamp: Time) -> None:
        s = self.scenario
        wps = np.asarray(self.out["waypoints"], dtype=float).reshape(-1, 2)
        self._marker_pub.publish(mission_markers(
            sensor_positions=self.world.positions, beliefs=self.belief, target=self.target,
            obstacles=np.asarray(s.obstacles, dtype=float).reshape(-1, 3),
            trajectory=np.asarray(self.out["trajectory"], dtype=float), waypoints=wps, frame_id="world",
            stamp=stamp))

    # ------------------------------------------------------------------ robustness
    def _resend(self) -> None:
        now = time.perf_counter()
        if self.phase == _DECIDING and now - self._neigh_sent_at > self.resend_period:
            self.resent += 1
            self._publish_neighbours()
            return
        if self.phase != _ADVANCING or self._open is None:
            return
        if self.dead_after > 0:
            silent = np.flatnonzero(~self._replied & ~self.dead & (now - self._heard_at > self.dead_after))
            if silent.size:
                self.mark_dead(silent, f"silent for {self.dead_after:g} s")
                if self._open is None or self.phase != _ADVANCING:
                    return  # marking them closed the epoch
        if self.lockstep and not any(k == self._open_k for _, k, _ in self._in_flight) \
                and now - self._opened_at > self.resend_period:
            # Sensors answer a repeated epoch by re-sending its tx; nothing steps twice.
            ids = np.flatnonzero(~self._replied & ~self.dead)
            self.resent += int(ids.size)
            self._opened_at = now
            self._deliver(ids)

    def mark_dead(self, ids: Any, reason: str) -> np.ndarray:
        """Stop waiting for the sensors ``ids``: they are dead for the rest of the mission.

        They stop moving and talking (``World.alive``), are dropped from rx messages and no longer heard
        by the robot. In lockstep an epoch waiting only for them closes now. Returns the ids newly marked.
        """
        ids = np.unique(np.asarray(ids, dtype=np.intp).reshape(-1))
        if ids.size and (ids.min() < 0 or ids.max() >= self.n):
            raise ValueError(f"ids: sensor ids must be in [0, {self.n - 1}], got {ids.min()}..{ids.max()}")
        new = ids[~self.dead[ids]]
        if not new.size or self.phase == _DONE:
            return new[:0]
        self.dead[new] = True
        self.world.alive[new] = False
        self._n_live = int(self.n - np.count_nonzero(self.dead))
        self._replied[new] = False
        self._n_replied = int(np.count_nonzero(self._replied & ~self.dead))
        self.dead_log.append({"epoch": int(self.world.epoch), "ids": new.tolist(), "reason": reason})
        shown = ", ".join(str(i) for i in new[:10]) + (", ..." if new.size > 10 else "")
        self.get_logger().warning(f"epoch {self.world.epoch}: {new.size} sensors marked dead ({reason}): ids "
                                  f"{shown}; {self._n_live} of {self.n} left")
        if self.lockstep and self._open is not None and self._n_replied == self._n_live:
            self._close_epoch()
        return new

    # ------------------------------------------------------------------ the end
    def interrupt(self, reason: str = "interrupted") -> None:
        """End the mission now with ``success: false`` and ``reason`` (a no-op once it ended)."""
        if self.phase == _DONE:
            return
        self.out.update(success=False, reason=reason)
        self._finish()

    def _finish(self, reason: str | None = None) -> None:
        if self.phase == _DONE:
            return
        if reason is not None:
            self.out.update(success=False, reason=reason)
        self.phase = _DONE
        self._open = None
        for timer in [self._tick_timer, self._resend_timer] + [entry[0] for entry in self._in_flight]:
            if timer is not None:
                self.destroy_timer(timer)
        self._tick_timer = self._resend_timer = None
        self._in_flight = []
        if self.trace is not None:
            self.trace.close()
        started = self._mission_t0 or time.perf_counter()
        out = finish_results(self.out, scenario=self.scenario, world=self.world, pose=self.pose,
                             d_bar_stats=self._d_bar_stats, wall_s=time.perf_counter() - started)
        out["transport"] = {
            "kind": "ros2", "lockstep": self.lockstep,
            "epoch_rate_hz": None if self.lockstep else self.epoch_rate_hz, "latency": self.latency,
            "missing_tx": self.missing_tx, "discovery_s": self.discovery_s, "late_tx": self.late_tx,
            "missed_tx": self.missed_tx, "resent": self.resent, "rejected": dict(self.rejected),
            "ignored": dict(sorted(self.ignored.items())), "dead_after": self.dead_after,
            "dead": list(self.dead_log), "dead_total": int(np.count_nonzero(self.dead)),
            "epoch_ms_median": 1000 * float(np.median(self.epoch_wall)) if self.epoch_wall else None,
            "epoch_ms_p90": 1000 * float(np.percentile(self.epoch_wall, 90)) if self.epoch_wall else None,
            "epoch_cycle_ms_median": 1000 * float(np.median(self.epoch_cycle)) if self.epoch_cycle else None,
        }
        out["security"] = {"world": self.wire.report()}
        self.results = out
        if not self.context.ok():  # shut down under us (Ctrl-C in ros2 run): nobody to tell
            if not self.done.done():
                self.done.set_result(out)
            return
        state = "reached" if out["success"] else "failed"
        self._status_pub.publish(to_cdr(self.wire.encode(self._status_topic, "status", {
            "epoch": self.world.epoch, "state": state, "waypoint_belief": self._last_nu_w,
            "waypoint": self._last_wp, "message": str(out["reason"])[:1000]})))
        self._epoch_pub.publish(to_cdr(self.wire.encode(self._epoch_topic, "epoch", {
            "epoch": self.world.epoch, "done": True, "reason": str(out["reason"])[:1000]})))
        self._publish_markers(_stamp(self.world.epoch * self.scenario.epoch_duration))
        level = self.get_logger().info if out["success"] else self.get_logger().warning
        level(f"mission over after {self.world.epoch} epochs: {out['reason']}")
        if not self.done.done():
            self.done.set_result(out)


# ----------------------------------------------------------------------
def main(args: list[str] | None = None) -> None:
    """``ros2 run world_sim world_sim --ros-args -p n_sensors:=150 -p lockstep:=true -p out:=results.json``.

    The scenario comes from the node's parameters (every scenario key; ``d_bar`` 0 = estimate);
    the sensors and the navigator run as their own nodes.
    """
    from rclpy.experimental import EventsExecutor

    from world_sim.mission.results import write_results

    try:
        with ros_session(args):
            loader = rclpy.create_node("world_sim", start_parameter_services=False, enable_rosout=False)
            try:
                values = declare_scenario_parameters(loader)
                out_path = loader.declare_parameter("out", "").value
                trace_path = loader.declare_parameter("trace", "").value
                scenario = scenario_from_parameters(values)
            except ValueError as exc:
                print(f"world_sim: {exc}", file=sys.stderr)
                raise SystemExit(2) from None
            finally:
                loader.destroy_node()
            setup = setup_mission(scenario)
            scenario, streams, world, stats = setup.scenario, setup.streams, setup.world, setup.d_bar_stats
            trace = TraceWriter(trace_path, scenario.to_dict()) if trace_path else None
            node = WorldSimNode(scenario=scenario, world=world, streams=streams, trace=trace, d_bar_stats=stats)
            node.declare_parameter("out", out_path)
            node.declare_parameter("trace", trace_path)
            node.get_logger().info(f"d_bar = {scenario.d_bar}; waiting for {scenario.n_sensors} sensors")
            executor = EventsExecutor()
            executor.add_node(node)
            try:
                spin_until(executor, context=node.context, future=node.done)
            finally:
                if node.results is None:
                    node.interrupt()
                if out_path:
                    write_results(out_path, node.results)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
