"""Named scenarios shipped with swarmnav: ``--scenario paper`` reads ``paper.yaml`` from this folder.

A name is a file's stem here; ``--scenario`` takes a name where no file of that name exists (a path always
wins). Each file is an ordinary scenario file (flat keys), so a copy of it is a starting point of one's own.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["NAMES", "scenario_path"]

_HERE = Path(__file__).resolve().parent

#: The named scenarios, sorted.
NAMES = tuple(sorted(p.stem for p in _HERE.glob("*.yaml")))


def scenario_path(text: str | None) -> str | Path | None:
    """The file ``--scenario text`` means: ``text`` itself, or the named scenario's file when no such file exists.

    A name is taken only when ``text`` has no directory part and no suffix, so a mistyped path is still
    reported as a missing file.
    """
    if text is None or Path(text).exists():
        return text
    p = Path(text)
    if p.name == text and not p.suffix and text in NAMES:
        return _HERE / f"{text}.yaml"
    return text
