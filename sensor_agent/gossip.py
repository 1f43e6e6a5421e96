"""Generalised gossip of the language measure (Jha et al. 2016, §2.2, Algorithm 1).

One epoch of the update is

    nu_k = (1 - theta) Pi_k nu_{k-1} + theta chi_k,        nu_0 = 0,

with the interaction matrix Pi_k of the epoch's proximity network:

* ``gossip="unbiased"`` (Eq. 4): Pi = I - beta L over all neighbours, beta = 1/(d_bar+1);
* ``gossip="biased"`` (Algorithm 1): sensor i keeps only the neighbours whose previous belief is
  strictly higher than its own, Pi_ij = beta for those, and moves the rest of the row mass to Pi_ii.

``weighting="degree"`` uses Pi_ij = 1/d_i (Algorithm 1, lines 10-11) instead of beta.

The network of an epoch is a sparse adjacency (row i: the neighbours sensor i listens to, after the d_bar
cap). The arithmetic is laid out so that :class:`sensor_agent.agent.SensorBelief`, running one sensor from
only what it received, reproduces this vectorised update bit for bit: both sum the neighbour terms in
ascending sender id, in the same order of operations.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg  # noqa: F401  (sp.linalg)

__all__ = ["gossip_step", "interaction_matrix", "closed_form", "edge_weights", "beta_of", "plausible_links",
           "PLAUSIBILITY_SLACK"]

#: Relative slack of the plausibility bound, so that rounding never rejects an honest neighbour.
PLAUSIBILITY_SLACK = 1e-9


def beta_of(d_bar: int) -> float:
    """The uniform interaction weight beta = 1/(d_bar + 1)."""
    return 1.0 / (d_bar + 1)


def _check(belief: np.ndarray, adjacency: sp.csr_matrix, d_bar: int, gossip: str, weighting: str
           ) -> tuple[np.ndarray, sp.csr_matrix]:
    belief = np.asarray(belief, dtype=float)
    if belief.ndim != 1:
        raise ValueError(f"belief: expected shape (N,), got {belief.shape}")
    n = belief.shape[0]
    if not sp.issparse(adjacency):
        raise ValueError(f"adjacency: expected a scipy.sparse matrix, got {type(adjacency).__name__}")
    if adjacency.shape != (n, n):
        raise ValueError(f"adjacency: expected shape ({n}, {n}), got {adjacency.shape}")
    if not isinstance(d_bar, (int, np.integer)) or d_bar < 1:
        raise ValueError(f"d_bar: must be an integer >= 1, got {d_bar!r}")
    if gossip not in ("biased", "unbiased"):
        raise ValueError(f"gossip: must be 'biased' or 'unbiased', got {gossip!r}")
    if weighting not in ("beta", "degree"):
        raise ValueError(f"weighting: must be 'beta' or 'degree', got {weighting!r}")
    adj = adjacency
    if adj.format != "csr" or not adj.has_sorted_indices:
        # A copy only when needed: at N = 150 the conversion would cost more than the update itself.
        adj = sp.csr_matrix(adjacency)
        adj.sort_indices()
    degree = np.diff(adj.indptr)
    if degree.size and degree.max() > d_bar and weighting == "beta":
        raise ValueError(f"adjacency: a sensor has {degree.max()} neighbours, more than d_bar={d_bar}")
    return belief, adj


def edge_weights(belief: np.ndarray, adjacency: sp.csr_matrix, *, d_bar: int, gossip: str = "biased",
                 weighting: str = "beta") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The off-diagonal entries of Pi_k as (rows, cols, weights), rows ascending, cols ascending per row.

    An edge i <- j survives when ``gossip == "unbiased"`` or when belief[j] > belief[i].
    """
    belief, adj = _check(belief, adjacency, d_bar, gossip, weighting)
    degree = np.diff(adj.indptr)
    rows = np.repeat(np.arange(belief.shape[0]), degree)
    cols = adj.indices.astype(np.intp)
    if gossip == "biased":
        keep = belief[cols] > belief[rows]
        rows, cols = rows[keep], cols[keep]
    if weighting == "beta":
        weights = np.full(rows.shape, beta_of(d_bar))
    else:
        weights = 1.0 / degree[rows]
    return rows, cols, weights


def interaction_matrix(belief: np.ndarray, adjacency: sp.csr_matrix, *, d_bar: int,
                       gossip: str = "biased", weighting: str = "beta") -> sp.csr_matrix:
    """Pi_k as a sparse row-stochastic matrix, shape (N, N)."""
    rows, cols, weights = edge_weights(belief, adjacency, d_bar=d_bar, gossip=gossip, weighting=weighting)
    n = np.asarray(belief).shape[0]
    wsum = np.bincount(rows, weights=weights, minlength=n)
    diag = np.arange(n)
    return sp.csr_matrix((np.concatenate([weights, 1.0 - wsum]), (np.concatenate([rows, diag]),
                                                                   np.concatenate([cols, diag]))),
                         shape=(n, n))


def gossip_step(belief: np.ndarray, detected: np.ndarray, adjacency: sp.csr_matrix, *, theta: float,
                d_bar: int, gossip: str = "biased", weighting: str = "beta") -> np.ndarray:
    """One epoch of the generalised gossip for the whole network.

    Parameters
    ----------
    belief : ndarray, shape (N,)
        nu_{k-1}, each in [0, 1].
    detected : ndarray of bool, shape (N,)
        chi_k: which sensors detected the target this epoch.
    adjacency : sparse matrix, shape (N, N)
        Row i lists the neighbours sensor i heard this epoch (after the d_bar cap).
    theta : float
        The generalising parameter, in (0, 1).
    d_bar : int
        Degree bound; beta = 1/(d_bar + 1).

    Returns
    -------
    ndarray, shape (N,)
        nu_k.
    """
    if not 0.0 < theta < 1.0:
        raise ValueError(f"theta: must be in (0, 1), got {theta!r}")
    belief = np.asarray(belief, dtype=float)
    detected = np.asarray(detected)
    if detected.shape != belief.shape:
        raise ValueError(f"detected: expected shape {belief.shape}, got {detected.shape}")
    rows, cols, weights = edge_weights(belief, adjacency, d_bar=d_bar, gossip=gossip, weighting=weighting)
    n = belief.shape[0]
    # bincount accumulates in array order, i.e. ascending sender id per row: the order SensorBelief uses.
    contrib = np.bincount(rows, weights=weights * belief[cols], minlength=n)
    wsum = np.bincount(rows, weights=weights, minlength=n)
    chi = detected.astype(float)
    return (1.0 - theta) * ((1.0 - wsum) * belief + contrib) + theta * chi


def plausible_links(belief: np.ndarray, adjacency: sp.csr_matrix, credible_max: np.ndarray, *, theta: float
                    ) -> tuple[sp.csr_matrix, np.ndarray, int]:
    """The robust option: drop the beliefs that a sensor's neighbourhood cannot explain.

    Under Algorithm 1 a belief rises by at most theta per epoch above (1 - theta) times the highest belief
    of its sender's previous neighbourhood. Sensor i approximates that neighbourhood by its own: with
    ``credible_max[i]`` the highest of its own belief and the beliefs it accepted in the previous epoch, a
    claim above ``(1 - theta) * credible_max[i] + theta`` is implausible and ignored this epoch. An
    insider that claims 1.0 from nowhere is never accepted; an honest belief is held back at most while
    it rises faster than anything the receiver can hear.

    Parameters
    ----------
    belief : ndarray, shape (N,)
        The claims: every sensor's previous belief as it broadcast it.
    adjacency : csr_matrix, shape (N, N)
    credible_max : ndarray, shape (N,)
        Per receiver, from the previous epoch (zeros at the start).

    Returns
    -------
    adjacency : csr_matrix
        The links that pass.
    credible_max : ndarray, shape (N,)
        For the next epoch: max(own belief, accepted claims).
    rejected : int
        Links dropped.
    """
    belief = np.asarray(belief, dtype=float)
    n = belief.shape[0]
    adj = adjacency if adjacency.format == "csr" and adjacency.has_sorted_indices else sp.csr_matrix(adjacency)
    rows = np.repeat(np.arange(n), np.diff(adj.indptr))
    cols = adj.indices
    bound = (1.0 - theta) * credible_max + theta
    ok = belief[cols] <= bound[rows] * (1.0 + PLAUSIBILITY_SLACK)
    kept_rows, kept_cols = rows[ok], cols[ok]
    new_max = belief.copy()
    np.maximum.at(new_max, kept_rows, belief[kept_cols])
    indptr = np.concatenate([[0], np.cumsum(np.bincount(kept_rows, minlength=n))])
    out = sp.csr_matrix((np.ones(kept_rows.size, dtype=np.int8), kept_cols, indptr), shape=(n, n))
    out.has_sorted_indices = True
    return out, new_max, int(rows.size - kept_rows.size)


def closed_form(pi: np.ndarray | sp.spmatrix, chi: np.ndarray, theta: float) -> np.ndarray:
    """The language measure of Eq. 2, nu = theta (I - (1 - theta) Pi)^-1 chi.

    Parameters
    ----------
    pi : array or sparse matrix, shape (N, N)
        A row-stochastic interaction matrix.
    chi : ndarray, shape (N,)
        Characteristic vector.
    theta : float
        In (0, 1); the inverse exists for every stochastic Pi.
    """
    if not 0.0 < theta < 1.0:
        raise ValueError(f"theta: must be in (0, 1), got {theta!r}")
    chi = np.asarray(chi, dtype=float)
    n = chi.shape[0]
    if pi.shape != (n, n):
        raise ValueError(f"pi: expected shape ({n}, {n}), got {pi.shape}")
    system = sp.identity(n, format="csc") - (1.0 - theta) * sp.csc_matrix(pi)
    return theta * np.asarray(sp.linalg.spsolve(system, chi)).reshape(n)
