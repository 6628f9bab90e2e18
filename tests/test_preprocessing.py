"""Tests of keytraj.preprocessing against hand-worked values and scipy/numpy references."""
import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.ndimage import gaussian_filter1d

from keytraj._validation import KeytrajWarning
from keytraj.preprocessing import (
    ANGLE_COLUMNS,
    FeatureStats,
    _reference_velocities,
    features,
    fill_gaps,
    gaussian_smooth,
    resample_uniform,
    unwrap_angles,
    velocities,
    zscore_fit,
)

nan = np.nan


# ----------------------------------------------------------------------------- resample
def test_resample_uniform_input_is_unchanged():
    t = np.arange(11) * 0.01
    X = np.random.default_rng(0).normal(size=(11, 3))
    t_new, X_new = resample_uniform(t, X)
    np.testing.assert_allclose(t_new, t, atol=1e-15)
    np.testing.assert_allclose(X_new, X, atol=1e-12)


def test_resample_irregular_matches_numpy_interp():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.005, 0.015, size=200))
    X = rng.normal(size=(200, 2))
    t_new, X_new = resample_uniform(t, X, rate=100.0)
    np.testing.assert_allclose(np.diff(t_new), 0.01, atol=1e-12)
    assert t_new[0] == t[0] and t_new[-1] <= t[-1] < t_new[-1] + 0.01 + 1e-12
    for d in range(2):
        np.testing.assert_allclose(X_new[:, d], np.interp(t_new, t, X[:, d]), atol=1e-12)


def test_resample_default_rate_is_median_step_of_unique_times():
    t = np.array([0.0, 0.1, 0.1, 0.2, 0.3, 0.5])  # unique steps 0.1, 0.1, 0.1, 0.2
    t_new, _ = resample_uniform(t, np.arange(6.0))
    np.testing.assert_allclose(t_new, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], atol=1e-12)


def test_resample_averages_duplicated_stamps():
    t = [0.0, 1.0, 1.0, 2.0]
    X = [[0.0, 0.0], [2.0, nan], [4.0, 6.0], [6.0, 6.0]]
    t_new, X_new = resample_uniform(t, X, rate=2.0)
    np.testing.assert_allclose(t_new, [0.0, 0.5, 1.0, 1.5, 2.0])
    # row at t=1 is the mean (3, 6): NaN ignored within the group
    np.testing.assert_allclose(X_new, [[0, 0], [1.5, 3], [3, 6], [4.5, 6], [6, 6]])


def test_resample_keeps_dropouts_as_nan_gaps():
    t = np.arange(6.0)
    X = np.array([0.0, 1.0, nan, 3.0, 4.0, 5.0])
    t_new, X_new = resample_uniform(t, X, rate=2.0)
    # grid points 1.5, 2.0, 2.5 touch the NaN sample; 1.0 and 3.0 are finite samples
    expected = [0, 0.5, 1, nan, nan, nan, 3, 3.5, 4, 4.5, 5]
    np.testing.assert_allclose(X_new, expected)
    assert X_new.shape == t_new.shape  # 1-D in, 1-D out


def test_resample_errors():
    with pytest.raises(ValueError, match=r"t should be non-decreasing; got t\[2\]=0.5"):
        resample_uniform([0.0, 1.0, 0.5], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="same number of samples"):
        resample_uniform([0.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="at least 2 distinct time stamps, got 1"):
        resample_uniform([1.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"rate=0.0 should be > 0"):
        resample_uniform([0.0, 1.0], [1.0, 2.0], rate=0.0)
    with pytest.raises(ValueError, match="t should not contain NaN"):
        resample_uniform([0.0, nan], [1.0, 2.0])


# ----------------------------------------------------------------------------- gaps
def test_fill_gaps_hand_example():
    X = np.array([[nan, 1.0], [2.0, nan], [nan, nan], [nan, 4.0], [8.0, nan]])
    before = X.copy()
    out = fill_gaps(X)
    np.testing.assert_allclose(out, [[2, 1], [2, 2], [4, 3], [6, 4], [8, 4]])
    np.testing.assert_array_equal(np.isnan(X), np.isnan(before))  # input untouched


def test_fill_gaps_max_gap_is_keyword_only():
    with pytest.raises(TypeError):
        fill_gaps(np.array([1.0, nan, 3.0]), 1)


def test_resample_last_grid_point_on_a_sample_after_a_dropout_keeps_the_sample():
    # the last grid point coincides with the last sample, whose neighbour is a dropout:
    # "a grid point that coincides with a sample takes that sample's value"
    t = np.array([0.0, 0.01, 0.02])
    tn, x = resample_uniform(t, np.array([[1.0], [nan], [3.0]]), rate=100.0)
    np.testing.assert_allclose(tn, t)
    assert np.isnan(x[1, 0]) and x[0, 0] == 1.0 and x[2, 0] == 3.0


def test_fill_gaps_max_gap_leaves_long_runs():
    x = np.array([0.0, nan, 2.0, nan, nan, nan, 6.0, nan])
    np.testing.assert_allclose(fill_gaps(x, max_gap=1), [0, 1, 2, nan, nan, nan, 6, 6])
    np.testing.assert_allclose(fill_gaps(x), [0, 1, 2, 3, 4, 5, 6, 6])


def test_fill_gaps_all_nan_column_names_it():
    with pytest.raises(ValueError, match="X column 1 is NaN in all 3 samples") as info:
        fill_gaps(np.array([[1.0, nan], [2.0, nan], [3.0, nan]]))
    assert type(info.value) is ValueError


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, st.integers(2, 40),
              elements=st.one_of(st.just(nan), st.floats(-10, 10))))
def test_fill_gaps_matches_interp_over_finite_samples(x):
    ok = np.isfinite(x)
    if not ok.any():
        return
    out = fill_gaps(x)
    idx = np.arange(x.size)
    np.testing.assert_allclose(out, np.interp(idx, idx[ok], x[ok]))
    np.testing.assert_array_equal(out[ok], x[ok])


# ----------------------------------------------------------------------------- smoothing
def test_gaussian_smooth_matches_matlab_smoothdata():
    # MATLAB R2017a: smoothdata(g, 'gaussian', 5), published by MathWorks staff in
    # MATLAB Answers 406563 ("How does smoothdata ... define the standard deviation").
    g = [0.27, -0.13, 0.3, -0.1, -0.12, -0.01, -0.21, -0.13, -0.11, -0.05, -0.26, 0.04]
    matlab = [0.1330, 0.0861, 0.0728, -0.0039, -0.0703, -0.0971, -0.1313, -0.1338,
              -0.1139, -0.1154, -0.1196, -0.0715]
    np.testing.assert_allclose(gaussian_smooth(g, 5), matlab, atol=6e-5)


@pytest.mark.parametrize("window", [3, 5, 10, 11])
def test_gaussian_smooth_interior_equals_scipy_gaussian_filter(window):
    X = np.random.default_rng(2).normal(size=(60, 3))
    ours = gaussian_smooth(X, window)
    ref = gaussian_filter1d(X, window / 5, axis=0, radius=window // 2)
    r = window // 2
    np.testing.assert_allclose(ours[r:-r], ref[r:-r], atol=1e-12)


def test_gaussian_smooth_keeps_levels_at_the_ends():
    x = np.full(30, 5.0)
    np.testing.assert_allclose(gaussian_smooth(x, 10), 5.0)
    ramp = np.linspace(0.0, 1.0, 30) + 100.0
    out = gaussian_smooth(ramp, 10)
    r = 5
    np.testing.assert_allclose(out[r:-r], ramp[r:-r], atol=1e-12)  # symmetric kernel
    assert 100.0 <= out[0] < ramp[3] and ramp[-4] < out[-1] <= 101.0  # not pulled to 0


def test_gaussian_smooth_small_window_and_nan():
    X = np.random.default_rng(3).normal(size=(5, 2))
    out = gaussian_smooth(X, 1)
    np.testing.assert_array_equal(out, X)
    assert out is not X
    with pytest.raises(ValueError, match="X should not contain NaN"):
        gaussian_smooth([1.0, nan, 2.0])


# ----------------------------------------------------------------------------- angles
def test_unwrap_angles_columns_and_reference():
    cols = ["x", "Roll", "PITCH", "yaw"]
    assert tuple(c.lower() for c in cols[1:]) == ANGLE_COLUMNS
    a = np.array([[3.0, 3.10, 0.1, -3.13],
                  [4.0, -3.10, 0.2, 3.13],
                  [5.0, -3.00, 0.3, nan]])
    out = unwrap_angles(a, cols)
    np.testing.assert_allclose(out[:, 0], [3, 4, 5])  # not an angle: untouched
    np.testing.assert_allclose(out[:, 1], [3.10, -3.10 + 2 * np.pi, -3.0 + 2 * np.pi])
    np.testing.assert_allclose(out[:2, 3], [-3.13, 3.13 - 2 * np.pi])
    assert np.isnan(out[2, 3])

    demo1 = unwrap_angles(np.array([[0.0, 0.0, 0.0, 3.13]]), cols)
    demo2 = unwrap_angles(np.array([[0.0, 0.0, 0.0, -3.13]]), cols,
                          reference=demo1[0, 1:])
    mean_yaw = 0.5 * (demo1[0, 3] + demo2[0, 3])
    assert abs(mean_yaw - np.pi) < 0.02
    assert abs(demo2[0, 3] - demo1[0, 3]) <= np.pi


def test_unwrap_angles_errors():
    with pytest.raises(ValueError, match="columns should name the 2 columns of X, got 1"):
        unwrap_angles(np.zeros((3, 2)), ["yaw"])
    with pytest.raises(ValueError, match=r"reference should have one value per angle column "
                                         r"\(1: \['yaw'\]\), got shape \(2,\)"):
        unwrap_angles(np.zeros((3, 2)), ["x", "yaw"], reference=[0.0, 1.0])


# ----------------------------------------------------------------------------- velocities
def test_velocities_against_loop_reference():
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.005, 0.02, size=50))
    X = rng.normal(size=(50, 3))
    np.testing.assert_allclose(velocities(X, t, p=4), _reference_velocities(X, t, 4),
                               rtol=1e-12)


def test_velocities_hand_example():
    t = np.arange(6.0)
    x = np.array([0.0, 1.0, 4.0, 9.0, 16.0, 25.0])  # x = t**2
    # p=1: v_n = (x_{n+1} - x_{n-1}) / 2 = 2 t_n for n = 1..4, held at the ends
    np.testing.assert_allclose(velocities(x, t, p=1), [2, 2, 4, 6, 8, 8])
    # p=2: v_2 = (16 - 0)/4 = 4, v_3 = (25 - 1)/4 = 6
    np.testing.assert_allclose(velocities(x, t, p=2), [4, 4, 4, 6, 6, 6])


def test_velocities_exact_for_linear_motion_irregular_time():
    t = np.cumsum(np.random.default_rng(5).uniform(0.01, 0.03, size=80))
    X = np.column_stack([3.0 * t + 1.0, -0.5 * t])
    np.testing.assert_allclose(velocities(X, t, p=20), np.tile([3.0, -0.5], (80, 1)))


def test_velocities_reduces_p_with_warning():
    t = np.arange(10.0)
    x = t ** 2
    with pytest.warns(KeytrajWarning, match=r"p=20 needs at least 2p\+2=42 samples, got "
                                            r"N=10; using p=4"):
        v = velocities(x, t, p=20)
    np.testing.assert_allclose(v, _reference_velocities(x[:, None], t, 4)[:, 0])
    with pytest.warns(KeytrajWarning, match="using p=1"):
        velocities([0.0, 1.0, 3.0], [0.0, 1.0, 2.0], p=5)


def test_velocities_errors():
    with pytest.raises(ValueError, match=r"at least 3 samples .* got shape \(2,\)"):
        velocities([0.0, 1.0], [0.0, 1.0])
    with pytest.raises(ValueError, match=r"t should be strictly increasing; got t\[2\]=1.0"):
        velocities([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 1.0, 2.0], p=1)
    with pytest.raises(ValueError, match=r"p=0 should be >= 1"):
        velocities([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], p=0)


# ----------------------------------------------------------------------------- z-score
def test_zscore_fit_over_all_demos_and_constant_column():
    rng = np.random.default_rng(6)
    a = np.column_stack([rng.normal(size=7), np.full(7, 0.1)])
    b = np.column_stack([rng.normal(size=4) + 3, np.full(4, 0.1)])
    mean, scale = zscore_fit([a, b])
    both = np.vstack([a, b])
    np.testing.assert_allclose(mean, both.mean(axis=0))
    np.testing.assert_allclose(scale, [both[:, 0].std(), 1.0])
    with pytest.raises(ValueError, match=r"arrays\[1\] should have 2 columns like "
                                         r"arrays\[0\], got shape \(4, 1\)"):
        zscore_fit([a, b[:, :1]])


def test_features_normalised_over_all_demos():
    rng = np.random.default_rng(7)
    X_list = [np.cumsum(rng.normal(size=(n, 2)), axis=0) for n in (60, 80)]
    t_list = [np.arange(n) * 0.01 for n in (60, 80)]
    alpha, stats = features(X_list, t_list, p=5)
    assert [a.shape for a in alpha] == [(60, 4), (80, 4)]
    stacked = np.vstack(alpha)
    np.testing.assert_allclose(stacked.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(stacked.std(axis=0), 1.0)
    assert stats.p == 5
    v0 = _reference_velocities(X_list[0], t_list[0], 5)
    np.testing.assert_allclose(alpha[0][:, 2:], (v0 - stats.velocity_mean) / stats.velocity_scale)
    np.testing.assert_allclose(alpha[1][:, :2],
                               (X_list[1] - stats.position_mean) / stats.position_scale)


def test_features_one_delay_for_all_demos():
    X_list = [np.arange(30.0)[:, None] ** 2, np.arange(8.0)[:, None] ** 2]
    t_list = [np.arange(30.0), np.arange(8.0)]
    with pytest.warns(KeytrajWarning, match=r"p=20 needs at least 2p\+2=42 samples, but the "
                                            r"shortest demonstration has N=8; using p=3"):
        alpha, stats = features(X_list, t_list, p=20)
    assert stats.p == 3
    with pytest.raises(ValueError, match=r"t_list\[1\] should have one time stamp per "
                                         r"sample \(8\)"):
        features(X_list, [np.arange(30.0), np.arange(7.0)], p=3)
    with pytest.raises(ValueError, match=r"t_list\[1\] should have one time stamp per "
                                         r"sample \(8\), got shape \(9,\)"):
        features(X_list, [np.arange(30.0), np.arange(9.0)], p=3)


def test_zscore_fit_takes_a_stack_of_equal_length_demos_as_a_list():
    rng = np.random.default_rng(8)
    a, b = rng.normal(size=(5, 3)), rng.normal(size=(5, 3)) + 2
    for got, want in zip(zscore_fit(np.stack([a, b])), zscore_fit([a, b])):
        np.testing.assert_array_equal(got, want)
    # a single 2-D array is one demonstration
    for got, want in zip(zscore_fit(a), zscore_fit([a])):
        np.testing.assert_array_equal(got, want)


def test_feature_stats_round_trip_from_arrays():
    stats = FeatureStats([0.0], [1.0], [2.0], [3.0], 4)
    back = FeatureStats(**{f.name: np.asarray(getattr(stats, f.name))
                           for f in dataclasses.fields(stats)})
    assert back.p == 4 and isinstance(back.p, int)
    np.testing.assert_array_equal(back.velocity_scale, [3.0])


@pytest.mark.parametrize("n", [1, 2, 5, 10, 11, 12, 40])
def test_gaussian_smooth_keeps_the_length_of_short_inputs(n):
    # oracle: scipy.ndimage's zero-padded correlation, renormalised ("shrink" ends)
    from scipy.ndimage import convolve1d

    from keytraj.preprocessing import _gaussian_kernel

    x = np.random.default_rng(n).normal(size=(n, 2))
    k = _gaussian_kernel(10)
    ref = convolve1d(x, k, axis=0, mode="constant") / \
        convolve1d(np.ones(n), k, mode="constant")[:, None]
    out = gaussian_smooth(x, 10)
    assert out.shape == (n, 2)
    np.testing.assert_allclose(out, ref, atol=1e-12)


def test_fill_gaps_every_column_and_a_long_run_at_the_end():
    # a clean first column must not stop the filling of the next ones
    out = fill_gaps(np.array([[1.0, 1.0], [2.0, nan], [3.0, 3.0]]))
    np.testing.assert_array_equal(out, [[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    # a run longer than max_gap at the very end stays NaN, a short one is filled
    out = fill_gaps(np.array([1.0, 2.0, nan, nan, nan]), max_gap=2)
    np.testing.assert_array_equal(out[:2], [1.0, 2.0])
    assert np.isnan(out[2:]).all()
    np.testing.assert_array_equal(fill_gaps(np.array([1.0, 2.0, nan, nan]), max_gap=2),
                                  [1.0, 2.0, 2.0, 2.0])


def test_unwrap_to_a_reference_several_turns_away():
    X = np.array([[0.1, 5.0], [0.2, 6.0]])
    out = unwrap_angles(X, ["yaw", "x"], reference=[4 * np.pi + 0.15])
    np.testing.assert_allclose(out[:, 0], [4 * np.pi + 0.1, 4 * np.pi + 0.2])
    np.testing.assert_array_equal(out[:, 1], [5.0, 6.0])


def test_features_column_mismatch_names_the_first_demo():
    t = np.arange(30) * 0.01
    with pytest.raises(ValueError, match=r"X_list\[1\] should have 2 columns like X_list\[0\], "
                                         r"got shape \(30, 1\)"):
        features([np.zeros((30, 2)), np.zeros((30, 1))], [t, t], p=3)


def test_output_rate_is_the_given_rate_or_the_recordings_own_with_its_warning():
    """Two recordings at 100 and 400 Hz over 1 s: 500 samples in 2 s of recording."""
    import warnings
    from types import SimpleNamespace

    from keytraj.preprocessing import RATE_SPREAD, output_rate, recording_rate

    raw = [SimpleNamespace(time=np.arange(101) / 100.0, source="slow.csv"),
           SimpleNamespace(time=np.arange(401) / 400.0, source="fast.csv")]
    assert 400 / 100 > RATE_SPREAD
    expected, message = recording_rate(raw)
    assert expected == 250.0 and "slow.csv" in message and "fast.csv" in message
    with pytest.warns(KeytrajWarning, match="rates differ") as caught:
        assert output_rate(raw, stacklevel=1) == expected
    assert caught[0].filename == __file__            # said at the caller's line
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert output_rate(raw, 120) == 120.0        # a given rate: no warning
        assert isinstance(output_rate(raw, 120), float)
        assert output_rate(raw[:1]) == 100.0         # one rate: no warning

