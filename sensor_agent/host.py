"""Many sensor_agent nodes in one process: one rclpy Context (one DDS participant), one EventsExecutor.

This is what the launcher's worker processes run::

    python -m sensor_agent.host --ids 0-74 --scenario-json '{"theta": 0.02, "d_bar": 9, ...}' --domain-id 137 \
        --key-file /tmp/swarmnav-run-x/worker-0.key --stats-file /tmp/w0.json

A process per sensor would mean a DDS participant and an interpreter per sensor; a host holds a share
of the sensors instead. Its sensor nodes are ``swarm_only``: each announces its tx writer and its rx and
detect readers and nothing else (no parameter services, ``/parameter_events``, ``~/get_type_description`` or
``/rosout``), since every endpoint is one more for each remote participant to discover. It dies with its
parent (``PR_SET_PDEATHSIG``) so a killed launcher leaves no orphans, and ends cleanly on SIGINT/SIGTERM
(exit status 0).

The key comes from ``--key-file`` (the topic keys of the hosted sensors, as the launcher writes them or
``swarmnav keygen --for sensor:0-49`` makes them; a swarm key works too), else ``$SWARMNAV_KEY``;
``--no-auth`` runs unsigned. A key file without the keys of a hosted sensor's topic ends the host at its
start, naming the topic (exit status 2). On a clean
exit the host writes what its sensors dropped (verifier outcomes summed, reasons) to ``--stats-file``.
``--crash IDS --crash-epoch K`` injects a fault: those sensors go silent at epoch K and the host destroys
their nodes, as if they had crashed.

The nodes' periodic work (the hello, re-sent until the world answers) runs from ONE timer of the host
(:class:`HostTicker`, calling every node's :meth:`~sensor_agent.node.SensorAgentNode.tick`), not a timer per
node: these wheels' EventsExecutor runs a thread per timer, and 2500 hosted sensors meant 2500 threads
waking during discovery.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any, Callable, Mapping, Sequence

from msgs_json.ids import format_ids, parse_ids

__all__ = ["run_sensor_host", "HostTicker", "main", "LOG_LEVELS"]

#: rcl's console severities, least severe first (``--log-level``).
LOG_LEVELS = ("debug", "info", "warn", "error", "fatal")


class HostTicker:
    """One timer that ticks every node of a host (:meth:`SensorAgentNode.tick`) until none needs it.

    Parameters
    ----------
    nodes : sequence of SensorAgentNode
        Made with ``own_timer=False``; all of one ``discovery_period``.
    clock : callable
        Seconds, the clock the nodes' ``tick`` expects (:func:`time.monotonic`).

    The timer belongs to one of the nodes still ticking (a timer needs a node); when that node is
    destroyed (a crash) :meth:`rehome` moves the timer to another, and when no node needs ticks the timer
    is destroyed.
    """

    def __init__(self, nodes: Sequence[Any], clock: Callable[[], float] = time.monotonic) -> None:
        from sensor_agent.node import TICKS_PER_PERIOD

        if not nodes:
            raise ValueError("nodes: expected at least one node")
        periods = {n.discovery_period for n in nodes}
        if len(periods) != 1:
            raise ValueError(f"nodes: expected one discovery_period, got {sorted(periods)}")
        self.period = periods.pop() / TICKS_PER_PERIOD
        self.clock = clock
        #: Nodes whose tick still asks for more.
        self.ticking = list(nodes)
        self.owner: Any = None
        self.timer: Any = None
        self.rehome()

    def tick(self) -> None:
        """Tick every node that still needs it; drop the others, and the timer with the last."""
        now = self.clock()
        self.ticking = [n for n in self.ticking if n.tick(now)]
        self.rehome()

    def rehome(self) -> None:
        """Keep the timer on a node that still ticks, or none (call after destroying nodes)."""
        self.ticking = [n for n in self.ticking if not n.stopped]
        if self.owner is not None and self.owner in self.ticking:
            return
        self._drop()
        if self.ticking:
            self.owner = self.ticking[0]
            self.timer = self.owner.create_timer(self.period, self.tick)

    def _drop(self) -> None:
        if self.timer is not None:  # a no-op if the owner was destroyed, and its timer with it
            self.owner.destroy_timer(self.timer)
        self.owner = self.timer = None


def run_sensor_host(ids: Sequence[int], scenario_dict: Mapping[str, Any], domain_id: int, *,
                    insiders: Sequence[int] = (), parent_pid: int | None = None,
                    discovery_period: float = 0.5, key: Any = "auto", stats_file: str | None = None,
                    crash: Sequence[int] = (), crash_epoch: int = 0, detect_in_rx: bool = False,
                    log_level: str = "info") -> int:
    """Host the sensors ``ids`` in one Context and spin until shutdown; return an exit status.

    Parameters
    ----------
    ids : sequence of int
        Sensor ids to host.
    scenario_dict : mapping
        At least ``theta``, ``d_bar`` (resolved, >= 1); also ``gossip``, ``weighting``, ``robust``, ``trust``,
        ``insider_belief``, ``insider_mode`` when not the defaults.
    domain_id : int
        ROS domain of the mission.
    insiders : sequence of int
        Which of the sensors are insiders (they claim what ``insider_mode`` says); the world picks them.
    parent_pid : int, optional
        Die with this process.
    key : SwarmKey, TopicKeys, None or "auto"
        The hosted sensors' topic keys (or the swarm key); "auto" = ``$SWARMNAV_KEY`` if set; None = unsigned.
    stats_file : str, optional
        Where to write the sensors' rejection counters as JSON when the host ends.
    crash, crash_epoch : sequence of int, int
        Sensors that go silent at ``crash_epoch`` (their nodes are then destroyed).
    detect_in_rx : bool
        The world sends each detection inside the rx: the nodes make no detect reader (2 endpoints, not 3).
    log_level : {"debug", "info", "warn", "error", "fatal"}
        The least severe rcl console line shown (rcl's ``--log-level``); a launch passes its own.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    from msgs_json import load_key
    from msgs_json.keys import TopicKeys
    from msgs_json.topics import SENSOR_LEAVES, sensor_topic
    from sensor_agent.agent import SensorBelief, channel_count
    from sensor_agent.insider import DEFAULT_TRUST
    from msgs_json.ros import AUTO_KEY, hosted_context, spin_until
    from sensor_agent.node import SensorAgentNode

    ids = [int(i) for i in ids]
    if not ids:
        raise ValueError("ids: expected at least one sensor id")
    for name in ("theta", "d_bar"):
        if scenario_dict.get(name) is None:
            raise ValueError(f"scenario_dict: {name} must be set (a resolved scenario)")
    if not isinstance(domain_id, int) or not 0 <= domain_id <= 232:
        raise ValueError(f"domain_id: must be an integer in [0, 232], got {domain_id!r}")
    crash = {int(i) for i in crash}
    if crash and not (isinstance(crash_epoch, int) and crash_epoch >= 1):
        raise ValueError(f"crash_epoch: must be an integer >= 1 with crash ids, got {crash_epoch!r}")
    if log_level not in LOG_LEVELS:
        raise ValueError(f"log_level: must be one of {', '.join(LOG_LEVELS)}, got {log_level!r}")
    if key == AUTO_KEY:
        key = load_key()  # once for all the host's sensors
    if isinstance(key, TopicKeys):
        for i in ids:  # before DDS starts: a missing key is one line naming the topic, not a half-started host
            for leaf in SENSOR_LEAVES:
                key.topic_secret(sensor_topic(i, leaf))
    agents = [SensorBelief(i, theta=float(scenario_dict["theta"]), d_bar=int(scenario_dict["d_bar"]),
                           gossip=str(scenario_dict.get("gossip", "biased")),
                           weighting=str(scenario_dict.get("weighting", "beta")),
                           robust=bool(scenario_dict.get("robust", False)),
                           trust=str(scenario_dict.get("trust", DEFAULT_TRUST))) for i in ids]
    liars = {int(i) for i in insiders}
    lie = float(scenario_dict.get("insider_belief", 1.0))
    lie_mode = str(scenario_dict.get("insider_mode", "constant"))
    ctx, stopped = hosted_context(domain_id, parent_pid=parent_pid,
                                  args=["--ros-args", "--log-level", log_level])
    nodes: list[Any] = []
    crashed: list[Any] = []
    try:
        nodes = [SensorAgentNode(agent=a, context=ctx, swarm_only=True, discovery_period=discovery_period,
                                 channels=channel_count(scenario_dict.get("targets")),
                                 insider_belief=lie if a.sensor_id in liars else None, insider_mode=lie_mode,
                                 key=key, own_timer=False, detect_reader=not detect_in_rx,
                                 stop_epoch=crash_epoch if a.sensor_id in crash else 0) for a in agents]
        ticker = HostTicker(nodes)
        executor = EventsExecutor(context=ctx)
        for node in nodes:
            executor.add_node(node)

        def reap() -> bool:
            # Outside the nodes' own callbacks: a node cannot destroy itself from within one.
            for node in [n for n in nodes if n.stopped and n not in crashed]:
                executor.remove_node(node)
                node.destroy_node()
                crashed.append(node)
            ticker.rehome()
            return bool(stopped)

        spin_until(executor, context=ctx, stop=reap if crash else lambda: bool(stopped))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if stats_file and nodes:
            _write_stats(stats_file, nodes, crashed)
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    return 0


def _write_stats(path: str, nodes: Sequence[Any], crashed: Sequence[Any]) -> None:
    from collections import Counter

    from msgs_json.files import atomic_write
    from msgs_json.wire import add_counters

    reasons: Counter[str] = Counter()
    for n in nodes:
        reasons.update(n.rejected)
    report = {
        "sensors": format_ids([n.sensor_id for n in nodes]), **add_counters(*(n.wire.counters for n in nodes)),
        "reasons": dict(sorted(reasons.items())), "warnings": sum(n.wire.warnings for n in nodes),
        "warnings_suppressed": sum(n.wire.suppressed for n in nodes),
        "stale": sum(n.stale for n in nodes), "duplicates": sum(n.duplicates for n in nodes),
        "fast_path": sum(n.wire.fast for n in nodes), "strict_path": sum(n.wire.strict for n in nodes),
        # The robust option's rejections happen in the sensors only: the world never sees them.
        "implausible_rejected": sum(n.rejected_implausible for n in nodes),
        "crashed": format_ids([n.sensor_id for n in crashed]) if crashed else "",
    }
    atomic_write(path, json.dumps(report))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sensor_agent.host", description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", required=True, help="sensor ids, e.g. 0-74,80")
    parser.add_argument("--scenario-json", required=True, help="the resolved scenario as JSON")
    parser.add_argument("--domain-id", type=int, required=True)
    parser.add_argument("--insiders", default="", help="ids of this host's insiders, e.g. 3,17")
    parser.add_argument("--parent-pid", type=int, default=None, help="exit when this process exits")
    parser.add_argument("--key-file", default=None, help="key file: the hosted sensors' topic keys, or the swarm key (default: $SWARMNAV_KEY, if set)")
    parser.add_argument("--no-auth", action="store_true", help="unsigned messages, whatever key is configured")
    parser.add_argument("--stats-file", default=None, help="write the sensors' rejection counters here at exit")
    parser.add_argument("--crash", default="", help="ids of sensors that go silent at --crash-epoch")
    parser.add_argument("--crash-epoch", type=int, default=0)
    parser.add_argument("--detect-in-rx", action="store_true",
                        help="the world sends each detection inside the rx: no detect readers")
    parser.add_argument("--log-level", choices=LOG_LEVELS, default="info",
                        help="the least severe rcl console line shown (default info)")
    args = parser.parse_args(argv)
    try:
        ids = parse_ids(args.ids)
        scenario = json.loads(args.scenario_json)
        if not isinstance(scenario, dict):
            raise ValueError("--scenario-json: expected a JSON object")
        insiders = parse_ids(args.insiders) if args.insiders.strip() else []
        crash = parse_ids(args.crash) if args.crash.strip() else []
        if args.no_auth:
            key = None
        elif args.key_file:
            from msgs_json import load_key

            key = load_key(args.key_file)
        else:
            key = "auto"
        return run_sensor_host(ids, scenario, args.domain_id, insiders=insiders, parent_pid=args.parent_pid,
                               key=key, stats_file=args.stats_file, crash=crash, crash_epoch=args.crash_epoch,
                               detect_in_rx=args.detect_in_rx, log_level=args.log_level)
    except (ValueError, json.JSONDecodeError) as exc:
        print(f"sensor_agent.host: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
