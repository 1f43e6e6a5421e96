"""A mission's results from its bag alone (:mod:`world_sim.record.bag`), for ``swarmnav replay BAG``.

What results.json says that the bag shows is derived from the bag's messages: the outcome and the epochs
from the last ``/mission/status``, the waypoints from ``/robot/waypoint`` and the decisions' statuses,
the trajectory from the final ``/world/markers`` (its positions, float64 as written) with the headings of
the ``/robot/plan`` poses it was driven along, the sensors of the figure from the last ``/world/swarm``.
With several or moving targets the visits are judged again by the mission's rule from the bag: a leg ends
at its plan's pose where the next plan starts (the last one at the trajectory's end), and it reached the
unvisited target within epsilon of its last point, where ``/world/targets`` has that target in the epoch
the leg closed (the next decision's); each target's visit epoch, path length and position, the shortest
tour and the final distance follow (:class:`world_sim.mission.targets.TargetBook`, as the run fills them).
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
    from world_sim.record.bag import BAG_SCHEMA, BAG_SCHEMA_KEY, SCENARIO_KEY, TARGETS_TOPIC, TARGETS_TYPE, TOPICS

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
            known = {**TOPICS, TARGETS_TOPIC: TARGETS_TYPE}
            for c in reader.connections:
                if known.get(c.topic) != c.msgtype:
                    raise BagError(f"{p}: unknown topic {c.topic} ({c.msgtype}); a swarmnav bag has "
                                   f"{', '.join(known)}")
            by_topic: dict[str, list[tuple[int, Any]]] = {t: [] for t in TOPICS}
            if any(c.topic == TARGETS_TOPIC for c in reader.connections):
                by_topic[TARGETS_TOPIC] = []
            for conn, ns, raw in reader.messages():
                by_topic[conn.topic].append((ns, m.deserialize(raw, conn.msgtype)))
    except BagError:
        raise
    except (ReaderError, OSError, yaml.YAMLError, ValueError, KeyError, TypeError, AttributeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BagError(f"{p}: not a readable rosbag2 ({first})") from None
    return scenario, by_topic


def _trajectory(scenario: dict[str, Any], by_topic: dict[str, list], final_markers: Any, *,
                legs_may_end_early: bool = False) -> tuple[np.ndarray, list[int]]:
    """(P, 3): the final markers' driven positions, headed as the plans' poses they came from; and the index
    of each leg's last row (one per plan; empty when broken off).

    ``legs_may_end_early``: several or moving targets, where a leg stops at a visit: each plan then drives
    a prefix of its poses, up to the first pose where the next plan starts (a plan starts at the robot's
    pose when it decides; the next plan's first controls may repeat this one's, so the trajectory alone
    does not tell where the leg ended), the last one the rest of the drawn trajectory.
    """
    from world_sim.record import messages as m

    start = np.array([[*scenario["robot_start"], scenario["robot_yaw"]]], dtype=float)
    if final_markers is None:  # broken off before the end: the robot's pose at each epoch
        poses = [m.pose_of(msg) for _, msg in by_topic["/world/robot_pose"]]
        return np.vstack([start, np.asarray(poses, dtype=float).reshape(-1, 3)]), []
    drawn = m.markers_of(final_markers).get("trajectory", start[:, :2])
    full = [m.path_of(msg)[0] for _, msg in by_topic["/robot/plan"]]
    plans = [states[1:] for states in full]
    if not legs_may_end_early:
        rows = np.vstack([start, *plans])[: len(drawn)]
        if len(rows) != len(drawn) or not np.array_equal(rows[:, :2], drawn):
            raise BagError("the final markers' trajectory is not the one the plans drove")
        ends = np.cumsum([len(p) for p in plans]).tolist()
        return rows, [min(e, len(rows) - 1) for e in ends]
    rows, ends, at = [start], [], 1
    for j, plan in enumerate(plans):
        if j + 1 < len(full):
            where = np.flatnonzero(np.all(full[j][:, :2] == full[j + 1][0, :2], axis=1))
            n = int(where[0]) if where.size else -1
        else:
            n = len(drawn) - at
        if n < 0 or n > len(plan) or not np.array_equal(plan[:n, :2], drawn[at:at + n]):
            raise BagError("the final markers' trajectory is not the one the plans drove")
        rows.append(plan[:n])
        at += n
        ends.append(at - 1)
    if at != len(drawn):
        raise BagError("the final markers' trajectory is not the one the plans drove")
    return np.vstack(rows), ends


def _visits(scenario: dict[str, Any], by_topic: dict[str, list], traj: np.ndarray, ends: list[int],
            decisions: list[dict[str, Any]], final: dict[str, Any] | None) -> dict[str, Any]:
    """results.json's target fields, the visits judged again from ``/world/targets`` (module docstring)."""
    from world_sim.mission.targets import TargetBook
    from world_sim.record import messages as m
    from world_sim.record.bag import TARGETS_TOPIC

    epoch_ns = _epoch_s(scenario) * 1e9
    where = {int(round(ns / epoch_ns)): m.targets_of(msg) for ns, msg in by_topic.get(TARGETS_TOPIC, [])}
    starts = np.asarray(scenario.get("targets") or [scenario["target"]], dtype=float).reshape(-1, 2)
    if 0 not in where:
        raise BagError(f"several or moving targets: the bag has no {TARGETS_TOPIC} at 0 (not written by this "
                       f"recorder)")
    book = TargetBook(starts)
    eps = float(scenario["epsilon"])
    step = np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1)

    def length(row: int) -> float:  # as the mission sums it at a visit (one np.sum over the path so far)
        return float(np.sum(step[:row])) if row else 0.0

    def arrive(row: int, epoch: int) -> None:
        if epoch not in where:
            raise BagError(f"several or moving targets: the bag has no {TARGETS_TOPIC} at epoch {epoch}")
        pts, ids = where[epoch], list(book.unvisited)
        d = np.hypot(pts[ids, 0] - traj[row, 0], pts[ids, 1] - traj[row, 1])
        if ids and d.min() <= eps:
            k = ids[int(np.argmin(d))]
            book.visit(k, epoch=epoch, path_length=length(row), position=pts[k])

    for k in book.unvisited:  # a target within epsilon of the start is visited at once
        if math.hypot(traj[0, 0] - where[0][k, 0], traj[0, 1] - where[0][k, 1]) <= eps:
            book.visit(k, epoch=0, path_length=0.0, position=where[0][k])
    navigating = [i for i, st in enumerate(decisions) if st["state"] == "navigating"]
    for leg, row in zip(navigating, ends):
        closed = decisions[leg + 1]["epoch"] if leg + 1 < len(decisions) else \
            (int(final["epoch"]) if final is not None else None)
        if closed is not None:
            arrive(row, int(closed))
    out: dict[str, Any] = {"path_length": float(np.sum(step)) if len(step) else 0.0}
    last = max(where)
    book.summarise(out, robot_start=scenario["robot_start"], epsilon=eps,
                   final_distance=book.nearest_unvisited(traj[-1], where[last]))
    return out


def _epoch_s(scenario: dict[str, Any]) -> float:
    """One epoch in time units (:attr:`world_sim.sim.scenario.Scenario.epoch_duration`)."""
    return float(scenario.get("message_lifetime", 1)) * float(scenario.get("dt", 1.0))


def replay_results(scenario: dict[str, Any], by_topic: dict[str, list]) -> dict[str, Any]:
    """results.json's fields a bag shows (see the module docstring)."""
    many = bool(scenario.get("targets") or scenario.get("target_speed"))
    from msgs_json.schemas import decode
    from world_sim.record import messages as m

    statuses = [decode("status", msg.data) for _, msg in by_topic["/mission/status"]]
    decisions = [st for st in statuses if st["state"] in ("waiting", "navigating")]
    navigating = [st for st in decisions if st["state"] == "navigating"]
    final = statuses[-1] if statuses and statuses[-1]["state"] in ("reached", "failed") else None
    markers = by_topic["/world/markers"]
    traj, ends = _trajectory(scenario, by_topic, markers[-1][1] if final is not None and markers else None,
                             legs_may_end_early=many)
    target = np.asarray(scenario["target"], dtype=float)
    metrics = path_metrics(traj, robot_start=scenario["robot_start"], target=target, epsilon=scenario["epsilon"])
    metrics["final_distance"] = float(math.hypot(traj[-1, 0] - target[0], traj[-1, 1] - target[1]))
    if many:
        metrics.update(_visits(scenario, by_topic, traj, ends, decisions, final))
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
        "bag": {topic: len(msgs) for topic, msgs in by_topic.items()},
        "scenario": scenario,
    }
