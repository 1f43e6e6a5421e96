"""Where and by how much nu_W drops on the seeds whose waypoint beliefs are not monotone.

    PYTHONPATH=. python docs/scripts/monotonicity.py docs/sweeps/theta_kernel.csv

The sweep and these missions are the paper's surface: ``rbf_smoothing`` 0, pinned (the default is auto).
"""
import csv
import sys

import numpy as np

from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import Scenario

rows = [r for r in csv.DictReader(open(sys.argv[1])) if r.get("theta", "0.02") == "0.02"
        and r.get("kernel", "imq") == "imq" and r["monotone"] == "0"]
drops = []
for r in rows:
    res = run_mission(Scenario(seed=int(r["seed"]), rbf_smoothing=0.0))
    wb, d = np.array(res["waypoint_beliefs"]), np.array(res["distance_to_target"])
    drops += [(wb[i], wb[i + 1], d[i]) for i in np.flatnonzero(np.diff(wb) < 0)]
drops = np.array(drops)
rel = (drops[:, 0] - drops[:, 1]) / drops[:, 0]
print(f"{len(rows)} non-monotone seeds, {len(drops)} drops; relative drop median {np.median(rel):.3f}, "
      f"max {rel.max():.3f}; previous waypoint within 90 of the target: {np.mean(drops[:, 2] <= 90):.2f}")
