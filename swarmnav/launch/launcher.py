"""``swarmnav launch``: the mission as a ROS 2 system.

The main process hosts the world_sim and robot_navigator nodes (one rclpy Context, one EventsExecutor);
``processes`` worker subprocesses (``python -m sensor_agent.host``, :mod:`swarmnav.launch.workers`) each host a
contiguous share of the sensor_agent nodes in one Context of their own. The options of a launch are one
:class:`~swarmnav.launch.options.LaunchOptions`, checked when it is made. Everything talks over DDS in one ROS
domain: the one given (``swarmnav launch`` takes ``--domain-id``, else ``$ROS_DOMAIN_ID``), else one picked
from the seed and the pid and leased machine-wide (:mod:`swarmnav.launch.domains`), so parallel launches do
not hear each other. The user's discovery variables
(``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``, ``ROS_LOCALHOST_ONLY``) stay in the environment
that rcl reads in this process and in every worker; they are checked before anything starts
(:class:`~swarmnav.launch.options.RosDiscovery`), printed on the start line and kept in results.json.

Workers die with the launcher: they ask the kernel for SIGTERM on their parent's death, run in their own
process group, and the launcher kills those groups on every way out (normal end, exception, Ctrl-C,
SIGTERM). A worker that exits during the mission ends it (``reason: "worker failed"``) unless
``restart="on-failure"``, which starts it again: its sensors resume from belief 0, and in lockstep the
world re-sends the open epoch to them, so the mission goes on.

SIGINT/SIGTERM end the mission with ``success: false, reason: "interrupted"``; results.json is still
written (atomically) and the trace holds whole lines only.

Authentication is on by default: every run generates a fresh swarm key (in memory) unless ``key_file``
names one. Least privilege: the world node alone holds the swarm key; the navigator gets the robot's topic
keys, and each worker a key file (0600 in the run's 0700 temporary directory, deleted once discovery is over
with ``restart="never"``, else at the end) with its own sensors' topic keys only (``--key-file``).
``auth=False`` runs unsigned. results.json gets a
``security`` block: what the world, the navigator and (reported by each worker at its exit) the sensors
accepted and rejected (unsigned, forged, replayed, invalid), and their sum. ``implausible_rejected`` (the
robust option) is the sum of the sensors' own counts, as the workers report them; None if one did not
(killed, or restarted: a report covers the worker's last start only).

Faults: ``worker_loss="continue"`` keeps the mission going when a worker exits for good (its sensors are
marked dead at once); ``failures="crash"`` makes the scenario's ``failure_fraction`` of sensors really
stop at ``failure_epoch`` (their hosts destroy their nodes; the world is not told and finds them silent
after ``dead_after`` seconds) instead of the radio failure ``swarmnav run`` simulates.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence, TextIO

from msgs_json.ids import format_ids
from swarmnav.cli_common import StopFlag, check_mission_outputs, progress_printer, scenario_from_args
from swarmnav.launch.discovery import SERVER_ENV, DiscoveryServer
from swarmnav.launch.domains import DomainLease, NoFreeDomain, lease_domain
from swarmnav.launch.rundirs import clean_dead, make_run_dir, make_run_file
from swarmnav.launch.shm import clean_zombies
from swarmnav.launch.options import DOMAIN_ENV, LaunchOptions, RosDiscovery
from swarmnav.launch.workers import (WorkerPool, crash_ids, drop_key_files, make_relays, make_workers, sum_worker_stats,
                                     worker_env)
from world_sim.sim.scenario import Scenario

# The cli's subcommand table takes the arguments from swarmnav.launch.options and run_launch from here.
__all__ = ["launch", "LaunchOptions", "pick_domain_id", "run_launch", "LaunchError", "use_tuned_dds_profile",
           "DDS_PROFILE_ENV"]

#: Fast DDS reads its default XML profiles from this file when a process creates its first participant.
DDS_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"

# Measured here at N = 1000 (2 worker processes, lockstep): with Fast DDS's defaults a burst of 2000
# rx/detect samples overflows the 512 KiB shared-memory segments and the lost samples wait for the
# next heartbeat (3 s) or the world's re-send (2 s): epoch median 1.96 s, p90 3.3 s. A 16 MiB segment
# and a 100 ms heartbeat: median 0.64 s, p90 0.92 s, no re-sends.
_TUNED_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>swarmnav_shm</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>swarmnav_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="swarmnav_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>swarmnav_shm</transport_id>
        <transport_id>swarmnav_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="swarmnav_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""
_profile_path: str | None = None


def use_tuned_dds_profile(env: dict[str, str] | None = None) -> str | None:
    """Point ``env`` (default: this process's environment) at the tuned Fast DDS profile.

    A profile the user set already (``FASTRTPS_DEFAULT_PROFILES_FILE``) is left alone. In this process
    it only takes effect if no DDS participant exists yet. Returns the profile file in use, if any.
    """
    global _profile_path
    import atexit

    target = os.environ if env is None else env
    if target.get(DDS_PROFILE_ENV):
        return target[DDS_PROFILE_ENV]
    if _profile_path is None or not os.path.exists(_profile_path):
        fd, path = make_run_file("fastdds", suffix=".xml")  # named after this process: clean_dead's if killed
        with os.fdopen(fd, "w") as fh:
            fh.write(_TUNED_PROFILE)
        atexit.register(lambda: os.path.exists(path) and os.unlink(path))
        _profile_path = path
    target[DDS_PROFILE_ENV] = _profile_path
    return _profile_path


class LaunchError(RuntimeError):
    """The ROS system could not be brought up (one line)."""


_launches = 0
#: The discovery protocol of this process's launches: Fast DDS fixes it at the process's first participant.
_process_discovery: str | None = None


def pick_domain_id(seed: int, pid: int | None = None, serial: int | None = None) -> int:
    """A ROS domain id in [100, 199] from the seed, the pid and how many launches this process made.

    Away from the default domain 0; the serial number gives consecutive launches of one process (a
    benchmark, a sweep) different domains, so none hears what an earlier one left behind (latched samples
    of a participant not yet gone).
    """
    pid = os.getpid() if pid is None else pid
    serial = _launches if serial is None else serial
    return 100 + (int(seed) * 7919 + int(pid) + 37 * int(serial)) % 100


def _take_domain(seed: int, domain_id: int | None) -> tuple[int, DomainLease | None]:
    """``domain_id``, or one picked and leased for this launch; either way the next launch picks another.

    A picked domain is the first one from :func:`pick_domain_id` on that no other process of the machine
    has leased (:func:`swarmnav.launch.domains.lease_domain`); the caller releases the lease when done.
    """
    global _launches
    _launches += 1
    if domain_id is not None:
        return domain_id, None
    try:
        lease = lease_domain(pick_domain_id(seed, serial=_launches - 1))
    except NoFreeDomain as e:
        raise LaunchError(str(e)) from None
    return lease.id, lease


@dataclass
class _RunFiles:
    """This run's private directory (0700): the workers' reports and key files (0600); the swarm key."""

    path: str
    key: Any  # msgs_json.SwarmKey, or None when unsigned
    key_path: str | None
    key_source: str  # "generated", "file" or "none"

    @classmethod
    def create(cls, options: LaunchOptions) -> _RunFiles:
        # Imported here for start-up speed: the msgs_json package loads the ROS message classes.
        from msgs_json import SwarmKey, generate_key
        from msgs_json.keys import load_swarm_key

        run_dir = make_run_dir("run")
        try:
            if not options.auth:
                return cls(run_dir, None, None, "none")
            if options.key_file is not None:
                return cls(run_dir, load_swarm_key(options.key_file), str(options.key_file), "file")
            # Never written: the workers get topic keys derived from it (make_workers).
            return cls(run_dir, SwarmKey.from_hex(generate_key()), None, "generated")
        except BaseException:
            shutil.rmtree(run_dir, ignore_errors=True)
            raise

    @property
    def navigator_key(self) -> Any:
        """The robot's topic keys (``robot/neighbours``, ``robot/cmd``, ``mission/status``), or None."""
        from msgs_json.keys import keys_for

        return None if self.key is None else keys_for(self.key, "navigator")

    def remove(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)  # the workers' key files with it


def launch(scenario: Scenario, options: LaunchOptions | None = None, *, out: str | None = None,
           trace: str | None = None, figure: str | None = None, bag: str | None = None,
           progress: bool | Callable[[dict], None] = False, stream: TextIO | None = None,
           observers: Sequence[Any] = ()) -> dict[str, Any]:
    """Run one mission as a ROS 2 system and return its results (the content of results.json).

    Parameters
    ----------
    scenario : Scenario
    options : LaunchOptions, optional
        How to run it (lockstep, processes, authentication, faults, DDS, ...); default ``LaunchOptions()``.
    out, trace, figure : str, optional
        results.json, trace.jsonl and mission figure paths.
    bag : str, optional
        A rosbag2 directory to create (:class:`world_sim.record.bag.BagRecorder`); must not exist.
    progress : bool or callable
        True: a live line on ``stream`` (carriage-return updated on a tty, else every 10 epochs); a
        callable gets each epoch's progress dict instead.
    stream : file, optional
        Where progress and worker failures are reported (default stderr).
    observers : sequence
        Given to the world node: ``see(action)`` of every action of the mission core, ``close(results)`` at
        the end (e.g. :class:`world_sim.live.foxglove.FoxgloveView`; closed here if the node never started).
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    options = LaunchOptions() if options is None else options
    if not isinstance(options, LaunchOptions):
        raise ValueError(f"options: expected a LaunchOptions, got {type(options).__name__}")
    # Imported here for start-up speed (the cli imports this module to build its parser).
    from world_sim.sim.setup import setup_mission

    discovery = RosDiscovery.from_env()  # a bad variable is one line now, not a warning in every worker
    global _process_discovery
    if _process_discovery not in (None, options.discovery):
        raise LaunchError(f"discovery: {options.discovery!r} after a {_process_discovery!r} launch in this process: "
                          "Fast DDS reads ROS_DISCOVERY_SERVER once per process; launch it from a new process")
    _process_discovery = options.discovery
    profile = use_tuned_dds_profile() if options.dds_profile == "tuned" else os.environ.get(DDS_PROFILE_ENV)
    stream = sys.stderr if stream is None else stream
    t0 = time.perf_counter()
    # With real crashes the world simulates no failure: it has to find the dead sensors itself.
    setup = setup_mission(scenario, simulate_failures=options.failures != "crash")
    s = setup.scenario
    if bag:
        from world_sim.record import check_new_bag

        check_new_bag(bag)  # before any work: a bag is a new directory
    crashing = crash_ids(s) if options.failures == "crash" else []
    domain, lease = _take_domain(s.seed, options.domain_id)
    try:
        return _launch_in_domain(setup, options, domain, discovery=discovery, profile=profile, stream=stream,
                                 t0=t0, crashing=crashing, out=out, trace=trace, figure=figure, bag=bag,
                                 progress=progress, observers=observers)
    finally:
        if lease is not None:
            lease.release()


def _launch_in_domain(setup: Any, options: LaunchOptions, domain: int, *, discovery: RosDiscovery,
                      profile: str | None, stream: TextIO, t0: float, crashing: list[int], out: str | None,
                      trace: str | None, figure: str | None, bag: str | None, progress: Any,
                      observers: Sequence[Any]) -> dict:
    """:func:`launch` once its domain is chosen (and leased): the nodes, their run and the results."""
    from world_sim.mission.results import write_results
    from world_sim.mission.summary import results_document

    s = setup.scenario
    source = options.resolved_domain_source
    server = DiscoveryServer(options.discovery_server).start() if options.discovery == "server" else None
    if progress:
        # Said up front, so that another shell can watch the running swarm.
        origin = {"option": "from --domain-id", DOMAIN_ENV: f"from {DOMAIN_ENV}",
                  "picked": f"picked: neither --domain-id nor {DOMAIN_ENV} set"}[source]
        stream.write(f"launch: ROS domain {domain} ({origin}), {discovery.describe()}"
                     f"{'' if server is None else f', discovery server {server.address}'}; "
                     f"{_where_sensors(s.n_sensors, options, domain, server)} "
                     f"(watch with: swarmnav inspect --domain {domain})\n")
        stream.flush()
    env = worker_env(domain)
    if server is not None:
        env[SERVER_ENV] = server.address
    try:
        clean_zombies()  # segments of processes killed outright, this launch's or others' (no live one's)
        clean_dead()  # and the folders of launches and workers killed outright
        files = _RunFiles.create(options)
        try:
            workers = [] if options.workers == "remote" else make_workers(
                s, processes=options.processes, domain=domain, run_dir=files.path, key=files.key,
                insiders=set(setup.world.insider_ids.tolist()), crashing=crashing, env=env,
                detect_in_rx=options.detect_in_rx, log_level=console_level())
            relays = make_relays(s.n_sensors, options.relays, domain=domain, env=env,
                                 detect_in_rx=options.detect_in_rx) if options.relays else []
        except BaseException:
            files.remove()  # with the key files written so far
            raise
        pool = WorkerPool(workers, restart=options.restart, max_restarts=options.max_restarts,
                          worker_loss=options.worker_loss, stream=stream)
        show = progress if callable(progress) else progress_printer(stream, 10) if progress else None
        with _environment(SERVER_ENV, None if server is None else server.address):
            node, nav, worker_stats = _run_nodes(setup, options, files, pool, domain=domain, trace=trace,
                                                 show=show, stream=stream, bag=bag, observers=tuple(observers),
                                                 relays=relays)
    finally:
        if server is not None:
            server.stop()

    mission = node.results
    # run_mission counts the links plausible_links drops; here each sensor counted its own. A worker that
    # could not report, or was restarted (its report is of the last start only), leaves the sum unknown;
    # remote workers report on their own hosts (swarmnav worker prints it).
    complete = worker_stats["complete"] and not pool.restarted and options.workers == "local"
    mission = {**mission, "implausible_rejected": worker_stats["implausible_rejected"] if complete else None}
    security = _security(mission.get("security", {}), nav=nav, worker_stats=worker_stats, files=files)
    results = results_document(mission, security=security, launch={
        "processes": len(workers), "domain_id": domain, "domain_source": source, "sensor_hosts": options.workers,
        "discovery": discovery.to_dict(), "discovery_server": None if server is None else server.address,
        "lockstep": bool(options.lockstep), "dds_profile": profile, "detect_in_rx": options.detect_in_rx,
        **({"relays": options.relays} if options.relays else {}),
        "workers": pool.report(), "failures": pool.failed, "worker_loss": options.worker_loss,
        "failure_mode": options.failures, "crashed": format_ids(crashing) if crashing else "",
        "total_s": time.perf_counter() - t0,
        "epoch_s": mission["wall_s"] / mission["epochs"] if mission["epochs"] else None,
    })
    if results["reason"].startswith("discovery timeout"):
        stream.write(f"swarmnav launch: {results['reason']}\n")
    if out:
        write_results(out, results)
    if figure:
        _draw(results, figure, positions=setup.world.positions, beliefs=node.belief)
    return results


def _where_sensors(n: int, options: LaunchOptions, domain: int, server: Any) -> str:
    """The start line's word on the sensors: in P local workers, or the command that starts remote ones."""
    if options.workers == "local":
        return f"{n} sensors in {options.processes} worker processes"
    auth = "--no-auth" if not options.auth else f"--key {options.key_file}"
    ds = "" if server is None else f" --discovery server --discovery-server {server.address}"
    return (f"{n} sensors on remote workers: start them with `swarmnav worker --ids 0-{n - 1} --domain-id {domain} "
            f"{auth}{ds}` and this launch's --scenario/--set")


@contextlib.contextmanager
def _environment(name: str, value: str | None) -> Iterator[None]:
    """``os.environ[name] = value`` meanwhile (None: left as it is), for what rcl reads at ``rclpy.init``."""
    if value is None:
        yield
        return
    before = os.environ.get(name)
    os.environ[name] = value
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = before


#: How long the launcher waits, at the end, for remote workers to leave the graph before it destroys its own
#: participant (they leave when they hear the mission's end).
REMOTE_LEAVE_S = 10.0


def _wait_for_peers_to_leave(own: tuple, *, timeout: float) -> None:
    """Wait until no node but ``own`` is in the graph, or ``timeout`` seconds.

    Destroying a participant while a remote one is leaving can deadlock Fast DDS 2.14: the destruction holds
    the participant's lock while it waits for a discovery callback in progress, and that callback (a remote
    writer removed) waits for the same lock. Remote workers leave when they hear the mission's end, so the
    launcher lets them go first. Local workers are ended by the launcher itself, after its nodes are gone.
    Nothing is spun meanwhile: the mission is over, and its nodes must not take another message (the graph
    is kept by DDS's own threads).
    """
    mine = {n.get_name() for n in own if n is not None}
    probe = next(n for n in own if n is not None)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if not [name for name in probe.get_node_names() if name not in mine]:
            return
        time.sleep(0.1)


def _run_nodes(setup: Any, options: LaunchOptions, files: _RunFiles, pool: WorkerPool, *, domain: int,
               trace: str | None, show: Callable[[dict], None] | None, stream: TextIO,
               bag: str | None = None, observers: tuple = (), relays: Sequence[Any] = ()) -> tuple[Any, Any, dict]:
    """Start the workers and the world and navigator nodes, spin until the mission ends, tear it all down.

    Returns the world node (its ``results`` and ``belief``), the navigator node and the workers' summed
    stats. SIGINT/SIGTERM meanwhile end the mission as "interrupted"; every way out kills the workers,
    removes the run's files and destroys the nodes.
    """
    # rclpy and the nodes are imported here, not at the top, for start-up speed: the cli imports this
    # module to build its parser, and rclpy loads DDS.
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    from robot_navigator.navigator import Navigator, NavigatorConfig
    from robot_navigator.node import RobotNavigatorNode
    from msgs_json.ros import close_ros, spin_until
    from world_sim.mission.core import MissionCore
    from world_sim.mission.results import TraceWriter
    from world_sim.node import WorldSimNode

    s = setup.scenario
    stop = StopFlag()
    stop.install()
    trace_writer = recorder = None
    ctx = Context()
    node = nav = executor = None
    try:
        trace_writer = TraceWriter(trace, s.to_dict()) if trace else None
        if bag:
            from world_sim.record.bag import BagRecorder  # here: rosbags loads only for a bag

            recorder = BagRecorder(bag, s)
        pool.start()
        for relay in relays:
            relay.start()
        rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
        core = MissionCore.from_setup(setup, count_implausible=False)
        node = WorldSimNode(core=core, lockstep=options.lockstep, trace=trace_writer, progress=show, context=ctx,
                            observers=observers + ((recorder,) if recorder is not None else ()),
                            epoch_rate_hz=options.epoch_rate_hz,
                            discovery_timeout=options.discovery_timeout_for(s.n_sensors),
                            missing_tx=options.missing_tx, dead_after=options.dead_after_parameter, key=files.key,
                            detect_in_rx=options.detect_in_rx, relays=options.relays)
        nav = RobotNavigatorNode(navigator=Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed),
                                 seed=s.seed, context=ctx, key=files.navigator_key)

        def watch() -> None:
            if stop():
                node.interrupt("interrupted")
                return
            if options.restart == "never" and node.phase != "discovery":
                drop_key_files(pool.workers)
            pool.supervise(node)
            for relay in relays:  # the world's own radio: without it the mission cannot go on
                code = relay.proc.poll()
                if code is not None and node.results is None:
                    pool.failed.append(f"{relay.label} exited with code {code}")
                    stream.write(pool.failed[-1] + "\n")
                    node.interrupt("radio relay failed")

        node.create_timer(0.1, watch)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        executor.add_node(nav)
        spin_until(executor, context=ctx, future=node.done)
    finally:
        if node is not None and node.results is None:
            node.interrupt("interrupted" if stop() else "launcher error")
        if node is None:  # else the node closed them when its mission ended
            for observer in observers:
                observer.close(None)
        # Destroyed explicitly: a node left to the garbage collector keeps its DDS participant, and with it
        # its latched (transient-local) cmd and neighbours, alive for whoever joins the domain next. Before
        # the workers go: each endpoint destroyed is announced to every participant, and Fast DDS waits on
        # the shared-memory port of one that is gone.
        if options.workers == "remote" and executor is not None and node is not None:
            _wait_for_peers_to_leave((node, nav), timeout=REMOTE_LEAVE_S)
        close_ros(executor, [n for n in (nav, node) if n is not None], ctx)
        pool.kill()
        for relay in relays:
            relay.kill()
        worker_stats = sum_worker_stats([w.stats_file for w in pool.workers])
        files.remove()
        if trace_writer is not None:
            trace_writer.close()
        if recorder is not None:  # with the end of the mission, however it ended; else what was recorded
            recorder.close(node.results if node is not None else None)
        stop.restore()
        if show is not None and stream.isatty():
            stream.write("\n")
    return node, nav, worker_stats


def _security(world: dict[str, Any], *, nav: Any, worker_stats: dict[str, Any], files: _RunFiles) -> dict[str, Any]:
    """results.json's ``security``: the world node's block (``world``), the navigator's, the sensors', their sum."""
    from msgs_json.wire import add_counters  # start-up speed: the wire pulls in the msgs_json package

    sec = dict(world)
    sec["navigator"] = nav.wire.report() if nav is not None else None
    sec["sensors"] = worker_stats
    sec["total"] = add_counters(*(b for b in (sec.get("world"), sec["navigator"], worker_stats) if b))
    sec["auth"] = files.key is not None
    sec["key"] = {"source": files.key_source, "fingerprint": None if files.key is None else files.key.fingerprint}
    return sec


def _draw(results: dict[str, Any], figure: str, *, positions: Any, beliefs: Any) -> None:
    try:
        # Imported here for start-up speed (matplotlib).
        from world_sim.record.figure import mission_figure
    except ImportError:  # pragma: no cover - figures is part of the package
        return
    mission_figure(results, figure, final_positions=positions, final_beliefs=beliefs)


# ----------------------------------------------------------------------
def _rejected(counters: dict[str, int]) -> int:
    return int(sum(v for k, v in counters.items() if k.startswith("rejected_")))


#: rcl's console lines with a readable local time instead of seconds since 1970 (a user's own setting wins).
LOG_FORMAT = "[{severity}] [{date_time_with_ms}] [{name}]: {message}"


def console_level() -> str:
    """This process's rcl console level (its default logger's), which its workers are started with."""
    import rclpy.logging

    level = rclpy.logging.LoggingSeverity(rclpy.logging.get_logger_effective_level(""))
    return {rclpy.logging.LoggingSeverity.UNSET: "info"}.get(level, level.name.lower())


def quiet_ros_logs(quiet: bool) -> None:
    """Readable rcl log lines here and in the workers started from here; with ``quiet`` warnings and errors
    only, here (the world and the navigator) and in the workers (:func:`console_level`)."""
    os.environ.setdefault("RCUTILS_CONSOLE_OUTPUT_FORMAT", LOG_FORMAT)
    if quiet:
        import rclpy.logging

        rclpy.logging.set_logger_level("", rclpy.logging.LoggingSeverity.WARN)  # "": the default level


def run_launch(args: argparse.Namespace) -> int:
    """``swarmnav launch``; exit status 0, 1 (worker or radio relay failed / discovery timeout) or 130 (interrupted)."""
    scenario = scenario_from_args(args)
    options = LaunchOptions.from_args(args)
    check_mission_outputs(args)
    quiet_ros_logs(args.quiet)
    observers = []
    if args.foxglove is not None:
        from world_sim.live.foxglove import open_view  # start-up speed: only when asked for

        # Paced by the world's own epoch clock (--epoch-rate), or as fast as the sensors answer (--lockstep).
        observers.append(open_view(args.foxglove, scenario))
    try:
        results = launch(scenario, options, out=args.out, trace=args.trace, figure=args.figure, bag=args.bag,
                         progress=not args.quiet, observers=observers)
    finally:
        for view in observers:
            view.close(None)  # a no-op once the mission closed it
    ratio = results.get("path_ratio")
    epoch_s = results["launch"]["epoch_s"]
    print(f"success={results['success']} reason={results['reason']} epochs={results['epochs']} "
          f"waypoints={len(results['waypoints'])} path_ratio={'n/a' if ratio is None else f'{ratio:.3f}'} "
          f"final_distance={results['final_distance']:.1f} wall_s={results['wall_s']:.2f} "
          f"epoch_ms={'n/a' if epoch_s is None else f'{1000 * epoch_s:.1f}'} "
          f"processes={results['launch']['processes']} domain={results['launch']['domain_id']} "
          f"auth={'on' if results['security']['auth'] else 'off'} "
          f"rejected={_rejected(results['security']['total'])} dead={results['transport']['dead_total']}")
    if results["reason"] == "interrupted":
        return 130
    if results["reason"] in ("worker failed", "radio relay failed") or results["reason"].startswith("discovery timeout"):
        return 1
    return 0
