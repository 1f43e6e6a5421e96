"""The benchmark code runs and reports each figure beside its floor (no timing is asserted)."""

import json

from swarmnav.bench.suite import bench_gossip, bench_ml_waypoint, bench_planning
from swarmnav.cli import main


def test_gossip_bench_reports_figure_floor_and_ratio():
    (row,) = bench_gossip((150,), budget_s=0.2)
    assert row["n"] == 150 and row["epochs"] >= 3
    assert row["sensor_epochs_per_s"] > 0 and row["floor_sensor_epochs_per_s"] > 0
    # The ratio is the median of the interleaved blocks' ratios: inside their range, near the medians' ratio.
    low, high = row["ratio_range"]
    assert row["rounds"] == 5 and low <= row["ratio_to_floor"] <= high
    assert row["ratio_to_fixed_floor"] > 0 and row["fixed_floor_epoch_s"] > 0


def test_planning_bench_compares_with_dubins():
    p = bench_planning(legs=3)
    assert p["legs"] == 3 and p["median_plan_s"] > 0
    # Never shorter than the optimum of the tightest turn; never longer than the raw RRT path.
    assert p["median_length_over_dubins_tightest"] >= 1.0 - 1e-9
    assert p["median_length_over_dubins"] <= p["median_rrt_length_over_dubins"] + 1e-9


def test_ml_bench_times_every_kernel():
    m = bench_ml_waypoint(1, samples=20)
    assert set(m["kernels"]) == {"imq", "gaussian", "tps"} and m["neighbours"] == 20
    assert all(v["median_s"] > 0 for v in m["kernels"].values())
    assert m["median_s"] == m["kernels"]["imq"]["median_s"]


def test_bench_json_output(capsys):
    assert main(["bench", "--only", "gossip", "--sizes", "150", "--budget", "0.2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["machine"]["cpus"] >= 1 and doc["gossip"][0]["n"] == 150


def test_bench_bad_sizes(capsys):
    assert main(["bench", "--sizes", "a,b"]) == 2
    assert "--sizes: expected integers" in capsys.readouterr().err
