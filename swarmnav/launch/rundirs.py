"""The private folders of a launch and a worker (``<tmp>/swarmnav-run-*``, ``<tmp>/swarmnav-worker-*``), and
the Fast DDS profile file a launching process writes (``<tmp>/swarmnav-fastdds-*.xml``).

A launch keeps its workers' key files and stats files in one, a ``swarmnav worker`` its processes' stats
files; each removes its own however it ends, except when it is killed outright (SIGKILL, a crash). So each
folder (and the profile file) is named after its owner, ``swarmnav-<kind>-<pid>-<start>-<random>``, ``<start>`` being the owner's
start time in clock ticks since boot (``/proc/<pid>/stat``, field 22): a pid can be reused, a pid with its
start time cannot. :func:`clean_dead` (a launch and a worker call it before they start) removes the folders
and files of this form whose owner is no longer running, and only those: a live owner's is never touched,
nor one of another name or another user's.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path

__all__ = ["KINDS", "make_run_dir", "make_run_file", "clean_dead", "start_time"]

#: The kinds of folder: a launch's (``run``) and a ``swarmnav worker``'s (``worker``).
KINDS = ("run", "worker")
#: The kinds of file: the tuned Fast DDS profile (``fastdds``).
FILE_KINDS = ("fastdds",)
_NAME = re.compile(r"^swarmnav-(run|worker|fastdds)-(\d+)-(\d+)-[^/]+$")


def start_time(pid: int) -> int | None:
    """When process ``pid`` started (clock ticks since boot), or None when it is not running (or no /proc)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # The command name (field 2) is in parentheses and may hold spaces or parentheses itself.
    fields = stat[stat.rfind(")") + 2:].split()
    try:
        return int(fields[19])  # field 22 of the whole line
    except (IndexError, ValueError):
        return None


def make_run_dir(kind: str, tmp: str | None = None) -> str:
    """A new private folder (0700) of ``kind`` (one of :data:`KINDS`) named after this process."""
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    pid = os.getpid()
    return tempfile.mkdtemp(prefix=f"swarmnav-{kind}-{pid}-{start_time(pid) or 0}-", dir=tmp)


def make_run_file(kind: str, suffix: str = "", tmp: str | None = None) -> tuple[int, str]:
    """A new private file of ``kind`` (one of :data:`FILE_KINDS`) named after this process: ``(fd, path)``
    as :func:`tempfile.mkstemp` returns them."""
    if kind not in FILE_KINDS:
        raise ValueError(f"kind: must be one of {', '.join(FILE_KINDS)}, got {kind!r}")
    pid = os.getpid()
    return tempfile.mkstemp(prefix=f"swarmnav-{kind}-{pid}-{start_time(pid) or 0}-", suffix=suffix, dir=tmp)


def clean_dead(tmp: str | None = None) -> list[str]:
    """Remove the folders of :func:`make_run_dir` and the files of :func:`make_run_file` in ``tmp`` (default:
    the temp folder) whose owner has ended; returns the paths removed. Without /proc nothing is removed (no owner can be told dead)."""
    if start_time(os.getpid()) is None:
        return []
    root = Path(tempfile.gettempdir() if tmp is None else tmp)
    removed = []
    try:
        entries = list(os.scandir(root))
    except OSError:
        return []
    for entry in entries:
        match = _NAME.match(entry.name)
        if match is None:
            continue
        folder = match.group(1) in KINDS
        try:
            right_type = entry.is_dir(follow_symlinks=False) if folder else entry.is_file(follow_symlinks=False)
            if not right_type or entry.stat(follow_symlinks=False).st_uid != os.getuid():
                continue
        except OSError:
            continue
        pid, started = int(match.group(2)), int(match.group(3))
        if start_time(pid) == started:
            continue  # its owner is running
        if folder:
            shutil.rmtree(entry.path, ignore_errors=True)
        else:
            try:
                os.unlink(entry.path)
            except OSError:
                pass
        if not os.path.exists(entry.path):
            removed.append(entry.path)
    return removed
