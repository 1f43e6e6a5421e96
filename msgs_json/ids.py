"""Sets of sensor ids as text: ``"0-74,80,90-91"``.

The one text form of an id set, wherever one crosses a process or a message: a worker's ``--ids``, a
radio relay's status, a topic-key file's ``sensor:0-49`` scope, the graph inspector's folded topic names.
"""

from __future__ import annotations

from typing import Sequence

__all__ = ["parse_ids", "format_ids"]


def parse_ids(text: str) -> list[int]:
    """``"0-74,80,90-91"`` -> ``[0, ..., 74, 80, 90, 91]``.

    Raises
    ------
    ValueError
        ``text`` is not a comma-separated list of ids and ascending ranges ``a-b``, or holds none.
    """
    ids: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise ValueError(f"ids: expected e.g. 0-74,80, got {text!r}") from None
        if a < 0 or b < a:
            raise ValueError(f"ids: bad range {part!r} in {text!r}")
        ids.extend(range(a, b + 1))
    if not ids:
        raise ValueError(f"ids: no sensor ids in {text!r}")
    return ids


def format_ids(ids: Sequence[int]) -> str:
    """The inverse of :func:`parse_ids`, with runs folded: ``[0, 1, 2, 5]`` -> ``"0-2,5"``."""
    ids = sorted(int(i) for i in ids)
    parts: list[str] = []
    start = prev = None
    for i in ids + [None]:
        if start is not None and (i is None or i != prev + 1):
            parts.append(f"{start}-{prev}" if prev != start else f"{start}")
            start = None
        if i is not None and start is None:
            start = i
        prev = i
    return ",".join(parts)
