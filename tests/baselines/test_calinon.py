"""Tests of Gen2, Calinon and Billard [11]: a csaps oracle, and on a real fitted learner."""
from __future__ import annotations

import copy

import csaps
import numpy as np
import pytest
from conftest import assert_reference_is_most_likely

from keytraj.baselines import CalinonBaseline
from keytraj.baselines.compare import compare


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
