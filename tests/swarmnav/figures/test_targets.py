"""The several-targets analyses: interval statistics, the tables, the figures' missing-sweep error."""

import csv
import json

import numpy as np
import pytest

from swarmnav.cli import main
from swarmnav.figures.targets import k_table, median_interval, read_sweep, speed_stats, speed_table

T1, T3 = json.dumps([[400, 200]]), json.dumps([[400, 200], [100, 400], [300, 450]])


def _row(targets, success, epochs, ratio, speed=None):
    row = {"targets": targets, "success": str(int(success)), "epochs": str(epochs), "path_ratio": f"{ratio:.4f}"}
    if speed is not None:
        row["target_speed"] = str(speed)
    return row


def test_the_median_interval_holds_the_median_and_covers_it_at_its_level():
    rng = np.random.default_rng(0)
    covered = 0
    for _ in range(2000):
        x = rng.uniform(size=25)
        med, lo, hi = median_interval(x)
        assert lo <= med <= hi and med == np.median(x)
        covered += lo <= 0.5 <= hi
    assert covered / 2000 >= 0.94  # the true median of U(0, 1) is 0.5
    assert median_interval([]) == (None, None, None)
    assert median_interval([3.0]) == (3.0, 3.0, 3.0)


def test_the_k_table_counts_successes_and_takes_medians_over_them():
    rows = [_row(T1, 1, 70, 1.1), _row(T1, 1, 80, 1.2), _row(T1, 0, 600, 3.0), _row(T1, 1, 90, 1.3),
            _row(T3, 1, 150, 1.2)]
    table = k_table(rows).splitlines()
    assert table[2].startswith("| 1 | 4 | 75 % [") and "| 80 [" in table[2] and "| 1.20 [" in table[2]
    assert table[3].startswith("| 3 | 1 | 100 % [")


def test_the_speed_table_orders_by_k_then_speed():
    rows = [_row(T3, 1, 150, 1.2, speed=1), _row(T1, 1, 70, 1.1, speed=2), _row(T1, 0, 600, 2.0, speed=0.5)]
    assert [(s["k"], s["speed"]) for s in speed_stats(rows)] == [(1, 0.5), (1, 2.0), (3, 1.0)]
    assert speed_table(rows).splitlines()[2].startswith("| 1 | 0.5 | 1 | 0 % [")


def test_a_missing_sweep_is_named(tmp_path, capsys):
    with pytest.raises(ValueError, match="targets.csv: no such sweep"):
        read_sweep(tmp_path / "targets.csv")
    code = main(["figures", "--only", "targets_k", "--sweeps", str(tmp_path), "--out", str(tmp_path / "f")])
    assert code == 2
    assert "--sweeps: " in capsys.readouterr().err and not (tmp_path / "f").exists()


def test_the_figures_draw_from_the_sweeps_given(tmp_path):
    with open(tmp_path / "targets.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["targets", "success", "epochs", "path_ratio"])
        w.writeheader()
        w.writerows([_row(T1, 1, 70, 1.1), _row(T3, 1, 150, 1.2)])
    out = tmp_path / "f"
    assert main(["figures", "--only", "targets_k", "--sweeps", str(tmp_path), "--out", str(out),
                 "--data", str(tmp_path / "d.json")]) == 0
    assert (out / "targets_k.png").read_bytes()[:4] == b"\x89PNG"
    drawn = json.loads((tmp_path / "d.json").read_text())["targets_k"]
    assert [s["k"] for s in drawn] == [1, 3]


def test_run_draws_several_moving_targets_and_replay_rebuilds_their_visits(tmp_path, capsys):
    sets = ["--set", "targets=[[150,150],[40,170]]", "--set", "target_speed=3", "--set", "n_sensors=40",
            "--set", "area_width=200", "--set", "area_height=200", "--set", "d_bar=5", "--set", "robot_range=100",
            "--set", "max_epochs=200"]
    code = main(["run", "--quiet", "--seed", "3", *sets, "--out", str(tmp_path / "r.json"),
                 "--figure", str(tmp_path / "m.png"), "--bag", str(tmp_path / "bag")])
    assert code == 0 and (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((tmp_path / "r.json").read_text())["targets_visited"] == 2
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "bag"), "--out", str(tmp_path / "rr.json")]) == 0
    run, replayed = (json.loads((tmp_path / name).read_text()) for name in ("r.json", "rr.json"))
    assert replayed["targets"] == run["targets"] and replayed["epochs"] == run["epochs"]
