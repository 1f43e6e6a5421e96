"""The world_sim ROS 2 node: the mission core (:mod:`world_sim.mission.core`) driven over DDS.

The core decides; this node does the I/O: it discovers the sensors, turns the core's actions into messages
(``robot/neighbours`` at a decision point, each sensor's ``rx`` and ``detect`` for an epoch), turns messages into
the core's events (``robot/cmd`` → a decision, every sensor's ``tx`` → the epoch closed), runs the timers
(wall-clock epochs without lockstep, re-sends, latency) and supervises the sensors (one silent for ``dead_after``
seconds is marked dead; by default both that and the discovery timeout scale with N and the epochs measured,
:mod:`world_sim.ros.timeouts`). docs/DESIGN.md has the topics, the lockstep protocol and the dead-sensor rules.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any, Callable, Sequence

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.task import Future

from std_msgs.msg import String

from msgs_json import SwarmKey, encode, topics
from msgs_json.cdr import to_cdr
from msgs_json.ros import (AUTO_KEY, LATCHED_QOS, check_parameters, declare_checked, resolve_key,
                           run_node)
from msgs_json.wire import Wire
from world_sim.mission.core import AskNavigator, EpochRecord, Finish, MissionCore, NextEpoch, Phase
from world_sim.mission.outputs import MissionOutputs
from world_sim.mission.results import TraceWriter, write_results
from world_sim.mission.summary import results_document
from world_sim.ros.ledger import TxLedger
from world_sim.ros.live_graph import LiveGraphView
from world_sim.ros.navigator_io import NavigatorLink, decision_of
from world_sim.ros.remote import config_payload
from world_sim.ros.params import (WorldNodeOptions, declare_scenario_parameters, declare_world_parameters,
                                  scenario_from_parameters)
from world_sim.ros.sensor_io import SensorChannels
from world_sim.ros.timeouts import AUTO, DiscoveryWatch, auto_dead_after
from world_sim.ros.watched import WatchedTopics
from world_sim.sim.setup import setup_mission

__all__ = ["WorldSimNode", "main"]


class WorldSimNode(Node):
    """The simulated world as a ROS 2 node, around a :class:`~world_sim.mission.core.MissionCore`.

    Parameters
    ----------
    core : MissionCore
        Fresh (not started): ``MissionCore.from_setup(setup, count_implausible=False)`` (the sensors count
        what they drop; a launcher sums their reports).
    trace, progress, observers : optional
        The mission's outputs (:class:`~world_sim.mission.outputs.MissionOutputs`, as for ``run_mission``):
        trace.jsonl; ``progress(dict)`` each epoch; ``see(action)`` each core action, ``close(results)`` at the end.
    context, node_name, parameter_services
        As for :class:`rclpy.node.Node`.
    key : SwarmKey, None or "auto"
        The swarm key (:func:`msgs_json.ros.resolve_key`); None = unsigned messages.
    **options
        :class:`~world_sim.ros.params.WorldNodeOptions` (lockstep, epoch_rate_hz, latency, ...): the
        defaults of the node parameters of the same names.
    """

    def __init__(self, *, core: MissionCore, trace: TraceWriter | None = None,
                 progress: Callable[[dict], None] | None = None, context: Any = None, observers: Sequence = (),
                 node_name: str = "world_sim", parameter_services: bool = True,
                 key: SwarmKey | str | None = AUTO_KEY, **options: Any) -> None:
        if not isinstance(core, MissionCore):
            raise ValueError(f"core: expected a MissionCore, got {type(core).__name__}")
        if core.phase != Phase.READY:
            raise ValueError(f"core: expected a mission not started, got one {core.phase}")
        defaults = WorldNodeOptions(**options)
        super().__init__(node_name, context=context, start_parameter_services=parameter_services)
        self.core = core
        s = core.scenario
        # The bag's swarm cloud and plan on the live graph (world/swarm, world/plan), an observer like the bag.
        self.outputs = MissionOutputs(trace=trace, progress=progress, observers=(*observers, LiveGraphView(self, s)))
        self.options = o = declare_world_parameters(self, s, defaults)
        self.lockstep, self.latency = o.lockstep, o.latency
        self._dead_after_auto = o.dead_after == AUTO
        #: Seconds a sensor may keep the world waiting (0 = never): the option, or its rule's value now.
        self.dead_after = auto_dead_after(s.n_sensors) if self._dead_after_auto else o.dead_after
        #: Signing and verification per topic; what was dropped and why.
        self.wire = Wire(key=resolve_key(self, key), sender=node_name, log=self.get_logger().warning)
        #: What each sensor said and when; the rules of an epoch's tx.
        self.ledger = TxLedger(s.n_sensors, missing_tx=self.options.missing_tx, channels=s.channels,
                               detect_in_rx=o.detect_in_rx)

        self.n = n = s.n_sensors
        #: Set to the results dict when the mission ends.
        self.results: dict[str, Any] | None = None
        self.done = Future()
        self._started = False
        self.rejected: Counter[str] = self.wire.rejected
        #: Authentic, well-formed messages that came too late or too early to matter, by kind.
        self.ignored: Counter[str] = self.ledger.ignored
        self.resent = 0  # rx/detect or neighbours sent again because no answer came
        self.discovery_s: float | None = None
        #: Wall seconds from opening each epoch (rx/detect sent) to closing it (all tx in, or the tick).
        self.epoch_wall: list[float] = []
        # Start-to-start time of consecutive epochs within a leg: everything the world does per epoch
        # (physics, formatting, signing, the trace) besides the transport span above.
        self.epoch_cycle: list[float] = []
        self._cycle_from: float | None = None
        self._open: Any = None  # the Epoch being gossiped, if any
        self._open_bodies: list[tuple[str, str]] = []  # canonical rx and detect bodies of the open epoch
        self._opened_at = self._opened_first = 0.0
        self._t0 = time.perf_counter()
        self._discovery_watch = DiscoveryWatch(s.n_sensors, o.discovery_timeout, self._t0)
        self._mission_t0 = 0.0
        w = self.wire
        self.sensors = SensorChannels(self, w, n, on_tx=self._on_tx, max_epoch=lambda: self.world.epoch,
                                      latency=self.latency, channels=s.channels,
                                      on_sent=lambda k: self.ledger.sent(k, time.perf_counter()),
                                      detect_in_rx=o.detect_in_rx, relays=o.relays)
        self.navigator = NavigatorLink(self, w, on_cmd=self._on_cmd, max_epoch=lambda: self.world.epoch)
        self.watched = WatchedTopics(self, w, core, marker_every=o.marker_every)
        # Latched, for sensor hosts started by hand (swarmnav worker) to check before they start.
        self._config_pub = self.create_publisher(String, topics.CONFIG, LATCHED_QOS)
        self._config_pub.publish(to_cdr(encode("config", config_payload(s.to_dict(), w.fingerprint,
                                                                        detect_in_rx=o.detect_in_rx))))
        self._discovery_timer = self.create_timer(0.05, self._check_discovery)
        self._resend_timer = self.create_timer(self.options.resend_period / 2.0, self._resend)
        self._tick_timer = None
        if not self.lockstep:
            self._tick_timer = self.create_timer(1.0 / self.options.epoch_rate_hz, self._tick)

    # ------------------------------------------------------------------ views of the core
    @property
    def scenario(self):
        return self.core.scenario

    @property
    def world(self):
        return self.core.world

    @property
    def out(self) -> dict[str, Any]:
        """The results being assembled (the core's)."""
        return self.core.out

    @property
    def belief(self) -> np.ndarray:
        """Every sensor's belief after the last closed epoch, as the world heard it."""
        return self.core.belief

    @property
    def dead(self) -> np.ndarray:
        return self.core.dead

    @property
    def observers(self) -> tuple:
        """The mission's observers (:attr:`outputs`), the live graph's view last."""
        return self.outputs.observers

    @property
    def phase(self) -> str:
        """discovery, deciding, advancing or done."""
        if self.core.finished:
            return "done"
        if not self._started:
            return "discovery"
        return "deciding" if self.core.phase == Phase.DECIDING else "advancing"

    # ------------------------------------------------------------------ discovery
    def _check_discovery(self) -> None:
        if self.phase != "discovery":
            return
        if self.sensors.check_subscribers() and self.ledger.seen0.all():
            self.discovery_s = time.perf_counter() - self._t0
            self.destroy_timer(self._discovery_timer)
            self.get_logger().info(f"all {self.n} sensors discovered in {self.discovery_s:.1f} s; mission starts")
            self._start()
            return
        now, watch = time.perf_counter(), self._discovery_watch
        found = int(np.count_nonzero(self.sensors.subscribed)) + int(np.count_nonzero(self.ledger.seen0))
        if watch.expired(found, now):
            relays = self.sensors.relays_missing()
            if watch.auto:
                reason = self.ledger.discovery_timeout(self.missing_sensors(), round(now - self._t0, 1))
                reason = f"{reason}; {watch.describe()}"
            else:
                reason = self.ledger.discovery_timeout(self.missing_sensors(), watch.limit)
            self.interrupt(f"{reason}; {relays}" if relays else reason)

    def missing_sensors(self) -> np.ndarray:
        """Ids of sensors not discovered yet (during discovery) or not answered the open epoch."""
        if self.phase == "discovery":
            return np.flatnonzero(~(self.sensors.subscribed & self.ledger.seen0))
        if self._open is not None:
            return np.flatnonzero(~self.ledger.replied)
        return np.empty(0, dtype=np.intp)

    def _start(self) -> None:
        self._started = True
        self._mission_t0 = time.perf_counter()
        self.ledger.start(self._mission_t0)
        self._do(self.core.start(self.ledger.known.copy()))

    # ------------------------------------------------------------------ sensors
    def _on_tx(self, i: int, epoch: int, value: float, d_bar: int | None = None, host: str | None = None) -> None:
        if epoch == 0:  # a hello saying another d_bar is refused, and the reason logged once
            self.ledger.hello(i, value, discovering=self.phase == "discovery", d_bar=d_bar,
                              world_d_bar=self.scenario.d_bar, log=self.get_logger().error, host=host)
        else:
            last = self.ledger.receive(i, epoch, value, world_epoch=self.world.epoch, dead=bool(self.dead[i]),
                                       now=time.perf_counter())
            if self.ledger.repeated is not None:  # rare: asking the graph is cheap enough then
                self.ledger.two_publishers(i, self.sensors.tx_publishers(i))
            if last and self.lockstep:
                self._close_epoch()
        if self.ledger.hosted_twice is not None and self.phase != "done":
            # No mission can be right with two answers per epoch for one id: end it, saying why.
            self.get_logger().error(self.ledger.hosted_twice)
            self.interrupt(self.ledger.hosted_twice)

    # ------------------------------------------------------------------ the core's actions
    def _do(self, actions: list) -> None:
        for action in actions:
            self.outputs.see(action)
            if isinstance(action, EpochRecord):
                self.watched.epoch(action)
            elif isinstance(action, NextEpoch):
                self._open_epoch(first=action.first)
            elif isinstance(action, AskNavigator):
                self.navigator.ask(action)
            elif isinstance(action, Finish):
                self._finish()

    def _on_cmd(self, m: dict[str, Any]) -> None:
        if self.phase != "deciding" or m["epoch"] != self.navigator.cmd_epoch:
            self.ignored["cmd:stale"] += 1  # a repeat, or the answer to an earlier decision point
            return
        self._do(self.core.decided(**decision_of(m)))

    def _open_epoch(self, first: bool) -> None:
        now = time.perf_counter()
        if first:
            self.ledger.heard_at[:] = now  # the silence that counts starts when the world waits again
            if self._tick_timer is not None:
                self._tick_timer.reset()  # a full period for this first epoch
        elif self._cycle_from is not None:
            self.epoch_cycle.append(now - self._cycle_from)
        self._cycle_from = now
        e = self.core.open_epoch().epoch
        self._open, self._open_bodies = e, self.ledger.open(e)
        self._opened_at = self._opened_first = time.perf_counter()
        self.sensors.send_epoch(self._open_bodies, e.index)

    def _tick(self) -> None:
        if self.phase == "advancing" and self._open is not None:
            self._close_epoch()

    def _close_epoch(self) -> None:
        self._open = None
        self.epoch_wall.append(time.perf_counter() - self._opened_first)
        self._do(self.core.epoch_closed(self.ledger.close()))

    # ------------------------------------------------------------------ supervision
    def _resend(self) -> None:
        now = time.perf_counter()
        if self.phase == "deciding" and now - self.navigator.sent_at > self.options.resend_period:
            self.resent += 1
            self.navigator.resend()
            return
        if self.phase != "advancing" or self._open is None:
            return
        if self._dead_after_auto:
            self.dead_after = auto_dead_after(self.n, self.epoch_wall)
        if self.dead_after > 0:
            silent = self.ledger.silent(self.dead, now=now, longer_than=self.dead_after, lockstep=self.lockstep)
            if silent.size:
                self.mark_dead(silent, f"silent for {self.dead_after:g} s")
                if self._open is None or self.phase != "advancing":
                    return  # marking them closed the epoch
        if self.lockstep and not self.sensors.in_flight(self._open.index) \
                and now - self._opened_at > self.options.resend_period \
                and self.ledger.quiet(now) > self.options.resend_period:
            # Sensors answer a repeated epoch by re-sending its tx; nothing steps twice. Not while answers
            # still come in (the rule of TxLedger.silent): a re-send then only adds to a slow transport's load.
            ids = self.ledger.unanswered(self.dead)
            self.resent += int(ids.size)
            self.ledger.resent(ids, self._open.index)
            self._opened_at = now
            self.sensors.deliver(ids, self._open_bodies, self._open.index)

    def mark_dead(self, ids: Any, reason: str) -> np.ndarray:
        """Stop waiting for the sensors ``ids`` (:meth:`MissionCore.sensors_dead`); returns those newly marked.

        In lockstep an epoch waiting only for them closes now.
        """
        new = self.core.sensors_dead(ids, reason)
        if not new.size:
            return new
        nobody_awaited = self.ledger.mark_dead(new, self.dead)
        shown = ", ".join(str(i) for i in new[:10]) + (", ..." if new.size > 10 else "")
        self.get_logger().warning(f"epoch {self.world.epoch}: {new.size} sensors marked dead ({reason}): ids "
                                  f"{shown}; {self.ledger.n_live} of {self.n} left")
        if self.lockstep and self._open is not None and nobody_awaited:
            self._close_epoch()
        return new

    # ------------------------------------------------------------------ the end
    def interrupt(self, reason: str = "interrupted") -> None:
        """End the mission now with ``success: false`` and ``reason`` (a no-op once it ended)."""
        self._do(self.core.interrupt(reason))

    def _finish(self) -> None:
        self._open = None
        for timer in (self._tick_timer, self._resend_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._tick_timer = self._resend_timer = None
        self.sensors.cancel()
        wall_s = time.perf_counter() - (self._mission_t0 or time.perf_counter())
        out = results_document(self.core.results(wall_s=wall_s), transport=self._transport_report(),
                               security={"world": self.wire.report()})
        self.results = out
        self.outputs.close(out)
        if self.context.ok():  # else shut down under us (Ctrl-C in ros2 run): nobody to tell
            self._announce_end(out)
        if not self.done.done():
            self.done.set_result(out)

    def _transport_report(self) -> dict[str, Any]:
        wall, cycle = self.epoch_wall, self.epoch_cycle
        return {
            "kind": "ros2", "lockstep": self.lockstep,
            "epoch_rate_hz": None if self.lockstep else self.options.epoch_rate_hz, "latency": self.latency,
            "missing_tx": self.options.missing_tx, "discovery_s": self.discovery_s, "late_tx": self.ledger.late_tx,
            "missed_tx": self.ledger.missed_tx, "resent": self.resent, "rejected": dict(self.rejected),
            "ignored": dict(sorted(self.ignored.items())), "dead_after": self.dead_after,
            **({"dead_after_auto": True} if self._dead_after_auto else {}),
            "dead": list(self.core.dead_log), "dead_total": int(np.count_nonzero(self.dead)),
            "epoch_ms_median": 1000 * float(np.median(wall)) if wall else None,
            "epoch_ms_p90": 1000 * float(np.percentile(wall, 90)) if wall else None,
            "epoch_cycle_ms_median": 1000 * float(np.median(cycle)) if cycle else None,
        }

    def _announce_end(self, out: dict[str, Any]) -> None:
        self.watched.end(out)
        level = self.get_logger().info if out["success"] else self.get_logger().warning
        level(f"mission over after {self.world.epoch} epochs: {out['reason']}")


def main(args: list[str] | None = None) -> None:
    """``ros2 run world_sim world_sim --ros-args -p n_sensors:=150 -p lockstep:=true -p out:=results.json``.

    The scenario comes from the node's parameters (every scenario key; ``d_bar`` 0 = estimate);
    the sensors and the navigator run as their own nodes. results.json is written however the mission ends.
    """
    run_node(lambda: _node_from_parameters(args), args, "world_sim", future=lambda node: node.done,
             finish=_write_results)


def _node_from_parameters(args: list[str] | None = None) -> WorldSimNode:
    loader = rclpy.create_node("world_sim", start_parameter_services=False, enable_rosout=False)
    try:
        scenario = scenario_from_parameters(declare_scenario_parameters(loader))
        out_path, trace_path = declare_checked(loader, "out", ""), declare_checked(loader, "trace", "")
    finally:
        loader.destroy_node()
    setup = setup_mission(scenario)
    s = setup.scenario
    core = MissionCore.from_setup(setup, count_implausible=False)
    node = WorldSimNode(core=core, trace=TraceWriter(trace_path, s.to_dict()) if trace_path else None)
    node.declare_parameter("out", out_path)
    node.declare_parameter("trace", trace_path)
    check_parameters(node, args, "world_sim")  # before the first log line: a refusal is the only line
    node.get_logger().info(f"d_bar = {s.d_bar}; waiting for {s.n_sensors} sensors")
    return node


def _write_results(node: WorldSimNode) -> None:
    if node.results is None:
        node.interrupt()
    out_path = node.get_parameter("out").value
    if out_path:
        write_results(out_path, node.results)


if __name__ == "__main__":
    main()
