"""``swarmnav sweep --transport ros``: each mission of a sweep as a ``swarmnav launch`` of its own.

A mission runs as ``swarmnav launch --quiet --out <tmp>/results.json`` in a subprocess, on the domain the
launcher picks and leases machine-wide (so ``--jobs`` launches at a time do not hear each other), with the
grid point's scenario in a YAML file and the sweep's launch options as flags. Its row holds the mission's
columns (as ``swarmnav run``'s rows; ``decision_s`` is empty: the navigator's decisions are timed inside
the launch's own process) and the transport's figures, :data:`TRANSPORT_FIELDS`.

The launch subprocess dies with the process that started it (``PR_SET_PDEATHSIG``), so a pool worker or a
Dask worker ended mid-mission leaves no launch behind; a stop asked by the sweep (``should_stop``) sends the
launch SIGINT, which ends it cleanly (its workers with it).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any, Callable, Sequence

from msgs_json.parent import die_with_parent

__all__ = ["TRANSPORT_FIELDS", "add_ros_sweep_arguments", "launch_argv", "check_dds", "launch_row"]

#: Columns of a ``--transport ros`` sweep after the mission's: seconds until every sensor was heard, tx
#: missed and late as fractions of the N x epochs sensor-epochs, the epoch's wall time (median, 90th
#: percentile), messages rejected (world, navigator and sensors), sensors dead at the end, and the machine's
#: 1-minute load average when the launch started (a real-time figure depends on what else runs).
TRANSPORT_FIELDS = ("lockstep", "epoch_rate_hz", "discovery_s", "missed_tx_frac", "late_tx_frac", "epoch_ms_median",
                    "epoch_ms_p90", "rejected", "dead", "load_1min")


def add_ros_sweep_arguments(p: argparse.ArgumentParser) -> None:
    """The launch options a ``--transport ros`` sweep gives every mission."""
    g = p.add_argument_group("with --transport ros (each mission a `swarmnav launch`)")
    g.add_argument("--lockstep", action="store_true",
                   help="close each epoch when every sensor answered: the mission columns equal the in-process "
                        "sweep's (default: wall-clock epochs at --epoch-rate)")
    g.add_argument("--epoch-rate", type=float, default=10.0, metavar="HZ",
                   help="epochs per second without --lockstep (default 10)")
    g.add_argument("--processes", type=int, default=2, metavar="P",
                   help="worker processes hosting each launch's sensors (default 2)")
    g.add_argument("--detect-in-rx", action="store_true", help="each epoch's detection inside the sensor's rx")
    g.add_argument("--missing-tx", choices=("drop", "last"), default="drop",
                   help="without --lockstep, what the world does with a tx that missed its epoch (default drop)")
    g.add_argument("--discovery-timeout", type=float, default=None, metavar="S",
                   help="seconds each launch waits for every sensor (default the launch's: max(60, N/10))")
    g.add_argument("--no-auth", action="store_true", help="unsigned messages")


_LAUNCH_FLAGS = ("lockstep", "epoch_rate", "processes", "detect_in_rx", "missing_tx", "discovery_timeout", "no_auth")


def launch_argv(args: argparse.Namespace) -> list[str]:
    """The ``swarmnav launch`` flags of the sweep's launch options, checked here (a bad one: one line, exit 2)."""
    from swarmnav.cli_common import CliError
    from swarmnav.launch.options import LaunchOptionError, LaunchOptions, RosDiscovery

    try:
        RosDiscovery.from_env()
        LaunchOptions(lockstep=args.lockstep, epoch_rate_hz=args.epoch_rate, processes=args.processes,
                      detect_in_rx=args.detect_in_rx, missing_tx=args.missing_tx, auth=not args.no_auth)
    except LaunchOptionError as exc:
        raise CliError(exc.cli_message) from None
    if args.discovery_timeout is not None and args.discovery_timeout < 0:
        raise CliError(f"--discovery-timeout: must be >= 0, got {args.discovery_timeout}")
    argv = ["--epoch-rate", repr(args.epoch_rate), "--processes", str(args.processes), "--missing-tx", args.missing_tx]
    argv += ["--lockstep"] if args.lockstep else []
    argv += ["--detect-in-rx"] if args.detect_in_rx else []
    argv += ["--no-auth"] if args.no_auth else []
    argv += [] if args.discovery_timeout is None else ["--discovery-timeout", repr(args.discovery_timeout)]
    return argv


_PROBE = """
import rclpy
from rclpy.context import Context
import os
from swarmnav.launch.domains import lease_domain
lease = lease_domain(os.getpid())
try:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=lease.id)
    node = rclpy.create_node("swarmnav_sweep_probe", context=ctx)
    node.destroy_node()
    rclpy.shutdown(context=ctx)
finally:
    lease.release()
"""


def check_dds(timeout: float = 60.0) -> str | None:
    """Why DDS cannot start here (the last line a probe process printed), or None if a ROS node starts.

    The probe is a process of its own, as every launch is: the sweep's process takes no DDS participant.
    """
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"a ROS node did not start within {timeout:g} s"
    if proc.returncode == 0:
        return None
    lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
    return lines[-1] if lines else f"a ROS node could not start (exit status {proc.returncode})"


def launch_row(task: tuple[dict[str, str], dict[str, Any], int], should_stop: Callable[[], bool] | None = None, *,
               launch_flags: Sequence[str] = ()) -> dict[str, Any] | None:
    """Run one mission as ``swarmnav launch`` and return its CSV row; None if ``should_stop`` ended it.

    Raises
    ------
    RuntimeError
        The launch failed (no results.json): its last line of stderr.
    """
    import yaml

    from swarmnav.tools.sweep_rows import mission_row, mission_scenario

    values, scenario_dict, seed = task
    scenario = mission_scenario(values, scenario_dict, seed)
    with tempfile.TemporaryDirectory(prefix="swarmnav-sweep-") as tmp:
        spec, out = os.path.join(tmp, "scenario.yaml"), os.path.join(tmp, "results.json")
        with open(spec, "w") as fh:
            yaml.safe_dump(json.loads(json.dumps(scenario.to_dict())), fh)
        argv = [sys.executable, "-m", "swarmnav.cli", "launch", "--scenario", spec, "--quiet", "--out", out,
                *launch_flags]
        env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}  # each launch leases its own
        load = os.getloadavg()[0]
        with open(os.path.join(tmp, "stderr"), "w+") as err:
            proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, env=env,
                                    preexec_fn=die_with_parent)
            try:
                while proc.poll() is None:
                    if should_stop is not None and should_stop():
                        proc.send_signal(signal.SIGINT)
                        proc.wait()
                        return None
                    time.sleep(0.1)
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
            err.seek(0)
            lines = [ln.strip() for ln in err.read().splitlines() if ln.strip()]
        if not os.path.exists(out):
            raise RuntimeError(f"swarmnav launch (seed {seed}) failed: "
                               f"{lines[-1] if lines else f'exit status {proc.returncode}'}")
        with open(out) as fh:
            r = json.load(fh)
    if r["reason"] == "interrupted":
        return None  # a signal reached the launch: not a row, or a resumed sweep would take it for done
    return {**mission_row(values, seed, r, None, scenario), **transport_cells(r, scenario.n_sensors),
            "load_1min": f"{load:.2f}"}


def transport_cells(r: dict[str, Any], n_sensors: int) -> dict[str, str]:
    """The :data:`TRANSPORT_FIELDS` of a launch's results (fractions of ``n_sensors`` x epochs)."""
    t = r["transport"]
    n = n_sensors * r["epochs"]

    def frac(count: int) -> str:
        return "" if not n else f"{count / n:.5f}"

    def ms(v: float | None) -> str:
        return "" if v is None else f"{v:.1f}"

    from swarmnav.launch.launcher import _rejected

    return {"lockstep": int(bool(t["lockstep"])), "epoch_rate_hz": "" if t["epoch_rate_hz"] is None else
            f"{t['epoch_rate_hz']:g}", "discovery_s": "" if t["discovery_s"] is None else f"{t['discovery_s']:.2f}",
            "missed_tx_frac": frac(t["missed_tx"]), "late_tx_frac": frac(t["late_tx"]),
            "epoch_ms_median": ms(t["epoch_ms_median"]), "epoch_ms_p90": ms(t["epoch_ms_p90"]),
            "rejected": _rejected(r["security"]["total"]), "dead": t["dead_total"]}
