"""Tests of keytraj.baselines' GMM/GMR [4]: gmr() against independent oracles, GMRBaseline."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from keytraj import KeytrajWarning
from keytraj.baselines import GMR_TIMING_STEPS, CalinonBaseline, GMRBaseline, gmr

from .cases import curve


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
def test_gmr_baseline_recovers_a_smooth_known_curve(curve_demos):
    est = GMRBaseline(n_components=12, smoothing_window=0).fit(curve_demos, columns=("a", "b"))
    assert est.reference_ == 2                      # the median length, 200 frames
    R = 200
    assert est.trajectory_.shape == (R, 2) and est.time_.shape == (R,)
    np.testing.assert_allclose(est.time_, np.arange(R) * 0.01)
    truth = curve(np.linspace(0, 1, R))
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
