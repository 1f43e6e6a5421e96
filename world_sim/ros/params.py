"""Scenario <-> ROS parameters: one flat namespace, the scenario's own key names.

Points are 2-float arrays, ``obstacles`` a flat float array ``[x, y, r, ...]`` and ``d_bar`` an integer
with 0 meaning "estimate".
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter

from world_sim.sim.scenario import KINDS, Scenario, from_mapping

__all__ = ["declare_scenario_parameters", "scenario_from_parameters"]


def _to_param_value(kind: str, value: Any) -> Any:
    if kind == "point":
        return [float(v) for v in value]
    if kind == "circles":
        return [float(v) for circle in value for v in circle]
    if kind == "optional_int":
        return 0 if value is None else int(value)  # 0 = estimate d_bar
    return value


def declare_scenario_parameters(node: Node, scenario: Scenario | None = None, *,
                                ignore_override: bool = False) -> dict[str, Any]:
    """Declare every scenario key as a parameter of ``node``; return the values in scenario form.

    Points are 2-float arrays, ``obstacles`` a flat float array ``[x, y, r, ...]`` and ``d_bar`` an
    integer with 0 meaning "estimate".
    """
    scenario = scenario if scenario is not None else Scenario()
    values: dict[str, Any] = {}
    for key, kind in KINDS.items():
        default = _to_param_value(kind, getattr(scenario, key))
        if kind == "circles" and not default:
            # An empty list has no ROS type of its own; declare the type, leave it unset.
            p = node.declare_parameter(key, Parameter.Type.DOUBLE_ARRAY, ignore_override=ignore_override)
            value = list(p.value) if p.value is not None else []
        else:
            p = node.declare_parameter(key, default, ignore_override=ignore_override)
            value = p.value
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
        elif kind == "point":
            value = list(value)
        elif kind == "optional_int":
            value = None if int(value) == 0 else int(value)
        out[key] = value
    return from_mapping(out, source="parameters")
