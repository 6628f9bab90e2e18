"""Speed, acceleration and jerk of the demonstrations (keytraj.screening._motion), against
written-out differences, hand-worked motions and the learner's own preprocessing."""
import numpy as np
import pytest

from keytraj.screening import QUANTITIES, derivative_magnitudes, motion_statistics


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
