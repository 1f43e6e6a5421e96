"""The mission scenario: a typed, validated configuration.

Defaults are the values of §5 of Jha et al. (2016). One flat namespace of
snake_case keys serves the YAML scenario files, ``--set key=value`` on the
command line, the trace header, the ROS parameters of the nodes and the sweep
grid, so a name means the same thing everywhere.

Nothing here imports rclpy.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

import yaml

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_overrides", "KERNELS"]

#: RBF kernels of Table 1, by their scenario name.
KERNELS = ("imq", "gaussian", "tps")
GOSSIPS = ("biased", "unbiased")
WEIGHTINGS = ("beta", "degree")


class ScenarioError(ValueError):
    """A scenario key is unknown, of the wrong type or out of range.

    The message is one line and names the key.
    """


@dataclass(frozen=True)
class Scenario:
    """Every parameter of a mission. Units: length in area units, time in time units."""

    # --- area and sensors (§5) ---
    area_width: float = 500.0
    area_height: float = 500.0
    n_sensors: int = 150
    sensor_range: float = 50.0  # R_s
    sensor_speed: float = 5.0  # constant speed of the 2-D random walk
    dt: float = 1.0  # one step of the fast time scale t
    message_lifetime: int = 1  # L_m: fast steps per gossip epoch
    # --- target (§3, §5) ---
    target: tuple[float, float] = (400.0, 200.0)
    p_d_max: float = 0.9  # P_D at the target's centre
    r_hs: float = 20.0  # P_D(r_hs) = 0.5, linear decay
    # --- gossip (§2.2, Algorithm 1) ---
    theta: float = 0.02
    gossip: str = "biased"
    weighting: str = "beta"
    d_bar: int | None = None  # None: estimated offline from the degree distribution
    d_bar_tail: float = 0.001  # Pr(d_i > d_bar) <= d_bar_tail
    d_bar_epochs: int = 200  # epochs simulated to estimate the degree distribution
    # --- robot (§4, Eq. 9) ---
    robot_start: tuple[float, float] = (1.0, 1.0)
    robot_yaw: float = 0.7853981633974483  # facing into the area from the corner
    robot_range: float = 150.0  # R_r
    epsilon: float = 20.0  # mission ends within epsilon of the target (= r_hs)
    v_min: float = 2.0
    v_max: float = 10.0
    omega_max: float = 0.5  # psi, rad per time unit
    kernel: str = "imq"
    rbf_sigma: float = 50.0  # sigma of Table 1 (imq, gaussian); = R_s
    rbf_smoothing: float = 0.0
    waypoint_grid: float = 5.0  # spacing of the grid over which argmax F is taken
    loc_noise: float = 0.0  # d: sigma per axis of the relative positions
    ml_samples: int = 1000  # M of the ML waypoint (Fig. 9), used when loc_noise > 0
    # --- planning (Algorithm 3) ---
    plan_iterations: int = 3000  # K
    plan_step: float = 0.5  # propagation step size
    plan_min_steps: int = 1
    plan_max_steps: int = 10
    goal_tolerance: float = 5.0
    # --- obstacles: circles (x, y, radius) ---
    obstacles: tuple[tuple[float, float, float], ...] = ()
    # --- radio and faults ---
    packet_loss: float = 0.0
    latency: float = 0.0  # seconds, ROS channel only
    failure_fraction: float = 0.0  # fraction of sensors that stop
    failure_epoch: int = 20  # epoch at which they stop
    # --- intruders inside the swarm ---
    insiders: int = 0  # sensors with the key that always claim insider_belief
    insider_belief: float = 1.0
    robust: bool = False  # ignore beliefs the neighbourhood cannot explain (sensors and robot)
    # --- mission ---
    max_epochs: int = 600
    seed: int = 0

    def __post_init__(self) -> None:
        _validate(self)

    # ------------------------------------------------------------------
    @property
    def p_d_zero_radius(self) -> float:
        """Distance at which the linear P_D reaches 0 (P_D(r_hs) = 0.5)."""
        return self.r_hs * self.p_d_max / (self.p_d_max - 0.5)

    @property
    def epoch_duration(self) -> float:
        """Length of one gossip epoch in time units (L_m steps of dt)."""
        return self.message_lifetime * self.dt

    def replace(self, **changes: Any) -> "Scenario":
        """A copy with ``changes`` applied and validated."""
        return from_mapping({**self.to_dict(), **changes})

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON/YAML-serialisable values (tuples become lists)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            out[f.name] = _plain(getattr(self, f.name))
        return out


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


# ----------------------------------------------------------------------
# Coercion: from YAML values or from command-line strings.

_FIELD_TYPES: dict[str, str] = {
    "target": "point",
    "robot_start": "point",
    "obstacles": "circles",
    "d_bar": "optional_int",
}


def _kind(name: str, default: Any) -> str:
    if name in _FIELD_TYPES:
        return _FIELD_TYPES[name]
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    return "str"


_DEFAULTS = {f.name: f.default for f in fields(Scenario)}
KINDS = {name: _kind(name, d) for name, d in _DEFAULTS.items()}


def _to_float(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ScenarioError(f"{key}: expected a number, got {value!r}")
    try:
        out = float(value)
    except ValueError:
        raise ScenarioError(f"{key}: expected a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ScenarioError(f"{key}: must be finite, got {value!r}")
    return out


def _to_int(key: str, value: Any) -> int:
    if isinstance(value, bool):
        raise ScenarioError(f"{key}: expected an integer, got {value!r}")
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, int):
        return value
    if isinstance(value, str):
        try:
            return int(value.strip())
        except ValueError:
            pass
    raise ScenarioError(f"{key}: expected an integer, got {value!r}")


def _coerce(key: str, value: Any) -> Any:
    kind = KINDS[key]
    if kind == "float":
        return _to_float(key, value)
    if kind == "int":
        return _to_int(key, value)
    if kind == "optional_int":
        if value is None or (isinstance(value, str) and value.strip().lower() in ("auto", "none", "null", "")):
            return None
        return _to_int(key, value)
    if kind == "bool":
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("true", "false", "1", "0", "yes", "no", "on", "off"):
            return value.strip().lower() in ("true", "1", "yes", "on")
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        raise ScenarioError(f"{key}: expected true or false, got {value!r}")
    if kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(f"{key}: expected a string, got {value!r}")
        return value.strip()
    if kind == "point":
        if isinstance(value, str):
            value = [v for v in value.replace("[", "").replace("]", "").split(",") if v.strip()]
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ScenarioError(f"{key}: expected two numbers x,y, got {value!r}")
        return (_to_float(key, value[0]), _to_float(key, value[1]))
    if kind == "circles":
        if isinstance(value, str):
            text = value.strip()
            if text in ("", "[]", "none"):
                return ()
            try:
                value = yaml.safe_load(text if text.startswith("[") else f"[{text}]")
            except yaml.YAMLError:
                raise ScenarioError(f"{key}: expected [[x, y, r], ...], got {value!r}") from None
            if value and not isinstance(value[0], (list, tuple)):
                value = [value]
        if value is None:
            return ()
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{key}: expected [[x, y, r], ...], got {value!r}")
        circles = []
        for item in value:
            if not isinstance(item, (list, tuple)) or len(item) != 3:
                raise ScenarioError(f"{key}: each obstacle is [x, y, r], got {item!r}")
            circles.append(tuple(_to_float(key, v) for v in item))
        return tuple(circles)
    raise AssertionError(kind)  # pragma: no cover


# ----------------------------------------------------------------------
# Validation of ranges and of consistency between keys.

def _require(cond: bool, key: str, what: str, value: Any) -> None:
    if not cond:
        raise ScenarioError(f"{key}: {what}, got {value!r}")


def _validate(s: Scenario) -> None:
    pos = ("area_width", "area_height", "sensor_range", "sensor_speed", "dt", "r_hs", "robot_range",
           "epsilon", "v_max", "omega_max", "rbf_sigma", "waypoint_grid", "plan_step", "goal_tolerance")
    for key in pos:
        _require(getattr(s, key) > 0, key, "must be > 0", getattr(s, key))
    for key in ("n_sensors", "message_lifetime", "d_bar_epochs", "ml_samples", "plan_iterations",
                "plan_min_steps", "max_epochs"):
        _require(getattr(s, key) >= 1, key, "must be >= 1", getattr(s, key))
    _require(s.plan_max_steps >= s.plan_min_steps, "plan_max_steps", "must be >= plan_min_steps",
             s.plan_max_steps)
    _require(0 < s.theta < 1, "theta", "must be in (0, 1)", s.theta)
    _require(0.5 < s.p_d_max <= 1, "p_d_max", "must be in (0.5, 1]", s.p_d_max)
    _require(0 < s.d_bar_tail < 1, "d_bar_tail", "must be in (0, 1)", s.d_bar_tail)
    _require(s.d_bar is None or s.d_bar >= 1, "d_bar", "must be >= 1 or auto", s.d_bar)
    _require(0 <= s.v_min <= s.v_max, "v_min", "must be in [0, v_max]", s.v_min)
    _require(s.kernel in KERNELS, "kernel", f"must be one of {', '.join(KERNELS)}", s.kernel)
    _require(s.gossip in GOSSIPS, "gossip", f"must be one of {', '.join(GOSSIPS)}", s.gossip)
    _require(s.weighting in WEIGHTINGS, "weighting", f"must be one of {', '.join(WEIGHTINGS)}",
             s.weighting)
    for key in ("rbf_smoothing", "loc_noise", "latency"):
        _require(getattr(s, key) >= 0, key, "must be >= 0", getattr(s, key))
    for key in ("packet_loss", "failure_fraction"):
        _require(0 <= getattr(s, key) <= 1, key, "must be in [0, 1]", getattr(s, key))
    _require(s.failure_epoch >= 0, "failure_epoch", "must be >= 0", s.failure_epoch)
    _require(0 <= s.insiders <= s.n_sensors, "insiders", "must be in [0, n_sensors]", s.insiders)
    _require(0 <= s.insider_belief <= 1, "insider_belief", "must be in [0, 1]", s.insider_belief)
    _require(s.seed >= 0, "seed", "must be >= 0", s.seed)
    for key in ("target", "robot_start"):
        x, y = getattr(s, key)
        _require(0 <= x <= s.area_width and 0 <= y <= s.area_height, key, "must lie inside the area",
                 list(getattr(s, key)))
    for x, y, r in s.obstacles:
        _require(r > 0, "obstacles", "radius must be > 0", [x, y, r])
        _require(math.hypot(s.robot_start[0] - x, s.robot_start[1] - y) > r, "obstacles",
                 "robot_start lies inside an obstacle", [x, y, r])


# ----------------------------------------------------------------------
# Construction.

def from_mapping(values: Mapping[str, Any], *, source: str = "scenario") -> Scenario:
    """Build a scenario from a mapping of keys to YAML-ish values.

    Raises
    ------
    ScenarioError
        On an unknown key, a value of the wrong type or out of range.
    """
    if not isinstance(values, Mapping):
        raise ScenarioError(f"{source}: expected a mapping of keys to values, got {type(values).__name__}")
    kwargs = {}
    for key, value in values.items():
        if key not in _DEFAULTS:
            raise ScenarioError(f"{key}: unknown scenario key (known: {', '.join(sorted(_DEFAULTS))})")
        kwargs[key] = _coerce(key, value)
    return Scenario(**kwargs)


def parse_overrides(items: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Parse ``key=value`` strings into a mapping (values still strings)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected key=value")
        if key not in _DEFAULTS:
            raise ScenarioError(f"{key}: unknown scenario key (known: {', '.join(sorted(_DEFAULTS))})")
        out[key] = value
    return out


def load_scenario(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None,
                  *, seed: int | None = None) -> Scenario:
    """Load a YAML scenario file (or the defaults), then apply overrides and seed.

    The YAML file is either a flat mapping of scenario keys or, for ROS
    parameter files, ``<node>: {ros__parameters: {...}}``.
    """
    values: dict[str, Any] = {}
    if path is not None:
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise ScenarioError(f"--scenario {p}: cannot read ({exc.strerror})") from None
        try:
            loaded = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            raise ScenarioError(f"--scenario {p}: not valid YAML{where}") from None
        if loaded is None:
            loaded = {}
        if not isinstance(loaded, dict):
            raise ScenarioError(f"--scenario {p}: expected a mapping of scenario keys")
        if len(loaded) == 1:
            only = next(iter(loaded.values()))
            if isinstance(only, dict) and "ros__parameters" in only:
                loaded = only["ros__parameters"] or {}
        values.update(loaded)
    if overrides:
        values.update(overrides)
    if seed is not None:
        values["seed"] = seed
    return from_mapping(values)


def scenario_field_names() -> list[str]:
    """Every scenario key, in declaration order."""
    return [f.name for f in dataclasses.fields(Scenario)]
