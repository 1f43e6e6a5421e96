"""``swarmnav inspect``: the live ROS graph of a mission, and a decoded echo of one topic.

No ros2 CLI comes with the PyPI wheels, so this is the small part of ``ros2 node list``,
``ros2 topic list -t`` and ``ros2 topic echo`` a mission needs, through the rclpy graph API::

    swarmnav inspect --domain 137                       # nodes, topics (per-sensor topics folded), types
    swarmnav inspect --domain 137 --echo mission/status --count 1
    swarmnav inspect --domain 137 --echo /world/robot_pose --count 3
    swarmnav inspect --domain 137 --echo sensors/s7/tx --key swarm.key   # and check each signature

Types are found at run time from the graph (``pkg/msg/Type`` -> ``importlib``), so any message type
installed in the environment can be echoed. std_msgs/String carrying JSON is pretty-printed.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import re
import sys
import time
from typing import Any, TextIO

from msgs_json.ids import format_ids
from swarmnav.cli_common import CliError

__all__ = ["add_inspect_arguments", "run_inspect", "message_type", "message_to_plain", "fold_topics", "graph",
           "signature_verdict"]

_SENSOR_TOPIC = re.compile(r"^/sensors/s(\d+)/(\w+)$")
_SENSOR_NODE = re.compile(r"^sensor_(\d+)$")


def message_type(name: str) -> type:
    """The message class of ``"pkg/msg/Type"`` (or ``"pkg/Type"``).

    Raises
    ------
    ValueError
        If the name is malformed or the type is not installed.
    """
    parts = name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"type: expected pkg/msg/Type, got {name!r}")
    pkg, kind, cls = parts
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
    except (ImportError, AttributeError):
        raise ValueError(f"type: {name} is not installed in this environment") from None


def message_to_plain(msg: Any) -> Any:
    """A ROS message as plain dicts/lists/numbers (field order kept)."""
    try:
        from rosidl_runtime_py.convert import message_to_ordereddict  # not in the PyPI wheels, used if there

        return json.loads(json.dumps(message_to_ordereddict(msg)))
    except ImportError:
        pass
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_to_plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)):
        return [message_to_plain(v) for v in msg]
    if hasattr(msg, "tolist"):  # numpy arrays of numeric sequence fields
        return msg.tolist()
    if isinstance(msg, bytes):
        return list(msg)
    return msg


def fold_topics(topics: list[tuple[str, list[str]]]) -> list[tuple[str, str]]:
    """(name, types) rows, the per-sensor topics folded into ``/sensors/s{0..N-1}/tx``-like rows."""
    rows: list[tuple[str, str]] = []
    folded: dict[tuple[str, str], list[int]] = {}
    for name, types in topics:
        m = _SENSOR_TOPIC.match(name)
        if m:
            folded.setdefault((m.group(2), ", ".join(types)), []).append(int(m.group(1)))
        else:
            rows.append((name, ", ".join(types)))
    for (leaf, types), ids in folded.items():
        rows.append((f"/sensors/s{{{format_ids(ids)}}}/{leaf}  [{len(ids)} topics]", types))
    return sorted(rows)


def graph(node: Any) -> dict[str, Any]:
    """Nodes and topics the node sees, without its own: ``{"nodes": [...], "topics": [(name, [types], pubs,
    subs)]}`` (rclpy gives every node a ``/parameter_events`` publisher; the looker is not the graph)."""
    me, my_ns = node.get_name(), node.get_namespace()

    def others(infos: list[Any]) -> int:
        return sum(1 for i in infos if (i.node_name, i.node_namespace) != (me, my_ns))

    nodes = sorted(f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()
                   if (name, ns) != (me, my_ns))
    topics = []
    for name, types in node.get_topic_names_and_types():
        pubs, subs = others(node.get_publishers_info_by_topic(name)), others(node.get_subscriptions_info_by_topic(name))
        if pubs or subs:
            topics.append((name, list(types), pubs, subs))
    return {"nodes": nodes, "topics": sorted(topics)}


def _fold_nodes(nodes: list[str]) -> list[str]:
    sensors = [int(m.group(1)) for n in nodes if (m := _SENSOR_NODE.match(n.rsplit("/", 1)[-1]))]
    rest = [n for n in nodes if not _SENSOR_NODE.match(n.rsplit("/", 1)[-1])]
    if sensors:
        rest.append(f"/sensor_{{{format_ids(sensors)}}}  [{len(sensors)} nodes]")
    return sorted(rest)


def _print_graph(g: dict[str, Any], out: TextIO, fold: bool) -> None:
    nodes = _fold_nodes(g["nodes"]) if fold else g["nodes"]
    out.write(f"nodes ({len(g['nodes'])}):\n")
    for n in nodes:
        out.write(f"  {n}\n")
    out.write(f"topics ({len(g['topics'])}):\n")
    if fold:
        rows = fold_topics([(name, types) for name, types, _, _ in g["topics"]])
        counts = {name: (p, s) for name, _, p, s in g["topics"]}
        for name, types in rows:
            p, s = counts.get(name, (None, None))
            suffix = f"  (pub {p}, sub {s})" if p is not None else ""
            out.write(f"  {name}  {types}{suffix}\n")
    else:
        for name, types, p, s in g["topics"]:
            out.write(f"  {name}  {', '.join(types)}  (pub {p}, sub {s})\n")


def _qos_for(node: Any, topic: str) -> Any:
    """A subscription QoS every publisher of ``topic`` can serve; transient_local if all offer it."""
    # rclpy is imported where it is used, for start-up speed: the cli builds this parser for every command.
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    infos = node.get_publishers_info_by_topic(topic)
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _format(msg: Any) -> str:
    data = getattr(msg, "data", None)
    if type(msg).__name__ == "String" and isinstance(data, str):
        try:
            return json.dumps(json.loads(data), indent=2, sort_keys=True)
        except ValueError:
            return data
    return json.dumps(message_to_plain(msg), indent=2)


def signature_verdict(wire: Any, topic: str, text: str) -> str:
    """What the mission's own receivers would make of ``text`` on ``topic``: one line for the echo.

    ``wire`` a :class:`msgs_json.wire.Wire` holding the key given to ``--key`` (its replay state sees every
    message echoed, so a message heard twice is called a replay, as a receiver would). ``"valid (sender s7,
    epoch 12)"``, ``"rejected (tx:forged)"`` (the receivers' reject counter), ``"unsigned"``, or why it
    cannot be checked (not a swarmnav message, or a topic the key file holds no key for).
    """
    from msgs_json.jsontext import MessageError
    from msgs_json.schemas import kind_of

    try:
        obj = json.loads(text)
        kind = kind_of(obj) if isinstance(obj, dict) else None
    except (ValueError, MessageError):
        kind = None
    if kind is None:
        return "not checked (not a swarmnav message)"
    if "auth" not in obj:
        return "unsigned"
    name = topic.lstrip("/")  # topic keys are derived from the relative name
    try:
        channel = wire.topic(name)
    except ValueError as exc:  # msgs_json.AuthError: the key file holds no key for this topic
        return f"not checked ({exc})"
    before = dict(wire.rejected)
    if wire.decode(channel, kind, text) is not None:
        auth = obj.get("auth") if isinstance(obj.get("auth"), dict) else {}
        return f"valid (sender {auth.get('sender', '?')}, epoch {auth.get('epoch', '?')})"
    grown = [k for k, v in wire.rejected.items() if v > before.get(k, 0)]
    return f"rejected ({', '.join(grown) or 'unknown'})"


def add_inspect_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``swarmnav inspect``."""
    p.add_argument("--domain", type=int, default=None, metavar="D",
                   help="ROS domain id (default: $ROS_DOMAIN_ID or 0)")
    p.add_argument("--echo", metavar="TOPIC", help="print messages of this topic, decoded")
    p.add_argument("--count", type=int, default=1, metavar="N", help="messages to echo (default 1, 0 = forever)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the topic and its messages (default 10)")
    p.add_argument("--wait", type=float, default=3.0, metavar="S",
                   help="seconds of discovery before listing the graph (default 3)")
    p.add_argument("--all", action="store_true", help="list every per-sensor node and topic (no folding)")
    p.add_argument("--key", metavar="FILE", default=None,
                   help="with --echo: check each message's signature with this key file (the swarm key, or a "
                        "node's topic keys from swarmnav keygen --for) and print the verdict")


def run_inspect(args: argparse.Namespace, *, out: TextIO | None = None) -> int:
    """``swarmnav inspect``; 0, or 1 when the topic or its messages did not show up in time."""
    # Here rather than at the top for start-up speed (rclpy loads DDS); see _qos_for.
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    out = sys.stdout if out is None else out
    if args.domain is not None:
        domain = args.domain
    else:
        from msgs_json.domain import domain_from_env

        try:
            from_env = domain_from_env()
        except ValueError as exc:
            raise CliError(str(exc)) from None
        domain = 0 if from_env is None else from_env
    if not 0 <= domain <= 232:
        raise CliError(f"--domain: must be in [0, 232], got {domain}")
    if args.count < 0:
        raise CliError(f"--count: must be >= 0, got {args.count}")
    wire = None
    if args.key is not None:
        if not args.echo:
            raise CliError("--key: checks the signatures of an echo; give --echo TOPIC too")
        from msgs_json.keys import load_key
        from msgs_json.wire import Wire

        try:
            wire = Wire(key=load_key(args.key), sender="inspect")
        except (OSError, ValueError) as exc:
            raise CliError(f"--key: {exc}") from None
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node(f"swarmnav_inspect_{os.getpid()}", context=ctx, start_parameter_services=False,
                                 enable_rosout=False)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)

        def spin(seconds: float, until=lambda: False) -> bool:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                if until():
                    return True
                executor.spin_once(timeout_sec=0.05)
            return until()

        if not args.echo:
            spin(args.wait)
            g = graph(node)
            out.write(f"domain {domain}\n")
            _print_graph(g, out, fold=not args.all)
            return 0

        topic = args.echo if args.echo.startswith("/") else "/" + args.echo

        def types() -> list[str]:
            return dict(node.get_topic_names_and_types()).get(topic, [])

        if not spin(args.timeout, lambda: bool(types()) and node.count_publishers(topic) > 0):
            print(f"swarmnav inspect: no publisher of {topic} on domain {domain} after {args.timeout:g} s",
                  file=sys.stderr)
            return 1
        type_name = types()[0]
        try:
            cls = message_type(type_name)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        got: list[Any] = []
        node.create_subscription(cls, topic, got.append, _qos_for(node, topic))
        shown = 0
        end = time.monotonic() + args.timeout
        while args.count == 0 or shown < args.count:
            if args.count and time.monotonic() > end:
                break
            executor.spin_once(timeout_sec=0.05)
            while got and (args.count == 0 or shown < args.count):
                msg = got.pop(0)
                verdict = "" if wire is None else \
                    f"signature: {signature_verdict(wire, topic, getattr(msg, 'data', ''))}\n"
                out.write(f"--- {topic} [{type_name}]\n{verdict}{_format(msg)}\n")
                out.flush()
                shown += 1
        if shown < args.count:
            print(f"swarmnav inspect: {shown} of {args.count} messages on {topic} within {args.timeout:g} s",
                  file=sys.stderr)
            return 1
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
