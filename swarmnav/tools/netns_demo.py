"""A mission on three hosts (network namespaces, :mod:`swarmnav.tools.netns`): the launch on one, workers on two.

    python -m swarmnav.tools.netns_demo [--sensors 150] [--seed 0] [--split 75] [--link-down 10:8] [--dead-after 3]

The launch (``--lockstep --workers remote``) runs on host ``world``; ``swarmnav worker`` hosts sensors
``0..split-1`` on ``hosta`` and the rest on ``hostb``; all three share a key file (the file system is shared,
the network and shared memory are not). Without ``--link-down`` it prints whether the mission equals
``swarmnav run`` (results and trace). ``--link-down K:S`` takes ``hostb``'s link down once the trace has K
epochs and brings it up S seconds later: the world marks its sensors dead after ``--dead-after`` seconds and
goes on; what the sensors do when they are back is in the world's ``ignored["tx:dead"]``. Needs root.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from swarmnav.tools.netns import NetnsHosts, namespaces_unavailable

__all__ = ["three_host_mission", "main"]

_ROOT = str(Path(__file__).resolve().parents[2])
#: Any domain: each run has a network of its own, which no other ROS system is on.
_DOMAIN = 42


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "FASTRTPS_", "FASTDDS_"))}
    env["PYTHONPATH"] = _ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _lines(path: Path) -> int:
    try:
        return len(path.read_text().splitlines())
    except OSError:
        return 0


def three_host_mission(sets: list[str], *, n_sensors: int, split: int, out_dir: str | Path,
                       link_down: tuple[int, float] | None = None, dead_after: float = 10.0,
                       timeout: float = 300.0) -> dict[str, Any]:
    """Run one lockstep mission across hosts ``world``, ``hosta`` (ids < ``split``) and ``hostb``.

    Parameters
    ----------
    sets : list of str
        Scenario arguments given alike to the launch and the workers (``--set k=v``, ``--seed S``).
    n_sensors, split : int
        The scenario's size and the first id of ``hostb``.
    out_dir : path
        results.json, trace.jsonl, the key and every process's log go here.
    link_down : (int, float), optional
        Once the trace holds this many epochs, ``hostb``'s link goes down for this many seconds.
    dead_after, timeout : float
        The launch's ``--dead-after``; seconds to wait for the launch to end.

    Returns
    -------
    dict
        ``results`` (results.json), ``hosts`` (name -> address, sensors), ``exit`` (name -> status),
        ``logs`` (name -> stderr), ``link`` (when the link went down and up, epochs in the trace then).
    """
    from msgs_json import write_key

    if not 0 < split < n_sensors:
        raise ValueError(f"split: must be in 1..{n_sensors - 1}, got {split}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    key, trace, results = out / "swarm.key", out / "trace.jsonl", out / "results.json"
    if key.exists():
        key.unlink()
    write_key(key)
    py = [sys.executable, "-m", "swarmnav.cli"]
    common = [*sets, "--set", f"n_sensors={n_sensors}", "--key", str(key), "--domain-id", str(_DOMAIN)]
    ids = {"hosta": f"0-{split - 1}", "hostb": f"{split}-{n_sensors - 1}"}
    info: dict[str, Any] = {"link": None}
    with NetnsHosts(("world", "hosta", "hostb")) as net:
        logs = {name: open(out / f"{name}.log", "w") for name in net.hosts}
        try:
            procs = {"world": net.start("world", [*py, "launch", "--lockstep", "--workers", "remote", "--quiet",
                                                  "--dead-after", str(dead_after), "--out", str(results),
                                                  "--trace", str(trace), *common],
                                        env=_env(), stdout=logs["world"], stderr=logs["world"])}
            for name in ("hosta", "hostb"):
                procs[name] = net.start(name, [*py, "worker", "--ids", ids[name], "--world-gone", "15", *common],
                                        env=_env(), stdout=logs[name], stderr=logs[name])
            if link_down is not None:
                info["link"] = _take_link_down(net, procs["world"], trace, *link_down)
            codes = {"world": procs["world"].wait(timeout=timeout)}
            for name in ("hosta", "hostb"):
                codes[name] = procs[name].wait(timeout=60)
        finally:
            for fh in logs.values():
                fh.close()
        info["hosts"] = {name: {"address": h.address, "netns": h.netns, "sensors": ids.get(name, "world, navigator"),
                                **net.traffic(name)} for name, h in net.hosts.items()}
        info["subnet"] = net.subnet
    info["exit"] = codes
    info["logs"] = {name: (out / f"{name}.log").read_text() for name in codes}
    info["results"] = json.loads(results.read_text()) if results.exists() else None
    info["trace"] = str(trace)
    return info


def _take_link_down(net: NetnsHosts, world: Any, trace: Path, after: int, down_s: float) -> dict[str, Any]:
    """hostb's link down once ``trace`` holds ``after`` epochs (its header aside), up ``down_s`` s later."""
    while _lines(trace) < after + 1:
        if world.poll() is not None:
            return {"down_at_epoch": None}
        time.sleep(0.02)
    net.link("hostb", up=False)
    t0, epoch_down = time.monotonic(), _lines(trace) - 1
    while time.monotonic() - t0 < down_s and world.poll() is None:
        time.sleep(0.05)
    epoch_up = _lines(trace) - 1
    net.link("hostb", up=True)
    return {"down_at_epoch": epoch_down, "up_at_epoch": epoch_up, "down_s": time.monotonic() - t0,
            "mission_over_before_up": world.poll() is not None}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav.tools.netns_demo", description=__doc__.split("\n\n")[0])
    p.add_argument("--sensors", type=int, default=150)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-epochs", type=int, default=600)
    p.add_argument("--split", type=int, default=None, help="first sensor id on hostb (default N/2)")
    p.add_argument("--link-down", default=None, metavar="K:S", help="hostb's link down after K epochs, for S s")
    p.add_argument("--dead-after", type=float, default=3.0)
    p.add_argument("--out-dir", default=None)
    args = p.parse_args(argv)
    reason = namespaces_unavailable()
    if reason is not None:
        print(f"netns: {reason}", file=sys.stderr)
        return 2
    link = None
    if args.link_down:
        try:
            k, s = args.link_down.split(":")
            link = (int(k), float(s))
        except ValueError:
            print(f"netns: --link-down: expected K:S, e.g. 10:8, got {args.link_down!r}", file=sys.stderr)
            return 2
    out_dir = args.out_dir or tempfile.mkdtemp(prefix="swarmnav-netns-")
    sets = ["--seed", str(args.seed), "--set", f"max_epochs={args.max_epochs}"]
    split = args.split or args.sensors // 2
    info = three_host_mission(sets, n_sensors=args.sensors, split=split, out_dir=out_dir, link_down=link,
                              dead_after=args.dead_after)
    print(f"subnet {info['subnet']}; output in {out_dir}")
    for name, h in info["hosts"].items():
        print(f"  {name:6s} {h['address']:15s} {h['sensors']:18s} exit {info['exit'][name]}  link: "
              f"{h['rx_packets']} packets / {h['rx_bytes']} B in, {h['tx_packets']} / {h['tx_bytes']} B out")
    r = info["results"]
    if r is None:
        print("no results (see the logs)")
        return 1
    t = r["transport"]
    print(f"success={r['success']} reason={r['reason']} epochs={r['epochs']} discovery_s={t['discovery_s']:.1f} "
          f"dead={t['dead_total']} ignored={t['ignored']}")
    if link is not None:
        print(f"link: {info['link']}; dead log: {t['dead']}")
        return 0
    return _compare_with_run(r, info["trace"], args)


def _compare_with_run(r: dict, trace: str, args: argparse.Namespace) -> int:
    from world_sim.mission.results import read_trace
    from world_sim.mission.runner import run_mission
    from world_sim.sim.scenario import Scenario

    with tempfile.TemporaryDirectory() as tmp:
        ref = run_mission(Scenario(n_sensors=args.sensors, seed=args.seed, max_epochs=args.max_epochs),
                          trace_path=f"{tmp}/ref.jsonl")
        same_trace = read_trace(trace) == read_trace(f"{tmp}/ref.jsonl")
    keys = ("success", "reason", "epochs", "waypoints", "trajectory", "controls", "messages", "deliveries")
    differ = [k for k in keys if json.loads(json.dumps(ref[k])) != r[k]]
    print(f"equals swarmnav run: results {'yes' if not differ else f'no ({differ})'}, trace "
          f"{'yes' if same_trace else 'no'}")
    return 0 if not differ and same_trace else 1


if __name__ == "__main__":
    raise SystemExit(main())
