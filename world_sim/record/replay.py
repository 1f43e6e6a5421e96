"""A mission's results from its bag alone (:mod:`world_sim.record.bag`), for ``swarmnav replay BAG``.

What results.json says that the bag shows is derived from the bag's messages: the outcome and the epochs
from the last ``/mission/status``, the waypoints from ``/robot/waypoint`` and the decisions' statuses,
the trajectory from the final ``/world/markers`` (its positions, float64 as written) with the headings of
the ``/robot/plan`` poses it was driven along, the sensors of the figure from the last ``/world/swarm``.
What a bag does not hold (message counts, d_bar's estimate, wall times, transport) is left out.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from world_sim.errors import InputError
from world_sim.mission.summary import path_metrics

__all__ = ["read_bag", "replay_results", "BagError"]


class BagError(InputError):
    """Not a bag this recorder wrote (one line)."""


def read_bag(path: str | Path) -> tuple[dict[str, Any], dict[str, list[tuple[int, Any]]]]:
    """(scenario, {topic: [(log time ns, message), ...]}) of a swarmnav bag, messages in log-time order.

    Raises
    ------
    BagError
        Missing, not a rosbag2 directory, not written by :class:`~world_sim.record.bag.BagRecorder`, or
        holding topics (or types) it does not write.
    """
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError

    from world_sim.record import messages as m
    from world_sim.record.bag import BAG_SCHEMA, BAG_SCHEMA_KEY, SCENARIO_KEY, TOPICS

    p = Path(path)
    if not p.is_dir():
        raise BagError(f"{p}: no such bag directory")
    if not (p / "metadata.yaml").is_file():
        raise BagError(f"{p}: not a rosbag2 directory (no metadata.yaml)")
    try:
        info = yaml.safe_load((p / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        custom = info.get("custom_data") or {}
        if custom.get(BAG_SCHEMA_KEY) != BAG_SCHEMA or SCENARIO_KEY not in custom:
            raise BagError(f"{p}: not a swarmnav bag (no {BAG_SCHEMA_KEY}: {BAG_SCHEMA} in its custom_data)")
        scenario = json.loads(custom[SCENARIO_KEY])
        with Reader(p) as reader:
            for c in reader.connections:
                if TOPICS.get(c.topic) != c.msgtype:
                    raise BagError(f"{p}: unknown topic {c.topic} ({c.msgtype}); a swarmnav bag has "
                                   f"{', '.join(TOPICS)}")
            by_topic: dict[str, list[tuple[int, Any]]] = {t: [] for t in TOPICS}
            for conn, ns, raw in reader.messages():
                by_topic[conn.topic].append((ns, m.deserialize(raw, conn.msgtype)))
    except BagError:
        raise
    except (ReaderError, OSError, yaml.YAMLError, ValueError, KeyError, TypeError, AttributeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BagError(f"{p}: not a readable rosbag2 ({first})") from None
    return scenario, by_topic


def _trajectory(scenario: dict[str, Any], by_topic: dict[str, list], final_markers: Any) -> np.ndarray:
    """(P, 3): the final markers' driven positions, headed as the plans' poses they came from."""
    from world_sim.record import messages as m

    start = np.array([[*scenario["robot_start"], scenario["robot_yaw"]]], dtype=float)
    if final_markers is None:  # broken off before the end: the robot's pose at each epoch
        poses = [m.pose_of(msg) for _, msg in by_topic["/world/robot_pose"]]
        return np.vstack([start, np.asarray(poses, dtype=float).reshape(-1, 3)])
    drawn = m.markers_of(final_markers).get("trajectory", start[:, :2])
    planned = [start] + [m.path_of(msg)[0][1:] for _, msg in by_topic["/robot/plan"]]
    rows = np.vstack(planned)[: len(drawn)]
    if len(rows) != len(drawn) or not np.array_equal(rows[:, :2], drawn):
        raise BagError("the final markers' trajectory is not the one the plans drove")
    return rows


def replay_results(scenario: dict[str, Any], by_topic: dict[str, list]) -> dict[str, Any]:
    """results.json's fields a bag shows (see the module docstring)."""
    if scenario.get("targets") or scenario.get("target_speed"):
        # Legs then end at each visit, judged against targets the bag does not record.
        raise BagError("several or moving targets: replay rebuilds only the paper's one standing target; "
                       "the run's results.json holds the mission")
    from msgs_json.schemas import decode
    from world_sim.record import messages as m

    statuses = [decode("status", msg.data) for _, msg in by_topic["/mission/status"]]
    decisions = [st for st in statuses if st["state"] in ("waiting", "navigating")]
    navigating = [st for st in decisions if st["state"] == "navigating"]
    final = statuses[-1] if statuses and statuses[-1]["state"] in ("reached", "failed") else None
    markers = by_topic["/world/markers"]
    traj = _trajectory(scenario, by_topic, markers[-1][1] if final is not None and markers else None)
    target = np.asarray(scenario["target"], dtype=float)
    metrics = path_metrics(traj, robot_start=scenario["robot_start"], target=target, epsilon=scenario["epsilon"])
    return {
        "success": bool(final is not None and final["state"] == "reached"),
        "reason": final["message"] if final is not None else "bag ends before the mission did",
        "epochs": int(final["epoch"]) if final is not None else len(by_topic["/clock"]),
        "first_aware_epoch": navigating[0]["epoch"] if navigating else None,
        "waypoints": [list(m.point_of(msg)) for _, msg in by_topic["/robot/waypoint"]],
        "waypoint_beliefs": [float(st["waypoint_belief"]) for st in navigating],
        "plan_exact": [st["message"].endswith(" exact") for st in navigating],
        "waiting_epochs": len(decisions) - len(navigating),
        "trajectory": traj.tolist(),
        **metrics,
        "final_distance": float(math.hypot(traj[-1, 0] - target[0], traj[-1, 1] - target[1])),
        "bag": {topic: len(msgs) for topic, msgs in by_topic.items()},
        "scenario": scenario,
    }
