"""LBG clustering and vector quantisation (Section II-B, Table I; Section III-A).

The Linde-Buzo-Gray algorithm is k-means grown by splitting: it starts from one
centroid (the mean of the data), replaces every centroid ``mu`` by ``mu + eps`` and
``mu - eps`` and runs Lloyd iterations (assign every vector to its nearest
centroid by Euclidean distance, move every centroid to the mean of its cell)
until the distortion stops decreasing, then splits again.  The paper uses it
twice on the same z-scored position-and-velocity features ``alpha`` (Section
II-B): with ``k = 64`` clusters, whose label changes give the candidate key
points, and with ``Q = 256`` clusters as the vector quantiser of the discrete HMM
(Section III-A).  Because the codebook doubles 1, 2, 4, ..., 64, 128, 256, one
run to 256 passes through the 64-centroid codebook; :func:`lbg` can return it
(``keep=(64,)``).

Conventions
-----------
distortion
    ``D = (1/N) sum_n ||x_n - mu_{label_n}||^2``, the mean *squared* Euclidean
    distance of the vectors to their centroid.
perturbation vector (Table I, step 2)
    ``eps = epsilon * std(X, axis=0)`` (population standard deviation, per
    dimension), the same vector for every split.  It is additive on purpose: the
    multiplicative split ``mu (1 +- epsilon)`` does nothing to a zero centroid,
    which is exactly the mean of z-scored data.
stopping rule of the Lloyd iterations at one codebook size
    stop after the assignment ``t`` when ``D_t == 0`` (a perfect fit; the
    relative rule is never evaluated as ``0/0``), or when
    ``(D_{t-1} - D_t) < tol * D_{t-1}`` and no cell is empty, or after
    ``max_iter`` assignments.  The returned labels are always the nearest-
    centroid labels of the returned centroids.
termination of the splitting (Table I, step 5)
    stop when the codebook has ``n_clusters`` centroids, or earlier when the
    distortion falls below ``distortion_threshold`` (strictly).  When doubling
    would overshoot ``n_clusters``, only the ``n_clusters - k`` cells with the
    largest total squared distance are split, so the codebook has exactly
    ``n_clusters`` centroids; sizes are never rounded to a power of two.
empty cells
    a cell left without vectors is re-seeded at the vector farthest from its
    centroid inside the cell (of at least two vectors) with the largest total
    squared distance; ties go to the lowest index.  Moving that vector lowers the
    distortion by its squared distance, so the distortion never rises from one
    assignment to the next.

Implementation and speed
------------------------
The assignment step is exact and runs in numba kernels: every distance is the
direct ``sum_f (x_f - mu_f)^2`` (no ``||x||^2 - 2 x.mu + ||mu||^2`` cancellation,
so a perfect fit gives exactly 0), and Yinyang-style group bounds (Ding et al.
2015; the groups are the centroids' LBG ancestors) let a row skip all or most
centroids when the triangle inequality proves its centroid is still the nearest.
Measured on random-walk features 66,000 x 12 against 256 centroids, one full
assignment pass: NumPy BLAS ``||c||^2 - 2 X C^T`` in chunks of 1024 rows 26 ms,
sklearn ``pairwise_distances_argmin`` 62 ms, plain numba scan 45 ms (28 ms with
``prange``).  A whole run needs about 100 passes of growing size, so plain Lloyd
costs about 1.4 s; Hamerly's single bound skipped too few rows on these data
(1.2 s); the group bounds scan 5-15 % of the (row, group) pairs in late
iterations.  ``python benchmarks/bench_lbg.py`` gave 1.1 s best of 5 on a
heavily loaded 2-core machine (load average about 3), so the "well under 1 s"
target is not yet demonstrated.  sklearn's ``KMeans(init=C, n_init=1)`` was not
used as the Lloyd step: its stopping rule (centre shift), empty-cell relocation
and lack of a per-iteration distortion differ from Table I.
"""
from __future__ import annotations

import numbers
import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numba
import numpy as np

from ._validation import InputError, KeytrajWarning, check_array, check_float, check_int

__all__ = [
    "LBGResult",
    "lbg",
    "quantize",
    "label_transitions",
    "distortion",
]

# Relative safety margin on the Hamerly bounds, so that rounding in the bounds can
# only cause an extra (exact) scan, never a skipped one.
_BOUND_MARGIN = 1e-9
# Centroids per Yinyang group (see _groups); tuned on the benchmark data.
_GROUP_SIZE = 8


# --------------------------------------------------------------------------------------
# numba kernels (prior validation assumed: C-contiguous float64 arrays, int64 labels)
# --------------------------------------------------------------------------------------

@numba.njit(cache=True)
def _full_scan(X, CT, labels, dist2, lower):
    """Nearest centroid of every row by a scan over all centroids.

    Parameters
    ----------
    X : ndarray, shape (N, F)
    CT : ndarray, shape (F, K)
        Centroids, transposed (so the inner loop runs over centroids).
    labels : ndarray of int64, shape (N,)
        Output: index of the nearest centroid (lowest index on ties).
    dist2 : ndarray, shape (N,)
        Output: squared distance to that centroid.
    lower : ndarray, shape (N,)
        Output: distance (not squared) to the second-nearest centroid
        (``inf`` when K == 1).
    """
    n_rows, n_feat = X.shape
    k = CT.shape[1]
    d = np.empty(k)
    for n in range(n_rows):
        for j in range(k):
            d[j] = 0.0
        for f in range(n_feat):
            xf = X[n, f]
            for j in range(k):
                t = xf - CT[f, j]
                d[j] += t * t
        best = 0
        b1 = d[0]
        b2 = np.inf
        for j in range(1, k):
            dj = d[j]
            if dj < b1:
                b2 = b1
                b1 = dj
                best = j
            elif dj < b2:
                b2 = dj
        labels[n] = best
        dist2[n] = b1
        lower[n] = np.sqrt(b2)


_BLOCK = 512   # rows per work item

_POOL = None


def _over_blocks(kernel, n_rows, *args):
    """Run ``kernel(*args, b0, b1)`` over all row blocks, a contiguous share per thread.

    The kernels release the GIL, so the shares run in parallel; this replaced numba's
    ``prange`` (same speed on 2 cores, without starting numba's thread pool, which
    cost 0.1-0.2 s at the first call of every fresh process).  Returns the sum of
    the kernel's return values (``None`` counts as 0).
    """
    global _POOL
    n_blocks = (n_rows + _BLOCK - 1) // _BLOCK
    workers = max(1, min(os.cpu_count() or 1, n_blocks))
    if workers == 1:
        return kernel(*args, 0, n_blocks) or 0
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=workers)
    cuts = np.linspace(0, n_blocks, workers + 1).round().astype(int)
    futures = [_POOL.submit(kernel, *args, int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:])]
    return sum(f.result() or 0 for f in futures)


@numba.njit(cache=True, nogil=True)
def _group_scan(X, CTg, order, gstart, labels, dist2, lower, b0, b1):
    """Nearest centroid of every row by a scan over all centroids, with group bounds.

    Parameters
    ----------
    X : ndarray, shape (N, F)
    CTg : ndarray, shape (F, K)
        Centroids, transposed, columns sorted by group (group g is columns
        ``gstart[g]:gstart[g + 1]``).
    order : ndarray of int64, shape (K,)
        Centroid index of each column of ``CTg``.
    gstart : ndarray of int64, shape (G + 1,)
    labels : ndarray of int64, shape (N,)
        Output: index of the nearest centroid (lowest index on ties).
    dist2 : ndarray, shape (N,)
        Output: squared distance to that centroid.
    lower : ndarray, shape (N, G)
        Output: distance (not squared) from each row to the nearest centroid of each
        group other than its own centroid (``inf`` if there is none).
    b0, b1 : int
        The blocks of ``_BLOCK`` rows to do (:func:`_over_blocks` splits them over
        threads).
    """
    n_rows, n_feat = X.shape
    k = CTg.shape[1]
    n_groups = gstart.shape[0] - 1
    for blk in range(b0, b1):
        d = np.empty(k)
        for n in range(blk * _BLOCK, min(n_rows, (blk + 1) * _BLOCK)):
            for p in range(k):
                d[p] = 0.0
            for f in range(n_feat):
                xf = X[n, f]
                for p in range(k):
                    t = xf - CTg[f, p]
                    d[p] += t * t
            bp = 0
            for p in range(1, k):
                if d[p] < d[bp] or (d[p] == d[bp] and order[p] < order[bp]):
                    bp = p
            labels[n] = order[bp]
            dist2[n] = d[bp]
            for g in range(n_groups):
                m = np.inf
                for p in range(gstart[g], gstart[g + 1]):
                    if p != bp and d[p] < m:
                        m = d[p]
                lower[n, g] = np.sqrt(m)


@numba.njit(cache=True, nogil=True)
def _group_assign(X, C, CTg, order, gstart, group_of, half_sep, gshift, labels, dist2,
                  lower, margin, b0, b1):
    """One exact assignment step with Yinyang group filters (Ding et al. 2015).

    On entry ``labels`` are the previous labels and ``lower[n, g]`` bounds from below
    the distance from row n to every centroid of group g other than ``labels[n]``,
    *before* the centroids moved; ``gshift[g]`` is the largest move in group g.
    A row keeps its centroid without further work if its exact distance to it is
    below half the distance to the nearest other centroid, or below every group
    bound; otherwise only the groups whose bound is not above that distance are
    scanned.  On exit ``labels``, ``dist2`` and ``lower`` hold for the new centroids.

    Parameters
    ----------
    X : ndarray, shape (N, F)
    C : ndarray, shape (K, F)
        New centroids.
    CTg, order, gstart
        As in :func:`_group_scan`, for ``C``.
    group_of : ndarray of int64, shape (K,)
        Group of each centroid.
    half_sep : ndarray, shape (K,)
        Half the distance from each centroid to its nearest other centroid.
    gshift : ndarray, shape (G,)
    labels, dist2 : ndarray, shape (N,)
    lower : ndarray, shape (N, G)
        In/out, see above.
    margin : float
        Relative safety margin on every skip test.
    b0, b1 : int
        The blocks of ``_BLOCK`` rows to do.

    Returns
    -------
    n_groups_scanned : int
        Total number of (row, group) scans, for diagnostics.
    """
    n_rows, n_feat = X.shape
    k = C.shape[0]
    n_groups = gstart.shape[0] - 1
    n_scans = 0
    for blk in range(b0, b1):
        d = np.empty(k)
        m1 = np.empty(n_groups)
        m2 = np.empty(n_groups)
        i1 = np.empty(n_groups, dtype=np.int64)
        scanned = np.empty(n_groups, dtype=np.bool_)
        for n in range(blk * _BLOCK, min(n_rows, (blk + 1) * _BLOCK)):
            a = labels[n]
            gmin = np.inf
            for g in range(n_groups):
                v = lower[n, g] - gshift[g]
                lower[n, g] = v
                if v < gmin:
                    gmin = v
            da2 = 0.0
            for f in range(n_feat):
                t = X[n, f] - C[a, f]
                da2 += t * t
            dist2[n] = da2
            da = np.sqrt(da2)
            reach = da * (1.0 + margin)
            if reach < half_sep[a] or reach < gmin:
                continue
            best = a
            bd2 = da2
            for g in range(n_groups):
                scanned[g] = False
                if lower[n, g] > reach:
                    continue
                scanned[g] = True
                n_scans += 1
                g0 = gstart[g]
                g9 = gstart[g + 1]
                for p in range(g0, g9):
                    d[p] = 0.0
                for f in range(n_feat):
                    xf = X[n, f]
                    for p in range(g0, g9):
                        t = xf - CTg[f, p]
                        d[p] += t * t
                g1 = np.inf
                g2 = np.inf
                gi = -1
                for p in range(g0, g9):
                    s = d[p]
                    if s < g1 or (s == g1 and order[p] < gi):
                        g2 = g1
                        g1 = s
                        gi = order[p]
                    elif s < g2:
                        g2 = s
                m1[g] = g1
                m2[g] = g2
                i1[g] = gi
                if g1 < bd2 or (g1 == bd2 and gi < best):
                    bd2 = g1
                    best = gi
            for g in range(n_groups):
                if scanned[g]:
                    lower[n, g] = np.sqrt(m2[g] if i1[g] == best else m1[g])
            if best != a:
                ga = group_of[a]
                if not scanned[ga] and da < lower[n, ga]:
                    lower[n, ga] = da
                labels[n] = best
                dist2[n] = bd2
    return n_scans


@numba.njit(cache=True)
def _cell_sums(X, labels, k):
    """Per-cell sums (k, F) and counts (k,) of the rows of ``X``, in row order."""
    n_rows, n_feat = X.shape
    sums = np.zeros((k, n_feat))
    counts = np.zeros(k, dtype=np.int64)
    for n in range(n_rows):
        a = labels[n]
        counts[a] += 1
        for f in range(n_feat):
            sums[a, f] += X[n, f]
    return sums, counts


@numba.njit(cache=True)
def _half_separation(C):
    """Half the distance from every centroid (rows of ``C``) to its nearest other one."""
    k, n_feat = C.shape
    out = np.full(k, np.inf)
    for i in range(k):
        for j in range(i + 1, k):
            s = 0.0
            for f in range(n_feat):
                t = C[i, f] - C[j, f]
                s += t * t
            if s < out[i]:
                out[i] = s
            if s < out[j]:
                out[j] = s
    for i in range(k):
        out[i] = 0.5 * np.sqrt(out[i])
    return out


# --------------------------------------------------------------------------------------
# steps shared by the kernel driver and the reference implementation
# --------------------------------------------------------------------------------------

def _split(C, eps, sse, n_target):
    """Table I, step 2: split centroids into ``mu + eps`` and ``mu - eps``.

    All ``k`` centroids are split when ``2k <= n_target``; otherwise the
    ``n_target - k`` cells with the largest total squared distance ``sse`` (ties:
    lowest index).  Centroid ``j`` becomes ``mu_j + eps`` in place and ``mu_j - eps``
    is appended, in increasing ``j``.

    Returns
    -------
    C_new : ndarray, shape (min(2k, n_target), F)
    parent : ndarray of int64, shape (min(2k, n_target),)
        Index in ``C`` of the centroid each new one was split from.
    """
    k = C.shape[0]
    n_split = min(k, n_target - k)
    if n_split == k:
        chosen = np.arange(k)
    else:
        chosen = np.sort(np.argsort(-sse, kind="stable")[:n_split])
    plus = C.copy()
    plus[chosen] += eps
    parent = np.concatenate([np.arange(k), chosen]).astype(np.int64)
    return np.ascontiguousarray(np.vstack([plus, C[chosen] - eps])), parent


def _groups(sizes, parents):
    """Group of every current centroid for the Yinyang bounds: its LBG ancestor.

    The ancestor is taken at the last codebook size ``<= k / _GROUP_SIZE``, so groups
    hold about ``_GROUP_SIZE`` centroids that descend from one centroid and so lie
    close together.  Only speed depends on this choice, never the result.
    """
    k = sizes[-1]
    level = max(i for i, size in enumerate(sizes) if size <= max(1, k // _GROUP_SIZE))
    anc = np.arange(k)
    for i in range(len(sizes) - 1, level, -1):
        anc = parents[i][anc]
    return anc


def _reseed_empty(labels, dist2, counts, lower):
    """Move, for each empty cell, the farthest row of the worst cell into it.

    The worst cell is the one of at least two rows with the largest total squared
    distance (ties: lowest index); the row is its farthest from its centroid (ties:
    lowest index).  ``labels``, ``dist2``, ``counts`` and, if given, ``lower`` are
    updated in place.

    Returns
    -------
    moved : bool
        Whether any row was moved.
    """
    k = counts.shape[0]
    empty = np.flatnonzero(counts == 0)
    if empty.size == 0:
        return False
    sse = np.bincount(labels, weights=dist2, minlength=k)
    moved = False
    for j in empty:
        candidates = np.where(counts >= 2, sse, -1.0)
        c = int(np.argmax(candidates))
        if candidates[c] <= 0.0:
            break   # every populated cell fits exactly; nothing to move
        rows = np.flatnonzero(labels == c)
        p = int(rows[np.argmax(dist2[rows])])
        labels[p] = j
        sse[c] -= dist2[p]
        dist2[p] = 0.0
        counts[c] -= 1
        counts[j] = 1
        if lower is not None:
            lower[p] = -np.inf   # no bound on the other centroids: forces a scan
        moved = True
    return moved


def _converged(d_prev, d_now, tol, it):
    """Stopping rule of the Lloyd iterations (perfect fit, or relative decrease < tol)."""
    if d_now == 0.0:
        return True
    return it > 0 and (d_prev - d_now) < tol * d_prev


def _lbg_driver(X, n_clusters, eps, tol, max_iter, distortion_threshold, keep, assign):
    """The LBG loop of Table I, shared by :func:`_lbg_kernel` and :func:`_reference_lbg`.

    ``assign`` is an object with ``first(C, group_of) -> (labels, dist2)`` (after a
    split),
    ``next(C, C_old, labels, dist2) -> (labels, dist2)`` (after an update),
    ``sums(labels, k) -> (sums, counts)`` and ``lower_bounds()`` (an array that
    :func:`_reseed_empty` may invalidate, or None).  Returns the fields of :class:`LBGResult`.
    """
    n_rows = X.shape[0]
    C = np.ascontiguousarray(X.mean(axis=0, keepdims=True))
    history, history_k = [], []
    codebooks = {}
    unfilled = False
    sizes, parents = [1], [np.zeros(1, dtype=np.int64)]
    while True:
        k = C.shape[0]
        labels, dist2 = assign.first(C, _groups(sizes, parents))
        d_prev = np.inf
        for it in range(max_iter):
            d_now = float(dist2.sum() / n_rows)
            history.append(d_now)
            history_k.append(k)
            sums, counts = assign.sums(labels, k)
            has_empty = bool((counts == 0).any())
            if (_converged(d_prev, d_now, tol, it) and not has_empty) or it == max_iter - 1:
                break
            if has_empty:
                labels = labels.copy()
                dist2 = dist2.copy()
                _reseed_empty(labels, dist2, counts, assign.lower_bounds())
                sums, counts = assign.sums(labels, k)
            C_old = C
            C = C_old.copy()
            full = counts > 0
            C[full] = sums[full] / counts[full, None]
            labels, dist2 = assign.next(C, C_old, labels, dist2)
            d_prev = d_now
        if has_empty:
            unfilled = True
        d_now = history[-1]
        if k in keep:
            codebooks[k] = (C.copy(), labels.copy())
        if k >= n_clusters or d_now < distortion_threshold:
            break
        sse = np.bincount(labels, weights=dist2, minlength=k)
        C, parent = _split(C, eps, sse, n_clusters)
        sizes.append(C.shape[0])
        parents.append(parent)
    return C, labels, history[-1], history, history_k, codebooks, unfilled


class _GroupAssigner:
    """Exact assignment with Yinyang group bounds kept across the iterations of one size."""

    def __init__(self, X):
        self.X = X
        self.lower = None
        self.n_scans = 0

    def lower_bounds(self):
        return self.lower

    def sums(self, labels, k):
        return _cell_sums(self.X, labels, k)

    def _layout(self, C):
        return np.ascontiguousarray(C.T[:, self.order])

    def first(self, C, group_of):
        n_rows = self.X.shape[0]
        self.group_of = np.ascontiguousarray(group_of, dtype=np.int64)
        self.order = np.argsort(self.group_of, kind="stable").astype(np.int64)
        n_groups = int(self.group_of.max()) + 1
        self.gstart = np.searchsorted(self.group_of[self.order],
                                      np.arange(n_groups + 1)).astype(np.int64)
        labels = np.empty(n_rows, dtype=np.int64)
        dist2 = np.empty(n_rows)
        self.lower = np.empty((n_rows, n_groups))
        _over_blocks(_group_scan, n_rows, self.X, self._layout(C), self.order, self.gstart,
                     labels, dist2, self.lower)
        self.n_scans += n_rows * n_groups
        return labels, dist2

    def next(self, C, C_old, labels, dist2):
        labels = labels.copy()
        dist2 = dist2.copy()
        shift = np.sqrt(((C - C_old) ** 2).sum(axis=1))
        gshift = np.zeros(self.gstart.shape[0] - 1)
        np.maximum.at(gshift, self.group_of, shift)
        self.n_scans += _over_blocks(
            _group_assign, self.X.shape[0], self.X, C, self._layout(C), self.order,
            self.gstart, self.group_of, _half_separation(C), gshift, labels, dist2,
            self.lower, _BOUND_MARGIN)
        return labels, dist2


class _BruteAssigner:
    """Reference assignment: all N x K direct squared distances, then ``argmin``."""

    def __init__(self, X):
        self.X = X

    def lower_bounds(self):
        return None

    def sums(self, labels, k):
        sums = np.zeros((k, self.X.shape[1]))
        np.add.at(sums, labels, self.X)   # row order, like the kernel
        return sums, np.bincount(labels, minlength=k).astype(np.int64)

    def first(self, C, group_of=None):
        d = ((self.X[:, None, :] - C[None, :, :]) ** 2).sum(axis=2)
        labels = np.argmin(d, axis=1).astype(np.int64)
        return labels, d[np.arange(d.shape[0]), labels]

    def next(self, C, C_old, labels, dist2):
        return self.first(C)


def _lbg_kernel(X, n_clusters, eps, tol, max_iter, distortion_threshold, keep):
    """LBG on validated data (C-contiguous float64, ``n_clusters`` <= distinct rows)."""
    return _lbg_driver(X, n_clusters, eps, tol, max_iter, distortion_threshold, keep,
                       _GroupAssigner(X))


def _reference_lbg(X, n_clusters, eps, tol=1e-3, max_iter=50, distortion_threshold=0.0,
                   keep=()):
    """Plain-NumPy LBG with brute-force assignment; the test oracle of :func:`_lbg_kernel`."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    return _lbg_driver(X, n_clusters, np.asarray(eps, dtype=np.float64), tol, max_iter,
                       distortion_threshold, frozenset(keep), _BruteAssigner(X))


def _reference_quantize(X, centroids):
    """Brute-force nearest centroid: ``argmin_j sum_f (x_f - c_jf)^2``."""
    d = ((np.asarray(X)[:, None, :] - np.asarray(centroids)[None, :, :]) ** 2).sum(axis=2)
    return np.argmin(d, axis=1)


# --------------------------------------------------------------------------------------
# validating wrappers
# --------------------------------------------------------------------------------------

def _check_data(X, name="X"):
    try:
        return check_array(X, name, ndim=2)
    except ValueError as exc:
        raise InputError(str(exc)) from None


def _n_distinct_at_least(X, n):
    """Number of distinct rows of ``X`` if it is below ``n``, else ``n``.

    A column with ``n`` distinct values already proves ``n`` distinct rows, which is
    much cheaper than sorting the rows.
    """
    if n <= 1:
        return min(n, X.shape[0])
    Z = X + 0.0   # -0.0 and 0.0 are the same vector
    for f in range(Z.shape[1]):
        if np.unique(Z[:, f]).size >= n:
            return n
    return min(n, np.unique(Z, axis=0).shape[0])


@dataclass
class LBGResult:
    """Result of :func:`lbg`.

    Attributes
    ----------
    centroids : ndarray, shape (n_clusters, F)
        The codebook.
    labels : ndarray of int64, shape (N,)
        Nearest centroid of every row of ``X`` (``labels == quantize(X, centroids)``).
    distortion : float
        Mean squared Euclidean distance of the rows to their centroid.
    distortion_history : list of float
        Distortion after every assignment step, over all codebook sizes in order.
    history_n_clusters : list of int
        Codebook size at each entry of ``distortion_history``; the distortion never
        rises between consecutive entries of equal size.
    n_clusters : int
        Size of the returned codebook (fewer than asked when the data had fewer
        distinct rows, or when ``distortion_threshold`` stopped the splitting).
    codebooks : dict of int to (ndarray (size, F), ndarray (N,))
        ``(centroids, labels)`` at every size in ``keep`` that was reached.
    """

    centroids: np.ndarray
    labels: np.ndarray
    distortion: float
    distortion_history: list = field(default_factory=list)
    history_n_clusters: list = field(default_factory=list)
    n_clusters: int = 0
    codebooks: dict = field(default_factory=dict)


def lbg(X, n_clusters, *, epsilon=0.01, tol=1e-3, max_iter=50, distortion_threshold=0.0,
        keep=()) -> LBGResult:
    """Cluster ``X`` with the Linde-Buzo-Gray algorithm (paper Table I).

    Parameters
    ----------
    X : array_like, shape (N, F)
        Feature vectors, one per row (in the paper, the z-scored positions and
        velocities ``alpha_{n,m}`` of all demonstrations stacked, Section II-B).
    n_clusters : int
        Codebook size to reach, >= 1 (the paper's ``k = 64`` for key points and
        ``Q = 256`` for the HMM codebook).  Need not be a power of two: the last
        split only splits the ``n_clusters - k`` cells with the largest total
        squared distance.  If ``X`` has fewer distinct rows, it is reduced to
        their number with a :class:`KeytrajWarning`.
    epsilon : float, default 0.01
        Size of the split, > 0: the perturbation vector is
        ``eps = epsilon * X.std(axis=0)``, added and subtracted (Table I, step 2).
    tol : float, default 1e-3
        Lloyd iterations at one size stop when the relative decrease of the
        distortion, ``(D_prev - D) / D_prev``, is below ``tol`` (or ``D == 0``).
    max_iter : int, default 50
        Largest number of assignment steps at one codebook size.
    distortion_threshold : float, default 0.0
        Stop splitting as soon as the distortion is below this value (Table I,
        step 5).  0 never stops early.
    keep : iterable of int, default ()
        Codebook sizes to return in ``LBGResult.codebooks``.  Each must be on the
        way to ``n_clusters``: a power of two below it, or ``n_clusters`` itself.
        Since the algorithm is deterministic and the way to ``n_clusters`` passes
        through the same splits and iterations, ``lbg(X, 256, keep=(64,))
        .codebooks[64]`` equals ``lbg(X, 64)`` (centroids and labels) and one run
        serves both the key-point and the HMM codebook.  Sizes not reached (early
        stop, reduced ``n_clusters``) are absent.

    Returns
    -------
    LBGResult
        ``centroids`` (n_clusters, F), ``labels`` (N,), ``distortion``,
        ``distortion_history``, ``history_n_clusters``, ``n_clusters``, ``codebooks``.

    Raises
    ------
    InputError
        If ``X`` is not 2-D, is empty or holds NaN or inf.
    ValueError, TypeError
        If an option is out of range or of the wrong type.

    Warns
    -----
    KeytrajWarning
        If ``n_clusters`` exceeds the number of distinct rows of ``X``, or if a cell
        is still empty after ``max_iter`` iterations.

    Notes
    -----
    The distortion is ``D = (1/N) sum_n ||x_n - mu_{label_n}||^2`` and never rises
    within one codebook size (up to rounding): the assignment and the mean update
    each lower it, and re-seeding an empty cell at a data row lowers it by that
    row's squared distance.  Results are deterministic; there is no randomness.

    Examples
    --------
    >>> res = lbg([[0.0], [1.0], [10.0], [11.0]], 2)
    >>> res.centroids.ravel().tolist(), res.distortion
    ([10.5, 0.5], 0.25)
    """
    X = _check_data(X)
    n_clusters = check_int(n_clusters, "n_clusters", min_value=1)
    epsilon = check_float(epsilon, "epsilon", min_value=0.0, min_inclusive=False)
    tol = check_float(tol, "tol", min_value=0.0)
    max_iter = check_int(max_iter, "max_iter", min_value=1)
    distortion_threshold = check_float(distortion_threshold, "distortion_threshold",
                                       min_value=0.0)
    if isinstance(keep, numbers.Integral):
        keep = (keep,)
    keep_set = set()
    for size in keep:
        size = check_int(size, "keep", min_value=1)
        if size != n_clusters and (size >= n_clusters or size & (size - 1)):
            raise ValueError(
                f"keep should hold codebook sizes on the way to n_clusters={n_clusters} "
                f"(powers of two below it, or n_clusters itself), got {size}.")
        keep_set.add(size)

    n_used = _n_distinct_at_least(X, n_clusters)
    if n_used < n_clusters:
        warnings.warn(
            f"n_clusters={n_clusters} exceeds the {n_used} distinct vectors in X; "
            f"using n_clusters={n_used}.", KeytrajWarning, stacklevel=2)
    eps = epsilon * X.std(axis=0)
    C, labels, dist, history, history_k, codebooks, unfilled = _lbg_kernel(
        X, n_used, eps, tol, max_iter, distortion_threshold, frozenset(keep_set))
    if unfilled:
        warnings.warn(
            f"some codebook cells were still empty after max_iter={max_iter} "
            f"iterations; increase max_iter.", KeytrajWarning, stacklevel=2)
    return LBGResult(centroids=C, labels=labels, distortion=float(dist),
                     distortion_history=history, history_n_clusters=history_k,
                     n_clusters=int(C.shape[0]), codebooks=codebooks)


def _check_centroids(X, centroids):
    C = _check_data(centroids, "centroids")
    if C.shape[1] != X.shape[1]:
        raise InputError(f"centroids should have {X.shape[1]} columns like X, got shape "
                         f"{C.shape}.")
    return C


def quantize(X, centroids) -> np.ndarray:
    """Label every row of ``X`` with its nearest centroid (vector quantisation, Sec. III-A).

    Parameters
    ----------
    X : array_like, shape (N, F)
    centroids : array_like, shape (K, F)

    Returns
    -------
    labels : ndarray of int64, shape (N,)
        ``argmin_j sum_f (X[n, f] - centroids[j, f])^2``, lowest ``j`` on ties.  The
        direct form of the distance is used (no ``||x||^2 - 2 x.c + ||c||^2``); memory
        is O(K) per row, so no chunking is needed.
    """
    X = _check_data(X)
    C = _check_centroids(X, centroids)
    labels = np.empty(X.shape[0], dtype=np.int64)
    _full_scan(X, np.ascontiguousarray(C.T), labels, np.empty(X.shape[0]),
               np.empty(X.shape[0]))
    return labels


def _check_labels(labels, name="labels"):
    arr = np.asarray(labels)
    if arr.ndim != 1:
        raise InputError(f"{name} should be a 1-D array, got an array with shape "
                         f"{arr.shape}.")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise InputError(f"{name} should hold integers, got dtype {arr.dtype}.")
    return arr.astype(np.int64, copy=False)


def label_transitions(labels) -> np.ndarray:
    """Indices where the label changes: candidate key points (Section II-B).

    Parameters
    ----------
    labels : array_like of int, shape (N,)
        Cluster labels of *one* demonstration in time order (apply per demonstration:
        the join between two demonstrations is not a transition).

    Returns
    -------
    ndarray of intp, shape (n_transitions,)
        Every ``n >= 1`` with ``labels[n] != labels[n - 1]``, increasing.

    Examples
    --------
    >>> label_transitions([3, 3, 1, 1, 1, 3, 2]).tolist()
    [2, 5, 6]
    """
    arr = _check_labels(labels)
    return np.flatnonzero(arr[1:] != arr[:-1]) + 1


def distortion(X, centroids, labels) -> float:
    """Mean squared Euclidean distance of the rows of ``X`` to their centroid.

    Parameters
    ----------
    X : array_like, shape (N, F)
    centroids : array_like, shape (K, F)
    labels : array_like of int, shape (N,)
        Values in ``[0, K)``.

    Returns
    -------
    float
        ``(1/N) sum_n ||X[n] - centroids[labels[n]]||^2``.
    """
    X = _check_data(X)
    C = _check_centroids(X, centroids)
    lab = _check_labels(labels)
    if lab.shape[0] != X.shape[0]:
        raise InputError(f"labels should have one entry per row of X ({X.shape[0]}), got "
                         f"shape {lab.shape}.")
    if lab.min() < 0 or lab.max() >= C.shape[0]:
        raise InputError(f"labels should lie in [0, {C.shape[0]}) for {C.shape[0]} "
                         f"centroids, got values from {lab.min()} to {lab.max()}.")
    return float(((X - C[lab]) ** 2).sum() / X.shape[0])


@dataclass(frozen=True)
class Codebooks:
    """The two codebooks of the pipeline (Sections II-B and III-A).

    Attributes
    ----------
    candidates : ndarray (k', F)
        The k LBG clusters whose label transitions are the candidate key points.
    symbols : ndarray (Q', F)
        The vector-quantisation codebook of the HMM's Q symbols.
    stride : int
        The codebooks were trained on every ``stride``-th feature vector.
    n_fitted : int
        Centroids of the larger run; fewer than ``max(k, Q)`` when the data has too few
        distinct feature vectors.
    """

    candidates: np.ndarray
    symbols: np.ndarray
    stride: int
    n_fitted: int


def fit_codebooks(U, n_clusters: int, n_symbols: int, *, epsilon: float, tol: float,
                  max_samples: int) -> Codebooks:
    """LBG codebooks of k and Q centroids on the feature vectors ``U`` (N, F).

    One LBG run to max(k, Q) serves both codebooks: LBG doubles 1, 2, 4, ..., so the
    run to Q = 256 passes through the exact 64-centroid codebook (``keep``); a smaller
    size that is not a power of two gets a run of its own.  The codebooks are trained
    on every s-th vector, s = ceil(N / max_samples), and then quantise every frame: at
    100 Hz after smoothing, neighbouring frames are nearly equal, and this keeps the
    clustering cost bounded on long recordings.  Prior validation of the sizes is
    assumed.
    """
    U = np.asarray(U)
    k, q = int(n_clusters), int(n_symbols)
    stride = max(1, -(-U.shape[0] // int(max_samples)))
    big, small = max(k, q), min(k, q)
    train = np.ascontiguousarray(U[::stride])
    opts = dict(epsilon=epsilon, tol=tol)
    if small & (small - 1) == 0 or small == big:
        res = lbg(train, big, keep=(small,), **opts)
        # the data may support fewer clusters than asked: then the whole codebook serves
        cent_small = res.codebooks[small][0] if small in res.codebooks else res.centroids
    else:  # a size that is not a power of two is never passed on the way
        res = lbg(train, big, **opts)
        cent_small = lbg(train, small, **opts).centroids
    cent_large = res.centroids
    if k <= q:
        return Codebooks(cent_small, cent_large, stride, int(res.n_clusters))
    return Codebooks(cent_large, cent_small, stride, int(res.n_clusters))


__all__ += ["Codebooks", "fit_codebooks"]
