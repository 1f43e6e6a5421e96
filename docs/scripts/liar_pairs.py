"""Which missions of a sweep with insiders had two insiders within R_s of each other, and for how long?

Two insiders within R_s share receivers and are each other's second source (docs/RESULTS.md, "Does trust stop
insiders?"): no trust rule that judges a claim by what one receiver hears can tell them from two detectors. For
each mission of the sweep given (a CSV of ``swarmnav sweep`` over seeds, with ``insider_mode`` and ``insiders``
columns or keys), this steps the mission's world alone (the sensors' walk does not depend on the robot, the
beliefs or the trust rule) for ``--epochs`` epochs and counts those in which some pair of insiders stood within
``sensor_range``; it prints the failures and the successes of the sweep side by side::

    PYTHONPATH=. python docs/scripts/liar_pairs.py docs/sweeps/trust_capped_targets.csv --insider-mode ramp \\
        --insiders 3 --set 'targets=[[400,200],[100,400],[300,450]]' --epochs 300
    PYTHONPATH=. python docs/scripts/liar_pairs.py docs/sweeps/trust_capped_insiders.csv --insider-mode ramp \\
        --insiders 3 --scenario world_sim/scenarios/paper.yaml --epochs 300
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np


def pair_epochs(world, epochs: int) -> int:
    """Of the next ``epochs`` epochs of ``world`` (a :class:`world_sim.sim.world.World`, stepped here), how many
    end with two of its insiders within its scenario's ``sensor_range``."""
    ins = world.insider_ids
    upper = np.triu_indices(ins.size, 1)
    near = 0
    for _ in range(epochs):
        world.step_epoch()
        p = world.positions[ins]
        near += bool((np.linalg.norm(p[:, None] - p[None], axis=2)[upper] < world.scenario.sensor_range).any())
    return near


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from world_sim.sim.scenario import ScenarioError, load_scenario, parse_overrides
    from world_sim.sim.setup import setup_mission

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sweep", help="the sweep's CSV (seed and success columns)")
    p.add_argument("--insider-mode", required=True)
    p.add_argument("--insiders", type=int, required=True)
    p.add_argument("--scenario", default=None, help="the sweep's --scenario file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="the sweep's --set keys")
    p.add_argument("--epochs", type=int, default=300, help="epochs of each mission's world to step")
    a = p.parse_args(argv)
    if a.insiders < 2 or a.epochs < 1:
        p.error("--insiders: must be >= 2 (a pair), --epochs: >= 1")
    try:
        keys = parse_overrides(a.set)
        base = load_scenario(a.scenario, overrides={**keys, "insider_mode": a.insider_mode, "insiders": a.insiders})
    except (ScenarioError, ValueError, TypeError) as e:
        p.error(str(e))
    try:
        with open(a.sweep, newline="") as fh:
            rows = [r for r in csv.DictReader(fh)
                    if r.get("insider_mode", a.insider_mode) == a.insider_mode
                    and int(r.get("insiders", a.insiders)) == a.insiders]
    except (OSError, KeyError, ValueError) as e:
        p.error(f"{a.sweep}: {e}")
    seen = {"0": [], "1": []}
    for r in rows:
        world = setup_mission(base.replace(seed=int(r["seed"]))).world
        seen[r["success"]].append(pair_epochs(world, a.epochs) / a.epochs)
    print(f"| missions of the sweep | n | with a pair of insiders within R_s in the first {a.epochs} epochs "
          "| mean share of those epochs with a pair |")
    print("|---|---|---|---|")
    for name, key in (("failed", "0"), ("succeeded", "1")):
        got = np.asarray(seen[key])
        share = f"{100 * got.mean():.1f} %" if got.size else "–"
        print(f"| {name} | {got.size} | {int((got > 0).sum())} | {share} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
