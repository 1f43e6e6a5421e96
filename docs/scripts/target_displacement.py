"""Median distance a moving target had walked from its start when the robot reached it (K = 1, 100 seeds).

    PYTHONPATH=<tree> python docs/scripts/target_displacement.py

The numbers of docs/RESULTS.md, section on several and moving targets: measured on the paper's surface,
``rbf_smoothing`` 0, pinned here (the default is auto).
"""
import numpy as np
from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import Scenario
from swarmnav.figures.targets import median_interval

for speed in (2.0, 10.0, 20.0):
    moved = []
    for seed in range(100):
        r = run_mission(Scenario(targets=((400.0, 200.0),), target_speed=speed, seed=seed, rbf_smoothing=0.0))
        e = r["targets"][0]
        moved.append(float(np.hypot(*(np.subtract(e["visited_at"], e["start"])))))
    med, lo, hi = median_interval(moved)
    print(f"target_speed {speed:g}: moved {med:.1f} [{lo:.1f}, {hi:.1f}] by its visit (max {max(moved):.1f})", flush=True)
