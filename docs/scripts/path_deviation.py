"""Deviation of the ML paths (loc_noise d) from the d = 0 path of the same seed, on the paper's surface
(``rbf_smoothing`` 0, pinned: the default is auto)."""
import sys
import numpy as np
from scipy.spatial import cKDTree
from world_sim.sim.scenario import Scenario
from world_sim.mission.runner import run_mission
seeds = range(int(sys.argv[1]))
for d in (5.0, 10.0, 20.0):
    means, maxes = [], []
    for s in seeds:
        a = np.asarray(run_mission(Scenario(seed=s, rbf_smoothing=0.0))['trajectory'])[:, :2]
        b = np.asarray(run_mission(Scenario(seed=s, loc_noise=d, rbf_smoothing=0.0))['trajectory'])[:, :2]
        gap = cKDTree(a).query(b)[0]
        means.append(gap.mean()); maxes.append(gap.max())
    print(f"d={d:g}: mean gap median {np.median(means):.1f}, p90 {np.percentile(means, 90):.1f}; max gap median {np.median(maxes):.1f}")
