"""Tests of DBA: keytraj.dtw.dtw_barycenter against tslearn and by hand, DBABaseline."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from keytraj.baselines import DBABaseline, dtw_barycenter, fit_baselines, make_method
from keytraj.dtw import dtw

from .cases import curve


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
        out.append(curve(s) + 0.03 * rng.normal(size=(n, 2)))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dba_agrees_with_tslearn_from_the_same_start(seed):
    tslearn_dba, tslearn_dtw = _tslearn_dba()
    X = _warped_curves(seed)
    ours, info = dtw_barycenter(X, init=X[0], band=None, n_iter=30, tol=1e-9)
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
    x = curve(np.linspace(0, 1, 60))
    b, info = dtw_barycenter([x, x.copy(), x.copy()])
    np.testing.assert_allclose(b, x, rtol=0, atol=1e-14)    # (x + x + x) / 3 rounds
    assert info["costs"][0] == 0.0 and info["costs"][-1] < 1e-12
    # copies slowed down by repeating frames: zero cost from x, so x stays the average
    slow = [np.repeat(x, r, axis=0) for r in (1, 2, 3)]
    b, info = dtw_barycenter(slow, init=0, band=None)
    np.testing.assert_allclose(b, x, rtol=0, atol=1e-14)


def test_dba_medoid_start_and_errors():
    x = curve(np.linspace(0, 1, 40))
    series = [x + 0.5, x + 0.05, x, x - 0.1]       # x + 0.05 is nearest all the others
    _, info = dtw_barycenter(series, n_iter=0)
    assert info["init"] == 1 and info["n_iter"] == 0
    with pytest.raises(ValueError, match="series should be a non-empty list"):
        dtw_barycenter([])
    with pytest.raises(ValueError, match=r"series\[1\] should have D=2 columns"):
        dtw_barycenter([x, x[:, :1]])
    with pytest.raises(ValueError, match="init should be 'medoid'"):
        dtw_barycenter([x], init="mean")
    with pytest.raises(ValueError, match=r"series\[1\] should not contain NaN or inf"):
        dtw_barycenter([x, np.full_like(x, np.inf)])


def _scripted(costs):
    """An aligner giving the scripted summed costs in turn (identity paths), and its calls."""
    calls = []

    def align(reference, series):
        calls.append(reference.copy())
        c = costs[len(calls) - 1] / len(series)
        return [(c, np.column_stack([np.arange(len(x)), np.arange(len(x))])) for x in series]

    return align, calls


_SERIES = [np.array([[0.0], [2.0], [4.0]]), np.array([[2.0], [4.0], [6.0]])]
_MEAN = [[1.0], [3.0], [5.0]]      # their DBA update along the identity paths


@pytest.mark.parametrize("accept_equal", [False, True])
def test_dba_stopping_rule_at_and_beside_the_tolerance(accept_equal):
    start = np.zeros((3, 1))
    # 100 -> 90 is a 10 % decrease, above tol = 5 %: kept, go on; 90 -> 85.5 is exactly
    # 5 % of 90: kept, and the iterations stop (<=, not <)
    align, calls = _scripted([100.0, 90.0, 85.5, 1.0])
    b, info = dtw_barycenter(_SERIES, start, 10, 0.05, align=align,
                             accept_equal=accept_equal)
    assert info["costs"] == [100.0, 90.0, 85.5] and len(calls) == 3
    assert info["n_iter"] == 2 and info["n_updates"] == 2 and info["converged"]
    np.testing.assert_array_equal(b, _MEAN)
    assert info["alignments"][0][0] == 85.5 / 2     # the alignments of b itself
    # relative to the previous cost (90), not the first (100): 4.4 stops, 4.6 goes on
    align, _ = _scripted([100.0, 90.0, 85.6, 85.59])
    _, info = dtw_barycenter(_SERIES, start, 10, 0.05, align=align)
    assert info["n_iter"] == 2 and info["costs"][-1] == 85.6
    align, _ = _scripted([100.0, 90.0, 85.4, 85.39])
    _, info = dtw_barycenter(_SERIES, start, 10, 0.05, align=align)
    assert info["n_iter"] == 3 and info["costs"][-1] == 85.39
    # a rise is discarded under either rule: the start is returned with its alignment
    align, _ = _scripted([10.0, 10.5])
    b, info = dtw_barycenter(_SERIES, start, 10, 0.0, align=align,
                             accept_equal=accept_equal)
    assert info["n_iter"] == 1 and info["n_updates"] == 0 and info["converged"]
    np.testing.assert_array_equal(b, start)
    assert info["alignments"][0][0] == 5.0
    # a tie: kept only with accept_equal; the iterations stop either way
    align, _ = _scripted([10.0, 10.0, 1.0])
    b, info = dtw_barycenter(_SERIES, start, 10, 0.0, align=align,
                             accept_equal=accept_equal)
    assert info["n_iter"] == 1 and info["n_updates"] == int(accept_equal)
    np.testing.assert_array_equal(b, _MEAN if accept_equal else start)
    # n_iter caps the updates computed; not converged then
    align, _ = _scripted([100.0, 50.0, 25.0])
    _, info = dtw_barycenter(_SERIES, start, 2, 0.0, align=align)
    assert info["n_iter"] == 2 and info["n_updates"] == 2 and not info["converged"]
    align, calls = _scripted([100.0])
    b, info = dtw_barycenter(_SERIES, start, 0, 0.0, align=align)
    assert len(calls) == 1 and info["n_iter"] == 0 and info["costs"] == [100.0]
    np.testing.assert_array_equal(b, start)


def test_dba_from_zero_cost_stops_at_once():
    # a zero initial cost: any update is at best a tie, and 0 <= tol * 0 stops
    align, _ = _scripted([0.0, 0.0, 0.0])
    _, info = dtw_barycenter(_SERIES, np.zeros((3, 1)), 5, 1e-3, align=align)
    assert info["n_iter"] == 1 and info["n_updates"] == 0 and info["converged"]


def test_dba_default_aligner_equals_the_same_dtw_passed_as_align():
    X = _warped_curves(3)
    cols = [1]
    ours, info = dtw_barycenter(X, 0, 5, 1e-4, band=0.2, align_columns=cols)

    def align(reference, series):
        return [dtw(np.ascontiguousarray(reference[:, cols]), np.ascontiguousarray(x[:, cols]),
                    band=0.2) for x in series]

    theirs, info2 = dtw_barycenter(X, 0, 5, 1e-4, align=align)
    np.testing.assert_array_equal(ours, theirs)
    assert info["costs"] == info2["costs"] and info["init"] == info2["init"] == 0


def test_dba_parameter_errors_and_the_deprecated_max_iter():
    x = curve(np.linspace(0, 1, 20))

    def align(reference, series):
        return [dtw(reference, s, band=None) for s in series]

    with pytest.raises(ValueError, match="band and align_columns configure the default"):
        dtw_barycenter([x, x], 0, align=align, band=0.1)
    with pytest.raises(ValueError, match="band and align_columns configure the default"):
        dtw_barycenter([x, x], 0, align=align, align_columns=[0])
    with pytest.raises(ValueError, match="init='medoid' uses the default aligner"):
        dtw_barycenter([x, x], align=align)
    with pytest.raises(TypeError, match="align should be a callable or None, got int"):
        dtw_barycenter([x, x], 0, align=3)
    with pytest.raises(ValueError, match=r"n_iter=-1 should be >= 0"):
        dtw_barycenter([x, x], 0, -1)
    with pytest.raises(ValueError, match=r"align_columns\[...\]=2 should be <= 1"):
        dtw_barycenter([x, x], 0, align_columns=[2])
    with pytest.raises(ValueError, match="align_columns should name at least one column"):
        dtw_barycenter([x, x], 0, align_columns=[])
    with pytest.raises(ValueError, match=r"init=2 should be <= 1"):
        dtw_barycenter([x, x], 2)
    with pytest.raises(ValueError, match="init should have D=2 columns, got 1"):
        dtw_barycenter([x, x], x[:, :1])
    with pytest.warns(DeprecationWarning, match="max_iter is deprecated; use n_iter"):
        old, info = dtw_barycenter([x, x[::2]], 0, max_iter=0)
    assert info["n_iter"] == 0
    np.testing.assert_array_equal(old, x)


def test_dba_baseline_recovers_a_smooth_known_curve(curve_demos):
    est = DBABaseline(smoothing_window=0, band=None).fit(curve_demos, columns=("a", "b"))
    assert est.medoid_ in (0, 1, 2) and est.converged_
    assert est.barycenter_.shape == curve_demos[est.medoid_].shape
    # re-timed to the mean duration (180, 230, 200 frames at 100 Hz: 2.03 s)
    assert est.time_[-1] == pytest.approx(np.mean([179, 229, 199]) / 100, abs=0.006)
    np.testing.assert_allclose(np.diff(est.time_), 0.01)
    truth = curve(np.linspace(0, 1, est.time_.size))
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
