"""Fast DDS shared-memory files of dead processes (``/dev/shm/fastrtps_*``), removed at start.

A process that ends normally unlinks its segments; one killed outright (SIGKILL, a crash) leaves them, up
to the tuned profile's 16.75 MiB each. Fast DDS's own rule tells them apart: each segment and port has a
lock file that its owner holds while alive, so an unlocked one belongs to nobody. The wheels ship the
tool that applies it (``fastdds shm clean``, ``<prefix>/tools/fastdds/shm/clean.py``); :func:`clean_zombies`
runs that tool's ``Clean`` in this process (a launch and a worker call it before they start), so files of
live processes, ours or anyone's, are never touched.

That rule misses one kind of file: a port or segment whose creator was killed after creating the file and
before sizing it. It stays empty, has no lock file, and every later participant that opens the same port
(with a Discovery Server, clients share ports numbered from 7000) waits for its creator to finish, for ever:
no process on the machine discovers anything again. :func:`clean_unfinished` removes such files once they
are a minute old (a live creator sizes its file within microseconds).
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
import re
import stat
import sys
import time
from pathlib import Path

__all__ = ["clean_zombies", "clean_unfinished", "TOOL", "SHM_DIR"]

#: The Fast DDS tool's clean command in this environment (absent without the wheels' tools).
TOOL = Path(sys.prefix) / "tools" / "fastdds" / "shm" / "clean.py"


#: Where Fast DDS keeps its shared memory on Linux.
SHM_DIR = Path("/dev/shm")


def clean_unfinished(root: Path = SHM_DIR, *, older_than: float = 60.0, now: float | None = None) -> int:
    """Remove the empty Fast DDS ports and segments (``fastrtps_*``, not the ``_el`` lock files) of ``root``
    last changed more than ``older_than`` seconds ago; returns how many were removed."""
    now = time.time() if now is None else now
    removed = 0
    try:
        entries = list(os.scandir(root))
    except OSError:
        return 0
    for entry in entries:
        if not entry.name.startswith("fastrtps_") or entry.name.endswith("_el"):
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            if stat.S_ISREG(st.st_mode) and st.st_size == 0 and now - st.st_mtime > older_than:
                os.unlink(entry.path)
                removed += 1
        except OSError:  # gone meanwhile, or not ours to remove
            continue
    return removed


def clean_zombies(tool: Path = TOOL) -> int:
    """Remove the shared-memory segments and ports no live process holds, and the unfinished ones
    (:func:`clean_unfinished`); returns how many were removed (segments + ports), 0 when the tool is not
    installed or cannot run here."""
    unfinished = clean_unfinished()
    if not tool.is_file():
        return unfinished
    try:
        spec = importlib.util.spec_from_file_location("_fastdds_shm_clean", tool)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)  # type: ignore[union-attr]
        said = io.StringIO()
        with contextlib.redirect_stdout(said):  # it prints a report; ours is the count
            module.Clean().run()
    except Exception:  # noqa: BLE001 - a cleaning that fails must not stop a mission from starting
        return unfinished
    found = re.findall(r"^(\d+) zombie (?:ports|segments) cleaned$", said.getvalue(), flags=re.M)
    return unfinished + sum(int(n) for n in found)
