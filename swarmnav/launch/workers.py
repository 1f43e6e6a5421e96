"""The sensor hosts of ``swarmnav launch``: worker subprocesses, and what to do when one exits.

Each worker is ``python -m sensor_agent.host`` hosting a contiguous share of the sensor_agent nodes. It runs
in a session (and process group) of its own, so a Ctrl-C at the terminal reaches the launcher only, which
then ends the workers; it asks the kernel for SIGTERM on its parent's death, so a killed launcher leaves no
worker behind. :class:`WorkerPool` starts, watches, restarts and kills them; at its exit each worker writes
what its sensors accepted and rejected to a stats file, which :func:`sum_worker_stats` adds up.

Least privilege: a worker never sees the swarm key. Its key file (0600, in the run's private directory)
holds the topic keys of the sensors it hosts only (:func:`msgs_json.keys.keys_for` ``"sensor:<ids>"``: their
tx to sign, their rx and detect to verify), so a captured worker can sign as its own sensors and nobody else.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections import Counter
from pathlib import Path
from typing import Any, Mapping, Sequence, TextIO

import numpy as np

import sensor_agent
from msgs_json.batch import relay_shares
from msgs_json.ids import format_ids
from world_sim.sim.scenario import Scenario

__all__ = ["Worker", "WorkerPool", "split_ids", "crash_ids", "worker_env", "make_workers", "make_relays",
           "sum_worker_stats", "drop_key_files"]


def split_ids(n: int, processes: int) -> list[list[int]]:
    """Sensor ids 0..n-1 in ``processes`` contiguous, nearly equal shares (no empty share)."""
    if n < 1:
        raise ValueError(f"n: must be >= 1, got {n}")
    if processes < 1:
        raise ValueError(f"processes: must be >= 1, got {processes}")
    return relay_shares(int(n), int(processes))  # the world's relays share the sensors the same way


def crash_ids(scenario: Scenario) -> list[int]:
    """The sensors that crash with ``failures="crash"``: round(f N) of them, seeded by the scenario's seed."""
    count = int(round(scenario.failure_fraction * scenario.n_sensors))
    if not count:
        return []
    rng = np.random.default_rng(np.random.SeedSequence([int(scenario.seed), 0xC7A54]))
    return sorted(int(i) for i in rng.choice(scenario.n_sensors, size=count, replace=False))


class Worker:
    """One sensor host subprocess: its sensors, its command line, its exits and restarts."""

    def __init__(self, *, index: int, ids: list[int], argv: list[str], env: dict[str, str],
                 stats_file: str, relay: bool = False) -> None:
        self.index, self.ids, self.argv, self.env, self.stats_file = index, ids, argv, env, stats_file
        #: The worker's topic-key file (None: unsigned); the launcher deletes it once no start will need it.
        self.key_file: str | None = None
        self.proc: subprocess.Popen | None = None
        self.restarts = 0
        self.exits: list[int] = []
        #: A radio relay of the world (:mod:`world_sim.relay`), not a sensor host.
        self.relay = relay

    @property
    def label(self) -> str:
        what = "radio relay" if self.relay else "worker"
        return f"{what} {self.index} (sensors {format_ids(self.ids).replace(',', ', ')})"

    def start(self) -> None:
        # Own session: a Ctrl-C at the terminal reaches the launcher only, which then ends the workers.
        self.proc = subprocess.Popen(self.argv, env=self.env, stdin=subprocess.DEVNULL, start_new_session=True)

    def kill(self, grace: float = 3.0) -> None:
        """SIGTERM to its process group, SIGKILL after ``grace`` seconds."""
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


def worker_env(domain: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of the workers: ``base`` (default: this process's) on ``domain``, importing this code.

    Everything else of ``base`` passes through unchanged, the user's ROS discovery variables
    (``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``, ``ROS_LOCALHOST_ONLY``) and the DDS profile
    among them: rcl reads them in each worker as it does in the launcher.
    """
    # A working tree may shadow an installed copy: the workers import the same one as this process.
    code_root = str(Path(sensor_agent.__file__).resolve().parents[1])
    env = dict(os.environ if base is None else base)
    env["PYTHONPATH"] = code_root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["ROS_DOMAIN_ID"] = str(domain)
    env.pop("SWARMNAV_KEY", None)  # the workers get the key of this run explicitly
    return env


def make_workers(scenario: Scenario, *, processes: int, domain: int, run_dir: str, key: Any,
                 insiders: set[int], crashing: list[int], env: dict[str, str],
                 ids: Sequence[int] | None = None, detect_in_rx: bool = False,
                 log_level: str | None = None) -> list[Worker]:
    """The workers (not started) hosting ``scenario``'s sensors (or only ``ids``) in ``processes`` shares.

    ``key`` is the swarm key (a :class:`msgs_json.SwarmKey`), or the topic keys of at least these sensors
    (a ``swarmnav worker`` holds only those; None: unsigned): each worker gets a key file in ``run_dir``
    with its own sensors' topic keys only. Each worker's stats file goes into ``run_dir``;
    ``insiders`` lie, ``crashing`` crash at the scenario's ``failure_epoch``; with ``detect_in_rx`` the
    sensors make no detect reader (the world sends each detection inside the rx); ``log_level`` is the
    workers' rcl console level (one of :data:`sensor_agent.host.LOG_LEVELS`; None: rcl's default, info).
    """
    scenario_json = json.dumps(scenario.to_dict(), separators=(",", ":"))
    crash_set = set(crashing)
    hosted = np.arange(scenario.n_sensors) if ids is None else np.asarray(sorted(int(i) for i in ids))
    workers = []
    for w, share in enumerate(split_ids(hosted.size, processes)):
        ids = hosted[share].tolist()
        stats_file = os.path.join(run_dir, f"worker-{w}.json")
        argv = [sys.executable, "-m", "sensor_agent.host", "--ids", format_ids(ids), "--scenario-json",
                scenario_json, "--domain-id", str(domain), "--parent-pid", str(os.getpid()),
                "--stats-file", stats_file]
        key_file = None if key is None else _write_worker_keys(key, ids, os.path.join(run_dir, f"worker-{w}.key"))
        argv += ["--key-file", key_file] if key_file is not None else ["--no-auth"]
        mine = [i for i in ids if i in insiders]
        if mine:
            argv += ["--insiders", format_ids(mine)]
        mine = [i for i in ids if i in crash_set]
        if mine:
            argv += ["--crash", format_ids(mine), "--crash-epoch", str(scenario.failure_epoch)]
        if detect_in_rx:
            argv.append("--detect-in-rx")
        if log_level is not None:
            argv += ["--log-level", log_level]
        workers.append(Worker(index=w, ids=ids, argv=argv, env=env, stats_file=stats_file))
        workers[-1].key_file = key_file
    return workers


def make_relays(n: int, relays: int, *, domain: int, env: dict[str, str], detect_in_rx: bool) -> list[Worker]:
    """The world's radio relays (not started): ``python -m world_sim.relay`` for each share of ``n`` sensors.

    A relay holds no key: it forwards the signed messages as they are.
    """
    out = []
    for k, ids in enumerate(relay_shares(n, relays)):
        argv = [sys.executable, "-m", "world_sim.relay", "--sensors", str(n), "--relays", str(relays),
                "--shard", str(k), "--domain-id", str(domain), "--parent-pid", str(os.getpid()),
                "--detect-in-rx", "on" if detect_in_rx else "off"]
        out.append(Worker(index=k, ids=ids, argv=argv, env=env, stats_file="", relay=True))
    return out


def _write_worker_keys(key: Any, ids: list[int], path: str) -> str:
    # Imported here for start-up speed: the msgs_json package loads the ROS message classes.
    from msgs_json.keys import keys_for, write_topic_keys

    write_topic_keys(path, keys_for(key, f"sensor:{format_ids(ids)}"))
    return path


def drop_key_files(workers: list[Worker]) -> None:
    """Delete the workers' key files: each has read its own and none will start again."""
    for w in workers:
        if w.key_file is not None and os.path.exists(w.key_file):
            os.unlink(w.key_file)  # a SIGKILLed launcher then leaves no key behind


class WorkerPool:
    """The workers of one launch and the rule for one that exits.

    ``restart="on-failure"`` starts it again (up to ``max_restarts`` times); otherwise it is gone for good
    and ``worker_loss`` decides: "fail" ends the mission, "continue" has its sensors marked dead. Each exit
    is reported on ``stream``.
    """

    def __init__(self, workers: list[Worker], *, restart: str, max_restarts: int, worker_loss: str,
                 stream: TextIO) -> None:
        self.workers = workers
        self.restart, self.max_restarts, self.worker_loss, self.stream = restart, max_restarts, worker_loss, stream
        #: One line per worker gone for good ("worker 1 (sensors 10-19) exited with code -9").
        self.failed: list[str] = []

    @property
    def restarted(self) -> bool:
        return any(w.restarts for w in self.workers)

    def start(self) -> None:
        for w in self.workers:
            w.start()

    def kill(self) -> None:
        for w in self.workers:
            w.kill()

    def _say(self, line: str) -> None:
        self.stream.write(("\n" if self.stream.isatty() else "") + line + "\n")
        self.stream.flush()

    def supervise(self, node: Any) -> None:
        """Act on every worker that exited since the last call (a timer of the world ``node`` calls this).

        ``node`` is the world node: once it has results, exits no longer matter; a worker lost for good
        ends the mission (``node.interrupt("worker failed")``) or has its sensors marked dead
        (``node.mark_dead``).
        """
        for w in self.workers:
            code = w.proc.poll() if w.proc is not None else None
            if code is None or node.results is not None:
                continue
            w.exits.append(code)
            line = f"{w.label} exited with code {code}"
            if self.restart == "on-failure" and w.restarts < self.max_restarts:
                w.restarts += 1
                self._say(f"{line}; restarting it ({w.restarts}/{self.max_restarts}), its sensors resume from "
                          "belief 0")
                w.start()
                continue
            self.failed.append(line)
            if self.worker_loss == "continue":
                w.proc = None  # gone for good; its sensors are dead
                self._say(f"{line}; the mission goes on without its sensors")
                node.mark_dead(w.ids, f"{w.label} exited with code {code}")
                continue
            self._say(line)
            node.interrupt("worker failed")
            return

    def report(self) -> list[dict[str, Any]]:
        """Per worker: its sensors, exit codes and restarts (results.json's ``launch.workers``)."""
        return [{"sensors": format_ids(w.ids), "exit_codes": w.exits, "restarts": w.restarts}
                for w in self.workers]


def sum_worker_stats(paths: list[str]) -> dict[str, Any]:
    """The sum of the workers' stats files (counters, reasons), and how many of them reported.

    A worker killed outright writes no file; ``complete`` says whether every one did.
    """
    from msgs_json.wire import COUNTER_KEYS  # start-up speed: the wire pulls in the msgs_json package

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
