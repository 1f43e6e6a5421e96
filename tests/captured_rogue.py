"""A captured sensor: a rogue node holding sensor 5's topic keys (and nothing else) attacks a real launch.

Least privilege means a node holds only the keys of its own topics (:mod:`msgs_json.keys`). This is the test
of what that buys: a rogue process that has everything a captured sensor 5 has -- its key file, made with
``swarmnav keygen --for sensor:5 --master swarm.key`` -- signs with those keys

- a tx *as sensor 7* on sensor 7's topic (``tx_as_7``) and on its own topic (``tx_as_7_on_own_topic``,
  a valid MAC: the world refuses a tx that names another sender than its topic's),
- an rx and a detect to sensor 7 (``rx_to_7``, ``detect_to_7``),
- a ``robot/neighbours`` (to the navigator) and a ``robot/cmd`` (to the world),

one of each every ``--period`` seconds from the mission's second epoch to its end. The receivers count what they
drop by reason; the rogue counts what it sent. The launch runs a scenario whose one insider is sensor 5 (the
captured node lies as itself, which is all its keys allow), so the mission must equal ``run_mission`` of the same
scenario: sensor 5's own belief is an insider's, everything else is untouched.

    python -m tests.captured_rogue            # runs the launch and prints the counts (PYTHONPATH = the tree)
    python -m tests.captured_rogue --rogue --domain D --keys s5.key   # the rogue alone (the launch starts it)
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CAPTURED, VICTIM = 5, 7
#: kind -> (receiver, the reason it counts the rogue's message under).
KINDS = {
    "tx_as_7": ("world", "tx:forged"),
    "tx_as_7_on_own_topic": ("world", "tx:sender"),
    "rx_to_7": ("sensors", "rx:forged"),
    "detect_to_7": ("sensors", "detect:forged"),
    "neighbours": ("navigator", "neighbours:forged"),
    "cmd": ("world", "cmd:forged"),
}


def scenario() -> Any:
    """40 sensors; seed 34 makes sensor 5 the one insider (``insiders=1``, checked by :func:`experiment`)."""
    from world_sim.sim.scenario import Scenario

    return Scenario(n_sensors=40, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=120,
                    plan_iterations=500, d_bar=6, robot_range=100.0, seed=34, insiders=1)


# ----------------------------------------------------------------------------- the rogue process
def rogue_main(domain: int, keys_path: str, period: float, seconds: float) -> int:
    """Attack with sensor 5's keys until the world announces the end; print what was sent as JSON."""
    import signal

    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from msgs_json.auth import sign
    from msgs_json.keys import load_key
    from msgs_json.ros import LATCHED_QOS, SENSOR_QOS, spin_until
    from msgs_json.topics import CMD, EPOCH, NEIGHBOURS, sensor_topic
    from msgs_json.wire import topic_key

    keys = load_key(keys_path)  # sensor 5's, and only those: the loader of every node
    own = {leaf: topic_key(keys, sensor_topic(CAPTURED, leaf)) for leaf in ("tx", "rx", "detect")}
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, f: stop.append(s))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("rogue_sensor_5", context=ctx, start_parameter_services=False, enable_rosout=False)
    topics = {"tx_as_7": sensor_topic(VICTIM, "tx"), "tx_as_7_on_own_topic": sensor_topic(CAPTURED, "tx"),
              "rx_to_7": sensor_topic(VICTIM, "rx"), "detect_to_7": sensor_topic(VICTIM, "detect"),
              "neighbours": NEIGHBOURS, "cmd": CMD}
    pubs = {kind: node.create_publisher(String, t, LATCHED_QOS if t.startswith("robot/") else SENSOR_QOS)
            for kind, t in topics.items()}
    sent = dict.fromkeys(KINDS, 0)
    epoch = [0]

    def on_epoch(msg: Any) -> None:
        try:
            m = json.loads(msg.data)
            epoch[0] = int(m["epoch"])
        except (ValueError, KeyError, TypeError):
            return
        if m.get("done"):
            stop.append(0)

    node.create_subscription(String, EPOCH, on_epoch, LATCHED_QOS)

    def forge(kind: str, k: int) -> str:
        nonce = secrets.token_hex(8)
        if kind in ("tx_as_7", "tx_as_7_on_own_topic"):
            return sign(own["tx"], "belief", {"sender": VICTIM, "epoch": k, "belief": 1.0},
                        sender=f"sensor_{VICTIM}.{nonce[:8]}", epoch=k)
        if kind == "rx_to_7":
            return sign(own["rx"], "rx", {"epoch": k, "messages": [{"sender": CAPTURED, "belief": 1.0}]},
                        sender="world_sim", epoch=k)
        if kind == "detect_to_7":
            return sign(own["detect"], "detect", {"epoch": k, "detected": True}, sender="world_sim", epoch=k)
        if kind == "neighbours":
            return sign(own["tx"], "neighbours", {"epoch": k, "pose": [0.0, 0.0, 0.0],
                                                  "sensors": [{"rel": [10.0, 0.0], "belief": 1.0}]},
                        sender="world_sim", epoch=k)
        return sign(own["tx"], "cmd", {"epoch": k, "plan_id": 99, "controls": [[10.0, 0.5, 5.0]],
                                       "waypoint": [0.0, 0.0], "waypoint_belief": 1.0, "plan_exact": True},
                    sender="robot_navigator", epoch=k)

    matched = [False]

    def attack() -> None:
        if not matched[0] and all(p.get_subscription_count() >= 1 for p in pubs.values()):
            matched[0] = True
            print("matched", flush=True)  # every topic it attacks has its real subscriber by now
        k = epoch[0]
        if k < 2 or stop:  # epoch 1 is held until "matched": receivers that do not spin would drop latched samples
            return
        for kind, pub in pubs.items():
            # The signed epoch is the world's current one: a later one would be refused as a future epoch
            # before its MAC mattered, and an earlier one as stale.
            pub.publish(String(data=forge(kind, k)))
            sent[kind] += 1

    node.create_timer(period, attack)
    executor = EventsExecutor(context=ctx)
    executor.add_node(node)
    print("ready", flush=True)
    end = time.monotonic() + seconds
    spin_until(executor, context=ctx, stop=lambda: bool(stop) or time.monotonic() > end)
    print(json.dumps(sent), flush=True)
    rclpy.shutdown(context=ctx)
    return 0


# ----------------------------------------------------------------------------- the experiment
def experiment(workdir: str | os.PathLike[str], *, domain: int, processes: int = 2, period: float = 0.1) -> dict:
    """Run ``run_mission`` and the attacked launch of :func:`scenario`; return counts and the comparison.

    Returns
    -------
    dict
        ``kinds``: kind -> {receiver, reason, sent, rejected}; ``equal``: result key -> bool; ``trace_equal``;
        ``reasons``: each receiver's rejection reasons; ``insider``: the scenario's insider ids.
    """
    from swarmnav.cli import main as cli
    from world_sim.mission.results import read_trace
    from world_sim.mission.runner import run_mission
    from swarmnav.launch.launcher import LaunchOptions, launch
    from world_sim.sim.setup import setup_mission

    work = Path(workdir)
    s = scenario()
    insider = setup_mission(s).world.insider_ids.tolist()
    ref = run_mission(s, trace_path=str(work / "ref.jsonl"))
    master, mine = work / "swarm.key", work / "s5.key"
    for argv in (["keygen", "--out", str(master)],
                 ["keygen", "--for", f"sensor:{CAPTURED}", "--master", str(master), "--out", str(mine)]):
        if cli(argv) != 0:
            raise RuntimeError(f"swarmnav {' '.join(argv)} failed")
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    rogue = subprocess.Popen([sys.executable, "-m", "tests.captured_rogue", "--rogue", "--domain", str(domain),
                              "--keys", str(mine), "--period", str(period)], cwd=ROOT, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def hold_until_matched(p: dict) -> None:
        # The world stalls at its first epoch (lockstep does not mind) until DDS has matched the rogue with
        # every receiver, so the attack reaches them all however fast the mission is.
        if p["epoch"] == 1:
            if rogue.stdout.readline().strip() != "matched":
                raise RuntimeError("the rogue did not match its receivers")
            time.sleep(0.5)

    try:
        if rogue.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the rogue did not start: {rogue.stderr.read()}")
        # The two-message transport: the detect topics exist, so every kind the rogue forges has its receiver
        # (with the detection inside the rx, the default, there is no detect topic to attack).
        got = launch(s, LaunchOptions(lockstep=True, processes=processes, domain_id=domain, key_file=str(master),
                                      detect_in_rx=False),
                     trace=str(work / "ros.jsonl"), progress=hold_until_matched)
        out, _ = rogue.communicate(timeout=30)  # it stops when the world announces the end
    finally:
        if rogue.poll() is None:
            rogue.kill()
    sent = json.loads(out.strip().splitlines()[-1])
    sec = got["security"]
    kinds = {kind: {"receiver": who, "reason": reason, "sent": sent[kind],
                    "rejected": int(sec[who]["reasons"].get(reason, 0))} for kind, (who, reason) in KINDS.items()}
    compared = ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory",
                "controls", "first_aware_epoch", "messages", "deliveries", "path_length")
    return {"insider": insider, "kinds": kinds, "equal": {k: got[k] == ref[k] for k in compared},
            "trace_equal": read_trace(work / "ros.jsonl") == read_trace(work / "ref.jsonl"),
            "reasons": {who: sec[who]["reasons"] for who in ("world", "navigator", "sensors")},
            "success": got["success"], "epochs": got["epochs"], "key_source": sec["key"]["source"]}


def table(result: dict) -> str:
    """The counts as a markdown table, and the comparison with ``run_mission``."""
    rows = ["| forgery | receiver | counted as | sent | rejected | rejected / sent |", "|---|---|---|---:|---:|---:|"]
    for kind, c in result["kinds"].items():
        share = f"{100 * c['rejected'] / c['sent']:.1f} %" if c["sent"] else "n/a"
        rows.append(f"| {kind} | {c['receiver']} | `{c['reason']}` | {c['sent']} | {c['rejected']} | {share} |")
    same = all(result["equal"].values()) and result["trace_equal"]
    rows.append("")
    rows.append("every reason each receiver dropped a message for: "
                + "; ".join(f"{who} {dict(r)}" for who, r in result["reasons"].items()))
    rows.append(f"insider (the captured sensor): {result['insider']}; mission: success={result['success']} "
                f"epochs={result['epochs']}; results and trace equal to run_mission: {same}"
                + ("" if same else f" (differ: {[k for k, v in result['equal'].items() if not v]})"))
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tests.captured_rogue", description=__doc__.split("\n\n")[0])
    p.add_argument("--rogue", action="store_true", help="be the rogue process (the experiment starts it)")
    p.add_argument("--domain", type=int, default=None, help="ROS domain (default: a fresh one)")
    p.add_argument("--keys", default=None, help="--rogue: the captured sensor's key file")
    p.add_argument("--period", type=float, default=0.1, help="seconds between two rounds of forgeries")
    p.add_argument("--seconds", type=float, default=180.0, help="--rogue: give up after this long")
    args = p.parse_args(argv)
    if args.rogue:
        if args.domain is None or args.keys is None:
            p.error("--rogue needs --domain and --keys")
        return rogue_main(args.domain, args.keys, args.period, args.seconds)
    from tests.support import fresh_domain_id

    with tempfile.TemporaryDirectory(prefix="swarmnav-captured-") as work:
        result = experiment(work, domain=fresh_domain_id() if args.domain is None else args.domain,
                            period=args.period)
    print(table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
