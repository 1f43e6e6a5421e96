"""A child process's tie to the process that started it.

A worker, a radio relay, a floor's peer or a discovery server asks the kernel to end it when its parent
ends, however the parent ends (even SIGKILL), so a killed launcher or benchmark leaves no orphans. Plain
Python: it runs in a ``preexec_fn`` between fork and exec, before anything loads DDS.
"""

from __future__ import annotations

import ctypes
import os
import signal

__all__ = ["die_with_parent"]

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int | None = None) -> None:
    """Ask the kernel for SIGTERM when the parent exits, however it exits (even SIGKILL); with ``parent_pid``,
    exit now if it already has. Safe in a ``preexec_fn`` (between fork and exec)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except OSError:  # not Linux: the launcher's own cleanup still applies
        return
    if parent_pid is not None and os.getppid() != parent_pid:
        # The parent died between fork and prctl: nobody would ever send the signal.
        raise SystemExit(0)
