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

from functools import lru_cache

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg  # noqa: F401  (sp.linalg)

__all__ = ["check_gossip_parameters", "gossip_step", "interaction_matrix", "closed_form", "edge_weights", "beta_of", "plausible_links",
           "rate_bound", "Links", "PLAUSIBILITY_SLACK"]

#: Relative slack of the robust option's bounds (the rate bound here, the second-source bounds of
#: :mod:`sensor_agent.trust`), so that rounding never rejects an honest neighbour.
PLAUSIBILITY_SLACK = 1e-9


def beta_of(d_bar: int) -> float:
    """The uniform interaction weight beta = 1/(d_bar + 1)."""
    return 1.0 / (d_bar + 1)


class Links:
    """One epoch's network in compressed-row form, without a scipy matrix around it.

    Row i, ``indices[indptr[i]:indptr[i + 1]]``, lists in strictly ascending order the sensors whose
    broadcast sensor i heard. ``rows`` holds the row of each entry and ``degree`` the row lengths. The world
    has all of these at hand when it builds the network; passing them on as they are spares every epoch
    scipy's csr_matrix construction and checks and the update's own ``np.repeat``, which at N = 150 cost
    more than the update itself. Anything that takes an adjacency matrix here also takes a Links.

    Parameters
    ----------
    indptr : ndarray of int, shape (N + 1,)
    indices : ndarray of int, shape (nnz,)
    rows, degree : ndarray of int, optional
        Shapes (nnz,) and (N,); derived from ``indptr`` when not given.
    check : bool
        Validate the structure (the default). ``check=False`` trusts the caller to pass consistent arrays,
        all four given, of a native integer type (the world does, and its tests check that it does).
    degree_bound : int, optional
        With ``check=False``: a bound the caller guarantees on every row's length (the world's d_bar cap),
        so that the update need not look for the longest row. Ignored (recomputed) when checking.
    heard : ndarray of float, shape (nnz,), optional
        The value each receiver takes from each link, where a trust rule capped what the sender claimed
        (:func:`sensor_agent.trust.second_sourced_links`); None: the sender's broadcast belief.
    """

    __slots__ = ("indptr", "indices", "rows", "degree", "degree_bound", "heard")

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, *, rows: np.ndarray | None = None,
                 degree: np.ndarray | None = None, check: bool = True, degree_bound: int | None = None,
                 heard: np.ndarray | None = None) -> None:
        if check:
            indptr, indices, rows, degree = _checked_links(indptr, indices, rows, degree)
            degree_bound = int(degree.max()) if degree.size else 0
            if heard is not None:
                heard = np.asarray(heard, dtype=float)
                if heard.shape != indices.shape:
                    raise ValueError(f"heard: expected shape {indices.shape}, got {heard.shape}")
        self.indptr = indptr
        self.indices = indices
        self.rows = rows
        self.degree = degree
        self.degree_bound = degree_bound
        self.heard = heard

    def values(self, belief: np.ndarray) -> np.ndarray:
        """What each link's receiver takes from it, shape (nnz,): ``heard``, else ``belief[indices]``."""
        return belief[self.indices] if self.heard is None else self.heard

    @property
    def n(self) -> int:
        return self.degree.shape[0]

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n, self.n)

    @property
    def nnz(self) -> int:
        return int(self.indices.shape[0])

    @classmethod
    def from_matrix(cls, adjacency: sp.spmatrix) -> "Links":
        """The links of a square sparse matrix's structure (its explicit entries; values are ignored)."""
        if not sp.issparse(adjacency) or adjacency.shape[0] != adjacency.shape[1]:
            raise ValueError(f"adjacency: expected a square scipy.sparse matrix, got "
                             f"{getattr(adjacency, 'shape', type(adjacency).__name__)}")
        adj = _sorted_csr(adjacency)
        if not adj.has_canonical_format:
            adj = adj.copy()
            adj.sum_duplicates()
        return cls(adj.indptr.astype(np.intp), adj.indices.astype(np.intp))

    def tocsr(self) -> sp.csr_matrix:
        """The same network as a scipy csr_matrix of int8 ones, indices sorted."""
        n = self.n
        out = sp.csr_matrix((np.ones(self.nnz, dtype=np.int8), self.indices, self.indptr), shape=(n, n))
        out.has_sorted_indices = True
        return out


def _checked_links(indptr, indices, rows, degree):
    indptr, indices = np.asarray(indptr), np.asarray(indices)
    if indptr.ndim != 1 or indptr.size < 1 or indptr.dtype.kind not in "iu":
        raise ValueError(f"indptr: expected a 1-D integer array of length N + 1, got {indptr.dtype} "
                         f"shape {indptr.shape}")
    if indices.ndim != 1 or (indices.dtype.kind not in "iu" and indices.size):
        raise ValueError(f"indices: expected a 1-D integer array, got {indices.dtype} shape {indices.shape}")
    n = indptr.size - 1
    indptr, indices = indptr.astype(np.intp), indices.astype(np.intp)
    if indptr[0] != 0 or indptr[-1] != indices.size:
        raise ValueError(f"indptr: must run from 0 to len(indices) = {indices.size}, got {indptr[0]} ... "
                         f"{indptr[-1]}")
    if (np.diff(indptr) < 0).any():
        raise ValueError("indptr: must not decrease")
    if indices.size and (indices.min() < 0 or indices.max() >= n):
        raise ValueError(f"indices: must be in [0, {n}), got {indices.min()} ... {indices.max()}")
    derived_degree = np.diff(indptr)
    derived_rows = np.repeat(np.arange(n), derived_degree)
    # Within a row each step must rise; where a new row starts anything goes.
    if indices.size > 1 and (np.diff(indices)[derived_rows[1:] == derived_rows[:-1]] <= 0).any():
        raise ValueError("indices: each row must list its neighbours in strictly ascending order")
    if rows is not None and not np.array_equal(rows, derived_rows):
        raise ValueError("rows: must be the row of each entry of indices, as given by indptr")
    if degree is not None and not np.array_equal(degree, derived_degree):
        raise ValueError("degree: must be the row lengths given by indptr")
    return indptr, indices, derived_rows, derived_degree


def _sorted_csr(adjacency: sp.spmatrix) -> sp.csr_matrix:
    if adjacency.format == "csr" and adjacency.has_sorted_indices:
        return adjacency
    # A copy only when needed: at N = 150 the conversion would cost more than the update itself.
    adj = sp.csr_matrix(adjacency)
    adj.sort_indices()
    return adj


_UNSET = object()


def check_gossip_parameters(*, theta: float = _UNSET, d_bar: int = _UNSET, gossip: str = _UNSET,
                            weighting: str = _UNSET) -> None:
    """Raise ValueError naming the first of the given gossip parameters that is out of range.

    The one rule for them, shared by :func:`gossip_step`, :class:`sensor_agent.swarm.VectorSwarm` and
    :class:`sensor_agent.agent.SensorBelief`: ``theta`` in (0, 1), ``d_bar`` an integer >= 1 (a numpy
    integer too), ``gossip`` biased or unbiased, ``weighting`` beta or degree. Parameters not given are not
    checked.
    """
    if theta is not _UNSET and not 0.0 < theta < 1.0:
        raise ValueError(f"theta: must be in (0, 1), got {theta!r}")
    if d_bar is not _UNSET and (not isinstance(d_bar, (int, np.integer)) or d_bar < 1):
        raise ValueError(f"d_bar: must be an integer >= 1, got {d_bar!r}")
    if gossip is not _UNSET and gossip not in ("biased", "unbiased"):
        raise ValueError(f"gossip: must be 'biased' or 'unbiased', got {gossip!r}")
    if weighting is not _UNSET and weighting not in ("beta", "degree"):
        raise ValueError(f"weighting: must be 'beta' or 'degree', got {weighting!r}")


def _check(belief: np.ndarray, adjacency: sp.csr_matrix | Links, d_bar: int, gossip: str, weighting: str
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate the arguments; the belief as floats and the links as (rows, cols, degree)."""
    belief = np.asarray(belief, dtype=float)
    if belief.ndim != 1:
        raise ValueError(f"belief: expected shape (N,), got {belief.shape}")
    n = belief.shape[0]
    if isinstance(adjacency, Links):
        # Validated when it was made (or built by the world, which guarantees it): nothing to convert.
        rows, cols, degree = adjacency.rows, adjacency.indices, adjacency.degree
        shape, bound = adjacency.shape, adjacency.degree_bound
    elif sp.issparse(adjacency):
        shape, bound = adjacency.shape, None
    else:
        raise ValueError(f"adjacency: expected a scipy.sparse matrix or Links, got {type(adjacency).__name__}")
    if shape != (n, n):
        raise ValueError(f"adjacency: expected shape ({n}, {n}), got {shape}")
    check_gossip_parameters(d_bar=d_bar, gossip=gossip, weighting=weighting)
    if not isinstance(adjacency, Links):
        adj = _sorted_csr(adjacency)
        degree = np.diff(adj.indptr)
        rows = np.repeat(np.arange(n), degree)
        cols = adj.indices.astype(np.intp)
    if weighting == "beta" and degree.size and (bound is None or bound > d_bar) and degree.max() > d_bar:
        raise ValueError(f"adjacency: a sensor has {degree.max()} neighbours, more than d_bar={d_bar}")
    return belief, rows, cols, degree


def edge_weights(belief: np.ndarray, adjacency: sp.csr_matrix | Links, *, d_bar: int, gossip: str = "biased",
                 weighting: str = "beta") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The off-diagonal entries of Pi_k as (rows, cols, weights), rows ascending, cols ascending per row.

    An edge i <- j survives when ``gossip == "unbiased"`` or when belief[j] > belief[i].
    """
    belief, rows, cols, degree = _check(belief, adjacency, d_bar, gossip, weighting)
    if gossip == "biased":
        keep = belief[cols] > belief[rows]
        rows, cols = rows[keep], cols[keep]
    else:
        rows, cols = rows.copy(), cols.copy()  # never hand out a Links' own arrays
    if weighting == "beta":
        weights = np.full(rows.shape, beta_of(d_bar))
    else:
        weights = 1.0 / degree[rows]
    return rows, cols, weights


def interaction_matrix(belief: np.ndarray, adjacency: sp.csr_matrix | Links, *, d_bar: int,
                       gossip: str = "biased", weighting: str = "beta") -> sp.csr_matrix:
    """Pi_k as a sparse row-stochastic matrix, shape (N, N)."""
    rows, cols, weights = edge_weights(belief, adjacency, d_bar=d_bar, gossip=gossip, weighting=weighting)
    n = np.asarray(belief).shape[0]
    wsum = np.bincount(rows, weights=weights, minlength=n)
    diag = np.arange(n)
    return sp.csr_matrix((np.concatenate([weights, 1.0 - wsum]), (np.concatenate([rows, diag]),
                                                                   np.concatenate([cols, diag]))),
                         shape=(n, n))


@lru_cache(maxsize=64)
def _beta_sums(d_bar: int) -> np.ndarray:
    """sums[k] = beta + beta + ... (k terms, added left to right), for k = 0 .. d_bar.

    Exactly what ``np.bincount(rows, weights=np.full(rows.size, beta))`` accumulates for a row of k
    entries (it starts from 0.0 and adds in array order), looked up instead of summed every epoch.
    """
    beta = beta_of(d_bar)
    sums = [0.0]
    for _ in range(d_bar):
        sums.append(sums[-1] + beta)
    out = np.array(sums)
    out.flags.writeable = False
    return out


def gossip_step(belief: np.ndarray, detected: np.ndarray, adjacency: sp.csr_matrix | Links, *, theta: float,
                d_bar: int, gossip: str = "biased", weighting: str = "beta") -> np.ndarray:
    """One epoch of the generalised gossip for the whole network.

    Parameters
    ----------
    belief : ndarray, shape (N,) or (N, K)
        nu_{k-1}, each in [0, 1]; with K columns, one language measure per target (channel), each
        updated by the same rule over the same network, bit for bit as K calls on the columns would.
    detected : ndarray of bool, shape (N,) or (N, K)
        chi_k: which sensors detected the target (each target) this epoch.
    adjacency : sparse matrix or Links, shape (N, N)
        Row i lists the neighbours sensor i heard this epoch (after the d_bar cap).
    theta : float
        The generalising parameter, in (0, 1).
    d_bar : int
        Degree bound; beta = 1/(d_bar + 1).

    Returns
    -------
    ndarray, shape (N,) or (N, K)
        nu_k.
    """
    check_gossip_parameters(theta=theta)
    belief = np.asarray(belief, dtype=float)
    detected = np.asarray(detected)
    if detected.shape != belief.shape:
        raise ValueError(f"detected: expected shape {belief.shape}, got {detected.shape}")
    if belief.ndim == 2:
        return _gossip_channels(belief, detected, adjacency, theta=theta, d_bar=d_bar, gossip=gossip,
                                weighting=weighting)
    belief, rows, cols, degree = _check(belief, adjacency, d_bar, gossip, weighting)
    n = belief.shape[0]
    # The terms are those of edge_weights, with the neighbours' beliefs gathered once.
    heard = adjacency.values(belief) if isinstance(adjacency, Links) else belief[cols]
    if gossip == "biased":
        keep = heard > belief[rows]
        rows, heard = rows[keep], heard[keep]
    # bincount accumulates in array order, i.e. ascending sender id per row: the order SensorBelief uses.
    if weighting == "beta":
        # beta * heard[k] is the same product as weights[k] * heard[k] with weights all beta; every row
        # holds at most d_bar used links (_check), so its weight sum is an entry of the table.
        contrib = np.bincount(rows, weights=beta_of(d_bar) * heard, minlength=n)
        wsum = _beta_sums(int(d_bar))[np.bincount(rows, minlength=n)]
    else:
        weights = 1.0 / degree[rows]
        contrib = np.bincount(rows, weights=weights * heard, minlength=n)
        wsum = np.bincount(rows, weights=weights, minlength=n)
    chi = detected.astype(float)
    return (1.0 - theta) * ((1.0 - wsum) * belief + contrib) + theta * chi


def _gossip_channels(belief: np.ndarray, detected: np.ndarray, adjacency: sp.csr_matrix | Links, *,
                     theta: float, d_bar: int, gossip: str, weighting: str) -> np.ndarray:
    """:func:`gossip_step` of K channels, shapes (N, K): the K networks stacked block-diagonally.

    Channel k's sensors become the rows k N .. k N + N - 1 of one network of K N rows, so every bincount
    below accumulates each channel's row in exactly the order (and with exactly the terms) of the single
    channel's update: the blocks share no row.
    """
    n, k = belief.shape
    if k < 1:
        raise ValueError(f"belief: expected shape (N,) or (N, K) with K >= 1, got {belief.shape}")
    _, rows, cols, degree = _check(belief[:, 0], adjacency, d_bar, gossip, weighting)
    if isinstance(adjacency, Links) and adjacency.heard is not None:
        raise ValueError("adjacency: links with capped values (heard) carry one channel; step each channel alone")
    offset = (np.arange(k, dtype=np.intp) * n)[:, None]
    rows, cols = (rows[None, :] + offset).ravel(), (cols[None, :] + offset).ravel()
    flat = np.ascontiguousarray(belief.T).ravel()
    heard = flat[cols]
    if gossip == "biased":
        keep = heard > flat[rows]
        rows, heard = rows[keep], heard[keep]
    if weighting == "beta":
        contrib = np.bincount(rows, weights=beta_of(d_bar) * heard, minlength=n * k)
        wsum = _beta_sums(int(d_bar))[np.bincount(rows, minlength=n * k)]
    else:
        weights = 1.0 / np.tile(degree, k)[rows]
        contrib = np.bincount(rows, weights=weights * heard, minlength=n * k)
        wsum = np.bincount(rows, weights=weights, minlength=n * k)
    chi = np.ascontiguousarray(detected.T).ravel().astype(float)
    out = (1.0 - theta) * ((1.0 - wsum) * flat + contrib) + theta * chi
    return np.ascontiguousarray(out.reshape(k, n).T)


def rate_bound(credible_max: np.ndarray | float, theta: float) -> np.ndarray | float:
    """The highest claim a receiver accepts under the rate bound (see :func:`plausible_links`).

    ``((1 - theta) * credible_max + theta) * (1 + PLAUSIBILITY_SLACK)``, in this order of operations, so
    that one sensor (:class:`sensor_agent.agent.SensorBelief`, floats) and the vectorised swarm (arrays)
    decide alike, bit for bit.

    Parameters
    ----------
    credible_max : float or ndarray, shape (N,)
        Per receiver: the highest of its own belief and the claims it accepted in the previous epoch.
    theta : float
        The generalising parameter, in (0, 1).

    Returns
    -------
    float or ndarray, shape (N,)
    """
    return ((1.0 - theta) * credible_max + theta) * (1.0 + PLAUSIBILITY_SLACK)


def plausible_links(belief: np.ndarray, adjacency: sp.csr_matrix | Links, credible_max: np.ndarray, *,
                    theta: float, free: np.ndarray | None = None) -> tuple[sp.csr_matrix | Links, np.ndarray, int]:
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
    adjacency : csr_matrix or Links, shape (N, N)
        A Links' ``heard`` values, where it has them, are the claims judged (and kept with the links kept).
    credible_max : ndarray, shape (N,)
        Per receiver, from the previous epoch (zeros at the start).
    free : ndarray of bool, shape (nnz,), optional
        Links exempt from the bound, in the adjacency's order (the grounded claims of
        :func:`sensor_agent.trust.grounded_claims`); they still count in the next ``credible_max``.

    Returns
    -------
    adjacency : csr_matrix or Links (the kind given)
        The links that pass.
    credible_max : ndarray, shape (N,)
        For the next epoch: max(own belief, accepted claims).
    rejected : int
        Links dropped.
    """
    belief = np.asarray(belief, dtype=float)
    n = belief.shape[0]
    if isinstance(adjacency, Links):
        rows, cols = adjacency.rows, adjacency.indices
        heard = adjacency.values(belief)
    else:
        adj = _sorted_csr(adjacency)
        rows = np.repeat(np.arange(n), np.diff(adj.indptr))
        cols = adj.indices
        heard = belief[cols]
    ok = heard <= rate_bound(credible_max, theta)[rows]
    if free is not None:
        free = np.asarray(free, dtype=bool)
        if free.shape != ok.shape:
            raise ValueError(f"free: expected shape {ok.shape}, got {free.shape}")
        ok |= free
    kept_rows, kept_cols = rows[ok], cols[ok]
    new_max = belief.copy()
    np.maximum.at(new_max, kept_rows, heard[ok])
    degree = np.bincount(kept_rows, minlength=n)
    indptr = np.concatenate([[0], np.cumsum(degree)])
    rejected = int(rows.size - kept_rows.size)
    if isinstance(adjacency, Links):
        # A subset of sorted rows stays sorted, and no longer than the rows it came from.
        return (Links(indptr, kept_cols, rows=kept_rows, degree=degree, check=False,
                      degree_bound=adjacency.degree_bound,
                      heard=None if adjacency.heard is None else adjacency.heard[ok]), new_max, rejected)
    out = sp.csr_matrix((np.ones(kept_rows.size, dtype=np.int8), kept_cols, indptr), shape=(n, n))
    out.has_sorted_indices = True
    return out, new_max, rejected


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
    check_gossip_parameters(theta=theta)
    chi = np.asarray(chi, dtype=float)
    n = chi.shape[0]
    if pi.shape != (n, n):
        raise ValueError(f"pi: expected shape ({n}, {n}), got {pi.shape}")
    system = sp.identity(n, format="csc") - (1.0 - theta) * sp.csc_matrix(pi)
    return theta * np.asarray(sp.linalg.spsolve(system, chi)).reshape(n)
