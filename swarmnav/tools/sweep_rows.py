"""One mission of a sweep: its scenario at a grid point and its CSV row (the local pool's, Dask's and the ROS
transport's alike), and the sweep-only parameters that are no scenario keys."""

from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

from swarmnav.tools.discs import coverage_obstacles, parse_coverage
from world_sim.sim.scenario import Scenario, from_mapping

__all__ = ["ROW_FIELDS", "MOTION_FIELDS", "MOTION_KEYS", "SWEEP_ONLY", "mission_scenario", "mission_row",
           "motion_sweep"]

ROW_FIELDS = ("seed", "success", "reason", "epochs", "first_aware_epoch", "waypoints", "path_length",
              "straight_line", "path_ratio", "final_distance", "monotone", "messages", "wall_s", "decision_s")
#: Columns of a sweep over the motion keys (``actuation_noise``, ``odometry_noise``, ``tracking``), after
#: ROW_FIELDS: mean tracking error (true position vs the plan), final odometry error, obstacle-disc entries.
MOTION_FIELDS = ("tracking_error", "odometry_error", "collisions")
MOTION_KEYS = ("actuation_noise", "odometry_noise", "tracking")


#: Parameters of the sweep that are no scenario keys: each value is checked once, and turned into scenario
#: overrides per mission (scenario, value, seed) -> overrides.
SWEEP_ONLY: dict[str, tuple[Callable[[str], Any], Callable[[Scenario, Any, int], dict[str, Any]]]] = {
    "disc_coverage": (parse_coverage, lambda s, c, seed: {"obstacles": coverage_obstacles(s, c, seed)}),
}


def _mission_overrides(values: Mapping[str, str], scenario: Scenario, seed: int) -> dict[str, Any]:
    """The scenario overrides the sweep-only parameters of a grid point give mission ``seed``."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key in SWEEP_ONLY:
            check, apply = SWEEP_ONLY[key]
            out.update(apply(scenario, check(value), seed))
    return out


def motion_sweep(keys: Iterable[str]) -> bool:
    """Whether a grid over ``keys`` varies a motion key (its rows then carry MOTION_FIELDS)."""
    return any(one.strip() in MOTION_KEYS for k in keys for one in k.split("+"))


def _motion_cells(r: Mapping[str, Any], obstacles: Any) -> dict[str, str]:
    """The MOTION_FIELDS of one mission's results; the paper's exact robot drives its plan exactly."""
    from world_sim.mission.summary import obstacle_collisions

    hits = r["collisions"] if "collisions" in r else obstacle_collisions(r["trajectory"], obstacles)
    track = r.get("tracking_error", {"mean": 0.0})["mean"]
    odo = r.get("odometry_error", {"final": 0.0})["final"]
    return {"tracking_error": f"{track:.4f}", "odometry_error": f"{odo:.4f}", "collisions": hits["entries"]}


def mission_scenario(values: Mapping[str, str], scenario_dict: Mapping[str, Any], seed: int) -> Scenario:
    """The scenario of mission ``seed`` at a grid point: its seed and its sweep-only parameters applied."""
    scenario = from_mapping({**scenario_dict, "seed": seed})
    if any(k in SWEEP_ONLY for k in values):
        scenario = scenario.replace(**_mission_overrides(values, scenario, seed))
    return scenario


def mission_row(values: Mapping[str, str], seed: int, r: Mapping[str, Any], decision_s: float | None,
                scenario: Scenario) -> dict[str, Any]:
    """The CSV row of one mission's results ``r`` (``swarmnav run``'s or ``swarmnav launch``'s)."""
    return {**values, "seed": seed, "success": int(r["success"]), "reason": r["reason"], "epochs": r["epochs"],
            "first_aware_epoch": "" if r["first_aware_epoch"] is None else r["first_aware_epoch"],
            "waypoints": len(r["waypoints"]), "path_length": f"{r['path_length']:.3f}",
            "straight_line": f"{r['straight_line']:.3f}",
            "path_ratio": "" if r["path_ratio"] is None else f"{r['path_ratio']:.4f}",
            "final_distance": f"{r['final_distance']:.3f}", "monotone": int(r["waypoint_beliefs_monotone"]),
            "messages": r["messages"], "wall_s": f"{r['wall_s']:.3f}",
            "decision_s": "" if decision_s is None else f"{decision_s:.4f}",
            **(_motion_cells(r, scenario.obstacles) if motion_sweep(values) else {})}
