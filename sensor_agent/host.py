"""Many sensor_agent nodes in one process: one rclpy Context (one DDS participant), one EventsExecutor.

This is what the launcher's worker processes run::

    python -m sensor_agent.host --ids 0-74 --scenario-json '{"theta": 0.02, "d_bar": 9, ...}' --domain-id 137

A process per sensor would mean a DDS participant and an interpreter per sensor; a host holds a share
of the sensors instead. It dies with its parent (``PR_SET_PDEATHSIG``) so a killed launcher leaves no
orphans, and ends cleanly on SIGINT/SIGTERM (exit status 0).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import signal
import sys
from typing import Any, Mapping, Sequence

__all__ = ["run_sensor_host", "parse_ids", "format_ids", "main"]

_PR_SET_PDEATHSIG = 1


def parse_ids(text: str) -> list[int]:
    """``"0-74,80,90-91"`` -> ``[0, ..., 74, 80, 90, 91]``."""
    ids: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise ValueError(f"ids: expected e.g. 0-74,80, got {text!r}") from None
        if a < 0 or b < a:
            raise ValueError(f"ids: bad range {part!r} in {text!r}")
        ids.extend(range(a, b + 1))
    if not ids:
        raise ValueError(f"ids: no sensor ids in {text!r}")
    return ids


def format_ids(ids: Sequence[int]) -> str:
    """The inverse of :func:`parse_ids`, with runs folded: ``[0, 1, 2, 5]`` -> ``"0-2,5"``."""
    ids = sorted(int(i) for i in ids)
    parts: list[str] = []
    start = prev = None
    for i in ids + [None]:
        if start is not None and (i is None or i != prev + 1):
            parts.append(f"{start}-{prev}" if prev != start else f"{start}")
            start = None
        if i is not None and start is None:
            start = i
        prev = i
    return ",".join(parts)


def _die_with_parent(parent_pid: int | None) -> None:
    """Ask the kernel for SIGTERM when the parent exits; exit now if it already has."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except OSError:  # not Linux: the launcher's own cleanup still applies
        return
    if parent_pid is not None and os.getppid() != parent_pid:
        # The parent died between fork and prctl: nobody would ever send the signal.
        raise SystemExit(0)


def run_sensor_host(ids: Sequence[int], scenario_dict: Mapping[str, Any], domain_id: int, *,
                    insiders: Sequence[int] = (), parent_pid: int | None = None,
                    discovery_period: float = 0.5) -> int:
    """Host the sensors ``ids`` in one Context and spin until shutdown; return an exit status.

    Parameters
    ----------
    ids : sequence of int
        Sensor ids to host.
    scenario_dict : mapping
        At least ``theta``, ``d_bar`` (resolved, >= 1); also ``gossip``, ``weighting``, ``robust``,
        ``insider_belief`` when not the defaults.
    domain_id : int
        ROS domain of the mission.
    insiders : sequence of int
        Which of the sensors are insiders (always claim ``insider_belief``); the world picks them.
    parent_pid : int, optional
        Die with this process.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    from sensor_agent.agent import SensorBelief
    from sensor_agent.node import SensorAgentNode, spin_until

    ids = [int(i) for i in ids]
    if not ids:
        raise ValueError("ids: expected at least one sensor id")
    for key in ("theta", "d_bar"):
        if scenario_dict.get(key) is None:
            raise ValueError(f"scenario_dict: {key} must be set (a resolved scenario)")
    if not isinstance(domain_id, int) or not 0 <= domain_id <= 232:
        raise ValueError(f"domain_id: must be an integer in [0, 232], got {domain_id!r}")
    _die_with_parent(parent_pid)
    agents = [SensorBelief(i, theta=float(scenario_dict["theta"]), d_bar=int(scenario_dict["d_bar"]),
                           gossip=str(scenario_dict.get("gossip", "biased")),
                           weighting=str(scenario_dict.get("weighting", "beta")),
                           robust=bool(scenario_dict.get("robust", False))) for i in ids]
    liars = {int(i) for i in insiders}
    lie = float(scenario_dict.get("insider_belief", 1.0))
    stopped: list[int] = []

    def on_signal(signum: int, frame: Any) -> None:  # noqa: ARG001
        stopped.append(signum)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, args=[], signal_handler_options=SignalHandlerOptions.NO)
    try:
        nodes = [SensorAgentNode(agent=a, context=ctx, parameter_services=False, discovery_period=discovery_period,
                                 insider_belief=lie if a.sensor_id in liars else None) for a in agents]
        executor = EventsExecutor(context=ctx)
        for node in nodes:
            executor.add_node(node)
        spin_until(executor, context=ctx, stop=lambda: bool(stopped))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sensor_agent.host", description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", required=True, help="sensor ids, e.g. 0-74,80")
    parser.add_argument("--scenario-json", required=True, help="the resolved scenario as JSON")
    parser.add_argument("--domain-id", type=int, required=True)
    parser.add_argument("--insiders", default="", help="ids of this host's insiders, e.g. 3,17")
    parser.add_argument("--parent-pid", type=int, default=None, help="exit when this process exits")
    args = parser.parse_args(argv)
    try:
        ids = parse_ids(args.ids)
        scenario = json.loads(args.scenario_json)
        if not isinstance(scenario, dict):
            raise ValueError("--scenario-json: expected a JSON object")
        insiders = parse_ids(args.insiders) if args.insiders.strip() else []
        return run_sensor_host(ids, scenario, args.domain_id, insiders=insiders, parent_pid=args.parent_pid)
    except (ValueError, json.JSONDecodeError) as exc:
        print(f"sensor_agent.host: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
