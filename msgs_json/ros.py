"""The ROS side of the swarm's messages: QoS profiles, the rclpy session, spinning, keys, a node's main.

The only module of :mod:`msgs_json` that imports rclpy; everything else in the package is plain Python.
One definition of each QoS profile, used by both ends of every topic (a mismatch in reliability or
durability silently connects nothing).
"""

from __future__ import annotations

import array
import contextlib
import os
import re
import signal
import sys
import tempfile
import time
from typing import Any, Callable, Iterator, TypeVar

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from .auth import SwarmKey, load_key
from .keys import NodeKey, TopicKeys
from .files import read_yaml

__all__ = ["PrivateRos", "close_ros", "hosted_context", "AUTO_KEY", "SENSOR_QOS", "LATCHED_QOS", "STREAM_QOS", "RosArgumentError", "check_params_file",
           "ros_session", "spin_until", "declare_checked", "resolve_key", "run_node", "check_parameters",
           "SWARM_PARAMETERS"]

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


class RosArgumentError(ValueError):
    """The ROS command line (``--ros-args ...``) cannot be used: a params file or an override rule. One line."""


def _params_files(args: list[str]) -> list[str]:
    """The ``--params-file`` paths of the ``--ros-args`` parts of ``args``."""
    out, inside = [], False
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            inside = True
        elif arg == "--":
            inside = False
        elif inside and arg == "--params-file" and i + 1 < len(args):
            out.append(args[i + 1])
    return out


def check_params_file(path: str) -> None:
    """Raise :class:`RosArgumentError` unless ``path`` is a readable YAML mapping (what rcl can parse further).

    The messages are the scenario file's (:func:`world_sim.sim.scenario.load_scenario`), with
    ``--params-file`` for ``--scenario``.
    """
    try:
        loaded = read_yaml(path, "--params-file")
    except ValueError as exc:
        raise RosArgumentError(str(exc)) from None
    if not isinstance(loaded, dict):
        raise RosArgumentError(f"--params-file {path}: expected a mapping of node names to "
                               "{ros__parameters: {...}}")


def _rcl_message(exc: Exception) -> str:
    """rcl's argument error in one line: without the prefix, the C source locations and line breaks."""
    text = str(exc).replace("failed to initialize rcl: ", "", 1)
    text = re.sub(r",? at /[^,]*:\d+", "", text)
    return " ".join(text.split())


@contextlib.contextmanager
def _quiet_stderr(keep: Callable[[], bool]) -> Iterator[None]:
    """Hold what C code writes on file descriptor 2; write it out afterwards only if ``keep()``.

    rcl logs "Failed to parse global arguments" on stderr beside the error it raises; the caller words
    that error in one line itself.
    """
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to hold
        yield
        return
    with tempfile.TemporaryFile() as held:
        sys.stderr.flush()
        os.dup2(held.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            if keep():
                held.seek(0)
                data = held.read()
                if data:
                    os.write(2, data)


@contextlib.contextmanager
def ros_session(args: list[str] | None = None, *, own_signals: bool = False) -> Iterator[None]:
    """``rclpy.init(args=args)`` ... ``rclpy.try_shutdown()``, the ros2/examples ``with rclpy.init()``.

    Jazzy's ``rclpy.init`` returns None (it is a context manager only from Kilted on).

    Raises
    ------
    RosArgumentError
        A ``--params-file`` that cannot be read or is not YAML, or any other ROS argument rcl refuses
        (one line; rcl's own log lines about it are held back).
    """
    for path in _params_files(sys.argv if args is None else args):
        check_params_file(path)
    failed: list[Exception] = []
    with _quiet_stderr(keep=lambda: not failed):
        try:
            # own_signals: the caller handles SIGINT/SIGTERM itself (rclpy's handler would raise
            # KeyboardInterrupt wherever the executor happens to be, even inside its C++ callbacks).
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO if own_signals
                       else SignalHandlerOptions.ALL)
        except _rclpy.RCLError as exc:  # rcl refused the arguments
            failed.append(exc)
    if failed:
        raise RosArgumentError(_rcl_message(failed[0])) from None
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


#: How each parameter type is named when a value of another type was given (the scenario's words).
_EXPECTED = {
    Parameter.Type.BOOL: "true or false", Parameter.Type.INTEGER: "an integer", Parameter.Type.DOUBLE: "a number",
    Parameter.Type.STRING: "a string", Parameter.Type.INTEGER_ARRAY: "a list of integers",
    Parameter.Type.DOUBLE_ARRAY: "a list of numbers", Parameter.Type.STRING_ARRAY: "a list of strings",
    Parameter.Type.BOOL_ARRAY: "a list of true or false",
}


def _coerce(name: str, kind: Parameter.Type, value: Any) -> Any:
    """``value`` as a ``kind`` parameter: an integer is taken for a double (and a whole double for an
    integer, as a scenario file takes it); anything else of another type is a ValueError."""
    if kind == Parameter.Type.DOUBLE and type(value) is int:
        return float(value)
    if kind == Parameter.Type.INTEGER and type(value) is float and value.is_integer():
        return int(value)
    if kind == Parameter.Type.DOUBLE_ARRAY and value is not None and not isinstance(value, (str, bytes)) \
            and all(type(v) in (int, float) for v in value):
        return [float(v) for v in value]
    shown = list(value) if isinstance(value, (list, tuple, array.array)) else value
    raise ValueError(f"{name}: expected {_EXPECTED.get(kind, kind.name.lower())}, got {shown!r}")


def declare_checked(node: Node, name: str, default: Any, *, ignore_override: bool = False) -> Any:
    """``node.declare_parameter(name, default).value``, with a one-line ValueError for a value of a wrong type.

    The parameter's type is that of ``default`` (or ``default`` itself, a :class:`rclpy.parameter.Parameter.Type`,
    for an array that has no value by default). rclpy refuses a given value of another type with an
    :class:`~rclpy.exceptions.InvalidParameterTypeException` (and a traceback); here an integer given for a
    double (``-p theta:=1``, a YAML ``1``) is taken as that number, an integral double for an integer, and
    anything else is ``"<name>: expected <type>, got <value>"``. The parameter stays statically typed: the
    given value is read once through a dynamically typed declaration, then the parameter is declared again
    with its own type and the converted value.
    """
    try:
        return node.declare_parameter(name, default, ignore_override=ignore_override).value
    except InvalidParameterTypeException:
        pass
    kind = default if isinstance(default, Parameter.Type) else Parameter.Type.from_parameter_value(default)
    given = node.declare_parameter(name, None, ParameterDescriptor(dynamic_typing=True)).value
    node.undeclare_parameter(name)
    value = _coerce(name, kind, given)
    return node.declare_parameter(name, value, ignore_override=True).value


def resolve_key(node: Node, key: NodeKey | str | None) -> NodeKey | None:
    """Declare the ``key_file`` parameter on ``node`` and return the key the node uses.

    ``key`` a SwarmKey, TopicKeys or None wins; :data:`AUTO_KEY` reads the ``key_file`` parameter (a swarm
    key or the node's topic keys, :func:`msgs_json.keys.load_key`), else ``$SWARMNAV_KEY``. Raises
    :class:`msgs_json.AuthError` (a ValueError) for an unreadable or malformed key file.
    """
    path = str(declare_checked(node, "key_file", ""))
    if isinstance(key, (SwarmKey, TopicKeys)) or key is None:
        return key
    if key != AUTO_KEY:
        raise ValueError(f"key: expected a SwarmKey, TopicKeys, None or {AUTO_KEY!r}, got {key!r}")
    return load_key(path) if path else load_key()


#: Every parameter a swarmnav node declares (world_sim, robot_navigator, sensor_agent): a wildcard section
#: (``/**``) of a shared params file may hold any of them for another node. A test holds this to what the
#: three nodes declare.
SWARM_PARAMETERS = frozenset("""
    actuation_noise area_height area_width bounds channels d_bar d_bar_epochs d_bar_tail dead_after dead_end_decisions
    detect_in_rx discovery_timeout dt epoch_rate_hz epsilon escape_turn failure_epoch failure_fraction
    goal_tolerance gossip insider_belief insider_mode insiders kernel key_file landmark_noise landmark_range latency loc_noise
    lockstep margin_sigmas marker_every
    max_epochs message_lifetime missing_tx ml_samples n_sensors obstacles obstacles_block_radio
    odometry_noise omega_max out p_d_max packet_loss plan_iterations plan_max_steps plan_min_steps plan_step
    r_hs rbf_sigma rbf_smoothing relays resend_period robot_range robot_start robot_yaw robust seed sensor_id
    sensor_range sensor_speed start_type_description_service stop_epoch target target_motion target_speed
    targets theta trace tracking trust use_sim_time v_max v_min waypoint_grid weighting""".split())


def check_parameters(node: Node, args: list[str] | None, program: str, *, stream: Any = None) -> list[str]:
    """Refuse a parameter given to ``node`` by name that it does not declare; warn of a wildcard one that no
    swarmnav node declares. Returns the warnings (each said once on ``stream``, default stderr).

    Addressed to the node by name (a mistake when it does not take it): a plain ``-p name:=v`` (a
    ``ros2 run`` process holds one node), ``-p node:name:=v`` and the params file sections keyed by the
    node's name (:mod:`msgs_json.overrides`). A node may be addressed by more than its own name: its
    ``addressed_as`` attribute lists the others (a sensor reads the section of the name it was started as).
    A wildcard section (``/**``) is every node's, so a name there that this node does not take may be
    another's: refused nowhere, and said in a warning only when no swarmnav node takes it
    (:data:`SWARM_PARAMETERS`; a user's own nodes may share the file). An override from elsewhere (given in
    code) counts as addressed. ``args`` None is ``sys.argv``, as for ``rclpy.init``.

    Raises
    ------
    ValueError
        ``"<name>: no such parameter of <node> (did you mean <near>?)"``, naming the file's section when it
        came from one. A second call on the same node checks nothing and says nothing again.
    """
    import difflib

    from .overrides import override_sources

    if getattr(node, "_swarmnav_checked", None) is not None:
        return node._swarmnav_checked
    declared = set(node.list_parameters([], 0).names)
    given = sorted(set(getattr(node, "_parameter_overrides", {})) - declared)
    names = [node.get_name(), *getattr(node, "addressed_as", ())]
    sources = override_sources(sys.argv if args is None else args, names, node.get_namespace()) if given else {}
    warnings = []
    for name in given:
        near = difflib.get_close_matches(name, sorted(declared), n=1, cutoff=0.6)
        hint = (" (a parameter of another swarmnav node)" if name in SWARM_PARAMETERS
                else f" (did you mean {near[0]}?)" if near else "")
        found = sources.get(name, [])
        named = [src for src in found if src.addressed]
        if named or not found:
            where = "" if not named or named[0].path is None else f", in {named[0].describe()}"
            raise ValueError(f"{name}: no such parameter of {node.get_name()}{hint}{where}")
        if name not in SWARM_PARAMETERS:
            near = difflib.get_close_matches(name, sorted(SWARM_PARAMETERS), n=1, cutoff=0.6)
            hint = f" (did you mean {near[0]}?)" if near else ""
            warnings.append(f"{program}: warning: {name}: no swarmnav node takes this parameter{hint}, in "
                            f"{found[0].describe()}; ignored")
    stream = sys.stderr if stream is None else stream
    for line in warnings:
        print(line, file=stream, flush=True)
    node._swarmnav_checked = warnings
    return warnings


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

    Ctrl-C (SIGINT), SIGTERM and an external shutdown end the spin quietly: the signals only set a flag
    that the spin loop reads (at most ``spin_until``'s period later), so no KeyboardInterrupt is ever raised
    inside the executor; ``finish`` still runs.

    Raises
    ------
    SystemExit
        Status 2 when the ROS arguments cannot be used (:func:`ros_session`) or ``make_node`` raises
        ValueError (a bad parameter or key): ``"<name>: <message>"``, one line, no traceback.
    """
    from rclpy.experimental import EventsExecutor

    signalled: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: signalled.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with contextlib.ExitStack() as session:
            try:
                session.enter_context(ros_session(args, own_signals=True))
                node = make_node()
                check_parameters(node, args, name)
            except ValueError as exc:
                print(f"{name}: {exc}", file=sys.stderr)
                raise SystemExit(2) from None
            executor = EventsExecutor()
            executor.add_node(node)
            try:
                spin_until(executor, context=node.context,
                           stop=lambda: bool(signalled) or (stop is not None and stop(node)),
                           future=None if future is None else future(node))
            finally:
                if finish is not None:
                    finish(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def close_ros(executor: Any, nodes: list[Any], context: Any) -> None:
    """Tear down in the one order that cannot hang: the executor, then the nodes, then the context.

    An EventsExecutor left to the garbage collector releases its entities' QoS event handlers after the
    context is gone, and that release can spin for ever; so it is shut down first, its nodes removed, and
    each node destroyed (its DDS participant goes now, not at some collection).
    """
    if executor is not None:
        for node in nodes:
            try:
                executor.remove_node(node)
            except Exception:  # noqa: BLE001 - never added, or already removed
                pass
        executor.shutdown()
    for node in nodes:
        try:
            node.destroy_node()
        except Exception:  # noqa: BLE001 - already destroyed with its context
            pass
    if context is not None and context.ok():
        rclpy.shutdown(context=context)


def hosted_context(domain_id: int, *, parent_pid: int | None = None,
                   args: list[str] | None = None) -> tuple[Any, list[int]]:
    """Start the ROS side of a process that serves a parent (a worker, a radio relay, a floor's peer).

    The process dies with its parent (:func:`~msgs_json.parent.die_with_parent`); SIGINT and SIGTERM append
    to the returned list instead of raising, so its spin loop ends cleanly (``stop=lambda: bool(stopped)``);
    rclpy gets a Context of its own on ``domain_id`` with no signal handlers of its own.

    Returns
    -------
    context : rclpy.context.Context
        Initialised; the caller shuts it down (:func:`close_ros`).
    stopped : list of int
        The signals received so far.
    """
    from rclpy.context import Context

    from .parent import die_with_parent

    die_with_parent(parent_pid)
    stopped: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stopped.append(signum))
    context = Context()
    rclpy.init(context=context, domain_id=domain_id, args=args or [], signal_handler_options=SignalHandlerOptions.NO)
    return context, stopped


class PrivateRos:
    """A Context of its own on ``domain_id`` (no signal handlers) with an EventsExecutor over its nodes.

    What a tool or a test needs to run nodes in process, isolated from every other ROS system on the machine.
    """

    def __init__(self, domain_id: int, args: list[str] | None = None) -> None:
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor

        self.domain_id = domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, args=args or [],
                   signal_handler_options=SignalHandlerOptions.NO)
        self.executor = EventsExecutor(context=self.context)
        self.nodes: list[Any] = []

    def add(self, node: Any) -> Any:
        """Spin ``node`` with the others; it is destroyed by :meth:`close`."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``predicate()`` is true; False on timeout."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def close(self) -> None:
        close_ros(self.executor, self.nodes, self.context)

