"""keytraj.lbg against oracles that share none of its code.

``table1_lbg`` is a plain-NumPy LBG written from the paper's Table I and the
conventions in keytraj.lbg's module docstring (additive split +-eps, the cells with
the largest total squared distance split last, Lloyd iterations to a relative
distortion decrease, empty cells re-seeded at the farthest vector of the worst
cell). ``kmeans_lbg`` replaces its Lloyd iterations by scikit-learn's KMeans seeded
with the same split codebook at every level. Neither calls ``_lbg_driver``,
``_split``, ``_reseed_empty`` or ``_converged``.
"""
import numpy as np
import pytest
from sklearn.cluster import KMeans
from sklearn.datasets import make_blobs

from keytraj.lbg import lbg


def _assign(X, C):
    d = ((X[:, None, :] - C[None, :, :]) ** 2).sum(axis=2)
    labels = d.argmin(axis=1)          # ties: lowest index
    return labels, d[np.arange(X.shape[0]), labels]


def _split(C, eps, sse, n_target):
    k = C.shape[0]
    if 2 * k <= n_target:
        chosen = list(range(k))
    else:   # only the n_target - k worst cells (largest total squared distance)
        order = sorted(range(k), key=lambda j: (-sse[j], j))
        chosen = sorted(order[:n_target - k])
    plus = C.copy()
    for j in chosen:
        plus[j] = C[j] + eps
    return np.vstack([plus] + [C[j] - eps for j in chosen])


def table1_lbg(X, n_clusters, *, epsilon=0.01, tol=1e-3, max_iter=50):
    """Table I: returns centroids, labels and the distortion after every assignment."""
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    eps = epsilon * X.std(axis=0)
    C = X.mean(axis=0, keepdims=True)
    history = []
    while True:
        k = C.shape[0]
        labels, d2 = _assign(X, C)
        d_prev = None
        for it in range(max_iter):
            d = d2.sum() / n
            history.append((k, d))
            counts = np.bincount(labels, minlength=k)
            empty = np.flatnonzero(counts == 0)
            converged = d == 0.0 or (d_prev is not None and d_prev - d < tol * d_prev)
            if (converged and empty.size == 0) or it == max_iter - 1:
                break
            for j in empty:   # re-seed: farthest vector of the worst cell of >= 2
                sse = np.array([d2[labels == c].sum() if counts[c] >= 2 else -1.0
                                for c in range(k)])
                c = int(np.argmax(sse))
                if sse[c] <= 0:
                    break
                rows = np.flatnonzero(labels == c)
                p = rows[int(np.argmax(d2[rows]))]
                labels[p], d2[p] = j, 0.0
                counts[c] -= 1
                counts[j] = 1
            C = C.copy()
            for j in range(k):
                if counts[j]:
                    C[j] = X[labels == j].mean(axis=0)
            labels, d2 = _assign(X, C)
            d_prev = d
        if k >= n_clusters:
            return C, labels, history
        sse = np.bincount(labels, weights=d2, minlength=k)
        C = _split(C, eps, sse, n_clusters)


def kmeans_lbg(X, n_clusters, *, epsilon=0.01):
    """LBG whose Lloyd iterations are scikit-learn's KMeans from the split codebook."""
    X = np.asarray(X, dtype=float)
    eps = epsilon * X.std(axis=0)
    C = X.mean(axis=0, keepdims=True)
    while C.shape[0] < n_clusters:
        labels, d2 = _assign(X, C)
        sse = np.bincount(labels, weights=d2, minlength=C.shape[0])
        C = _split(C, eps, sse, n_clusters)
        km = KMeans(C.shape[0], init=C, n_init=1, tol=0.0, max_iter=3000).fit(X)
        C = km.cluster_centers_
    return C, km.inertia_ / X.shape[0]


def _random_walk(seed, n=1500, f=4):
    return np.cumsum(np.random.default_rng(seed).normal(size=(n, f)), axis=0)


CASES = {
    "random walk, k=16": (lambda: _random_walk(0), 16),
    "random walk, k=37 (not a power of two)": (lambda: _random_walk(1), 37),
    "z-scored random walk, k=64": (lambda: (lambda X: (X - X.mean(0)) / X.std(0))(
        _random_walk(2, 3000, 6)), 64),
    "blobs, k=12": (lambda: make_blobs(800, centers=5, n_features=3, random_state=3)[0], 12),
    # many duplicates: splitting a cell of equal vectors leaves mu - eps empty
    "duplicates (empty cells re-seeded)": (lambda: np.vstack(
        [np.zeros((60, 2)), np.repeat([[10.0, 0], [0, 10.0], [10, 10]], 3, axis=0),
         np.random.default_rng(4).normal(size=(30, 2)) * 0.1 + [5, 5]]), 8),
}


@pytest.mark.parametrize("case", list(CASES))
def test_same_codebook_as_table1_oracle(case):
    make, k = CASES[case]
    X = make()
    res = lbg(X, k)
    C, labels, history = table1_lbg(X, k)
    assert res.n_clusters == k
    np.testing.assert_array_equal(res.labels, labels)
    np.testing.assert_allclose(res.centroids, C, rtol=1e-9, atol=1e-9 * np.abs(X).max())
    assert res.history_n_clusters == [h[0] for h in history]
    np.testing.assert_allclose(res.distortion_history, [h[1] for h in history], rtol=1e-9)
    assert res.distortion == pytest.approx(history[-1][1], rel=1e-9)


def test_stopping_rule_is_relative_not_absolute():
    # Scaling the data by 1e3 scales every distortion by 1e6: a relative rule runs the
    # same iterations (history scaled by 1e6), an absolute one would stop elsewhere.
    X = _random_walk(5, 1000, 3)
    a, b = lbg(X, 16), lbg(1e3 * X, 16)
    assert a.history_n_clusters == b.history_n_clusters
    np.testing.assert_allclose(np.asarray(b.distortion_history) / 1e6, a.distortion_history,
                               rtol=1e-8)
    _, _, hist = table1_lbg(1e3 * X, 16)
    assert len(hist) == len(b.distortion_history)


@pytest.mark.parametrize("tol", [1e-1, 1e-2, 1e-5])
def test_tolerance_matches_oracle(tol):
    X = _random_walk(6, 1200, 4)
    res = lbg(X, 32, tol=tol)
    C, labels, history = table1_lbg(X, 32, tol=tol)
    assert res.history_n_clusters == [h[0] for h in history]
    np.testing.assert_allclose(res.distortion_history, [h[1] for h in history], rtol=1e-9)


@pytest.mark.parametrize("epsilon", [0.001, 0.1])
def test_split_size_matches_oracle(epsilon):
    X = make_blobs(600, centers=6, n_features=2, random_state=7)[0]
    res = lbg(X, 8, epsilon=epsilon)
    C, labels, _ = table1_lbg(X, 8, epsilon=epsilon)
    np.testing.assert_array_equal(res.labels, labels)
    np.testing.assert_allclose(res.centroids, C, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("case", ["random walk, k=16", "z-scored random walk, k=64",
                                  "random walk, k=37 (not a power of two)", "16 blobs, k=16"])
def test_same_fixed_point_as_kmeans_run_from_the_same_splits(case):
    # Run to a fixed point (tol 1e-12), LBG is Lloyd from the split codebook at every
    # level, and so is kmeans_lbg (scikit-learn's Lloyd, tol 0): same distortion.
    make, k = CASES.get(case, (lambda: make_blobs(1000, centers=16, n_features=3,
                                                   random_state=0)[0], 16))
    X = make()
    res = lbg(X, k, tol=1e-12, max_iter=2000)
    C, inertia = kmeans_lbg(X, k)
    assert res.distortion == pytest.approx(inertia, rel=1e-9)
    np.testing.assert_allclose(res.centroids, C, rtol=1e-7, atol=1e-7 * np.abs(X).max())


def test_default_tolerance_stops_above_the_fixed_point_but_below_the_previous_level():
    # tol = 1e-3 ends each level before the fixed point: above it, and measured 17 %
    # above on this case (so the pipeline's k = 64 codebook is not converged), but
    # always far below the distortion of half as many clusters.
    make, k = CASES["z-scored random walk, k=64"]
    X = make()
    res = lbg(X, k)
    _, inertia = kmeans_lbg(X, k)
    assert inertia <= res.distortion <= 1.25 * inertia
    half = lbg(X, k // 2).distortion
    assert res.distortion < 0.8 * half
