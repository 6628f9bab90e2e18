"""Hand-worked and targeted tests of the learner's small stages (eq. 5, the smoothing
scale, the endpoint weights): each kills a mutation that the end-to-end tests let live."""
import warnings

import numpy as np
import pytest

from keytraj import KeytrajWarning, TrajectoryLearner
from keytraj.keypoints import retimed_key_times
from keytraj.spline import PAPER_STATE_DURATION, effective_smoothing

from conftest import assert_reference_is_most_likely


# ------------------------------------------------------------------------- eq. (5)
def test_eq5_hand_worked():
    # tau_bar = (10, 20.5, 30.25): cumulative sums 0, 10, 30.5, 60.75; L = round(60.75)
    # = 61 frames (int() would give 60), so the last key point is frame 60.
    key_times, L = retimed_key_times([10.0, 20.5, 30.25])
    assert L == 61
    np.testing.assert_array_equal(key_times, [0.0, 10.0, 30.5, 60.0])


def test_eq5_rounds_down_too():
    # sum 30.4 -> L = 30, last key point 29 (the cumulative sum 30.4 is clipped)
    key_times, L = retimed_key_times([10.0, 20.4])
    assert L == 30
    np.testing.assert_array_equal(key_times, [0.0, 10.0, 29.0])


def test_eq5_key_times_that_would_pass_the_end_are_clipped():
    # Short final states: tau_bar = (10, 0.2, 0.2) sums to 10.4, so L = 10 and the
    # last frame is 9, but the cumulative sums 10, 10.2 lie beyond it. Unclipped,
    # the key times would read 0, 10, 10.2, 9: past the end and decreasing.
    key_times, L = retimed_key_times([10.0, 0.2, 0.2])
    assert L == 10
    np.testing.assert_array_equal(key_times, [0.0, 9.0, 9.0, 9.0])
    assert np.all(np.diff(key_times) >= 0)


def test_eq5_rounding_up_of_the_length_is_not_clipped():
    # tau_bar = (5, 4.6): sum 9.6, L = 10, last frame 9; the interior key point 5 stays.
    key_times, L = retimed_key_times(np.array([5.0, 4.6]))
    assert L == 10
    np.testing.assert_array_equal(key_times, [0.0, 5.0, 9.0])


def test_eq5_minimum_length_is_two_frames():
    # sum 0.9 rounds to 1 frame; the generalized trajectory keeps 2 (start and end),
    # and the end key point is frame 1 even though the cumulative sum is 0.9.
    key_times, L = retimed_key_times([0.5, 0.4])
    assert L == 2
    np.testing.assert_array_equal(key_times, [0.0, 0.5, 1.0])


@pytest.mark.parametrize("seed", range(5))
def test_eq5_properties_on_random_durations(seed):
    rng = np.random.default_rng(seed)
    tau = rng.uniform(0.0, 40.0, size=rng.integers(2, 30))
    tau[-3:] *= rng.uniform(0.0, 0.1)   # short final states, as in skipped end states
    key_times, L = retimed_key_times(tau)
    assert L == max(int(round(tau.sum())), 2)
    assert key_times.shape == (tau.size + 1,)
    assert key_times[0] == 0.0 and key_times[-1] == L - 1
    assert np.all(np.diff(key_times) >= 0)
    assert key_times.max() <= L - 1
    # below the end, the key times are the plain cumulative sums of eq. (5)
    cum = np.concatenate([[0.0], np.cumsum(tau)])
    inside = cum < L - 1
    np.testing.assert_allclose(key_times[inside], cum[inside], rtol=0, atol=1e-12)


def test_fitted_key_times_stay_inside_the_generalized_length(small_model):
    m = small_model
    L = m.trajectory_.shape[0]
    t = m.aligned_key_times_[~m.null_mask_]
    assert t.min() >= 0.0 and t.max() <= (L - 1) / m.rate_ + 1e-9
    # tau_bar counts a skipped state as 0 frames: the durations sum to the mean length
    assert m.mean_durations_.sum() == pytest.approx(np.mean(m.lengths_), rel=1e-12)


# ------------------------------------------------------------ effective smoothing
def test_paper_state_duration_is_section_5a():
    # 5522 frames over N_s = 83 states at 100 Hz (Section V-A): 0.665 s
    assert PAPER_STATE_DURATION == pytest.approx(0.6653, abs=1e-4)
    assert PAPER_STATE_DURATION == 5522 / 83 / 100


def test_effective_smoothing_is_the_papers_p_at_the_papers_time_scale():
    for p in (0.5, 0.9, 0.975, 0.999):
        assert effective_smoothing(p, PAPER_STATE_DURATION) == pytest.approx(p, rel=1e-14)
    assert effective_smoothing(1.0, 3.0) == 1.0   # interpolation at any time scale


@pytest.mark.parametrize("factor", [2.0, 0.5, 3.0])
def test_effective_smoothing_scales_lambda_by_the_cube_of_the_duration(factor):
    # csaps minimises p sum w r^2 + (1 - p) int f''^2: with lambda = (1 - p) / p,
    # stretching time by a multiplies the roughness term by a^-3, so keeping the
    # fit the same in units of the state duration needs lambda * a^3 (x8 for a = 2).
    p = 0.975
    lam_paper = (1 - p) / p
    q = effective_smoothing(p, factor * PAPER_STATE_DURATION)
    lam = (1 - q) / q
    assert lam == pytest.approx(lam_paper * factor ** 3, rel=1e-12)
    if factor == 2.0:
        assert lam == pytest.approx(8 * lam_paper, rel=1e-12)


def test_effective_smoothing_hand_worked():
    # p = 0.8: lambda = 0.25; at twice the paper's state duration lambda = 2, p = 1/3
    assert effective_smoothing(0.8, 2 * PAPER_STATE_DURATION) == pytest.approx(1 / 3, rel=1e-13)
    # at a tenth: lambda = 0.25e-3, p = 1 / 1.00025
    assert effective_smoothing(0.8, 0.1 * PAPER_STATE_DURATION) == pytest.approx(
        1 / 1.00025, rel=1e-13)


def test_fit_uses_the_state_duration_of_its_own_data(small_model):
    m = small_model
    duration = (m.trajectory_.shape[0] - 1) / m.rate_
    assert m.smoothing_p_ == pytest.approx(
        effective_smoothing(m.smooth, duration / m.n_states_), rel=1e-9)


# ------------------------------------------------------------------- endpoint weight
@pytest.fixture(scope="module")
def there_and_back():
    """Short painting demonstrations followed by their own reversal: both the start and
    the end lie in the scattered approach, so eq. (7) gives both end clusters 0."""
    from keytraj.datasets import painting_panel

    s = painting_panel(random_state=1, duration_scale=0.15)
    demos = [np.vstack([d, d[::-1][1:]]) for d in s.demonstrations]
    times = [np.arange(len(d)) / 100.0 for d in demos]
    fits = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        for ew in (1.0, 0.0):
            fits[ew] = TrajectoryLearner(endpoint_weight=ew).fit(demos, times=times,
                                                                columns=s.columns)
    return fits


def test_endpoint_weight_pulls_both_ends_to_the_mean_end_points(there_and_back):
    one, zero = there_and_back[1.0], there_and_back[0.0]
    assert np.all(one.eq7_weights_[[0, -1]] < 0.5)   # the end clusters are scattered
    np.testing.assert_array_equal(one.weights_[[0, -1]], [1.0, 1.0])
    np.testing.assert_allclose(zero.weights_[[0, -1]],
                               np.maximum(zero.eq7_weights_[[0, -1]], zero.min_weight))
    for index in (0, -1):
        pts = np.array([d[index, :3] for d in one.demonstrations_])
        mean = pts.mean(axis=0)
        median = _geometric_median(pts)   # the point of least summed distance (eq. 8)
        assert np.linalg.norm(pts - mean, axis=1).max() > 50.0   # mm: really scattered
        # closer to the mean end point with the endpoint weight than without
        assert (np.linalg.norm(one.trajectory_[index, :3] - mean)
                < np.linalg.norm(zero.trajectory_[index, :3] - mean))
        # and at the cluster's centre: measured 1.2 mm from the geometric median with
        # weight 1 (3.5 mm from the mean), 9.9 mm with weight 0
        near = np.linalg.norm(one.trajectory_[index, :3] - median)
        far = np.linalg.norm(zero.trajectory_[index, :3] - median)
        assert near < 2.0, (index, near)
        assert far > 2 * near, (index, near, far)


def _geometric_median(points, n_iter=500):
    """Weiszfeld's iteration, written here (not keytraj's)."""
    g = points.mean(axis=0)
    for _ in range(n_iter):
        w = 1.0 / np.maximum(np.linalg.norm(points - g, axis=1), 1e-12)
        g = (points * w[:, None]).sum(axis=0) / w.sum()
    return g


# ------------------------------------------------ end to end on the short panel (fast)
def test_short_panel_passes_near_the_corners_and_beats_the_median_demo(small_set, small_model):
    # The 30 %-length panel: the same checks as the full-size tests, at a fraction of
    # their cost, so that mutation runs of learner.py can use them (measured with the
    # default preset: corner errors 0.6-0.8 mm; eq. 8 sum 0.76 of the demonstrations'
    # median).
    from keytraj.demo import corner_errors

    from conftest import eq8_sums

    assert np.all(corner_errors(small_model.trajectory_, small_set.corners) < 2.0)
    gen_sum, demo_sums = eq8_sums(small_model.trajectory_, small_model.demonstrations_)
    assert gen_sum < np.median(demo_sums)
    L = small_model.trajectory_.shape[0]
    mean_len = np.mean([d.shape[0] for d in small_set.demonstrations])
    assert abs(L - mean_len) <= 1.0   # eq. (5): sum of tau_bar = the mean length


@pytest.fixture(scope="module")
def paper_model(small_set):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        return TrajectoryLearner(preset="paper").fit(
            small_set.demonstrations, times=small_set.times, columns=small_set.columns)


def test_paper_preset_on_the_short_panel(small_set, paper_model):
    # The paper's pipeline (HMM-state correspondences, null key points, eq. 5 key
    # times through G_m): measured corner errors 0.3-2.2 mm, eq. 8 sum 0.93 of the
    # median demonstration's, 54 null key points.
    from keytraj.demo import corner_errors

    from conftest import eq8_sums

    m = paper_model
    assert np.all(corner_errors(m.trajectory_, small_set.corners) < 4.0)
    gen_sum, demo_sums = eq8_sums(m.trajectory_, m.demonstrations_)
    assert gen_sum < np.median(demo_sums)
    # state correspondences: key point j is the first frame of state j, null if skipped
    assert m.null_mask_.any() and not m.null_mask_[:, [0, -1]].any()
    assert np.array_equal(m.null_mask_, m.key_point_frames_ < 0)
    assert np.isnan(m.aligned_key_times_[m.null_mask_]).all()
    t = m.aligned_key_times_[~m.null_mask_]
    assert t.min() >= 0.0 and t.max() <= m.time_[-1] + 1e-9
    np.testing.assert_array_equal(m.weights_[[0, -1]], [1.0, 1.0])
    assert m.smoothing_p_ == pytest.approx(
        effective_smoothing(m.smooth, m.time_[-1] / m.n_states_), rel=1e-9)
    assert_reference_is_most_likely(m)


def test_default_preset_takes_its_clusters_from_the_dtw_alignment(small_model, paper_model):
    # the default: one member per demonstration in every cluster, never null, all at
    # one time per cluster; the paper's preset: HMM-state clusters with null members
    m = small_model
    assert m.params_["correspondence"] == "dtw" and paper_model.params_["correspondence"] == "state"
    assert not m.null_mask_.any() and paper_model.null_mask_.any()
    assert m.key_points_.shape[:2] == m.key_point_frames_.shape
    assert np.all(m.aligned_key_times_ == m.aligned_key_times_[:1])
    assert np.all(np.diff(m.key_point_frames_, axis=1) >= 0)
    assert m.reference_refined_.shape == m.reference_warped_.shape
    for j in (0, m.key_point_frames_.shape[1] // 2, -1):
        for i in range(len(m.demonstrations_)):
            np.testing.assert_array_equal(m.key_points_[i, j],
                                          m.demonstrations_[i][m.key_point_frames_[i, j]])


def test_coarse_alignment_uses_the_smallest_stride_within_alignment_frames(small_model):
    # alignment_frames = 1000 by default: every demonstration is aligned on every s-th
    # frame, s the smallest stride that leaves at most 1000 frames (the short panel's
    # longest demonstration has 2100 frames, so s = 3 here)
    m = small_model
    longest = int(m.lengths_.max())
    s = m.alignment_stride_
    assert longest > 2000 and s == 3
    assert -(-longest // s) <= 1000 < -(-longest // (s - 1))


# ------------------------------------------------------------------ input handling
def test_plain_arrays_default_to_100_hz_time_stamps():
    from keytraj.preprocessing import as_demonstration_arrays

    raw = as_demonstration_arrays([np.zeros((5, 2)), np.ones((4, 2))])
    np.testing.assert_allclose(raw[0].time, np.arange(5) / 100.0)
    assert raw[0].columns == ("x0", "x1")
    raw = as_demonstration_arrays([np.zeros(5), np.ones(4)], rate=50.0)   # 1-D: one column
    assert raw[1].data.shape == (4, 1)
    np.testing.assert_allclose(raw[1].time, np.arange(4) / 50.0)


def test_a_single_array_is_not_a_list_of_demonstrations():
    with pytest.raises(ValueError, match=r"should be a list of \(N_m, D\) arrays, got a single "
                                         r"array with shape \(50, 2\)"):
        TrajectoryLearner().fit(np.zeros((50, 2)))


def test_codebook_sizes_below_two_are_rejected():
    demos = [np.zeros((50, 2)), np.ones((50, 2))]
    with pytest.raises(ValueError, match="n_symbols=1 should be >= 2"):
        TrajectoryLearner(n_symbols=1).fit(demos)


def test_preprocess_resamples_at_the_rate_given_or_the_recordings_median():
    from keytraj.preprocessing import as_demonstration_arrays, preprocess_demonstrations

    t = np.arange(201) / 100.0
    raw = as_demonstration_arrays([np.column_stack([t, -t])] * 2, times=[t, t])
    demos, rate = preprocess_demonstrations(raw, rate=50.0, smoothing_window=0)
    assert rate == 50.0 and demos[0].shape == (101, 2)
    np.testing.assert_allclose(demos[0][:, 0], np.arange(101) / 50.0, atol=1e-12)
    demos, rate = preprocess_demonstrations(raw, rate=None, smoothing_window=0)
    assert rate == 100.0 and demos[0].shape == (201, 2)


def test_times_shape_error_names_the_expected_length():
    from keytraj.preprocessing import as_demonstration_arrays

    with pytest.raises(ValueError, match=r"times of demonstrations\[1\] should have shape "
                                         r"\(6,\), got \(5,\)"):
        as_demonstration_arrays([np.zeros((5, 3)), np.zeros((6, 3))],
                                times=[np.arange(5.0), np.arange(5.0)])


def test_preprocess_default_window_is_the_papers_10():
    from keytraj.preprocessing import as_demonstration_arrays, preprocess_demonstrations

    rng = np.random.default_rng(0)
    t = np.arange(300) / 100.0
    raw = as_demonstration_arrays([np.cumsum(rng.normal(size=(300, 2)), axis=0)] * 2,
                                  times=[t, t])
    default, _ = preprocess_demonstrations(raw, rate=100.0)
    ten, _ = preprocess_demonstrations(raw, rate=100.0, smoothing_window=10)
    np.testing.assert_array_equal(default[0], ten[0])


def test_smooth_must_be_positive():
    demos = [np.zeros((50, 2)), np.ones((50, 2))]
    for bad in (0.0, -0.5):
        with pytest.raises(ValueError, match="smooth"):
            TrajectoryLearner(smooth=bad).fit(demos)


def test_learner_frame_times_are_seconds(small_model):
    m = small_model
    for n, t in zip(m.lengths_, m.times_):
        np.testing.assert_allclose(t, np.arange(n) / m.learning_rate_, rtol=0, atol=1e-12)


def test_paper_preset_with_dtw_correspondence_aligns_every_frame(small_set):
    # the paper's preset has no coarse alignment (alignment_frames = 0): asked for the
    # DTW correspondence, it aligns at full resolution
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        m = TrajectoryLearner(preset="paper", correspondence="dtw").fit(
            small_set.demonstrations[:4], times=small_set.times[:4], columns=small_set.columns)
    assert m.params_["alignment_frames"] == 0 and m.alignment_stride_ == 1
    assert not m.null_mask_.any()
    # and no key points at turns (turn_angle 0): the clusters are the eq. (5) key times
    assert m.key_point_frames_.shape[1] <= m.n_states_ + 1


def test_summary_names_delta_and_the_reference_1_based(small_model):
    text = small_model.summary()
    assert f"delta = demonstration {small_model.delta_ + 1} with" in text
    assert f"reference X_y = demonstration {small_model.reference_ + 1}" in text


def test_turn_angle_is_at_most_180_degrees():
    demos = [np.zeros((50, 2)), np.ones((50, 2))]
    with pytest.raises(ValueError, match="turn_angle"):
        TrajectoryLearner(turn_angle=180.5).fit(demos)


def test_the_same_fit_in_metres_as_in_millimetres(small_set):
    # nothing in the pipeline depends on the unit of the positions
    demos = small_set.demonstrations[:4]
    metres = [np.column_stack([d[:, :3] / 1000.0, d[:, 3:]]) for d in demos]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        mm = TrajectoryLearner().fit(demos, times=small_set.times[:4], columns=small_set.columns)
        m = TrajectoryLearner().fit(metres, times=small_set.times[:4], columns=small_set.columns)
    assert m.trajectory_.shape == mm.trajectory_.shape
    np.testing.assert_allclose(m.trajectory_[:, :3] * 1000.0, mm.trajectory_[:, :3], atol=1e-6)
    np.testing.assert_allclose(m.trajectory_[:, 3:], mm.trajectory_[:, 3:], atol=1e-9)


def test_documented_defaults_are_the_defaults():
    # every "name : type, default VALUE" line of the class docstring against get_params
    import re

    params = TrajectoryLearner().get_params()
    found = 0
    for line in TrajectoryLearner.__doc__.splitlines():
        hit = re.match(r"^    ([a-z_, ]+) : .*default (.+)$", line)
        if not hit:
            continue
        names = [n.strip() for n in hit.group(1).split(",")]
        values = [v.strip() for v in hit.group(2).split(" and ")]
        for name, text in zip(names, values):
            if name not in params:
                continue
            want = eval(text, {})   # numbers, 2**24, quoted strings
            assert params[name] == want, (name, params[name], want)
            found += 1
    assert found >= 18


def test_time_stamps_spanning_too_long_are_refused_at_the_threshold():
    # a span of more than 100 frames per sample plus 1000 frames is a glitch
    from keytraj import InputError
    from keytraj.preprocessing import as_demonstration_arrays, preprocess_demonstrations

    x = np.array([[0.0], [1.0]])
    ok = as_demonstration_arrays([x, x], times=[[0.0, 11.995], [0.0, 11.995]])
    demos, _ = preprocess_demonstrations(ok, rate=100.0, smoothing_window=0)
    assert demos[0].shape[0] == 1200
    bad = as_demonstration_arrays([x, x], times=[[0.0, 12.005], [0.0, 1.0]])
    with pytest.raises(InputError, match="time stamps span 12.005 s for 2 samples"):
        preprocess_demonstrations(bad, rate=100.0, smoothing_window=0)


@pytest.mark.parametrize("which", ["small_model", "paper_model"])
def test_fitted_weights_are_eqs_6_and_7_on_z_scored_key_points(which, request):
    # recomputed here: z-scores over every frame of every demonstration, a loop for
    # eq. (6), the thresholds and eq. (7) from keytraj.weighting (tested on its own)
    from keytraj.weighting import epsilon_thresholds, weights_from_rmse

    m = request.getfixturevalue(which)
    allx = np.vstack(m.demonstrations_)
    z = (m.key_points_ - allx.mean(axis=0)) / allx.std(axis=0)
    M, J = m.null_mask_.shape
    rmse = np.full(J, np.nan)
    for j in range(J):
        members = [z[i, j] for i in range(M) if not m.null_mask_[i, j]]
        if len(members) >= 2:
            c = np.mean(members, axis=0)
            rmse[j] = np.sqrt(np.mean([np.sum((p - c) ** 2) for p in members]))
    np.testing.assert_allclose(m.cluster_rmse_, rmse, rtol=1e-6, equal_nan=True)
    w = weights_from_rmse(rmse, *epsilon_thresholds(rmse, epsilon_low=m.epsilon_low,
                                                  epsilon_high=m.epsilon_high))
    w = np.maximum(w, m.min_weight)
    w[[0, -1]] = np.maximum(w[[0, -1]], m.endpoint_weight)
    np.testing.assert_allclose(m.weights_, w, rtol=1e-6, atol=1e-9)


# ------------------------------------------------- the last two learner survivors
def test_each_end_cluster_takes_its_own_weight_when_the_endpoint_weight_is_low(small_set):
    # endpoint_weight below the eq. (7) weights: each end keeps its own floored eq. (7)
    # weight, w_end = max(eq7_end, min_weight, endpoint_weight), not its neighbour's
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        m = TrajectoryLearner(endpoint_weight=0.05, min_weight=0.0).fit(
            small_set.demonstrations, times=small_set.times, columns=small_set.columns)
    # make the last cluster perfectly tight (eq. 7 gives it 1) and the start cluster
    # scattered, then recompute eqs. (6)-(7)
    m.key_points_[:, -1] = m.key_points_[0, -1]
    m._weight()
    assert m.eq7_weights_[-1] == 1.0 and m.eq7_weights_[1] < 0.5
    expected = m.eq7_weights_.copy()
    expected[[0, -1]] = np.maximum(expected[[0, -1]], 0.05)
    np.testing.assert_array_equal(m.weights_, expected)


def test_key_frames_stay_half_a_frame_apart_even_without_a_separation(small_set):
    # min_key_point_separation = 0: the correspondence still keeps key frames at least
    # 0.5 frame apart (its separation is floored at 1 frame), so no two clusters
    # sit on the same or neighbouring reference frames
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        m = TrajectoryLearner(min_key_point_separation=0).fit(
            small_set.demonstrations, times=small_set.times, columns=small_set.columns)
    gaps = np.diff(m.reference_key_frames_)
    assert gaps.min() >= 0.5


# ------------------------------------------- survivors of a fresh sample (seed 3)
def test_bounded_key_points_keeps_as_many_as_the_bound_allows():
    from keytraj.keypoints import bounded_key_points

    # 99 candidates 10 frames apart (10..990); N_s <= 50 allows 49 key points. The
    # smallest separation that leaves at most 49 is 11 (it keeps 20, 40, ..., 980:
    # 49), so exactly 49 are kept, not fewer (at 21 only 33 would remain)
    kp = np.arange(10, 1000, 10)
    kept, sep = bounded_key_points(kp, 10, 1030, 50)
    assert kept.size == 49 and sep == 11
    np.testing.assert_array_equal(kept, np.arange(20, 981, 20))
    unbounded, sep0 = bounded_key_points(kp, 10, 1030, None)
    assert unbounded.size == 99 and sep0 == 10


def test_learning_rate_none_learns_at_the_output_rate():
    t = np.arange(400) / 50.0                       # 50 Hz recordings
    demos = [np.column_stack([np.sin(t + 0.05 * k), np.cos(0.7 * t)]) for k in range(3)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        at_rate = TrajectoryLearner(learning_rate=None).fit(demos, times=[t] * 3)
        at_100 = TrajectoryLearner().fit(demos, times=[t] * 3)
    assert at_rate.rate_ == 50.0 and at_rate.learning_rate_ == 50.0 and at_rate.dt_ == 0.02
    assert at_100.learning_rate_ == 100.0 and at_100.dt_ == 0.01


def test_delay_is_shortened_to_fit_the_shortest_demonstration():
    # 40 frames at 100 Hz: p = 20 needs 2p + 2 = 42, so p = (40 - 2) // 2 = 19
    t = np.arange(40) / 100.0
    demos = [np.column_stack([np.sin(5 * t + 0.1 * k), t ** 2]) for k in range(3)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", KeytrajWarning)
        m = TrajectoryLearner().fit(demos, times=[t] * 3)
        explicit = TrajectoryLearner(delay=20).fit(demos, times=[t] * 3)
    assert m.delay_ == explicit.delay_ == 19
    # the default ("auto") adapts silently and records it; an explicit delay is warned
    told = [str(w.message) for w in caught if "delay p=20 is too long" in str(w.message)]
    assert len(told) == 1 and "using p=19" in told[0]
    assert any("delay p=20 is too long" in a for a in m.adaptations_)


def test_no_codebook_reduction_is_reported_when_none_happened(small_model):
    assert not any("codebook reduced" in a for a in small_model.adaptations_)


def test_hmm_initialisation_counts_each_segment_of_x_delta_by_hand():
    # X_delta: 10 frames, key points at frames 2 and 5 -> states of 2, 3 and 5 frames
    from keytraj import hmm as _hmm

    from keytraj.keypoints import segment_counts

    obs = np.array([0, 0, 1, 1, 1, 2, 2, 2, 2, 2])
    durations, got_counts = segment_counts(obs, np.array([2, 5]), 3)
    counts = np.array([[2.0, 0, 0], [0, 3.0, 0], [0, 0, 5.0]])
    np.testing.assert_array_equal(durations, [2, 3, 5])
    np.testing.assert_array_equal(got_counts, counts)
    expected = _hmm.bakis_init_from_durations(np.array([2, 3, 5]), counts)
    for got, want in zip(_hmm.bakis_init_from_durations(durations, got_counts), expected):
        np.testing.assert_array_equal(got, want)


def test_state_key_times_are_seconds_on_the_reference(small_model):
    # the HMM key points timed through the correspondence alignment, in seconds:
    # the first at 0, the last at the end of the generalized time span
    t = small_model.state_key_times_
    np.testing.assert_allclose(t[:, 0], 0.0)
    np.testing.assert_allclose(t[:, -1], (small_model.reference_length_ - 1) * small_model.dt_)


def test_bounded_key_points_finds_the_smallest_separation_by_hand_and_by_scan():
    from keytraj.keypoints import bounded_key_points, prune_key_points

    kp = np.arange(10, 200, 10)
    # separation 30 keeps 30, 60, ..., 180 (6); 31 keeps 40, 80, 120, 160 (4 <= 5)
    kept, sep = bounded_key_points(kp, 5, 210, 6)
    assert sep == 31 and kept.tolist() == [40, 80, 120, 160]
    kept, sep = bounded_key_points(kp, 5, 210, None)
    assert sep == 5 and kept.size == 19
    kept, sep = bounded_key_points(kp, 5, 210, 20)   # the bound is not active
    assert sep == 5 and kept.size == 19
    rng = np.random.default_rng(0)
    for _ in range(10):
        n = int(rng.integers(200, 2000))
        cand = np.unique(rng.integers(1, n - 1, size=rng.integers(5, 80)))
        max_states = int(rng.integers(2, 12))
        kept, sep = bounded_key_points(cand, 3, n, max_states)
        scan = next(s for s in range(3, n + 1)
                    if prune_key_points(cand, s, n).size <= max_states - 1)
        assert sep == scan and kept.size <= max_states - 1, (sep, scan)


def test_null_key_points_are_marked_minus_one_and_the_summary_counts_clusters(paper_model,
                                                                            small_model):
    m = paper_model
    assert np.all(m.key_point_frames_[m.null_mask_] == -1)
    K = small_model.key_points_.shape[1]
    assert f"key-point clusters: {K}," in small_model.summary()


# ------------------------------------------- survivors of a fresh sample (seed 4)
def test_columns_are_checked_against_the_first_demonstration():
    a = np.zeros((50, 2))
    with pytest.raises(ValueError, match=r"demonstrations\[1\] has columns \['x', 'y'\], "
                                         r"expected the columns of demonstrations\[0\]"):
        TrajectoryLearner().fit([_Demo(a, ("u", "v")), _Demo(a, ("x", "y")),
                                 _Demo(a, ("x", "y"))])


class _Demo:
    def __init__(self, data, columns):
        self.data, self.columns = data, columns
        self.time = np.arange(data.shape[0]) / 100.0


def test_dtw_max_cells_accepts_one_and_refuses_zero():
    TrajectoryLearner(dtw_max_cells=1)._validate_params()
    with pytest.raises(ValueError, match="dtw_max_cells"):
        TrajectoryLearner(dtw_max_cells=0)._validate_params()


def test_delay_is_kept_when_the_shortest_demonstration_is_long_enough():
    # 50 frames >= 2p + 2 = 42: the paper's p = 20 stands, without a warning about it
    t = np.arange(50) / 100.0
    demos = [np.column_stack([np.sin(5 * t + 0.1 * k), t ** 2]) for k in range(3)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", KeytrajWarning)
        m = TrajectoryLearner().fit(demos, times=[t] * 3)
    assert m.delay_ == 20
    assert not any("delay p=" in str(w.message) for w in caught)


def test_alignment_scale_shares_one_position_scale_and_weights_angles(small_model):
    # positions: one scale, the RMS of their standard deviations; angles: their own
    # standard deviation divided by angle_weight (0.25)
    X = np.concatenate(small_model.demonstrations_, axis=0)
    std = X.std(axis=0)
    from keytraj.correspondence import alignment_scale

    mean, scale = alignment_scale(small_model.demonstrations_, np.arange(3), 0.25)
    np.testing.assert_allclose(mean, X.mean(axis=0))
    np.testing.assert_allclose(scale[:3], np.sqrt(np.mean(std[:3] ** 2)))
    np.testing.assert_allclose(scale[3:], std[3:] / 0.25)


# ----------------------------------------------------------------------- parameters
def test_get_params_is_the_init_signature_and_set_params_round_trips():
    import inspect

    names = [p for p in inspect.signature(TrajectoryLearner.__init__).parameters
             if p not in ("self", "deprecated")]
    m = TrajectoryLearner(n_clusters=32, smooth=0.9)
    assert list(m.get_params()) == names
    assert m.get_params()["n_clusters"] == 32 and m.get_params()["smooth"] == 0.9
    clone = TrajectoryLearner(**m.get_params())
    assert clone.get_params() == m.get_params()
    assert clone.set_params(n_clusters=16) is clone and clone.n_clusters == 16
    with pytest.raises(ValueError, match=r"'n_cluster' is not a parameter of "
                                         r"TrajectoryLearner; the parameters are preset, "):
        clone.set_params(n_cluster=16)


@pytest.mark.parametrize("name, value, message", [
    ("n_clusters", 1, r"n_clusters=1 should be >= 2\."),
    ("n_clusters", 2.5, r"n_clusters should be an integer, got 2\.5 of type float\."),
    ("smooth", 0.0, r"smooth=0\.0 should be > 0\.0\."),
    ("smooth", 1.5, r"smooth=1\.5 should be <= 1\.0\."),
    ("delay", 0, r"delay=0 should be >= 1\."),
    ("delay", "fast", r"delay should be 'auto' or an integer >= 1, got 'fast'\."),
    ("n_symbols", "many", r"n_symbols should be 'auto' or an integer >= 2, got 'many'\."),
    ("band", "wide", r"band should be 'auto' or a real number >= 0\.0, got 'wide'\."),
    ("band", -0.1, r"band=-0\.1 should be >= 0\.0\."),
    ("preset", "fast", r"preset should be one of 'keytraj', 'paper', got 'fast'\."),
    ("correspondence", "index", r"correspondence should be one of 'dtw', 'state', got "),
    ("min_weight", 1.01, r"min_weight=1\.01 should be <= 1\.0\."),
    ("turn_angle", 181, r"turn_angle=181\.0 should be <= 180\.0\."),
    ("max_states", 1, r"max_states=1 should be >= 2\."),
    ("lbg_perturbation", 0, r"lbg_perturbation=0\.0 should be > 0\.0\."),
])
def test_every_parameter_is_checked_against_its_declared_constraint(name, value, message):
    demos = [np.c_[np.sin(np.linspace(0, 3, 300) + k), np.linspace(0, 1, 300)]
             for k in range(3)]
    with pytest.raises((TypeError, ValueError), match=message):
        TrajectoryLearner(**{name: value}).fit(demos)


def test_bounds_are_inclusive_where_declared():
    m = TrajectoryLearner(smooth=1.0, min_weight=1.0, turn_angle=180.0, n_clusters=2,
                          delay=1, band=0.0, max_states=2)
    m._validate_params()      # every value at its (inclusive) bound is accepted
    with pytest.raises(ValueError, match=r"epsilon_high=0\.4 should be >= epsilon_low=0\.5"):
        TrajectoryLearner(epsilon_high=0.4)._validate_params()
    TrajectoryLearner(epsilon_high=0.5)._validate_params()      # equal is allowed


def test_the_old_parameter_names_still_work_with_a_deprecation_warning():
    with pytest.warns(FutureWarning, match=r"eps_low=\.\.\.\) is deprecated; use "
                                           r"epsilon_low="):
        m = TrajectoryLearner(eps_low=0.25)
    assert m.epsilon_low == 0.25 and "eps_low" not in m.get_params()
    with pytest.warns(FutureWarning, match="lbg_perturbation"):
        assert TrajectoryLearner(lbg_epsilon=0.02).lbg_perturbation == 0.02
    with pytest.raises(TypeError, match="unexpected keyword argument 'epsilon'"):
        TrajectoryLearner(epsilon=1)


def test_a_model_file_with_the_old_parameter_names_loads(small_model, tmp_path):
    import json
    import zipfile

    path = tmp_path / "m.npz"
    small_model.save(path)
    # rewrite the metadata as keytraj 0.2 wrote it: eps_low, eps_high, lbg_epsilon
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    meta_name = next(n for n in members if n.startswith("__meta__"))
    arr = np.load(path, allow_pickle=False)["__meta__"]
    meta = json.loads(str(arr))
    p = meta["params"]
    p["eps_low"], p["eps_high"] = p.pop("epsilon_low"), p.pop("epsilon_high")
    p["lbg_epsilon"] = p.pop("lbg_perturbation")
    p["n_symbols"], p["delay"], p["band"] = 256, 20, 0.1
    old = tmp_path / "old.npz"
    data = {k: v for k, v in np.load(path, allow_pickle=False).items()}
    data["__meta__"] = np.array(json.dumps(meta))
    np.savez(old, **data)
    assert meta_name
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = TrajectoryLearner.load(old)
    assert m.epsilon_low == small_model.epsilon_low and m.lbg_perturbation == 0.01
    np.testing.assert_array_equal(m.trajectory_, small_model.trajectory_)
    p["no_such_parameter"] = 1
    data["__meta__"] = np.array(json.dumps(meta))
    np.savez(old, **data)
    from keytraj import InputError

    with pytest.raises(InputError, match=r"unknown parameter\(s\) 'no_such_parameter'"):
        TrajectoryLearner.load(old)
