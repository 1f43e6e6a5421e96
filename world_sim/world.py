"""The physical world of the sensors: random-walk motion, target detection, the proximity network.

Epoch k (the slow time scale tau) spans ``message_lifetime`` steps of the fast scale. During it every live
sensor takes ``message_lifetime`` random-walk steps; two sensors are neighbours in epoch k if they were
within ``sensor_range`` of each other after any of those steps (Definition 2.2.1). At the end of the epoch
each sensor detects the target with probability P_D(distance), P_D decaying linearly from ``p_d_max`` at
the target to 0, with P_D(r_hs) = 0.5.

The d_bar cap: a sensor keeps at most d_bar neighbours per epoch, the d_bar it came closest to during the
epoch (ties broken by lower id) — a radio keeps the strongest links. How often the cap bites is counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from world_sim.scenario import Scenario

__all__ = ["World", "Epoch", "detection_probability", "estimate_d_bar", "random_walk_step"]


def detection_probability(distance: np.ndarray, *, p_d_max: float, r_hs: float) -> np.ndarray:
    """P_D at ``distance`` from the target: linear from p_d_max at 0, 0.5 at r_hs, 0 beyond.

    Parameters
    ----------
    distance : ndarray, shape (N,)
    """
    zero = r_hs * p_d_max / (p_d_max - 0.5)
    return np.clip(p_d_max * (1.0 - np.asarray(distance, dtype=float) / zero), 0.0, None)


def random_walk_step(positions: np.ndarray, rng: np.random.Generator, *, speed: float, dt: float,
                     width: float, height: float) -> np.ndarray:
    """One step of the constant-speed 2-D random walk, reflecting at the border.

    Each sensor draws a uniform heading and moves ``speed * dt`` along it.
    """
    heading = rng.uniform(0.0, 2.0 * np.pi, size=positions.shape[0])
    moved = positions + speed * dt * np.column_stack([np.cos(heading), np.sin(heading)])
    for axis, size in ((0, width), (1, height)):
        # Mirror at both walls; one fold suffices because a step is shorter than the area.
        col = moved[:, axis]
        col = np.where(col < 0.0, -col, col)
        col = np.where(col > size, 2.0 * size - col, col)
        moved[:, axis] = np.clip(col, 0.0, size)
    return moved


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
    adjacency : csr_matrix, shape (N, N)
        Row i: the neighbours i uses this epoch, after the d_bar cap and the channel's losses.
    capped : int
        Sensors that had more than d_bar candidate neighbours this epoch.
    dropped : int
        Neighbour links removed by the cap.
    lost : int
        Deliveries lost by the channel (packet loss).
    """

    index: int
    positions: np.ndarray
    detected: np.ndarray
    adjacency: sp.csr_matrix
    capped: int
    dropped: int
    lost: int

    def neighbour_lists(self) -> list[list[int]]:
        """Row i of the adjacency as a list of ints (for the trace)."""
        a = self.adjacency
        return [a.indices[a.indptr[i]:a.indptr[i + 1]].tolist() for i in range(a.shape[0])]


def _close_pairs(positions: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Unordered pairs (i < j) within ``radius`` and their distances."""
    pairs = cKDTree(positions).query_pairs(radius, output_type="ndarray")
    if pairs.size == 0:
        return np.empty((0, 2), dtype=np.intp), np.empty(0)
    d = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
    return pairs, d


def _cap(n: int, rows: np.ndarray, cols: np.ndarray, dist: np.ndarray, d_bar: int
         ) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Keep, per row, the d_bar entries of smallest distance (ties: lower column)."""
    counts = np.bincount(rows, minlength=n)
    over = counts > d_bar
    capped = int(np.count_nonzero(over))
    if not capped:
        return rows, cols, 0, 0
    # Only the rows over the cap need ranking; sorting every link would dominate the epoch at large N.
    sel = np.flatnonzero(over[rows])
    order = sel[np.lexsort((cols[sel], dist[sel], rows[sel]))]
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
    """

    def __init__(self, *, scenario: Scenario, d_bar: int, motion_rng: np.random.Generator,
                 detect_rng: np.random.Generator, channel_rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.d_bar = int(d_bar)
        self._motion = motion_rng
        self._detect = detect_rng
        self._channel = channel_rng
        n = scenario.n_sensors
        self.positions = motion_rng.uniform((0.0, 0.0), (scenario.area_width, scenario.area_height),
                                            size=(n, 2))
        self.alive = np.ones(n, dtype=bool)
        self.epoch = 0
        self.capped_total = 0
        self.dropped_total = 0
        self.lost_total = 0
        self._failures = self._pick_failures()
        self.insider_ids = self._pick_insiders()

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

    def step_epoch(self) -> Epoch:
        """Move the sensors through one epoch and return its network and detections."""
        s = self.scenario
        self.epoch += 1
        if self._failures.size and self.epoch == s.failure_epoch:
            self.alive[self._failures] = False
        n = s.n_sensors
        pair_parts, dist_parts = [], []
        for _ in range(s.message_lifetime):
            moved = random_walk_step(self.positions, self._motion, speed=s.sensor_speed, dt=s.dt,
                                     width=s.area_width, height=s.area_height)
            # Failed sensors stop where they are and neither move nor talk.
            self.positions = np.where(self.alive[:, None], moved, self.positions)
            pairs, d = _close_pairs(self.positions, s.sensor_range)
            pair_parts.append(pairs)
            dist_parts.append(d)
        pairs = np.concatenate(pair_parts) if len(pair_parts) > 1 else pair_parts[0]
        dist = np.concatenate(dist_parts) if len(dist_parts) > 1 else dist_parts[0]
        if pairs.size and not self.alive.all():
            live = self.alive[pairs[:, 0]] & self.alive[pairs[:, 1]]
            pairs, dist = pairs[live], dist[live]
        if pairs.size and len(pair_parts) > 1:
            # Closest approach per pair over the epoch's steps.
            key = pairs[:, 0].astype(np.int64) * n + pairs[:, 1]
            order = np.lexsort((dist, key))
            key, dist = key[order], dist[order]
            first = np.concatenate([[True], key[1:] != key[:-1]])
            key, dist = key[first], dist[first]
            pairs = np.column_stack([key // n, key % n])
        rows = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.intp)
        cols = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.intp)
        dd = np.concatenate([dist, dist])
        rows, cols, capped, dropped = _cap(n, rows, cols, dd, self.d_bar)
        lost = 0
        if s.packet_loss > 0 and rows.size:
            # Each directed delivery j -> i is lost independently.
            keep = self._channel.random(rows.size) >= s.packet_loss
            lost = int(rows.size - np.count_nonzero(keep))
            rows, cols = rows[keep], cols[keep]
        # Group by row with a stable integer sort, then let scipy sort each row's columns in C:
        # several times cheaper than a two-key lexsort at N = 10^4 and beyond.
        order = np.argsort(rows, kind="stable")
        indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))])
        adjacency = sp.csr_matrix((np.ones(rows.size, dtype=np.int8), cols[order], indptr), shape=(n, n))
        adjacency.sort_indices()
        distance = np.linalg.norm(self.positions - self.target, axis=1)
        p = detection_probability(distance, p_d_max=s.p_d_max, r_hs=s.r_hs)
        detected = (self._detect.random(n) < p) & self.alive
        self.capped_total += capped
        self.dropped_total += dropped
        self.lost_total += lost
        return Epoch(index=self.epoch, positions=self.positions.copy(), detected=detected,
                     adjacency=adjacency, capped=capped, dropped=dropped, lost=lost)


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
    pos = rng.uniform((0.0, 0.0), (s.area_width, s.area_height), size=(s.n_sensors, 2))
    degrees = []
    for _ in range(s.d_bar_epochs):
        adj = set()
        for _ in range(s.message_lifetime):
            pos = random_walk_step(pos, rng, speed=s.sensor_speed, dt=s.dt, width=s.area_width,
                                   height=s.area_height)
            pairs, _ = _close_pairs(pos, s.sensor_range)
            adj.update(map(tuple, pairs.tolist()))
        deg = np.zeros(s.n_sensors, dtype=np.int64)
        if adj:
            arr = np.asarray(sorted(adj))
            np.add.at(deg, arr[:, 0], 1)
            np.add.at(deg, arr[:, 1], 1)
        degrees.append(deg)
    deg = np.concatenate(degrees)
    counts = np.bincount(deg)
    tail = 1.0 - np.cumsum(counts) / deg.size  # tail[d] = Pr(deg > d)
    d_bar = int(np.argmax(tail <= s.d_bar_tail))
    d_bar = max(d_bar, 1)
    return d_bar, {"mean_degree": float(deg.mean()), "max_degree": int(deg.max()),
                   "samples": int(deg.size), "tail_at_d_bar": float(tail[min(d_bar, tail.size - 1)])}
