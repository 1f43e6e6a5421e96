"""The bench's JSON-lines row files that the ROS figures draw from (``docs/sweeps/ros_*.jsonl``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

__all__ = ["load_bench_rows"]


def load_bench_rows(path: str | Path, needed: Sequence[str]) -> list[dict[str, Any]]:
    """The rows of ``path`` (one JSON object per line; blank lines skipped), each checked for ``needed`` fields.

    Raises
    ------
    ValueError
        One line naming the file (and line) that is wrong: missing, not JSON, a field missing, no rows.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: missing (docs/RESULTS.md, 'What does the ROS transport cost?', gives the bench command)")
    rows = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}:{number}: not JSON ({exc.msg})") from None
        missing = [k for k in needed if not isinstance(row, dict) or k not in row]
        if missing:
            raise ValueError(f"{path}:{number}: missing {', '.join(missing)}")
        rows.append(row)
    if not rows:
        raise ValueError(f"{path}: no rows")
    return rows
