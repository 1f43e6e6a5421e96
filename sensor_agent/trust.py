"""The robust option's second rule: a high claim needs a second source (sensors) or a neighbour (robot).

:func:`sensor_agent.gossip.plausible_links` bounds how fast a claim may rise, and an insider that rises no
faster (``insider_mode=ramp``: what a real detector would do) passes it every epoch. What a lone insider
cannot fake is a *second* sensor that believes it: under biased gossip a neighbour of a sensor of belief
nu settles near rho* nu, so a belief that stands above everything else its receiver hears is explained
only by that sender's own detections. The rule here:

* a sensor that has not itself detected the target within the last :data:`DETECTION_MEMORY` epochs (this
  one included) drops a neighbour's claim above ``max(own belief, the highest claim of any *other*
  neighbour) / rho*`` (under ``capped``, the default, hears it as at most :data:`LONE_CLAIM_CAP` instead). A
  sensor that did detect lately is near the target, where high claims are what it should hear, and keeps only
  the rate bound;
* under ``second_source`` and ``heard``, a sensor that hears fewer than :data:`SPARSE_HEARING` neighbours per
  epoch on average (since it started) is a sparse listener (:func:`sparse_listener`) and is exempt too: where a
  sensor seldom hears two at once, an honest detector seldom has a second source, and the rule would stop the field at the detector (docs/RESULTS.md,
  "Does trust stop insiders?": N = 60 succeeded 3 % with it). The rate bound still holds there;
* :func:`sensor_agent.gossip.plausible_links`' rate bound holds only for the claims that are not *grounded*
  (:func:`grounded_claims`): a claim is grounded when its second source is the receiver's own belief, or a
  claim that a third value (or the receiver's own belief) explains in turn. What stays under the rate bound is
  the liars' failure mode: two claims that stand together above everything else their receiver hears vouch
  for each other, and a pair of constant liars would otherwise do so at 1.0. Everywhere else, where an honest
  gradient is heard, the rate bound held honest beliefs back (it cost the honest mission as much path ratio as
  the whole rule, docs/RESULTS.md, "Does trust stop insiders?");
* the robot clips each heard belief to ``(the highest belief of another heard sensor within R_s) / (rho*/2)``
  (:func:`clipped_beliefs`), so a spike is flattened to what its neighbourhood explains, not removed. A heard
  sensor with no other heard sensor within R_s has no neighbourhood to be judged by and is kept as heard.

**Three rules** (scenario key ``trust``, :func:`trust_rule`) differ in who is a sparse listener and in what
becomes of a claim with no second source:

* ``capped`` (the default): no sensor is a sparse listener, and a claim with no second source is not dropped
  but heard as at most :data:`LONE_CLAIM_CAP` (a *whisper*; :func:`second_sourced_links`). A lone detector then
  raises a faint field around itself at once, and where nothing louder is heard the robot follows it (biased
  gossip and the surface's maximum care about where beliefs are highest, not how high); wherever a second
  believer explains a claim, that field outweighs every whisper. A liar's whisper is an honest lone
  detector's: the robot may walk towards it until a field that is explained is heard;
* ``second_source``: a sensor that heard fewer than :data:`SPARSE_HEARING` (1.75) neighbours per
  epoch since it started; a claim with no second source is dropped;
* ``heard``: strictness follows what a sensor can know of its own neighbourhood. A sensor is a sparse listener
  when it heard fewer than :data:`HEARD_SPARSE_HEARING` (3) per epoch, its mean counting a prior of
  :data:`HEARD_PRIOR_EPOCHS` (50) epochs at :data:`HEARD_PRIOR_HEARING` (4, what a sensor of the paper's N = 150
  hears): every sensor starts strict and stops demanding a second believer only once it has heard few for long
  enough to outweigh the prior (one neighbour per epoch: after 25 epochs; 2.5 per epoch: after 100; 4: never).
  Where a swarm is sparse everywhere, nearly every sensor becomes exempt; in a dense one a sensor that hears
  few for a while stays strict.

*Assumptions* (every rule): an honest high belief is heard with a second believer holding at least rho* of it,
or by a sensor that detected within :data:`DETECTION_MEMORY` epochs, or by a sparse listener; insiders are few
and random sensors (they do not choose where to be); a sensor's count of what it hears is its own and cannot be
inflated by others (a liar can only add itself). ``heard`` assumes too that a sensor's long-run hearing says how
dense the swarm around it is (the sensors random-walk, so each one's mean tends to the swarm's).

``capped`` assumes too that an honest field a second believer explains rises above the cap, where the robot
hears it (it does wherever two detectors meet: their beliefs rise by theta a detection), and its whispers mean
that insiders can delay the robot where they could not before: it may walk to a whisper first.

*What it cannot stop*: a sparse listener keeps only the rate bound, which a ramping liar passes, so where the
swarm is sparse a careful insider is relayed like a detector (under ``heard`` in more of a sparse swarm than
under ``second_source``: the price of its success there); two liars heard by one receiver are each other's
second source, three are grounded by each other and free of the rate bound there; a liar whose claim a higher
honest belief explains is taken as the field; a liar near the target raises receivers that are exempt anyway;
one that claims less than the truth is not addressed; under ``capped``, a liar's whisper draws the robot as a
lone detector's does, until an explained field is heard. No rule tells an honest sensor from a liar: they bound
what one sender, alone, can make others believe.

The factor 1/rho* is the one at which a neighbour cannot be raised beyond what it already hears: a sensor
of belief nu that keeps hearing nu/rho* stays at nu. Everything here is computed from what the rule's holder
receives: a sensor from its rx (sender ids and beliefs) and detect messages, the robot from its neighbours
message (body-frame offsets and beliefs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensor_agent.gossip import PLAUSIBILITY_SLACK, Links, check_gossip_parameters
from sensor_agent.insider import TRUST_RULES

__all__ = ["DETECTION_MEMORY", "SPARSE_HEARING", "LONE_CLAIM_CAP", "NEVER_DETECTED", "TRUST_RULES", "TrustRule",
           "trust_rule", "sparse_listener", "near_target", "rho_star", "corroboration_ratio", "second_source_ok",
           "grounded_claims", "second_sourced_links", "clipped_beliefs"]

#: Epochs after its own detection during which a sensor counts as near the target (exempt from the rule).
DETECTION_MEMORY = 10

#: Mean neighbours heard per epoch below which a sensor is a sparse listener (exempt from the second-source rule).
#: Over their first 100 epochs between 1 and 5 % of the sensors of the paper's N = 150 hear fewer than 1.5 on
#: average, 5 % fewer than 2.0; at N = 60 just under half fewer than 1.5, about two thirds fewer than 2.0. A trade-off
#: between sparse swarms and careful insiders: 1.5 saved fewer sparse missions, 2.0 more, but let a ramping
#: insider lure the robot in a two-target mission that 1.75 and 1.5 complete (docs/RESULTS.md, "Does trust stop insiders?").
SPARSE_HEARING = 1.75

#: The ``heard`` rule's sparse-listener bound and its prior: fewer than 3 a epoch, against 50 epochs at 4 (see the
#: module docstring; the trade-off it makes is in docs/RESULTS.md, "Can trust follow what a sensor can know?").
HEARD_SPARSE_HEARING = 3.0
HEARD_PRIOR_EPOCHS = 50
HEARD_PRIOR_HEARING = 4

#: The ``capped`` rule's cap: the most a claim with no second source counts for at a receiver that is not
#: exempt (see the module docstring; the trade-off it makes is in docs/RESULTS.md, "Can a lone claim be
#: heard, but only as a whisper?").
LONE_CLAIM_CAP = 3e-4

#: The last detection of a sensor that never detected: older than any memory.
NEVER_DETECTED = -(2 ** 31)


@dataclass(frozen=True)
class TrustRule:
    """The constants of one ``trust`` rule: how long a detection exempts, and who is a sparse listener.

    Attributes
    ----------
    name : str
    detection_memory : int
        Epochs after its own detection during which a sensor is exempt from the second-source rule.
    sparse_hearing : float
        Mean neighbours heard per epoch below which a sensor is a sparse listener.
    prior_epochs, prior_hearing : int
        The mean counts ``prior_epochs`` epochs before the start at which the sensor is taken to have heard
        ``prior_hearing`` neighbours each (0, 0: no prior): a sensor is not a sparse listener until it has heard
        few for long enough to outweigh them.
    lone_cap : float
        What a claim with no second source counts for: 0, it is dropped; else it is heard as
        ``min(claim, lone_cap)``.
    """

    name: str
    detection_memory: int
    sparse_hearing: float
    prior_epochs: int = 0
    prior_hearing: int = 0
    lone_cap: float = 0.0


def trust_rule(name: str) -> TrustRule:
    """The rule called ``name`` (one of :data:`TRUST_RULES`), its constants read now.

    ``second_source`` reads :data:`DETECTION_MEMORY` and :data:`SPARSE_HEARING` at each call, ``capped``
    :data:`DETECTION_MEMORY` and :data:`LONE_CLAIM_CAP`.
    """
    if name == "second_source":
        return TrustRule(name, DETECTION_MEMORY, SPARSE_HEARING)
    if name == "heard":
        return TrustRule(name, DETECTION_MEMORY, HEARD_SPARSE_HEARING, HEARD_PRIOR_EPOCHS, HEARD_PRIOR_HEARING)
    if name == "capped":
        # No sparse listeners: where nothing else is heard, the capped claim alone still orients the field.
        return TrustRule(name, DETECTION_MEMORY, 0.0, lone_cap=LONE_CLAIM_CAP)
    raise ValueError(f"trust: must be one of {', '.join(TRUST_RULES)}, got {name!r}")


def rho_star(theta: float, d_bar: int) -> float:
    """rho* = (1 - theta) beta / (theta + beta - theta beta), beta = 1/(d_bar + 1).

    The steady belief of a sensor that keeps hearing a neighbour of belief nu is rho* nu (biased gossip).
    """
    check_gossip_parameters(theta=theta, d_bar=d_bar)
    beta = 1.0 / (d_bar + 1)
    return (1.0 - theta) * beta / (theta + beta - theta * beta)


def corroboration_ratio(theta: float, d_bar: int) -> float:
    """rho*/2: the share of a heard belief that a neighbour must hold to corroborate it (the robot's rule)."""
    return 0.5 * rho_star(theta, d_bar)


def sparse_listener(heard_total: np.ndarray | int, epochs: int, rule: TrustRule | None = None) -> np.ndarray:
    """Which sensors heard fewer than the rule's ``sparse_hearing`` neighbours per epoch, on average over ``epochs``.

    Parameters
    ----------
    heard_total : int or ndarray of int, shape (N,)
        Neighbours heard (after the d_bar cap) summed over the epochs so far, this one included.
    epochs : int
        Epochs so far, this one included (>= 1).
    rule : TrustRule, optional
        The ``trust`` rule (default ``second_source``: :data:`SPARSE_HEARING`).

    Returns
    -------
    bool or ndarray of bool, shape (N,)
    """
    if not isinstance(epochs, (int, np.integer)) or epochs < 1:
        raise ValueError(f"epochs: must be an integer >= 1, got {epochs!r}")
    heard_total = np.asarray(heard_total)
    if heard_total.dtype.kind not in "iu" or (heard_total < 0).any():
        raise ValueError("heard_total: must be integers >= 0")
    rule = trust_rule("second_source") if rule is None else rule
    # Integer counts against a product of exact values: the vectorised swarm and one node decide alike.
    if rule.prior_epochs == 0:
        return heard_total < rule.sparse_hearing * int(epochs)
    prior = rule.prior_hearing * rule.prior_epochs
    return heard_total + prior < rule.sparse_hearing * (int(epochs) + rule.prior_epochs)


def near_target(epoch: int, last_detection: np.ndarray | int, heard_total: np.ndarray | int,
                rule: TrustRule | None = None) -> np.ndarray:
    """Which sensors are exempt from the second-source rule at ``epoch``: near the target, or sparse listeners.

    A sensor is near the target on a channel when it detected that target within the last
    ``rule.detection_memory`` epochs (this one included); a sparse listener (:func:`sparse_listener`) is
    exempt on every channel. Integer arithmetic only: one sensor and the vectorised swarm decide alike.

    Parameters
    ----------
    epoch : int
        k >= 1, the epoch being stepped.
    last_detection : int or ndarray of int, shape (N,) or (N, K)
        The last epoch each sensor detected (per channel), :data:`NEVER_DETECTED` for never.
    heard_total : int or ndarray of int, shape (N,)
        Neighbours heard (after the d_bar cap) summed over the epochs so far, this one included.
    rule : TrustRule, optional
        The ``trust`` rule (default ``second_source``).

    Returns
    -------
    bool or ndarray of bool, the shape of ``last_detection``
    """
    rule = trust_rule("second_source") if rule is None else rule
    sparse = sparse_listener(heard_total, epoch, rule)  # validates epoch and heard_total
    near = epoch - np.asarray(last_detection) < rule.detection_memory
    if near.ndim == 2 and np.ndim(sparse) != 1:
        raise ValueError(f"heard_total: expected shape ({near.shape[0]},), got {np.shape(sparse)}")
    return near | (sparse if near.ndim <= 1 else sparse[:, None])


def second_source_ok(heard: np.ndarray, rows: np.ndarray, own: np.ndarray, near_target: np.ndarray, *,
                     theta: float, d_bar: int) -> np.ndarray:
    """Which claims have a second source: the sensors' side of the rule (see the module docstring).

    Parameters
    ----------
    heard : ndarray, shape (M,)
        The claims received, one per link.
    rows : ndarray of int, shape (M,)
        The receiver of each claim, ascending (claims of one receiver are contiguous).
    own : ndarray, shape (N,)
        Each receiver's own belief of the previous epoch.
    near_target : ndarray of bool, shape (N,)
        Receivers that detected the target within the last :data:`DETECTION_MEMORY` epochs (exempt).

    Returns
    -------
    ndarray of bool, shape (M,)
    """
    heard, rows, own = _check_claims(heard, rows, own)
    near_target = np.asarray(near_target, dtype=bool)
    if near_target.shape != own.shape:
        raise ValueError(f"near_target: expected shape {own.shape}, got {near_target.shape}")
    a1, _ = _top_others(heard, rows, own.shape[0])
    bound = np.maximum(own[rows], a1) / rho_star(theta, d_bar)
    return near_target[rows] | (heard <= bound * (1.0 + PLAUSIBILITY_SLACK))


def _check_claims(heard: np.ndarray, rows: np.ndarray, own: np.ndarray) -> tuple[np.ndarray, ...]:
    heard = np.asarray(heard, dtype=float)
    rows = np.asarray(rows, dtype=np.intp)
    own = np.asarray(own, dtype=float)
    if heard.ndim != 1 or rows.shape != heard.shape:
        raise ValueError(f"rows: expected shape {heard.shape}, got {rows.shape}")
    if own.ndim != 1:
        raise ValueError(f"own: expected shape (N,), got {own.shape}")
    if rows.size and (rows.min() < 0 or rows.max() >= own.shape[0] or (np.diff(rows) < 0).any()):
        raise ValueError(f"rows: must be ascending receivers in [0, {own.shape[0]})")
    return heard, rows, own


def _top_others(heard: np.ndarray, rows: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per claim, the highest and second-highest claim of the *other* links of its row (-1 where none),
    shape (M,) each. Ties are broken by link position; tied values are equal, so which link wins does not matter."""
    order = np.lexsort((-heard, rows))  # by row, then by claim descending
    start = np.searchsorted(rows, np.arange(n))
    rank = np.empty(rows.size, dtype=np.intp)
    rank[order] = np.arange(rows.size) - start[rows[order]]
    tops = np.full((n, 3), -1.0)
    best = rank < 3
    tops[rows[best], rank[best]] = heard[best]
    t = tops[rows]
    a1 = np.where(rank == 0, t[:, 1], t[:, 0])
    a2 = np.where(rank <= 1, t[:, 2], t[:, 1])
    return a1, a2


def grounded_claims(heard: np.ndarray, rows: np.ndarray, own: np.ndarray, *, theta: float, d_bar: int
                    ) -> np.ndarray:
    """Which claims have a second source that is itself explained without them (free of the rate bound).

    A claim c is grounded at its receiver if ``c <= g``, or if ``c <= a1 / rho*`` and ``a1 <= g``, where
    ``a1 >= a2`` are the two highest claims of the receiver's *other* links and ``g = max(own, a2) / rho*``:
    its second source is the receiver's own belief, or a claim that a third value (or the receiver's own
    belief) explains in turn. Two claims that stand together above everything else their receiver hears (two
    liars sharing a receiver, or an honest detector and its one believer) are not grounded; they keep the
    rate bound of :func:`sensor_agent.gossip.plausible_links`, and every other claim is free of it.

    Parameters
    ----------
    heard : ndarray, shape (M,)
        The claims received, one per link.
    rows : ndarray of int, shape (M,)
        The receiver of each claim, ascending.
    own : ndarray, shape (N,)
        Each receiver's own belief of the previous epoch.

    Returns
    -------
    ndarray of bool, shape (M,)
    """
    heard, rows, own = _check_claims(heard, rows, own)
    scale = 1.0 / rho_star(theta, d_bar)  # validates theta and d_bar
    a1, a2 = _top_others(heard, rows, own.shape[0])
    ground = np.maximum(own[rows], a2) * scale * (1.0 + PLAUSIBILITY_SLACK)
    return (heard <= ground) | ((heard <= a1 * scale * (1.0 + PLAUSIBILITY_SLACK)) & (a1 <= ground))


def second_sourced_links(belief: np.ndarray, links: Links, near_target: np.ndarray, *, theta: float,
                         d_bar: int, lone_cap: float = 0.0) -> tuple[Links, np.ndarray, int]:
    """The links of an epoch whose claims pass :func:`second_source_ok`, which of them are grounded, and how
    many did not pass.

    Parameters
    ----------
    belief : ndarray, shape (N,)
        The claims of the previous epoch (each receiver's own belief among them).
    links : Links, shape (N, N)
    near_target : ndarray of bool, shape (N,)
    lone_cap : float
        The rule's :attr:`TrustRule.lone_cap`: 0 drops a claim that does not pass; above 0 it is kept, heard as
        ``min(claim, lone_cap)`` (the kept Links' ``heard``) and not grounded.

    Returns
    -------
    kept : Links, shape (N, N)
    grounded : ndarray of bool, shape (kept.nnz,)
        Per kept link, :func:`grounded_claims` over every claim heard (free of the rate bound).
    rejected : int
        Claims that did not pass (dropped or capped).
    """
    belief = np.asarray(belief, dtype=float)
    if not isinstance(links, Links) or links.n != belief.shape[0]:
        raise ValueError(f"links: expected Links of {belief.shape[0]} sensors")
    if not 0.0 <= lone_cap <= 1.0:
        raise ValueError(f"lone_cap: must be in [0, 1], got {lone_cap!r}")
    heard = belief[links.indices]
    ok = second_source_ok(heard, links.rows, belief, near_target, theta=theta, d_bar=d_bar)
    grounded = grounded_claims(heard, links.rows, belief, theta=theta, d_bar=d_bar)
    if lone_cap > 0.0:
        capped = Links(links.indptr, links.indices, rows=links.rows, degree=links.degree, check=False,
                       degree_bound=links.degree_bound, heard=np.where(ok, heard, np.minimum(heard, lone_cap)))
        return capped, grounded & ok, int(ok.size - np.count_nonzero(ok))
    grounded = grounded[ok]
    rows, cols = links.rows[ok], links.indices[ok]
    degree = np.bincount(rows, minlength=links.n)
    # A subset of sorted rows stays sorted, and no longer than the rows it came from.
    kept = Links(np.concatenate([[0], np.cumsum(degree)]), cols, rows=rows, degree=degree, check=False,
                 degree_bound=links.degree_bound)
    return kept, grounded, int(links.nnz - rows.size)


def clipped_beliefs(points: np.ndarray, beliefs: np.ndarray, *, theta: float, d_bar: int, sensor_range: float
                    ) -> np.ndarray:
    """The robot's side: each heard belief clipped to what another heard sensor within R_s corroborates.

    ``min(nu_j, max(nu_k : k != j, |p_k - p_j| <= sensor_range) / (rho*/2))``; a sensor with no other heard
    sensor within ``sensor_range`` is kept as heard (clipping it to 0 cost honest missions more than it
    stopped liars: docs/RESULTS.md, "Does trust stop insiders?"). A spike, such as an insider among sensors that do not believe it, is
    flattened to 2/rho* (about 2.4) times what its neighbourhood holds; an honest peak, whose neighbours
    hold about rho* of it, is left as it is.

    Parameters
    ----------
    points : ndarray, shape (M, 2)
        Heard positions (any frame: only distances between them are used).
    beliefs : ndarray, shape (M,)

    Returns
    -------
    ndarray, shape (M,)
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=float)
    beliefs = np.asarray(beliefs, dtype=float)
    if points.ndim != 2 or points.shape[1:] != (2,):
        raise ValueError(f"points: expected shape (M, 2), got {points.shape}")
    if beliefs.shape != (points.shape[0],):
        raise ValueError(f"beliefs: expected shape ({points.shape[0]},), got {beliefs.shape}")
    ratio = corroboration_ratio(theta, d_bar)
    out = beliefs.copy()
    if points.shape[0] == 0:
        return out
    tree = cKDTree(points)
    for i in np.flatnonzero(beliefs > 0.0):
        near = [j for j in tree.query_ball_point(points[i], sensor_range) if j != i]
        if near:
            out[i] = min(float(beliefs[i]), float(np.max(beliefs[near])) / ratio)
    return out
