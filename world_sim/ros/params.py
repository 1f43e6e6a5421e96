"""Scenario <-> ROS parameters: one flat namespace, the scenario's own key names.

Points are 2-float arrays, ``obstacles`` a flat float array ``[x, y, r, ...]``, ``targets`` one
``[x, y, ...]``, ``d_bar`` an integer with 0 meaning "estimate" and ``rbf_smoothing`` a double with -1
meaning "auto" (a ROS parameter has one type, so it cannot be a number or a string; the navigator's
parameter says the same). Every parameter is declared through :func:`msgs_json.ros.declare_checked`: a
value of the wrong type is a one-line ValueError naming it (an integer is taken for a double), and the
values then pass the scenario's own rules (:func:`world_sim.sim.scenario.from_mapping`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter

from msgs_json.ros import declare_checked
from robot_navigator.smoothing import AUTO_PARAMETER as AUTO_SMOOTHING
from world_sim.ros.timeouts import AUTO, check_timeout
from world_sim.sim.scenario import KINDS, Scenario, from_mapping

__all__ = ["declare_scenario_parameters", "scenario_from_parameters", "WorldNodeOptions", "declare_world_parameters"]


def _to_param_value(kind: str, value: Any) -> Any:
    if kind == "point":
        return [float(v) for v in value]
    if kind in ("circles", "points"):
        return [float(v) for item in value for v in item]
    if kind == "optional_int":
        return 0 if value is None else int(value)  # 0 = estimate d_bar
    if kind == "float_or_auto":
        return AUTO_SMOOTHING if value == "auto" else float(value)
    return value


def declare_scenario_parameters(node: Node, scenario: Scenario | None = None, *,
                                ignore_override: bool = False) -> dict[str, Any]:
    """Declare every scenario key as a parameter of ``node``; return the values in scenario form.

    Points are 2-float arrays, ``obstacles`` a flat float array ``[x, y, r, ...]``, ``d_bar`` an
    integer with 0 meaning "estimate" and ``rbf_smoothing`` a double with -1 meaning "auto".
    """
    scenario = scenario if scenario is not None else Scenario()
    values: dict[str, Any] = {}
    for key, kind in KINDS.items():
        default = _to_param_value(kind, getattr(scenario, key))
        if kind in ("circles", "points") and not default:
            # An empty list has no ROS type of its own; declare the type, leave it unset.
            value = declare_checked(node, key, Parameter.Type.DOUBLE_ARRAY, ignore_override=ignore_override)
            value = list(value) if value is not None else []
        else:
            try:
                value = declare_checked(node, key, default, ignore_override=ignore_override)
            except ValueError as exc:
                if kind == "float_or_auto":  # e.g. -p rbf_smoothing:=auto, a string
                    raise ValueError(f"{exc} (auto is -1 as a ROS parameter)") from None
                raise
        values[key] = value
    return values


def scenario_from_parameters(values: dict[str, Any]) -> Scenario:
    """The scenario described by :func:`declare_scenario_parameters`' values."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        kind = KINDS[key]
        if kind == "circles":
            flat = [float(v) for v in value]
            if len(flat) % 3:
                raise ValueError(f"obstacles: expected a flat list [x, y, r, ...], got {len(flat)} numbers")
            value = [flat[i:i + 3] for i in range(0, len(flat), 3)]
        elif kind == "points":
            flat = [float(v) for v in value]
            if len(flat) % 2:
                raise ValueError(f"{key}: expected a flat list [x, y, ...], got {len(flat)} numbers")
            value = [flat[i:i + 2] for i in range(0, len(flat), 2)]
        elif kind == "point":
            value = list(value)
        elif kind == "optional_int":
            value = None if int(value) == 0 else int(value)
        elif kind == "float_or_auto":
            value = "auto" if value == AUTO_SMOOTHING else value
        out[key] = value
    return from_mapping(out, source="parameters")


@dataclass(frozen=True)
class WorldNodeOptions:
    """How the world node runs the mission over ROS (the defaults of its node parameters).

    ``latency`` None means the scenario's; ``dead_after`` (seconds, 0 = never, -1 = auto) is how long a sensor
    may keep the world waiting before it is marked dead; ``discovery_timeout`` (seconds, 0 = never, -1 = auto)
    how long it waits for every sensor to appear (auto: :mod:`world_sim.ros.timeouts`, both scale with N);
    ``detect_in_rx``: each epoch's detection goes inside the sensor's rx (one message per sensor and epoch
    instead of two, the default; false adds a ``detect`` topic per sensor; the mission is the same);
    ``relays``: how many radio relays (:mod:`world_sim.relay`) hold the sensors' topics for the world (0 = the
    world holds them itself; the relays are started beside it, ``python -m world_sim.relay``).
    """

    lockstep: bool = True
    epoch_rate_hz: float = 10.0
    latency: float | None = None
    discovery_timeout: float = AUTO
    resend_period: float = 2.0
    marker_every: int = 5
    missing_tx: str = "drop"
    dead_after: float = AUTO
    detect_in_rx: bool = True
    relays: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.relays, bool) or not isinstance(self.relays, int) or self.relays < 0:
            raise ValueError(f"relays: must be an integer >= 0 (0 = none), got {self.relays!r}")
        check_timeout("dead_after", self.dead_after)
        if not self.epoch_rate_hz > 0:
            raise ValueError(f"epoch_rate_hz: must be > 0, got {self.epoch_rate_hz!r}")
        if self.latency is not None and self.latency < 0:
            raise ValueError(f"latency: must be >= 0, got {self.latency!r}")
        if not self.resend_period > 0:
            raise ValueError(f"resend_period: must be > 0, got {self.resend_period!r}")
        if self.missing_tx not in ("drop", "last"):
            raise ValueError(f"missing_tx: must be 'drop' or 'last', got {self.missing_tx!r}")
        check_timeout("discovery_timeout", self.discovery_timeout)
        if not self.marker_every >= 0:
            raise ValueError(f"marker_every: must be >= 0 (0 = never), got {self.marker_every!r}")


def declare_world_parameters(node: Node, scenario: Scenario, options: WorldNodeOptions) -> WorldNodeOptions:
    """Declare the scenario's keys and the world node's options as ``node``'s parameters; return the options.

    A value given on the command line (``-p lockstep:=false``) wins over ``options``; ``latency`` is a
    scenario key, and an ``options.latency`` overrides the scenario's.
    """
    declare_scenario_parameters(node, scenario, ignore_override=True)
    values = {f.name: declare_checked(node, f.name, type(getattr(options, f.name))(getattr(options, f.name)))
              for f in fields(WorldNodeOptions) if f.name != "latency"}
    latency = float(scenario.latency if options.latency is None else options.latency)
    if latency != scenario.latency:
        node.set_parameters([Parameter("latency", Parameter.Type.DOUBLE, latency)])
    return WorldNodeOptions(**values, latency=latency)
