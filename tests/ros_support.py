"""Helpers for the ROS tests: an isolated DDS domain per test and a Context per test.

Real DDS on loopback. Each test gets its own ROS domain id (100-199, from the pid and a counter), so
test runs in parallel and other ROS systems on the machine do not hear each other.
"""

from __future__ import annotations

import itertools
import os
import time
from typing import Any, Callable

import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

_counter = itertools.count()


def fresh_domain_id() -> int:
    """A ROS domain id in [100, 199] not used earlier by this test process."""
    return 100 + (os.getpid() * 13 + next(_counter)) % 100


class Ros:
    """A Context on a fresh domain with an EventsExecutor; :meth:`spin_until` drives it."""

    def __init__(self, domain_id: int, args: list[str] | None = None) -> None:
        self.domain_id = domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, args=args or [],
                   signal_handler_options=SignalHandlerOptions.NO)
        self.executor = EventsExecutor(context=self.context)
        self.nodes: list[Any] = []

    def add(self, node: Any) -> Any:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str) -> Any:
        """A bare helper node in this context."""
        return self.add(rclpy.create_node(name, context=self.context, start_parameter_services=False))

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``predicate()`` is true; False on timeout."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        for node in self.nodes:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - already destroyed with its context
                pass
        if self.context.ok():
            rclpy.shutdown(context=self.context)


@pytest.fixture
def ros():
    """A :class:`Ros` on its own domain, shut down after the test."""
    r = Ros(fresh_domain_id())
    yield r
    r.close()


class Inbox:
    """Collects the String messages of a topic (their ``data``)."""

    def __init__(self, ros: Ros, node: Any, topic: str, qos: Any, msg_type: Any = None) -> None:
        from std_msgs.msg import String

        self.items: list[Any] = []
        msg_type = String if msg_type is None else msg_type
        self.sub = node.create_subscription(msg_type, topic, self._on, qos)

    def _on(self, msg: Any) -> None:
        self.items.append(msg.data if hasattr(msg, "data") and isinstance(msg.data, str) else msg)
