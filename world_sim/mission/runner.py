"""The in-process mission runner: the paper's whole mission in one process, seeded and traced.

Algorithm 2 as a plain loop around :class:`world_sim.mission.core.MissionCore`: the core says when the
robot asks the navigator and when an epoch runs; here the navigator decides in process and the swarm's
gossip is :class:`sensor_agent.swarm.InProcessSwarm`, one vectorised step over all sensors at once. The ROS world
node drives the same core from DDS callbacks (``swarmnav launch``).
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any, Callable, Sequence

import numpy as np

from robot_navigator.navigator import Navigator, NavigatorConfig
from robot_navigator.planning import Plan, plan_path
from sensor_agent.swarm import InProcessSwarm
from world_sim.mission.core import AskNavigator, EpochRecord, MissionCore, NextEpoch
from world_sim.mission.outputs import MissionOutputs
from world_sim.mission.results import TraceWriter
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission
from world_sim.sim.world import World

__all__ = ["run_mission", "swarm_of"]


def swarm_of(scenario: Scenario, world: World) -> InProcessSwarm:
    """The in-process swarm of a mission: the scenario's gossip settings and the world's insiders."""
    s = scenario
    return InProcessSwarm(s.n_sensors, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip, weighting=s.weighting,
                          robust=s.robust, trust=s.trust, channels=s.channels, insider_ids=world.insider_ids,
                          insider_mode=s.insider_mode, insider_belief=s.insider_belief)


def run_mission(scenario: Scenario, *, trace_path: str | None = None, bag_path: str | None = None,
                progress: Callable[[dict], None] | None = None,
                should_stop: Callable[[], bool] | None = None,
                keep_decisions: bool = False, planner: Callable[..., Plan] = plan_path,
                observers: Sequence[Any] = ()) -> dict[str, Any]:
    """Run one mission and return its results (the content of results.json).

    Parameters
    ----------
    scenario : Scenario
    trace_path : str, optional
        Where to write trace.jsonl.
    bag_path : str, optional
        A rosbag2 directory to create (:class:`world_sim.record.bag.BagRecorder`); must not exist.
    progress : callable, optional
        Called after every epoch with a small dict (epoch, state, waypoint_belief, distance).
    should_stop : callable, optional
        Polled before every epoch; when it returns True the mission ends with ``reason: "interrupted"``.
    keep_decisions : bool
        Also return the navigator's decisions and per-epoch beliefs under ``"_decisions"`` and
        ``"_beliefs"`` (for figures).
    planner : callable
        The navigator's planner (``Navigator(planner=...)``); the figures pass one that records its calls.
    observers : sequence
        Objects with ``see(action)``, given every action of the core in order, and ``close(results)``,
        called once at the end (``results`` None when the mission raised: a bag keeps what it recorded),
        e.g. :class:`world_sim.live.foxglove.FoxgloveView`.
    """
    t0 = time.perf_counter()
    setup = setup_mission(scenario)
    s, world = setup.scenario, setup.world
    core = MissionCore.from_setup(setup)
    navigator = Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed, planner=planner)
    swarm = swarm_of(s, world)
    observers = list(observers)
    if bag_path:
        from world_sim.record.bag import BagRecorder  # here: rosbags loads only for a bag

        observers.append(BagRecorder(bag_path, s))
    outputs = MissionOutputs(trace=TraceWriter(trace_path, s.to_dict()) if trace_path else None, progress=progress,
                             observers=observers)
    decisions: list[dict] = []
    beliefs_log: list[np.ndarray] = []
    out: dict[str, Any] | None = None
    try:
        actions = deque(core.start(swarm.belief))
        while actions:
            action = actions.popleft()
            outputs.see(action)
            if isinstance(action, AskNavigator):
                heard = action.heard
                decision = navigator.decide(action.pose, heard.rel, heard.beliefs, epoch=action.epoch,
                                            unvisited=action.unvisited, pose_cov=action.pose_cov)
                if keep_decisions and decision.state != "waiting":
                    decisions.append({"epoch": action.epoch, "pose": action.pose, "decision": decision,
                                      "positions": world.positions.copy(), "belief": core.belief.copy(),
                                      "heard_ids": heard.ids})
                if decision.state == "waiting":
                    actions.extend(core.decided(waypoint=None))
                else:
                    actions.extend(core.decided(waypoint=decision.waypoint, waypoint_belief=decision.waypoint_belief,
                                                plan_exact=decision.plan.exact, controls=decision.plan.controls,
                                                smoothing=decision.smoothing, channel=decision.channel))
            elif isinstance(action, NextEpoch):
                if should_stop is not None and should_stop():
                    actions = deque(core.interrupt())
                    continue
                epoch = core.open_epoch().epoch
                belief, rejected = swarm.step(epoch.index, epoch.detected, epoch.links)
                actions.extend(core.epoch_closed(belief, rejected=rejected))
            elif isinstance(action, EpochRecord) and keep_decisions:
                beliefs_log.append(action.belief.copy())
        out = core.results(wall_s=time.perf_counter() - t0)
    finally:
        outputs.close(out)
    if keep_decisions:
        out["_decisions"] = decisions
        out["_beliefs"] = beliefs_log
    return out
