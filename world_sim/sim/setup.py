"""One way to set a mission up from its scenario and seed: the random streams, d_bar, the World.

Every driver of a mission (``swarmnav run``, the world node, ``swarmnav launch``, the figures) starts
from :func:`setup_mission`, so the same seed gives the same world wherever the mission runs.

Nothing here imports rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from world_sim.sim.scenario import Scenario
from world_sim.sim.world import World, estimate_d_bar

__all__ = ["Streams", "MissionSetup", "resolve_scenario", "setup_mission", "TARGET_STREAM_KEY",
           "LANDMARK_STREAM_KEY"]

#: The second entropy word of the targets' stream, ``SeedSequence([seed, TARGET_STREAM_KEY])`` ("tgt").
TARGET_STREAM_KEY = 0x746774
#: The second entropy word of the landmark sensor's stream, ``SeedSequence([seed, LANDMARK_STREAM_KEY])`` ("lmk").
LANDMARK_STREAM_KEY = 0x6C6D6B


@dataclass
class Streams:
    """Independent random streams of one mission, all from the scenario's seed."""

    motion: np.random.Generator
    detect: np.random.Generator
    channel: np.random.Generator
    ranging: np.random.Generator
    d_bar: np.random.Generator
    #: The errors of the executed motion and of the odometry (drawn only when their noise is > 0).
    actuation: np.random.Generator
    odometry: np.random.Generator
    #: The targets' random walk (``target_speed`` > 0); its own key, so it never shifts the others.
    target: np.random.Generator | None = None
    #: What the robot's landmark sensor errs by (``landmark_range`` > 0); its own key, as ``target``'s.
    landmark: np.random.Generator | None = None

    @classmethod
    def from_seed(cls, seed: int) -> "Streams":
        # SeedSequence children are numbered: the first five are the same whatever the count spawned.
        children = np.random.SeedSequence(int(seed)).spawn(7)
        target = np.random.default_rng(np.random.SeedSequence([int(seed), TARGET_STREAM_KEY]))
        landmark = np.random.default_rng(np.random.SeedSequence([int(seed), LANDMARK_STREAM_KEY]))
        return cls(*(np.random.default_rng(c) for c in children), target=target, landmark=landmark)

    def core_streams(self) -> dict[str, np.random.Generator]:
        """The keyword arguments of :class:`world_sim.mission.core.MissionCore` that are streams."""
        return {"ranging_rng": self.ranging, "actuation_rng": self.actuation, "odometry_rng": self.odometry,
                "landmark_rng": self.landmark}


def resolve_scenario(scenario: Scenario, streams: Streams) -> tuple[Scenario, dict]:
    """The scenario with d_bar filled in (estimated offline unless set) and the estimate's statistics."""
    if scenario.d_bar is not None:
        return scenario, {"estimated": False}
    d_bar, stats = estimate_d_bar(scenario, streams.d_bar)
    return scenario.replace(d_bar=d_bar), {"estimated": True, **stats}


@dataclass(frozen=True)
class MissionSetup:
    """What a mission starts from: the resolved scenario, its streams, its world, d_bar's statistics."""

    scenario: Scenario
    streams: Streams
    world: World
    d_bar_stats: dict[str, Any]


def setup_mission(scenario: Scenario, *, simulate_failures: bool = True) -> MissionSetup:
    """Streams from ``scenario.seed``, d_bar resolved, and the World at epoch 0.

    Parameters
    ----------
    scenario : Scenario
    simulate_failures : bool
        False: the world simulates no radio failure (``failure_fraction`` 0), for a launch whose sensors
        really crash and must be found dead; the returned scenario keeps the caller's value.
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    streams = Streams.from_seed(scenario.seed)
    s, stats = resolve_scenario(scenario, streams)
    world_scenario = s if simulate_failures else s.replace(failure_fraction=0.0)
    world = World(scenario=world_scenario, d_bar=s.d_bar, motion_rng=streams.motion,
                  detect_rng=streams.detect, channel_rng=streams.channel, target_rng=streams.target)
    return MissionSetup(scenario=s, streams=streams, world=world, d_bar_stats=stats)
