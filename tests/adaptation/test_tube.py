"""The variability tube against GMR's conditional covariance, where both must agree."""
import warnings

import numpy as np
import pytest


@pytest.fixture(scope="module")
def offset_lines():
    """Six demonstrations of one straight stroke, each shifted by its own constant offset
    perpendicular to the stroke, all with the same (minimum-jerk) timing.

    At every time t the six samples are ``c(t) + o_m``: across the stroke, their
    spread is the offsets' covariance whatever t, and it is independent of t. A
    one-component GMM of (t, x) conditioned on t (GMR) gives exactly that covariance
    across the stroke; keytraj's tube is the covariance of its key-point clusters,
    which here are the six samples at one time.
    """
    rng = np.random.default_rng(11)
    t = np.arange(0.0, 4.0 + 1e-9, 0.01)
    tau = t / t[-1]
    s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    direction = np.array([1.0, 0.0, 0.0])
    c = np.array([100.0, 50.0, 20.0]) + 300.0 * s[:, None] * direction
    offsets = rng.normal(0.0, 1.0, (6, 2)) @ np.array([[6.0, 0.0], [2.0, 3.0]])
    demos = [c + np.r_[0.0, o] for o in offsets]       # offsets in y and z only
    return t, demos, offsets


def test_tube_matches_gmr_conditional_covariance_across_the_stroke(offset_lines):
    from gmr import GMM

    from keytraj import KeytrajWarning, TrajectoryLearner

    t, demos, offsets = offset_lines
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        model = TrajectoryLearner().fit(demos, times=[t] * len(demos), columns=("x", "y", "z"))
    M = len(demos)
    X = np.column_stack([np.tile(t, M), np.concatenate(demos)])
    gmm = GMM(n_components=1, random_state=0).from_samples(X)
    across = [1, 2]                                       # y, z
    inner = (model.time_ > 0.2 * model.time_[-1]) & (model.time_ < 0.8 * model.time_[-1])
    for ti in model.time_[inner][::25]:
        ref = gmm.condition([0], np.array([ti * t[-1] / model.time_[-1]])).to_mvn().covariance
        # keytraj's clusters use the sample covariance (ddof = 1), GMR the ML one
        got = model.covariance_[np.searchsorted(model.time_, ti)][np.ix_(across, across)]
        np.testing.assert_allclose(got * (M - 1) / M, ref[np.ix_(across, across)],
                                   rtol=1e-6, atol=1e-9 * np.abs(ref).max())
    np.testing.assert_allclose(model.std_, np.sqrt(np.einsum("nii->ni", model.covariance_)))
    # and both are the offsets' covariance
    np.testing.assert_allclose(model.covariance_[len(model.time_) // 2][np.ix_(across, across)],
                               np.cov(offsets.T, ddof=1), rtol=1e-6)
