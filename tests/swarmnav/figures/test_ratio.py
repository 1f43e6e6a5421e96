"""The N = 150 ratio figure, from bench rows written here."""

import json

import pytest

from swarmnav.figures.ratio import GOAL, load_ratio_rows, main, ratio_figure, ratio_series


def _row(label, missions, floors):
    runs = [{"kind": "floor_string", "epoch_ms_median": 99.0, "load_1min": 1.0}]
    runs += [{"kind": "floor_string_signed", "epoch_ms_median": f, "load_1min": 2.0} for f in floors]
    runs += [{"kind": "auth_on", "epoch_ms_median": m, "load_1min": 3.0} for m in missions]
    med = sorted(missions)[len(missions) // 2], sorted(floors)[len(floors) // 2]
    return {"label": label, "runs": runs, "mission_epoch_ms_auth_on": med[0], "floor_string_signed_epoch_ms": med[1]}


def test_series_take_each_rows_signed_floor_and_missions_in_run_order(tmp_path):
    path = tmp_path / "rows.jsonl"
    path.write_text(json.dumps(_row("main", [30.0, 28.0, 29.0], [20.0, 22.0, 21.0])) + "\n\n"
                    + json.dumps(_row("tree", [25.0], [20.0])) + "\n")
    series = ratio_series(load_ratio_rows(path))
    assert [s["label"] for s in series] == ["main", "tree"]
    assert series[0]["mission_ms"] == [30.0, 28.0, 29.0] and series[0]["floor_ms"] == [20.0, 22.0, 21.0]
    assert series[0]["ratio"] == 29.0 / 21.0 and series[1]["ratio"] == 25.0 / 20.0 < 1.3
    assert series[0]["loads"] == [1.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0]
    ratio_figure(series, tmp_path / "ratio.png")
    assert (tmp_path / "ratio.png").stat().st_size > 10_000
    assert GOAL == 1.2  # the issue's


@pytest.mark.parametrize("text, match", [
    ("", r"rows.jsonl: no rows"),
    ("{\n", r"rows.jsonl:1: not JSON"),
    ('{"label": "x", "runs": []}\n', r"rows.jsonl:1: missing mission_epoch_ms_auth_on, floor_string_signed_epoch_ms"),
])
def test_bad_rows_are_one_line_errors_naming_the_line(tmp_path, text, match):
    (tmp_path / "rows.jsonl").write_text(text)
    with pytest.raises(ValueError, match=match):
        load_ratio_rows(tmp_path / "rows.jsonl")


def test_the_command_prints_each_row_and_says_what_is_wrong(tmp_path, capsys):
    (tmp_path / "rows.jsonl").write_text(json.dumps(_row("tree", [25.0, 27.0], [20.0, 20.0])) + "\n")
    assert main(["--rows", str(tmp_path / "rows.jsonl"), "--out", str(tmp_path / "f.png")]) == 0
    assert capsys.readouterr().out == ("tree: mission 25.0, 27.0 ms; floor 20.0, 20.0 ms; medians 27.0 / 20.0 ms: "
                                       "ratio 1.35\ntree: 2 repetitions, ratio per repetition (mission / floor run "
                                       "back to back) median 1.30, 50.0 % interval 1.25-1.35\n")
    assert main(["--rows", str(tmp_path / "none.jsonl")]) == 2
    assert capsys.readouterr().err == (f"ratio: {tmp_path / 'none.jsonl'}: missing (docs/RESULTS.md, 'What does the ROS transport cost?', gives "
                                       "the bench command)\n")


def test_the_median_interval_is_the_order_statistics_that_cover_95_percent():
    from swarmnav.figures.ratio import median_interval

    assert median_interval([5.0, 1.0, 3.0, 2.0, 4.0]) == (1.0, 5.0, 1 - 2 / 32)  # 5 values: the range, 93.75 %
    lo, hi, cover = median_interval([float(v) for v in range(1, 16)])  # 15 values: ranks 4 and 12
    assert (lo, hi) == (4.0, 12.0) and 0.95 <= cover < 0.99
    with pytest.raises(ValueError, match=r"^values: expected at least 2, got 1$"):
        median_interval([1.0])


def test_repetitions_pool_per_tree_across_rounds():
    from swarmnav.figures.ratio import pooled

    rows = [_row("main (abc), round 1", [30.0, 33.0], [20.0, 22.0]), _row("main (abc), round 2", [24.0], [20.0]),
            _row("tree (def), round 1", [21.0, 22.0], [20.0, 20.0])]
    got = pooled(ratio_series(rows))
    assert list(got) == ["main (abc)", "tree (def)"]
    assert got["main (abc)"]["ratios"] == [1.5, 1.5, 1.2] and got["main (abc)"]["median"] == 1.5
    assert got["tree (def)"]["ratios"] == [1.05, 1.1]
