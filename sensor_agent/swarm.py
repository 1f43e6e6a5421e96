"""The whole swarm's side of the gossip in one process: N sensors as one vectorised step per epoch.

:class:`InProcessSwarm` is the vector twin of :class:`sensor_agent.agent.SensorBelief`: row i of its step is
what sensor i's ``SensorBelief`` computes from its rx, with the same rules (:func:`sensor_agent.gossip.rate_bound`,
:func:`sensor_agent.trust.near_target`, :func:`sensor_agent.insider.insider_claim`) in the same order of
floating-point operations, so the two give the same bits. It takes the epoch's network as the world builds it
(:class:`sensor_agent.gossip.Links`), never a position.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from sensor_agent.gossip import Links, check_gossip_parameters, gossip_step, plausible_links
from sensor_agent.insider import DEFAULT_TRUST, initial_claim, insider_claim
from sensor_agent.trust import NEVER_DETECTED, near_target, second_sourced_links, trust_rule

__all__ = ["InProcessSwarm"]


class InProcessSwarm:
    """All N sensors' gossip as one vectorised step per epoch (what N sensor nodes compute over ROS).

    Insiders hold the key but lie: they broadcast :func:`sensor_agent.insider.insider_claim` (mode
    ``insider_mode``), to sensors and robot alike. With ``robust``, each sensor first drops the beliefs
    its neighbourhood cannot explain (:func:`sensor_agent.trust.second_source_ok`, then
    :func:`sensor_agent.gossip.plausible_links` for the claims that are not grounded,
    :func:`sensor_agent.trust.grounded_claims`). With K targets the beliefs have shape (N, K), one
    channel per target: each rule, and each insider's claim, applies to every channel on its own, as the
    sensor node applies it to each of its K beliefs.

    Parameters
    ----------
    n_sensors : int
        N (>= 1).
    theta : float
        The generalising parameter, in (0, 1).
    d_bar : int
        Degree bound (>= 1).
    gossip : {"biased", "unbiased"}
    weighting : {"beta", "degree"}
    robust : bool
        Apply the robust option's rules (second source, rate bound) before the gossip.
    trust : {"second_source", "heard", "capped"}
        Which rule ``robust`` applies (:func:`sensor_agent.trust.trust_rule`).
    channels : int
        K, one belief channel per target (>= 1); the beliefs have shape (N,) when K = 1, else (N, K).
    insider_ids : sequence of int
        The sensors that lie, each in [0, N).
    insider_mode : {"constant", "ramp", "collude"}
    insider_belief : float
        What an insider claims (the most it claims), in [0, 1].
    """

    def __init__(self, n_sensors: int, *, theta: float, d_bar: int, gossip: str = "biased",
                 weighting: str = "beta", robust: bool = False, channels: int = 1,
                 insider_ids: Sequence[int] | np.ndarray = (), insider_mode: str = "constant",
                 insider_belief: float = 1.0, trust: str = DEFAULT_TRUST) -> None:
        self.trust_rule = trust_rule(trust)  # validates trust
        if not isinstance(n_sensors, (int, np.integer)) or n_sensors < 1:
            raise ValueError(f"n_sensors: must be an integer >= 1, got {n_sensors!r}")
        check_gossip_parameters(theta=theta, d_bar=d_bar, gossip=gossip, weighting=weighting)
        if not isinstance(channels, (int, np.integer)) or channels < 1:
            raise ValueError(f"channels: must be an integer >= 1, got {channels!r}")
        insiders = np.asarray(insider_ids)
        if insiders.size and (insiders.dtype.kind not in "iu" or insiders.ndim != 1
                              or (insiders < 0).any() or (insiders >= n_sensors).any()):
            raise ValueError(f"insider_ids: must be sensor ids in [0, {n_sensors}), got {insider_ids!r}")
        if not 0.0 <= insider_belief <= 1.0:
            raise ValueError(f"insider_belief: must be in [0, 1], got {insider_belief!r}")
        self.n_sensors = n_sensors
        self.theta = theta
        self.d_bar = d_bar
        self.gossip = gossip
        self.weighting = weighting
        self.robust = bool(robust)
        self.channels = channels
        self.insiders = insiders.astype(np.intp).reshape(-1)
        self.insider_mode = insider_mode
        self.insider_belief = insider_belief
        shape = (n_sensors,) if channels == 1 else (n_sensors, channels)
        self.belief = np.zeros(shape)
        self.belief[self.insiders] = initial_claim(insider_mode, insider_belief)  # validates insider_mode
        self._credible_max = np.zeros(shape)
        self._last_detection = np.full(shape, NEVER_DETECTED, dtype=np.int64)
        self._heard_total = np.zeros(n_sensors, dtype=np.int64)  # robust: neighbours heard so far, per sensor

    def step(self, epoch: int, detected: np.ndarray, links: Links) -> tuple[np.ndarray, int]:
        """Advance one epoch.

        Parameters
        ----------
        epoch : int
            k >= 1, the epoch being stepped.
        detected : ndarray of bool, shape (N,) or (N, K)
            chi_k, one column per channel.
        links : Links, shape (N, N)
            Row i: the neighbours sensor i heard this epoch (after the d_bar cap and the channel's losses).

        Returns
        -------
        belief : ndarray, shape (N,) or (N, K)
            The beliefs after the epoch (also kept as ``self.belief``).
        rejected : int
            Claims dropped by the robust rules (0 without ``robust``).
        """
        detected = np.asarray(detected)
        if detected.shape != self.belief.shape:
            raise ValueError(f"detected: expected shape {self.belief.shape}, got {detected.shape}")
        if self.belief.ndim == 2 and self.robust:
            return self._step_channels(epoch, detected, links)
        # The world's Links, not a scipy matrix: building one per epoch cost as much as the gossip.
        kept, rejected = links, 0
        if self.robust:
            kept, self._credible_max, rejected = self._robust_links(
                self.belief, self._credible_max, self._near_target(epoch, detected, links), links)
        belief = gossip_step(self.belief, detected, kept, theta=self.theta, d_bar=self.d_bar, gossip=self.gossip,
                             weighting=self.weighting)
        belief[self.insiders] = self._claims(epoch, links)  # an insider hears every claim, dropped or not
        self.belief = belief
        return belief, rejected

    def _step_channels(self, epoch: int, detected: np.ndarray, links: Links) -> tuple[np.ndarray, int]:
        """``robust`` with K channels: each channel drops its own unexplained links, then gossips alone."""
        near = self._near_target(epoch, detected, links)
        columns, rejected = [], 0
        for k in range(self.belief.shape[1]):
            kept, self._credible_max[:, k], dropped = self._robust_links(self.belief[:, k], self._credible_max[:, k],
                                                                         near[:, k], links)
            rejected += dropped
            columns.append(gossip_step(self.belief[:, k], detected[:, k], kept, theta=self.theta, d_bar=self.d_bar,
                                       gossip=self.gossip, weighting=self.weighting))
        belief = np.column_stack(columns)
        belief[self.insiders] = self._claims(epoch, links)
        self.belief = belief
        return belief, rejected

    def _near_target(self, epoch: int, detected: np.ndarray, links: Links) -> np.ndarray:
        """Sensors exempt from the second-source rule, shape (N,) or (N, K)
        (:func:`sensor_agent.trust.near_target`), after recording this epoch's detections and hearing."""
        self._last_detection[detected] = epoch
        self._heard_total += links.degree
        return near_target(epoch, self._last_detection, self._heard_total, self.trust_rule)

    def _robust_links(self, belief: np.ndarray, credible_max: np.ndarray, near: np.ndarray, links: Links
                      ) -> tuple[Links, np.ndarray, int]:
        """One channel's links that pass both rules, the next credible_max, and how many were dropped.

        Second source first, over every claim heard: a claim the rate bound drops still corroborates. Grounded
        claims are free of the rate bound.
        """
        links, grounded, rejected = second_sourced_links(belief, links, near, theta=self.theta, d_bar=self.d_bar,
                                                         lone_cap=self.trust_rule.lone_cap)
        links, credible_max, implausible = plausible_links(belief, links, credible_max, theta=self.theta,
                                                           free=grounded)
        return links, credible_max, rejected + implausible

    def _claims(self, epoch: int, links: Links) -> np.ndarray:
        """What the insiders broadcast after epoch ``epoch``, shape (I,) or (I, K).

        Per channel, from the insider's previous claim on it and what it heard on it (its row of the epoch's
        links), as the sensor node computes each of its K claims.
        """
        belief = self.belief.reshape(self.belief.shape[0], -1)  # (N, K), K = 1 for one target
        claims = np.zeros((len(self.insiders), belief.shape[1]))
        for n, i in enumerate(self.insiders):
            heard = belief[links.indices[links.indptr[i]:links.indptr[i + 1]]]
            for k in range(belief.shape[1]):
                claims[n, k] = insider_claim(self.insider_mode, epoch=int(epoch), previous=float(belief[i, k]),
                                             heard_max=float(heard[:, k].max()) if heard.shape[0] else 0.0,
                                             claim=self.insider_belief, theta=self.theta, d_bar=int(self.d_bar))
        return claims.reshape((len(self.insiders),) + self.belief.shape[1:])
