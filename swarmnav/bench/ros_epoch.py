"""What one lockstep epoch costs over ROS 2, beside its floor.

Floor: bare rclpy in the same process layout with no logic. The main process has one node with N rx and
N detect publishers and N tx subscriptions; ``processes`` workers host N nodes in one Context each (two
subscriptions and one publisher apiece, like the sensors). Per epoch the main process publishes N rx and
N detect messages of the sizes the mission sends, each node answers with one tx of a belief's size once
it got both, and the epoch ends when all N tx are back. No JSON is parsed, nothing is validated, no
gossip step, world physics or trace. The floor publishes std_msgs/String objects (``floor="string"``, the
plain rclpy idiom) or, like the mission's nodes, pre-serialized bytes with raw subscriptions
(``floor="serialized"``, the cheapest rclpy path; the fair floor for the mission's transport). Beside
signed missions it also runs at the signed messages' sizes (the auth object adds ~140 bytes a message).
Beside missions with ``detect_in_rx`` (``--detect-in-rx on``, the default, as for ``swarmnav launch``) the
floor sends the same messages: one rx per node and epoch (17 bytes longer, for the detection) and no detect,
and each node answers the rx; ``--detect-in-rx off`` measures the two-message transport and its floor.

Mission: ``swarmnav launch --lockstep`` of the same N for ``epochs`` epochs, with authentication on
(signed, verified messages), off, or both; the epoch time is the world node's own measure from sending an
epoch's rx/detect to receiving its last tx (decision points and start-up excluded), so both numbers time
the same span. Beside it, the *cycle*: start to start of consecutive epochs within a leg, which adds
what the world does per epoch outside that span (physics, formatting the bodies, the trace). ``--repeat``
runs floors and missions that many times, interleaved, and reports every run (with its repetition, and
the 1-minute load and the speed probe, :func:`swarmnav.bench.probe.probe_ms`, at its start) and the median
of the runs' medians (the machine's load and speed vary between runs). ``--rows FILE`` appends the report as one JSON line (``--label`` names the tree
it measured): the rows of ``swarmnav figures --only ros_ratio``.

    python -m swarmnav.bench.ros_epoch --sensors 150 --epochs 60 --processes 2 --auth both --floor both --repeat 3

Faults (``--faults``): the success rate of ``swarmnav launch --lockstep`` (authentication on) over seeds for
packet loss p and a fraction f of sensors that really crash at ``failure_epoch`` (``failures="crash"``:
their nodes are destroyed, the world finds them silent), beside ``swarmnav run`` of the same scenarios
(where f is the simulated radio failure).

    python -m swarmnav.bench.ros_epoch --faults --seeds 5 --loss 0,0.3 --fail 0,0.3

Scaling (``--sensors`` a list, or ``--discovery simple|server|both``): discovery, endpoints per sensor, epoch,
memory per worker and the mission's wall time per N and discovery protocol, beside the floor
(:mod:`swarmnav.bench.ros_scale`).

    python -m world_sim.ros_bench --sensors 150,1000,2000,5000 --discovery both

Real time (``--realtime``): missions on the clock at ``--rate`` epochs per second, per N, each beside the
floor of ``--floor`` on the same clock: the fraction of tx that missed their epoch or came late, the
achieved epoch rate and its jitter, CPU per process, and the largest N that keeps up, mission and floor
(:mod:`swarmnav.bench.ros_realtime`).

    python -m world_sim.ros_bench --realtime --sensors 150,1000,2000 --rate 10 --epochs 100
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from swarmnav.bench.probe import probe_ms
from swarmnav.bench.ros_floor import PLAIN_BYTES, floor_worker, measure_floor

__all__ = ["measure_ros_epoch", "measure_floor", "measure_faults", "main"]

def measure_ros_epoch(n_sensors: int, epochs: int, processes: int, *, auth: str = "on", floor: str = "string",
                      repeat: int = 1, detect_in_rx: bool = True,
                      overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Lockstep epoch time of the mission at ``n_sensors`` beside the bare-rclpy floor.

    Parameters
    ----------
    auth : {"on", "off", "both"}
        Missions with signed messages, unsigned ones, or one of each per repetition.
    floor : {"string", "serialized", "both"}
        The floor's publishing idiom (see the module docstring).
    repeat : int
        Floors and missions are each run this many times, interleaved.
    detect_in_rx : bool
        Missions with ``LaunchOptions.detect_in_rx`` (the default), beside floors of the same messages (one rx,
        no detect); False: the two-message transport and its floor (rx and detect).
    overrides : dict, optional
        Scenario keys of the missions (``--set``), besides ``n_sensors`` and ``max_epochs``.

    Returns
    -------
    dict
        ``floor_<string|serialized>_epoch_ms``, ``mission_epoch_ms_auth_<on|off>`` (medians over the
        repetitions of each run's median), ``ratio_auth_<on|off>_to_<floor>``; with signed missions also
        ``floor_<floor>_signed_epoch_ms`` (floors of the signed messages' sizes) and
        ``ratio_auth_on_to_<floor>_signed``; ``mission_cycle_ms_auth_<on|off>``; every run under ``runs``;
        ``mission_epoch_ms`` / ``floor_epoch_ms`` / ``ratio`` are those of the first mode of each; what ran:
        ``floor_epochs``, ``mission_max_epochs`` and ``mission_epochs`` (each mission's epochs, in run order:
        ``max_epochs`` is checked at decision points, so a mission may run a few more).
    """
    from swarmnav.launch.launcher import LaunchOptions, launch, use_tuned_dds_profile
    from world_sim.sim.scenario import load_scenario

    use_tuned_dds_profile()  # the floor runs with the mission's DDS settings (before any participant here)
    if n_sensors < 1 or epochs < 1 or processes < 1 or repeat < 1:
        raise ValueError(f"n_sensors, epochs, processes, repeat: must be >= 1, got {n_sensors}, {epochs}, "
                         f"{processes}, {repeat}")
    if auth not in ("on", "off", "both"):
        raise ValueError(f"auth: must be 'on', 'off' or 'both', got {auth!r}")
    if floor not in ("string", "serialized", "both"):
        raise ValueError(f"floor: must be 'string', 'serialized' or 'both', got {floor!r}")
    modes = ["on", "off"] if auth == "both" else [auth]
    floors = ["string", "serialized"] if floor == "both" else [floor]
    runs: list[dict[str, Any]] = []
    # Signed missions send bigger messages: beside them, floors of those sizes too ("floor_<f>_signed").
    floor_kinds = [(f, False) for f in floors] + ([(f, True) for f in floors] if "on" in modes else [])
    for rep in range(repeat):
        for f, signed in floor_kinds:
            load, probe = os.getloadavg()[0], probe_ms()  # shared or slowed, each run says how the machine was
            r = measure_floor(n_sensors, epochs, processes, serialized=f == "serialized", signed_sizes=signed,
                              merged=detect_in_rx)
            runs.append({"kind": f"floor_{f}" + ("_signed" if signed else ""), "epoch_ms_median": r["epoch_ms_median"],
                         "epoch_ms_p90": r["epoch_ms_p90"], "discovery_s": r["discovery_s"], "repetition": rep,
                         "load_1min": load, "probe_ms": probe})
        for mode in modes:
            load, probe = os.getloadavg()[0], probe_ms()
            scenario = load_scenario(None, {**dict(overrides or {}), "n_sensors": n_sensors, "max_epochs": epochs})
            r = launch(scenario,
                       LaunchOptions(lockstep=True, processes=processes, discovery_timeout=300.0,
                                     dds_profile="tuned", auth=mode == "on", detect_in_rx=detect_in_rx))
            if r["reason"] == "interrupted":  # Ctrl-C or SIGTERM reached the launcher: stop measuring
                raise KeyboardInterrupt
            t = r["transport"]
            runs.append({"kind": f"auth_{mode}", "epoch_ms_median": t["epoch_ms_median"],
                         "epoch_ms_p90": t["epoch_ms_p90"], "cycle_ms_median": t["epoch_cycle_ms_median"], "discovery_s": t["discovery_s"],
                         "epochs": r["epochs"], "wall_s": r["wall_s"], "reason": r["reason"],
                         "dds_profile": r["launch"]["dds_profile"], "repetition": rep, "load_1min": load,
                         "probe_ms": probe})

    def median(kind: str, key: str = "epoch_ms_median") -> float | None:
        values = [r[key] for r in runs if r["kind"] == kind and r[key] is not None]
        return float(np.median(values)) if values else None  # no cycle in a mission without a leg

    # What ran: the floors ``epochs`` epochs each; the missions under max_epochs = ``epochs``, which the
    # mission checks at its decision points (the leg in progress runs to its end: N = 150, 60 -> 70 epochs).
    out: dict[str, Any] = {"n_sensors": n_sensors, "epochs": epochs, "processes": processes, "repeat": repeat,
                           "detect_in_rx": detect_in_rx, "floor_epochs": epochs, "mission_max_epochs": epochs,
                           "mission_epochs": [r["epochs"] for r in runs if "epochs" in r]}
    for f, signed in floor_kinds:
        kind = f"floor_{f}" + ("_signed" if signed else "")
        out[f"{kind}_epoch_ms"] = median(kind)
    for mode in modes:
        out[f"mission_epoch_ms_auth_{mode}"] = median(f"auth_{mode}")
        # Start to start of consecutive epochs: the span above plus the world's own work per epoch.
        out[f"mission_cycle_ms_auth_{mode}"] = median(f"auth_{mode}", "cycle_ms_median")
        for f in floors:
            out[f"ratio_auth_{mode}_to_{f}"] = out[f"mission_epoch_ms_auth_{mode}"] / out[f"floor_{f}_epoch_ms"]
            if mode == "on":  # the same messages, byte for byte in size
                out[f"ratio_auth_on_to_{f}_signed"] = out["mission_epoch_ms_auth_on"] / out[f"floor_{f}_signed_epoch_ms"]
    # The keys of the single-mission report that swarmnav.bench.suite prints: the first mode of each.
    out["mission_epoch_ms"] = out[f"mission_epoch_ms_auth_{modes[0]}"]
    out["floor_epoch_ms"] = out[f"floor_{floors[0]}_epoch_ms"]
    out["ratio"] = out["mission_epoch_ms"] / out["floor_epoch_ms"]
    out["runs"] = runs
    return out


def measure_faults(seeds: Sequence[int], losses: Sequence[float], fails: Sequence[float], *, processes: int = 2,
                   dead_after: float = 2.0, failure_epoch: int = 20, progress: Any = None) -> dict[str, Any]:
    """Success of lockstep ROS missions under packet loss and real sensor crashes (see the module docstring).

    Returns
    -------
    dict
        ``runs`` (one row per mission: p, f, seed, ROS and in-process outcome, epochs, dead sensors, wall
        seconds), ``summary`` (per (p, f): successes of each), ``total_s``.
    """
    from swarmnav.launch.launcher import LaunchOptions, launch
    from world_sim.mission.runner import run_mission
    from world_sim.sim.scenario import Scenario

    t_all = time.perf_counter()
    runs = []
    for p in losses:
        for f in fails:
            for seed in seeds:
                s = Scenario(seed=int(seed), packet_loss=float(p), failure_fraction=float(f),
                             failure_epoch=failure_epoch)
                ref = run_mission(s)
                t0 = time.perf_counter()
                r = launch(s, LaunchOptions(lockstep=True, processes=processes, failures="crash",
                                            dead_after=dead_after))
                row = {"p": p, "f": f, "seed": int(seed), "ros_success": r["success"], "ros_reason": r["reason"],
                       "ros_epochs": r["epochs"], "ros_wall_s": time.perf_counter() - t0,
                       "dead": r["transport"]["dead_total"], "lost_deliveries": r["lost_deliveries"],
                       "rejected": int(sum(v for k, v in r["security"]["total"].items() if k.startswith("rejected_"))),
                       "run_success": ref["success"], "run_epochs": ref["epochs"]}
                runs.append(row)
                if progress is not None:
                    progress(row)
    summary = []
    for p in losses:
        for f in fails:
            mine = [r for r in runs if r["p"] == p and r["f"] == f]
            summary.append({"p": p, "f": f, "missions": len(mine), "ros_success": sum(r["ros_success"] for r in mine),
                            "run_success": sum(r["run_success"] for r in mine)})
    return {"runs": runs, "summary": summary, "total_s": time.perf_counter() - t_all}


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav.bench.ros_epoch", description=__doc__.split("\n\n")[0])
    p.add_argument("--sensors", default="150", metavar="N[,N...]",
                   help="sensors; a list (150,1000,...) or --discovery runs the scaling table "
                        "(swarmnav.bench.ros_scale)")
    p.add_argument("--discovery", choices=("simple", "server", "both"), default=None,
                   help="the scaling table under simple discovery, a Fast DDS Discovery Server, or both")
    p.add_argument("--floor-max", type=int, default=None, metavar="N",
                   help="the scaling table: no floor above N sensors (its hub of 3N endpoints is slow to set up)")
    p.add_argument("--max-epochs", type=int, default=600,
                   help="the scaling table's missions: max_epochs (default 600, the scenario's; checked at "
                        "decision points, so a capped mission may run a few epochs more)")
    p.add_argument("--epochs", type=int, default=60,
                   help="epochs of each floor, and the missions' max_epochs (checked at decision points: a "
                        "mission may run a few more, which the report gives as mission_epochs)")
    p.add_argument("--processes", type=int, default=2)
    p.add_argument("--auth", choices=("on", "off", "both"), default="both",
                   help="missions with signed messages, unsigned, or both (default)")
    p.add_argument("--floor", choices=("string", "serialized", "both"), default="both",
                   help="the floor publishes String objects, serialized bytes, or both (default)")
    p.add_argument("--repeat", type=int, default=1, help="interleaved repetitions of floors and missions")
    p.add_argument("--rows", metavar="FILE", default=None,
                   help="append the epoch report as one JSON line here (docs/sweeps/ros_ratio.jsonl)")
    p.add_argument("--label", default="", help="--rows: what the row measured (e.g. the tree and its commit)")
    p.add_argument("--detect-in-rx", choices=("off", "on", "both"), default="on",
                   help="missions with the detection inside the rx (on, launch's default) or the two-message "
                        "transport (off, launch --no-detect-in-rx), and floors of the same messages; the "
                        "scaling table takes both (a row each)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario key of the missions (repeatable), e.g. rbf_smoothing=auto")
    p.add_argument("--realtime", action="store_true",
                   help="missions on the clock (no lockstep) per N: missed and late tx, epoch rate and jitter, "
                        "CPU per process, the largest N that keeps up (swarmnav.bench.ros_realtime)")
    p.add_argument("--rate", type=float, default=10.0, help="--realtime: epochs per second (default 10)")
    p.add_argument("--max-missed", type=float, default=0.05,
                   help="--realtime: the fraction of missed tx that still keeps up (default 0.05)")
    p.add_argument("--seed", type=int, default=None, help="--realtime: the missions' seed (default the scenario's)")
    p.add_argument("--floor-only", action="store_true",
                   help="--realtime: the floors alone, no mission (what this machine's rclpy keeps up with)")
    p.add_argument("--merged", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--serialized", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--tagged", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--faults", action="store_true", help="success rate under packet loss and sensor crashes")
    p.add_argument("--seeds", type=int, default=5, help="--faults: seeds 0..S-1 per setting (default 5)")
    p.add_argument("--loss", default="0,0.3", help="--faults: packet loss values (default 0,0.3)")
    p.add_argument("--fail", default="0,0.3", help="--faults: crash fractions (default 0,0.3)")
    p.add_argument("--floor-worker", metavar="IDS", help=argparse.SUPPRESS)
    p.add_argument("--domain-id", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--tx-bytes", type=int, default=PLAIN_BYTES[2], help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.floor_worker:
        from msgs_json.ids import parse_ids

        return floor_worker(parse_ids(args.floor_worker), args.domain_id, args.parent_pid, args.serialized,
                            args.tx_bytes, args.merged, args.tagged)
    try:
        sizes = [int(v) for v in args.sensors.split(",") if v.strip()]
        if not sizes or min(sizes) < 1:
            raise ValueError
    except ValueError:
        p.error(f"--sensors: expected positive integers separated by commas, got {args.sensors!r}")
    if args.rows is not None and not Path(args.rows).resolve().parent.is_dir():
        p.error(f"--rows: the directory of {args.rows} does not exist")
    try:
        from world_sim.sim.scenario import ScenarioError, load_scenario, parse_overrides

        overrides = parse_overrides(args.overrides)
        load_scenario(None, overrides)  # a bad value is one line now, not a traceback in the first mission
    except ScenarioError as exc:
        p.error(f"--set: {exc}")
    if args.floor_only and not args.realtime:
        p.error("--floor-only: only with --realtime")
    if args.realtime:
        if not args.rate > 0:
            p.error(f"--rate: must be > 0, got {args.rate}")
        if not 0 <= args.max_missed <= 1:
            p.error(f"--max-missed: must be in [0, 1], got {args.max_missed}")
        if args.detect_in_rx == "both":
            p.error("--detect-in-rx both: not with --realtime")
        from swarmnav.bench.ros_realtime import realtime_table

        report = realtime_table(sizes, floor={"both": ("serialized", "string")}.get(args.floor, (args.floor,)),
                                mission=not args.floor_only, rate_hz=args.rate, epochs=args.epochs,
                                processes=args.processes,
                                auth=args.auth != "off", detect_in_rx=args.detect_in_rx == "on",
                                overrides=overrides, seed=args.seed, max_missed=args.max_missed)
        print(json.dumps(report, indent=1))
        if args.rows is not None:
            with open(args.rows, "a") as fh:
                fh.write(json.dumps({"label": args.label, "kind": "realtime", **report}) + "\n")
        return 0
    if len(sizes) > 1 or args.discovery is not None:
        from swarmnav.bench.ros_scale import main_scale

        return main_scale(sizes, args.discovery or "simple", epochs=args.max_epochs, processes=args.processes,
                          floor_max=args.floor_max, detect_in_rx=args.detect_in_rx)
    args.sensors = sizes[0]
    if args.faults:
        r = measure_faults(range(args.seeds), _floats(args.loss), _floats(args.fail),
                           progress=lambda row: print(json.dumps(row), file=sys.stderr, flush=True))
        print(json.dumps({k: r[k] for k in ("summary", "total_s")}, indent=1))
        return 0
    if args.detect_in_rx == "both":
        p.error("--detect-in-rx both: only with the scaling table (--sensors a list or --discovery)")
    report = measure_ros_epoch(args.sensors, args.epochs, args.processes, auth=args.auth, floor=args.floor,
                               repeat=args.repeat, detect_in_rx=args.detect_in_rx == "on", overrides=overrides)
    print(json.dumps(report, indent=1))
    if args.rows is not None:
        with open(args.rows, "a") as fh:
            fh.write(json.dumps({"label": args.label, **report}) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
