"""The ROS side of the swarm's messages: QoS profiles, the rclpy session, spinning, keys, a node's main.

The only module of :mod:`msgs_json` that imports rclpy; everything else in the package is plain Python.
One definition of each QoS profile, used by both ends of every topic (a mismatch in reliability or
durability silently connects nothing).
"""

from __future__ import annotations

import contextlib
import sys
from typing import Any, Callable, Iterator, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .auth import SwarmKey, load_key

__all__ = ["AUTO_KEY", "SENSOR_QOS", "LATCHED_QOS", "STREAM_QOS", "ros_session", "spin_until", "resolve_key",
           "run_node"]

#: ``key=AUTO_KEY``: the ``key_file`` parameter, else ``$SWARMNAV_KEY``, else no authentication.
AUTO_KEY = "auto"

#: rx / detect / tx: every epoch's message matters and a burst of epochs may queue up.
SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: robot/*, mission/status, world/epoch, world/markers: the last sample is what a late joiner needs.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: /clock, world/robot_pose: a stream where only the recent samples matter.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)

_N = TypeVar("_N", bound=Node)


@contextlib.contextmanager
def ros_session(args: list[str] | None = None) -> Iterator[None]:
    """``rclpy.init(args=args)`` ... ``rclpy.try_shutdown()``, the ros2/examples ``with rclpy.init()``.

    Jazzy's ``rclpy.init`` returns None (it is a context manager only from Kilted on).
    """
    rclpy.init(args=args)
    try:
        yield
    finally:
        rclpy.try_shutdown()


def spin_until(executor: Any, *, context: Any = None, future: Any = None, stop: Callable[[], bool] | None = None,
               period: float = 0.2) -> None:
    """Spin ``executor`` until ``future`` is done, ``stop()`` is true or ``context`` shuts down.

    Always with a finite timeout: the EventsExecutor of these rclpy wheels busy-waits at 100 % CPU in
    ``spin()`` and in ``spin_until_future_complete`` without one, and a finite timeout also hands control
    back to Python regularly so signal handlers run.
    """
    from rclpy.task import Future

    if future is None:
        future = Future()  # never done: spin until stop() or shutdown
    while not future.done() and (context is None or context.ok()) and not (stop is not None and stop()):
        executor.spin_until_future_complete(future, timeout_sec=period)


def resolve_key(node: Node, key: SwarmKey | str | None) -> SwarmKey | None:
    """Declare the ``key_file`` parameter on ``node`` and return the key the node uses.

    ``key`` a SwarmKey or None wins; :data:`AUTO_KEY` reads the ``key_file`` parameter, else
    ``$SWARMNAV_KEY`` (:func:`msgs_json.load_key`). Raises :class:`msgs_json.AuthError` (a ValueError) for
    an unreadable or malformed key.
    """
    path = str(node.declare_parameter("key_file", "").value)
    if isinstance(key, SwarmKey) or key is None:
        return key
    if key != AUTO_KEY:
        raise ValueError(f"key: expected a SwarmKey, None or {AUTO_KEY!r}, got {key!r}")
    return load_key(path) if path else load_key()


def run_node(make_node: Callable[[], _N], args: list[str] | None, name: str, *,
             stop: Callable[[_N], bool] | None = None, future: Callable[[_N], Any] | None = None,
             finish: Callable[[_N], None] | None = None) -> None:
    """The body of every node's ``main``: init with ``args``, build the node, spin it, shut down.

    Parameters
    ----------
    make_node : callable
        ``make_node()`` -> the node, called inside the rclpy session (so its parameters come from ``args``).
    args : list of str or None
        The command line for ``rclpy.init`` (None = ``sys.argv``).
    name : str
        The program's name in a parameter error: ``"<name>: <message>"`` on stderr, exit status 2.
    stop : callable, optional
        ``stop(node)`` true ends the spin.
    future : callable, optional
        ``future(node)`` -> a future whose completion ends the spin.
    finish : callable, optional
        ``finish(node)`` once the spin is over however it ended (also on Ctrl-C), still inside the session:
        write results, say.

    Ctrl-C and an external shutdown end the program quietly.

    Raises
    ------
    SystemExit
        Status 2 when ``make_node`` raises ValueError (a bad parameter or key).
    """
    from rclpy.experimental import EventsExecutor

    try:
        with ros_session(args):
            try:
                node = make_node()
            except ValueError as exc:
                print(f"{name}: {exc}", file=sys.stderr)
                raise SystemExit(2) from None
            executor = EventsExecutor()
            executor.add_node(node)
            try:
                spin_until(executor, context=node.context, stop=None if stop is None else (lambda: stop(node)),
                           future=None if future is None else future(node))
            finally:
                if finish is not None:
                    finish(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
