"""The demonstrations and X_gen on one time axis; files named by their short names.

The spline of Section IV-C is fitted at the key-point clusters' times
(``aligned_key_times_``), so X_gen's time axis is the learner's map from reference
frames to time.  The report draws the demonstrations through that same map.
"""
import warnings

import numpy as np
import pytest

from keytraj import KeytrajWarning, TrajectoryLearner
from keytraj.report import aligned_band
from keytraj.report._common import demonstration_times, generalized_times


def _fit(small_set, **params):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)  # Q adapted to the short set
        return TrajectoryLearner(**params).fit(small_set.demonstrations, times=small_set.times,
                                               columns=small_set.columns)


@pytest.fixture(scope="module")
def mean_timing_model(small_set):
    return _fit(small_set, timing="mean")


@pytest.fixture(scope="module")
def paper_model(small_set):
    return _fit(small_set, preset="paper")


def inside_band(model, t_band):
    """Fraction of X_gen's samples inside the min-max band drawn at ``t_band``, per column."""
    _, aligned = aligned_band(model)
    lo, hi = aligned.min(axis=0), aligned.max(axis=0)
    out = []
    for d in range(aligned.shape[2]):
        x = model.trajectory_[:, d]
        out.append(np.mean((x >= np.interp(model.time_, t_band, lo[:, d]))
                           & (x <= np.interp(model.time_, t_band, hi[:, d]))))
    return np.array(out)


def test_the_reference_frames_are_timed_as_the_spline_times_its_key_points(small_model):
    t = generalized_times(small_model)
    L = int(small_model.reference_length_)
    assert t.shape == (L,) and t[0] == 0.0 and np.all(np.diff(t) >= 0)
    assert t[-1] == pytest.approx((L - 1) * small_model.dt_, rel=1e-12)
    # the learner's own cluster times are this map at its key frames (median timing)
    np.testing.assert_allclose(
        np.interp(small_model.reference_key_frames_, np.arange(L), t),
        small_model.aligned_key_times_[0], rtol=0, atol=1e-9 * t[-1])


def test_mean_timing_is_the_learners_within_a_frame(mean_timing_model):
    """timing="mean" is recomputed from the rounded paths: within one frame of the learner."""
    m = mean_timing_model
    L = int(m.reference_length_)
    got = np.interp(m.reference_key_frames_, np.arange(L), generalized_times(m))
    err = np.abs(got - m.aligned_key_times_[0])
    assert err.max() <= m.dt_, err.max() / m.dt_


def test_the_state_correspondence_keeps_the_reference_time(paper_model):
    """preset="paper": X_y,warped is re-timed to the mean duration (eq. 5), frame u at u dt."""
    L = int(paper_model.reference_length_)
    np.testing.assert_array_equal(generalized_times(paper_model), np.arange(L) * paper_model.dt_)
    del paper_model.params_  # a model file written before the presets: the same
    np.testing.assert_array_equal(generalized_times(paper_model), np.arange(L) * paper_model.dt_)


@pytest.mark.parametrize("fixture", ["small_model", "mean_timing_model"])
def test_x_gen_lies_in_the_band_of_the_demonstrations(fixture, request):
    """X_gen is a smoothing spline through the clusters' centres, which lie in the band of
    the demonstrations at their time: it leaves the band only where the spline rounds a
    corner. At least 90 % of its samples are inside in every column. (The paper's state
    correspondence leaves it more often: its clusters are not the same place on each
    demonstration.)"""
    model = request.getfixturevalue(fixture)
    t, _ = aligned_band(model)
    frac = inside_band(model, t)
    assert frac.min() >= 0.9, frac


def test_the_key_points_are_in_the_band_at_their_time(small_model):
    """Member m of cluster j, drawn at the cluster's time (as Fig. 7 draws it), lies in the
    band there: the band and the key points share X_gen's time axis."""
    t, aligned = aligned_band(small_model)
    lo, hi = aligned.min(axis=0), aligned.max(axis=0)
    scale = np.ptp(np.concatenate(small_model.demonstrations_), axis=0)
    T = small_model.aligned_key_times_
    K = small_model.key_points_
    inside = [(K[..., d] >= np.interp(T, t, lo[:, d]) - 0.01 * scale[d])
              & (K[..., d] <= np.interp(T, t, hi[:, d]) + 0.01 * scale[d])
              for d in range(K.shape[2])]
    assert np.mean(inside) >= 0.95, np.mean(inside)


def test_a_demonstration_drawn_through_its_path_is_on_x_gens_time(small_model):
    """demonstration_times: frame v at the time of the reference frames it is matched to."""
    t = generalized_times(small_model)
    for m in (0, len(small_model.demonstrations_) - 1):
        tm = demonstration_times(small_model, m)
        n = small_model.demonstrations_[m].shape[0]
        assert tm.shape == (n,) and np.all(np.diff(tm) >= 0)
        assert tm[0] == 0.0 and tm[-1] == pytest.approx(t[-1], rel=1e-12)
        path = np.asarray(small_model.dtw_paths_[m])
        v = n // 2  # by hand: the mean time of the reference frames matched to v
        assert tm[v] == pytest.approx(np.interp(path[path[:, 1] == v, 0].mean(),
                                                np.arange(t.size), t), rel=1e-12)


def test_the_tube_is_drawn_around_x_gen_at_two_standard_deviations(small_model):
    """The report's tube trace is X_gen +- 2 std_ on X_gen's own time, in every column."""
    from keytraj.report._common import thin
    from keytraj.report._figures import dimensions

    fig = dimensions(small_model)
    tubes = [tr for tr in fig.data if tr.name == "tube of X_gen, +- 2 SD"]
    assert len(tubes) == len(small_model.columns_)
    gi = thin(small_model.time_.size)
    for d, tube in enumerate(tubes):
        n = gi.size
        x, y = np.asarray(tube.x, dtype=float), np.asarray(tube.y, dtype=float)
        np.testing.assert_allclose(x[:n], small_model.time_[gi], rtol=1e-6)
        mid, half = small_model.trajectory_[gi, d], 2 * small_model.std_[gi, d]
        scale = np.abs(mid).max() + half.max()       # float32 storage: 1e-7 of the values
        np.testing.assert_allclose(y[:n], mid + half, atol=1e-6 * scale)
        np.testing.assert_allclose(y[n:][::-1], mid - half, atol=1e-6 * scale)
        assert np.all(half > 0)
