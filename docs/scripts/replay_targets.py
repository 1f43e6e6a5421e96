"""Record K = 3 moving-target missions as bags, replay each from its bag alone, and compare with the run.

    PYTHONPATH=. python docs/scripts/replay_targets.py [--seeds N] [--jobs J]

For each target motion (random_walk, heading) and speed (2, 20): seeds 0 .. N-1 of the mission of
docs/RESULTS.md ("Do several moving targets survive the recorder?"), each run with ``--bag`` and then
``replay``-ed (:func:`world_sim.record.replay.replay_results`); a mission agrees when the replay's success,
epochs, per-target visits (epoch, path length, position) and trajectory positions equal the run's exactly
(headings to 1e-12: they pass through quaternions). Prints one line per row and exits 1 if any disagrees.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

THREE = ((400.0, 200.0), (100.0, 400.0), (300.0, 450.0))
ROWS = [(motion, speed) for motion in ("random_walk", "heading") for speed in (2.0, 20.0)]


def _one(job: tuple[str, float, int]) -> tuple[str, float, int, bool, bool]:
    from world_sim.mission.runner import run_mission
    from world_sim.record.replay import BagError, read_bag, replay_results
    from world_sim.sim.scenario import Scenario

    motion, speed, seed = job
    s = Scenario(targets=THREE, target_speed=speed, target_motion=motion, seed=seed)
    with tempfile.TemporaryDirectory() as d:
        run = json.loads(json.dumps(run_mission(s, bag_path=str(Path(d) / "bag"))))
        try:
            got = replay_results(*read_bag(Path(d) / "bag"))
        except BagError as exc:
            print(f"{motion} {speed:g} seed {seed}: {exc}", file=sys.stderr)
            return motion, speed, seed, bool(run["success"]), False
    same = all(got[k] == run[k] for k in ("success", "epochs", "targets", "targets_visited", "path_length"))
    a, b = np.asarray(got["trajectory"]), np.asarray(run["trajectory"])
    same = same and a.shape == b.shape and np.array_equal(a[:, :2], b[:, :2]) and \
        bool(np.allclose(a[:, 2], b[:, 2], atol=1e-12, rtol=0))
    return motion, speed, seed, bool(run["success"]), same


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--jobs", type=int, default=2)
    a = p.parse_args(argv)
    jobs = [(m, v, seed) for m, v in ROWS for seed in range(a.seeds)]
    with ProcessPoolExecutor(a.jobs) as pool:
        out = list(pool.map(_one, jobs))
    bad = 0
    print("| target_motion | target_speed | bags | successful | replay equals run |\n|---|---|---|---|---|")
    for m, v in ROWS:
        mine = [r for r in out if r[0] == m and r[1] == v]
        agree = sum(r[4] for r in mine)
        bad += len(mine) - agree
        print(f"| {m} | {v:g} | {len(mine)} | {sum(r[3] for r in mine)} | {agree} of {len(mine)} |")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
