"""Three liars heard by one receiver: the insiders start as a pack, so that one sensor hears all three.

    PYTHONPATH=<tree> python docs/scripts/insider_pack.py [--seeds 100] [--jobs 2] [--csv PATH]

Random insiders are seldom within one receiver's earshot (within about 2 R_s of each other), so the sweeps of
docs/RESULTS.md measure the pack only where chance puts it. Here the world is the paper's (N = 150, seeds 0..S-1),
and after the world is built its three insiders are moved to within 15 of :data:`PACK` (an empty place 250 away
from the robot's start and 180 from the target); from there they random-walk as every sensor does, apart at
about 5 sqrt(k) each after k epochs, so they stay within one receiver's earshot for the first hundred epochs or
so. Every other stream is the seed's, as in ``swarmnav run``. Prints one row per mode and rule: success with
its Wilson 95 % interval and the median path ratio of the successes.
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing as mp
import sys
from pathlib import Path

import numpy as np

#: Where the pack starts, and the offsets of its three members.
PACK = (250.0, 350.0)
OFFSETS = ((0.0, 0.0), (15.0, 0.0), (0.0, 15.0))
MODES = ("collude", "ramp", "constant")
#: The rules before the robot's dead ends pin them off (dead_end_decisions: 0), as they were measured.
RULES = (("plain", {"robust": False}),
         ("second_source", {"robust": True, "trust": "second_source", "dead_end_decisions": 0}),
         ("heard", {"robust": True, "trust": "heard", "dead_end_decisions": 0}),
         ("capped", {"robust": True, "trust": "capped", "dead_end_decisions": 0}),
         ("capped_dead_ends", {"robust": True, "trust": "capped"}))


def _packed_setup(scenario, **kwargs):
    from world_sim.sim.setup import setup_mission

    setup = setup_mission(scenario, **kwargs)
    ids = setup.world.insider_ids
    setup.world.positions[ids] = np.asarray(PACK) + np.asarray(OFFSETS[: ids.size])
    return setup


def _one(job: tuple[str, str, dict, int]) -> tuple[str, str, int, int, float | None]:
    import world_sim.mission.runner as runner
    from world_sim.sim.scenario import load_scenario

    mode, rule, keys, seed = job
    runner.setup_mission = _packed_setup  # this worker's runner builds the packed world
    paper = Path(__file__).resolve().parents[2] / "world_sim" / "scenarios" / "paper.yaml"
    s = load_scenario(paper, overrides={"insiders": 3, "insider_mode": mode, **keys}, seed=seed)
    r = runner.run_mission(s)
    return mode, rule, seed, int(bool(r["success"])), r.get("path_ratio")


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from swarmnav.tools.sweep_summary import wilson_interval

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=100)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--modes", default=",".join(MODES))
    p.add_argument("--rules", default=",".join(r for r, _ in RULES))
    p.add_argument("--csv", default=None, help="also write one line per mission here")
    a = p.parse_args(argv)
    rules = dict(RULES)
    jobs = [(m, r, rules[r], seed) for m in a.modes.split(",") for r in a.rules.split(",") for seed in range(a.seeds)]
    with mp.get_context("fork").Pool(a.jobs) as pool:
        rows = pool.map(_one, jobs, chunksize=2)
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["insider_mode", "rule", "seed", "success", "path_ratio"])
            w.writerows(rows)
    print("| insider_mode | rule | n | success [95 % CI] | median path ratio |")
    print("|---|---|---|---|---|")
    for m in a.modes.split(","):
        for r in a.rules.split(","):
            got = [x for x in rows if x[0] == m and x[1] == r]
            k = sum(x[3] for x in got)
            lo, hi = (100 * x for x in wilson_interval(k, len(got)))
            ratios = [x[4] for x in got if x[3] and x[4] is not None]
            med = f"{np.median(ratios):.3f}" if ratios else "–"
            print(f"| {m} | {r} | {len(got)} | {100 * k / len(got):.0f} % [{lo:.1f}, {hi:.1f}] | {med} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
