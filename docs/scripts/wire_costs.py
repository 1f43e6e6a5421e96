"""What one message costs the swarm's nodes on the wire, per step, isolated (µs of CPU per message).

    PYTHONPATH=<tree> python docs/scripts/wire_costs.py                      # the tree's costs, a Markdown table
    python docs/scripts/wire_costs.py --compare TREE_A TREE_B --rounds 3    # two working trees side by side

Each row times what a node does per message at N = 150 (an rx of 5 neighbours, a detect, a tx), signed
(authentication on, the launch's default) and plain: the world signing an epoch's rx and detect as it
publishes them, a sensor verifying and parsing them and signing its tx, the world verifying that tx; then
the steps inside (parsing, the MAC, the fast check, the replay state) and the alternatives measured against
them. Every figure is the fastest of 5 repetitions of 20 000 calls, so it is the step's own cost, not the
machine's load; in a running swarm each costs about 3x more (three busy processes on two cores). With
``--compare`` each tree runs in a process of its own, the trees alternating ``--rounds`` times; each cell is
the fastest over the rounds.
"""

from __future__ import annotations

import argparse
import hashlib
import hmac
import json
import os
import subprocess
import sys
import timeit
from typing import Callable

N_CALLS = 20_000


def _time(fn: Callable[[], object]) -> float:
    return min(timeit.repeat(fn, number=N_CALLS, repeat=5)) / N_CALLS * 1e6


def _stream(make: Callable[[int], bytes], n: int = 6 * N_CALLS) -> Callable[[], bytes]:
    """A fresh message per call (a repeated nonce would be a replay), made before timing."""
    msgs = iter([make(e) for e in range(1, n + 1)])
    return lambda: next(msgs)


def measure() -> dict[str, float]:
    """Row label -> µs per message for the tree on sys.path."""
    import orjson

    from msgs_json.cdr import from_cdr, to_cdr
    from msgs_json.keys import SwarmKey
    from msgs_json.replay import ReplayState
    from msgs_json.schemas import fast_valid
    from msgs_json.wire import Wire, detect_body, rx_body, rx_item

    key = SwarmKey(bytes(range(32)))
    items = [rx_item(j, 0.123456789 * (j + 1) / 7) for j in range(5)]
    out: dict[str, float] = {}
    for signed in (True, False):
        tag = "signed" if signed else "plain"
        world = Wire(key=key if signed else None, sender="world_sim")
        sensor = Wire(key=key if signed else None, sender="sensor_3.0a1b2c3d")
        w_rx, w_det, w_tx = (world.topic(f"sensors/s3/{leaf}") for leaf in ("rx", "detect", "tx"))
        s_rx, s_det, s_tx = (sensor.topic(f"sensors/s3/{leaf}") for leaf in ("rx", "detect", "tx"))
        det_body = detect_body(7, False)
        out[f"world: rx body of 5 beliefs ({tag})"] = _time(lambda: rx_body(7, items))
        out[f"world: sign and serialize an rx ({tag})"] = _time(
            lambda: to_cdr(world.encode_body(w_rx, 7, rx_body(7, items))))
        out[f"world: sign and serialize a detect ({tag})"] = _time(
            lambda: to_cdr(world.encode_body(w_det, 7, det_body)))
        nxt = _stream(lambda e: to_cdr(world.encode_body(w_rx, e, rx_body(e, items))))
        out[f"sensor: verify and parse an rx ({tag})"] = _time(lambda: sensor.decode(s_rx, "rx", nxt()))
        nxt = _stream(lambda e: to_cdr(world.encode_body(w_det, e, detect_body(e, False))))
        out[f"sensor: verify and parse a detect ({tag})"] = _time(lambda: sensor.decode(s_det, "detect", nxt()))
        payload = {"sender": 3, "epoch": 7, "belief": 0.123456789}
        out[f"sensor: sign and serialize its tx ({tag})"] = _time(
            lambda: to_cdr(sensor.encode(s_tx, "belief", payload)))
        nxt = _stream(lambda e: to_cdr(sensor.encode(s_tx, "belief", {"sender": 3, "epoch": e, "belief": 0.5})))
        out[f"world: verify and parse a tx ({tag})"] = _time(
            lambda: world.decode(w_tx, "belief", nxt(), max_epoch=1 << 40))
    # The steps inside, on a signed rx.
    world = Wire(key=key, sender="world_sim")
    raw = to_cdr(world.encode_body(world.topic("sensors/s3/rx"), 7, rx_body(7, items)))
    text = from_cdr(raw)
    data = text.encode("ascii")
    secret = bytes(range(32))
    topic = world.topic("sensors/s3/rx")
    out["  from_cdr (the text of the CDR bytes)"] = _time(lambda: from_cdr(raw))
    out["  orjson.loads"] = _time(lambda: orjson.loads(data))
    out["  json.loads (the strict path's parser)"] = _time(lambda: json.loads(text))
    out["  HMAC-SHA256, pads hashed once per topic, two copies per message"] = _time(lambda: topic.mac(data))
    std = hmac.new(secret, digestmod=hashlib.sha256)

    def std_mac() -> str:
        h = std.copy()
        h.update(data)
        return h.hexdigest()

    out["  HMAC-SHA256, hmac.new once per topic, .copy() per message"] = _time(std_mac)
    out["  HMAC-SHA256, hmac.digest per message"] = _time(lambda: hmac.digest(secret, data, "sha256").hex())
    payload = orjson.loads(data)
    payload.pop("auth")
    out["  fast check of an rx payload"] = _time(lambda: fast_valid("rx", payload))
    state, counter = ReplayState(2), iter(range(1 << 40))
    out["  replay state: admit a new nonce"] = _time(lambda: state.admit("world_sim", next(counter) // 150, "n"
                                                                        + str(next(counter))))
    return out


def table(columns: dict[str, dict[str, float]]) -> str:
    names = list(columns)
    rows = list(next(iter(columns.values())))
    lines = ["| step (µs per message) | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for r in rows:
        lines.append(f"| {r} | " + " | ".join(f"{columns[n].get(r, float('nan')):.2f}" for n in names) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--compare", nargs=2, metavar="TREE", help="two source trees, side by side")
    p.add_argument("--rounds", type=int, default=3, help="--compare: alternations of the two trees")
    p.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.rounds < 1:
        p.error(f"--rounds: must be >= 1, got {args.rounds}")
    if not args.compare:
        costs = measure()
        print(json.dumps(costs) if args.json else table({"µs": costs}))
        return 0
    best: dict[str, dict[str, float]] = {t: {} for t in args.compare}
    for _ in range(args.rounds):
        for tree in args.compare:
            env = dict(os.environ, PYTHONPATH=tree)
            got = json.loads(subprocess.run([sys.executable, __file__, "--json"], env=env, check=True,
                                            stdout=subprocess.PIPE, text=True).stdout)
            for k, v in got.items():
                best[tree][k] = min(v, best[tree].get(k, v))
    print(table(best))
    print(f"\nload average (1, 5, 15 min) at the end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
