"""``swarmnav worker``: the sensor nodes of ids A..B on this host, for a ``swarmnav launch --workers remote``.

    swarmnav worker --ids 0-74 --domain-id 137 --key swarm.key --processes 2 --set n_sensors=150

It runs the worker processes a local launch would (``python -m sensor_agent.host``, one DDS participant
each, :mod:`swarmnav.launch.workers`), started by hand on any host of the domain. The scenario comes the way it
does for the launch (``--scenario FILE`` / ``--params FILE``, a flat or ROS params YAML, and ``--set``); the
worker resolves it as the world does (``setup_mission``: the same ``d_bar``, the same insiders), then waits
for the world's latched ``world/config`` and starts no sensor unless the scenario digest, ``d_bar`` and the
key's fingerprint agree (:mod:`world_sim.ros.remote`); else one line says why, exit status 2. The config
also says whether the world sends each detection inside the rx (the default; not ``launch --no-detect-in-rx``): then the sensors
make no detect readers (2 endpoints each instead of 3), as a local launch's would. It ends, and
ends its processes, when the world says the mission is over (``world/epoch`` ``done``), when the world has
been gone from the graph for ``--world-gone`` seconds, on SIGINT/SIGTERM (exit status 0), or when one of its
processes exits (exit status 1). It prints what its sensors accepted and rejected.

The key file is read with :func:`msgs_json.load_key`, the one loader of key files.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from typing import Any

from swarmnav.cli_common import CliError, StopFlag, add_scenario_arguments, scenario_from_args
from swarmnav.launch.rundirs import clean_dead, make_run_dir
from swarmnav.launch.shm import clean_zombies
from swarmnav.launch.options import RosDiscovery, add_discovery_arguments, domain_from_env, LaunchOptionError

__all__ = ["add_worker_arguments", "run_worker"]


def add_worker_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ids", required=True, metavar="A-B", help="sensor ids to host, e.g. 0-74 or 0-9,20-29")
    add_scenario_arguments(p)
    p.add_argument("--params", metavar="FILE", default=None,
                   help="a ROS params file (the world_sim and /** sections); the same as --scenario FILE")
    p.add_argument("--domain-id", type=int, default=None, metavar="D",
                   help="the launch's ROS domain (default: $ROS_DOMAIN_ID)")
    p.add_argument("--key", metavar="FILE", default=None, help="the launch's key file")
    p.add_argument("--no-auth", action="store_true", help="the launch runs unsigned (--no-auth)")
    p.add_argument("--processes", type=int, default=1, metavar="P",
                   help="worker processes on this host (default 1)")
    p.add_argument("--wait", type=float, default=0.0, metavar="S",
                   help="seconds to wait for the world's config (default 0 = forever)")
    p.add_argument("--world-gone", type=float, default=30.0, metavar="S",
                   help="end when the world has left the graph for this long (default 30)")
    p.add_argument("--dds-profile", choices=("tuned", "default"), default="tuned",
                   help="Fast DDS settings, as for launch (default tuned)")
    add_discovery_arguments(p)


def _key(args: argparse.Namespace) -> Any:
    from msgs_json import AuthError, load_key

    if args.no_auth == (args.key is not None):
        raise CliError("--key FILE or --no-auth: say which key the launch uses (its --key), or that it runs "
                       "unsigned" if not args.no_auth else "--key: cannot be combined with --no-auth")
    if args.no_auth:
        return None
    try:
        return load_key(args.key)
    except AuthError as exc:
        raise CliError(str(exc)) from None


def _checked(args: argparse.Namespace) -> tuple[list[int], int, Any]:
    """The ids, the domain and the key, or a CliError naming the flag."""
    from msgs_json.ids import parse_ids

    try:
        ids = parse_ids(args.ids)
    except ValueError as exc:
        raise CliError(f"--ids: {exc}") from None
    if args.processes < 1:
        raise CliError(f"--processes: must be >= 1, got {args.processes}")
    for flag, value in (("--wait", args.wait), ("--world-gone", args.world_gone)):
        if not value >= 0:
            raise CliError(f"{flag}: must be >= 0, got {value}")
    try:
        domain = args.domain_id if args.domain_id is not None else domain_from_env()
        RosDiscovery.from_env()
    except LaunchOptionError as exc:
        raise CliError(str(exc)) from None
    if domain is None:
        raise CliError("--domain-id: give the launch's ROS domain (its start line says it), or set ROS_DOMAIN_ID")
    if not 0 <= domain <= 232:
        raise CliError(f"--domain-id: must be in [0, 232], got {domain}")
    if args.params is not None:
        if args.scenario is not None:
            raise CliError("--params: give either --params or --scenario, not both")
        args.scenario = args.params
    if args.discovery_server is not None:
        from swarmnav.launch.discovery import parse_server

        if args.discovery != "server":
            raise CliError("--discovery-server: give it with --discovery server")
        try:
            parse_server(args.discovery_server)
        except ValueError as exc:
            raise CliError(f"--discovery-server: {exc}") from None
    key = _key(args)
    if key is not None and not hasattr(key, "mac"):  # topic keys: they must cover every hosted sensor
        from msgs_json import AuthError
        from msgs_json.keys import keys_for
        from msgs_json.ids import format_ids

        try:
            keys_for(key, f"sensor:{format_ids(ids)}")
        except AuthError as exc:
            raise CliError(f"--key: {exc}") from None
    return ids, domain, key


def run_worker(args: argparse.Namespace) -> int:
    """``swarmnav worker``: 0 when the mission ended (or a signal), 1 when a process failed, 2 when refused."""
    ids, domain, key = _checked(args)
    scenario = scenario_from_args(args)
    from swarmnav.launch.discovery import SERVER_ENV
    from swarmnav.launch.launcher import use_tuned_dds_profile
    from world_sim.ros.remote import config_payload
    from world_sim.sim.setup import setup_mission

    if args.discovery == "server":
        address = args.discovery_server or os.environ.get(SERVER_ENV)
        if not address:
            raise CliError(f"--discovery server: give --discovery-server ADDRESS:PORT (the launch's start line "
                           f"says it) or set {SERVER_ENV}")
        os.environ[SERVER_ENV] = address  # rcl reads it here, and the host processes inherit it
    if args.dds_profile == "tuned":
        use_tuned_dds_profile()
    setup = setup_mission(scenario)  # resolved as the world resolves it: d_bar, the insiders
    s = setup.scenario
    mine = config_payload(s.to_dict(), None if key is None else key.fingerprint)
    label = f"sensors {args.ids}"
    stop = StopFlag()
    stop.install()
    try:
        return _serve(args, ids, domain, setup, mine, stop, label, key)
    finally:
        stop.restore()


def _serve(args: argparse.Namespace, ids: list[int], domain: int, setup: Any, mine: dict, stop: StopFlag,
           label: str, key: Any) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from msgs_json import MessageError, decode, topics
    from msgs_json.cdr import from_cdr
    from msgs_json.ros import LATCHED_QOS, close_ros
    from world_sim.ros.remote import refusal
    from swarmnav.launch.workers import make_workers, sum_worker_stats, worker_env

    world: dict[str, Any] = {}
    ended: list[str] = []

    def on_config(raw: bytes) -> None:
        try:
            world.update(decode("config", from_cdr(raw)))
        except (MessageError, ValueError):
            pass  # not a world's config: keep waiting for one

    def on_epoch(raw: bytes) -> None:
        # Read, not verified: an end it was not told of costs a worker nothing but its sensors' idleness,
        # while its sensors verify everything they act on.
        try:
            import json

            obj = json.loads(from_cdr(raw))
        except (ValueError, TypeError):
            return
        if isinstance(obj, dict) and obj.get("done") is True:
            ended.append(str(obj.get("reason", "")))

    clean_zombies()  # shared memory of processes killed outright (Fast DDS's rule: no live holder)
    clean_dead()  # the folders of launches and workers killed outright (their owner is gone)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"swarmnav_worker_{os.getpid()}", context=ctx, start_parameter_services=False,
                             enable_rosout=False)
    node.create_subscription(String, topics.CONFIG, on_config, LATCHED_QOS, raw=True)
    node.create_subscription(String, topics.EPOCH, on_epoch, LATCHED_QOS, raw=True)
    executor = EventsExecutor(context=ctx)
    executor.add_node(node)
    workers: list[Any] = []
    run_dir = make_run_dir("worker")
    try:
        t0 = time.monotonic()
        while not world:
            executor.spin_once(timeout_sec=0.1)
            if stop():
                return 0
            if args.wait > 0 and time.monotonic() - t0 > args.wait:
                print(f"swarmnav worker: no world on domain {domain} after {args.wait:g} s", file=sys.stderr)
                return 1
        reason = refusal(mine, world, ids)
        if reason is not None:
            print(f"swarmnav worker: refused: {reason}", file=sys.stderr)
            return 2
        s = setup.scenario
        # The world's layout, not this host's choice: a world that sends the detection inside the rx has
        # no detect writers, so detect readers would be endpoints to announce that nothing ever matches.
        merged = bool(world.get("detect_in_rx", False))
        workers = make_workers(s, processes=args.processes, domain=domain, run_dir=run_dir,
                               key=key, insiders=set(setup.world.insider_ids.tolist()), crashing=[],
                               env=worker_env(domain), ids=ids, detect_in_rx=merged)
        for w in workers:
            w.start()
        print(f"swarmnav worker: {label} in {len(workers)} processes joined the world on domain {domain} "
              f"(d_bar {s.d_bar}, key {world['key_fingerprint'] or 'none'}"
              f"{', the detection inside the rx' if merged else ''})", file=sys.stderr, flush=True)
        code = _until_the_end(executor, node, workers, ended, stop, args.world_gone)
    finally:
        for w in workers:
            w.kill()
        close_ros(executor, [node], ctx)
        stats = sum_worker_stats([w.stats_file for w in workers])
        shutil.rmtree(run_dir, ignore_errors=True)  # however the worker ends: refused, no world, a signal
    rejected = sum(v for k, v in stats.items() if k.startswith("rejected_") and isinstance(v, int))
    end = f"the world ended the mission ({ended[0]})" if ended else "stopped"
    print(f"swarmnav worker: {label}: {end}; accepted={stats['accepted']} rejected={rejected} "
          f"stale={stats['stale']} duplicates={stats['duplicates']} implausible_rejected="
          f"{stats['implausible_rejected']} (reported by {stats['reported_by']})", file=sys.stderr, flush=True)
    return code


def _until_the_end(executor: Any, node: Any, workers: list, ended: list, stop: StopFlag, world_gone: float) -> int:
    """Spin until the mission ends, the world is gone, a signal comes (0) or a process exits (1)."""
    from msgs_json import topics

    absent_since: float | None = None
    while True:
        executor.spin_once(timeout_sec=0.1)
        if ended or stop():
            return 0
        for w in workers:
            code = w.proc.poll() if w.proc is not None else None
            if code is not None:
                print(f"swarmnav worker: {w.label} exited with code {code}", file=sys.stderr, flush=True)
                return 1
        now = time.monotonic()
        if node.count_publishers(topics.CONFIG):
            absent_since = None
        elif absent_since is None:
            absent_since = now
        elif world_gone > 0 and now - absent_since > world_gone:
            print(f"swarmnav worker: the world left the graph {world_gone:g} s ago", file=sys.stderr, flush=True)
            return 0
