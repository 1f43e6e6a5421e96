"""What least privilege costs a node's wire: a sensor's messages under the swarm key vs under its own topic keys.

    PYTHONPATH=<tree> python docs/scripts/topic_keys_cost.py [--messages 20000] [--repeat 15]

A sensor's three topics are opened (:meth:`msgs_json.wire.Wire.topic`) and a belief signed and an rx verified
``--messages`` times, with a :class:`~msgs_json.SwarmKey` and with the :class:`~msgs_json.keys.TopicKeys` of that
sensor, interleaved ``--repeat`` times; prints the fastest repetition of each in microseconds per message (the
fastest is the one the machine's other load disturbed least) and the ratio. Both keys must give a topic the same
MAC (the same secret), so after a topic is opened the code path is the same.
"""

from __future__ import annotations

import argparse
import time

from msgs_json import SwarmKey
from msgs_json.keys import keys_for
from msgs_json.wire import Wire

RX = {"epoch": 7, "messages": [{"sender": j, "belief": 0.1 * j} for j in range(6)]}


def _once(key, messages: int) -> tuple[float, float]:
    """(us to open a sensor's 3 topics, us per tx signed + rx verified)."""
    world = Wire(key=SwarmKey(bytes(range(32))), sender="world_sim")
    w_rx = world.topic("sensors/s5/rx")
    t0 = time.perf_counter()
    wire = Wire(key=key, sender="sensor_5.abcd")
    tx, rx = wire.topic("sensors/s5/tx"), wire.topic("sensors/s5/rx")
    wire.topic("sensors/s5/detect")
    t1 = time.perf_counter()
    texts = [world.encode(w_rx, "rx", {**RX, "epoch": e}) for e in range(messages)]
    t2 = time.perf_counter()
    for e, text in enumerate(texts):
        wire.encode(tx, "belief", {"sender": 5, "epoch": e, "belief": 0.25})
        if wire.decode(rx, "rx", text) is None:
            raise RuntimeError("an honest rx was rejected")
    t3 = time.perf_counter()
    return 1e6 * (t1 - t0), 1e6 * (t3 - t2) / messages


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--messages", type=int, default=20000)
    p.add_argument("--repeat", type=int, default=15)
    args = p.parse_args()
    swarm = SwarmKey(bytes(range(32)))
    keys = {"swarm key": swarm, "topic keys": keys_for(swarm, "sensor:5")}
    best = {name: [float("inf"), float("inf")] for name in keys}
    for _ in range(args.repeat):
        for name, key in keys.items():
            open_us, msg_us = _once(key, args.messages)
            best[name] = [min(best[name][0], open_us), min(best[name][1], msg_us)]
    # Same topic secrets: equal MACs for equal input (the nonce differs per Wire, so compare MACs by hand).
    a, b = (Wire(key=k, sender="s").topic("sensors/s5/tx").mac(b"x") for k in keys.values())
    if a != b:
        raise RuntimeError("the topic keys sign differently from the swarm key")
    print("| key | open 3 topics (us) | tx signed + rx verified (us / message) |")
    print("|---|---:|---:|")
    for name, (open_us, msg_us) in best.items():
        print(f"| {name} | {open_us:.1f} | {msg_us:.2f} |")
    ratio = best["topic keys"][1] / best["swarm key"][1]
    print(f"\nper-message ratio topic keys / swarm key: {ratio:.3f} (fastest of {args.repeat} x {args.messages})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
