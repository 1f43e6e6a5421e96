"""The in-process mission runner: the paper's whole mission in one process, seeded and traced.

Algorithm 2 as a plain loop around :class:`world_sim.mission.core.MissionCore`: the core says when the
robot asks the navigator and when an epoch runs; here the navigator decides in process and the swarm's
gossip is the vectorised :func:`sensor_agent.gossip.gossip_step` over all sensors at once. The ROS world
node drives the same core from DDS callbacks (``swarmnav launch``).
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any, Callable, Sequence

import numpy as np

from robot_navigator.navigator import Navigator, NavigatorConfig
from robot_navigator.planning import Plan, plan_path
from sensor_agent.gossip import Links, gossip_step, plausible_links
from sensor_agent.insider import initial_claim, insider_claim
from sensor_agent.trust import DETECTION_MEMORY, second_sourced_links
from world_sim.mission.core import AskNavigator, EpochRecord, MissionCore, NextEpoch
from world_sim.mission.results import TraceWriter
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission
from world_sim.sim.world import Epoch, World

__all__ = ["run_mission", "InProcessSwarm"]


class InProcessSwarm:
    """All N sensors' gossip as one vectorised step per epoch (what N sensor nodes compute over ROS).

    Insiders hold the key but lie: they broadcast :func:`sensor_agent.insider.insider_claim` (mode
    ``insider_mode``), to sensors and robot alike. With ``robust``, each sensor first drops the beliefs
    its neighbourhood cannot explain (:func:`sensor_agent.trust.second_source_ok`, then
    :func:`sensor_agent.gossip.plausible_links`).
    """

    def __init__(self, scenario: Scenario, world: World) -> None:
        self.scenario = s = scenario
        self.insiders = world.insider_ids
        self.belief = np.zeros(s.n_sensors)
        self.belief[self.insiders] = initial_claim(s.insider_mode, s.insider_belief)
        self._credible_max = np.zeros(s.n_sensors)
        self._last_detection = np.full(s.n_sensors, -DETECTION_MEMORY, dtype=np.int64)

    def step(self, e: Epoch) -> tuple[np.ndarray, int]:
        """The beliefs after epoch ``e``, shape (N,), and how many beliefs were dropped as implausible."""
        s = self.scenario
        # The world's Links, not e.adjacency: building a scipy matrix per epoch cost as much as the gossip.
        links, rejected = e.links, 0
        if s.robust:
            # Second source first, over every claim heard: a claim the rate bound drops still corroborates.
            links, rejected = self._second_sourced(links, e)
            links, self._credible_max, implausible = plausible_links(self.belief, links, self._credible_max,
                                                                     theta=s.theta)
            rejected += implausible
        belief = gossip_step(self.belief, e.detected, links, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip,
                             weighting=s.weighting)
        belief[self.insiders] = self._claims(e)
        self.belief = belief
        return belief, rejected

    def _second_sourced(self, links: Links, e: Epoch) -> tuple[Links, int]:
        """The links that pass the second-source rule; a sensor near the target is one that detected lately."""
        s = self.scenario
        self._last_detection[e.detected] = e.index
        near = e.index - self._last_detection < DETECTION_MEMORY
        return second_sourced_links(self.belief, links, near, theta=s.theta, d_bar=s.d_bar)

    def _claims(self, e: Epoch) -> np.ndarray | float:
        """What the insiders broadcast after epoch ``e``, from what each heard (its row of the epoch's links)."""
        s = self.scenario
        links = e.links
        claims = []
        for i in self.insiders:
            heard = self.belief[links.indices[links.indptr[i]:links.indptr[i + 1]]]
            claims.append(insider_claim(s.insider_mode, epoch=int(e.index), previous=float(self.belief[i]),
                                        heard_max=float(heard.max()) if heard.size else 0.0,
                                        claim=s.insider_belief, theta=s.theta, d_bar=int(s.d_bar)))
        return np.array(claims)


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
    core = MissionCore(scenario=s, world=world, ranging_rng=setup.streams.ranging, d_bar_stats=setup.d_bar_stats)
    navigator = Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed, planner=planner)
    swarm = InProcessSwarm(s, world)
    observers = list(observers)
    if bag_path:
        from world_sim.record.bag import BagRecorder  # here: rosbags loads only for a bag

        observers.append(BagRecorder(bag_path, s))
    trace = TraceWriter(trace_path, s.to_dict()) if trace_path else None
    decisions: list[dict] = []
    beliefs_log: list[np.ndarray] = []
    out: dict[str, Any] | None = None
    try:
        actions = deque(core.start(swarm.belief))
        while actions:
            action = actions.popleft()
            for observer in observers:
                observer.see(action)
            if isinstance(action, AskNavigator):
                heard = action.heard
                decision = navigator.decide(action.pose, heard.rel, heard.beliefs, epoch=action.epoch)
                if keep_decisions and decision.state != "waiting":
                    decisions.append({"epoch": action.epoch, "pose": action.pose, "decision": decision,
                                      "positions": world.positions.copy(), "belief": core.belief.copy(),
                                      "heard_ids": heard.ids})
                if decision.state == "waiting":
                    actions.extend(core.decided(waypoint=None))
                else:
                    actions.extend(core.decided(waypoint=decision.waypoint, waypoint_belief=decision.waypoint_belief,
                                                plan_exact=decision.plan.exact, controls=decision.plan.controls))
            elif isinstance(action, NextEpoch):
                if should_stop is not None and should_stop():
                    actions = deque(core.interrupt())
                    continue
                belief, rejected = swarm.step(core.open_epoch().epoch)
                actions.extend(core.epoch_closed(belief, rejected=rejected))
            elif isinstance(action, EpochRecord):
                if keep_decisions:
                    beliefs_log.append(action.belief.copy())
                if trace is not None:
                    trace.epoch(**action.trace_fields())
                if progress is not None:
                    progress(action.progress)
        out = core.results(wall_s=time.perf_counter() - t0)
    finally:
        if trace is not None:
            trace.close()
        for observer in observers:
            observer.close(out)
    if keep_decisions:
        out["_decisions"] = decisions
        out["_beliefs"] = beliefs_log
    return out
