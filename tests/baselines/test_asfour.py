"""Tests of Gen3, Asfour et al. [21]: by hand on a built learner, and on a real fitted one."""
from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from keytraj.baselines import AsfourBaseline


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
