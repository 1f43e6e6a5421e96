"""Fast DDS shared-memory files of dead processes (``/dev/shm/fastrtps_*``), removed at start.

A process that ends normally unlinks its segments; one killed outright (SIGKILL, a crash) leaves them, up
to the tuned profile's 16.75 MiB each. Fast DDS's own rule tells them apart: each segment and port has a
lock file that its owner holds while alive, so an unlocked one belongs to nobody. The wheels ship the
tool that applies it (``fastdds shm clean``, ``<prefix>/tools/fastdds/shm/clean.py``); :func:`clean_zombies`
runs that tool's ``Clean`` in this process (a launch and a worker call it before they start), so files of
live processes, ours or anyone's, are never touched.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
import sys
from pathlib import Path

__all__ = ["clean_zombies", "TOOL"]

#: The Fast DDS tool's clean command in this environment (absent without the wheels' tools).
TOOL = Path(sys.prefix) / "tools" / "fastdds" / "shm" / "clean.py"


def clean_zombies(tool: Path = TOOL) -> int:
    """Remove the shared-memory segments and ports no live process holds; returns how many were removed
    (segments + ports), 0 when the tool is not installed or cannot run here."""
    if not tool.is_file():
        return 0
    try:
        spec = importlib.util.spec_from_file_location("_fastdds_shm_clean", tool)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)  # type: ignore[union-attr]
        said = io.StringIO()
        with contextlib.redirect_stdout(said):  # it prints a report; ours is the count
            module.Clean().run()
    except Exception:  # noqa: BLE001 - a cleaning that fails must not stop a mission from starting
        return 0
    found = re.findall(r"^(\d+) zombie (?:ports|segments) cleaned$", said.getvalue(), flags=re.M)
    return sum(int(n) for n in found)
