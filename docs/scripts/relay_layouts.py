"""Launch layouts side by side: radio relays, discovery protocol and worker processes, at each N.

    PYTHONPATH=. python docs/scripts/relay_layouts.py --sensors 2000 --layouts 0:simple:2,4:server:4 --repeat 2

Each layout ``R:DISCOVERY:P`` is ``swarmnav launch --lockstep --relays R --discovery DISCOVERY --processes P``
of the default scenario at N (``max_epochs`` capped, ``--seed``), run in a process of its own (Fast DDS fixes
the discovery protocol at a process's first participant); the layouts take turns within each repetition,
so a busy spell of the machine falls on all of them. Printed per launch: the 1-minute load at its start,
the world's discovery seconds, the lockstep epoch's median and 90th percentile, the whole launch's seconds
(start to results, teardown included) and the reason it ended; then the medians per layout.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def parse_layout(text: str) -> tuple[int, str, int]:
    relays, discovery, processes = text.split(":")
    if discovery not in ("simple", "server"):
        raise ValueError(f"--layouts: discovery must be simple or server, got {discovery!r}")
    return int(relays), discovery, int(processes)


def one_launch(n: int, layout: tuple[int, str, int], *, max_epochs: int, seed: int) -> dict:
    relays, discovery, processes = layout
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "results.json")
        cmd = [sys.executable, "-m", "swarmnav.cli", "launch", "--lockstep", "--relays", str(relays), "--discovery",
               discovery, "--processes", str(processes), "--set", f"n_sensors={n}", "--set", f"max_epochs={max_epochs}",
               "--seed", str(seed), "--quiet", "--out", out]
        load = os.getloadavg()[0]
        subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        r = json.loads(Path(out).read_text())
    t = r["transport"]
    return {"n": n, "relays": relays, "discovery": discovery, "processes": processes, "load": round(load, 2),
            "discovery_s": t["discovery_s"], "epoch_ms_median": t["epoch_ms_median"], "epoch_ms_p90": t["epoch_ms_p90"],
            "total_s": r["launch"]["total_s"], "epochs": r["epochs"], "reason": r["reason"]}


def _f(value: float | None, digits: int = 1) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sensors", default="2000", help="N[,N...] (default 2000)")
    p.add_argument("--layouts", default="0:simple:2,4:server:4",
                   help="R:DISCOVERY:P[,...]: relays, simple or server, worker processes (default 0:simple:2,4:server:4)")
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--max-epochs", type=int, default=20)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rows", default=None, metavar="FILE", help="also append each launch as a JSON line here")
    args = p.parse_args(argv)
    try:
        sizes = [int(x) for x in args.sensors.split(",")]
        layouts = [parse_layout(x) for x in args.layouts.split(",")]
    except ValueError as exc:
        print(f"relay_layouts: error: {exc}", file=sys.stderr)
        return 2
    rows = []
    print("| N | relays | discovery | processes | load | discovery s | epoch median ms | epoch p90 ms | launch s | ended |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in sizes:
        for _ in range(args.repeat):
            for layout in layouts:
                row = one_launch(n, layout, max_epochs=args.max_epochs, seed=args.seed)
                rows.append(row)
                if args.rows:
                    with open(args.rows, "a") as fh:
                        fh.write(json.dumps(row) + "\n")
                print(f"| {n} | {row['relays']} | {row['discovery']} | {row['processes']} | {row['load']} | "
                      f"{_f(row['discovery_s'])} | {_f(row['epoch_ms_median'])} | {_f(row['epoch_ms_p90'])} | "
                      f"{_f(row['total_s'])} | {row['reason'][:40]} |", flush=True)
    print("\nmedians per layout:")
    for n in sizes:
        for layout in layouts:
            mine = [r for r in rows if r["n"] == n and (r["relays"], r["discovery"], r["processes"]) == layout]
            med = {k: statistics.median([r[k] for r in mine if r[k] is not None] or [float("nan")])
                   for k in ("discovery_s", "epoch_ms_median", "total_s")}
            print(f"  N={n} relays={layout[0]} {layout[1]} P={layout[2]}: discovery {_f(med['discovery_s'])} s, "
                  f"epoch {_f(med['epoch_ms_median'])} ms, launch {_f(med['total_s'])} s ({len(mine)} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
