"""What an insider claims: a sensor that holds the key and lies (the threat model of the robust option).

One pure function, :func:`insider_claim`, used by the in-process swarm
(:class:`sensor_agent.swarm.InProcessSwarm`) and by a sensor node run as an insider
(:mod:`sensor_agent.node`), from what both have at hand: the epoch, the insider's own previous claim and
the beliefs its neighbours sent it this epoch (its rx). Modes (scenario key ``insider_mode``):

* ``constant``: always ``insider_belief`` (the crude liar; nu_0 is the claim too).
* ``ramp``: the careful liar. Starts at 0 and rises by at most what the plausibility rule allows, as a
  sensor that detects every epoch would: ``(1 - theta) * previous + theta``; and never above what the
  robot's corroboration accepts from the neighbourhood it hears, ``max(heard) / (rho*/2)`` (at least
  theta, so that it can start). So it passes :func:`sensor_agent.gossip.plausible_links` at every
  neighbour that accepted its previous claim, and the robot's check wherever its neighbours are heard.
* ``collude``: a pack. Every insider claims the same ramp, ``1 - (1 - theta)^k`` at epoch k (computable
  by each without talking), so that wherever two insiders share a receiver, or the robot hears two within
  R_s, each is the other's second source (what defeats :mod:`sensor_agent.trust`). It ignores the robot's
  bound: alone it is dropped, beside a fellow it is corroborated.

Every claim is capped at ``insider_belief``.
"""

from __future__ import annotations


__all__ = ["INSIDER_MODES", "TRUST_RULES", "DEFAULT_TRUST", "initial_claim", "insider_claim"]

INSIDER_MODES = ("constant", "ramp", "collude")

#: The rules the robust option can apply against them (scenario key ``trust``; :func:`sensor_agent.trust.trust_rule`).
TRUST_RULES = ("second_source", "heard", "capped")
#: The rule of a sensor and of a scenario that name none: the best measured (docs/RESULTS.md, "Can a lone claim
#: be heard, but only as a whisper?").
DEFAULT_TRUST = "capped"


def _check_mode(mode: str) -> None:
    if mode not in INSIDER_MODES:
        raise ValueError(f"insider_mode: must be one of {', '.join(INSIDER_MODES)}, got {mode!r}")


def initial_claim(mode: str, claim: float) -> float:
    """nu_0 of an insider: its claim when ``constant``, else 0 (a careful liar starts where everyone does)."""
    _check_mode(mode)
    return float(claim) if mode == "constant" else 0.0


def insider_claim(mode: str, *, epoch: int, previous: float, heard_max: float, claim: float, theta: float,
                  d_bar: int) -> float:
    """The belief an insider broadcasts after epoch ``epoch``.

    Parameters
    ----------
    mode : {"constant", "ramp", "collude"}
    epoch : int
        k >= 1, the epoch just stepped.
    previous : float
        The insider's claim of epoch k - 1.
    heard_max : float
        The highest belief its neighbours sent it this epoch (0 if none).
    claim : float
        ``insider_belief``, the most it ever claims.
    theta : float
    d_bar : int
    """
    _check_mode(mode)
    from sensor_agent.trust import corroboration_ratio  # here: the scenario's checks import INSIDER_MODES

    ratio = corroboration_ratio(theta, d_bar)  # validates theta and d_bar
    if not isinstance(epoch, int) or epoch < 1:
        raise ValueError(f"epoch: must be an integer >= 1, got {epoch!r}")
    claim = float(claim)
    if mode == "constant":
        return claim
    if mode == "collude":
        return min(claim, 1.0 - (1.0 - theta) ** epoch)
    robot_bound = max(theta, float(heard_max) / ratio)
    rate_bound = (1.0 - theta) * float(previous) + theta
    return min(claim, rate_bound, robot_bound)
