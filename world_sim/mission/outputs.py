"""What a mission shows while it runs: the trace, the progress line and the observers, fed the core's actions.

Both drivers -- :func:`world_sim.mission.runner.run_mission` and :class:`world_sim.node.WorldSimNode` -- hand
every action of the mission core to one :class:`MissionOutputs` in the order the core gave them, so a trace, a
progress line, a bag or a live view sees the same mission whichever driver ran it. Nothing here imports rclpy;
the trace writer and the observers do their own I/O.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

from world_sim.mission.core import Action, EpochRecord
from world_sim.mission.results import TraceWriter

__all__ = ["MissionOutputs"]


class MissionOutputs:
    """The trace, the progress line and the observers of one mission.

    Parameters
    ----------
    trace : TraceWriter, optional
        trace.jsonl: one line per :class:`~world_sim.mission.core.EpochRecord`.
    progress : callable, optional
        ``progress(dict)`` per epoch (:attr:`EpochRecord.progress`).
    observers : sequence
        Objects with ``see(action)``, given every action in order, and ``close(results)``, called once at the
        end (``results`` None when the mission raised: a bag keeps what it recorded), e.g.
        :class:`world_sim.record.bag.BagRecorder`, :class:`world_sim.live.foxglove.FoxgloveView`.
    """

    def __init__(self, *, trace: TraceWriter | None = None, progress: Callable[[dict], None] | None = None,
                 observers: Sequence[Any] = ()) -> None:
        self.trace = trace
        self.progress = progress
        self.observers = tuple(observers)

    def see(self, action: Action) -> None:
        """One action of the core: to every observer, then an epoch's record to the trace and the progress line."""
        for observer in self.observers:
            observer.see(action)
        if isinstance(action, EpochRecord):
            if self.trace is not None:
                self.trace.epoch(**action.trace_fields())
            if self.progress is not None:
                self.progress(action.progress)

    def close(self, results: dict[str, Any] | None) -> None:
        """The mission ended with ``results`` (None if it raised): the trace closed, then every observer."""
        if self.trace is not None:
            self.trace.close()
        for observer in self.observers:
            observer.close(results)
