"""The ROS scaling figure, from bench rows written here."""

import json

import pytest

from swarmnav.figures.scaling import load_scaling_rows, main, scaling_figure, scaling_series


def _row(n, discovery, merged, disc, epoch_ms, floor=None, load=1.0):
    return {"n_sensors": n, "discovery": discovery, "detect_in_rx": merged, "mission_discovery_s": disc,
            "mission_epoch_ms_median": epoch_ms, "floor_discovery_s": None if floor is None else floor[0],
            "floor_epoch_ms": None if floor is None else floor[1], "loadavg_before": [load, 1.0, 1.0]}


def _write(path, rows):
    path.write_text("\n".join(json.dumps(r) for r in rows) + "\n\n")


def test_series_are_per_protocol_and_layout_in_increasing_n_with_seconds(tmp_path):
    rows = [_row(1000, "simple", False, 9.0, 300.0, (8.0, 280.0)), _row(150, "simple", False, 2.0, 40.0),
            _row(1000, "simple", True, 7.0, 150.0), _row(1000, "simple", True, 7.5, 160.0),
            _row(2000, "server", False, 25.0, None)]
    _write(tmp_path / "rows.jsonl", rows)
    series = scaling_series(load_scaling_rows(tmp_path / "rows.jsonl"))
    assert list(series) == ["server", "simple", "simple, detect in rx"]
    assert [p["n"] for p in series["simple"]] == [150, 1000]
    assert series["simple"][1] == {"n": 1000, "discovery_s": 9.0, "epoch_s": 0.3, "floor_discovery_s": 8.0,
                                   "floor_epoch_s": 0.28, "load": 1.0}
    assert [p["epoch_s"] for p in series["simple, detect in rx"]] == [0.15, 0.16]  # repetitions kept, in order
    assert series["server"][0]["epoch_s"] is None and series["server"][0]["floor_epoch_s"] is None
    scaling_figure(series, tmp_path / "scaling.png")
    assert (tmp_path / "scaling.png").stat().st_size > 10_000


@pytest.mark.parametrize("text, match", [
    ("", r"rows.jsonl: no rows"),
    ("{\n", r"rows.jsonl:1: not JSON"),
    ('{"n_sensors": 5, "discovery": "simple"}\n', r"rows.jsonl:1: missing mission_discovery_s, mission_epoch_ms_median"),
    ("[1]\n", r"rows.jsonl:1: missing n_sensors, discovery"),
])
def test_bad_rows_are_one_line_errors_naming_the_line(tmp_path, text, match):
    (tmp_path / "rows.jsonl").write_text(text)
    with pytest.raises(ValueError, match=match):
        load_scaling_rows(tmp_path / "rows.jsonl")


def test_the_command_prints_the_series_and_says_what_is_wrong(tmp_path, capsys):
    _write(tmp_path / "rows.jsonl", [_row(150, "simple", False, 2.0, 40.0, load=3.5)])
    assert main(["--rows", str(tmp_path / "rows.jsonl"), "--out", str(tmp_path / "f.png")]) == 0
    assert capsys.readouterr().out == "simple: N=150 discovery 2.0 s epoch 0.040 s (load 3.5)\n"
    assert (tmp_path / "f.png").is_file()
    assert main(["--rows", str(tmp_path / "none.jsonl")]) == 2
    assert capsys.readouterr().err == (f"scaling: {tmp_path / 'none.jsonl'}: missing (docs/RESULTS.md, 'What does the ROS transport cost?', gives "
                                       "the bench command)\n")
