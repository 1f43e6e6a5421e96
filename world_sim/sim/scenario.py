"""The mission scenario: a typed, validated configuration.

Defaults are the values of §5 of Jha et al. (2016). One flat namespace of
snake_case keys serves the YAML scenario files, ``--set key=value`` on the
command line, the trace header, the ROS parameters of the nodes and the sweep
grid, so a name means the same thing everywhere.

Nothing here imports rclpy.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

import yaml

from msgs_json.files import read_yaml
from robot_navigator.clearance import ESCAPE_AIMS
from robot_navigator.tracking import TRACKING_MODES
from sensor_agent.insider import DEFAULT_TRUST, INSIDER_MODES, TRUST_RULES

from world_sim.errors import InputError
from world_sim.sim.rules import Rule, at_least, interval, key, non_negative, one_of, positive

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_overrides", "parameter_table", "KERNELS"]

#: RBF kernels of Table 1, by their scenario name.
KERNELS = ("imq", "gaussian", "tps")
GOSSIPS = ("biased", "unbiased")
WEIGHTINGS = ("beta", "degree")
#: How a moving target moves (``target_motion``).
TARGET_MOTIONS = ("random_walk", "heading")


def _inside_area(point: tuple[float, float], s: "Scenario") -> bool:
    return 0 <= point[0] <= s.area_width and 0 <= point[1] <= s.area_height


_INSIDE_AREA = Rule("inside the area", "must lie inside the area", _inside_area)
#: A ROS parameter is of one type: there rbf_smoothing is a double, and -1 stands for auto.
_SMOOTHING = Rule(">= 0 or auto", "must be >= 0 or auto (-1 as a ROS parameter)",
                  lambda v, s: v == "auto" or (isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0))
# ``targets``, when given, replaces ``target``: then its value does not matter.
_TARGET = Rule(_INSIDE_AREA.text, _INSIDE_AREA.message, lambda v, s: bool(s.targets) or _inside_area(v, s))
_TARGETS = Rule("[] or [[x, y], ...] inside the area", "each target must lie inside the area",
                lambda v, s: all(_inside_area(p, s) for p in v))


class ScenarioError(InputError):
    """A scenario key is unknown, of the wrong type or out of range.

    The message is one line and names the key.
    """


@dataclass(frozen=True)
class Scenario:
    """Every parameter of a mission. Units: length in area units, time in time units."""

    # --- area and sensors (§5) ---
    area_width: float = key(500.0, "width of the rectangular area", positive())
    area_height: float = key(500.0, "height of the rectangular area", positive())
    n_sensors: int = key(150, "number of mobile sensors N", at_least(1))
    sensor_range: float = key(50.0, "R_s: sensors within this distance talk to each other", positive())
    sensor_speed: float = key(5.0, "constant speed of each sensor's 2-D random walk", positive())
    dt: float = key(1.0, "one step of the fast time scale t", positive())
    message_lifetime: int = key(1, "L_m: fast steps per gossip epoch", at_least(1))
    # --- target (§3, §5) ---
    target: tuple[float, float] = key((400.0, 200.0), "the target's position (never told to the robot)",
                                      _TARGET)
    targets: tuple[tuple[float, float], ...] = key(
        (), "several targets [[x, y], ...], each a channel of its own; when given it replaces target and the "
        "robot must visit every one", _TARGETS, beyond_paper=True)
    target_speed: float = key(0.0, "speed of each target's motion (0: the targets stand still)",
                              non_negative(), beyond_paper=True)
    target_motion: str = key("random_walk", "how a moving target moves: random_walk: a fresh uniform heading "
                             "every step, as the sensors; heading: constant speed and heading (a vehicle), "
                             "turning at the area's edge and at obstacles", one_of(TARGET_MOTIONS),
                             beyond_paper=True)
    p_d_max: float = key(0.9, "detection probability P_D at the target's centre", interval(0.5, 1, closed="hi"))
    r_hs: float = key(20.0, "P_D(r_hs) = 0.5; P_D decays linearly with distance", positive())
    # --- gossip (§2.2, Algorithm 1) ---
    theta: float = key(0.02, "θ, the weight of a sensor's own detection against its neighbours' beliefs",
                       interval(0, 1))
    gossip: str = key("biased", "biased: neighbours weighted by their belief (Eq. 4); unbiased: equally",
                      one_of(GOSSIPS))
    weighting: str = key("beta", "how the interaction weights are normalised (beta of Eq. 4, or by degree)",
                         one_of(WEIGHTINGS))
    d_bar: int | None = key(None, "d̄, the most neighbours a sensor uses; auto: estimated offline from the "
                            "degree distribution", Rule(">= 1 or auto", "must be >= 1 or auto",
                                                        lambda v, s: v is None or v >= 1))
    d_bar_tail: float = key(0.001, "the estimate of d̄ keeps Pr(d_i > d̄) at most this", interval(0, 1))
    d_bar_epochs: int = key(200, "epochs simulated to estimate the degree distribution", at_least(1))
    # --- robot (§4, Eq. 9) ---
    robot_start: tuple[float, float] = key((1.0, 1.0), "the robot's start (its odometry origin)", _INSIDE_AREA)
    robot_yaw: float = key(0.7853981633974483, "the robot's heading at the start, rad (into the area from the "
                           "corner)")
    robot_range: float = key(150.0, "R_r: the robot hears the sensors within this distance", positive())
    epsilon: float = key(20.0, "ε: the mission succeeds within this distance of the target", positive())
    v_min: float = key(2.0, "the robot's least forward speed", Rule("[0, v_max]", "must be in [0, v_max]",
                                                                   lambda v, s: 0 <= v <= s.v_max))
    v_max: float = key(10.0, "the robot's greatest forward speed", positive())
    omega_max: float = key(0.5, "ψ: the robot's greatest turn rate, rad per time unit", positive())
    kernel: str = key("imq", "the RBF kernel of the belief surface (Table 1)", one_of(KERNELS))
    rbf_sigma: float = key(50.0, "σ of the imq and gaussian kernels", positive())
    rbf_smoothing: float | str = key("auto", "RBF smoothing (0: the surface interpolates the heard beliefs, the "
                                     "paper's); auto: chosen at each decision by leave-one-out cross-validation "
                                     "(Rippa)",
                                     _SMOOTHING)
    waypoint_grid: float = key(5.0, "spacing of the grid over which argmax F is taken", positive())
    loc_noise: float = key(0.0, "d: σ per axis of the sensors' relative positions as the robot hears them; "
                           "> 0 uses the ML waypoint", non_negative())
    ml_samples: int = key(1000, "M: perturbed position sets of the ML waypoint (Fig. 9)", at_least(1))
    # --- planning (Algorithm 3) ---
    plan_iterations: int = key(3000, "K: iterations of the kinodynamic RRT", at_least(1))
    plan_step: float = key(0.5, "propagation step of the planner and of the robot's motion", positive())
    plan_min_steps: int = key(1, "fewest steps one RRT control lasts", at_least(1))
    plan_max_steps: int = key(10, "most steps one RRT control lasts", Rule(
        ">= plan_min_steps", "must be >= plan_min_steps", lambda v, s: v >= s.plan_min_steps))
    goal_tolerance: float = key(5.0, "the planner is done within this distance of the waypoint", positive())
    # --- obstacles: circles (x, y, radius) ---
    obstacles: tuple[tuple[float, float, float], ...] = key(
        (), "circles [[x, y, r], ...] the robot must not enter (its own map)",
        Rule("r > 0, robot_start outside", "", lambda v, s: True))  # checked circle by circle in _validate
    obstacles_block_radio: bool = key(False, "the obstacle discs also block radio and sensing: no link, ranging "
                                      "or detection through a disc; sensors walk around them")
    # --- noisy motion and closed-loop tracking (beyond the paper: its §6 (4)) ---
    actuation_noise: float = key(0.0, "relative σ of v and ω as executed, per control period (ω's relative to "
                                 "omega_max)", non_negative())
    odometry_noise: float = key(0.0, "relative σ of the odometry's distance and turn increments (its error "
                                "per unit driven); the navigator knows only odometry", non_negative())
    tracking: str = key("open_loop", "open_loop: the plan's controls as sent (the paper); closed_loop: "
                        "Kanayama's tracker on odometry, discs inflated", one_of(TRACKING_MODES))
    escape_turn: str = key("tangent", "closed_loop's escape from inside a margin: away: turn to point away from the "
                           "disc; tangent: turn only until past the tangent (less heading error)",
                           one_of(ESCAPE_AIMS), beyond_paper=True)
    margin_sigmas: float = key(2.5, "closed_loop's margin: the discs are inflated, and the clearance rule "
                               "keeps, this many σ of the robot's predicted position error (fewer: more "
                               "arrivals, more collisions)", positive(), beyond_paper=True)
    landmark_range: float = key(0.0, "the robot sees each obstacle disc whose edge is this near, its centre "
                                "relative to itself, and corrects its odometry (0: no such sensor)",
                                non_negative(), beyond_paper=True)
    landmark_noise: float = key(1.0, "σ of each component of a seen disc's centre, in the robot's frame",
                                positive(), beyond_paper=True)
    # --- radio and faults ---
    packet_loss: float = key(0.0, "probability that one delivery of one epoch is lost",
                             interval(0, 1, closed="both"))
    latency: float = key(0.0, "seconds the radio delays each epoch's deliveries (ROS only)", non_negative())
    failure_fraction: float = key(0.0, "fraction of sensors whose radio fails", interval(0, 1, closed="both"))
    failure_epoch: int = key(20, "the epoch at which they fail", non_negative())
    # --- intruders inside the swarm ---
    insiders: int = key(0, "sensors holding the key that lie about their belief (see insider_mode)", Rule(
        "[0, n_sensors]", "must be in [0, n_sensors]", lambda v, s: 0 <= v <= s.n_sensors))
    insider_belief: float = key(1.0, "what an insider claims (ramp, collude: the most it claims)",
                                interval(0, 1, closed="both"))
    insider_mode: str = key("constant", "constant: always insider_belief; ramp: rises as fast as the robust "
                            "rules allow; collude: insiders share one ramp and corroborate each other",
                            one_of(INSIDER_MODES))
    robust: bool = key(False, "ignore beliefs the neighbourhood cannot explain (sensors and robot)")
    trust: str = key(DEFAULT_TRUST, "the robust option's rule at the sensors: second_source: a high claim needs a "
                     "second believer unless the receiver detected lately or hears under 1.75 neighbours per epoch; "
                     "heard: the same, a sparse listener hearing under 3 per epoch once that outweighs a prior of "
                     "50 epochs at 4; capped: the same with no sparse listener, and a claim with no second source "
                     "heard as at most 3e-4 instead of dropped",
                     one_of(TRUST_RULES), beyond_paper=True)
    dead_end_decisions: int = key(12, "with robust: this many waypoints in a row within R_s/2 of their mean, no "
                                  "target visited meanwhile, make a dead end, and the robot ignores the sensors "
                                  "it hears within R_s of it (0: never)", non_negative(), beyond_paper=True)
    # --- mission ---
    max_epochs: int = key(600, "the mission fails after this many epochs", at_least(1))
    seed: int = key(0, "seeds every random stream of the mission", non_negative())

    def __post_init__(self) -> None:
        _validate(self)

    # ------------------------------------------------------------------
    @property
    def p_d_zero_radius(self) -> float:
        """Distance at which the linear P_D reaches 0 (P_D(r_hs) = 0.5)."""
        return self.r_hs * self.p_d_max / (self.p_d_max - 0.5)

    @property
    def target_points(self) -> tuple[tuple[float, float], ...]:
        """The targets' starting positions: ``targets`` when given, else the one ``target``."""
        return self.targets if self.targets else (self.target,)

    @property
    def channels(self) -> int:
        """K, the number of targets (belief channels)."""
        from sensor_agent.agent import channel_count  # here: checking a scenario needs no gossip (scipy)

        return channel_count(self.targets)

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
            value = getattr(self, f.name)
            if f.metadata.get("beyond_paper") and value == f.default:
                continue  # a paper's mission writes what it always wrote
            out[f.name] = _plain(value)
        return out


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


# ----------------------------------------------------------------------
# Coercion: from YAML values or from command-line strings.

_FIELD_TYPES: dict[str, str] = {
    "target": "point",
    "targets": "points",
    "robot_start": "point",
    "obstacles": "circles",
    "d_bar": "optional_int",
    "rbf_smoothing": "float_or_auto",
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
    if kind == "float_or_auto":
        if isinstance(value, str) and value.strip().lower() == "auto":
            return "auto"
        try:
            return _to_float(key, value)
        except ScenarioError:
            raise ScenarioError(f"{key}: expected a number >= 0 or auto, got {value!r}") from None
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
    if kind == "points":
        return _points(key, value)
    if kind == "circles":
        return _rows(key, value, 3, "[[x, y, r], ...]", "each obstacle is [x, y, r]")
    raise AssertionError(kind)  # pragma: no cover


def _points(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    """``[[x, y], ...]`` from YAML or from a command-line string (``[[400,200],[100,400]]``)."""
    return _rows(key, value, 2, "[[x, y], ...]", "each target is [x, y]")


def _rows(key: str, value: Any, width: int, shape: str, item: str) -> tuple[tuple[float, ...], ...]:
    """Rows of ``width`` numbers from YAML or a command-line string; ``shape`` and ``item`` word the errors."""
    if isinstance(value, str):
        text = value.strip()
        if text in ("", "[]", "none"):
            return ()
        try:
            value = yaml.safe_load(text if text.startswith("[") else f"[{text}]")
        except yaml.YAMLError:
            raise ScenarioError(f"{key}: expected {shape}, got {value!r}") from None
        if value and not isinstance(value[0], (list, tuple)):
            value = [value]
    if value is None:
        return ()
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f"{key}: expected {shape}, got {value!r}")
    rows = []
    for row in value:
        if not isinstance(row, (list, tuple)) or len(row) != width:
            raise ScenarioError(f"{key}: {item}, got {row!r}")
        rows.append(tuple(_to_float(key, v) for v in row))
    return tuple(rows)


# ----------------------------------------------------------------------
# Validation of ranges and of consistency between keys.

def _require(cond: bool, key: str, what: str, value: Any) -> None:
    if not cond:
        raise ScenarioError(f"{key}: {what}, got {value!r}")


def _validate(s: Scenario) -> None:
    for f in fields(s):
        rule = f.metadata.get("rule")
        value = getattr(s, f.name)
        if rule is not None and rule.message:
            shown = _plain(value)
            _require(rule.test(value, s), f.name, rule.message, shown)
    for x, y, r in s.obstacles:
        _require(r > 0, "obstacles", "radius must be > 0", [x, y, r])
        _require(math.hypot(s.robot_start[0] - x, s.robot_start[1] - y) > r, "obstacles",
                 "robot_start lies inside an obstacle", [x, y, r])
        if s.target_speed > 0 or s.targets:
            # A walking target keeps out of obstacles, so it must start outside them.
            for tx, ty in s.target_points:
                _require(math.hypot(tx - x, ty - y) > r, "targets" if s.targets else "target",
                         "a target lies inside an obstacle", [tx, ty])
    if s.obstacles_block_radio and s.obstacles:
        free = _free_fraction(s)
        if free < _LEAST_FREE:
            raise ScenarioError(f"obstacles: with obstacles_block_radio they must leave at least "
                                f"{100 * _LEAST_FREE:g} % of the area free for the sensors, got {100 * free:.2g} %")


#: The least free fraction of the area the sensors must have when they walk around the discs: below it,
#: placing them outside the discs by redrawing would take too many draws.
_LEAST_FREE = 0.01


def _free_fraction(s: Scenario, cells: int = 100) -> float:
    """Fraction of a cells x cells grid of cell centres over the area outside every obstacle."""
    import numpy as np  # here: the scenario module stays light to import

    u = (np.arange(cells) + 0.5) / cells
    x, y = np.meshgrid(u * s.area_width, u * s.area_height)
    free = np.ones(x.shape, dtype=bool)
    for cx, cy, r in s.obstacles:
        free &= (x - cx) ** 2 + (y - cy) ** 2 > r * r
    return float(free.mean())


# ----------------------------------------------------------------------
# Construction.

def unknown_key_message(key: Any, source: str | None = None) -> str:
    """One line: ``key`` is no scenario key, where it came from (``source``), and the nearest known key."""
    near = difflib.get_close_matches(str(key), list(_DEFAULTS), n=1, cutoff=0.6)
    hint = f"did you mean {near[0]}?" if near else "none is close; README's scenario table lists every key"
    return f"{key}: unknown scenario key{f' in {source}' if source else ''} ({hint})"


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
            raise ScenarioError(unknown_key_message(key, None if source == "scenario" else source))
        kwargs[key] = _coerce(key, value)
    return Scenario(**kwargs)


def parse_overrides(items: list[str] | tuple[str, ...], option: str = "--set") -> dict[str, Any]:
    """Parse ``key=value`` strings into a mapping (values still strings); ``option`` names them in errors."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected key=value")
        if key not in _DEFAULTS:
            raise ScenarioError(unknown_key_message(key, option))
        out[key] = value
    return out


#: Parameters of the world node (world_sim.ros.params.WorldNodeOptions, out, trace, key_file, and rclpy's
#: own) that are not scenario keys: a ROS parameters file may give them beside the scenario's.
NODE_PARAMETERS = frozenset({"lockstep", "epoch_rate_hz", "discovery_timeout", "resend_period", "marker_every",
                             "missing_tx", "dead_after", "detect_in_rx", "relays", "out", "trace", "key_file", "use_sim_time",
                             "start_type_description_service"})
#: The sections of a ROS parameters file the world node named ``world_sim`` reads, as rcl matches them.
_WORLD_SECTIONS = ("/**", "/*", "world_sim", "/world_sim", "/**/world_sim")


def _world_section(loaded: dict, source: str) -> dict[str, Any]:
    """The scenario keys the world node reads from a ROS parameters file (``<node>: {ros__parameters: ...}``).

    As rcl does for a node named ``world_sim``: the sections ``world_sim`` and the wildcards ``/**``, ``/*``,
    later sections winning; a file of one section is the world's whatever its name. A wildcard's keys
    that are no scenario keys belong to other nodes and are skipped; so are the world node's own
    parameters (:data:`NODE_PARAMETERS`) in its section, where any other key is unknown.
    """
    sections = [(name, body) for name, body in loaded.items() if len(loaded) == 1 or name in _WORLD_SECTIONS]
    if not sections:
        raise ScenarioError(f"{source}: no world_sim or /** section (sections: {', '.join(map(str, loaded))})")
    out: dict[str, Any] = {}
    for name, body in sections:
        params = body.get("ros__parameters") if isinstance(body, dict) else None
        if not isinstance(params, (dict, type(None))):
            raise ScenarioError(f"{source}: section {name}: expected {{ros__parameters: {{...}}}}")
        wildcard = len(loaded) > 1 and str(name).lstrip("/").startswith("*")
        out.update({k: v for k, v in (params or {}).items()
                    if k in _DEFAULTS or not (wildcard or k in NODE_PARAMETERS)})
    return out


def load_scenario(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None,
                  *, seed: int | None = None) -> Scenario:
    """Load a YAML scenario file (or the defaults), then apply overrides and seed.

    The YAML file is either a flat mapping of scenario keys or a ROS parameters file,
    ``<node>: {ros__parameters: {...}}``, possibly with sections for several nodes: the world's are read
    (``world_sim`` and ``/**``, see :func:`_world_section`).
    """
    values: dict[str, Any] = {}
    if path is not None:
        p = Path(path)
        try:
            loaded = read_yaml(p, "--scenario")
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
        if loaded is None:
            loaded = {}
        if not isinstance(loaded, dict):
            raise ScenarioError(f"--scenario {p}: expected a mapping of scenario keys")
        if any(isinstance(v, dict) and "ros__parameters" in v for v in loaded.values()):
            loaded = _world_section(loaded, f"--scenario {p}")
        for key in loaded:
            if key not in _DEFAULTS:
                raise ScenarioError(unknown_key_message(key, f"--scenario {p}"))
        values.update(loaded)
    if overrides:
        values.update(overrides)
    if seed is not None:
        values["seed"] = seed
    return from_mapping(values)


def scenario_field_names() -> list[str]:
    """Every scenario key, in declaration order."""
    return [f.name for f in dataclasses.fields(Scenario)]


def _default_text(value: Any) -> str:
    if value is None:
        return "auto"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return "[" + ", ".join(_default_text(v) for v in value) + "]" if value else "[]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def parameter_table() -> str:
    """Every scenario key as a Markdown table: key, default, allowed values, meaning (README's table)."""
    rows = ["| key | default | allowed | meaning |", "|---|---|---|---|"]
    for f in fields(Scenario):
        rule = f.metadata.get("rule")
        allowed = rule.text if rule is not None else {"float": "a number", "bool": "true \\| false"}[KINDS[f.name]]
        rows.append(f"| `{f.name}` | {_default_text(f.default)} | {allowed} | {f.metadata['doc']} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    print(parameter_table(), end="")

