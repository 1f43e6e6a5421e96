"""How fast this machine's cores are right now, as a benchmark row records it beside its figures.

A virtual or shared machine's cores change speed with what its host runs, and neither the load average
nor steal time need show it; on the two-core machine of docs/RESULTS.md the same single-process job took
twice the CPU time within one hour. :func:`probe_ms` times one fixed pure-Python job (calls, dict lookups,
integer arithmetic: what a message costs in the interpreter), so two rows whose probes differ were
measured on what was, in effect, two machines.
"""

from __future__ import annotations

import time

__all__ = ["probe_ms", "PROBE_CALLS"]

#: Calls of the probe's job: about 20-40 ms of CPU on the machine of docs/RESULTS.md.
PROBE_CALLS = 200_000


def _step(fields: dict, i: int) -> int:
    return fields.get("epoch", 0) + (i & 7)


def probe_ms(repeat: int = 3) -> float:
    """CPU milliseconds of the fixed job, the least of ``repeat`` runs: larger means slower cores now.

    Parameters
    ----------
    repeat : int
        Runs of the job (>= 1); the least is kept, as the one least disturbed.

    Raises
    ------
    ValueError
        ``repeat`` is not an integer >= 1.
    """
    if not isinstance(repeat, int) or isinstance(repeat, bool) or repeat < 1:
        raise ValueError(f"repeat: must be an integer >= 1, got {repeat!r}")
    fields = {"epoch": 1, "belief": 0.5}
    best = float("inf")
    for _ in range(repeat):
        start = time.process_time()
        total = 0
        for i in range(PROBE_CALLS):
            total += _step(fields, i)
        best = min(best, time.process_time() - start)
    return round(1000.0 * best, 2)
