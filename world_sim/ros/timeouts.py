"""The world's two timeouts when left to themselves: discovery, and how long a sensor may keep it waiting.

Both are ``auto`` by default (``-1`` as a ROS parameter, ``None`` in :class:`~swarmnav.launch.options.LaunchOptions`),
and scale with the swarm, so a default launch of any size that fits in memory completes:

- discovery: the world waits while discovery progresses, and gives up once :func:`discovery_patience`
  seconds (``max(60, N / 10)``) passed without a further sensor discovered (its rx matched or its hello
  heard). An explicit ``discovery_timeout`` is a deadline from the world's start instead (0 = forever).
- ``dead_after``: :func:`auto_dead_after`, ``max(10, N / 100, 3 x the median epoch so far)`` seconds. A
  lockstep epoch at N = 5000 took 20.6 s here under load: a fixed 10 s would count a slow transport as
  dead sensors. An explicit ``dead_after`` is used as given (0 = never).

Nothing here imports rclpy; the world node asks :class:`DiscoveryWatch` each time it checks discovery.
"""

from __future__ import annotations

import math
from typing import Sequence

__all__ = ["AUTO", "auto_dead_after", "discovery_patience", "DiscoveryWatch", "check_timeout"]

#: The value of ``discovery_timeout`` and ``dead_after`` (ROS parameters, doubles) that asks for the rule.
AUTO = -1.0
#: The least ``dead_after`` of the rule, in seconds (the fixed default before it scaled).
DEAD_AFTER_FLOOR = 10.0
#: Epochs of the rule's ``dead_after``: a sensor may keep the world waiting this many median epochs.
DEAD_AFTER_EPOCHS = 3.0
#: The least discovery patience, in seconds.
DISCOVERY_FLOOR = 60.0


def check_timeout(name: str, value: float) -> None:
    """A ROS parameter ``name`` (seconds) must be >= 0 (0 = never) or -1 (auto): else a one-line ValueError."""
    if not (value >= 0 or value == AUTO) or math.isnan(value):
        raise ValueError(f"{name}: must be >= 0 (0 = never) or -1 (auto), got {value!r}")


def discovery_patience(n_sensors: int) -> float:
    """Seconds without a further sensor discovered after which an auto discovery gives up: max(60, N / 10)."""
    return max(DISCOVERY_FLOOR, 0.1 * n_sensors)


def auto_dead_after(n_sensors: int, epoch_walls: Sequence[float] = ()) -> float:
    """The rule's ``dead_after`` in seconds: max(10, N / 100, 3 x the median of ``epoch_walls``).

    Parameters
    ----------
    n_sensors : int
        N.
    epoch_walls : sequence of float
        Seconds each epoch closed so far took (opening to closing); empty before the first one closed.
    """
    base = max(DEAD_AFTER_FLOOR, 0.01 * n_sensors)
    if len(epoch_walls) == 0:
        return base
    ordered = sorted(epoch_walls)
    k = len(ordered)
    median = ordered[k // 2] if k % 2 else 0.5 * (ordered[k // 2 - 1] + ordered[k // 2])
    return max(base, DEAD_AFTER_EPOCHS * median)


class DiscoveryWatch:
    """When discovery has taken too long: a fixed deadline, never, or (auto) no progress for the patience.

    Parameters
    ----------
    n_sensors : int
        N.
    timeout : float
        Seconds: > 0 a deadline from ``start``, 0 never, :data:`AUTO` the progress rule.
    start : float
        The clock's reading at the world's start (seconds, monotonic).
    """

    def __init__(self, n_sensors: int, timeout: float, start: float) -> None:
        check_timeout("discovery_timeout", timeout)
        self.auto = timeout == AUTO
        self.limit = discovery_patience(n_sensors) if self.auto else float(timeout)
        self.start = float(start)
        self._progress_at = self.start
        self._count = -1

    def expired(self, discovered: int, now: float) -> bool:
        """Whether to give up now, ``discovered`` sensors (matched or heard, counted either way) being known."""
        if discovered > self._count:
            self._count, self._progress_at = discovered, now
        if self.limit <= 0:
            return False
        return now - (self._progress_at if self.auto else self.start) > self.limit

    def describe(self) -> str:
        """What the end reason adds after "not heard after S s" with the rule: the patience it ran out of."""
        return f"none new for {self.limit:g} s" if self.auto else ""
