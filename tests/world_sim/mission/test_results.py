"""results.json is written atomically; the trace is whole lines."""

import json
import os

import numpy as np
import pytest

from world_sim.mission.results import TraceWriter, atomic_write_text, read_trace, write_results


def test_results_round_trip_numpy_values(tmp_path):
    p = tmp_path / "r.json"
    write_results(p, {"a": np.float64(1.5), "b": np.arange(3), "c": (1, 2), "d": np.bool_(True)})
    assert json.loads(p.read_text()) == {"a": 1.5, "b": [0, 1, 2], "c": [1, 2], "d": True}


def test_failed_write_leaves_the_old_file_and_no_temp(tmp_path):
    p = tmp_path / "r.json"
    write_results(p, {"ok": 1})
    with pytest.raises(ValueError):
        write_results(p, {"bad": float("nan")})
    assert json.loads(p.read_text()) == {"ok": 1}
    assert os.listdir(tmp_path) == ["r.json"]


def test_atomic_write_replaces(tmp_path):
    p = tmp_path / "x.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"


def test_trace_lines_and_exact_floats(tmp_path):
    p = tmp_path / "t.jsonl"
    belief = np.array([0.1 + 0.2, 1e-300, 0.0])
    with TraceWriter(p, {"theta": 0.02}) as t:
        t.epoch(epoch=1, positions=np.zeros((3, 2)), detected=np.array([True, False, False]),
                neighbours=[[1], [0], []], belief=belief)
        # Flushed before close: a reader sees the whole line already.
        header, lines = read_trace(p)
        assert len(lines) == 1
    header, lines = read_trace(p)
    assert header == {"schema": "trace/1", "scenario": {"theta": 0.02}}
    assert lines[0]["belief"] == belief.tolist()
    assert lines[0]["detected"] == [1, 0, 0]


def test_read_trace_rejects_other_files(tmp_path):
    p = tmp_path / "t.jsonl"
    p.write_text('{"x": 1}\n')
    with pytest.raises(ValueError, match="not a trace/1 file"):
        read_trace(p)
