"""The mission's rules as a sans-I/O state machine: events in, actions out.

:class:`MissionCore` owns the mission's rules -- when the robot asks the navigator, how a decision becomes a
leg of epochs, whether another epoch follows, when the mission ends and why, and the mission's own fields of
results.json and the trace -- and does no I/O: no clock, no sockets, no rclpy, no files. Its drivers own
those, and with them what needs a clock or a transport to decide: when an open epoch may close
(:meth:`~MissionCore.epoch_closed`: the in-process swarm after its gossip step; the world node once every live
sensor's tx is in under lockstep, else at its wall-clock tick), which sensors are dead
(:meth:`~MissionCore.sensors_dead`) and when to give up (:meth:`~MissionCore.interrupt`). results.json's other
blocks (transport, security, launch) are their carriers' (:func:`world_sim.mission.summary.results_document`).
Build one with :meth:`MissionCore.from_setup`; :class:`Phase` says which event it takes next.
:func:`world_sim.mission.runner.run_mission` drives it in a plain loop with the vectorised gossip;
:class:`world_sim.node.WorldSimNode` drives it from DDS callbacks and timers. Both feed it the same events in
the same order for the same seed, so ``launch --lockstep`` equals ``run`` by construction. The shape follows
h11 (an HTTP/1.1 state machine driven by whoever owns the socket); ``docs/DESIGN.md`` ("The mission core") has
the event/action table.

Events (methods) and the actions they return:

=====================================  ======================================================
event                                  actions
=====================================  ======================================================
``start(beliefs)``                     ``[AskNavigator]`` or ``[Finish]`` (already at the target)
``decided(waypoint=..., ...)``         ``[Decided, NextEpoch(first=True)]``: one epoch (no waypoint) or a leg
``open_epoch()``                       ``Deliver``: the world stepped; gossip or deliver this epoch
``epoch_closed(beliefs)``              ``[EpochRecord, NextEpoch | AskNavigator | Finish]``
``sensors_dead(ids, reason)``          the ids newly dead (the world stops moving and hearing them)
``interrupt(reason)``                  ``[Finish]`` (nothing once finished)
=====================================  ======================================================

``results(wall_s=...)`` gives results.json's content once the mission finished.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from world_sim.mission.summary import (finish_results, new_motion_results, new_results, record_decision, record_leg,
                                       record_motion)
from world_sim.mission.targets import TargetBook
from world_sim.sim.ranging import Heard, hear_sensors
from world_sim.sim.robot import Leg, Motion, drive
from world_sim.sim.scenario import Scenario
from world_sim.sim.world import Epoch, World

if TYPE_CHECKING:
    from world_sim.sim.setup import MissionSetup

__all__ = ["MissionCore", "Phase", "MissionStateError", "AskNavigator", "Decided", "NextEpoch", "Deliver",
           "EpochRecord", "Finish", "Action"]

Pose = tuple[float, float, float]


class MissionStateError(RuntimeError):
    """An event the mission cannot take in its current state (a driver's bug, not bad input)."""


@dataclass(frozen=True)
class AskNavigator:
    """A decision point: send the navigator what the robot hears and wait for its decision.

    Attributes
    ----------
    epoch : int
        Epochs closed so far; the decision answers this epoch.
    pose : (x, y, yaw)
        The robot's odometry pose (odometry frame; the true pose while motion and odometry are exact).
    heard : Heard
        The sensors within range of the true pose: body-frame offsets and beliefs (ids for the trace only);
        with K targets the beliefs have shape (M, K).
    unvisited : tuple of int, or None
        With several targets: the channels whose targets the robot has still to visit (the world's
        judgement, like the arrival); None with one.
    pose_cov : ndarray, shape (3, 3), or None
        The odometry's covariance of (x, y, yaw) (:mod:`robot_navigator.odometry`); None for the paper's
        exact robot (no motion model set).
    """

    epoch: int
    pose: Pose
    heard: Heard
    unvisited: tuple[int, ...] | None = None
    pose_cov: np.ndarray | None = None


@dataclass(frozen=True)
class Decided:
    """The decision the mission took at a decision point (for recorders and viewers; nothing to do).

    Attributes
    ----------
    epoch : int
    pose : (x, y, yaw)
        Where the robot's odometry was when it decided (the plan's start; odometry frame).
    waypoint : ndarray, shape (2,), or None
        None: no waypoint, the robot waits one epoch.
    waypoint_belief : float
    plan_exact : bool
    controls : ndarray, shape (K, 3)
        The plan's (v, omega, duration) rows from ``pose``; (0, 3) while waiting.
    """

    epoch: int
    pose: Pose
    waypoint: np.ndarray | None
    waypoint_belief: float
    plan_exact: bool
    controls: np.ndarray


@dataclass(frozen=True)
class NextEpoch:
    """Open the next epoch (call :meth:`MissionCore.open_epoch` when ready to deliver it).

    ``first`` marks the first epoch after a decision, where a driver restarts its epoch clock.
    """

    first: bool


@dataclass(frozen=True)
class Deliver:
    """The world stepped ``epoch``: run its gossip (rx to every sensor, detect) and close it."""

    epoch: Epoch


@dataclass(frozen=True)
class EpochRecord:
    """An epoch closed: what the trace, the progress line and the live topics show of it.

    Attributes
    ----------
    epoch : Epoch
    belief : ndarray, shape (N,) or (N, K)
        Every sensor's belief after the epoch (one column per target with several).
    robot_pose : (x, y, yaw)
        Where the robot is at the end of the epoch (sampled along the leg being driven).
    progress : dict
        ``epoch``, ``state`` (waiting | navigating), ``waypoint_belief``, ``distance``.
    """

    epoch: Epoch
    belief: np.ndarray
    robot_pose: Pose
    progress: dict[str, Any]

    def trace_fields(self) -> dict[str, Any]:
        """Keyword arguments of :meth:`world_sim.mission.results.TraceWriter.epoch` for this epoch."""
        e = self.epoch
        fields = {"epoch": e.index, "positions": e.positions, "detected": e.detected,
                  "neighbours": e.neighbour_lists(), "belief": self.belief}
        if self.moving_targets:
            fields["targets"] = e.targets
        return fields

    #: Whether the targets walk (the trace then carries where they are).
    moving_targets: bool = False
    #: With several or moving targets: per target, whether it was visited before this epoch closed (the
    #: epoch's own visit shows from the next record on); None with the paper's one standing target.
    visited: tuple[bool, ...] | None = None


@dataclass(frozen=True)
class Finish:
    """The mission is over: ``success`` and the ``reason`` results.json gives."""

    success: bool
    reason: str


Action = Union[AskNavigator, Decided, NextEpoch, Deliver, EpochRecord, Finish]

class Phase(enum.StrEnum):
    """Where a mission is between two events (:attr:`MissionCore.phase`), and which event it takes next.

    A :class:`enum.StrEnum`: each phase is also its word, the one the core's errors name.
    """

    READY = "ready"
    """Built, not started: :meth:`MissionCore.start` next."""
    DECIDING = "deciding"
    """An :class:`AskNavigator` is out: :meth:`MissionCore.decided` next."""
    ADVANCING = "advancing"
    """A :class:`NextEpoch` is out: :meth:`MissionCore.open_epoch` next."""
    OPEN = "open"
    """An epoch is open (its :class:`Deliver` out): :meth:`MissionCore.epoch_closed` next."""
    DONE = "done"
    """Finished (a :class:`Finish` out): :meth:`MissionCore.results`."""


class MissionCore:
    """One mission's state and rules (see the module docstring for the events and actions).

    Parameters
    ----------
    scenario : Scenario
        Resolved (``d_bar`` set; :func:`world_sim.sim.setup.setup_mission`).
    world : World
        Fresh (epoch 0), built from ``scenario``; the core steps it.
    ranging_rng : numpy.random.Generator
        Blurs what the robot hears (``loc_noise``).
    d_bar_stats : dict, optional
        How d_bar was found, for results.json.
    count_implausible : bool
        results.json's ``implausible_rejected`` is the sum of the counts :meth:`epoch_closed` gets
        (the in-process swarm knows them); False leaves it None for the driver to fill in.
    actuation_rng, odometry_rng, landmark_rng : numpy.random.Generator, optional
        The errors of the executed motion, of the odometry and of the landmark sensor (``actuation_noise``,
        ``odometry_noise``, ``landmark_noise``); needed only when that error is drawn
        (:class:`world_sim.sim.setup.Streams`).
    """

    def __init__(self, *, scenario: Scenario, world: World, ranging_rng: np.random.Generator,
                 d_bar_stats: dict[str, Any] | None = None, count_implausible: bool = True,
                 actuation_rng: np.random.Generator | None = None,
                 odometry_rng: np.random.Generator | None = None,
                 landmark_rng: np.random.Generator | None = None) -> None:
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
        if scenario.d_bar is None:
            raise ValueError("scenario: d_bar must be resolved first (world_sim.sim.setup.setup_mission)")
        if not isinstance(world, World) or world.d_bar != scenario.d_bar \
                or world.positions.shape[0] != scenario.n_sensors:
            raise ValueError("world: expected a World built from this scenario")
        if world.epoch != 0:
            raise ValueError(f"world: expected a fresh World (epoch 0), got epoch {world.epoch}")
        self.scenario = s = scenario
        self.world = world
        self._ranging = ranging_rng
        self._d_bar_stats = dict(d_bar_stats) if d_bar_stats is not None else {"estimated": False}
        self.target = np.asarray(s.target, dtype=float)
        #: With ``targets`` or moving targets: which are visited, when, after how much path.
        self.book = TargetBook(s.target_points) if (s.targets or s.target_speed > 0) else None
        self.channels = s.channels
        self.pose: Pose = (float(s.robot_start[0]), float(s.robot_start[1]), float(s.robot_yaw))
        self.out: dict[str, Any] = new_results(self.pose)
        self._motion = Motion(tracking=s.tracking, actuation_noise=s.actuation_noise,
                              odometry_noise=s.odometry_noise, v_min=s.v_min, v_max=s.v_max,
                              omega_max=s.omega_max, actuation_rng=actuation_rng, odometry_rng=odometry_rng,
                              landmarks=np.asarray(s.obstacles, dtype=float).reshape(-1, 3),
                              landmark_range=s.landmark_range, landmark_noise=s.landmark_noise,
                              landmark_rng=landmark_rng)
        #: The robot's own estimate of its pose and its covariance (3, 3): its odometry, which the robot
        #: carries onboard (the world hosts the robot's body, so it holds it), fed only by the measured
        #: increments of each leg; the navigator is given this, never :attr:`pose` (the truth).
        self.odometry_pose: Pose = self.pose
        self.odometry_cov = np.zeros((3, 3))
        if not self._motion.ideal:
            new_motion_results(self.out, self.pose)
        self.out["implausible_rejected"] = 0 if count_implausible else None
        if s.rbf_smoothing == "auto":
            self.out["rbf_smoothing_chosen"] = []  # one per navigating decision, as the navigator reports it
        #: Every sensor's belief after the last closed epoch (nu_0 until the first).
        self.belief = np.zeros(self._belief_shape)
        #: waiting until the first waypoint, then navigating.
        self.robot_state = "waiting"
        self.waypoint_belief = 0.0
        self.waypoint: list[float] | None = None
        self.dead = np.zeros(s.n_sensors, dtype=bool)
        #: One entry per :meth:`sensors_dead` that marked someone: epoch, ids, reason.
        self.dead_log: list[dict[str, Any]] = []
        #: Which event the mission takes next.
        self.phase = Phase.READY
        self._epochs_left = 0
        self._leg: tuple[np.ndarray, Leg] | None = None
        self._leg_epoch = 0
        self._open: Epoch | None = None
        self._broken_off = False  # interrupted with an epoch open

    @classmethod
    def from_setup(cls, setup: MissionSetup, *, count_implausible: bool = True) -> MissionCore:
        """The core of the mission ``setup`` describes: its resolved scenario, its fresh world, its random
        streams and d_bar's statistics (:func:`world_sim.sim.setup.setup_mission`).

        Parameters
        ----------
        setup : MissionSetup
            Fresh: its world not stepped yet.
        count_implausible : bool
            True where the driver's swarm reports what it drops to :meth:`epoch_closed` (the in-process
            swarm); False where the sensors count it themselves (the world node; a launcher sums their reports).
        """
        return cls(scenario=setup.scenario, world=setup.world, **setup.streams.core_streams(),
                   d_bar_stats=setup.d_bar_stats, count_implausible=count_implausible)

    # ------------------------------------------------------------------ queries
    @property
    def finished(self) -> bool:
        return self.phase == Phase.DONE

    @property
    def epoch(self) -> int:
        """Epochs opened so far (the open one included)."""
        return self.world.epoch

    def distance(self) -> float:
        """The robot's distance to the target (the world's truth; never sent to the navigator).

        With several or moving targets: to the nearest unvisited one, where it is now.
        """
        if self.book is not None:
            return self.book.nearest_unvisited(self.pose, self.world.target_positions(self.world.epoch))
        return float(math.hypot(self.pose[0] - self.target[0], self.pose[1] - self.target[1]))

    @property
    def _belief_shape(self) -> tuple[int, ...]:
        n = self.scenario.n_sensors
        return (n,) if self.channels == 1 else (n, self.channels)

    # ------------------------------------------------------------------ events
    def start(self, beliefs: np.ndarray) -> list[Action]:
        """The swarm is up with beliefs nu_0 (0, or an insider's claim), shape (N,), or (N, K) with K targets."""
        self._expect(Phase.READY, "start")
        self.belief = self._beliefs(beliefs)
        if self.book is not None:
            self._visit_at_start()
            if self.book.done:
                self.out.update(success=True, reason="reached")
                return [self._finish()]
            return [self._decision_point()]
        if self.distance() <= self.scenario.epsilon:
            self.out.update(success=True, reason="reached")
            return [self._finish()]
        return [self._decision_point()]

    def decided(self, *, waypoint: Any, waypoint_belief: float = 0.0, plan_exact: bool = False,
                controls: Any = (), smoothing: float | None = None, channel: int | None = None) -> list[Action]:
        """The navigator's answer to the last :class:`AskNavigator`.

        Parameters
        ----------
        waypoint : array-like, shape (2,), or None
            None: no waypoint yet (the robot waits one epoch).
        waypoint_belief : float
        plan_exact : bool
        controls : array-like, shape (K, 3)
            The plan's (v, omega, duration) rows, driven from the robot's pose.
        smoothing : float, optional
            The smoothing the navigator chose (``rbf_smoothing`` auto), for results.json's
            ``rbf_smoothing_chosen``.
        channel : int, optional
            With several targets: the channel the navigator worked on (for the record only).
        """
        self._expect(Phase.DECIDING, "decided")
        if waypoint is None:
            self.out["waiting_epochs"] += 1
            self._leg = None
            return [Decided(epoch=self.world.epoch, pose=self.odometry_pose, waypoint=None, waypoint_belief=0.0,
                            plan_exact=False, controls=np.zeros((0, 3))), *self._advance(1)]
        s = self.scenario
        wp = np.asarray(waypoint, dtype=float).reshape(2)
        controls = np.asarray(controls, dtype=float).reshape(-1, 3)
        decided = Decided(epoch=self.world.epoch, pose=self.odometry_pose, waypoint=wp,
                          waypoint_belief=float(waypoint_belief), plan_exact=bool(plan_exact), controls=controls)
        self.robot_state = "navigating"
        self.waypoint_belief = float(waypoint_belief)
        self.waypoint = [float(wp[0]), float(wp[1])]
        record_decision(self.out, epoch=self.world.epoch, waypoint=wp, waypoint_belief=self.waypoint_belief,
                        plan_exact=bool(plan_exact), target=self._goal_of(channel),
                        waypoint_world=self._in_world(wp))
        if "rbf_smoothing_chosen" in self.out:
            self.out["rbf_smoothing_chosen"].append(None if smoothing is None else float(smoothing))
        if self.book is None:
            leg = drive(self.pose, controls, step=s.plan_step, epoch_duration=s.epoch_duration,
                        target=(float(self.target[0]), float(self.target[1])), epsilon=s.epsilon,
                        motion=self._motion, odometry=(self.odometry_pose, self.odometry_cov))
            self._leg_targets: tuple[int, ...] = (0,)
        else:
            leg = self._drive_among_targets(controls)
        self._leg = (controls, leg)
        self._leg_epoch = 0
        return [decided, *self._advance(leg.epochs)]

    def open_epoch(self) -> Deliver:
        """Step the world one epoch (after a :class:`NextEpoch`)."""
        self._expect(Phase.ADVANCING, "open_epoch")
        self.phase = Phase.OPEN
        self._open = self.world.step_epoch()
        return Deliver(self._open)

    def epoch_closed(self, beliefs: np.ndarray, *, rejected: int | None = None) -> list[Action]:
        """The open epoch's gossip is done: every sensor's belief after it, shape (N,), or (N, K) with K targets.

        ``rejected`` counts the beliefs the sensors dropped as implausible this epoch (``robust``).
        The core keeps ``beliefs`` as its own: do not change the array afterwards.
        """
        self._expect(Phase.OPEN, "epoch_closed")
        e, self._open = self._open, None
        self.belief = self._beliefs(beliefs)
        out = self.out
        if rejected is not None and out["implausible_rejected"] is not None:
            out["implausible_rejected"] += int(rejected)
        out["messages"] += int(np.count_nonzero(self.world.alive))
        out["deliveries"] += int(e.links.nnz)
        record = EpochRecord(epoch=e, belief=self.belief, robot_pose=self._pose_along_leg(), progress={
            "epoch": e.index, "state": self.robot_state, "waypoint_belief": self.waypoint_belief,
            "distance": self.distance()}, moving_targets=self.scenario.target_speed > 0,
            visited=None if self.book is None else tuple(v is not None for v in self.book.visited_epoch))
        self._epochs_left -= 1
        if self._leg is not None:
            self._leg_epoch += 1
        if self._epochs_left > 0:
            self.phase = Phase.ADVANCING
            return [record, NextEpoch(first=False)]
        if self._leg is not None:
            controls, leg = self._leg
            self._leg = None
            self.pose = record_leg(out, controls=controls, leg=leg, ends_mission=self.book is None)
            if self._motion.ideal:
                self.odometry_pose = self.pose
            else:
                record_motion(out, leg)
                self.odometry_pose = tuple(float(v) for v in leg.odometry[-1])
                self.odometry_cov = leg.odometry_cov
            if leg.reached and self.book is not None:
                self._visit(self._leg_targets[leg.target])
            if leg.reached and (self.book is None or self.book.done):
                out.update(success=True, reason="reached")
                return [record, self._finish()]
        return [record, self._decision_point()]

    def sensors_dead(self, ids: Any, reason: str) -> np.ndarray:
        """Sensors ``ids`` are dead for the rest of the mission; returns the ids newly marked.

        They stop moving and talking in the world and the robot no longer hears them.
        """
        n = self.scenario.n_sensors
        ids = np.unique(np.asarray(ids, dtype=np.intp).reshape(-1))
        if ids.size and (ids.min() < 0 or ids.max() >= n):
            raise ValueError(f"ids: sensor ids must be in [0, {n - 1}], got {ids.min()}..{ids.max()}")
        new = ids[~self.dead[ids]]
        if not new.size or self.finished:
            return new[:0]
        self.dead[new] = True
        self.world.alive[new] = False
        self.dead_log.append({"epoch": int(self.world.epoch), "ids": new.tolist(), "reason": reason})
        return new

    def interrupt(self, reason: str = "interrupted") -> list[Action]:
        """End the mission now with ``success: false`` and ``reason``; nothing once it ended."""
        if self.finished:
            return []
        self.out.update(success=False, reason=reason)
        # An epoch opened but never closed is not one of the mission's: the trace and the bag end before it.
        self._broken_off = self._open is not None
        return [self._finish()]

    def results(self, *, wall_s: float) -> dict[str, Any]:
        """results.json's content (the summary fields filled in); only once finished."""
        if not self.finished:
            raise MissionStateError(f"results: the mission is still {self.phase}")
        out = finish_results(self.out, scenario=self.scenario, world=self.world, pose=self.pose,
                             d_bar_stats=self._d_bar_stats, wall_s=wall_s)
        if self._broken_off:
            out["epochs"] = self.world.epoch - 1
        if self.book is not None:
            s = self.scenario
            self.book.summarise(out, robot_start=s.robot_start, epsilon=s.epsilon, final_distance=self.distance())
        return out

    # ------------------------------------------------------------------ rules
    def _decision_point(self) -> Action:
        s = self.scenario
        if self.world.epoch >= s.max_epochs:
            self.out["reason"] = f"max_epochs ({s.max_epochs}) reached at distance {self.distance():.1f}"
            if self.book is not None and self.book.k > 1:
                self.out["reason"] += f" ({self.book.k - len(self.book.unvisited)} of {self.book.k} targets visited)"
            return self._finish()
        heard = hear_sensors(self.world.positions, self.belief, self.world.alive, self.pose,
                             robot_range=s.robot_range, noise=s.loc_noise, rng=self._ranging,
                             blockers=self.world.discs)
        self.phase = Phase.DECIDING
        unvisited = self.book.unvisited if self.channels > 1 else None
        cov = None if self._motion.ideal else self.odometry_cov.copy()
        return AskNavigator(epoch=self.world.epoch, pose=self.odometry_pose, heard=heard, unvisited=unvisited,
                            pose_cov=cov)

    # ------------------------------------------------------------------ several or moving targets
    def _in_world(self, point: np.ndarray) -> np.ndarray | None:
        """An odometry-frame point where it truly lies: the rigid map taking the odometry pose to the true
        pose (the navigator chose it from offsets heard at the true pose, turned by the odometry's yaw).
        None while the odometry is the true pose (the paper's robot: nothing to map)."""
        if self.odometry_pose == self.pose:
            return None
        (ox, oy, oyaw), (x, y, yaw) = self.odometry_pose, self.pose
        c, s = math.cos(yaw - oyaw), math.sin(yaw - oyaw)
        dx, dy = float(point[0]) - ox, float(point[1]) - oy
        return np.array([x + c * dx - s * dy, y + s * dx + c * dy])

    def _goal_of(self, channel: int | None) -> np.ndarray:
        """Where the target of ``channel`` is now (the one target's start without a book)."""
        if self.book is None:
            return self.target
        return self.world.target_positions(self.world.epoch)[0 if channel is None else int(channel)]

    def _drive_among_targets(self, controls: np.ndarray) -> Leg:
        """The leg, ending at the first unvisited target within epsilon, each where it is in that epoch."""
        s = self.scenario
        self._leg_targets = ids = self.book.unvisited
        span = float(np.sum(controls[:, 2])) if controls.size else 0.0
        epochs = max(1, int(math.ceil(span / s.epoch_duration - 1e-9)))
        k0 = self.world.epoch
        where = np.stack([self.world.target_positions(k0 + j)[list(ids)] for j in range(1, epochs + 1)])
        return drive(self.pose, controls, step=s.plan_step, epoch_duration=s.epoch_duration, epsilon=s.epsilon,
                     targets=where, motion=self._motion, odometry=(self.odometry_pose, self.odometry_cov))

    def _visit(self, target: int) -> None:
        path = np.asarray(self.out["trajectory"], dtype=float)[:, :2]
        length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0
        self.book.visit(target, epoch=self.world.epoch, path_length=length,
                        position=self.world.target_positions(self.world.epoch)[target])

    def _visit_at_start(self) -> None:
        where = self.world.target_positions(0)
        for k in self.book.unvisited:
            if math.hypot(self.pose[0] - where[k, 0], self.pose[1] - where[k, 1]) <= self.scenario.epsilon:
                self.book.visit(k, epoch=0, path_length=0.0, position=where[k])

    def _advance(self, epochs: int) -> list[Action]:
        self._epochs_left = epochs
        self.phase = Phase.ADVANCING
        return [NextEpoch(first=True)]

    def _pose_along_leg(self) -> Pose:
        if self._leg is None:
            return self.pose
        _, leg = self._leg
        frac = min(1.0, (self._leg_epoch + 1) * self.scenario.epoch_duration / max(leg.duration, 1e-12))
        idx = int(round(frac * (leg.trajectory.shape[0] - 1)))
        return tuple(float(v) for v in leg.trajectory[idx])

    def _finish(self) -> Finish:
        self.phase = Phase.DONE
        return Finish(success=bool(self.out["success"]), reason=str(self.out["reason"]))

    def _beliefs(self, beliefs: np.ndarray) -> np.ndarray:
        b = np.asarray(beliefs, dtype=float)
        if b.shape != self._belief_shape:
            shape = ", ".join(map(str, self._belief_shape)) + ("," if self.channels == 1 else "")
            raise ValueError(f"beliefs: expected shape ({shape}), got {b.shape}")
        return b

    def _expect(self, phase: Phase, event: str) -> None:
        if self.phase != phase:
            raise MissionStateError(f"{event}: not expected while the mission is {self.phase}")
