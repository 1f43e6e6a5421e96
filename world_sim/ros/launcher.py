"""``swarmnav launch``: the mission as a ROS 2 system.

The main process hosts the world_sim and robot_navigator nodes (one rclpy Context, one EventsExecutor);
``processes`` worker subprocesses (``python -m sensor_agent.host``) each host a contiguous share of the
sensor_agent nodes in one Context of their own. Everything talks over DDS in a ROS domain of its own
(picked from the seed and the pid unless given), so parallel launches do not hear each other.

Workers die with the launcher: they ask the kernel for SIGTERM on their parent's death, run in their own
process group, and the launcher kills those groups on every way out (normal end, exception, Ctrl-C,
SIGTERM). A worker that exits during the mission ends it (``reason: "worker failed"``) unless
``restart="on-failure"``, which starts it again: its sensors resume from belief 0, and in lockstep the
world re-sends the open epoch to them, so the mission goes on.

SIGINT/SIGTERM end the mission with ``success: false, reason: "interrupted"``; results.json is still
written (atomically) and the trace holds whole lines only.

Authentication is on by default: every run generates a fresh swarm key into a private temporary file
(0600 in a 0700 directory, removed at the end) unless ``key_file`` names one; the in-process nodes get the
key itself, the workers the file (``--key-file``). ``auth=False`` runs unsigned. results.json gets a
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
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, TextIO

import numpy as np

from world_sim.sim.scenario import Scenario

__all__ = ["launch", "pick_domain_id", "split_ids", "add_launch_arguments", "run_launch", "LaunchError",
           "use_tuned_dds_profile", "DDS_PROFILE_ENV", "crash_ids"]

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
    import tempfile

    target = os.environ if env is None else env
    if target.get(DDS_PROFILE_ENV):
        return target[DDS_PROFILE_ENV]
    if _profile_path is None or not os.path.exists(_profile_path):
        fd, path = tempfile.mkstemp(prefix="swarmnav-fastdds-", suffix=".xml")
        with os.fdopen(fd, "w") as fh:
            fh.write(_TUNED_PROFILE)
        atexit.register(lambda: os.path.exists(path) and os.unlink(path))
        _profile_path = path
    target[DDS_PROFILE_ENV] = _profile_path
    return _profile_path


class LaunchError(RuntimeError):
    """The ROS system could not be brought up (one line)."""


_launches = 0


def pick_domain_id(seed: int, pid: int | None = None, serial: int | None = None) -> int:
    """A ROS domain id in [100, 199] from the seed, the pid and how many launches this process made.

    Away from the default domain 0; the serial number gives consecutive launches of one process (a
    benchmark, a sweep) different domains, so none hears what an earlier one left behind (latched samples
    of a participant not yet gone).
    """
    pid = os.getpid() if pid is None else pid
    serial = _launches if serial is None else serial
    return 100 + (int(seed) * 7919 + int(pid) + 37 * int(serial)) % 100


def split_ids(n: int, processes: int) -> list[list[int]]:
    """Sensor ids 0..n-1 in ``processes`` contiguous, nearly equal shares (no empty share)."""
    if n < 1:
        raise ValueError(f"n: must be >= 1, got {n}")
    if processes < 1:
        raise ValueError(f"processes: must be >= 1, got {processes}")
    return [part.tolist() for part in np.array_split(np.arange(n), min(processes, n))]


class _Worker:
    """One sensor host subprocess."""

    def __init__(self, index: int, ids: list[int], argv: list[str], env: dict[str, str]) -> None:
        self.index, self.ids, self.argv, self.env = index, ids, argv, env
        self.proc: subprocess.Popen | None = None
        self.restarts = 0
        self.exits: list[int] = []

    @property
    def label(self) -> str:
        from sensor_agent.host import format_ids

        return f"worker {self.index} (sensors {format_ids(self.ids).replace(',', ', ')})"

    def start(self) -> None:
        # Own session: a Ctrl-C at the terminal reaches the launcher only, which then ends the workers.
        self.proc = subprocess.Popen(self.argv, env=self.env, stdin=subprocess.DEVNULL, start_new_session=True)

    def kill(self, grace: float = 3.0) -> None:
        proc = self.proc
        if proc is None or proc.poll() is not None:
            return
        for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 5.0)):
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                proc.wait(timeout=wait)
                return
            except subprocess.TimeoutExpired:
                continue


def _progress_printer(stream: TextIO, every: int = 10) -> Callable[[dict], None]:
    from world_sim.cli import progress_printer

    return progress_printer(stream, every)


def crash_ids(scenario: Scenario) -> list[int]:
    """The sensors that crash with ``failures="crash"``: round(f N) of them, seeded by the scenario's seed."""
    count = int(round(scenario.failure_fraction * scenario.n_sensors))
    if not count:
        return []
    rng = np.random.default_rng(np.random.SeedSequence([int(scenario.seed), 0xC7A54]))
    return sorted(int(i) for i in rng.choice(scenario.n_sensors, size=count, replace=False))


def _sum_worker_stats(paths: list[str]) -> dict[str, Any]:
    from collections import Counter

    from msgs_json.wire import COUNTER_KEYS

    reports = []
    for path in paths:
        try:
            with open(path) as fh:
                reports.append(json.load(fh))
        except (OSError, ValueError):
            continue  # a worker killed outright reports nothing
    reasons: Counter[str] = Counter()
    for r in reports:
        reasons.update(r.get("reasons", {}))
    out: dict[str, Any] = {k: int(sum(int(r.get(k, 0)) for r in reports)) for k in COUNTER_KEYS}
    out["reasons"] = dict(sorted(reasons.items()))
    for k in ("warnings", "warnings_suppressed", "stale", "duplicates", "fast_path", "strict_path",
              "implausible_rejected"):
        out[k] = int(sum(int(r.get(k, 0)) for r in reports))
    out["reported_by"] = f"{len(reports)} of {len(paths)} workers"
    out["complete"] = len(reports) == len(paths)
    return out


def launch(scenario: Scenario, *, lockstep: bool = True, processes: int = 2, out: str | None = None,
           trace: str | None = None, figure: str | None = None, domain_id: int | None = None,
           epoch_rate_hz: float = 10.0, discovery_timeout: float | None = None, restart: str = "never",
           max_restarts: int = 3, missing_tx: str = "drop", progress: bool | Callable[[dict], None] = False,
           dds_profile: str = "tuned", stream: TextIO | None = None, auth: bool = True,
           key_file: str | None = None, worker_loss: str = "fail", failures: str = "radio",
           dead_after: float = 10.0) -> dict[str, Any]:
    """Run one mission as a ROS 2 system and return its results (the content of results.json).

    Parameters
    ----------
    scenario : Scenario
    lockstep : bool
        Close each epoch when every sensor answered (reproduces ``swarmnav run`` bit for bit) rather
        than at ``epoch_rate_hz``.
    processes : int
        Worker processes hosting the sensors (>= 1).
    out, trace, figure : str, optional
        results.json, trace.jsonl and mission figure paths.
    domain_id : int, optional
        ROS domain; default :func:`pick_domain_id`.
    epoch_rate_hz : float
        Epochs per second without lockstep.
    discovery_timeout : float, optional
        Seconds to wait for every sensor's epoch-0 tx (0: forever); default max(60, N / 10) (N = 1000
        takes 35-40 s here).
    restart : {"never", "on-failure"}
        What to do when a worker exits during the mission.
    max_restarts : int
        Restarts allowed per worker with ``restart="on-failure"``.
    missing_tx : {"drop", "last"}
        Without lockstep, what the world sends for a sensor whose tx missed its epoch.
    dds_profile : {"tuned", "default"}
        "tuned": larger shared-memory segments and a faster heartbeat for Fast DDS (see
        :func:`use_tuned_dds_profile`), unless ``FASTRTPS_DEFAULT_PROFILES_FILE`` is set already.
    progress : bool or callable
        True: a live line on ``stream`` (carriage-return updated on a tty, else every 10 epochs).
    stream : file, optional
        Where progress and worker failures are reported (default stderr).
    auth : bool
        Sign and verify every message (default). False: unsigned.
    key_file : str, optional
        The swarm key to use; default a fresh one per run in a temporary file removed at the end.
    worker_loss : {"fail", "continue"}
        A worker that exits for good (not restarted) ends the mission, or its sensors are marked dead.
    failures : {"radio", "crash"}
        How ``failure_fraction`` fails sensors: simulated by the world's radio (as ``swarmnav run``), or
        for real (:func:`crash_ids` go silent at ``failure_epoch`` and their nodes are destroyed).
    dead_after : float
        Seconds a sensor may keep the world waiting before it is marked dead (0 = never).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    import sensor_agent
    from robot_navigator.navigator import Navigator, NavigatorConfig
    from robot_navigator.node import RobotNavigatorNode
    from sensor_agent.host import format_ids
    from msgs_json.ros import spin_until
    from world_sim.sim.setup import setup_mission
    from world_sim.node import WorldSimNode
    from world_sim.mission.results import TraceWriter, write_results

    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    if not isinstance(processes, int) or processes < 1:
        raise ValueError(f"processes: must be an integer >= 1, got {processes!r}")
    if restart not in ("never", "on-failure"):
        raise ValueError(f"restart: must be 'never' or 'on-failure', got {restart!r}")
    if domain_id is not None and not (isinstance(domain_id, int) and 0 <= domain_id <= 232):
        raise ValueError(f"domain_id: must be an integer in [0, 232], got {domain_id!r}")
    if dds_profile not in ("tuned", "default"):
        raise ValueError(f"dds_profile: must be 'tuned' or 'default', got {dds_profile!r}")
    if worker_loss not in ("fail", "continue"):
        raise ValueError(f"worker_loss: must be 'fail' or 'continue', got {worker_loss!r}")
    if failures not in ("radio", "crash"):
        raise ValueError(f"failures: must be 'radio' or 'crash', got {failures!r}")
    if key_file is not None and not auth:
        raise ValueError("key_file: given with auth=False")
    profile = use_tuned_dds_profile() if dds_profile == "tuned" else os.environ.get(DDS_PROFILE_ENV)
    stream = sys.stderr if stream is None else stream
    if discovery_timeout is None:
        discovery_timeout = max(60.0, 0.1 * scenario.n_sensors)
    t0 = time.perf_counter()
    # With real crashes the world simulates no failure: it has to find the dead sensors itself.
    setup = setup_mission(scenario, simulate_failures=failures != "crash")
    s, streams, world, d_bar_stats = setup.scenario, setup.streams, setup.world, setup.d_bar_stats
    crashing = crash_ids(s) if failures == "crash" else []
    global _launches
    domain = pick_domain_id(s.seed) if domain_id is None else domain_id
    _launches += 1
    if progress:
        # Said up front, so that another shell can watch the running swarm.
        stream.write(f"launch: ROS domain {domain}, {s.n_sensors} sensors in {processes} worker processes "
                     f"(watch with: swarmnav inspect --domain {domain})\n")
        stream.flush()
    from msgs_json import load_key, write_key

    # Private to this run: the swarm key (unless given), and the workers' reports.
    run_dir = tempfile.mkdtemp(prefix="swarmnav-run-")
    try:
        if not auth:
            key, key_path, key_source = None, None, "none"
        elif key_file is not None:
            key, key_path, key_source = load_key(key_file), str(key_file), "file"
        else:
            key_path = os.path.join(run_dir, "swarm.key")
            key, key_source = write_key(key_path), "generated"
    except BaseException:
        shutil.rmtree(run_dir, ignore_errors=True)
        raise

    # Workers import the same code as this process (a working tree may shadow an installed copy).
    code_root = str(Path(sensor_agent.__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = code_root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["ROS_DOMAIN_ID"] = str(domain)
    env.pop("SWARMNAV_KEY", None)  # the workers get the key of this run explicitly
    scenario_json = json.dumps(s.to_dict(), separators=(",", ":"))
    liars = set(world.insider_ids.tolist())
    crash_set = set(crashing)
    workers = []
    stats_files = []
    for w, ids in enumerate(split_ids(s.n_sensors, processes)):
        stats_files.append(os.path.join(run_dir, f"worker-{w}.json"))
        argv = [sys.executable, "-m", "sensor_agent.host", "--ids", format_ids(ids), "--scenario-json",
                scenario_json, "--domain-id", str(domain), "--parent-pid", str(os.getpid()),
                "--stats-file", stats_files[-1]]
        argv += ["--key-file", key_path] if key is not None else ["--no-auth"]
        mine = [i for i in ids if i in liars]
        if mine:
            argv += ["--insiders", format_ids(mine)]
        mine = [i for i in ids if i in crash_set]
        if mine:
            argv += ["--crash", format_ids(mine), "--crash-epoch", str(s.failure_epoch)]
        workers.append(_Worker(w, ids, argv, env))

    signalled: list[int] = []

    def on_signal(signum: int, frame: Any) -> None:  # noqa: ARG001
        signalled.append(signum)

    old_handlers = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    trace_writer = None
    ctx = Context()
    show = progress if callable(progress) else _progress_printer(stream) if progress else None
    failed: list[str] = []
    node = nav = None
    worker_stats: dict[str, Any] = {}
    try:
        trace_writer = TraceWriter(trace, s.to_dict()) if trace else None
        for w in workers:
            w.start()
        rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
        node = WorldSimNode(scenario=s, world=world, streams=streams, lockstep=lockstep, trace=trace_writer,
                            d_bar_stats=d_bar_stats, progress=show, context=ctx, epoch_rate_hz=epoch_rate_hz,
                            discovery_timeout=discovery_timeout, missing_tx=missing_tx, dead_after=dead_after,
                            key=key)
        nav = RobotNavigatorNode(navigator=Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed),
                                 seed=s.seed, context=ctx, key=key)

        def watch() -> None:
            if signalled:
                node.interrupt("interrupted")
                return
            if key_source == "generated" and restart == "never" and node.phase != "discovery" \
                    and os.path.exists(key_path):
                # Every worker has read it and none will start again: a SIGKILLed launcher leaves no key.
                os.unlink(key_path)
            for w in workers:
                code = w.proc.poll() if w.proc is not None else None
                if code is None or node.results is not None:
                    continue
                w.exits.append(code)
                line = f"{w.label} exited with code {code}"
                if restart == "on-failure" and w.restarts < max_restarts:
                    w.restarts += 1
                    stream.write(("\n" if stream.isatty() else "") + f"{line}; restarting it "
                                 f"({w.restarts}/{max_restarts}), its sensors resume from belief 0\n")
                    stream.flush()
                    w.start()
                    continue
                failed.append(line)
                if worker_loss == "continue":
                    w.proc = None  # gone for good; its sensors are dead
                    stream.write(("\n" if stream.isatty() else "") + f"{line}; the mission goes on without "
                                 "its sensors\n")
                    stream.flush()
                    node.mark_dead(w.ids, f"{w.label} exited with code {code}")
                    continue
                stream.write(("\n" if stream.isatty() else "") + line + "\n")
                stream.flush()
                node.interrupt("worker failed")
                return

        node.create_timer(0.1, watch)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        executor.add_node(nav)
        spin_until(executor, context=ctx, future=node.done)
    finally:
        if node is not None and node.results is None:
            node.interrupt("interrupted" if signalled else "launcher error")
        for w in workers:
            w.kill()
        worker_stats = _sum_worker_stats(stats_files)
        shutil.rmtree(run_dir, ignore_errors=True)  # the key file with it
        # Destroyed explicitly: a node left to the garbage collector keeps its DDS participant, and with it
        # its latched (transient-local) cmd and neighbours, alive for whoever joins the domain next.
        for n in (nav, node):
            if n is not None:
                try:
                    n.destroy_node()
                except Exception:  # noqa: BLE001 - already gone with a failed start-up
                    pass
        if ctx.ok():
            rclpy.shutdown(context=ctx)
        if trace_writer is not None:
            trace_writer.close()
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)
        if show is not None and stream.isatty():
            stream.write("\n")

    from msgs_json.wire import add_counters

    results = node.results
    # run_mission counts the links plausible_links drops; here each sensor counted its own. A worker that
    # could not report, or was restarted (its report is of the last start only), leaves the sum unknown.
    complete = worker_stats["complete"] and not any(w.restarts for w in workers)
    results["implausible_rejected"] = worker_stats["implausible_rejected"] if complete else None
    sec = results.setdefault("security", {})
    sec["navigator"] = nav.wire.report() if nav is not None else None
    sec["sensors"] = worker_stats
    sec["total"] = add_counters(*(b for b in (sec.get("world"), sec["navigator"], worker_stats) if b))
    sec["auth"] = key is not None
    sec["key"] = {"source": key_source, "fingerprint": None if key is None else key.fingerprint}
    results["launch"] = {
        "processes": len(workers), "domain_id": domain, "lockstep": bool(lockstep), "dds_profile": profile,
        "workers": [{"sensors": format_ids(w.ids), "exit_codes": w.exits, "restarts": w.restarts}
                    for w in workers],
        "failures": failed, "worker_loss": worker_loss, "failure_mode": failures,
        "crashed": format_ids(crashing) if crashing else "", "total_s": time.perf_counter() - t0,
        "epoch_s": results["wall_s"] / results["epochs"] if results["epochs"] else None,
    }
    if results["reason"].startswith("discovery timeout"):
        stream.write(f"swarmnav launch: {results['reason']}\n")
    if out:
        write_results(out, results)
    if figure:
        try:
            from world_sim.tools.drawing import mission_figure
        except ImportError:  # pragma: no cover - figures is part of the package
            mission_figure = None
        if mission_figure is not None:
            mission_figure(results, figure, final_positions=world.positions, final_beliefs=node.belief)
    return results


# ----------------------------------------------------------------------
def add_launch_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``swarmnav launch`` (besides --scenario/--set/--seed, added by the cli)."""
    from world_sim.cli import add_scenario_arguments

    add_scenario_arguments(p)
    p.add_argument("--lockstep", action=argparse.BooleanOptionalAction, default=False,
                   help="close each epoch when every sensor answered: reproduces `swarmnav run` exactly "
                        "(default: wall-clock epochs at --epoch-rate)")
    p.add_argument("--epoch-rate", type=float, default=10.0, metavar="HZ",
                   help="epochs per second without --lockstep (default 10)")
    p.add_argument("--processes", type=int, default=2, metavar="P",
                   help="worker processes hosting the sensors (default 2)")
    p.add_argument("--domain-id", type=int, default=None, metavar="D",
                   help="ROS domain (default: picked in 100-199 from the seed and the pid)")
    p.add_argument("--discovery-timeout", type=float, default=None, metavar="S",
                   help="seconds to wait for every sensor to appear (default max(60, N/10), 0 = forever)")
    p.add_argument("--restart", choices=("never", "on-failure"), default="never",
                   help="restart a worker that dies (its sensors resume from belief 0)")
    p.add_argument("--missing-tx", choices=("drop", "last"), default="drop",
                   help="without --lockstep, a tx that missed its epoch: drop the sender from the next rx, "
                        "or send its last belief")
    p.add_argument("--dds-profile", choices=("tuned", "default"), default="tuned",
                   help="Fast DDS settings: tuned (big shared-memory segments, 100 ms heartbeat; default) or "
                        "the library defaults; $FASTRTPS_DEFAULT_PROFILES_FILE wins over both")
    p.add_argument("--key", metavar="FILE", default=None,
                   help="swarm key file (`swarmnav keygen`); default: a fresh key for this run, removed at the end")
    p.add_argument("--no-auth", action="store_true", help="unsigned messages (no HMAC)")
    p.add_argument("--worker-loss", choices=("fail", "continue"), default="fail",
                   help="a worker that exits for good (not restarted): end the mission (default), or go on "
                        "with its sensors marked dead")
    p.add_argument("--failures", choices=("radio", "crash"), default="radio",
                   help="failure_fraction as the radio failure of `swarmnav run` (default), or real crashes: "
                        "those sensors' nodes are destroyed at failure_epoch and the world must notice")
    p.add_argument("--dead-after", type=float, default=10.0, metavar="S",
                   help="seconds a sensor may keep the world waiting before it is marked dead (default 10, "
                        "0 = never)")
    p.add_argument("--out", metavar="results.json", help="write the results here (atomically)")
    p.add_argument("--trace", metavar="trace.jsonl", help="write the per-epoch trace here")
    p.add_argument("--figure", metavar="mission.png", help="draw the mission")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def _rejected(counters: dict[str, int]) -> int:
    return int(sum(v for k, v in counters.items() if k.startswith("rejected_")))


def run_launch(args: argparse.Namespace) -> int:
    """``swarmnav launch``; exit status 0, 1 (worker failed / discovery timeout) or 130 (interrupted)."""
    from world_sim.cli import CliError, scenario_from_args

    scenario = scenario_from_args(args)
    if args.processes < 1:
        raise CliError(f"--processes: must be >= 1, got {args.processes}")
    if not args.epoch_rate > 0:
        raise CliError(f"--epoch-rate: must be > 0, got {args.epoch_rate}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise CliError(f"--domain-id: must be in [0, 232], got {args.domain_id}")
    if args.key and args.no_auth:
        raise CliError("--key: cannot be combined with --no-auth")
    if not args.dead_after >= 0:
        raise CliError(f"--dead-after: must be >= 0, got {args.dead_after}")
    if args.key:
        from msgs_json import AuthError, load_key

        try:
            load_key(args.key)  # a bad key is a one-line error here, not a traceback from a worker
        except AuthError as exc:
            raise CliError(str(exc)) from None
    results = launch(scenario, lockstep=args.lockstep, processes=args.processes, out=args.out,
                     trace=args.trace, figure=args.figure, domain_id=args.domain_id,
                     epoch_rate_hz=args.epoch_rate, discovery_timeout=args.discovery_timeout,
                     restart=args.restart, missing_tx=args.missing_tx, progress=not args.quiet,
                     dds_profile=args.dds_profile, auth=not args.no_auth, key_file=args.key,
                     worker_loss=args.worker_loss, failures=args.failures, dead_after=args.dead_after)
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
    if results["reason"] == "worker failed" or results["reason"].startswith("discovery timeout"):
        return 1
    return 0
