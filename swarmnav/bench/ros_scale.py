"""How the ROS mission scales with N, per discovery protocol, beside bare rclpy measured in the same run.

    python -m world_sim.ros_bench --sensors 150,1000,2000,5000 --discovery both [--processes P] [--epochs E]
        [--detect-in-rx on|off|both]

For every N and discovery protocol (``simple``: multicast; ``server``: a Fast DDS Discovery Server,
:mod:`swarmnav.launch.discovery`), one after the other:

- *floor*: :func:`swarmnav.bench.ros_floor.measure_floor` (bare rclpy nodes of one publisher and two subscriptions
  in ``P`` processes against one hub node, String messages of the signed mission's sizes) under the same
  discovery: the seconds until the hub has heard every node and every node's subscriptions are matched,
  and the epoch median;
- *mission*: ``swarmnav launch --lockstep`` (signed) of the default scenario at N (``max_epochs`` = E):
  discovery seconds (the world's own measure), epoch median, the largest resident memory of each worker
  process (sampled from /proc every half second; the median over workers is printed), the mission's wall
  time (start to results, discovery included; ``mission_after_discovery_s``: the mission's own
  ``wall_s``, from the end of discovery), the epochs it ran, and whether it reached the target. The
  mission checks ``max_epochs`` at its decision points, so the leg in progress when E passes runs to its
  end: a capped mission may run more than E epochs (N = 150, E = 60: 70), and the table says
  ``70 (cap 60)``;
- *endpoints per sensor*: what one hosted sensor node announces (writers, readers; services count as a
  request reader and a reply writer), counted by a probe participant (a super client under the server).

Missions send the detection inside the rx (``LaunchOptions.detect_in_rx``, launch's default; the floor then
sends the same messages); ``--detect-in-rx off`` the two-message transport, and ``both`` every (N, protocol)
twice, without and with it; the threads column is the most any
worker process held (sampled with its memory).

``os.getloadavg()`` and the speed probe (:func:`swarmnav.bench.probe.probe_ms`, the CPU milliseconds of a
fixed pure-Python job) are printed beside each row: the machine may be shared or its cores slowed, and the
numbers are only as good as that lets them be.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Iterator, Sequence

from swarmnav.bench.probe import probe_ms

__all__ = ["measure_scale", "sensor_endpoints", "WorkerMemory", "format_table", "main_scale"]


class WorkerMemory:
    """The largest resident set (MiB) and thread count of each ``sensor_agent.host`` child of this process,
    sampled meanwhile."""

    def __init__(self, period: float = 0.5) -> None:
        self.period = period
        self.peak: dict[int, float] = {}
        self.threads: dict[int, int] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        me = os.getpid()
        while not self._stop.is_set():
            for entry in os.listdir("/proc"):
                if not entry.isdigit():
                    continue
                try:
                    status = Path(f"/proc/{entry}/status").read_text()
                    fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
                    if int(fields["PPid"]) != me or b"sensor_agent.host" not in Path(
                            f"/proc/{entry}/cmdline").read_bytes():
                        continue
                    rss = int(fields["VmRSS"].split()[0]) / 1024.0
                    threads = int(fields["Threads"])
                except (OSError, KeyError, ValueError):
                    continue
                self.peak[int(entry)] = max(self.peak.get(int(entry), 0.0), rss)
                self.threads[int(entry)] = max(self.threads.get(int(entry), 0), threads)
            self._stop.wait(self.period)

    def __enter__(self) -> WorkerMemory:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


@contextlib.contextmanager
def _discovery(kind: str) -> Iterator[str | None]:
    """Meanwhile this process's participants (and their children) use ``kind`` discovery."""
    from swarmnav.launch.discovery import SERVER_ENV, SUPER_CLIENT_ENV, DiscoveryServer

    if kind == "simple":  # the launch starts its own server; the floor and the probe need one
        yield None
        return
    with DiscoveryServer() as server:
        before = {k: os.environ.get(k) for k in (SERVER_ENV, SUPER_CLIENT_ENV)}
        os.environ[SERVER_ENV] = server.address
        try:
            yield server.address
        finally:
            for k, v in before.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def sensor_endpoints(discovery: str = "simple", timeout: float = 30.0, detect_in_rx: bool = False) -> dict[str, int]:
    """Writers and readers one hosted sensor node announces, as a probe participant discovers them."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    import sensor_agent
    from swarmnav.launch.discovery import SUPER_CLIENT_ENV
    from swarmnav.launch.launcher import pick_domain_id

    domain = pick_domain_id(4242)
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(sensor_agent.__file__).resolve().parents[1])
    with _discovery(discovery):
        env.update({k: v for k, v in os.environ.items() if k.startswith("ROS_DISCOVERY")})
        host = subprocess.Popen([sys.executable, "-m", "sensor_agent.host", "--ids", "0", "--scenario-json",
                                 '{"theta": 0.02, "d_bar": 5}', "--domain-id", str(domain), "--no-auth"]
                                + (["--detect-in-rx"] if detect_in_rx else []),
                                env=env, stdin=subprocess.DEVNULL)
        os.environ[SUPER_CLIENT_ENV] = "TRUE"  # a probe under a server must see what others announce
        ctx = Context()
        try:
            rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
            probe = rclpy.create_node("endpoint_probe", context=ctx, start_parameter_services=False,
                                      enable_rosout=False)
            end, last, stable_since = time.monotonic() + timeout, None, time.monotonic()
            while time.monotonic() < end:
                try:
                    now = tuple(len(get("sensor_0", "/")) for get in (
                        probe.get_publisher_names_and_types_by_node, probe.get_subscriber_names_and_types_by_node,
                        probe.get_service_names_and_types_by_node))
                except Exception:  # noqa: BLE001 - rclpy's NodeNameNonExistentError: not discovered yet
                    now = (0, 0, 0)
                pubs = now[0]
                if now != last:
                    last, stable_since = now, time.monotonic()
                elif pubs and time.monotonic() - stable_since > 3.0:
                    break
                time.sleep(0.2)
            probe.destroy_node()
        finally:
            os.environ.pop(SUPER_CLIENT_ENV, None)
            if ctx.ok():
                rclpy.shutdown(context=ctx)
            host.terminate()
            host.wait(timeout=10)
    writers, readers, services = last or (0, 0, 0)
    return {"writers": writers + services, "readers": readers + services, "total": writers + readers + 2 * services}


def _mission(n: int, discovery: str, *, epochs: int, processes: int, detect_in_rx: bool = True) -> dict[str, Any]:
    from swarmnav.launch.launcher import LaunchOptions, launch
    from world_sim.sim.scenario import Scenario

    with WorkerMemory() as memory:
        t0 = time.perf_counter()
        r = launch(Scenario(n_sensors=n, max_epochs=epochs),
                   LaunchOptions(lockstep=True, processes=processes, discovery=discovery,
                                 discovery_timeout=max(300.0, n / 5), detect_in_rx=detect_in_rx))
        wall = time.perf_counter() - t0
    if r["reason"] == "interrupted":
        raise KeyboardInterrupt
    t, peaks, threads = r["transport"], sorted(memory.peak.values()), sorted(memory.threads.values())
    return {"discovery_s": t["discovery_s"], "epoch_ms_median": t["epoch_ms_median"], "epochs": r["epochs"],
            "wall_s": wall, "reached": bool(r["success"]), "reason": r["reason"],
            "worker_mib": peaks[len(peaks) // 2] if peaks else None, "workers": len(peaks),
            "worker_threads": threads[-1] if threads else None, "dead_total": t["dead_total"],
            "resent": t["resent"], "after_discovery_s": r["wall_s"], "max_epochs": epochs}


def _child(kind: str, n: int, discovery: str, *, epochs: int, processes: int,
           floor_epochs: int, detect_in_rx: bool = False) -> dict[str, Any] | None:
    """One measurement in a process of its own: Fast DDS reads ``ROS_DISCOVERY_SERVER`` (and
    ``ROS_SUPER_CLIENT``) once per process, at its first participant, so no process may try two protocols."""
    import json

    import sensor_agent

    env = dict(os.environ)
    root = str(Path(sensor_agent.__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    argv = [sys.executable, "-m", "swarmnav.bench.ros_scale", kind, str(n), discovery, str(epochs), str(processes),
            str(floor_epochs), "merged" if detect_in_rx else "apart"]
    proc = subprocess.run(argv, env=env, stdout=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    if proc.returncode:
        if kind == "floor":
            print(f"scale_bench: floor N={n} {discovery} failed (exit status {proc.returncode})", file=sys.stderr)
            return None
        raise RuntimeError(f"scale_bench {kind} N={n} {discovery}: exit status {proc.returncode}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _one(kind: str, n: int, discovery: str, epochs: int, processes: int, floor_epochs: int,
         detect_in_rx: bool = False) -> dict[str, Any]:
    """What :func:`_child` runs: ``endpoints``, ``floor`` or ``mission`` under ``discovery``."""
    from swarmnav.bench.ros_floor import measure_floor
    from swarmnav.launch.launcher import use_tuned_dds_profile

    use_tuned_dds_profile()  # floors and missions alike, before any participant of this process
    if kind == "endpoints":
        return sensor_endpoints(discovery, detect_in_rx=detect_in_rx)
    if kind == "floor":
        with _discovery(discovery):
            return measure_floor(n, floor_epochs, processes, signed_sizes=True, timeout=max(300.0, n / 5),
                                 merged=detect_in_rx)
    return _mission(n, discovery, epochs=epochs, processes=processes, detect_in_rx=detect_in_rx)


def measure_scale(sizes: Sequence[int], discoveries: Sequence[str], *, epochs: int = 600, processes: int = 2,
                  floor_epochs: int = 20, floor_max: int | None = None, progress: Any = None,
                  detect_in_rx: Sequence[bool] = (True,)) -> list[dict[str, Any]]:
    """One row per (N, discovery, detect_in_rx): floor and mission as in the module docstring, and the load average.

    ``floor_max``: no floor above this N (None in the row); a floor that fails (its discovery timed out) is
    None too, and said on stderr.
    """
    kw = dict(epochs=epochs, processes=processes, floor_epochs=floor_epochs)
    endpoints = {(d, m): _child("endpoints", 1, d, **kw, detect_in_rx=m) for d in discoveries for m in detect_in_rx}
    rows = []
    for n in sizes:
        for d, merged in ((d, m) for d in discoveries for m in detect_in_rx):
            load0, speed = os.getloadavg(), probe_ms()
            # The mission first: at large N the floor (one hub node of 3N endpoints) is the slower to set up.
            mission = _child("mission", n, d, **kw, detect_in_rx=merged)
            floor = _child("floor", n, d, **kw, detect_in_rx=merged) if floor_max is None or n <= floor_max else None
            floor = floor or {"discovery_s": None, "epoch_ms_median": None}
            row = {"n_sensors": n, "discovery": d, "processes": processes, "detect_in_rx": merged,
                   "endpoints_per_sensor": endpoints[d, merged]["total"],
                   "floor_discovery_s": floor["discovery_s"], "floor_epoch_ms": floor["epoch_ms_median"],
                   **{f"mission_{k}": v for k, v in mission.items()},
                   "loadavg_before": [round(x, 2) for x in load0], "probe_ms_before": speed,
                   "loadavg_after": [round(x, 2) for x in os.getloadavg()]}
            rows.append(row)
            if progress is not None:
                progress(row)
    return rows


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a Markdown table."""
    head = ("| N | discovery | detect in rx | endpoints/sensor | discovery s (floor) | epoch ms (floor) | "
            "memory/worker MiB | threads/worker | mission wall s | epochs | reached | load 1-min before/after | "
            "probe ms |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        def f(v: Any, fmt: str) -> str:
            return "n/a" if v is None else format(v, fmt)

        lines.append(f"| {r['n_sensors']} | {r['discovery']} | {'yes' if r.get('detect_in_rx') else 'no'} | "
                     f"{r['endpoints_per_sensor']} | "
                     f"{f(r['mission_discovery_s'], '.1f')} ({f(r['floor_discovery_s'], '.1f')}) | "
                     f"{f(r['mission_epoch_ms_median'], '.0f')} ({f(r['floor_epoch_ms'], '.0f')}) | "
                     f"{f(r['mission_worker_mib'], '.0f')} | {f(r.get('mission_worker_threads'), 'd')} | "
                     f"{r['mission_wall_s']:.1f} | {_epochs(r)} | "
                     f"{'yes' if r['mission_reached'] else 'no'} | "
                     f"{r['loadavg_before'][0]:.1f}/{r['loadavg_after'][0]:.1f} | "
                     f"{f(r.get('probe_ms_before'), '.1f')} |")
    return "\n".join(lines)


def _epochs(row: dict[str, Any]) -> str:
    """The epochs a mission ran, and its cap when the cap ended it (checked at decision points: it may run past)."""
    cap = row.get("mission_max_epochs")
    capped = cap is not None and not row["mission_reached"] and str(row.get("mission_reason", "")).startswith(
        "max_epochs")
    return f"{row['mission_epochs']} (cap {cap})" if capped else str(row["mission_epochs"])


def main_scale(sizes: Sequence[int], discovery: str, *, epochs: int, processes: int,
               floor_max: int | None = None, detect_in_rx: str = "on") -> int:
    import json

    discoveries = ["simple", "server"] if discovery == "both" else [discovery]
    merged = {"off": (False,), "on": (True,), "both": (False, True)}[detect_in_rx]
    rows = measure_scale(sizes, discoveries, epochs=epochs, processes=processes, floor_max=floor_max,
                         progress=lambda row: print(json.dumps(row), file=sys.stderr, flush=True),
                         detect_in_rx=merged)
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    import json

    kind, n, d, e, p, fe, merged = sys.argv[1:8]
    print(json.dumps(_one(kind, int(n), d, int(e), int(p), int(fe), merged == "merged")))
