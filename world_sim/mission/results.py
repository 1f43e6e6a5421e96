"""Writing what a mission produced: results.json atomically, trace.jsonl line by line.

results.json is written to a temporary file in the same folder and renamed over the target, so a reader
sees the old file or the new one, never half of one. The trace is flushed after every epoch, so a killed
run leaves whole lines only.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from msgs_json.files import atomic_write, default_file_mode

__all__ = ["atomic_write_text", "default_file_mode", "write_results", "TraceWriter", "read_trace", "to_jsonable"]

TRACE_SCHEMA = "trace/1"


def to_jsonable(value: Any) -> Any:
    """numpy scalars and arrays, tuples -> plain JSON values."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`msgs_json.files.atomic_write`)."""
    atomic_write(path, text)


def write_results(path: str | Path, results: Mapping[str, Any]) -> None:
    """results.json, atomically."""
    atomic_write_text(path, json.dumps(to_jsonable(results), indent=1, allow_nan=False) + "\n")


class TraceWriter:
    """trace.jsonl: a header line, then one line per epoch, each flushed as written."""

    def __init__(self, path: str | Path, scenario: Mapping[str, Any]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "w")
        self._line({"schema": TRACE_SCHEMA, "scenario": to_jsonable(dict(scenario))})

    def _line(self, obj: Mapping[str, Any]) -> None:
        # One write per line: a kill between writes never leaves a partial line behind.
        self._fh.write(json.dumps(to_jsonable(obj), separators=(",", ":"), allow_nan=False) + "\n")
        self._fh.flush()

    def epoch(self, *, epoch: int, positions: np.ndarray, detected: np.ndarray,
              neighbours: list[list[int]], belief: np.ndarray, **extra: Any) -> None:
        self._line({"epoch": epoch, "positions": np.round(positions, 6), "detected": detected.astype(int),
                    "neighbours": neighbours, "belief": belief, **extra})

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self) -> "TraceWriter":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def read_trace(path: str | Path) -> tuple[dict, list[dict]]:
    """(header, epoch lines) of a trace file."""
    with open(path) as fh:
        lines = [json.loads(line) for line in fh if line.strip()]
    if not lines or lines[0].get("schema") != TRACE_SCHEMA:
        raise ValueError(f"{path}: not a {TRACE_SCHEMA} file")
    return lines[0], lines[1:]
