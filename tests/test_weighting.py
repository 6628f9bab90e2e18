"""Tests of keytraj.weighting: eqs. (6) and (7) on hand-worked values and laws."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from keytraj.weighting import (
    _reference_cluster_rmse,
    cluster_rmse,
    epsilon_thresholds,
    weights_from_rmse,
)


# ----------------------------------------------------------------------------- eq. (6)
def test_cluster_rmse_hand_made_three_demo_cluster():
    # cluster 0: (0,0), (2,0), (1,3) -> centroid (1,1); squared distances 2, 2, 4
    # cluster 1: all at (5,5) -> 0
    kp = np.array([[[0.0, 0.0], [5.0, 5.0]],
                   [[2.0, 0.0], [5.0, 5.0]],
                   [[1.0, 3.0], [5.0, 5.0]]])
    null = np.zeros((3, 2), dtype=bool)
    np.testing.assert_allclose(cluster_rmse(kp, null), [np.sqrt(8.0 / 3.0), 0.0])


def test_cluster_rmse_excludes_null_members():
    kp = np.array([[[0.0, 0.0]], [[2.0, 0.0]], [[1.0, 3.0]], [[np.nan, np.nan]], [[0.0, 0.0]]])
    null = np.array([[False], [False], [False], [True], [True]])
    # null members are ignored whatever they hold (NaN, or zeros as in the paper)
    np.testing.assert_allclose(cluster_rmse(kp, null), [np.sqrt(8.0 / 3.0)])


def test_cluster_rmse_is_a_mean_not_a_sum():
    # the same spread with 2 or with 4 members gives the same RMSE
    two = np.array([[[-1.0]], [[1.0]]])
    four = np.array([[[-1.0]], [[1.0]], [[-1.0]], [[1.0]]])
    assert cluster_rmse(two, np.zeros((2, 1), bool))[0] == pytest.approx(1.0)
    assert cluster_rmse(four, np.zeros((4, 1), bool))[0] == pytest.approx(1.0)


def test_cluster_rmse_fewer_than_two_members_is_nan():
    kp = np.zeros((3, 3, 2))
    null = np.array([[False, True, True], [False, False, True], [True, True, True]])
    out = cluster_rmse(kp, null)
    assert out[0] == 0.0 and np.isnan(out[1]) and np.isnan(out[2])


def test_cluster_rmse_kernel_matches_loop_reference():
    rng = np.random.default_rng(0)
    kp = rng.normal(size=(6, 20, 3))
    null = rng.random((6, 20)) < 0.3
    kp[null] = np.nan
    np.testing.assert_allclose(cluster_rmse(kp, null), _reference_cluster_rmse(kp, null),
                               rtol=1e-12, equal_nan=True)


def test_cluster_rmse_errors():
    kp = np.zeros((2, 3, 2))
    with pytest.raises(ValueError, match=r"null_mask should have shape \(M, J\) = \(2, 3\)"):
        cluster_rmse(kp, np.zeros((3, 2), bool))
    with pytest.raises(TypeError, match="null_mask should be a boolean array, got dtype int"):
        cluster_rmse(kp, np.zeros((2, 3), int))
    kp[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match=r"finite where null_mask is False; key_points\[1, 2\]"):
        cluster_rmse(kp, np.zeros((2, 3), bool))
    with pytest.raises(ValueError, match="key_points should be a 3-D array"):
        cluster_rmse(np.zeros((2, 3)), np.zeros((2, 3), bool))
    # two NaN entries: the message names the first one and counts both
    kp[0, 1, 1] = np.nan
    with pytest.raises(ValueError, match=r"key_points\[0, 1\] has NaN \(2 such entries\)"):
        cluster_rmse(kp, np.zeros((2, 3), bool))


def test_reference_oracle_skips_short_clusters_and_goes_on():
    # the loop oracle itself, by hand: a cluster of fewer than 2 members in the middle
    # is NaN and the clusters after it are still computed
    kp = np.array([[[0.0], [1.0], [4.0]], [[2.0], [9.0], [6.0]]])
    null = np.array([[False, True, False], [False, False, False]])
    out = _reference_cluster_rmse(kp, null)
    np.testing.assert_allclose(out, [1.0, np.nan, 1.0])
    np.testing.assert_allclose(cluster_rmse(kp, null), out)


# ----------------------------------------------------------------------------- thresholds
def test_epsilon_thresholds_hand_example():
    rmse = [1.0, 2.0, 3.0, 4.0, 100.0, np.nan]
    # median 3; |r - 3| = 2, 1, 0, 1, 97 -> MAD 1 -> s = 1.4826
    lo, hi = epsilon_thresholds(rmse)
    assert lo == pytest.approx(3.0 + 0.5 * 1.4826)
    assert hi == pytest.approx(3.0 + 2.0 * 1.4826)
    lo, hi = epsilon_thresholds(rmse, epsilon_low=-1.0, epsilon_high=1.0)
    assert (lo, hi) == pytest.approx((3.0 - 1.4826, 3.0 + 1.4826))


def test_epsilon_thresholds_degenerate_spreads():
    # MAD 0 -> plain std: [1, 1, 1, 5] has mean 2, variance (1+1+1+9)/4 = 3
    lo, hi = epsilon_thresholds([1.0, 1.0, 1.0, 5.0])
    assert (lo, hi) == pytest.approx((1.0 + 0.5 * np.sqrt(3.0), 1.0 + 2.0 * np.sqrt(3.0)))
    assert epsilon_thresholds([0.7, 0.7, np.nan]) == (0.7, 0.7)


def test_epsilon_thresholds_do_not_zero_every_weight():
    # RMSEs large compared with their spread: the literal "0.5 sigma, 2 sigma" reading
    # would put every cluster above eps_max
    rmse = 10.0 + np.random.default_rng(1).normal(0.0, 1.0, 40)
    literal_max = 2.0 * rmse.std()
    assert (rmse > literal_max).all()
    w = weights_from_rmse(rmse, *epsilon_thresholds(rmse))
    assert (w == 1.0).mean() > 0.5 and (w < 1.0).any()


def test_epsilon_thresholds_errors():
    with pytest.raises(ValueError, match="at least one finite value, got all 2 NaN"):
        epsilon_thresholds([np.nan, np.nan])
    with pytest.raises(ValueError, match=r"epsilon_low=3.0 should be <= epsilon_high=2.0"):
        epsilon_thresholds([1.0, 2.0], epsilon_low=3.0)


# ----------------------------------------------------------------------------- eq. (7)
def test_weights_eq7_hand_values():
    rmse = [0.5, 1.0, 1.5, 2.0, 2.75, 3.0, 4.0, np.nan]
    w = weights_from_rmse(rmse, 1.0, 3.0)
    #          below, at min, between: (3 - r) / 2,  at max, above, nan
    np.testing.assert_allclose(w, [1.0, 1.0, 0.75, 0.5, 0.125, 0.0, 0.0, 0.0])


def test_weights_step_when_thresholds_equal():
    np.testing.assert_array_equal(weights_from_rmse([0.1, 0.5, 0.5000001, 2.0], 0.5, 0.5),
                                  [1.0, 1.0, 0.0, 0.0])


def test_weights_errors():
    with pytest.raises(ValueError, match=r"epsilon_min=2.0 should be <= epsilon_max=1.0"):
        weights_from_rmse([1.0], 2.0, 1.0)
    with pytest.raises(ValueError, match=r"rmse should be >= 0, got rmse\[1\]=-0.5"):
        weights_from_rmse([1.0, -0.5], 0.0, 1.0)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, st.integers(1, 30),
              elements=st.one_of(st.just(np.nan), st.floats(0.0, 1e3))),
       st.floats(0.0, 2.0), st.floats(0.0, 5.0))
def test_weights_in_unit_interval_and_non_increasing(rmse, low, extra):
    if np.isnan(rmse).all():
        return
    lo, hi = epsilon_thresholds(rmse, epsilon_low=low, epsilon_high=low + extra)
    w = weights_from_rmse(rmse, lo, hi)
    assert ((w >= 0.0) & (w <= 1.0)).all()
    assert (w[np.isnan(rmse)] == 0.0).all()
    ok = ~np.isnan(rmse)
    order = np.argsort(rmse[ok], kind="stable")
    assert (np.diff(w[ok][order]) <= 1e-15).all()
