"""Every guard and boundary of keytraj.baselines, pinned at and beside its limit.

Each test names the rule it pins; the values sit exactly on the boundary and one step
beside it, so that a flipped comparison, a truncation instead of a rounding, or a
dropped term changes an outcome.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from keytraj import KeytrajWarning
from keytraj.baselines import AsfourBaseline, CalinonBaseline, DBABaseline, GMRBaseline, gmr
from keytraj.baselines._base import pooled_standardization
from keytraj.baselines._gmr import _median_length_index, _time_based_init
from keytraj.baselines.compare import (
    ComparisonResult,
    compare,
    default_references,
    format_summary,
    warp_onto_reference,
)

from .cases import curve


def _learner(demos, dt=0.01, **extra):
    """A stand-in fitted learner holding preprocessed demonstrations."""
    return SimpleNamespace(demonstrations_=demos, dt_=dt, rate_=1.0 / dt,
                           columns_=tuple(f"x{i}" for i in range(demos[0].shape[1])),
                           **extra)


# ------------------------------------------------------------------------------ gmr()
def test_gmr_rejects_a_zero_weight_and_accepts_a_tiny_one():
    m, c = [[0.0, 1.0], [5.0, 2.0]], [np.eye(2), np.eye(2)]
    with pytest.raises(ValueError, match=r"weights should all be > 0, got min\(weights\)=0.0"):
        gmr([0.0], [1.0, 0.0], m, c)
    # 1e-300 is a weight: at t = 500 the second component, 45 standard deviations nearer,
    # takes the whole responsibility
    out = gmr([500.0], [1.0, 1e-300], m, c)
    assert out[0, 0] == pytest.approx(2.0)
    # the priors are normalised: [2, 2] is [0.5, 0.5]
    np.testing.assert_array_equal(gmr([1.0, 3.0], [2.0, 2.0], m, c),
                                  gmr([1.0, 3.0], [0.5, 0.5], m, c))


def test_gmr_needs_one_output_column_and_a_positive_time_variance():
    with pytest.raises(ValueError, match=r"means should have shape \(K, 1 \+ D\) = \(1, 1 \+ D\)"
                                         r" with D >= 1, got \(1, 1\)"):
        gmr([0.0], [1.0], [[0.0]], [[[1.0]]])
    with pytest.raises(ValueError, match=r"S_tt\) should be > 0, got min=-1e-12"):
        gmr([0.0], [1.0], [[0.0, 1.0]], [[[-1e-12, 0.0], [0.0, 1.0]]])
    # just above zero: one component, the regression line through its mean
    out = gmr([2.0], [1.0], [[0.0, 1.0]], [[[1e-12, 0.0], [0.0, 1.0]]])
    assert out[0, 0] == 1.0


# ----------------------------------------------------------------------- GMRBaseline
def test_time_based_init_by_hand():
    # time-sorted equal-count slices [0, 1] and [2, 3]; each covariance + 1e-3 I
    # (reg_covar below 1e-3); a one-sample slice has zero covariance + that floor
    Z = np.array([[3.0, 6.0], [0.0, 0.0], [2.0, 4.0], [1.0, 2.0]])
    w, mu, prec = _time_based_init(Z, 2, 1e-6)
    np.testing.assert_array_equal(w, [0.5, 0.5])
    np.testing.assert_array_equal(mu, [[0.5, 1.0], [2.5, 5.0]])
    cov = np.array([[0.5, 1.0], [1.0, 2.0]]) + 1e-3 * np.eye(2)
    np.testing.assert_allclose(prec[0], np.linalg.inv(cov), rtol=1e-12)
    w, mu, prec = _time_based_init(Z, 4, 1e-6)
    np.testing.assert_array_equal(w, [0.25] * 4)
    np.testing.assert_allclose(prec, np.broadcast_to(1e3 * np.eye(2), (4, 2, 2)), rtol=1e-12)
    # a reg_covar above the floor is used instead
    _, _, prec = _time_based_init(Z, 4, 0.01)
    np.testing.assert_allclose(prec[0], 100.0 * np.eye(2), rtol=1e-12)
    # 5 samples in 2 slices: 3 then 2 (np.array_split), weights 0.6 and 0.4
    w, _, _ = _time_based_init(np.vstack([Z, [[4.0, 8.0]]]), 2, 1e-6)
    np.testing.assert_allclose(w, [0.6, 0.4])


def test_the_median_demonstration_is_the_lower_median():
    assert _median_length_index(np.array([10, 30, 20, 40])) == 2       # 20, not 30
    assert _median_length_index(np.array([10, 30, 20])) == 2
    assert _median_length_index(np.array([5])) == 0
    assert _median_length_index(np.array([7, 7])) == 0                 # ties: first


def _line_demos(lengths, d=1):
    return [np.column_stack([np.linspace(0.0, 1.0, n) * (k + 1) for k in range(d)])
            for n in lengths]


def test_gmr_reference_and_component_bounds():
    demos = _line_demos([4, 5])
    learner = _learner(demos)
    # reference = M - 1 is a demonstration, M is not
    est = GMRBaseline(n_components=2, reference=1).fit_from(learner)
    assert est.reference_ == 1 and est.trajectory_.shape == (5, 1)
    with pytest.raises(ValueError, match=r"reference=2 should be < the number of "
                                         r"demonstrations M=2"):
        GMRBaseline(n_components=2, reference=2).fit_from(learner)
    # K <= M * R: with R = 4 (reference 0) there are 8 aligned samples
    with pytest.raises(ValueError, match=r"n_components=9 should be <= the number of aligned "
                                         r"samples M \* R = 8"):
        GMRBaseline(n_components=9, reference=0).fit_from(learner)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")      # 8 Gaussians on 8 samples: degenerate EM
            est = GMRBaseline(n_components=8, reference=0).fit_from(learner)
    assert est.n_components_ == 8


def test_gmr_a_constant_column_keeps_unit_scale():
    # z is constant: its standard deviation is 0, scaled by 1 instead of divided by 0
    demos = [np.column_stack([curve(np.linspace(0, 1, n)), np.full(n, 7.0)])
             for n in (40, 50, 45)]
    est = GMRBaseline(n_components=3).fit_from(_learner(demos))
    assert est.data_scale_[3] == 1.0
    np.testing.assert_allclose(est.trajectory_[:, 2], 7.0, rtol=0, atol=1e-9)
    mu, sd = pooled_standardization(demos)
    assert sd[2] == 1.0 and mu[2] == 7.0 and (sd[:2] > 0).all() and sd[0] != 1.0


def test_gmr_bic_candidates_up_to_the_subsample_size():
    demos = _line_demos([30, 34], d=2)
    learner = _learner(demos)
    # 60 aligned samples (R = 30); a subsample of exactly 6: candidates <= 6 are tried
    est = GMRBaseline(candidate_components=(2, 6, 7), selection_samples=6,
                      reference=0).fit_from(learner)
    assert sorted(est.bic_) == [2, 6]
    # selection_samples >= the samples: all 60 are used, and 60 is still a candidate
    with pytest.raises(ValueError, match=r"candidate_components=\(61,\) should hold a value "
                                         r"<= the 60 samples available"):
        GMRBaseline(candidate_components=(61,), selection_samples=3000,
                    reference=0).fit_from(learner)
    with pytest.raises(ValueError, match=r"candidate_components=\(7,\) should hold a value "
                                         r"<= the 6 samples available"):
        GMRBaseline(candidate_components=(7,), selection_samples=6,
                    reference=0).fit_from(learner)


@pytest.mark.parametrize("params, message", [
    (dict(max_iter=0), r"max_iter=0 should be >= 1"),
    (dict(selection_samples=1), r"selection_samples=1 should be >= 2"),
    (dict(rate=0.0), r"rate=0.0 should be > 0"),
    (dict(reg_covar=-1e-9), r"reg_covar=-1e-09 should be >= 0"),
    (dict(tol=-1e-9), r"tol=-1e-09 should be >= 0"),
    (dict(band=-0.1), r"band=-0.1 should be >= 0"),
    (dict(smoothing_window=-1), r"smoothing_window=-1 should be >= 0"),
    (dict(reference=-1), r"reference=-1 should be >= 0"),
    (dict(candidate_components=(0,)), r"candidate_components\[...\]=0 should be >= 1"),
])
def test_gmr_parameter_limits(params, message, curve_demos):
    with pytest.raises(ValueError, match=message):
        GMRBaseline(**params).fit(curve_demos)


def test_gmr_parameters_at_their_limits_are_accepted():
    learner = _learner(_line_demos([6, 7]))
    est = GMRBaseline(n_components=1, reference=0, max_iter=1, selection_samples=2,
                      reg_covar=0.0, tol=0.0, smoothing_window=0)
    with pytest.warns(KeytrajWarning, match="did not converge in max_iter=1"):
        est.fit_from(learner)
    assert est.trajectory_.shape == (6, 1)


# ----------------------------------------------------------------------- DBABaseline
def test_dba_retimes_to_the_rounded_mean_duration():
    # (179 + 230 + 199) / 3 = 202.67 frames at 100 Hz: 2.0267 s, sampled at 100 Hz as
    # round(202.67) + 1 = 204 samples (truncation would give 203)
    demos = [curve(np.linspace(0, 1, n)) for n in (180, 231, 200)]
    est = DBABaseline(band=None).fit_from(_learner(demos))
    assert est.time_.size == 204 and est.time_[-1] == 2.03
    # the barycenter is stretched uniformly over [0, 2.0267 s]: first and last frames kept
    np.testing.assert_array_equal(est.trajectory_[0], est.barycenter_[0])
    R = est.barycenter_.shape[0]
    source = np.linspace(0.0, 608 / 300, R)
    for d in range(2):
        np.testing.assert_array_equal(est.trajectory_[:, d],
                                      np.interp(est.time_, source, est.barycenter_[:, d]))
    # at another output rate: round(2.0267 * 30) + 1 = 62 samples (61 + 1)
    slow = DBABaseline(band=None).fit_from(SimpleNamespace(**{**vars(_learner(demos)),
                                                            "rate_": 30.0}))
    assert slow.time_.size == 62 and slow.rate_ == 30.0


def test_dba_aligns_on_every_column_when_all_are_angles():
    demos = [curve(np.linspace(0, 1, n)) for n in (40, 50)]
    learner = _learner(demos)
    learner.columns_ = ("roll", "yaw")          # no position column: align on both
    angles = DBABaseline(band=None).fit_from(learner)
    learner.columns_ = ("a", "b")
    plain = DBABaseline(band=None).fit_from(learner)
    np.testing.assert_array_equal(angles.barycenter_, plain.barycenter_)
    assert angles.costs_ == plain.costs_


@pytest.mark.parametrize("params, message", [
    (dict(max_iter=-1), r"max_iter=-1 should be >= 0"),
    (dict(tol=-1e-9), r"tol=-1e-09 should be >= 0"),
    (dict(rate=0.0), r"rate=0.0 should be > 0"),
    (dict(learning_rate=0.0), r"learning_rate=0.0 should be > 0"),
    (dict(smoothing_window=-1), r"smoothing_window=-1 should be >= 0"),
    (dict(band=-0.1), r"band=-0.1 should be >= 0"),
])
def test_dba_parameter_limits(params, message, curve_demos):
    with pytest.raises(ValueError, match=message):
        DBABaseline(**params).fit(curve_demos)


def test_dba_zero_updates_is_the_medoid():
    demos = [curve(np.linspace(0, 1, n)) + off for n, off in ((40, 0.3), (50, 0.0),
                                                               (45, -0.2))]
    est = DBABaseline(band=None, max_iter=0).fit_from(_learner(demos))
    assert est.n_iter_ == 0 and len(est.costs_) == 1
    # standardised and back: equal to rounding
    np.testing.assert_allclose(est.barycenter_, demos[est.medoid_], rtol=0, atol=1e-15 * 8)


# ----------------------------------------------------------------------- Gen2, Gen3
def test_asfour_two_common_key_points_are_enough(toy_learner):
    toy_learner.state_null_mask_[:, 1:4] = True       # only j = 0 and j = 4 common
    est = AsfourBaseline().fit_from(toy_learner)
    assert est.common_indices_.tolist() == [0, 4]
    np.testing.assert_allclose(est.knot_times_, [0.0, 4.4])


def test_asfour_a_key_point_without_a_finite_time_is_not_common(toy_learner):
    toy_learner.state_key_times_[2, 3] = np.inf        # j = 3: a time, but not finite
    est = AsfourBaseline().fit_from(toy_learner)
    assert est.common_indices_.tolist() == [0, 1, 4]
    toy_learner.state_key_times_[2, 3] = 3.0
    toy_learner.state_key_points_[1, 1, 0] = np.nan    # j = 1: a pose, but not finite
    est = AsfourBaseline().fit_from(toy_learner)
    assert est.common_indices_.tolist() == [0, 3, 4]


def test_asfour_merges_key_points_at_one_mean_time_and_sorts_them(toy_learner):
    # j = 1 and j = 3 at the same mean time 2.0 (s): one knot, the mean of their poses;
    # j = 1's mean time after j = 3's would be sorted first
    toy_learner.state_key_times_[:, 1] = [1.0, 2.0, 3.0]
    toy_learner.state_key_times_[:, 3] = [2.0, 2.0, 2.0]
    est = AsfourBaseline().fit_from(toy_learner)
    np.testing.assert_allclose(est.knot_times_, [0.0, 2.0, 4.4])
    kps = toy_learner.state_key_points_
    np.testing.assert_allclose(est.knot_values_[1],
                               (kps[:, 1].mean(axis=0) + kps[:, 3].mean(axis=0)) / 2)
    toy_learner.state_key_times_[:, 1] = [3.0, 3.0, 3.3]   # mean 3.1 > j = 3's 2.0
    est = AsfourBaseline().fit_from(toy_learner)
    np.testing.assert_allclose(est.knot_times_, [0.0, 2.0, 3.1, 4.4])
    np.testing.assert_allclose(est.knot_values_[1], kps[:, 3].mean(axis=0))


def test_asfour_shapes_must_agree(toy_learner):
    toy_learner.state_key_times_ = toy_learner.state_key_times_[:, :4]
    with pytest.raises(ValueError, match=r"should agree, got shapes \(3, 5\), \(3, 4\) and "
                                         r"\(3, 5, 2\)"):
        AsfourBaseline().fit_from(toy_learner)
    # one demonstration's arrays, 1-D, agree with each other but are not (M, J)
    one = SimpleNamespace(**{**vars(toy_learner), "state_null_mask_": np.zeros(5, bool),
                             "state_key_times_": np.arange(5.0),
                             "state_key_points_": np.arange(5.0)})
    with pytest.raises(ValueError, match=r"should agree, got shapes \(5,\), \(5,\) and "
                                         r"\(5,\)"):
        AsfourBaseline().fit_from(one)


def test_calinon_prefers_the_learner_effective_smoothing(toy_learner):
    toy_learner.smoothing_p_ = 0.5
    assert CalinonBaseline().fit_from(toy_learner).smooth_ == 0.5
    del toy_learner.smoothing_p_, toy_learner.smooth
    assert CalinonBaseline().fit_from(toy_learner).smooth_ == 0.975
    assert CalinonBaseline(smooth=0.25).fit_from(toy_learner).smooth_ == 0.25
    with pytest.raises(ValueError, match=r"smooth=1.0000001 should be <= 1.0"):
        CalinonBaseline(smooth=1.0000001).fit_from(toy_learner)


def test_calinon_knot_at_frame_zero_is_kept(toy_learner):
    toy_learner.state_key_frames_[1] = [0, 12, -1, 37, 50]
    est = CalinonBaseline().fit_from(toy_learner)
    assert est.key_indices_.tolist() == [0, 1, 3, 4] and est.knot_times_[0] == 0.0


# ------------------------------------------------------------------------ the base
def test_get_params_summary_and_sources():
    est = DBABaseline(band=None, max_iter=3)
    assert est.get_params() == {"band": None, "max_iter": 3, "tol": 1e-3, "rate": None,
                                "learning_rate": 100.0, "smoothing_window": 10}
    assert list(GMRBaseline().get_params())[:2] == ["n_components", "reference"]
    assert CalinonBaseline(smooth=0.5).get_params() == {"smooth": 0.5, "learner_params": None}
    with pytest.raises(RuntimeError, match="DBABaseline is not fitted yet"):
        est.summary()
    demos = [curve(np.linspace(0, 1, n)) for n in (40, 50)]
    est.fit_from(_learner(demos))
    assert est.summary() == ("generalized trajectory (DBABaseline): 45 samples over 0.44 s, "
                             "columns x0, x1")
    assert est.sources_ == [None, None]
    est.fit_from(_learner(demos, sources_=["a.csv", "b.csv"]))
    assert est.sources_ == ["a.csv", "b.csv"]


# ------------------------------------------------------------------------- compare
def test_warp_path_bounds_at_the_limit():
    X = np.arange(4.0)[:, None]
    ok = [[0, 0], [1, 1], [1, 2], [1, 3]]
    np.testing.assert_array_equal(warp_onto_reference(X, ok, 2), [[0.0], [2.0]])
    with pytest.raises(ValueError, match=r"lie in \[0, 2\) x \[0, 4\), got u in \[0, 2\]"):
        warp_onto_reference(X, ok + [[2, 3]], 2)
    with pytest.raises(ValueError, match=r"got u in \[0, 1\] and v in \[0, 4\]"):
        warp_onto_reference(X, ok + [[1, 4]], 2)
    with pytest.raises(ValueError, match=r"got u in \[-1, 1\] and v in \[0, 3\]"):
        warp_onto_reference(X, [[-1, 0]] + ok, 2)
    with pytest.raises(ValueError, match=r"got u in \[0, 1\] and v in \[-1, 3\]"):
        warp_onto_reference(X, [[0, -1]] + ok, 2)


def test_negative_column_indices_down_to_minus_d():
    demos = [np.column_stack([np.linspace(0, 1, n), np.linspace(0, 2, n)]) for n in (5, 7)]
    assert compare({}, demos, columns=[-2]).columns == [0]
    assert compare({}, demos, columns=[1]).columns == [1]
    with pytest.raises(ValueError, match=r"columns\[...\]=-3 should be >= -2"):
        compare({}, demos, columns=[-3])
    with pytest.raises(ValueError, match=r"columns\[...\]=2 should be <= 1"):
        compare({}, demos, columns=[2])


def test_the_common_length_is_rounded_not_truncated():
    # mean length 81.5: round gives 82 (int() would give 81)
    demos = [np.linspace(0, 1, n)[:, None] for n in (80, 83)]
    assert compare({}, demos).lengths == [82]


def test_default_references_tie_goes_to_the_lower_rank():
    rng = np.random.default_rng(2)
    demos = [np.linspace(0, 1, 30)[:, None] * (1 + m) + rng.normal(size=(30, 1)) * 0.01
             for m in range(4)]
    # M = 4, n = 1: the target rank 1.5 is as far from rank 1 as from rank 2: rank 1
    sums = [sum(np.abs(a - b).sum() for b in demos) for a in demos]
    order = np.argsort(sums, kind="stable")
    assert default_references(demos, n=1) == [int(order[1])]
    # M = n + 1 picks n distinct; M = n returns all
    assert len(default_references(demos, n=3)) == 3
    assert default_references(demos, n=4) == [0, 1, 2, 3]


def test_references_are_deduplicated_and_bounded():
    demos = [np.linspace(0, 1, n)[:, None] for n in (10, 12, 14)]
    res = compare({}, demos, scaling="dtw", references=[2, 2, 0])
    assert res.references == [2, 0] and res.lengths == [14, 10]
    assert compare({}, demos, scaling="dtw", references=2).references == [2]
    with pytest.raises(ValueError, match="references should hold at least one"):
        compare({}, demos, scaling="dtw", references=[])


def test_number_format_switches_at_ten_million():
    def row(v):
        return ComparisonResult(names=["g", "X1"], matrix=np.array([[0.0, v], [v, 0.0]]),
                                cumulative=np.array([v, 0.0]), scaling="linear",
                                n_generalized=1)

    assert "9999999.9" in format_summary([row(9999999.94)])
    assert "1.000e+07" in format_summary([row(1e7)])
    assert "-1.000e+07" in row(-1e7).format_table()


def test_best_is_among_the_generalized_only_and_separators():
    res = ComparisonResult(names=["g", "h", "X1", "X2"], matrix=np.zeros((4, 4)),
                           cumulative=np.array([3.0, 2.0, 0.5, 1.0]), scaling="linear",
                           n_generalized=2)
    assert res.best() == "h"                     # not X1, whose sum is smaller
    lines = res.format_table().splitlines()
    assert lines[4].startswith("-") and len(lines) == 2 + 4 + 1
    none = ComparisonResult(names=["X1", "X2"], matrix=np.zeros((2, 2)),
                            cumulative=np.zeros(2), scaling="linear", n_generalized=0)
    assert none.best() is None
    assert not any(line.startswith("-") for line in none.format_table().splitlines())
    text = format_summary([none])
    assert "best generalized" not in text and not any(
        line.startswith("-") for line in text.splitlines())


def test_the_documented_defaults():
    assert GMRBaseline().get_params() == {
        "n_components": None, "reference": "median", "band": 0.1, "init": "time",
        "reg_covar": 1e-6, "max_iter": 200, "tol": 1e-3,
        "candidate_components": (5, 10, 20, 30, 40), "selection_samples": 3000,
        "rate": None, "smoothing_window": 10, "random_state": 0}
    assert DBABaseline().get_params() == {"band": 0.1, "max_iter": 10, "tol": 1e-3,
                                          "rate": None, "learning_rate": 100.0,
                                          "smoothing_window": 10}
    assert CalinonBaseline().get_params() == {"smooth": None, "learner_params": None}
    assert AsfourBaseline().get_params() == {"learner_params": None}
    # keyword-only, as scikit-learn's estimators
    for cls in (GMRBaseline, DBABaseline, CalinonBaseline, AsfourBaseline):
        with pytest.raises(TypeError, match="positional argument"):
            cls(0.5)


def test_dba_of_one_frame_demonstrations_is_one_sample():
    # zero duration: one output sample, the one-frame barycenter itself; under eq. (4)'s
    # city-block cost the mean of two points ties with either (kept: the medoid, X_1)
    demos = [np.array([[1.0, 2.0]]), np.array([[3.0, 6.0]])]
    est = DBABaseline().fit_from(_learner(demos))
    np.testing.assert_array_equal(est.time_, [0.0])
    assert est.medoid_ == 0 and est.costs_[1] == est.costs_[0]
    np.testing.assert_allclose(est.trajectory_, [[1.0, 2.0]], rtol=1e-15)


def test_every_demonstration_has_the_first_one_s_columns():
    demos = [np.zeros((5, 3)), np.zeros((6, 3)), np.zeros((5, 2))]
    with pytest.raises(ValueError, match=r"demonstrations\[2\] has 2 columns, expected D=3"):
        compare({}, demos)


def test_separators_span_the_header():
    res = ComparisonResult(names=["generalized", "X1", "X2"], matrix=np.zeros((3, 3)),
                           cumulative=np.array([1.0, 2.0, 3.0]), scaling="linear",
                           n_generalized=1, lengths=[10], columns=["x"])
    for text, header in ((res.format_table(), 1), (format_summary([res, res]), 1)):
        lines = text.splitlines()
        rule = next(line for line in lines if line.startswith("-"))
        assert rule == "-" * len(lines[header]) and len(lines[header]) != len(lines[0])


def test_plain_arrays_without_times_are_taken_at_100_hz():
    demos = [curve(np.linspace(0, 1, n)) for n in (40, 50)]
    dba = DBABaseline(band=None, learning_rate=None).fit(demos)
    assert dba.rate_ == 100.0 and dba.dt_ == 0.01
    gmm = GMRBaseline(n_components=2, smoothing_window=0).fit(demos)
    assert gmm.dt_ == 0.01
    # with a rate, the arrays are taken at that rate
    assert DBABaseline(band=None, rate=50.0, learning_rate=None).fit(demos).dt_ == 0.02
