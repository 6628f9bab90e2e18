"""Tests of keytraj.lbg: LBG clustering (Table I) and vector quantisation (Sec. III-A)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays
from sklearn.cluster import KMeans
from sklearn.datasets import make_blobs

from keytraj._validation import InputError, KeytrajWarning
from keytraj.lbg import (_reference_lbg, _reference_quantize, distortion,
                         label_transitions, lbg, quantize)


def _levels(res):
    """distortion_history split into runs of equal codebook size."""
    out, sizes = {}, res.history_n_clusters
    for d, k in zip(res.distortion_history, sizes):
        out.setdefault(k, []).append(d)
    return out


# ------------------------------------------------------------------ hand-worked cases

def test_two_pairs_1d():
    # mean 5.5; split 5.5 +- eps: {10, 11} -> 5.5 + eps (index 0), {0, 1} -> index 1.
    res = lbg([[0.0], [1.0], [10.0], [11.0]], 2)
    np.testing.assert_allclose(res.centroids.ravel(), [10.5, 0.5])
    assert res.distortion == pytest.approx(0.25)
    np.testing.assert_array_equal(res.labels, [1, 1, 0, 0])
    assert res.n_clusters == 2
    # k=1: D = mean((x - 5.5)^2) = (30.25 + 20.25) * 2 / 4 = 25.25
    assert res.distortion_history[0] == pytest.approx(25.25)
    assert res.history_n_clusters[0] == 1


def test_split_direction_is_std_vector():
    # Mean (0, 0); std = (sqrt(4.5), sqrt(15.625)) = (2.12, 3.95), so eps points mostly
    # along y.  After the split the cells are cut by the hyperplane eps . x = 0:
    # (3, -2.5) has eps . x = 0.01 (6.36 - 9.88) < 0, so it joins mu - eps (index 1),
    # whereas a uniform eps = (c, c) would send it to mu + eps (3 - 2.5 > 0).
    X = np.array([[0.0, 5.0], [0.0, -5.0], [3.0, -2.5], [-3.0, 2.5]])
    res = lbg(X, 2, max_iter=1)   # only the assignment right after the split
    eps = 0.01 * X.std(axis=0)
    np.testing.assert_allclose(res.centroids, [eps, -eps])
    np.testing.assert_array_equal(res.labels, [0, 1, 1, 0])
    # Lloyd then stays with {(0,5), (-3,2.5)} and {(0,-5), (3,-2.5)}:
    # centroids (-1.5, 3.75), (1.5, -3.75); D = 1.5^2 + 1.25^2 = 3.8125.
    res = lbg(X, 2)
    np.testing.assert_allclose(res.centroids, [[-1.5, 3.75], [1.5, -3.75]])
    assert res.distortion == pytest.approx(3.8125)


def test_additive_split_of_zero_mean():
    # z-scored data has mean exactly 0: a multiplicative split mu (1 +- eps) would
    # give two identical centroids; the additive one splits the data.
    X = np.array([[-1.0], [-1.0], [1.0], [1.0]])
    res = lbg(X, 2)
    np.testing.assert_allclose(np.sort(res.centroids.ravel()), [-1.0, 1.0])
    assert res.distortion == 0.0


def test_three_clusters_not_power_of_two():
    # After k=2 ({0,1,2} and {20,21,22,40,41,42}), only the cell with the largest
    # total squared distance (the right one) is split.
    X = np.array([0, 1, 2, 20, 21, 22, 40, 41, 42], dtype=float)[:, None]
    res = lbg(X, 3)
    assert res.n_clusters == 3 and res.centroids.shape == (3, 1)
    np.testing.assert_allclose(np.sort(res.centroids.ravel()), [1.0, 21.0, 41.0])
    assert res.distortion == pytest.approx(2 / 3)
    assert sorted(set(res.history_n_clusters)) == [1, 2, 3]


@pytest.mark.parametrize("n_clusters", [3, 5, 6, 7, 12, 33])
def test_any_codebook_size(n_clusters):
    X = np.random.default_rng(n_clusters).normal(size=(400, 3))
    res = lbg(X, n_clusters)
    assert res.centroids.shape == (n_clusters, 3)
    assert np.unique(res.labels).size == n_clusters


def test_perfect_fit_stops_without_dividing_by_zero():
    X = np.repeat(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]), 5, axis=0)
    res = lbg(X, 4)
    assert res.distortion == 0.0
    assert np.isfinite(res.distortion_history).all()
    # the first zero distortion ends the run (no 0/0 in the relative rule)
    assert res.distortion_history.index(0.0) == len(res.distortion_history) - 1


def test_distortion_threshold_stops_early():
    X = np.array([0, 1, 2, 20, 21, 22, 40, 41, 42], dtype=float)[:, None]
    full = lbg(X, 8)
    res = lbg(X, 8, distortion_threshold=1.0)   # reached at k=4 or earlier
    assert res.n_clusters < 8
    assert res.distortion < 1.0
    assert all(d >= 1.0 for d, k in zip(full.distortion_history, full.history_n_clusters)
               if k < res.n_clusters and k != res.history_n_clusters[-1])


# ------------------------------------------------------------------ properties

@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(20, 120), st.integers(1, 4)),
              elements=st.floats(-100, 100, allow_nan=False, width=32)),
       st.integers(1, 12))
def test_distortion_never_rises_within_a_size(X, n_clusters):
    n_distinct = np.unique(X, axis=0).shape[0]
    if n_clusters > n_distinct:
        with pytest.warns(KeytrajWarning):
            res = lbg(X, n_clusters)
    else:
        res = lbg(X, n_clusters)
    for k, hist in _levels(res).items():
        h = np.asarray(hist)
        assert np.all(h[1:] <= h[:-1] * (1 + 1e-12) + 1e-12), (k, h)
    assert np.isfinite(res.centroids).all()
    assert res.n_clusters == min(n_clusters, n_distinct)
    assert res.distortion == pytest.approx(distortion(X, res.centroids, res.labels),
                                           rel=1e-12, abs=1e-12)
    np.testing.assert_array_equal(res.labels, quantize(X, res.centroids))


@pytest.mark.parametrize("seed", range(4))
def test_kernel_matches_reference(seed):
    rng = np.random.default_rng(seed)
    X = np.cumsum(rng.normal(size=(1500, 4)), axis=0)
    res = lbg(X, 37, keep=(8, 32))
    C, labels, d, hist, hist_k, books, _ = _reference_lbg(X, 37, 0.01 * X.std(axis=0),
                                                          keep=(8, 32))
    np.testing.assert_array_equal(res.labels, labels)
    np.testing.assert_allclose(res.centroids, C, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res.distortion_history, hist, rtol=1e-12)
    assert res.history_n_clusters == hist_k
    for size in (8, 32):
        np.testing.assert_array_equal(res.codebooks[size][1], books[size][1])


# ------------------------------------------------------------------ empty cells

def test_empty_cell_from_duplicates_is_reseeded():
    # 50 copies of one point and 4 spread points: splitting the duplicate cell
    # leaves mu - eps empty (ties go to the lower index); it must be re-seeded.
    X = np.vstack([np.zeros((50, 2)), [[10, 0], [11, 0], [0, 10], [0, 11]]])
    res = lbg(X, 4)
    assert res.n_clusters == 4
    assert np.isfinite(res.centroids).all()
    assert np.unique(res.labels).size == 4
    assert np.unique(res.centroids, axis=0).shape[0] == 4
    assert res.distortion == pytest.approx(distortion(X, res.centroids, res.labels))


def test_empty_cell_outlier_layout_all_distinct_clusters():
    # Five exact points, each repeated: the only zero-distortion codebook of size 5.
    pts = np.array([[0, 0], [0, 1], [5, 5], [5, 6], [100, 100]], dtype=float)
    X = np.repeat(pts, [30, 30, 3, 3, 1], axis=0)
    res = lbg(X, 5)
    assert res.n_clusters == 5
    assert np.unique(res.labels).size == 5
    assert res.distortion == 0.0
    np.testing.assert_allclose(sorted(map(tuple, res.centroids)), sorted(map(tuple, pts)))


def test_too_many_clusters_warns_and_reduces():
    X = np.repeat(np.array([[0.0], [1.0], [5.0]]), 4, axis=0)
    with pytest.warns(KeytrajWarning, match=r"n_clusters=8 exceeds the 3 distinct"):
        res = lbg(X, 8)
    assert res.n_clusters == 3
    assert res.distortion == 0.0
    with pytest.warns(KeytrajWarning, match=r"n_clusters=5 exceeds the 2 distinct"):
        assert lbg([[0.0, 1.0], [0.0, 1.0], [-0.0, 2.0]], 5).n_clusters == 2


# ------------------------------------------------------------------ keep / pipeline

def test_kept_codebook_equals_separate_run():
    rng = np.random.default_rng(3)
    X = np.cumsum(rng.normal(size=(3000, 6)), axis=0)
    X = (X - X.mean(0)) / X.std(0)
    big = lbg(X, 256, keep=(64,))
    small = lbg(X, 64)
    C64, labels64 = big.codebooks[64]
    np.testing.assert_array_equal(C64, small.centroids)
    np.testing.assert_array_equal(labels64, small.labels)
    assert big.centroids.shape == (256, 6)
    assert big.distortion < small.distortion
    assert big.distortion_history[:len(small.distortion_history)] == small.distortion_history


def test_keep_includes_final_and_rejects_off_path_sizes():
    X = np.random.default_rng(0).normal(size=(200, 2))
    res = lbg(X, 12, keep=(4, 12))
    np.testing.assert_array_equal(res.codebooks[12][0], res.centroids)
    assert res.codebooks[4][0].shape == (4, 2)
    with pytest.raises(ValueError, match=r"keep should hold codebook sizes .* got 6"):
        lbg(X, 12, keep=(6,))
    with pytest.raises(ValueError, match=r"got 16"):
        lbg(X, 12, keep=(16,))


def test_close_to_sklearn_kmeans_on_blobs():
    # With more clusters than blobs, LBG's greedy splitting lands within a few % of
    # k-means++ with 10 restarts (measured 3.8 %). With exactly as many clusters as
    # blobs it can merge two blobs (measured 1.8x on 16 blobs): that case is checked
    # against KMeans run from the same splits in test_lbg_oracle.py, to 1e-9.
    X, _ = make_blobs(n_samples=1000, centers=8, n_features=3, random_state=0)
    res = lbg(X, 16)
    km = KMeans(16, n_init=10, random_state=0).fit(X)
    assert km.inertia_ / len(X) * 0.999 <= res.distortion <= 1.05 * km.inertia_ / len(X)


# ------------------------------------------------------------------ quantize & co

def test_quantize_matches_brute_force():
    rng = np.random.default_rng(5)
    X = rng.normal(size=(3000, 5))
    C = rng.normal(size=(70, 5))
    np.testing.assert_array_equal(quantize(X, C), _reference_quantize(X, C))
    d = ((X[:, None, :] - C[None]) ** 2).sum(-1)
    np.testing.assert_array_equal(quantize(X, C), d.argmin(1))


def test_quantize_ties_go_to_lowest_index():
    np.testing.assert_array_equal(quantize([[0.0], [1.0]], [[1.0], [-1.0], [1.0]]), [0, 0])


def test_label_transitions_hand_example():
    np.testing.assert_array_equal(label_transitions([3, 3, 1, 1, 1, 3, 2, 2]), [2, 5, 6])
    assert label_transitions([4, 4, 4]).size == 0
    assert label_transitions([7]).size == 0


def test_distortion_hand_example():
    X = [[0.0, 0.0], [2.0, 0.0], [0.0, 3.0]]
    assert distortion(X, [[1.0, 0.0], [0.0, 0.0]], [0, 0, 1]) == pytest.approx((1 + 1 + 9) / 3)


# ------------------------------------------------------------------ bad arguments

def test_bad_arguments():
    X = np.random.default_rng(0).normal(size=(10, 2))
    with pytest.raises(ValueError, match=r"n_clusters=0 should be >= 1"):
        lbg(X, 0)
    with pytest.raises(TypeError, match=r"n_clusters should be an integer"):
        lbg(X, 2.5)
    with pytest.raises(InputError,
                       match=r"X should be a 2-D array, got an array with shape \(4,\)"):
        lbg([0.0, 1.0, 2.0, 3.0], 2)
    Xn = X.copy()
    Xn[3, 1] = np.nan
    with pytest.raises(InputError, match=r"X should not contain NaN or inf values \(1 found\)"):
        lbg(Xn, 2)
    with pytest.raises(ValueError, match=r"epsilon=0.0 should be > 0"):
        lbg(X, 2, epsilon=0.0)
    with pytest.raises(ValueError, match=r"max_iter=0 should be >= 1"):
        lbg(X, 2, max_iter=0)
    with pytest.raises(InputError,
                       match=r"centroids should have 2 columns like X, got shape \(3, 3\)"):
        quantize(X, np.zeros((3, 3)))
    with pytest.raises(InputError, match=r"labels should lie in \[0, 2\)"):
        distortion(X, np.zeros((2, 2)), np.full(10, 2))
    with pytest.raises(InputError, match=r"labels should be a 1-D array"):
        label_transitions([[1, 2]])
