"""Sweeps: the grid, resumption after a kill, the summary statistics."""

import csv

import pytest
from numpy.testing import assert_allclose

from world_sim.sim.scenario import Scenario, ScenarioError
from world_sim.tools.sweep import grid_points, parse_params, summarise, sweep_grid, wilson_interval

BASE = Scenario(max_epochs=250)


def test_parse_params_and_grid():
    params = parse_params(["theta=0.02,0.2", "kernel=imq,tps", "obstacles=[[200,150,30]];[]"])
    assert params["obstacles"] == ["[[200,150,30]]", "[]"]
    points = grid_points(BASE, params)
    assert len(points) == 8
    assert {p[1].theta for p in points} == {0.02, 0.2}


@pytest.mark.parametrize("items, match", [
    (["theta"], r"--param 'theta': expected key=value1,value2"),
    (["thetta=1"], "thetta: unknown scenario key"),
    (["theta=1,2", "theta=3"], None),
])
def test_parse_errors(items, match):
    if match is None:
        with pytest.raises(ScenarioError, match="--param theta: given twice"):
            parse_params(items)
    else:
        with pytest.raises(ScenarioError, match=match):
            parse_params(items)


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(99, 100)
    assert_allclose([lo, hi], [0.9455, 0.9982], atol=5e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_sweep_resumes_after_a_torn_line(tmp_path):
    out = tmp_path / "s.csv"
    params = {"theta": ["0.2", "0.8"]}
    rows = sweep_grid(BASE, params, seeds=range(2), out=out, progress=False)
    assert len(rows) == 4
    text = out.read_text().splitlines(keepends=True)
    # Simulate a kill: the last row half written, another row missing.
    out.write_text("".join(text[:-2]) + text[-2][:7])
    again = sweep_grid(BASE, params, seeds=range(2), out=out, progress=False)
    assert len(again) == 4
    assert sorted((r["theta"], r["seed"]) for r in again) == sorted((r["theta"], r["seed"]) for r in rows)
    # Rows kept from the first run are unchanged; re-run rows are identical (same seed, same mission).
    assert [r["epochs"] for r in again] == [r["epochs"] for r in rows]
    with open(out) as fh:
        assert len(list(csv.reader(fh))) == 5


def test_sweep_refuses_a_csv_of_other_columns(tmp_path):
    out = tmp_path / "s.csv"
    out.write_text("a,b\n1,2\n")
    with pytest.raises(ScenarioError, match="holds a sweep over other columns"):
        sweep_grid(BASE, {"theta": ["0.2"]}, seeds=[0], out=out, progress=False)


def test_parallel_equals_serial(tmp_path):
    params = {"kernel": ["imq", "gaussian"]}
    a = sweep_grid(BASE, params, seeds=range(2), out=tmp_path / "a.csv", progress=False)
    b = sweep_grid(BASE, params, seeds=range(2), out=tmp_path / "b.csv", jobs=2, progress=False)
    key = lambda r: (r["kernel"], r["seed"])  # noqa: E731
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_s"}  # noqa: E731
    assert sorted(map(strip, a), key=key) == sorted(map(strip, b), key=key)


def test_summary_counts():
    rows = [{"theta": "0.2", "success": "1", "path_ratio": "1.2", "first_aware_epoch": "10", "epochs": "100",
             "monotone": "1"},
            {"theta": "0.2", "success": "0", "path_ratio": "", "first_aware_epoch": "", "epochs": "600",
             "monotone": "0"}]
    (s,) = summarise(rows, ["theta"])
    assert (s["n"], s["success_rate"], s["median_path_ratio"], s["median_epochs_to_goal"]) == (2, 0.5, 1.2, 100)
