"""One sensor's epoch protocol, without rclpy: the world's messages in, what to publish out.

The sensor's counterpart of the world's :class:`world_sim.ros.ledger.TxLedger`, in the manner of h11: a
:class:`SensorProtocol` is told what arrived (:meth:`~SensorProtocol.receive_rx`,
:meth:`~SensorProtocol.receive_detect`, :meth:`~SensorProtocol.tick`, :meth:`~SensorProtocol.stop`) and
answers with the actions the node is to take (:class:`PublishTx`, :class:`ResendTx`,
:class:`DropDiscoveryTimer`, :class:`Stop`, :class:`Reject`), in order. It decodes and publishes nothing:
the node (:mod:`sensor_agent.node`) decodes, hands the bodies over and carries the actions out.

The rules:

- **Discovery.** :meth:`~SensorProtocol.start` publishes the hello (the epoch-0 tx, which says ``d_bar``
  and the process's ``host``); until the world's first message arrives the hello is re-sent every
  ``discovery_period`` on the phase of the start, a missed time skipped rather than caught up with a burst.
  The first message of the world, whatever its epoch, ends discovery (:class:`DropDiscoveryTimer`).
- **Epochs.** The sensor steps its beliefs once it holds both the rx and the detect of an epoch newer
  than the last one it stepped (an rx that carries the detection is both); then it publishes that epoch's
  tx. An input of an older epoch is stale and dropped; a repeat of the epoch just stepped is answered by
  re-sending its tx, so a world that lost a tx can ask again without the beliefs stepping twice. Incomplete
  epochs are kept, at most ``max_pending`` of them; the oldest beyond that, and those older than an epoch
  that completes, are abandoned (``skipped``).
- **Several targets** (``channels`` K > 1): one :class:`~sensor_agent.agent.SensorBelief` per target, each
  stepped from that target's detection and its neighbours' beliefs of that target; an rx or detect without
  K values is rejected (``rx:channels``, ``detect:channels``) and its epoch forgotten.
- **Insider.** An insider steps its beliefs as an honest sensor would (so its robust bookkeeping is the
  same), then replaces each by its claim (:func:`sensor_agent.insider.insider_claim`), from that channel's
  previous claim and what it heard; its nu_0 is :func:`sensor_agent.insider.initial_claim`.
- **Fault injection.** With ``stop_epoch`` > 0 the sensor goes silent for good when the world's first
  message of that epoch arrives (it never answers it), as a crashed sensor would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import Any, Mapping, Union

from sensor_agent.agent import SensorBelief
from sensor_agent.insider import initial_claim, insider_claim

__all__ = ["MAX_PENDING", "SensorProtocol", "PublishTx", "ResendTx", "DropDiscoveryTimer", "Stop", "Reject",
           "Action"]

#: Pending (incomplete) epochs kept at most; more means the world is far ahead and old ones are useless.
MAX_PENDING = 16


@dataclass(slots=True)
class PublishTx:
    """Publish ``payload``, a ``belief/1`` body: the hello, or the tx of the epoch just stepped."""

    payload: dict


@dataclass(slots=True)
class ResendTx:
    """Publish the latest tx, ``payload``, again: a hello due, or the answer to a repeat of its epoch."""

    payload: dict


@dataclass(slots=True)
class DropDiscoveryTimer:
    """The world heard the hello: no more re-sends, so no more ticks."""


@dataclass(slots=True)
class Stop:
    """The sensor went silent for good (``stop_epoch``): it publishes nothing more, whatever it receives."""


@dataclass(slots=True)
class Reject:
    """Drop a decoded message the protocol refuses.

    Attributes
    ----------
    kind : {"rx", "detect"}
        The message's kind (as :meth:`msgs_json.wire.Wire.reject` takes it).
    error : str
        What is wrong, for the log.
    reason : str
        The counter key, e.g. ``"rx:channels"``.
    """

    kind: str
    error: str
    reason: str


Action = Union[PublishTx, ResendTx, DropDiscoveryTimer, Stop, Reject]

_DROP = (DropDiscoveryTimer(),)
_STOP = (Stop(),)


class SensorProtocol:
    """The epoch protocol of one sensor: inputs per epoch, stale and repeated epochs, discovery, silence.

    Parameters
    ----------
    agent : SensorBelief
        The belief of target 0; its settings (``sensor_id``, ``theta``, ``d_bar``, ``gossip``,
        ``weighting``, ``robust``) are every target's. Stepped by this object from now on.
    channels : int
        K >= 1, the number of targets; targets 1..K-1 get fresh beliefs like ``agent``.
    stop_epoch : int
        Go silent at the world's first message of this epoch (fault injection); 0 = never.
    insider_belief : float, optional
        Make this sensor an insider that claims at most this, in [0, 1]; None = honest.
    insider_mode : {"constant", "ramp", "collude"}
        How an insider lies (:data:`sensor_agent.insider.INSIDER_MODES`).
    discovery_period : float
        Seconds (> 0) between re-sends of the hello until the world's first message arrives.
    host : str, optional
        The process the hello names (:func:`sensor_agent.node.host_tag`); None = the hello names none.
    max_pending : int
        Incomplete epochs kept at most (>= 1).

    Attributes
    ----------
    agents : list of SensorBelief
        One belief per target, ``agent`` first.
    tx : dict
        The latest ``belief/1`` body: the hello until an epoch is stepped.
    pending : dict of int to list
        Epoch -> ``[rx, detect]`` bodies (None where still missing) of the incomplete epochs.
    last_epoch : int
        The last epoch stepped (0 before the first).
    heard, stopped : bool
        The world's first message arrived; the sensor went silent for good.
    stale, duplicates, skipped : int
        Inputs of an epoch older than the last stepped; repeats of the last epoch (each answered by
        re-sending its tx); incomplete epochs abandoned.
    hello_due : float
        When the next hello re-send is due (the clock :meth:`start` and :meth:`tick` are given), or None
        before :meth:`start`.
    """

    def __init__(self, agent: SensorBelief, *, channels: int = 1, stop_epoch: int = 0,
                 insider_belief: float | None = None, insider_mode: str = "constant",
                 discovery_period: float = 0.5, host: str | None = None, max_pending: int = MAX_PENDING) -> None:
        if not isinstance(agent, SensorBelief):
            raise ValueError(f"agent: expected a SensorBelief, got {type(agent).__name__}")
        if not _is_int(channels) or channels < 1:
            raise ValueError(f"channels: must be an integer >= 1, got {channels!r}")
        if not _is_int(stop_epoch) or stop_epoch < 0:
            raise ValueError(f"stop_epoch: must be an integer >= 0 (0 = never), got {stop_epoch!r}")
        if insider_belief is not None and not (isinstance(insider_belief, Real) and not isinstance(insider_belief, bool)
                                               and 0.0 <= insider_belief <= 1.0):
            raise ValueError(f"insider_belief: must be in [0, 1] or None (honest), got {insider_belief!r}")
        initial_claim(insider_mode, 0.0)  # the mode's one-line complaint
        if not (isinstance(discovery_period, Real) and math.isfinite(discovery_period) and discovery_period > 0):
            raise ValueError(f"discovery_period: must be > 0, got {discovery_period!r}")
        if host is not None and not isinstance(host, str):
            raise ValueError(f"host: expected a str or None, got {type(host).__name__}")
        if not _is_int(max_pending) or max_pending < 1:
            raise ValueError(f"max_pending: must be an integer >= 1, got {max_pending!r}")
        self.agent = agent
        self.sensor_id = agent.sensor_id
        self.channels = int(channels)
        self.agents = [agent] + [SensorBelief(agent.sensor_id, theta=agent.theta, d_bar=agent.d_bar,
                                              gossip=agent.gossip, weighting=agent.weighting, robust=agent.robust,
                                              trust=agent.trust_rule.name)
                                 for _ in range(self.channels - 1)]
        self.stop_epoch = int(stop_epoch)
        self.insider_belief = None if insider_belief is None else float(insider_belief)
        self.insider_mode = insider_mode
        self.discovery_period = float(discovery_period)
        self.max_pending = int(max_pending)
        if self.insider_belief is not None:
            # An insider's belief is its claim, as in the in-process swarm: with the robust option its own
            # plausibility bound then starts from the claim, so its rejection count is the same too.
            for a in self.agents:
                a.belief = initial_claim(insider_mode, self.insider_belief)
        self.stale = 0
        self.duplicates = 0
        self.skipped = 0
        self.last_epoch = 0
        self.heard = False
        self.stopped = False
        self.pending: dict[int, list[dict | None]] = {}
        self.hello_due: float | None = None
        # The hello says this sensor's d_bar (the world refuses a sensor that caps its neighbours otherwise)
        # and its process (the world says so when one id answers from two).
        hello: dict[str, Any] = {"sender": agent.sensor_id, "epoch": 0, "belief": agent.belief,
                                 "d_bar": int(agent.d_bar)}
        if host is not None:
            hello["host"] = host
        self.tx: dict[str, Any] = {**hello, **self._more()}

    @property
    def discovering(self) -> bool:
        """Whether the hello is still re-sent, so :meth:`tick` still matters."""
        return not (self.stopped or self.heard)

    # ------------------------------------------------------------------ events
    def start(self, now: float) -> tuple[Action, ...]:
        """The sensor starts at ``now``: publish the hello; its first re-send is due ``discovery_period`` later.

        Parameters
        ----------
        now : float
            The clock (seconds) that :meth:`tick` is given too.
        """
        now = _check_time(now)
        if self.hello_due is not None:
            raise RuntimeError("start: the protocol has started already")
        self.hello_due = now + self.discovery_period
        if self.stopped:
            return ()
        return (PublishTx(self.tx),)

    def tick(self, now: float) -> tuple[Action, ...]:
        """Periodic work at ``now``: re-send the hello when it is due, while :attr:`discovering`.

        A missed time is skipped rather than caught up with a burst, and the phase of :meth:`start` kept.

        Parameters
        ----------
        now : float
            The clock :meth:`start` was given.
        """
        now = _check_time(now)
        if self.hello_due is None:
            raise RuntimeError("tick: call start first")
        if not self.discovering or now < self.hello_due:
            return ()
        self.hello_due += self.discovery_period * (math.floor((now - self.hello_due) / self.discovery_period) + 1)
        return (ResendTx(self.tx),)

    def receive_rx(self, epoch: int, payload: Mapping[str, Any],
                   detect: Mapping[str, Any] | None = None) -> tuple[Action, ...]:
        """The world's rx of ``epoch``: the neighbours' beliefs of the previous epoch.

        Parameters
        ----------
        epoch : int
            The message's epoch, >= 0.
        payload : mapping
            A decoded ``rx/1`` body: ``messages``, a list of ``{"sender", "belief"[, "more_beliefs"]}``.
        detect : mapping, optional
            The epoch's detection when the rx carries it (a ``detect/1`` body: ``detected``
            [, ``more_detected``]): the rx then completes the epoch alone.
        """
        # Checked inline: this runs for every message.
        if type(epoch) is not int or epoch < 0:
            _bad_epoch(epoch)
        if type(payload) is not dict:
            _check_input("payload", payload)
        if detect is not None and type(detect) is not dict:
            _check_input("detect", detect)
        return self._offer(epoch, 0, payload, detect)

    def receive_detect(self, epoch: int, payload: Mapping[str, Any]) -> tuple[Action, ...]:
        """The world's detect of ``epoch``: chi of the epoch.

        Parameters
        ----------
        epoch : int
            The message's epoch, >= 0.
        payload : mapping
            A decoded ``detect/1`` body: ``detected`` [, ``more_detected``].
        """
        if type(epoch) is not int or epoch < 0:
            _bad_epoch(epoch)
        if type(payload) is not dict:
            _check_input("payload", payload)
        return self._offer(epoch, 1, payload)

    def stop(self) -> tuple[Action, ...]:
        """Go silent for good: no tx any more, every input ignored (a crashed sensor)."""
        self.stopped = True
        self.pending.clear()
        return _STOP

    # ------------------------------------------------------------------ rules
    def _offer(self, epoch: int, slot: int, payload: Mapping[str, Any],
               detect: Mapping[str, Any] | None = None) -> tuple[Action, ...]:
        if self.stopped:
            return ()
        if self.stop_epoch and epoch >= self.stop_epoch:
            return self.stop()
        actions: tuple[Action, ...] = ()
        if not self.heard:
            # The world is talking to us, so it has heard our hello.
            self.heard = True
            actions = _DROP
        if epoch <= self.last_epoch:
            if epoch == self.last_epoch and epoch > 0:
                self.duplicates += 1
                return actions + (ResendTx(self.tx),)
            self.stale += 1
            return actions
        pending = self.pending
        entry = pending.setdefault(epoch, [None, None])
        entry[slot] = payload
        if detect is not None:
            entry[1] = detect
        if entry[0] is None or entry[1] is None:
            if len(pending) > self.max_pending:
                del pending[min(pending)]
                self.skipped += 1
            return actions
        rx, detect = entry
        inputs = self._channel_inputs(rx, detect)
        if isinstance(inputs, Reject):
            del pending[epoch]
            return actions + (inputs,)
        previous = [a.belief for a in self.agents]
        try:
            # The schema bounds every value, so no channel steps on a value another one refuses.
            beliefs = [a.step(chi, received) for a, (chi, received) in zip(self.agents, inputs)]
        except ValueError as exc:  # the schema already bounds beliefs; this is a last line of defence
            del pending[epoch]
            return actions + (Reject("rx", str(exc), "rx:agent"),)
        belief = beliefs[0]
        for k in [k for k in pending if k <= epoch]:
            if k < epoch:
                self.skipped += 1
            del pending[k]
        self.last_epoch = epoch
        if self.insider_belief is not None:
            # The insider's claim, channel by channel: each from that channel's previous claim and what it heard.
            beliefs = [self._insider_claim(a, epoch, before, received)
                       for a, before, (_, received) in zip(self.agents, previous, inputs)]
            belief = beliefs[0]
        self.tx = {"sender": self.sensor_id, "epoch": epoch, "belief": belief, **self._more()}
        return actions + (PublishTx(self.tx),)

    def _channel_inputs(self, rx: Mapping[str, Any], detect: Mapping[str, Any]) -> list | Reject:
        """Per channel (detected, received); a :class:`Reject` if a message lacks channels."""
        more = self.channels - 1
        if more == 0:
            return [(detect["detected"], {m["sender"]: m["belief"] for m in rx["messages"]})]
        if len(detect.get("more_detected", ())) != more:
            return Reject("detect", f"detect/1: more_detected: expected {more} values", "detect:channels")
        if any(len(m.get("more_beliefs", ())) != more for m in rx["messages"]):
            return Reject("rx", f"rx/1: more_beliefs: expected {more} values per sender", "rx:channels")
        chis = [detect["detected"], *detect["more_detected"]]
        return [(chis[c], {m["sender"]: (m["belief"] if c == 0 else m["more_beliefs"][c - 1]) for m in rx["messages"]})
                for c in range(self.channels)]

    def _insider_claim(self, agent: SensorBelief, epoch: int, previous: float, received: dict) -> float:
        """One channel's claim (:func:`sensor_agent.insider.insider_claim`), kept as that channel's belief."""
        heard = [float(v) for sender, v in received.items() if sender != self.sensor_id]
        agent.belief = insider_claim(self.insider_mode, epoch=int(epoch), previous=previous,
                                     heard_max=max(heard, default=0.0), claim=self.insider_belief,
                                     theta=agent.theta, d_bar=agent.d_bar)
        return agent.belief

    def _more(self) -> dict:
        """``more_beliefs`` of the tx: the beliefs of targets 1..K-1 (nothing with one target).

        An insider's beliefs are its claims (set after every step), so what it sends is what it holds.
        """
        if self.channels == 1:
            return {}
        return {"more_beliefs": [a.belief for a in self.agents[1:]]}


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _bad_epoch(epoch: Any) -> None:
    # The schema gives plain ints >= 0; anything else is a caller's bug.
    raise ValueError(f"epoch: must be an integer >= 0, got {epoch!r}")


def _check_input(name: str, body: Any) -> None:
    if not isinstance(body, Mapping):
        raise ValueError(f"{name}: expected a decoded message body (a mapping), got {type(body).__name__}")


def _check_time(now: Any) -> float:
    if isinstance(now, bool) or not isinstance(now, Real) or not math.isfinite(now):
        raise ValueError(f"now: must be a finite number of seconds, got {now!r}")
    return now
