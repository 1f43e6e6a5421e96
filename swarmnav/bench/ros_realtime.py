"""Does a mission keep up in real time? ``swarmnav launch`` on the clock, and what came in time.

Without ``--lockstep`` the world closes an epoch on its own timer (``epoch_rate_hz``), whether every tx
came or not; a tx that missed its epoch counts in ``missed_tx`` (the sensor-epochs closed without it) and,
when it arrives after all, in ``late_tx``. For each N this runs such a mission and reports, over the
epochs within legs (decision points, where the world waits for the navigator, left out):

- ``missed_tx_fraction`` and ``late_tx_fraction``: missed and late tx over the sensor-epochs (N x epochs);
- ``epoch_rate_hz``: epochs per second achieved, beside the rate asked for;
- ``epoch_jitter_ms``: the spread of the start-to-start interval of consecutive epochs (standard
  deviation, 90th percentile and maximum of ``|interval - 1/rate|``);
- ``cpu``: CPU per process over the mission (the launcher, which hosts the world and navigator nodes, and
  each worker), as a fraction of one core, and its resident memory at the end, read from ``/proc``;
- ``load_1min`` and ``probe_ms`` at the start: the load average and the speed probe
  (:func:`swarmnav.bench.probe.probe_ms`), so rows of different hours can be told apart;
- ``keeps_up``: missed tx at most ``max_missed`` and the rate (when there were legs) within 5 % of the one
  asked for.

The largest N that keeps up is ``largest_n_keeping_up``; the mission's own outcome (reached, path ratio)
is beside it, since a swarm that misses many tx may still guide the robot on stale beliefs.

Beside each mission, in the same run, :func:`measure_realtime_floor` puts the floor on the same clock: bare
rclpy in the mission's process layout (:mod:`swarmnav.bench.ros_floor`), the world's node publishing every
sensor's rx at each tick and each floor node answering with a tx, of the signed messages' sizes, with no
mission work at all. What the floor misses at N the mission cannot keep (``largest_n_floor_keeping_up``).

    python -m world_sim.ros_bench --realtime --sensors 150,1000,2000 --rate 10 --epochs 100
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from swarmnav.bench.probe import probe_ms

__all__ = ["EpochClock", "ProcessCpu", "measure_realtime", "measure_realtime_floor", "realtime_table",
           "summarise_intervals"]

_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def _cpu_seconds(pid: int) -> float | None:
    """utime + stime of process ``pid`` in seconds (all its threads), or None if it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / _TICK


def _rss_mib(pid: int) -> float | None:
    """Resident memory of process ``pid`` in MiB (``VmRSS``), or None if it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _children(pid: int) -> dict[int, str]:
    """The processes whose parent is ``pid``, with what they run (a worker: ``worker <ids>``)."""
    out: dict[int, str] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            if int(stat.rsplit(")", 1)[1].split()[1]) != pid:
                continue
            argv = Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0")
        except (OSError, IndexError, ValueError):
            continue
        words = [a.decode(errors="replace") for a in argv if a]
        if "sensor_agent.host" in words and "--ids" in words:
            out[int(entry)] = f"worker {words[words.index('--ids') + 1]}"
        elif "--floor-worker" in words:
            out[int(entry)] = f"floor worker {words[words.index('--floor-worker') + 1]}"
        else:
            out[int(entry)] = " ".join(words)[:60]
    return out


class ProcessCpu:
    """CPU seconds of this process (named ``name``) and its children between :meth:`start` and :meth:`stop`."""

    def __init__(self, name: str = "launcher (world, navigator)") -> None:
        self.name = name
        self._t0 = self._t1 = 0.0
        self._before: dict[int, tuple[str, float]] = {}
        self._after: dict[int, float] = {}
        self._rss: dict[int, float | None] = {}

    def start(self) -> None:
        self._t0 = time.perf_counter()
        procs = {os.getpid(): self.name, **_children(os.getpid())}
        self._before = {pid: (name, cpu) for pid, name in procs.items()
                        if (cpu := _cpu_seconds(pid)) is not None}

    def stop(self) -> None:
        self._t1 = time.perf_counter()
        self._after = {pid: cpu for pid in self._before if (cpu := _cpu_seconds(pid)) is not None}
        self._rss = {pid: _rss_mib(pid) for pid in self._after}

    def report(self) -> list[dict[str, Any]]:
        """One row per process: its name, CPU seconds, the fraction of one core over the span, MiB resident at the end."""
        wall = self._t1 - self._t0
        rows = []
        for pid, (name, before) in self._before.items():
            if pid in self._after and wall > 0:
                used = self._after[pid] - before
                rss = self._rss.get(pid)
                rows.append({"process": name, "cpu_s": round(used, 3), "cores": round(used / wall, 3),
                             "rss_mib": None if rss is None else round(rss, 1)})
        return rows


class EpochClock:
    """A world-node observer: the clock time each epoch opened, and the CPU over the mission's epochs.

    ``see(action)`` is called before the node acts on it; an epoch within a leg (``NextEpoch(first=False)``)
    opens at the world's tick, so the intervals between consecutive ones are the epoch clock's.
    """

    def __init__(self) -> None:
        from world_sim.mission.core import NextEpoch

        self._next_epoch = NextEpoch
        #: perf_counter of every NextEpoch, and whether it was the first of a leg.
        self.opened: list[tuple[float, bool]] = []
        self.cpu = ProcessCpu()

    def see(self, action: Any) -> None:
        if isinstance(action, self._next_epoch):
            if not self.opened:
                self.cpu.start()
            self.opened.append((time.perf_counter(), bool(action.first)))

    def close(self, results: Any) -> None:  # noqa: ARG002 - the protocol of observers
        if self.opened:
            self.cpu.stop()

    def intervals(self) -> np.ndarray:
        """Start-to-start seconds of consecutive epochs within a leg."""
        out = [b[0] - a[0] for a, b in zip(self.opened, self.opened[1:]) if not b[1]]
        return np.asarray(out, dtype=float)


def summarise_intervals(intervals: np.ndarray, rate_hz: float) -> dict[str, float | None]:
    """Achieved rate and jitter of epoch start-to-start ``intervals`` (s) against ``1 / rate_hz``.

    Parameters
    ----------
    intervals : ndarray, shape (M,)
        Seconds between consecutive epoch starts within legs.
    rate_hz : float
        The rate asked for, > 0.

    Returns
    -------
    dict
        ``epoch_rate_hz`` (1 / mean interval), ``epoch_interval_ms_median``, ``epoch_jitter_ms_std`` (of the
        intervals), ``epoch_jitter_ms_p90`` and ``epoch_jitter_ms_max`` (of ``|interval - 1/rate|``); None
        each with no interval.
    """
    if not rate_hz > 0:
        raise ValueError(f"rate_hz: must be > 0, got {rate_hz!r}")
    intervals = np.asarray(intervals, dtype=float).reshape(-1)
    if intervals.size == 0:
        return dict.fromkeys(("epoch_rate_hz", "epoch_interval_ms_median", "epoch_jitter_ms_std",
                              "epoch_jitter_ms_p90", "epoch_jitter_ms_max"))
    dev = np.abs(intervals - 1.0 / rate_hz)
    return {"epoch_rate_hz": float(1.0 / intervals.mean()),
            "epoch_interval_ms_median": 1000 * float(np.median(intervals)),
            "epoch_jitter_ms_std": 1000 * float(intervals.std()),
            "epoch_jitter_ms_p90": 1000 * float(np.percentile(dev, 90)),
            "epoch_jitter_ms_max": 1000 * float(dev.max())}


def _keeps_up(row: Mapping[str, Any], rate_hz: float, max_missed: float) -> bool:
    """At most ``max_missed`` of the tx missed, and epochs within 5 % of ``rate_hz`` (when there was a rate)."""
    rate = row["epoch_rate_hz"]
    # No rate without a leg (a sparse swarm's robot decides every epoch): then the missed tx alone say it.
    return bool(row["missed_tx_fraction"] <= max_missed and (rate is None or rate >= 0.95 * rate_hz))


def measure_realtime(n_sensors: int, *, rate_hz: float = 10.0, epochs: int = 100, processes: int = 2,
                     auth: bool = True, detect_in_rx: bool = False, overrides: Mapping[str, Any] | None = None,
                     seed: int | None = None, max_missed: float = 0.05) -> dict[str, Any]:
    """One real-time mission of ``n_sensors`` at ``rate_hz`` (``max_epochs`` = ``epochs``); see the module.

    ``overrides``: further scenario keys (``--set``), applied before ``n_sensors`` and ``max_epochs``.
    """
    from swarmnav.launch.launcher import LaunchOptions, launch
    from world_sim.sim.scenario import load_scenario

    if n_sensors < 1 or epochs < 1 or processes < 1:
        raise ValueError(f"n_sensors, epochs, processes: must be >= 1, got {n_sensors}, {epochs}, {processes}")
    if not rate_hz > 0:
        raise ValueError(f"rate_hz: must be > 0, got {rate_hz!r}")
    values = {**dict(overrides or {}), "n_sensors": n_sensors, "max_epochs": epochs}
    scenario = load_scenario(None, values, seed=seed)
    clock = EpochClock()
    load, probe = os.getloadavg()[0], probe_ms()
    r = launch(scenario, LaunchOptions(lockstep=False, epoch_rate_hz=float(rate_hz), processes=processes,
                                       discovery_timeout=max(300.0, 0.3 * n_sensors), dds_profile="tuned",
                                       auth=auth, detect_in_rx=detect_in_rx), observers=[clock])
    if r["reason"] == "interrupted":  # Ctrl-C or SIGTERM reached the launcher: stop measuring
        raise KeyboardInterrupt
    t = r["transport"]
    sensor_epochs = n_sensors * max(int(r["epochs"]), 1)
    row: dict[str, Any] = {
        "n_sensors": n_sensors, "rate_hz": float(rate_hz), "processes": processes, "auth": auth,
        "detect_in_rx": detect_in_rx, "epochs": r["epochs"], "discovery_s": t["discovery_s"],
        "missed_tx": t["missed_tx"], "late_tx": t["late_tx"],
        "missed_tx_fraction": t["missed_tx"] / sensor_epochs, "late_tx_fraction": t["late_tx"] / sensor_epochs,
        **summarise_intervals(clock.intervals(), rate_hz),
        "cpu": clock.cpu.report(), "success": r["success"], "reason": r["reason"],
        "path_ratio": r.get("path_ratio"), "load_1min": load, "probe_ms": probe}
    row["keeps_up"] = _keeps_up(row, rate_hz, max_missed)
    return row


def measure_realtime_floor(n_sensors: int, *, rate_hz: float = 10.0, epochs: int = 100, processes: int = 2,
                           serialized: bool = True, signed_sizes: bool = True, detect_in_rx: bool = True,
                           max_missed: float = 0.05, domain_id: int | None = None,
                           timeout: float = 300.0) -> dict[str, Any]:
    """The bare-rclpy floor of a real-time mission: ``epochs`` epochs of ``n_sensors`` on a ``rate_hz`` clock.

    Parameters
    ----------
    n_sensors, epochs, processes : int
        Floor nodes, epochs, worker processes (each >= 1).
    rate_hz : float
        Epochs per second (> 0): a timer of the world's node closes each epoch and opens the next.
    serialized : bool
        Publish serialized bytes (the mission's idiom), else std_msgs/String objects.
    signed_sizes : bool
        Messages of the sizes a signed mission sends, else of the unsigned ones.
    detect_in_rx : bool
        One rx per sensor and epoch (17 bytes longer), else an rx and a detect.
    max_missed : float
        The fraction of missed tx that still keeps up.

    Returns
    -------
    dict
        ``missed_tx_fraction`` and ``late_tx_fraction`` over the sensor-epochs, as the mission counts them
        (a tx missed when its epoch closed without it, late when it arrived after that), the rate and jitter
        of :func:`summarise_intervals`, ``cpu`` per process over the epochs (``floor world`` is this one),
        ``discovery_s`` and ``keeps_up``.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from msgs_json.cdr import to_cdr
    from msgs_json.ros import close_ros
    from swarmnav.bench.ros_floor import (DETECTED_BYTES, PLAIN_BYTES, SIGNED_BYTES, TAG_CHARS, floor_world_endpoints,
                                          start_floor_workers, stop_floor_workers, tag_span, wait_discovered)
    from swarmnav.launch.launcher import pick_domain_id, use_tuned_dds_profile

    if n_sensors < 1 or epochs < 1 or processes < 1:
        raise ValueError(f"n_sensors, epochs, processes: must be >= 1, got {n_sensors}, {epochs}, {processes}")
    if not rate_hz > 0:
        raise ValueError(f"rate_hz: must be > 0, got {rate_hz!r}")
    use_tuned_dds_profile()  # the mission's DDS settings (before any participant here)
    domain = pick_domain_id(n_sensors + 17) if domain_id is None else domain_id
    sizes = SIGNED_BYTES if signed_sizes else PLAIN_BYTES
    procs = start_floor_workers(n_sensors, processes, domain, sizes[2], serialized=serialized, merged=detect_in_rx,
                                tagged=True)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    cpu = ProcessCpu("floor world")
    load, probe = os.getloadavg()[0], probe_ms()
    try:
        node = rclpy.create_node("floor_world", context=ctx, start_parameter_services=False, enable_rosout=False)
        # The open epoch (0 before the first), tx of it heard, and the totals, as the ledger counts them.
        state = {"epoch": 0, "replied": 0, "missed": 0, "late": 0, "done": False}
        opened: list[float] = []
        span = tag_span(serialized)

        def on_tx(msg: Any) -> None:
            tag = int((msg if serialized else msg.data)[span])
            if tag == state["epoch"] and tag > 0:
                state["replied"] += 1
            elif 0 < tag < state["epoch"]:
                state["late"] += 1

        rx, det, seen = floor_world_endpoints(node, n_sensors, merged=detect_in_rx, serialized=serialized,
                                              on_tx=on_tx)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        t0 = time.perf_counter()
        discovery = wait_discovered(executor, seen, rx + det, t0 + timeout) - t0
        pad = "x" * (sizes[0] + (DETECTED_BYTES if detect_in_rx else 0) - TAG_CHARS)
        det_msg = String(data="x" * sizes[1])
        if serialized:
            det_msg = to_cdr(det_msg.data)

        def tick() -> None:
            if state["epoch"]:
                state["missed"] += n_sensors - state["replied"]
            if state["epoch"] == epochs:
                state["done"] = True
                return
            if not opened:
                cpu.start()
            state["epoch"] += 1
            state["replied"] = 0
            opened.append(time.perf_counter())
            text = f"{state['epoch']:0{TAG_CHARS}d}" + pad
            msg = to_cdr(text) if serialized else String(data=text)
            for i in range(n_sensors):
                if det:
                    det[i].publish(det_msg)
                rx[i].publish(msg)

        timer = node.create_timer(1.0 / rate_hz, tick)
        end = time.perf_counter() + timeout + 3.0 * epochs / rate_hz
        while not state["done"]:
            if time.perf_counter() > end:
                raise RuntimeError(f"floor: {epochs} epochs at {rate_hz:g} Hz did not complete")
            executor.spin_once(timeout_sec=0.05)
        cpu.stop()
        timer.cancel()
    finally:
        stop_floor_workers(procs)
        close_ros(executor, [] if node is None else [node], ctx)
    sensor_epochs = n_sensors * epochs
    row: dict[str, Any] = {
        "n_sensors": n_sensors, "rate_hz": float(rate_hz), "processes": processes, "epochs": epochs,
        "serialized": serialized, "signed_sizes": signed_sizes, "detect_in_rx": detect_in_rx,
        "discovery_s": discovery, "missed_tx": state["missed"], "late_tx": state["late"],
        "missed_tx_fraction": state["missed"] / sensor_epochs, "late_tx_fraction": state["late"] / sensor_epochs,
        **summarise_intervals(np.diff(opened), rate_hz), "cpu": cpu.report(), "load_1min": load,
        "probe_ms": probe}
    row["keeps_up"] = _keeps_up(row, rate_hz, max_missed)
    return row


def realtime_table(sizes: Sequence[int], *, floor: Sequence[str] = ("serialized",), mission: bool = True,
                   rate_hz: float = 10.0, epochs: int = 100, processes: int = 2, auth: bool = True,
                   detect_in_rx: bool = False, max_missed: float = 0.05, **mission_options: Any) -> dict[str, Any]:
    """Per N in ``sizes``, the floors of ``floor`` (``serialized``, ``string``) and then the mission, on one clock.

    Each row is :func:`measure_realtime`'s (only ``n_sensors`` without ``mission``), with ``floors``: one
    :func:`measure_realtime_floor` per idiom, of the messages the mission sends (signed sizes when ``auth``).
    ``mission_options`` (``overrides``, ``seed``) go to the missions. ``largest_n_keeping_up`` and
    ``largest_n_floor_keeping_up`` (every floor kept up) are None where none did.
    """
    clock = {"rate_hz": rate_hz, "epochs": epochs, "processes": processes, "detect_in_rx": detect_in_rx,
             "max_missed": max_missed}
    rows = []
    for n in sizes:
        floors = [{"kind": kind, **measure_realtime_floor(int(n), serialized=kind == "serialized", signed_sizes=auth,
                                                          **clock)} for kind in floor]
        row = measure_realtime(int(n), auth=auth, **clock, **mission_options) if mission else {"n_sensors": int(n)}
        rows.append({**row, "floors": floors})
    kept = [row["n_sensors"] for row in rows if row.get("keeps_up")]
    floor_kept = [row["n_sensors"] for row in rows if row["floors"] and all(f["keeps_up"] for f in row["floors"])]
    return {"rows": rows, "largest_n_keeping_up": max(kept) if kept else None,
            "largest_n_floor_keeping_up": max(floor_kept) if floor_kept else None, "max_missed": max_missed}
