"""End-to-end tests of TrajectoryLearner on synthetic data whose truth is known."""
import warnings

import numpy as np
import pytest

from keytraj import KeytrajWarning, TrajectoryLearner, load_model
from keytraj.demo import corner_errors
from keytraj.keypoints import key_point_frames, prune_key_points

from conftest import assert_reference_is_most_likely, eq8_sums


# ---------------------------------------------------------------- experiment 1
def test_passes_near_the_panel_corners(panel_model, panel_set):
    errors = corner_errors(panel_model.trajectory_, panel_set.corners)
    assert errors.shape == (4,)
    assert np.all(errors < 5.0), errors  # mm


def test_eq8_sum_below_every_demonstration_after_dtw_scaling(panel_model):
    """Fig. 15: after DTW scaling against reference demonstrations (the paper's X4,
    X5, X12 reading: three demonstrations, never a generalized trajectory), the
    generalized trajectory's cumulative eq. (8) difference beats every demonstration."""
    from keytraj.baselines.compare import compare_all

    results = compare_all({"keytraj": panel_model}, panel_model)
    dtw_cases = [r for r in results if r.scaling == "dtw"]
    assert len(dtw_cases) == 3
    for r in dtw_cases:
        gen = r.cumulative[0]
        demos = r.cumulative[1:]
        assert gen < demos.min(), (r.label, gen, demos)


def test_eq8_linear_scaling_beats_the_typical_demonstration(panel_model):
    # Linear scaling also charges every difference in tempo: the synthetic subjects'
    # tempos differ a lot, so a single demonstration of central tempo can come close;
    # the generalized trajectory must at least beat the median demonstration.
    gen_sum, demo_sums = eq8_sums(panel_model.trajectory_, panel_model.demonstrations_)
    assert gen_sum < np.median(demo_sums), (gen_sum, demo_sums)


def test_length_is_about_the_average_demonstration_length(panel_model, panel_set):
    mean_len = np.mean([d.shape[0] for d in panel_set.demonstrations])
    L = panel_model.trajectory_.shape[0]
    assert abs(L - mean_len) / mean_len < 0.05
    assert np.allclose(np.diff(panel_model.time_), 1 / 100.0)
    assert panel_model.time_[0] == 0.0


def test_yaw_is_continuous_across_pi(panel_model, panel_set):
    yaw_raw = np.concatenate([d[:, 5] for d in panel_set.demonstrations])
    assert np.abs(np.diff(yaw_raw)).max() > np.pi  # the raw data really wraps
    yaw = panel_model.trajectory_[:, panel_model.columns_.index("yaw")]
    assert np.abs(np.diff(yaw)).max() < 0.05
    # the tool points backwards: the generalized yaw stays near +-pi, not near 0
    assert np.all(np.abs(np.abs(yaw) - np.pi) < 0.5)


def test_starts_and_ends_near_the_demonstrations(panel_model):
    starts = np.array([d[0, :3] for d in panel_model.demonstrations_])
    ends = np.array([d[-1, :3] for d in panel_model.demonstrations_])
    spread_start = np.linalg.norm(starts - starts.mean(0), axis=1).max()
    spread_end = np.linalg.norm(ends - ends.mean(0), axis=1).max()
    assert np.linalg.norm(panel_model.trajectory_[0, :3] - starts.mean(0)) < spread_start
    assert np.linalg.norm(panel_model.trajectory_[-1, :3] - ends.mean(0)) < spread_end


def test_intermediate_results_are_consistent(panel_model):
    m = panel_model
    # the paper's HMM key points (Section III-B)
    M, J = m.state_key_frames_.shape
    assert M == len(m.demonstrations_) and J == m.n_states_ + 1
    assert m.n_states_ == m.delta_key_points_.size + 1
    assert np.array_equal(m.state_null_mask_, m.state_key_frames_ < 0)
    # start and end are never null
    assert not m.state_null_mask_[:, 0].any() and not m.state_null_mask_[:, -1].any()
    # key point frames increase along every demonstration
    for row in m.state_key_frames_:
        f = row[row >= 0]
        assert np.all(np.diff(f) > 0)
    # null key points have NaN poses, others are samples of the demonstration
    assert np.isnan(m.state_key_points_[m.state_null_mask_]).all()
    i, j = np.argwhere(~m.state_null_mask_)[5]
    assert np.array_equal(m.state_key_points_[i, j],
                          m.demonstrations_[i][m.state_key_frames_[i, j]])
    # the DTW clusters the spline uses: one member per demonstration, never null,
    # frames non-decreasing along every demonstration, one time per cluster, and
    # cluster times never running backwards
    K = m.key_point_frames_.shape[1]
    assert m.key_point_frames_.shape == (M, K) and m.key_points_.shape[:2] == (M, K)
    assert not m.null_mask_.any()
    assert np.all(np.diff(m.key_point_frames_, axis=1) >= 0)
    assert np.all(m.key_point_frames_[:, 0] == 0)
    assert np.all(m.key_point_frames_[:, -1] == m.lengths_ - 1)
    np.testing.assert_array_equal(m.key_points_[i, 7],
                                  m.demonstrations_[i][m.key_point_frames_[i, 7]])
    assert np.all(m.aligned_key_times_ == m.aligned_key_times_[:1])
    assert np.all(np.diff(m.aligned_key_times_[0]) >= 0)
    assert m.weights_.shape == (K,)
    # the reference is the most likely demonstration, by hmmlearn's likelihoods
    assert_reference_is_most_likely(m)
    # forbidden transitions are exactly zero
    A = m.transmat_
    ii, jj = np.indices(A.shape)
    assert np.all(A[(jj < ii) | (jj > ii + 2)] == 0)
    assert np.allclose(A.sum(1), 1)
    # weights in [0, 1] and aligned times inside the generalized time span
    assert np.all((m.weights_ >= 0) & (m.weights_ <= 1))
    t = m.aligned_key_times_[~m.null_mask_]
    assert t.min() >= 0 and t.max() <= m.time_[-1] + 1e-9
    assert abs(t.max() - m.time_[-1]) < 1e-9
    assert set(m.timings_) == {"preprocessing", "lbg_clustering", "hmm_initialization",
                               "hmm_training", "hmm_inference", "dtw_alignment",
                               "weighting_interpolation"}


def test_scattered_approach_gets_low_weight_and_painting_high(panel_model):
    w = panel_model.eq7_weights_
    # the paper's Fig. 7: approach/depart clusters are scattered, the painting is tight
    interior = w[len(w) // 4: 3 * len(w) // 4]
    assert np.median(interior) > 0.8
    assert w[1:4].mean() < np.median(interior)


def test_mean_of_3_13_and_minus_3_13_is_pi():
    t = np.arange(200) / 100.0
    base = np.column_stack([np.sin(2 * np.pi * t) * 100, np.cos(2 * np.pi * t) * 50])
    demos = []
    for yaw0 in (3.13, -3.13):
        yaw = np.full(t.size, yaw0)
        demos.append(np.column_stack([base, yaw]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        m = TrajectoryLearner(n_clusters=8, n_symbols=16).fit(
            demos, times=[t, t], columns=("x", "y", "yaw"))
    assert np.allclose(np.abs(m.trajectory_[:, 2]), np.pi, atol=0.02)


# ------------------------------------------------------- robustness of defaults
def test_handwriting_like_2d_demos():
    rng = np.random.default_rng(3)
    demos = []
    for _ in range(7):
        n = 1000
        s = np.linspace(0, 1, n) ** (1 + 0.2 * rng.standard_normal())
        x = np.column_stack([np.sin(4 * np.pi * s) * 20 + s * 50, np.cos(2 * np.pi * s) * 30])
        demos.append(x + rng.normal(0, 0.2, x.shape))
    # 7,000 frames support fewer than the paper's 256 symbols: the default adapts Q
    # silently (recorded), an explicit Q = 256 is adapted the same way with a warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", KeytrajWarning)
        m = TrajectoryLearner().fit(demos, columns=("x", "y"))
    with pytest.warns(KeytrajWarning, match="n_symbols Q=256"):
        explicit = TrajectoryLearner(n_symbols=256).fit(demos, columns=("x", "y"))
    np.testing.assert_array_equal(explicit.trajectory_, m.trajectory_)
    assert explicit.adaptations_ == m.adaptations_
    assert m.n_symbols_ == 7000 // 250
    assert any("n_symbols" in a for a in m.adaptations_)
    assert any("is more than 7000 frames support" in a for a in m.adaptations_)
    assert m.trajectory_.shape[1] == 2
    truth_end = np.array([50.0, 30.0])
    assert np.linalg.norm(m.trajectory_[-1] - truth_end) < 3.0
    from keytraj.baselines.compare import scale_dtw

    # the spatial path is the truth here (the demos differ only in tempo and 0.2 mm
    # noise): after DTW onto each demonstration, the generalized trajectory stays
    # within a few mm of it everywhere, and within 1 mm on average (figure: 80 x 60 mm)
    for d in m.demonstrations_:
        dist = np.linalg.norm(scale_dtw(m.trajectory_, d) - d, axis=1)
        assert dist.mean() < 1.0 and dist.max() < 6.0, (dist.mean(), dist.max())


def test_short_demos_adapt_defaults_with_warnings():
    from keytraj.datasets import painting_panel

    s = painting_panel(n_subjects=2, demos_per_subject=2, duration_scale=300 / 5500,
                       random_state=2)
    assert max(d.shape[0] for d in s.demonstrations) < 700
    with pytest.warns(KeytrajWarning):
        m = TrajectoryLearner(delay=200).fit(s.demonstrations, times=s.times, columns=s.columns)
    assert m.delay_ < 200
    assert any("delay" in a for a in m.adaptations_)
    assert np.isfinite(m.trajectory_).all()


def test_dropouts_are_interpolated():
    from keytraj.datasets import painting_panel

    s = painting_panel(random_state=4, duration_scale=0.3, dropouts=True)
    assert any(np.isnan(d).any() for d in s.demonstrations)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        m = TrajectoryLearner().fit(s.demonstrations, times=s.times, columns=s.columns)
    assert np.isfinite(m.trajectory_).all()
    assert np.all(corner_errors(m.trajectory_, s.corners) < 10.0)


def test_deterministic(small_set, small_model):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        again = TrajectoryLearner().fit(small_set.demonstrations, times=small_set.times,
                                        columns=small_set.columns)
    assert np.array_equal(again.trajectory_, small_model.trajectory_)
    assert np.array_equal(again.key_point_frames_, small_model.key_point_frames_)


# ------------------------------------------------------------------ persistence
def test_save_load_round_trip(small_model, tmp_path):
    p = small_model.save(tmp_path / "model.npz")
    m = load_model(p)
    for name in ("trajectory_", "time_", "transmat_", "emissionprob_", "key_point_frames_",
                 "weights_", "aligned_key_times_", "reference_warped_"):
        assert np.array_equal(getattr(m, name), getattr(small_model, name), equal_nan=True), name
    for a, b in zip(m.dtw_paths_, small_model.dtw_paths_):
        assert np.array_equal(a, b)
    # the paper's HMM key points and the default preset's correspondence results
    for name in ("state_key_frames_", "state_null_mask_", "state_key_points_",
                 "state_key_times_", "reference_refined_", "reference_key_frames_",
                 "cluster_centers_"):
        assert np.array_equal(getattr(m, name), getattr(small_model, name), equal_nan=True), name
    assert m.params_ == small_model.params_ and m.params_["correspondence"] == "dtw"
    assert m.columns_ == small_model.columns_
    assert m.reference_ == small_model.reference_
    assert m.get_params() == small_model.get_params()
    # the loaded HMM scores like the original
    assert np.allclose(m.hmm_.score_samples(m.observations_), small_model.log_likelihoods_)


def test_model_file_cannot_carry_pickles(small_model, tmp_path):
    from keytraj import InputError

    p = small_model.save(tmp_path / "model.npz")
    data = dict(np.load(p, allow_pickle=False))
    data["trajectory_"] = np.array([object()], dtype=object)  # would need unpickling
    with open(tmp_path / "evil.npz", "wb") as fh:
        np.savez(fh, **data)
    with pytest.raises(InputError, match="evil.npz"):
        load_model(tmp_path / "evil.npz")


def test_load_rejects_foreign_files(tmp_path):
    from keytraj import InputError

    p = tmp_path / "x.npz"
    np.savez(p, a=np.arange(3))
    with pytest.raises(InputError, match="not a keytraj model"):
        load_model(p)
    (tmp_path / "y.npz").write_text("hello")
    with pytest.raises(InputError, match="not a keytraj model"):
        load_model(tmp_path / "y.npz")


# ----------------------------------------------------------------- small pieces
def test_key_point_frames_marks_skipped_states_null():
    path = np.array([0, 0, 1, 1, 3, 3, 3, 4])
    frames = key_point_frames(path, 5)
    assert frames.tolist() == [0, 2, -1, 4, 7, 7]


def test_prune_key_points():
    kp = np.array([3, 30, 40, 70, 95, 99])
    assert prune_key_points(kp, 20, 110).tolist() == [30, 70]


def test_parameter_errors_name_the_argument():
    with pytest.raises(ValueError, match="n_clusters=1 should be >= 2"):
        TrajectoryLearner(n_clusters=1).fit([np.zeros((50, 2)), np.ones((50, 2))])
    with pytest.raises(ValueError, match="at least 2 demonstrations"):
        TrajectoryLearner().fit([np.zeros((50, 2))])
    with pytest.raises(ValueError, match="smooth"):
        TrajectoryLearner(smooth=1.5).fit([np.zeros((50, 2)), np.ones((50, 2))])


def test_angles_are_unwrapped_before_irregular_resampling():
    # yaw crosses +-pi between irregular samples: interpolating the wrapped values
    # would put ~0 between 3.13 and -3.13
    from keytraj.preprocessing import as_demonstration_arrays, preprocess_demonstrations

    rng = np.random.default_rng(0)
    raws, ts = [], []
    for _ in range(3):
        t = np.cumsum(rng.uniform(0.005, 0.015, 600))
        yaw = np.angle(np.exp(1j * (np.pi + 0.5 * np.sin(2 * np.pi * t / 3))))
        assert np.abs(np.diff(yaw)).max() > np.pi
        raws.append(np.column_stack([np.sin(t), yaw]))
        ts.append(t)
    raw = as_demonstration_arrays(raws, times=ts, columns=("x", "yaw"))
    demos, rate = preprocess_demonstrations(raw, rate=100, smoothing_window=0)
    for d in demos:
        assert np.abs(np.diff(d[:, 1])).max() < 0.05
        assert np.all(np.abs(np.abs(d[:, 1]) - np.pi) < 0.6)


def test_long_dropout_is_filled_with_a_warning():
    from keytraj.preprocessing import as_demonstration_arrays, preprocess_demonstrations

    t = np.arange(500) / 100.0
    a = np.column_stack([np.sin(t), np.cos(t)])
    b = a.copy()
    b[100:170] = np.nan  # 0.7 s
    c = a.copy()
    c[100:105] = np.nan  # 0.05 s: a short dropout, no warning
    raw = as_demonstration_arrays([a, b, c], times=[t, t, t])
    with pytest.warns(KeytrajWarning, match=r"dropout of 70 frames \(0.70 s\)") as rec:
        demos, _ = preprocess_demonstrations(raw, rate=100)
    assert len([w for w in rec if "dropout" in str(w.message)]) == 1
    assert all(np.isfinite(d).all() for d in demos)
