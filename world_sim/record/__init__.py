"""Recording a mission: rosbag2 bags from the mission core's action stream (``bag``), their messages as
``rosbags`` typestore classes (``messages``), and reading one back (``replay``). No rclpy; importing this
package loads nothing but the standard library (the command line checks a ``--bag`` path with it)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["check_new_bag"]


def check_new_bag(path: str | Path) -> Path:
    """``path`` as a bag directory yet to be made: it must not exist, its parent must be a directory."""
    p = Path(path)
    if p.exists() or p.is_symlink():
        raise ValueError(f"{p} exists already (a bag is a new directory)")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"{p}: parent directory {parent} does not exist")
    return p
