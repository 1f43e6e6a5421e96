"""Helpers for tests that need no ROS: a fresh ROS domain id, and garbage for the subscribers.

Nothing here imports rclpy (std_msgs' message class is imported where a String is built, and it does not
import rclpy either), so pure tests can use it and ``pytest -m "not ros"`` never loads rclpy. The helpers
that need rclpy (a Context per test, an Inbox, the rogue node) are in tests/ros_support.py.
"""

from __future__ import annotations

import collections
import itertools
import os
from typing import Any, Callable

from swarmnav.launch.domains import PICKED_RANGE, lease_domain
from world_sim.sim.scenario import Scenario
# The generators live with the fuzz command (python -m swarmnav.tools.fuzz), which runs them at volume.
from swarmnav.tools.fuzz_cases import JSON, WRONG_KEY, garbage, mutated_payload, sign_raw  # noqa: F401

#: A small quick mission (40 sensors, 200 x 200) that decides and reaches within 120 epochs: the ROS tests' workhorse.
QUICK = Scenario(n_sensors=40, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=120,
                 plan_iterations=500, d_bar=6, robot_range=100.0, seed=3)

_counter = itertools.count()
_used: set[int] = set()
_held: collections.deque = collections.deque()
#: How many of its latest domains a test process keeps leased (a test may use a few at once).
KEEP_LEASED = 8


def fresh_domain_id() -> int:
    """A ROS domain id in [100, 199] not used earlier by this test process, leased from every other one.

    The lease (:func:`swarmnav.launch.domains.lease_domain`) keeps tests, launches and benchmarks that run at
    the same time on this machine out of each other's domains; the process keeps its latest
    ``KEEP_LEASED`` leased.
    """
    for _ in range(len(PICKED_RANGE)):
        lease = lease_domain(100 + (os.getpid() * 13 + next(_counter)) % 100)
        if lease.id not in _used:
            break
        lease.release()
    else:  # every id was used once by this process: start again
        _used.clear()
        lease = lease_domain(100 + (os.getpid() * 13 + next(_counter)) % 100)
    _used.add(lease.id)
    _held.append(lease)
    while len(_held) > KEEP_LEASED:
        _held.popleft().release()
    return lease.id


# ----------------------------------------------------------------------------
# Garbage for the subscribers (hypothesis strategies), and what a fuzz run counts.
#: Fuzz cases run and exceptions that escaped a callback, summed over the session's fuzz tests.
FUZZ = {"cases": 0, "crashes": 0}


def feed(callback: Callable[[Any], None], msg: Any) -> bool:
    """Hand ``msg`` to a subscription callback; True if an exception escaped (a crash), counted in FUZZ."""
    FUZZ["cases"] += 1
    try:
        callback(msg)
    except Exception:  # noqa: BLE001 - counting crashes is the point
        FUZZ["crashes"] += 1
        return True
    return False
