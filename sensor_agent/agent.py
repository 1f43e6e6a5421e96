"""One sensor's side of the gossip: what a sensor node runs from only what it received.

A sensor knows its id, whether it detected the target this epoch, and the beliefs its neighbours sent it
(their beliefs of the previous epoch). It never knows its position. :meth:`SensorBelief.step` is exactly
one row of :func:`sensor_agent.gossip.gossip_step`, with the same order of floating-point operations, so
N of these objects reproduce the vectorised update bit for bit; with ``robust`` they reproduce its vector twin,
:class:`sensor_agent.swarm.InProcessSwarm`, through the same rules (:func:`sensor_agent.gossip.rate_bound`,
:func:`sensor_agent.trust.near_target`).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from sensor_agent.gossip import beta_of, check_gossip_parameters, rate_bound
from sensor_agent.trust import NEVER_DETECTED, grounded_claims, near_target, second_source_ok, trust_rule
from sensor_agent.insider import DEFAULT_TRUST

__all__ = ["SensorBelief", "channel_count"]


def channel_count(targets: Sequence[Any] | None) -> int:
    """K, the number of belief channels a sensor keeps: one per target, one when no list of targets is given.

    Parameters
    ----------
    targets : sequence or None
        The scenario's ``targets`` (empty or None: the one ``target``).

    Returns
    -------
    int
    """
    return len(targets) if targets else 1


class SensorBelief:
    """The belief nu_i of one sensor, updated once per epoch.

    Parameters
    ----------
    sensor_id : int
        This sensor's id (>= 0).
    theta : float
        The generalising parameter, in (0, 1).
    d_bar : int
        Degree bound; at most ``d_bar`` neighbours are used per epoch.
    gossip : {"biased", "unbiased"}
    weighting : {"beta", "degree"}
    robust : bool
        Ignore neighbours' beliefs that this sensor's neighbourhood cannot explain (see
        :func:`sensor_agent.trust.second_source_ok`, then :func:`sensor_agent.gossip.plausible_links` for the
        claims that are not grounded, :func:`sensor_agent.trust.grounded_claims`);
        counted in ``rejected_implausible``.
    trust : {"second_source", "heard", "capped"}
        Which rule ``robust`` applies (:func:`sensor_agent.trust.trust_rule`).
    """

    def __init__(self, sensor_id: int, *, theta: float, d_bar: int, gossip: str = "biased",
                 weighting: str = "beta", robust: bool = False, trust: str = DEFAULT_TRUST) -> None:
        self.trust_rule = trust_rule(trust)  # validates trust
        if not isinstance(sensor_id, int) or sensor_id < 0:
            raise ValueError(f"sensor_id: must be an integer >= 0, got {sensor_id!r}")
        check_gossip_parameters(theta=theta, d_bar=d_bar, gossip=gossip, weighting=weighting)
        self.sensor_id = sensor_id
        self.theta = theta
        self.d_bar = int(d_bar)  # a numpy integer is taken as the int it is
        self.gossip = gossip
        self.weighting = weighting
        self.belief = 0.0  # nu_0 = 0
        self.epoch = 0
        self.robust = bool(robust)
        self.dropped_over_cap = 0  # neighbours ignored because more than d_bar were heard
        self.credible_max = 0.0  # robust option: highest credible belief of the previous epoch
        self.last_detection = NEVER_DETECTED  # robust option: the last epoch this sensor detected (never yet)
        self.heard_total = 0  # robust option: neighbours heard (after the cap) over every epoch so far
        self.rejected_implausible = 0

    def step(self, detected: bool, received: Mapping[int, float]) -> float:
        """Advance one epoch and return the new belief.

        Parameters
        ----------
        detected : bool
            chi_i of this epoch.
        received : mapping of int to float
            Sender id -> that neighbour's belief of the previous epoch. The radio normally delivers at
            most ``d_bar`` of them; should more arrive, the ``d_bar`` lowest sender ids are kept.
        """
        for sender, value in received.items():
            if not (isinstance(value, float) or isinstance(value, int)) or not math.isfinite(value) \
                    or not 0.0 <= value <= 1.0:
                raise ValueError(f"received: belief of sender {sender} must be in [0, 1], got {value!r}")
        senders = sorted(s for s in received if s != self.sensor_id)
        if len(senders) > self.d_bar:
            self.dropped_over_cap += len(senders) - self.d_bar
            senders = senders[: self.d_bar]
        own = self.belief
        if self.robust:
            senders, grounded, received = self._second_sourced(senders, received, own, detected)
            bound = rate_bound(self.credible_max, self.theta)
            plausible = [s for s in senders if s in grounded or received[s] <= bound]
            self.rejected_implausible += len(senders) - len(plausible)
            senders = plausible
            self.credible_max = max([own] + [float(received[s]) for s in senders])
        if self.gossip == "biased":
            used = [s for s in senders if received[s] > own]
        else:
            used = senders
        weight = beta_of(self.d_bar) if self.weighting == "beta" else (1.0 / len(senders) if senders else 0.0)
        contrib = 0.0
        wsum = 0.0
        for s in used:
            contrib += weight * float(received[s])
            wsum += weight
        chi = 1.0 if detected else 0.0
        self.belief = (1.0 - self.theta) * ((1.0 - wsum) * own + contrib) + self.theta * chi
        self.epoch += 1
        return self.belief

    def _second_sourced(self, senders: list[int], received: Mapping[int, float], own: float,
                        detected: bool) -> tuple[list[int], set[int], Mapping[int, float]]:
        """The senders that pass :func:`sensor_agent.trust.second_source_ok` (this sensor as a one-row network;
        exempt when it detected lately or is a sparse listener, :func:`sensor_agent.trust.sparse_listener`),
        those of them that are grounded (:func:`sensor_agent.trust.grounded_claims`: free of the rate bound),
        and what is taken from each sender: as received, or, under a rule with a ``lone_cap``, every sender
        kept and a claim that does not pass capped, as :func:`sensor_agent.trust.second_sourced_links` does."""
        epoch = self.epoch + 1
        if detected:
            self.last_detection = epoch
        self.heard_total += len(senders)
        near = bool(near_target(epoch, self.last_detection, self.heard_total, self.trust_rule))
        heard = np.array([float(received[s]) for s in senders])
        rows = np.zeros(len(senders), dtype=np.intp)
        ok = second_source_ok(heard, rows, np.array([own]), np.array([near]), theta=self.theta, d_bar=self.d_bar)
        grounded = grounded_claims(heard, rows, np.array([own]), theta=self.theta, d_bar=self.d_bar)
        self.rejected_implausible += len(senders) - int(np.count_nonzero(ok))
        grounded_senders = {s for s, g in zip(senders, ok & grounded) if g}
        cap = self.trust_rule.lone_cap
        if cap > 0.0:
            taken = {s: (received[s] if keep else min(float(received[s]), cap)) for s, keep in zip(senders, ok)}
            return senders, grounded_senders, taken
        return [s for s, keep in zip(senders, ok) if keep], grounded_senders, received
