"""Fig. 2's analysis: the sensor network of one epoch, frozen; its best-neighbour hop sequences and the
fixed point of Algorithm 1 on it (Propositions 4.1.1-4.1.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from sensor_agent.gossip import closed_form, gossip_step, interaction_matrix
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission

__all__ = ["FrozenNetwork", "best_neighbour_hops", "frozen_network", "local_maxima"]


@dataclass(frozen=True)
class FrozenNetwork:
    """One epoch of the sensor network, frozen (Fig. 2).

    Attributes
    ----------
    positions : ndarray, shape (N, 2)
    belief : ndarray, shape (N,)
        ν after the epoch's gossip step.
    detected : ndarray of bool, shape (N,)
        χ of the epoch.
    epoch : int
    first_detection : int
        The first epoch in which any sensor detected the target.
    hops : list of ndarray of int
        Best-neighbour sequences from the sensor nearest each corner (lower left, lower right, upper
        right, upper left).
    steady_belief : ndarray, shape (N,)
        The fixed point of Algorithm 1 on this one network (positions, links and χ held fixed), reached
        from ``belief``: the setting of Propositions 4.1.1-4.1.2.
    steady_iterations : int
        Policy-iteration rounds it took (see ``_steady_state``).
    steady_hops : list of ndarray of int
        Best-neighbour sequences over ``steady_belief``, from the same corner sensors.
    """

    positions: np.ndarray
    belief: np.ndarray
    detected: np.ndarray
    epoch: int
    first_detection: int
    hops: list
    steady_belief: np.ndarray
    steady_iterations: int
    steady_hops: list


def best_neighbour_hops(positions: np.ndarray, belief: np.ndarray, start: int, *, radius: float,
                        rtol: float = 1e-9) -> np.ndarray:
    """The sequence of sensors that the best-neighbour rule visits from ``start``.

    From the current sensor, move to its neighbour (within ``radius``) of maximum belief while that belief
    is higher than the current one by more than ``rtol`` relatively (Proposition 4.1.2: the sequence is
    monotone in ν). The tolerance keeps rounding noise between sensors of equal belief (which the fixed
    point of Algorithm 1 has) from counting as an increase.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
    belief : ndarray, shape (N,)
    start : int
        Index of the first sensor.
    radius : float
        Neighbourhood radius (the sensor range R_s).
    rtol : float
        >= 0.

    Returns
    -------
    ndarray of int, shape (H,)
        The visited sensors, ``start`` first; beliefs strictly increase along it.
    """
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"positions: expected shape (N, 2), got {pos.shape}")
    b = np.asarray(belief, dtype=float)
    if b.shape != (pos.shape[0],):
        raise ValueError(f"belief: expected shape ({pos.shape[0]},), got {b.shape}")
    if not 0 <= int(start) < pos.shape[0]:
        raise ValueError(f"start: expected an index in [0, {pos.shape[0]}), got {start!r}")
    if not radius > 0:
        raise ValueError(f"radius: must be > 0, got {radius!r}")
    if not rtol >= 0:
        raise ValueError(f"rtol: must be >= 0, got {rtol!r}")
    tree = cKDTree(pos)
    seq = [int(start)]
    # Strictly increasing beliefs cannot revisit a sensor, so the walk ends after at most N hops.
    while True:
        here = seq[-1]
        nbrs = np.asarray([j for j in tree.query_ball_point(pos[here], radius) if j != here], dtype=int)
        if nbrs.size == 0:
            break
        best = nbrs[np.argmax(b[nbrs])]  # ties: the first in query order, which is deterministic
        if not b[best] > b[here] * (1.0 + rtol):
            break
        seq.append(int(best))
    return np.asarray(seq, dtype=int)


def frozen_network(scenario: Scenario, *, epochs_after: int) -> FrozenNetwork:
    """Run the world and the gossip until ``epochs_after`` epochs after the first detection, then freeze.

    The network is frozen at the first epoch at least ``epochs_after`` after the first detection in which
    some sensor detects the target, so the figure has a detecting sensor to lead to.

    Parameters
    ----------
    scenario : Scenario
        Its seed fixes the world (the same streams as :func:`world_sim.mission.runner.run_mission`).
    epochs_after : int
        >= 0.
    """
    if epochs_after < 0:
        raise ValueError(f"epochs_after: must be >= 0, got {epochs_after!r}")
    setup = setup_mission(scenario)
    s, world = setup.scenario, setup.world
    belief = np.zeros(s.n_sensors)
    first = None
    while world.epoch < s.max_epochs:
        e = world.step_epoch()
        belief = gossip_step(belief, e.detected, e.links, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip,
                             weighting=s.weighting)
        if first is None and e.detected.any():
            first = e.index
        if first is not None and e.index - first >= epochs_after and e.detected.any():
            corners = np.array([[0.0, 0.0], [s.area_width, 0.0], [s.area_width, s.area_height],
                                [0.0, s.area_height]])
            _, starts = cKDTree(e.positions).query(corners)
            steady, iterations = _steady_state(belief, e, s)

            def hops_over(b: np.ndarray) -> list:
                return [best_neighbour_hops(e.positions, b, int(i), radius=s.sensor_range) for i in starts]

            return FrozenNetwork(positions=e.positions, belief=belief.copy(), detected=e.detected.copy(),
                                 epoch=e.index, first_detection=first, hops=hops_over(belief),
                                 steady_belief=steady, steady_iterations=iterations,
                                 steady_hops=hops_over(steady))
    raise RuntimeError(f"frozen_network: no detection {epochs_after} epochs after the first within "
                       f"max_epochs={s.max_epochs}")


def _steady_state(belief: np.ndarray, epoch, s: Scenario, *, max_rounds: int = 200) -> tuple[np.ndarray, int]:
    """The fixed point of one epoch's gossip (same links, same χ), found by policy iteration.

    Under biased gossip Π depends on ν only through which neighbours are higher. Given Π, its fixed point
    is Eq. 2 exactly (``closed_form``); when Π of that fixed point gives it back, it is the fixed point of
    Algorithm 1 on this network. Iterating the update instead would leave the beliefs of cut-off sensors
    decaying like (1 - θ)^k, positive for tens of thousands of steps, where the fixed point has 0.

    Returns
    -------
    belief : ndarray, shape (N,)
    rounds : int
        Policy-iteration rounds (each one closed-form solve), until the beliefs change by less than 1e-12
        of the largest.
    """
    kw = dict(d_bar=s.d_bar, gossip=s.gossip, weighting=s.weighting)
    chi = epoch.detected.astype(float)
    b = np.asarray(belief, dtype=float)
    for k in range(1, max_rounds + 1):
        nb = np.clip(closed_form(interaction_matrix(b, epoch.adjacency, **kw), chi, s.theta), 0.0, 1.0)
        # Links between sensors of equal belief may flip with rounding from round to round; they carry
        # no weight difference at the fixed point, so convergence is judged on the beliefs.
        if float(np.max(np.abs(nb - b))) <= 1e-12 * max(float(nb.max()), 1e-300):
            return nb, k
        b = nb
    raise RuntimeError(f"frozen_network: policy iteration on the frozen network did not settle in "
                       f"{max_rounds} rounds (theta={s.theta})")


def local_maxima(positions: np.ndarray, belief: np.ndarray, radius: float) -> list[int]:
    """Sensors with ν > 0 and no neighbour within ``radius`` of higher belief (where hops stop)."""
    tree = cKDTree(positions)
    out = []
    for i, nbrs in enumerate(tree.query_ball_point(positions, radius)):
        others = [j for j in nbrs if j != i]
        if belief[i] > 0 and (not others or belief[others].max() <= belief[i] * (1.0 + 1e-9)):
            out.append(i)
    return out
