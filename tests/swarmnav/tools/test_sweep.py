"""Sweeps: the grid, resumption after a kill, the summary statistics."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from world_sim.sim.scenario import Scenario, ScenarioError
from swarmnav.tools.sweep import grid_points, parse_params, summarise, sweep_grid, wilson_interval

BASE = Scenario(max_epochs=250)
ROOT = Path(__file__).resolve().parents[3]  # the repository: subprocesses import this tree


def test_parse_params_and_grid():
    params = parse_params(["theta=0.02,0.2", "kernel=imq,tps", "obstacles=[[200,150,30]];[]"])
    assert params["obstacles"] == ["[[200,150,30]]", "[]"]
    points = grid_points(BASE, params)
    assert len(points) == 8
    assert {p[1].theta for p in points} == {0.02, 0.2}


def test_keys_joined_by_plus_are_one_axis():
    params = parse_params(["actuation_noise+odometry_noise=0,0.1", "tracking=open_loop,closed_loop"])
    points = grid_points(BASE, params)
    assert len(points) == 4
    assert [(p[1].actuation_noise, p[1].odometry_noise, p[1].tracking) for p in points] == [
        (0.0, 0.0, "open_loop"), (0.0, 0.0, "closed_loop"), (0.1, 0.1, "open_loop"), (0.1, 0.1, "closed_loop")]
    with pytest.raises(ScenarioError, match="^odometry_nois: unknown scenario key"):
        parse_params(["actuation_noise+odometry_nois=0"])


def test_a_motion_sweep_has_collisions_and_errors_with_intervals(tmp_path):
    base = Scenario(n_sensors=30, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=60,
                    d_bar=5, robot_range=100.0, plan_iterations=300, obstacles=((80.0, 80.0, 15.0),))
    rows = sweep_grid(base, parse_params(["actuation_noise+odometry_noise=0,0.2"]), seeds=range(2),
                      out=tmp_path / "m.csv", progress=False)
    assert [r["actuation_noise+odometry_noise"] for r in rows] == ["0", "0", "0.2", "0.2"]
    exact, noisy = summarise(rows, ["actuation_noise+odometry_noise"])
    assert exact["median_tracking_error"] == 0.0 and noisy["median_tracking_error"] > 0
    assert {int(r["collisions"]) for r in rows[:2]} == {0}  # the exact robot drives its plan
    assert noisy["tracking_error_ci"] is None  # two seeds: no pair of order statistics covers 95 %
    assert 0.0 <= noisy["collision_ci_low"] <= noisy["collision_rate"] <= noisy["collision_ci_high"] <= 1.0


def test_median_interval_brackets_the_median_by_order_statistics():
    from swarmnav.tools.sweep import median_interval

    lo, hi = median_interval(list(range(100)))
    assert (lo, hi) == (39.0, 60.0)  # the 40th and 61st of 100
    assert median_interval([]) == (None, None)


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
    strip = lambda r: {k: v for k, v in r.items() if k not in ("wall_s", "decision_s")}  # noqa: E731
    assert sorted(map(strip, a), key=key) == sorted(map(strip, b), key=key)


def test_summary_counts():
    rows = [{"theta": "0.2", "success": "1", "path_ratio": "1.2", "first_aware_epoch": "10", "epochs": "100",
             "monotone": "1"},
            {"theta": "0.2", "success": "0", "path_ratio": "", "first_aware_epoch": "", "epochs": "600",
             "monotone": "0"}]
    (s,) = summarise(rows, ["theta"])
    assert (s["n"], s["success_rate"], s["median_path_ratio"], s["median_epochs_to_goal"]) == (2, 0.5, 1.2, 100)


# ---------------------------------------------------------------------------- Ctrl-C and SIGTERM
def _children(pid: int) -> list[int]:
    """Live (not zombie) child pids of ``pid``, from /proc."""
    from pathlib import Path

    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    from pathlib import Path

    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("sig, group, jobs", [(signal.SIGINT, True, 2), (signal.SIGTERM, False, 2),
                                              (signal.SIGTERM, False, 1)],
                         ids=["ctrl-c-to-the-group", "sigterm-jobs-2", "sigterm-jobs-1"])
def test_a_signal_ends_the_sweep_without_traceback_or_process_and_keeps_its_rows(tmp_path, sig, group, jobs):
    """Regression: Ctrl-C printed a KeyboardInterrupt traceback; SIGTERM left the pool workers running."""
    out = tmp_path / "s.csv"
    # Three quick missions (5 epochs), then three that would run for hours: 20 sensors never detect a target in
    # the far corner, so the robot never gets a waypoint.
    cmd = [sys.executable, "-m", "swarmnav.cli", "sweep", "--set", "n_sensors=20", "--set", "target=[499,499]",
           "--param", "max_epochs=5,100000000", "--seeds", "3",
           "--jobs", str(jobs), "--no-progress", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (not out.exists() or len(out.read_text().splitlines()) < 4):
            time.sleep(0.1)
        assert len(out.read_text().splitlines()) == 4, "the quick missions did not finish"
        workers = _children(proc.pid)
        assert len(workers) == (2 if jobs == 2 else 0)
        if group:
            os.killpg(proc.pid, sig)  # what a terminal's Ctrl-C does: the whole foreground group
        else:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.endswith(f"sweep: interrupted; 3 of 6 missions in {out} (run the same "
                                                   "command again to resume)\n"), err
    assert not any(_alive(p) for p in workers)
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert sorted((r["max_epochs"], r["seed"], r["epochs"]) for r in rows) == [("5", str(s), "5") for s in range(3)]
    assert not (tmp_path / "s.csv.summary.md").exists()  # no summary of a sweep cut short


def test_disc_coverage_gives_each_mission_its_own_layout(tmp_path):
    from swarmnav.tools.discs import coverage_obstacles
    from swarmnav.tools.sweep import _one

    params = parse_params(["disc_coverage=0,0.2", "obstacles_block_radio=true"])
    assert [v for v, _ in grid_points(BASE, params)] == [{"disc_coverage": "0", "obstacles_block_radio": "true"},
                                                         {"disc_coverage": "0.2", "obstacles_block_radio": "true"}]
    with pytest.raises(ScenarioError, match=r"^--param disc_coverage: must be in \[0, 0.4\], got '0.9'$"):
        grid_points(BASE, parse_params(["disc_coverage=0.9"]))
    from world_sim.mission.runner import run_mission

    s = BASE.replace(max_epochs=40, obstacles_block_radio=True)
    row = _one(({"disc_coverage": "0.2"}, s.to_dict(), 3))
    ref = run_mission(s.replace(seed=3, obstacles=coverage_obstacles(s, 0.2, 3)))
    assert (row["epochs"], row["first_aware_epoch"] or None, row["path_length"]) == \
        (ref["epochs"], ref["first_aware_epoch"], f"{ref['path_length']:.3f}")


def test_summary_prints_median_epochs_as_integers_or_halves():
    from swarmnav.tools.sweep import summary_table

    row = {"theta": 0.1, "n": 3, "success_rate": 1.0, "ci_low": 0.4, "ci_high": 1.0, "median_path_ratio": 1.0,
           "path_ratio_ci_low": 1.0, "path_ratio_ci_high": 1.1, "median_first_aware": 18.0,
           "median_epochs_to_goal": 40.5, "monotone_rate": 1.0, "median_decision_ms": 2.0}
    line = summary_table([row], ["theta"]).splitlines()[-1]
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[6:8] == ["18", "40.5"] and cells[4] == "1.000"


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_csv_replaced_while_the_sweep_runs_stops_it_in_one_line_and_the_same_command_resumes(tmp_path, jobs):
    """A row appended to a file that is no longer at --out would be lost: the sweep says so and stops."""
    out = tmp_path / "s.csv"
    cmd = [sys.executable, "-m", "swarmnav.cli", "sweep", "--set", "n_sensors=20", "--set", "target=[499,499]",
           "--param", "max_epochs=5,400", "--seeds", "3", "--jobs", str(jobs), "--no-progress", "--out", str(out)]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (not out.exists() or len(out.read_text().splitlines()) < 4):
            time.sleep(0.05)
        copy = tmp_path / "copy.csv"
        copy.write_text(out.read_text())
        os.replace(copy, out)  # what an editor's save or a checkout does: a new file at the path
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 2, err
    assert err == (f"swarmnav: error: --out {out}: the file was replaced or removed while the sweep ran (its rows "
                   f"since then are not in it); run the same command again to resume\n")
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert sorted((r["max_epochs"], r["seed"]) for r in rows) == sorted(
        (m, str(s)) for m in ("5", "400") for s in range(3))
