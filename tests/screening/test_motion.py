"""Speed, acceleration and jerk of the demonstrations (keytraj.screening._motion), against
written-out differences, hand-worked motions and the learner's own preprocessing."""
import numpy as np
import pytest

from keytraj.screening import QUANTITIES, derivative_magnitudes, motion_statistics, screen


def _reference_gradient(x, h):
    """np.gradient's default scheme written out: central inside, one-sided at the ends."""
    g = np.empty_like(x)
    g[0] = (x[1] - x[0]) / h
    g[-1] = (x[-1] - x[-2]) / h
    for n in range(1, len(x) - 1):
        g[n] = (x[n + 1] - x[n - 1]) / (2 * h)
    return g


def test_derivative_magnitudes_match_written_out_differences():
    rng = np.random.default_rng(3)
    X = np.cumsum(rng.normal(size=(50, 3)), axis=0)
    h = 0.01
    out = derivative_magnitudes(X, h)
    d = X
    for q in QUANTITIES:
        d = _reference_gradient(d, h)
        np.testing.assert_allclose(out[q], np.linalg.norm(d, axis=1), rtol=1e-12)


def test_derivative_magnitudes_hand_worked():
    t = np.arange(0, 1.0001, 0.01)
    # 3-4-5 straight line at constant speed: |v| = 5, |a| = |j| = 0
    out = derivative_magnitudes(np.c_[3 * t, 4 * t], 0.01)
    np.testing.assert_allclose(out["speed"], 5.0)
    np.testing.assert_allclose(out["acceleration"], 0.0, atol=1e-9)
    # x = t^2: |a| = 2 exactly at interior samples away from the ends
    out = derivative_magnitudes(t[:, None] ** 2, 0.01)
    np.testing.assert_allclose(out["acceleration"][2:-2], 2.0, rtol=1e-9)


def test_derivative_magnitudes_rejects_bad_input():
    with pytest.raises(ValueError, match="at least 2 rows"):
        derivative_magnitudes(np.zeros((1, 3)), 0.01)
    with pytest.raises(ValueError, match="dt=0.0 should be > 0"):
        derivative_magnitudes(np.zeros((5, 3)), 0.0)


def test_motion_statistics_use_the_learners_preprocessing(jerky_set):
    """The samples are the derivatives of exactly what TrajectoryLearner learns from."""
    from keytraj.learner import TrajectoryLearner
    from keytraj.preprocessing import as_demonstration_arrays

    s = jerky_set
    demos, times = s.demonstrations[:3], s.times[:3]
    stats = motion_statistics(demos, times=times, columns=s.columns)
    model = TrajectoryLearner()
    model._validate_params()
    model.adaptations_ = []
    model._preprocess(as_demonstration_arrays(demos, times=times, columns=s.columns))
    for st, X in zip(stats, model.demonstrations_):
        assert st.position_columns == ("x", "y", "z")
        assert st.orientation_columns == ("roll", "pitch", "yaw")
        assert st.dt == pytest.approx(model.dt_)
        ref = derivative_magnitudes(X[:, :3], model.dt_)
        ref_o = derivative_magnitudes(X[:, 3:], model.dt_)
        for q in QUANTITIES:
            np.testing.assert_allclose(st.position[q], ref[q])
            np.testing.assert_allclose(st.orientation[q], ref_o[q])
    # The yaw wraps in the raw data; after unwrapping no 2*pi jump makes a huge rate.
    assert max(st.orientation["speed"].max() for st in stats) < 50.0


def test_motion_statistics_plain_arrays_without_angles():
    t = np.arange(200) / 100.0
    demos = [np.c_[np.sin(t), np.cos(t)] * r for r in (1.0, 2.0)]
    stats = motion_statistics(demos, smoothing_window=0)
    assert stats[0].label == "demo 1" and stats[0].orientation is None
    assert stats[0].position_columns == ("x0", "x1")
    # unit circle at 1 rad/s: speed 1, acceleration 1 (interior)
    np.testing.assert_allclose(stats[0].position["speed"][1:-1], 1.0, rtol=1e-3)
    np.testing.assert_allclose(stats[1].position["acceleration"][3:-3], 2.0, rtol=1e-3)


def test_the_default_rate_is_the_learners_learning_rate():
    """screen and motion_statistics resample at the learner's default learning_rate."""
    import inspect

    from keytraj.learner import TrajectoryLearner

    default = TrajectoryLearner().learning_rate
    for f in (motion_statistics, screen):
        assert inspect.signature(f).parameters["learning_rate"].default == default == 100.0


def test_irregular_recordings_are_screened_at_the_learning_rate(jerky_set):
    """Recordings with irregular steps of 0.1-5 ms (a real tracker's, median 2.5 ms):
    the magnitudes are the derivatives of exactly what the learner learns from at its
    learning_rate, not at the recordings' own rate (above 300 Hz here); with
    learning_rate=None, at that rate, as the learner."""
    from keytraj.learner import TrajectoryLearner
    from keytraj.preprocessing import as_demonstration_arrays, recording_rate

    s = jerky_set
    rng = np.random.default_rng(0)
    demos, times = [], []
    for t, x in zip(s.times[:3], s.demonstrations[:3]):
        dense = np.cumsum(rng.uniform(1e-4, 5e-3, size=int(t[-1] / 2.5e-3)))
        dense = dense[dense <= t[-1]]
        x_dense = np.column_stack([np.interp(dense, t, x[:, j]) for j in range(x.shape[1])])
        demos.append(x_dense)
        times.append(dense)
    raw = as_demonstration_arrays(demos, times=times, columns=s.columns)
    assert recording_rate(raw)[0] > 300
    for learning_rate in (100.0, 250.0, None):
        stats = motion_statistics(demos, times=times, columns=s.columns,
                                  learning_rate=learning_rate)
        model = TrajectoryLearner(learning_rate=learning_rate)
        model._validate_params()
        model.adaptations_ = []
        model._preprocess(raw)
        expected_rate = recording_rate(raw)[0] if learning_rate is None else learning_rate
        assert model.learning_rate_ == pytest.approx(expected_rate)
        for st, X in zip(stats, model.demonstrations_):
            assert st.dt == pytest.approx(1.0 / expected_rate, rel=1e-12)
            ref = derivative_magnitudes(X[:, :3], model.dt_)
            for q in QUANTITIES:
                np.testing.assert_allclose(st.position[q], ref[q], rtol=1e-12)


def test_contour_c1_median_acceleration_at_the_learning_rate():
    """The real contour recording c_1 (metres, ~400 Hz, irregular): 0.60 m/s^2 at the
    learner's 100 Hz, against 10.7 m/s^2 at the recording's own rate."""
    from .cases import CONTOUR

    files = [CONTOUR / f"data_demo_c_{i}.dat" for i in (1, 2)]
    if not all(f.is_file() for f in files):
        pytest.skip(f"real contour recordings not found in {CONTOUR} (set "
                    "KEYTRAJ_CONTOUR_DATA to the folder holding data_demo_c_1.dat)")
    from keytraj.io import load_demonstrations
    from keytraj.learner import TrajectoryLearner
    from keytraj.preprocessing import as_demonstration_arrays

    demos = load_demonstrations([str(f) for f in files])
    assert demos[0].units == "m"
    st = motion_statistics(demos)[0]
    model = TrajectoryLearner()
    model._validate_params()
    model.adaptations_ = []
    model._preprocess(as_demonstration_arrays(demos))
    ref = derivative_magnitudes(model.demonstrations_[0][:, :3], model.dt_)
    np.testing.assert_allclose(st.position["acceleration"], ref["acceleration"], rtol=1e-12)
    assert float(np.median(st.position["acceleration"])) == pytest.approx(0.60, abs=0.01)
    native = motion_statistics(demos, learning_rate=None)[0]
    assert 1.0 / native.dt == pytest.approx(400.0, rel=0.05)
    assert float(np.median(native.position["acceleration"])) == pytest.approx(10.7, abs=0.1)


# ------------------------------------------------------------------------------ boundaries
def test_derivative_magnitudes_two_rows_and_one_dimension():
    """Two rows are enough (one-sided differences); a 1-D array is one column."""
    out = derivative_magnitudes(np.array([[0.0, 0.0], [3.0, 4.0]]), 0.5)
    np.testing.assert_allclose(out["speed"], [10.0, 10.0])
    np.testing.assert_allclose(out["acceleration"], [0.0, 0.0])
    one_d = derivative_magnitudes(np.array([0.0, 1.0, 4.0, 9.0]), 1.0)
    two_d = derivative_magnitudes(np.array([[0.0], [1.0], [4.0], [9.0]]), 1.0)
    for q in QUANTITIES:
        np.testing.assert_array_equal(one_d[q], two_d[q])
    np.testing.assert_allclose(one_d["speed"], [1.0, 2.0, 4.0, 5.0])     # |dx/dt|
    with pytest.raises(ValueError, match=r"at least 2 rows, got shape \(1, 2\)"):
        derivative_magnitudes(np.zeros((1, 2)), 0.5)
    with pytest.raises(ValueError, match=r"2-D array with at least 2 rows, got shape "
                                         r"\(2, 2, 1\)"):
        derivative_magnitudes(np.zeros((2, 2, 1)), 0.5)


def test_blocks_by_column_name():
    """x, y, z (any case) are the positions when present, and only they; else every
    non-angle column; roll, pitch, yaw are the orientation block."""
    from keytraj.screening import _split_columns

    pos, ang = _split_columns(["t1", "X", "y", "Z", "Yaw", "force"])
    assert pos.tolist() == [1, 2, 3] and ang.tolist() == [4]
    pos, ang = _split_columns(["a", "roll", "b", "pitch"])
    assert pos.tolist() == [0, 2] and ang.tolist() == [1, 3]
    pos, ang = _split_columns(["roll", "pitch", "yaw"])
    assert pos.tolist() == [] and ang.tolist() == [0, 1, 2]


def test_summary_is_numpys_percentiles():
    from keytraj.screening._motion import _summary

    x = np.random.default_rng(1).lognormal(size=101)
    s = _summary(x)
    expected = dict(zip(("p1", "q1", "median", "q3", "p95", "p99"),
                        np.percentile(x, [1, 25, 50, 75, 95, 99])))
    for k, v in expected.items():
        assert s[k] == v
    assert s["max"] == x.max() and s["n"] == 101


def test_rates_are_checked_and_a_demonstration_too_short_at_the_learning_rate():
    t = np.arange(20) / 100.0
    demos = [np.c_[t, t ** 2]] * 3
    with pytest.raises(ValueError, match=r"learning_rate=0.0 should be > 0"):
        motion_statistics(demos, times=[t] * 3, learning_rate=0.0)
    with pytest.raises(ValueError, match=r"rate=-1.0 should be > 0"):
        motion_statistics(demos, rate=-1.0)
    # 20 samples over 0.19 s: 20 samples at 100 Hz, 2 at 10 Hz, 1 at 5 Hz
    assert [len(s.position["speed"]) for s in
            motion_statistics(demos, times=[t] * 3, learning_rate=10.0)] == [2, 2, 2]
    with pytest.raises(ValueError, match=r"demonstrations\[0\] should have at least 2 "
                                         r"samples after resampling, got 1"):
        motion_statistics(demos, times=[t] * 3, learning_rate=5.0)


def test_plain_arrays_take_rate_for_their_time_stamps():
    """Without times, plain arrays are sampled at ``rate`` (default 100 Hz): the same
    samples at rate=50 are a motion half as fast."""
    t = np.arange(300) / 100.0
    demos = [np.c_[np.sin(t), np.cos(t)]] * 2
    at_100 = motion_statistics(demos, smoothing_window=0)[0]
    at_50 = motion_statistics(demos, rate=50.0, smoothing_window=0)[0]
    assert at_100.dt == at_50.dt == 0.01
    np.testing.assert_allclose(np.median(at_100.position["speed"]), 1.0, rtol=1e-3)
    np.testing.assert_allclose(np.median(at_50.position["speed"]), 0.5, rtol=1e-3)
    native = motion_statistics(demos, rate=50.0, learning_rate=None, smoothing_window=0)[0]
    assert native.dt == 0.02
