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
from sensor_agent.trust import DETECTION_MEMORY, second_sourced_links, sparse_listener
from world_sim.mission.core import AskNavigator, EpochRecord, MissionCore, NextEpoch
from world_sim.mission.outputs import MissionOutputs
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
    :func:`sensor_agent.gossip.plausible_links` for the claims that are not grounded,
    :func:`sensor_agent.trust.grounded_claims`). With K targets the beliefs have shape (N, K), one
    channel per target: each rule, and each insider's claim, applies to every channel on its own, as the
    sensor node applies it to each of its K beliefs.
    """

    def __init__(self, scenario: Scenario, world: World) -> None:
        self.scenario = s = scenario
        self.insiders = world.insider_ids
        shape = (s.n_sensors,) if s.channels == 1 else (s.n_sensors, s.channels)
        self.belief = np.zeros(shape)
        self.belief[self.insiders] = initial_claim(s.insider_mode, s.insider_belief)
        self._credible_max = np.zeros(shape)
        self._last_detection = np.full(shape, -DETECTION_MEMORY, dtype=np.int64)
        self._heard_total = np.zeros(s.n_sensors, dtype=np.int64)  # robust: neighbours heard so far, per sensor

    def step(self, e: Epoch) -> tuple[np.ndarray, int]:
        """The beliefs after epoch ``e``, shape (N,) or (N, K), and how many were dropped as implausible."""
        s = self.scenario
        if self.belief.ndim == 2 and s.robust:
            return self._step_channels(e)
        # The world's Links, not e.adjacency: building a scipy matrix per epoch cost as much as the gossip.
        links, rejected = e.links, 0
        if s.robust:
            links, self._credible_max, rejected = self._robust_links(self.belief, self._credible_max,
                                                                     self._near_target(e), links)
        belief = gossip_step(self.belief, e.detected, links, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip,
                             weighting=s.weighting)
        belief[self.insiders] = self._claims(e)
        self.belief = belief
        return belief, rejected

    def _step_channels(self, e: Epoch) -> tuple[np.ndarray, int]:
        """``robust`` with K channels: each channel drops its own unexplained links, then gossips alone."""
        s = self.scenario
        near = self._near_target(e)
        columns, rejected = [], 0
        for k in range(self.belief.shape[1]):
            links, self._credible_max[:, k], dropped = self._robust_links(self.belief[:, k],
                                                                          self._credible_max[:, k], near[:, k],
                                                                          e.links)
            rejected += dropped
            columns.append(gossip_step(self.belief[:, k], e.detected[:, k], links, theta=s.theta, d_bar=s.d_bar,
                                       gossip=s.gossip, weighting=s.weighting))
        belief = np.column_stack(columns)
        belief[self.insiders] = self._claims(e)
        self.belief = belief
        return belief, rejected

    def _near_target(self, e: Epoch) -> np.ndarray:
        """Sensors exempt from the second-source rule, shape (N,) or (N, K): those that detected lately (per
        target) and the sparse listeners (:func:`sensor_agent.trust.sparse_listener`, every target)."""
        self._last_detection[e.detected] = e.index
        self._heard_total += e.links.degree
        sparse = sparse_listener(self._heard_total, int(e.index))
        near = e.index - self._last_detection < DETECTION_MEMORY
        return near | (sparse if near.ndim == 1 else sparse[:, None])

    def _robust_links(self, belief: np.ndarray, credible_max: np.ndarray, near: np.ndarray, links: Links
                      ) -> tuple[Links, np.ndarray, int]:
        """One channel's links that pass both rules, the next credible_max, and how many were dropped.

        Second source first, over every claim heard: a claim the rate bound drops still corroborates. Grounded
        claims are free of the rate bound.
        """
        s = self.scenario
        links, grounded, rejected = second_sourced_links(belief, links, near, theta=s.theta, d_bar=s.d_bar)
        links, credible_max, implausible = plausible_links(belief, links, credible_max, theta=s.theta,
                                                           free=grounded)
        return links, credible_max, rejected + implausible

    def _claims(self, e: Epoch) -> np.ndarray:
        """What the insiders broadcast after epoch ``e``, shape (I,) or (I, K).

        Per channel, from the insider's previous claim on it and what it heard on it (its row of the epoch's
        links), as the sensor node computes each of its K claims.
        """
        s = self.scenario
        links = e.links
        belief = self.belief.reshape(self.belief.shape[0], -1)  # (N, K), K = 1 for one target
        claims = np.zeros((len(self.insiders), belief.shape[1]))
        for n, i in enumerate(self.insiders):
            heard = belief[links.indices[links.indptr[i]:links.indptr[i + 1]]]
            for k in range(belief.shape[1]):
                claims[n, k] = insider_claim(s.insider_mode, epoch=int(e.index), previous=float(belief[i, k]),
                                             heard_max=float(heard[:, k].max()) if heard.shape[0] else 0.0,
                                             claim=s.insider_belief, theta=s.theta, d_bar=int(s.d_bar))
        return claims.reshape((len(self.insiders),) + self.belief.shape[1:])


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
    swarm = InProcessSwarm(s, world)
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
                belief, rejected = swarm.step(core.open_epoch().epoch)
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
