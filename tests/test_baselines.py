"""Tests of keytraj.baselines: Gen2 (Calinon [11]), Gen3 (Asfour [21]) and GMM/GMR [4]."""
from __future__ import annotations

import copy
from types import SimpleNamespace

import csaps
import numpy as np
import pytest
from scipy.stats import multivariate_normal

from keytraj import KeytrajWarning
from keytraj.baselines import (
    BASELINES,
    GMR_TIMING_STEPS,
    AsfourBaseline,
    CalinonBaseline,
    DBABaseline,
    GMRBaseline,
    dtw_barycenter,
    fit_baselines,
    gmr,
    make_method,
)
from keytraj.compare import compare
from keytraj.learner import TrajectoryLearner
from keytraj.datasets import painting_panel

from conftest import assert_reference_is_most_likely

# small codebooks, fixed (the Q adaptation to small data is tested in test_learner.py)
LEARNER_PARAMS = dict(n_clusters=16, n_symbols=32, min_frames_per_symbol=1)


# ---------------------------------------------------------------------------
# GMR
# ---------------------------------------------------------------------------
def test_gmr_one_component_is_the_linear_regression_of_x_on_t():
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 5, 400)
    X = np.column_stack([2 + 3 * t, -1 + 0.5 * t]) + rng.normal(size=(400, 2))
    Z = np.column_stack([t, X])
    mean, cov = Z.mean(axis=0), np.cov(Z, rowvar=False)
    t_new = np.linspace(-1, 6, 9)
    out = gmr(t_new, [1.0], mean[None], cov[None])
    for d in range(2):                              # ordinary least squares, independently
        slope, intercept = np.polyfit(t, X[:, d], 1)
        np.testing.assert_allclose(out[:, d], intercept + slope * t_new, rtol=1e-10)


def test_gmr_two_component_hand_case():
    weights = [0.5, 0.5]
    means = [[0.0, 0.0], [4.0, 10.0]]
    covs = [[[1.0, 0.5], [0.5, 1.0]], [[1.0, -1.0], [-1.0, 2.0]]]
    out = gmr([2.0, 0.0], weights, means, covs)
    # t = 2: equal responsibilities; component means 0 + 0.5*2 = 1 and 10 - 1*(2-4) = 12
    assert out[0, 0] == pytest.approx(6.5, rel=1e-14)
    # t = 0: h2/h1 = exp(-(0-4)^2/2) = e^-8; component means 0 and 10 - 1*(0-4) = 14
    r = np.exp(-8.0)
    assert out[1, 0] == pytest.approx(14 * r / (1 + r), rel=1e-12)


def test_gmr_matches_numerical_conditioning_of_the_mixture():
    rng = np.random.default_rng(2)
    K = 3
    weights = np.array([0.2, 0.5, 0.3])
    means = rng.normal(size=(K, 2)) * [2.0, 3.0]
    covs = []
    for _ in range(K):
        A = rng.normal(size=(2, 2))
        covs.append(A @ A.T + 0.3 * np.eye(2))
    covs = np.array(covs)
    t_new = np.array([-2.0, -0.3, 0.4, 1.7])
    mean, cov, h = gmr(t_new, weights, means, covs, return_covariance=True)
    x = np.linspace(-40, 40, 40001)
    for i, t in enumerate(t_new):
        pts = np.column_stack([np.full_like(x, t), x])
        p = sum(w * multivariate_normal(m, c).pdf(pts) for w, m, c in zip(weights, means, covs))
        z = np.trapezoid(p, x)
        ex = np.trapezoid(x * p, x) / z
        var = np.trapezoid((x - ex) ** 2 * p, x) / z
        assert mean[i, 0] == pytest.approx(ex, rel=1e-7, abs=1e-9)
        assert cov[i, 0, 0] == pytest.approx(var, rel=1e-6)
    np.testing.assert_allclose(h.sum(axis=1), 1.0)


def test_gmr_far_from_every_component_stays_finite():
    # log-sum-exp: at t = 1e6 every density underflows, the widest component takes over
    means = [[0.0, 1.0], [10.0, 5.0]]
    covs = [[[1.0, 0.0], [0.0, 1.0]], [[4.0, 2.0], [2.0, 3.0]]]
    out = gmr([1e6], [0.9, 0.1], means, covs)
    assert np.isfinite(out).all()
    assert out[0, 0] == pytest.approx(5.0 + 2.0 / 4.0 * (1e6 - 10.0))


def test_gmr_validation_messages():
    m, c = [[0.0, 1.0]], [[[1.0, 0.0], [0.0, 1.0]]]
    with pytest.raises(ValueError, match="weights should all be > 0"):
        gmr([0.0], [-1.0], m, c)
    with pytest.raises(ValueError, match=r"means should have shape \(K, 1 \+ D\) = \(2, 1 \+ D\)"):
        gmr([0.0], [0.5, 0.5], m, c)
    with pytest.raises(ValueError, match=r"covariances should have shape .* = \(1, 2, 2\), got"):
        gmr([0.0], [1.0], m, [[[1.0]]])
    with pytest.raises(ValueError, match="time variances S_tt"):
        gmr([0.0], [1.0], m, [[[0.0, 0.0], [0.0, 1.0]]])


# ---------------------------------------------------------------------------
# GMRBaseline
# ---------------------------------------------------------------------------
def _curve(s):
    return np.column_stack([np.sin(2 * np.pi * s), np.cos(np.pi * s)])


@pytest.fixture(scope="module")
def curve_demos():
    rng = np.random.default_rng(1)
    return [_curve(np.linspace(0, 1, n)) + 0.01 * rng.normal(size=(n, 2))
            for n in (180, 230, 200)]


def test_gmr_baseline_recovers_a_smooth_known_curve(curve_demos):
    est = GMRBaseline(n_components=12, smoothing_window=0).fit(curve_demos, columns=("a", "b"))
    assert est.reference_ == 2                      # the median length, 200 frames
    R = 200
    assert est.trajectory_.shape == (R, 2) and est.time_.shape == (R,)
    np.testing.assert_allclose(est.time_, np.arange(R) * 0.01)
    truth = _curve(np.linspace(0, 1, R))
    assert np.abs(est.trajectory_ - truth).max() < 0.05
    assert np.sqrt(np.mean((est.trajectory_ - truth) ** 2)) < 0.015
    assert tuple(est.timings_) == ("preprocessing", "dtw_alignment", "gmm_encoding", "gmr")
    assert est.aligned_.shape == (3, R, 2)
    # the means are reported in original units: time (s) first
    assert est.means_[:, 0].min() >= 0 and est.means_[:, 0].max() <= est.time_[-1]


def test_gmr_baseline_is_deterministic_and_selects_by_bic(curve_demos):
    params = dict(candidate_components=(2, 4, 8), selection_samples=300, smoothing_window=0,
                  random_state=3)
    a = GMRBaseline(**params).fit(curve_demos)
    b = GMRBaseline(**params).fit(curve_demos)
    np.testing.assert_array_equal(a.trajectory_, b.trajectory_)
    assert set(a.bic_) == {2, 4, 8}
    assert a.n_components_ == min(a.bic_, key=a.bic_.get)
    assert "gmm_model_selection" in a.timings_
    assert set(a.timings_) <= set(GMR_TIMING_STEPS)


def test_gmr_baseline_fit_from_reuses_preprocessed_demonstrations(curve_demos):
    fitted = GMRBaseline(n_components=6, smoothing_window=0, reference=0).fit(curve_demos)
    learner = SimpleNamespace(demonstrations_=fitted.demonstrations_, dt_=0.01,
                              columns_=("a", "b"), timings_={"preprocessing": (1.0, 2.0)})
    reused = GMRBaseline.from_learner(learner, n_components=6, reference=0)
    np.testing.assert_allclose(reused.trajectory_, fitted.trajectory_, rtol=1e-9, atol=1e-12)
    assert reused.timings_["preprocessing"] == (1.0, 2.0)
    assert reused.columns_ == ("a", "b")


def test_gmr_baseline_errors_and_warnings(curve_demos):
    with pytest.raises(ValueError, match="n_components=0 should be >= 1"):
        GMRBaseline(n_components=0).fit(curve_demos)
    with pytest.raises(ValueError, match="reference=3 should be < the number of demonstrations"):
        GMRBaseline(n_components=2, reference=3).fit(curve_demos)
    with pytest.raises(ValueError, match="init should be 'time' or 'kmeans'"):
        GMRBaseline(init="random").fit(curve_demos)
    with pytest.raises(ValueError, match="should be <= the number of aligned samples"):
        GMRBaseline(n_components=1000).fit(curve_demos)
    with pytest.raises(ValueError, match="without the attribute"):
        GMRBaseline(n_components=2).fit_from(object())
    with pytest.raises(ValueError, match="candidate_components should hold at least one"):
        GMRBaseline(candidate_components=()).fit(curve_demos)
    with pytest.raises(TypeError, match="learner_params should be a dict"):
        CalinonBaseline(learner_params=[("n_clusters", 8)]).fit(curve_demos)
    with pytest.raises(RuntimeError, match="GMRBaseline is not fitted yet"):
        GMRBaseline().to_frame_dict()
    with pytest.warns(KeytrajWarning, match="did not converge in max_iter=1"):
        GMRBaseline(n_components=4, max_iter=1, init="kmeans").fit(curve_demos)


# ---------------------------------------------------------------------------
# Gen2 and Gen3 on a hand-built fitted learner
# ---------------------------------------------------------------------------
@pytest.fixture
def toy_learner():
    """Three 2-D demonstrations with 5 key points; index 2 is null in demo 0."""
    dt = 0.1
    n = [41, 51, 46]
    demos = [np.column_stack([np.linspace(0, 1, k) ** 2, np.sin(np.linspace(0, 3, k))])
             for k in n]
    frames = np.array([[0, 10, -1, 30, 40],
                       [0, 12, 25, 37, 50],
                       [0, 11, 22, 33, 45]])
    null = frames < 0
    kps = np.full((3, 5, 2), np.nan)
    for m in range(3):
        kps[m, ~null[m]] = demos[m][frames[m, ~null[m]]]
    aligned = np.array([[0.0, 1.1, np.nan, 3.2, 4.4],
                        [0.0, 1.3, 2.1, 3.4, 4.4],
                        [0.0, 0.9, 2.3, 3.0, 4.4]])
    return SimpleNamespace(
        demonstrations_=demos, dt_=dt, columns_=("x", "y"), state_key_frames_=frames,
        state_null_mask_=null, state_key_points_=kps, state_key_times_=aligned, reference_=1,
        time_=np.arange(45) * dt, smooth=0.975, timings_={"preprocessing": (0.5, 0.6),
                                                          "dtw_alignment": (0.1, 0.2)})


def test_asfour_drops_a_key_point_missing_from_one_demonstration(toy_learner):
    est = AsfourBaseline.from_learner(toy_learner)
    assert est.common_indices_.tolist() == [0, 1, 3, 4]
    assert est.dropped_indices_.tolist() == [2]
    np.testing.assert_allclose(est.knot_times_, [0.0, 1.1, 3.2, 4.4])
    kps = toy_learner.state_key_points_
    np.testing.assert_allclose(est.knot_values_, kps[:, [0, 1, 3, 4]].mean(axis=0))
    # linear interpolation passes through the knots and is linear between them
    traj = est.trajectory_
    assert traj.shape == (45, 2)
    np.testing.assert_allclose(est.time_, toy_learner.time_)
    for t, v in zip(est.knot_times_, est.knot_values_):
        k = int(round(t / 0.1))
        np.testing.assert_allclose(traj[k], v, atol=1e-12)
    mid = traj[22]          # t = 2.2, between the knots at 1.1 and 3.2
    frac = (2.2 - 1.1) / (3.2 - 1.1)
    np.testing.assert_allclose(mid, (1 - frac) * est.knot_values_[1] + frac
                               * est.knot_values_[2], atol=1e-12)
    assert set(est.timings_) == {"preprocessing", "dtw_alignment", "linear_interpolation"}


def test_asfour_needs_two_common_key_points(toy_learner):
    bad = copy.deepcopy(toy_learner)
    bad.state_null_mask_[:, 1:] = True
    with pytest.raises(ValueError, match="at least 2 key points common"):
        AsfourBaseline().fit_from(bad)
    with pytest.raises(ValueError, match="without the attribute"):
        AsfourBaseline().fit_from(SimpleNamespace(time_=None))


def test_calinon_is_a_smoothing_spline_through_the_reference_key_points(toy_learner):
    est = CalinonBaseline.from_learner(toy_learner)
    y = toy_learner.reference_
    assert est.reference_ == y
    np.testing.assert_array_equal(est.key_indices_, [0, 1, 2, 3, 4])
    np.testing.assert_allclose(est.knot_times_, [0.0, 1.2, 2.5, 3.7, 5.0])
    np.testing.assert_array_equal(est.knot_values_,
                                  toy_learner.demonstrations_[y][[0, 12, 25, 37, 50]])
    assert est.trajectory_.shape == (51, 2)
    np.testing.assert_allclose(est.time_, np.arange(51) * 0.1)
    # the oracle: csaps with the learner's effective p (time in seconds), every knot
    # weighted by M as Gen1's clusters are
    p = getattr(toy_learner, "smoothing_p_", toy_learner.smooth)
    M = len(toy_learner.demonstrations_)
    for d in range(2):
        ref = csaps.CubicSmoothingSpline(est.knot_times_, est.knot_values_[:, d],
                                         weights=np.full(5, float(M)), smooth=p)(est.time_)
        np.testing.assert_allclose(est.trajectory_[:, d], ref, rtol=1e-8, atol=1e-10)
    assert est.smooth_ == p
    assert "spline_interpolation" in est.timings_


def test_calinon_skips_null_key_points_of_its_demonstration(toy_learner):
    lrn = copy.deepcopy(toy_learner)
    lrn.reference_ = 0
    est = CalinonBaseline(smooth=1.0).fit_from(lrn)
    assert est.key_indices_.tolist() == [0, 1, 3, 4]
    # smooth = 1 interpolates: the curve passes through the key points of X_0
    frames = [0, 10, 30, 40]
    np.testing.assert_allclose(est.trajectory_[frames], lrn.demonstrations_[0][frames],
                               atol=1e-9)
    with pytest.raises(ValueError, match="smooth=0.0 should be > 0.0"):
        CalinonBaseline(smooth=0.0).fit_from(lrn)


# ---------------------------------------------------------------------------
# on a real fitted learner (synthetic painting demonstrations)
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def panel():
    return painting_panel(n_subjects=2, demos_per_subject=2, duration_scale=0.3,
                          random_state=0)


@pytest.fixture(scope="module")
def learner(panel):
    return TrajectoryLearner(**LEARNER_PARAMS).fit(panel.demonstrations, times=panel.times,
                                                   columns=panel.columns)


def test_calinon_follows_its_chosen_demonstration(learner):
    gen2 = CalinonBaseline.from_learner(learner)
    y = learner.reference_
    assert_reference_is_most_likely(learner)
    assert gen2.trajectory_.shape == learner.demonstrations_[y].shape
    res = compare({"gen2": gen2}, learner, scaling="linear")
    to_demos = res.matrix[0, 1:]
    assert int(np.argmin(to_demos)) == y
    # and more so when the spline interpolates its key points
    tight = CalinonBaseline(smooth=1.0).fit_from(learner)
    to_demos = compare({"gen2": tight}, learner, scaling="linear").matrix[0, 1:]
    assert int(np.argmin(to_demos)) == y
    assert to_demos[y] < 0.5 * np.min(np.delete(to_demos, y))


def test_asfour_on_a_real_fit_drops_every_null_key_point(learner):
    gen3 = AsfourBaseline.from_learner(learner)
    null_somewhere = np.flatnonzero(learner.state_null_mask_.any(axis=0))
    assert set(null_somewhere) <= set(gen3.dropped_indices_.tolist())
    # make one more interior key point null in a single demonstration of a copy
    j = int(gen3.common_indices_[len(gen3.common_indices_) // 2])
    edited = copy.deepcopy(learner)
    edited.state_null_mask_[1, j] = True
    edited.state_key_frames_[1, j] = -1
    edited.state_key_points_[1, j] = np.nan
    edited.state_key_times_[1, j] = np.nan
    again = AsfourBaseline.from_learner(edited)
    assert j not in again.common_indices_ and j in again.dropped_indices_
    assert again.knot_times_.size == gen3.knot_times_.size - 1
    assert again.trajectory_.shape == learner.trajectory_.shape


def test_fit_equals_fit_from_a_learner_with_the_same_parameters(panel, learner):
    for cls in (CalinonBaseline, AsfourBaseline):
        direct = cls(learner_params=LEARNER_PARAMS).fit(panel.demonstrations, times=panel.times,
                                                       columns=panel.columns)
        reused = cls.from_learner(learner)
        np.testing.assert_allclose(direct.trajectory_, reused.trajectory_, rtol=1e-12)
        assert direct.columns_ == tuple(panel.columns)


def test_registry_and_fit_baselines(learner):
    assert set(BASELINES) == {"calinon", "asfour", "gmr"}
    assert isinstance(make_method("KeyTraj", n_clusters=8), TrajectoryLearner)
    assert isinstance(make_method("gmr", n_components=3), GMRBaseline)
    assert make_method("gmr", n_components=3).n_components == 3
    with pytest.raises(ValueError, match=r"name should be one of \['keytraj', 'calinon'"):
        make_method("dmp")
    fitted = fit_baselines(learner, ("calinon", "asfour"))
    assert list(fitted) == ["calinon", "asfour"]
    assert all(est.columns_ == learner.columns_ for est in fitted.values())
    with pytest.raises(ValueError, match="methods should name baselines only"):
        fit_baselines(learner, ("keytraj",))


# ---------------------------------------------------------------------------
# DBA (Petitjean et al. 2011)
# ---------------------------------------------------------------------------
def _tslearn_dba():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")        # tslearn warns when h5py is absent
        from tslearn.barycenters import dtw_barycenter_averaging
        from tslearn.metrics import dtw as tslearn_dtw
    return dtw_barycenter_averaging, tslearn_dtw


def _warped_curves(seed, m=5):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(m):
        n = int(rng.integers(30, 50))
        s = np.linspace(0, 1, n) ** rng.uniform(0.7, 1.4)
        out.append(_curve(s) + 0.03 * rng.normal(size=(n, 2)))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dba_agrees_with_tslearn_from_the_same_start(seed):
    tslearn_dba, tslearn_dtw = _tslearn_dba()
    X = _warped_curves(seed)
    ours, info = dtw_barycenter(X, init=X[0], band=None, max_iter=30, tol=1e-9)
    theirs = tslearn_dba(X, init_barycenter=X[0], max_iter=30, tol=1e-9)
    assert ours.shape == theirs.shape == X[0].shape
    # tslearn aligns by squared Euclidean cost, keytraj by eq. (4)'s city-block cost:
    # the alignments differ at a few frames, the averages by about 1 % of the amplitude
    assert np.sqrt(np.mean((ours - theirs) ** 2)) < 0.02
    assert np.abs(ours - theirs).max() < 0.15
    # and each is (nearly) as good as the other by tslearn's own DBA objective
    inertia = [sum(tslearn_dtw(b, x) ** 2 for x in X) for b in (ours, theirs)]
    assert inertia[0] < 1.05 * inertia[1]
    assert info["converged"] and info["costs"][-1] <= info["costs"][0]


def test_dba_hand_worked_update():
    # B = [0, 3]; X1 = [0, 2, 4] aligns (0,0), (1,1), (1,2) (cost 2, against 3 for the
    # other path); X2 = [0, 4] aligns diagonally.  B[1] = mean(2, 4, 4) = 10/3, and the
    # paths do not change any more.
    b, info = dtw_barycenter([[0.0, 2.0, 4.0], [0.0, 4.0]], init=[0.0, 3.0], band=None)
    np.testing.assert_allclose(b.ravel(), [0.0, 10.0 / 3.0], rtol=1e-14)
    assert info["n_iter"] == 2 and info["converged"] and info["init"] is None
    # costs: (1 + 1) + 1 from [0, 3]; (4/3 + 2/3) + 2/3 from [0, 10/3]
    np.testing.assert_allclose(info["costs"], [3.0, 8.0 / 3.0, 8.0 / 3.0], rtol=1e-14)


def test_dba_of_identical_or_repeated_series_is_that_series():
    x = _curve(np.linspace(0, 1, 60))
    b, info = dtw_barycenter([x, x.copy(), x.copy()])
    np.testing.assert_allclose(b, x, rtol=0, atol=1e-14)    # (x + x + x) / 3 rounds
    assert info["costs"][0] == 0.0 and info["costs"][-1] < 1e-12
    # copies slowed down by repeating frames: zero cost from x, so x stays the average
    slow = [np.repeat(x, r, axis=0) for r in (1, 2, 3)]
    b, info = dtw_barycenter(slow, init=0, band=None)
    np.testing.assert_allclose(b, x, rtol=0, atol=1e-14)


def test_dba_medoid_start_and_errors():
    x = _curve(np.linspace(0, 1, 40))
    series = [x + 0.5, x + 0.05, x, x - 0.1]       # x + 0.05 is nearest all the others
    _, info = dtw_barycenter(series, max_iter=0)
    assert info["init"] == 1 and info["n_iter"] == 0
    with pytest.raises(ValueError, match="series should be a non-empty list"):
        dtw_barycenter([])
    with pytest.raises(ValueError, match=r"series\[1\] should have D=2 columns"):
        dtw_barycenter([x, x[:, :1]])
    with pytest.raises(ValueError, match="init should be 'medoid'"):
        dtw_barycenter([x], init="mean")
    with pytest.raises(ValueError, match=r"series\[1\] should not contain NaN or inf"):
        dtw_barycenter([x, np.full_like(x, np.inf)])


def test_dba_baseline_recovers_a_smooth_known_curve(curve_demos):
    est = DBABaseline(smoothing_window=0, band=None).fit(curve_demos, columns=("a", "b"))
    assert est.medoid_ in (0, 1, 2) and est.converged_
    assert est.barycenter_.shape == curve_demos[est.medoid_].shape
    # re-timed to the mean duration (180, 230, 200 frames at 100 Hz: 2.03 s)
    assert est.time_[-1] == pytest.approx(np.mean([179, 229, 199]) / 100, abs=0.006)
    np.testing.assert_allclose(np.diff(est.time_), 0.01)
    truth = _curve(np.linspace(0, 1, est.time_.size))
    assert np.sqrt(np.mean((est.trajectory_ - truth) ** 2)) < 0.02
    assert tuple(est.timings_) == ("preprocessing", "dba_initialization", "dba_iterations",
                                   "retiming")


def test_dba_baseline_from_learner_make_method_and_angles(curve_demos):
    fitted = DBABaseline(smoothing_window=0).fit(curve_demos)
    learner = SimpleNamespace(demonstrations_=fitted.demonstrations_, dt_=0.01, rate_=100.0,
                              columns_=("x0", "x1"), timings_={"preprocessing": (1.0, 2.0)})
    reused = make_method("DBA").fit_from(learner)
    np.testing.assert_allclose(reused.trajectory_, fitted.trajectory_, rtol=1e-12)
    assert reused.timings_["preprocessing"] == (1.0, 2.0)
    assert fit_baselines(learner, ("dba",))["dba"].columns_ == ("x0", "x1")
    # an angle column is averaged but not aligned on: a yaw swinging out of phase
    # changes nothing about which frames are matched
    with_yaw = [np.column_stack([d, np.sin(7 * np.arange(len(d)))]) for d in
                fitted.demonstrations_]
    learner.demonstrations_, learner.columns_ = with_yaw, ("x", "y", "yaw")
    angled = DBABaseline.from_learner(learner)
    np.testing.assert_allclose(angled.trajectory_[:, :2], fitted.trajectory_, rtol=1e-12)
    with pytest.raises(ValueError, match="without the attribute"):
        DBABaseline().fit_from(object())
