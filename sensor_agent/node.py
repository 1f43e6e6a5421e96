"""The sensor_agent ROS 2 node: one sensor's gossip over std_msgs/String JSON messages.

Topics (relative, so a namespace or remapping moves them; ROS forbids a name token that starts with a
digit, hence the ``s`` before the id):

- subscribes ``sensors/s<id>/rx`` (``rx/1``: the neighbours' beliefs of the previous epoch) and
  ``sensors/s<id>/detect`` (``detect/1``: chi of the epoch),
- publishes ``sensors/s<id>/tx`` (``belief/1``: the belief after the epoch).

The epoch rules below are those of :class:`sensor_agent.protocol.SensorProtocol`, the node's sans-I/O core:
the node decodes each message, hands the body to it and carries out what it answers (publish, re-send,
drop the discovery timer, go silent, count a rejection).

The node steps its :class:`~sensor_agent.agent.SensorBelief` once it holds both the rx and the detect
of an epoch newer than the last one it stepped; an rx that carries the epoch's ``detected`` (a world run
with ``detect_in_rx``: one message per sensor and epoch instead of two) is both. Older epochs are stale and dropped; a repeat of the
epoch just stepped is answered by re-sending that epoch's tx (so a world that lost a tx can ask again
without the belief stepping twice). Until the world's first message arrives it re-sends its epoch-0 tx
every ``discovery_period``, so a world that starts later still hears it (discovery): :meth:`SensorAgentNode.tick`
is that periodic work, driven by the node's own timer, or (``own_timer=False``) by a host's one timer for all
its nodes (:mod:`sensor_agent.host`; the EventsExecutor of these wheels runs a thread per timer).

Authentication: with a key (constructor ``key``, else the ``key_file`` parameter, else ``$SWARMNAV_KEY``)
every message is signed and verified per topic (:mod:`msgs_json.wire`). The key is this sensor's topic keys
(``swarmnav keygen --for sensor:<id>``: its tx to sign, its rx and detect to verify) or the swarm key; a key
file without one of them ends the node at its start, naming the topic. Unsigned,
forged and replayed messages are dropped like malformed ones. Anything the codec rejects is counted in
:attr:`SensorAgentNode.rejected` by reason (warnings rate-limited); the callbacks never raise. A node
signs as ``sensor_<id>.<incarnation>`` (:func:`signer_name`, 32 random bits per node): a receiver keeps
replay state per signer, so a restarted or re-created sensor, whose hello is of epoch 0 again, is not taken
for a replay of its predecessor, while copies of the predecessor's messages still meet its replay state.

The epoch-0 tx (the hello) also says the sensor's ``d_bar``, so a world that uses another one can refuse
the sensor and say which to use, and its process (:func:`host_tag`: host name, pid and 16 random bits), so
a world that hears one id from two processes in turn can say it is hosted twice; the later tx do not repeat
them.

Several targets (``channels`` K > 1): the sensor keeps one :class:`SensorBelief` per target, each stepped
from that target's detection and its neighbours' beliefs of that target, exactly as one channel is; every
message then carries K values (``belief``/``detected`` target 0's, ``more_beliefs``/``more_detected`` the
others'). An rx or detect without K values is dropped (``rx:channels``, ``detect:channels``).

Run on its own (:func:`main`, ``ros2 run``), the node is named ``sensor_<id>`` after its ``sensor_id``
parameter, unless a ``__node:=`` remap names it; its parameters are those given to the name it was started
as (``-p``, ``--params-file`` sections ``sensor_agent:`` and ``/**``). A parameter of the wrong type or
value ends it at start-up with one line (exit status 2).

Fault injection: with ``stop_epoch`` > 0 the sensor goes silent for good when the world's first message of
that epoch arrives (it never answers it), as a crashed sensor would; a host then destroys the node.
"""

from __future__ import annotations

import os
import secrets
import socket
import time
from collections import Counter
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from msgs_json.keys import NodeKey
from msgs_json.cdr import to_cdr
from msgs_json.ros import AUTO_KEY, SENSOR_QOS, declare_checked, resolve_key, run_node
from msgs_json.topics import sensor_topic
from msgs_json.wire import Wire
from sensor_agent.agent import SensorBelief
from sensor_agent.insider import initial_claim
from sensor_agent.protocol import DropDiscoveryTimer, PublishTx, Reject, ResendTx, SensorProtocol, Stop

__all__ = ["SensorAgentNode", "signer_name", "host_tag", "node_from_parameters", "main"]

#: Ticks per ``discovery_period``: a hello goes out at the first tick after it is due, so a tick
#: every fifth of the period keeps each re-send within a fifth of a period of its time.
TICKS_PER_PERIOD = 5


def signer_name(sensor_id: int) -> str:
    """The ``auth.sender`` a new sensor node signs with: ``sensor_<id>.<8 random hex digits>``.

    Receivers keep replay state (newest epoch, nonces) per signer. A sensor that starts again has no memory
    of its predecessor and starts at epoch 0; under the same name its hello would be older than the newest
    epoch the world heard from that name and be rejected as a replay. A name of its own per incarnation
    gives it fresh state everywhere, and verbatim copies of the predecessor's messages carry (under the MAC)
    the predecessor's name, whose state still rejects them.
    """
    return f"sensor_{int(sensor_id)}.{secrets.token_hex(4)}"


_HOST_TAG: tuple[int, str] | None = None  # (pid, tag): a forked child makes its own


def host_tag() -> str:
    """This process's name in a hello: ``<host name>/<pid>-<4 random hex digits>``, at most 64 characters.

    Every node of a process says the same; two processes say different ones even where host names and pids
    repeat (containers), for the random digits. It names the process in the world's complaint about an id
    hosted twice, so it is readable first and unique second.
    """
    global _HOST_TAG
    if _HOST_TAG is None or _HOST_TAG[0] != os.getpid():
        suffix = f"/{os.getpid()}-{secrets.token_hex(2)}"
        _HOST_TAG = (os.getpid(), socket.gethostname()[:64 - len(suffix)] + suffix)
    return _HOST_TAG[1]


class _Unannounced:
    """Stands in for the ``/parameter_events`` writer of a ``swarm_only`` node: rclpy publishes to it on
    every parameter declaration, and the events go nowhere."""

    def publish(self, msg: Any) -> None:  # noqa: ARG002
        return None


class SensorAgentNode(Node):
    """A ROS 2 node wrapping one :class:`SensorBelief`: decode, :class:`~sensor_agent.protocol.SensorProtocol`, publish.

    Parameters
    ----------
    agent : SensorBelief, optional
        The sensor's belief state. When omitted it is built from the node's parameters
        ``sensor_id``, ``theta``, ``d_bar``, ``gossip``, ``weighting`` (this is what ``ros2 run`` does).
    context : rclpy.context.Context, optional
    node_name : str, optional
        Default ``sensor_<id>`` when ``agent`` is given, else ``sensor_agent``.
    insider_belief : float, optional
        Make this sensor an insider: it holds the key but broadcasts what
        :func:`sensor_agent.insider.insider_claim` says, whatever it hears (the threat model of the robust
        option), at most this belief. Parameter ``insider_belief``, -1 = honest.
    insider_mode : {"constant", "ramp", "collude"}
        How an insider lies (parameter ``insider_mode``; the scenario key of the same name).
    parameter_services : bool
        Start the parameter services and log to ``/rosout``.
    swarm_only : bool
        Announce only the swarm's endpoints (the tx writer, the rx and detect readers): no parameter
        services, no ``/rosout``, no ``/parameter_events`` writer, no ``~/get_type_description`` service,
        whatever ``parameter_services`` says. A host of hundreds of sensors sets it: every node's extras
        are endpoints each remote participant must discover (150 sensors: 451 DDS writers instead of 150).
        Parameter events are then not published at all (nobody could change a parameter anyway).
    discovery_period : float
        Seconds between re-sends of the latest tx until the world's first message arrives.
    own_timer : bool
        Drive :meth:`tick` from a timer of this node (every ``discovery_period / TICKS_PER_PERIOD`` s). A
        host of many nodes says False and ticks them all from one timer of its own.
    key : SwarmKey, TopicKeys, None or "auto"
        The sensor's topic keys or the swarm key (see :func:`msgs_json.ros.resolve_key`); None = unsigned.
    stop_epoch : int
        Go silent at this epoch (fault injection, parameter ``stop_epoch``); 0 = never.
    parameter_overrides : list of rclpy.parameter.Parameter, optional
        As for :class:`rclpy.node.Node`: values that win over the command line's for this node's name.
    channels : int
        K, the number of targets this sensor tells apart (parameter ``channels``, default 1).
    detect_reader : bool
        Subscribe to ``detect``. False for a world that sends each detection inside the rx (``detect_in_rx``):
        one endpoint fewer to announce and match; such a node steps only on an rx that carries ``detected``.
    """

    def __init__(self, *, agent: SensorBelief | None = None, context: Any = None, node_name: str | None = None,
                 insider_belief: float | None = None, insider_mode: str = "constant",
                 parameter_services: bool = True,
                 discovery_period: float = 0.5, key: NodeKey | str | None = AUTO_KEY,
                 stop_epoch: int = 0, parameter_overrides: list | None = None, swarm_only: bool = False,
                 channels: int = 1, own_timer: bool = True, detect_reader: bool = True) -> None:
        if agent is not None and not isinstance(agent, SensorBelief):
            raise ValueError(f"agent: expected a SensorBelief, got {type(agent).__name__}")
        if not discovery_period > 0:
            raise ValueError(f"discovery_period: must be > 0, got {discovery_period!r}")
        if node_name is None:
            node_name = f"sensor_{agent.sensor_id}" if agent is not None else "sensor_agent"
        overrides = list(parameter_overrides or [])
        if swarm_only:
            # rclpy's own switch for the service; last, so it wins over any other override.
            overrides.append(Parameter("start_type_description_service", value=False))
        extras = bool(parameter_services) and not swarm_only
        self._mute_parameter_events = bool(swarm_only)  # read by create_publisher during Node.__init__
        try:
            super().__init__(node_name, context=context, start_parameter_services=extras, enable_rosout=extras,
                             parameter_overrides=overrides)
        finally:
            self._mute_parameter_events = False
        defaults = agent if agent is not None else SensorBelief(0, theta=0.02, d_bar=1)
        sensor_id = declare_checked(self, "sensor_id", int(defaults.sensor_id))
        theta = declare_checked(self, "theta", float(defaults.theta))
        # 0 = not given: a sensor must use the world's d_bar, there is no sensible default.
        d_bar = declare_checked(self, "d_bar", int(defaults.d_bar) if agent is not None else 0)
        gossip = declare_checked(self, "gossip", str(defaults.gossip))
        weighting = declare_checked(self, "weighting", str(defaults.weighting))
        robust = declare_checked(self, "robust", bool(defaults.robust))
        trust = declare_checked(self, "trust", str(defaults.trust_rule.name))
        insider = float(declare_checked(self, "insider_belief",
                                        -1.0 if insider_belief is None else float(insider_belief)))
        if agent is None:
            if d_bar == 0:
                raise ValueError("d_bar: parameter must be set to the world's degree bound (>= 1)")
            agent = SensorBelief(int(sensor_id), theta=float(theta), d_bar=int(d_bar), gossip=str(gossip),
                                 weighting=str(weighting), robust=bool(robust), trust=str(trust))
        if insider > 1.0 or (insider < 0.0 and insider != -1.0):
            raise ValueError(f"insider_belief: must be in [0, 1] or -1 (honest), got {insider!r}")
        self.channels = int(declare_checked(self, "channels", int(channels)))
        if self.channels < 1:
            raise ValueError(f"channels: must be >= 1, got {self.channels}")
        mode = str(declare_checked(self, "insider_mode", str(insider_mode)))
        initial_claim(mode, 0.0)  # the mode's one-line complaint, before anything starts
        self.stop_epoch = int(declare_checked(self, "stop_epoch", int(stop_epoch)))
        if self.stop_epoch < 0:
            raise ValueError(f"stop_epoch: must be >= 0 (0 = never), got {self.stop_epoch}")
        #: Signing and verification, per topic; what was dropped and why.
        self.wire = Wire(key=resolve_key(self, key), sender=signer_name(agent.sensor_id),
                         log=self.get_logger().warning)
        #: The sensor's epoch protocol: it steps the beliefs and says what to publish.
        self.protocol = SensorProtocol(agent, channels=self.channels, stop_epoch=self.stop_epoch,
                                       insider_belief=insider if insider >= 0.0 else None, insider_mode=mode,
                                       discovery_period=discovery_period, host=host_tag())
        self.agent = agent
        #: One belief per target: ``agent`` (target 0) and one more like it per further target.
        self.agents = self.protocol.agents
        #: The most this sensor claims regardless of the truth, or None for an honest sensor.
        self.insider_belief = self.protocol.insider_belief
        #: How it lies (:data:`sensor_agent.insider.INSIDER_MODES`).
        self.insider_mode = mode
        self.sensor_id = agent.sensor_id
        #: Dropped messages by reason, e.g. ``{"rx:messages": 2, "detect:unsigned": 1}`` (``wire.rejected``).
        self.rejected: Counter[str] = self.wire.rejected
        topics = {leaf: sensor_topic(agent.sensor_id, leaf) for leaf in ("tx", "rx", "detect")}
        self._tx_topic = self.wire.topic(topics["tx"])
        self._rx_topic = self.wire.topic(topics["rx"])
        self._detect_topic = self.wire.topic(topics["detect"])
        self._pub = self.create_publisher(String, topics["tx"], SENSOR_QOS)
        # raw=True: the callbacks get the serialized String and decode it themselves (msgs_json.wire).
        self.create_subscription(String, topics["rx"], self._on_rx, SENSOR_QOS, raw=True)
        if detect_reader:
            self.create_subscription(String, topics["detect"], self._on_detect, SENSOR_QOS, raw=True)
        self.discovery_period = float(discovery_period)
        self._discovery = None
        # Monotonic like a host's ticks: the hellos keep the phase of the node's creation, so a host's
        # nodes, created one after another, do not all re-send at the same tick.
        self._apply(self.protocol.start(time.monotonic()))
        if own_timer:
            self._discovery = self.create_timer(self.discovery_period / TICKS_PER_PERIOD, self._own_tick)

    def create_publisher(self, msg_type: Any, topic: str, *args: Any, **kwargs: Any) -> Any:
        """As :meth:`rclpy.node.Node.create_publisher`; a ``swarm_only`` node gets no ``/parameter_events`` writer.

        rclpy has no option against the writer it creates for every node; intercepting its creation (rather
        than destroying it afterwards) means the writer is never announced at all.
        """
        if self._mute_parameter_events and topic == "/parameter_events":
            return _Unannounced()
        return super().create_publisher(msg_type, topic, *args, **kwargs)

    @property
    def rejected_implausible(self) -> int:
        """Beliefs dropped as implausible (``robust``), over every channel."""
        return sum(a.rejected_implausible for a in self.agents)

    # The protocol's state, as the node has always exposed it (read-only: the protocol keeps it).
    @property
    def stopped(self) -> bool:
        """True once the sensor went silent (``stop_epoch``, :meth:`stop`)."""
        return self.protocol.stopped

    @property
    def heard(self) -> bool:
        """True once the world's first message arrived: it has heard the hello."""
        return self.protocol.heard

    @property
    def last_epoch(self) -> int:
        """The last epoch stepped (0 before the first)."""
        return self.protocol.last_epoch

    @property
    def stale(self) -> int:
        """Messages of an epoch older than the last one stepped."""
        return self.protocol.stale

    @property
    def duplicates(self) -> int:
        """Repeats of the last epoch, answered by re-sending its tx."""
        return self.protocol.duplicates

    @property
    def skipped(self) -> int:
        """Incomplete epochs abandoned because a newer one completed (or too many were pending)."""
        return self.protocol.skipped

    @property
    def _tx_payload(self) -> dict:
        return self.protocol.tx

    # ------------------------------------------------------------------
    def _apply(self, actions: tuple) -> None:
        """Carry out the protocol's actions, in order."""
        for action in actions:
            kind = type(action)
            if kind is PublishTx or kind is ResendTx:
                self._publish_tx()  # the protocol's latest tx: what the action carries
            elif kind is Reject:
                self.wire.reject(action.kind, action.error, reason=action.reason)
            elif kind is DropDiscoveryTimer or kind is Stop:
                self._drop_timer()

    def _publish_tx(self) -> None:
        # Signed afresh every time: a re-sent text would carry a nonce the world has seen (a replay).
        if not self.stopped:
            self._pub.publish(to_cdr(self.wire.encode(self._tx_topic, "belief", self._tx_payload)))

    def tick(self, now: float) -> bool:
        """The node's periodic work at ``now`` (seconds of :func:`time.monotonic`); whether it needs more ticks.

        Until the world's first message arrives, re-send the hello when it is due: every
        ``discovery_period`` after the node's creation, a missed time skipped rather than caught up with a
        burst. False, for good, once the world has answered or the node went silent.
        """
        self._apply(self.protocol.tick(now))
        return self.protocol.discovering

    def _own_tick(self) -> None:
        if not self.tick(time.monotonic()):
            self._drop_timer()

    def _drop_timer(self) -> None:
        if self._discovery is not None:
            self.destroy_timer(self._discovery)
            self._discovery = None

    def _on_rx(self, msg: bytes | String) -> None:
        payload = self.wire.decode(self._rx_topic, "rx", msg)
        if payload is None:
            return
        if "detected" in payload:  # a world that sends the detection inside the rx: both inputs at once
            detect = {"epoch": payload["epoch"], "detected": payload["detected"]}
            if "more_detected" in payload:
                detect["more_detected"] = payload["more_detected"]
            self._apply(self.protocol.receive_rx(payload["epoch"], payload, detect))
            return
        self._apply(self.protocol.receive_rx(payload["epoch"], payload))

    def _on_detect(self, msg: bytes | String) -> None:
        payload = self.wire.decode(self._detect_topic, "detect", msg)
        if payload is not None:
            self._apply(self.protocol.receive_detect(payload["epoch"], payload))

    def stop(self) -> None:
        """Go silent for good: no tx any more, every input ignored (a crashed sensor)."""
        self._apply(self.protocol.stop())

    def destroy_node(self) -> None:
        # An executor may still hand this node samples that were queued before it went away.
        self.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """``ros2 run sensor_agent sensor_agent --ros-args -p sensor_id:=3 -p d_bar:=10``: node ``sensor_3``."""
    run_node(node_from_parameters, args, "sensor_agent", stop=lambda node: node.stopped)


def node_from_parameters(context: Any = None) -> SensorAgentNode:
    """The sensor of :func:`main`: built from the parameters given to ``sensor_agent``, named ``sensor_<id>``.

    The name comes from a parameter, and a node's parameters come with its name: a loader node under the
    name the sensor was started as reads them (world_sim's main does the same for its scenario) and hands
    them on, as explicit overrides, to the sensor named after its ``sensor_id``. A ``__node:=`` remap
    renames both: then the remapped name is kept.
    """
    loader = rclpy.create_node("sensor_agent", context=context, start_parameter_services=False,
                               enable_rosout=False, automatically_declare_parameters_from_overrides=True)
    try:
        given = [p for name, p in loader.get_parameters_by_prefix("").items() if name != "use_sim_time" or p.value]
        if loader.has_parameter("sensor_id"):
            loader.undeclare_parameter("sensor_id")
        sensor_id = declare_checked(loader, "sensor_id", 0)
        started_as = loader.get_name()
    finally:
        loader.destroy_node()
    if sensor_id < 0:
        raise ValueError(f"sensor_id: must be an integer >= 0, got {sensor_id!r}")
    renamed = started_as != "sensor_agent"
    node = SensorAgentNode(node_name="sensor_agent" if renamed else f"sensor_{sensor_id}", context=context,
                           parameter_overrides=given)
    node.addressed_as = (started_as,)  # its parameters were given to that name (msgs_json.ros.check_parameters)
    return node


if __name__ == "__main__":
    main()
