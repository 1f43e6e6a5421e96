"""The in-process mission runner: the paper's whole mission in one process, seeded and traced.

Algorithm 2 as a loop over the slow time scale: the robot hears its neighbourhood, the navigator fits the
belief surface, picks the waypoint and plans; the world executes the plan while the sensors keep walking
and gossiping, epoch by epoch; repeat until the world finds the robot within epsilon of the target or the
epoch budget runs out. The ROS launcher runs the same pieces as separate nodes.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

import numpy as np

from robot_navigator.navigator import Navigator, NavigatorConfig
from robot_navigator.planning import Plan, plan_path
from sensor_agent.gossip import gossip_step, plausible_links
from world_sim.sim.ranging import hear_sensors
from world_sim.mission.results import TraceWriter
from world_sim.sim.robot import drive
from world_sim.sim.scenario import Scenario
from world_sim.mission.summary import executed_controls, finish_results, new_results, record_decision, record_leg
from world_sim.sim.setup import setup_mission
from world_sim.sim.world import Epoch

__all__ = ["run_mission", "Interrupted"]


class Interrupted(Exception):
    """Raised inside the loop when the caller's ``should_stop`` says so."""


def run_mission(scenario: Scenario, *, trace_path: str | None = None,
                progress: Callable[[dict], None] | None = None,
                should_stop: Callable[[], bool] | None = None,
                keep_decisions: bool = False, planner: Callable[..., Plan] = plan_path) -> dict[str, Any]:
    """Run one mission and return its results (the content of results.json).

    Parameters
    ----------
    scenario : Scenario
    trace_path : str, optional
        Where to write trace.jsonl.
    progress : callable, optional
        Called after every epoch with a small dict (epoch, state, waypoint_belief, distance).
    should_stop : callable, optional
        Polled every epoch; when it returns True the mission ends with ``reason: "interrupted"``.
    keep_decisions : bool
        Also return the navigator's decisions and per-epoch beliefs under ``"_decisions"`` (for figures).
    planner : callable
        The navigator's planner (``Navigator(planner=...)``); the figures pass one that records its calls.
    """
    t0 = time.perf_counter()
    setup = setup_mission(scenario)
    s = scenario = setup.scenario
    streams, world, d_bar_stats = setup.streams, setup.world, setup.d_bar_stats
    navigator = Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed, planner=planner)
    target = np.asarray(s.target, dtype=float)
    belief = np.zeros(s.n_sensors)
    # Insiders hold the key but lie: they always broadcast insider_belief, to sensors and robot alike.
    belief[world.insider_ids] = s.insider_belief
    credible_max = np.zeros(s.n_sensors)
    pose = (float(s.robot_start[0]), float(s.robot_start[1]), float(s.robot_yaw))
    trace = TraceWriter(trace_path, s.to_dict()) if trace_path else None

    out: dict[str, Any] = new_results(pose)
    out["implausible_rejected"] = 0
    decisions: list[dict] = []
    beliefs_log: list[np.ndarray] = []
    state = "waiting"
    last_nu_w = 0.0

    def dist_now() -> float:
        return float(math.hypot(pose[0] - target[0], pose[1] - target[1]))

    def advance() -> Epoch:
        nonlocal belief, credible_max
        if should_stop is not None and should_stop():
            raise Interrupted
        e = world.step_epoch()
        # The world's Links, not e.adjacency: building a scipy matrix per epoch cost as much as the gossip.
        links = e.links
        if s.robust:
            links, credible_max, rejected = plausible_links(belief, links, credible_max, theta=s.theta)
            out["implausible_rejected"] += rejected
        belief = gossip_step(belief, e.detected, links, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip,
                             weighting=s.weighting)
        belief[world.insider_ids] = s.insider_belief
        out["messages"] += int(np.count_nonzero(world.alive))
        out["deliveries"] += e.links.nnz
        if keep_decisions:
            beliefs_log.append(belief.copy())
        if trace is not None:
            trace.epoch(epoch=e.index, positions=e.positions, detected=e.detected,
                        neighbours=e.neighbour_lists(), belief=belief)
        if progress is not None:
            progress({"epoch": e.index, "state": state, "waypoint_belief": last_nu_w, "distance": dist_now()})
        return e

    try:
        if dist_now() <= s.epsilon:
            out.update(success=True, reason="reached")
        while not out["success"]:
            if world.epoch >= s.max_epochs:
                out["reason"] = f"max_epochs ({s.max_epochs}) reached at distance {dist_now():.1f}"
                break
            heard = hear_sensors(world.positions, belief, world.alive, pose, robot_range=s.robot_range,
                                 noise=s.loc_noise, rng=streams.ranging)
            decision = navigator.decide(pose, heard.rel, heard.beliefs, epoch=world.epoch)
            if decision.state == "waiting":
                out["waiting_epochs"] += 1
                advance()
                continue
            state = "navigating"
            last_nu_w = decision.waypoint_belief
            record_decision(out, epoch=world.epoch, waypoint=decision.waypoint,
                            waypoint_belief=decision.waypoint_belief, plan_exact=decision.plan.exact,
                            target=target)
            if keep_decisions:
                decisions.append({"epoch": world.epoch, "pose": pose, "decision": decision,
                                  "positions": world.positions.copy(), "belief": belief.copy(),
                                  "heard_ids": heard.ids})
            leg = drive(pose, decision.plan.controls, step=s.plan_step, epoch_duration=s.epoch_duration,
                        target=(float(target[0]), float(target[1])), epsilon=s.epsilon)
            for _ in range(leg.epochs):
                advance()
            pose = record_leg(out, controls=decision.plan.controls, leg=leg)
    except Interrupted:
        out.update(success=False, reason="interrupted")
    finally:
        if trace is not None:
            trace.close()

    finish_results(out, scenario=s, world=world, pose=pose, d_bar_stats=d_bar_stats,
                   wall_s=time.perf_counter() - t0)
    if keep_decisions:
        out["_decisions"] = decisions
        out["_beliefs"] = beliefs_log
    return out


#: Kept for callers of the old private name; the function lives in :mod:`world_sim.mission.summary`.
_executed_controls = executed_controls
