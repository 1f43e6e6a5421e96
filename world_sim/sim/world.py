"""The physical world of the sensors: random-walk motion, target detection, the proximity network.

Epoch k (the slow time scale tau) spans ``message_lifetime`` steps of the fast scale. During it every live
sensor takes ``message_lifetime`` random-walk steps; two sensors are neighbours in epoch k if they were
within ``sensor_range`` of each other after any of those steps (Definition 2.2.1). At the end of the epoch
each sensor detects the target with probability P_D(distance), P_D decaying linearly from ``p_d_max`` at
the target to 0, with P_D(r_hs) = 0.5. With several targets (``targets``) a sensor detects each on its own
(one draw per sensor and target: the sources are told apart); with ``target_speed`` > 0 the targets walk
like the sensors (``target_motion: random_walk``) or keep their heading like vehicles (``heading``), within
the area and outside the obstacles, and detection follows them.

The d_bar cap: a sensor keeps at most d_bar neighbours per epoch, the d_bar it came closest to during the
epoch (ties broken by lower id) — a radio keeps the strongest links. How often the cap bites is counted.

Shadows (``obstacles_block_radio``; the geometry is :mod:`world_sim.sim.shadows`): the obstacle discs keep
the walk out (a step that would enter one is reflected at its circle; sensors start outside), a pair whose
segment crosses a disc at a step is not in range at that step, and a sensor whose segment to the target
crosses a disc does not detect it. A blocked pair is removed *before* the d_bar cap: the cap ranks the
links a radio actually has, and a link through a wall is not one of them, so a sensor behind a disc keeps
its d_bar strongest unblocked links rather than losing a slot to one it never hears.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Callable

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from sensor_agent.gossip import Links
from world_sim.sim.scenario import Scenario
from world_sim.sim.shadows import NO_DISCS, as_discs, place_outside, reflect_off_discs, segments_blocked

__all__ = ["World", "Epoch", "detection_probability", "estimate_d_bar", "random_walk_step", "shadow_discs",
           "blocked_links", "walk_targets",
           "drive_targets"]


def detection_probability(distance: np.ndarray, *, p_d_max: float, r_hs: float) -> np.ndarray:
    """P_D at ``distance`` from the target: linear from p_d_max at 0, 0.5 at r_hs, 0 beyond.

    Parameters
    ----------
    distance : ndarray, shape (N,)
    """
    # np.maximum is what np.clip(..., 0.0, None) calls, without its Python wrapper.
    return np.maximum(_p_d_line(np.asarray(distance, dtype=float), p_d_max, r_hs), 0.0)


def _p_d_line(distance: np.ndarray, p_d_max: float, r_hs: float) -> np.ndarray:
    """The line P_D lies on, not clipped at 0."""
    zero = r_hs * p_d_max / (p_d_max - 0.5)
    return p_d_max * (1.0 - distance / zero)


def random_walk_step(positions: np.ndarray, rng: np.random.Generator, *, speed: float, dt: float,
                     width: float, height: float) -> np.ndarray:
    """One step of the constant-speed 2-D random walk, reflecting at the border.

    Each sensor draws a uniform heading and moves ``speed * dt`` along it.
    """
    heading = rng.uniform(0.0, 2.0 * np.pi, size=positions.shape[0])
    # cos and sin each of the whole contiguous heading array: a strided or split call may take another
    # SIMD path, and the positions must not change in the last bit.
    step = np.array((np.cos(heading), np.sin(heading)))
    length = speed * dt
    step *= length
    moved = positions + step.T
    size, twice = _area(float(width), float(height))
    # Mirror at both walls. Both axes at once and in place, in a third of the numpy calls of one axis at
    # a time (at N = 150 the calls cost more than the arithmetic), with the same result: |x| is -x for
    # x < 0, then 2 size - x beyond the far wall.
    np.abs(moved, out=moved)
    np.subtract(twice, moved, out=moved, where=moved > size)
    if length >= min(width, height):
        # One fold suffices only for a step shorter than the area; a longer one is clipped to it. For a
        # shorter one the clip is the identity: a folded x = 2 size - x' with size < x' <= size + step
        # lies in [size - step, size] (the subtraction is exact, Sterbenz), so it is skipped.
        np.maximum(moved, 0.0, out=moved)
        np.minimum(moved, size, out=moved)
    return moved


def walk_targets(positions: np.ndarray, rng: np.random.Generator, *, speed: float, dt: float, steps: int,
                 width: float, height: float, obstacles: tuple = ()) -> np.ndarray:
    """The targets' positions after ``steps`` steps of the sensors' random walk, kept out of obstacles.

    A step that would end inside an obstacle is not taken (the target stays for that step), so a target
    that starts outside every obstacle never enters one; the border reflects as for the sensors.

    Parameters
    ----------
    positions : ndarray, shape (K, 2)
    obstacles : sequence of (x, y, r)

    Returns
    -------
    ndarray, shape (K, 2)
    """
    pos = np.asarray(positions, dtype=float).reshape(-1, 2)
    circles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    for _ in range(int(steps)):
        moved = random_walk_step(pos, rng, speed=speed, dt=dt, width=width, height=height)
        if circles.size:
            d = np.hypot(moved[:, None, 0] - circles[None, :, 0], moved[:, None, 1] - circles[None, :, 1])
            inside = (d <= circles[None, :, 2]).any(axis=1)
            moved[inside] = pos[inside]
        pos = moved
    return pos


def drive_targets(positions: np.ndarray, headings: np.ndarray, *, speed: float, dt: float, steps: int,
                  width: float, height: float, obstacles: tuple = ()) -> tuple[np.ndarray, np.ndarray]:
    """The targets after ``steps`` steps at constant speed and heading (``target_motion: heading``).

    Each step moves a target ``speed * dt`` along its heading. At the area's edge the step is mirrored and
    the heading with it (a specular bounce). A step that would end inside an obstacle is not taken: the
    heading is mirrored about that disc's normal at the target (so it points away from the disc) and the
    step is taken along the new heading if that one is free (else the target waits this step). Nothing is
    drawn: the motion is deterministic once the headings are (the world draws them from the targets' stream).

    Parameters
    ----------
    positions : ndarray, shape (K, 2)
    headings : ndarray, shape (K,)
        Radians.
    obstacles : sequence of (x, y, r)

    Returns
    -------
    (ndarray of shape (K, 2), ndarray of shape (K,))
        Positions and headings after the steps.
    """
    pos = np.asarray(positions, dtype=float).reshape(-1, 2).copy()
    head = np.asarray(headings, dtype=float).reshape(-1).copy()
    if head.shape[0] != pos.shape[0]:
        raise ValueError(f"headings: expected shape ({pos.shape[0]},), got {head.shape}")
    circles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    size = np.array((float(width), float(height)))
    length = float(speed) * float(dt)
    for _ in range(int(steps)):
        u = np.column_stack((np.cos(head), np.sin(head)))
        moved, u = _bounce(pos + length * u, u, size)
        if circles.size:
            blocked = _inside_any(moved, circles)
            for k in np.flatnonzero(blocked):
                # The disc the step entered; a target heading away from its centre (a step longer than the
                # disc) turns back.
                c = circles[int(np.argmax(np.hypot(*(moved[k] - circles[:, :2]).T) <= circles[:, 2]))]
                n = pos[k] - c[:2]
                n /= max(float(np.hypot(*n)), 1e-12)
                uk = u[k] - 2.0 * float(u[k] @ n) * n if float(u[k] @ n) < 0 else -u[k]
                again, uk2 = _bounce(pos[k:k + 1] + length * uk[None, :], uk[None, :], size)
                u[k] = uk2[0]
                moved[k] = again[0] if not _inside_any(again, circles)[0] else pos[k]
        head = np.arctan2(u[:, 1], u[:, 0])
        pos = moved
    return pos, head


def _bounce(moved: np.ndarray, u: np.ndarray, size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mirror positions beyond the area's edges back in, and the headings' components with them."""
    moved, u = moved.copy(), u.copy()
    low, high = moved < 0.0, moved > size
    moved = np.where(low, -moved, np.where(high, 2.0 * size - moved, moved))
    u = np.where(low | high, -u, u)
    return np.clip(moved, 0.0, size), u


def _inside_any(points: np.ndarray, circles: np.ndarray) -> np.ndarray:
    d = np.hypot(points[:, None, 0] - circles[None, :, 0], points[:, None, 1] - circles[None, :, 1])
    return (d <= circles[None, :, 2]).any(axis=1)


@lru_cache(maxsize=16)
def _area(width: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """(width, height) and twice that, as arrays, made once (read-only: they are shared)."""
    size = np.array((width, height))
    twice = 2.0 * size
    size.flags.writeable = twice.flags.writeable = False
    return size, twice


@dataclass(frozen=True)
class Epoch:
    """What the world did in one epoch.

    Attributes
    ----------
    index : int
        k, starting at 1.
    positions : ndarray, shape (N, 2)
        Positions at the end of the epoch (world frame).
    detected : ndarray of bool, shape (N,)
        chi_k.
    links : sensor_agent.gossip.Links
        Row i: the neighbours i uses this epoch, after the d_bar cap and the channel's losses.
        ``adjacency`` is the same as a scipy csr_matrix, made when first asked for.
    capped : int
        Sensors that had more than d_bar candidate neighbours this epoch.
    dropped : int
        Neighbour links removed by the cap.
    lost : int
        Deliveries lost by the channel (packet loss).
    targets : ndarray, shape (K, 2), optional
        Where the targets were in this epoch (their detections' positions).

    With several targets ``detected`` has shape (N, K): column k is target k's chi_k.
    """

    index: int
    positions: np.ndarray
    detected: np.ndarray
    links: Links
    capped: int
    dropped: int
    lost: int
    targets: np.ndarray | None = None

    @cached_property
    def adjacency(self) -> sp.csr_matrix:
        """The links as a csr_matrix of int8 ones, shape (N, N), built on first use."""
        return self.links.tocsr()

    def neighbour_lists(self) -> list[list[int]]:
        """Row i of the adjacency as a list of ints (for the trace)."""
        ptr, ind = self.links.indptr.tolist(), self.links.indices.tolist()
        return [ind[ptr[i]:ptr[i + 1]] for i in range(len(ptr) - 1)]


def _close_pairs(positions: np.ndarray, radius: float) -> np.ndarray:
    """Unordered pairs (i < j) within ``radius``, shape (M, 2)."""
    pairs = cKDTree(positions).query_pairs(radius, output_type="ndarray")
    return pairs if pairs.size else np.empty((0, 2), dtype=np.intp)


def shadow_discs(scenario: Scenario) -> np.ndarray:
    """The discs that block radio and sensing, shape (K, 3): the obstacles with ``obstacles_block_radio``,
    else none."""
    return as_discs(scenario.obstacles) if scenario.obstacles_block_radio else NO_DISCS


def blocked_links(positions: np.ndarray, scenario: Scenario) -> np.ndarray:
    """The sensor pairs within ``sensor_range`` whose link a shadow disc blocks, as segments.

    For the drawings (markers, figures): what :class:`World` removes before the d_bar cap at these positions.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
    scenario : Scenario
        Its ``sensor_range`` and shadow discs (:func:`shadow_discs`: none unless ``obstacles_block_radio``).

    Returns
    -------
    ndarray, shape (B, 2, 2)
        One segment (sensor i, sensor j), i < j, per blocked pair; B = 0 without shadows.
    """
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"positions: expected shape (N, 2), got {pos.shape}")
    discs = shadow_discs(scenario)
    pairs = _close_pairs(pos, scenario.sensor_range) if len(discs) and len(pos) else np.empty((0, 2), np.intp)
    pairs = pairs[segments_blocked(pos[pairs[:, 0]], pos[pairs[:, 1]], discs)] if len(pairs) else pairs
    return pos[pairs]


def _unblocked(pairs: np.ndarray, positions: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """The pairs (M, 2) whose segment crosses no disc."""
    if not discs.size or not pairs.size:
        return pairs
    return pairs[~segments_blocked(positions[pairs[:, 0]], positions[pairs[:, 1]], discs)]


def _walk(positions: np.ndarray, rng: np.random.Generator, s: Scenario, discs: np.ndarray) -> np.ndarray:
    """One step of the walk, reflected at the area's walls and at the discs' circles."""
    moved = random_walk_step(positions, rng, speed=s.sensor_speed, dt=s.dt, width=s.area_width,
                             height=s.area_height)
    if discs.size:
        moved = reflect_off_discs(positions, moved, discs, width=s.area_width, height=s.area_height)
    return moved


def _initial_positions(s: Scenario, rng: np.random.Generator, discs: np.ndarray) -> np.ndarray:
    """Uniform over the area (outside the discs, redrawn from the same stream, when there are any)."""
    size = (s.area_width, s.area_height)
    pos = rng.uniform((0.0, 0.0), size, size=(s.n_sensors, 2))
    if discs.size:
        pos = place_outside(pos, discs, rng, width=s.area_width, height=s.area_height)
    return pos


def _distances(positions: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """|positions[i] - positions[j]|; the same bits either way round (negation is exact)."""
    return np.linalg.norm(positions[i] - positions[j], axis=1)


def _cap(n: int, rows: np.ndarray, cols: np.ndarray, counts: np.ndarray, d_bar: int,
         distance: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Keep, per row, the d_bar entries of smallest distance (ties: lower column).

    ``counts`` are the row lengths; ``distance(sel)`` gives the distances of the entries ``sel``, asked
    only when the cap bites and only for the rows over it.
    """
    over = counts > d_bar
    capped = int(np.count_nonzero(over))
    if not capped:
        return rows, cols, 0, 0
    # Only the rows over the cap need ranking; sorting every link would dominate the epoch at large N.
    sel = np.flatnonzero(over[rows])
    order = sel[np.lexsort((cols[sel], distance(sel), rows[sel]))]
    r = rows[order]
    first = np.concatenate([[True], r[1:] != r[:-1]])
    start_of = np.maximum.accumulate(np.where(first, np.arange(r.size), 0))
    drop = order[(np.arange(r.size) - start_of) >= d_bar]
    keep = np.ones(rows.size, dtype=bool)
    keep[drop] = False
    return rows[keep], cols[keep], capped, int(drop.size)


class World:
    """The sensors' physical world for one mission.

    Parameters
    ----------
    scenario : Scenario
    d_bar : int
        The resolved degree bound (see :func:`estimate_d_bar`).
    motion_rng, detect_rng, channel_rng : numpy.random.Generator
        Independent streams, so that e.g. packet loss does not change the sensors' walk.
    target_rng : numpy.random.Generator, optional
        The targets' walk; needed only when ``target_speed`` > 0.
    """

    def __init__(self, *, scenario: Scenario, d_bar: int, motion_rng: np.random.Generator,
                 detect_rng: np.random.Generator, channel_rng: np.random.Generator,
                 target_rng: np.random.Generator | None = None) -> None:
        self.scenario = scenario
        self.d_bar = int(d_bar)
        self._motion = motion_rng
        self._detect = detect_rng
        self._channel = channel_rng
        n = scenario.n_sensors
        #: The discs that cast shadows, shape (K, 3) (none unless ``obstacles_block_radio``).
        self.discs = shadow_discs(scenario)
        self.positions = _initial_positions(scenario, motion_rng, self.discs)
        self.alive = np.ones(n, dtype=bool)
        self.epoch = 0
        self.capped_total = 0
        self.dropped_total = 0
        self.lost_total = 0
        #: Shadows: pairs in range but blocked (counted per fast step), detections a disc blocked.
        self.blocked_pairs_total = 0
        self.blocked_detections_total = 0
        self._failures = self._pick_failures()
        self.insider_ids = self._pick_insiders()
        if scenario.target_speed > 0 and target_rng is None:
            raise ValueError("target_rng: needed when target_speed > 0")
        self._target_rng = target_rng
        # _target_path[k]: where the targets are in epoch k (0: the start), drawn ahead when asked.
        self._target_path = [np.asarray(scenario.target_points, dtype=float).reshape(-1, 2)]
        #: ``target_motion: heading``: each target's heading, drawn once (uniform) from the targets' stream.
        self._target_heading = target_rng.uniform(0.0, 2.0 * np.pi, size=scenario.channels) \
            if scenario.target_speed > 0 and scenario.target_motion == "heading" else None

    def _pick_failures(self) -> np.ndarray:
        s = self.scenario
        count = int(round(s.failure_fraction * s.n_sensors))
        # Drawn from the channel stream, so f = 0 leaves every other stream untouched.
        return np.sort(self._channel.choice(s.n_sensors, size=count, replace=False)) if count else \
            np.empty(0, dtype=np.intp)

    def _pick_insiders(self) -> np.ndarray:
        k = self.scenario.insiders
        return np.sort(self._channel.choice(self.scenario.n_sensors, size=k, replace=False)) if k else \
            np.empty(0, dtype=np.intp)

    @property
    def target(self) -> np.ndarray:
        return np.asarray(self.scenario.target, dtype=float)

    def target_positions(self, epoch: int) -> np.ndarray:
        """Where the targets are in ``epoch`` (0: at the start), shape (K, 2); a read-only array.

        The walk has a stream of its own, so it may be drawn ahead of the epochs (the robot's arrival along
        a leg is judged against the epochs it will span) without changing anything else.
        """
        s = self.scenario
        path = self._target_path
        while len(path) <= epoch:
            if self._target_heading is not None:
                nxt, self._target_heading = drive_targets(
                    path[-1], self._target_heading, speed=s.target_speed, dt=s.dt, steps=s.message_lifetime,
                    width=s.area_width, height=s.area_height, obstacles=s.obstacles)
            elif s.target_speed > 0:
                nxt = walk_targets(path[-1], self._target_rng, speed=s.target_speed, dt=s.dt,
                                   steps=s.message_lifetime, width=s.area_width, height=s.area_height,
                                   obstacles=s.obstacles)
            else:
                nxt = path[-1]
            nxt.flags.writeable = False
            path.append(nxt)
        return path[epoch]

    def step_epoch(self) -> Epoch:
        """Move the sensors through one epoch and return its network and detections."""
        s = self.scenario
        self.epoch += 1
        if self._failures.size and self.epoch == s.failure_epoch:
            self.alive[self._failures] = False
        n = s.n_sensors
        all_alive = np.count_nonzero(self.alive) == n
        steps = []  # (positions, pairs in range) after each fast step
        discs = self.discs
        for _ in range(s.message_lifetime):
            moved = _walk(self.positions, self._motion, s, discs)
            # Failed sensors stop where they are and neither move nor talk.
            self.positions = moved if all_alive else np.where(self.alive[:, None], moved, self.positions)
            pairs = _close_pairs(self.positions, s.sensor_range)
            if not all_alive and pairs.size:
                pairs = pairs[self.alive[pairs[:, 0]] & self.alive[pairs[:, 1]]]
            if discs.size:
                # Before the cap (see the module docstring): a blocked pair is no candidate link.
                in_range = pairs.shape[0]
                pairs = _unblocked(pairs, self.positions, discs)
                self.blocked_pairs_total += in_range - pairs.shape[0]
            steps.append((self.positions, pairs))
        # Distances are needed only to rank the rows over the cap: the cap asks for them when it bites.
        if len(steps) == 1:
            positions, pairs = steps[0]
            rows, cols = pairs.T.ravel(), pairs[:, ::-1].T.ravel()  # both directions of every pair

            def distance(sel: np.ndarray) -> np.ndarray:
                return _distances(positions, rows[sel], cols[sel])
        else:
            # The distinct pairs of the epoch's steps, in ascending key order.
            key = np.concatenate([p[:, 0].astype(np.int64) * n + p[:, 1] for _, p in steps])
            unique = np.unique(key)
            pairs = np.column_stack([unique // n, unique % n])
            rows = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.intp)
            cols = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.intp)

            def distance(sel: np.ndarray) -> np.ndarray:
                # Closest approach per pair over the epoch's steps, in the order of ``unique``.
                dist = np.concatenate([_distances(pos, p[:, 0], p[:, 1]) for pos, p in steps])
                order = np.lexsort((dist, key))
                k, dist = key[order], dist[order]
                closest = dist[np.concatenate([[True], k[1:] != k[:-1]])]
                return np.concatenate([closest, closest])[sel]
        counts = np.bincount(rows, minlength=n)
        rows, cols, capped, dropped = _cap(n, rows, cols, counts, self.d_bar, distance)
        lost = 0
        if s.packet_loss > 0 and rows.size:
            # Each directed delivery j -> i is lost independently. The draws follow the order of the pairs
            # above (the KD-tree's), which is why the links are sorted only after this.
            keep = self._channel.random(rows.size) >= s.packet_loss
            lost = int(rows.size - np.count_nonzero(keep))
            rows, cols = rows[keep], cols[keep]
        if capped or lost:
            counts = np.bincount(rows, minlength=n)
        # One sort of the keys row * n + col orders the links by row and each row's columns ascending (the
        # links are distinct): fewer, cheaper calls than an argsort by row plus scipy's per-row sort.
        key = rows * n + cols
        key.sort()
        rows = key // n
        cols = key - rows * n
        indptr = np.zeros(n + 1, dtype=np.intp)
        np.add.accumulate(counts, out=indptr[1:])  # np.cumsum without its Python wrapper
        links = Links(indptr, cols, rows=rows, degree=counts, check=False, degree_bound=self.d_bar)  # capped
        targets = self.target_positions(self.epoch)
        detected = self._detections(targets)
        if not all_alive:
            detected &= self.alive if detected.ndim == 1 else self.alive[:, None]
        if discs.size and detected.any():
            # The draws above are the same with or without shadows; a shadow only masks their outcome.
            self.blocked_detections_total += _mask_shadowed(detected, self.positions, targets, discs)
        self.capped_total += capped
        self.dropped_total += dropped
        self.lost_total += lost
        return Epoch(index=self.epoch, positions=self.positions.copy(), detected=detected, links=links,
                     capped=capped, dropped=dropped, lost=lost, targets=targets)

    def _detections(self, targets: np.ndarray) -> np.ndarray:
        """chi of this epoch: shape (N,) for one target, (N, K) for K (one draw per sensor and target)."""
        s = self.scenario
        if targets.shape[0] == 1:
            # |positions - target| exactly as np.linalg.norm(..., axis=1) computes it, in fewer calls.
            dx = self.positions[:, 0] - float(targets[0, 0])
            dy = self.positions[:, 1] - float(targets[0, 1])
            # P_D without its clip at 0: u < P_D for u in [0, 1) is the same either way.
            return self._detect.random(s.n_sensors) < _p_d_line(np.sqrt(dx * dx + dy * dy), s.p_d_max, s.r_hs)
        dx = self.positions[:, 0, None] - targets[None, :, 0]
        dy = self.positions[:, 1, None] - targets[None, :, 1]
        u = self._detect.random((s.n_sensors, targets.shape[0]))
        return u < _p_d_line(np.sqrt(dx * dx + dy * dy), s.p_d_max, s.r_hs)


def estimate_d_bar(scenario: Scenario, rng: np.random.Generator) -> tuple[int, dict]:
    """The smallest d with Pr(d_i > d) <= ``d_bar_tail``, from simulated uncapped degrees.

    Simulates ``d_bar_epochs`` epochs of the scenario's motion and proximity rule (independent of the
    mission's own streams) and reads the degree distribution off them.

    Returns
    -------
    d_bar : int
    stats : dict
        ``mean_degree``, ``max_degree``, ``samples`` and the tail probability at d_bar.
    """
    s = scenario
    discs = shadow_discs(s)  # the degrees of the radio the sensors have: behind discs, too
    pos = _initial_positions(s, rng, discs)
    degrees = []
    for _ in range(s.d_bar_epochs):
        steps = []
        for _ in range(s.message_lifetime):
            pos = _walk(pos, rng, s, discs)
            steps.append(_unblocked(_close_pairs(pos, s.sensor_range), pos, discs))
        degrees.append(_epoch_degrees(steps, s.n_sensors))
    deg = np.concatenate(degrees)
    counts = np.bincount(deg)
    tail = 1.0 - np.cumsum(counts) / deg.size  # tail[d] = Pr(deg > d)
    d_bar = int(np.argmax(tail <= s.d_bar_tail))
    d_bar = max(d_bar, 1)
    return d_bar, {"mean_degree": float(deg.mean()), "max_degree": int(deg.max()),
                   "samples": int(deg.size), "tail_at_d_bar": float(tail[min(d_bar, tail.size - 1)])}


def _epoch_degrees(steps: list[np.ndarray], n: int) -> np.ndarray:
    """Each sensor's count of distinct neighbours over an epoch's fast steps, shape (N,) of int64.

    ``steps`` holds each step's pairs (M_k, 2), i < j, each pair once per step (as query_pairs gives them).
    """
    if len(steps) == 1:  # one step's pairs are already distinct
        ends = steps[0].ravel()
    else:
        # A pair met at several steps counts once: unique over the keys i * n + j.
        key = np.unique(np.concatenate([p[:, 0].astype(np.int64) * n + p[:, 1] for p in steps]))
        ends = np.concatenate([key // n, key % n])
    return np.bincount(ends, minlength=n).astype(np.int64, copy=False)


def _mask_shadowed(detected: np.ndarray, positions: np.ndarray, targets: np.ndarray, discs: np.ndarray) -> int:
    """Clear, in place, each detection whose segment from sensor to target crosses a disc; how many were.

    Parameters
    ----------
    detected : ndarray of bool, shape (N,) for one target or (N, K)
    positions : ndarray, shape (N, 2)
    targets : ndarray, shape (K, 2)
    discs : ndarray, shape (D, 3)
    """
    seen = detected if detected.ndim == 2 else detected[:, None]  # a view: clearing it clears ``detected``
    rows, cols = np.nonzero(seen)
    hidden = segments_blocked(positions[rows], targets[cols], discs)
    seen[rows[hidden], cols[hidden]] = False
    return int(np.count_nonzero(hidden))
