"""The timing of the frame model: fused timings, the law of time against length."""
import numpy as np
import pytest

from keytraj.adaptation.model import fused_progress, precision_weights, speed_exponent


def _stretches(beta, rng, M=6, K=40):
    """Members along a line whose stretch lengths vary per demonstration, and frames
    timed by ``duration = a_m (length)^beta`` (a_m: each subject's own pace)."""
    base = rng.uniform(5.0, 20.0, K - 1)
    scale = np.exp(rng.normal(0.0, 0.3, (M, K - 1)))         # the scene changed the lengths
    length = base * scale
    pace = np.exp(rng.normal(0.0, 0.3, (M, 1)))               # a subject faster everywhere
    duration = pace * (length / 10.0) ** beta * 0.5
    X = np.zeros((1, M, K, 3))
    X[0, :, 1:, 0] = np.cumsum(length, axis=1)
    frames = np.zeros((1, M, K))
    frames[0, :, 1:] = np.cumsum(duration, axis=1) * 100.0    # dt = 0.01 s
    return X, frames


@pytest.mark.parametrize("beta", [0.0, 0.4, 1.0])
def test_speed_exponent_recovers_the_law_despite_each_subjects_pace(beta):
    X, frames = _stretches(beta, np.random.default_rng(3))
    rel = np.ones((X.shape[2], 1))
    assert speed_exponent(X, frames, rel, 0.01, noise=0.1) == pytest.approx(beta, abs=1e-9)


def test_speed_exponent_ignores_stretches_below_the_noise():
    X, frames = _stretches(1.0, np.random.default_rng(4))
    rel = np.ones((X.shape[2], 1))
    assert speed_exponent(X, frames, rel, 0.01, noise=1e6) == 0.0


def test_fused_progress_keeps_each_frames_timing_where_it_owns_the_task():
    L = 101
    u = np.arange(L, dtype=float)
    a = (u / (L - 1)) ** 2                       # frame 0's timing
    b = u / (L - 1)                              # frame 1's timing
    rel = np.zeros((L, 2))
    rel[:50, 0] = 1.0
    rel[50:, 1] = 1.0
    tau = fused_progress(np.stack([a, b]), u, rel)
    assert tau[0] == 0.0 and tau[-1] == 1.0 and np.all(np.diff(tau) >= 0)
    # the increments are frame 0's in the first half and frame 1's in the second
    inc = np.diff(tau) * ((a[49] - a[0]) + (b[-1] - b[50]) + 0.5 * (a[50] - a[49]
                                                                   + b[50] - b[49]))
    np.testing.assert_allclose(inc[:49], np.diff(a)[:49], rtol=1e-12)
    np.testing.assert_allclose(inc[50:], np.diff(b)[50:], rtol=1e-12)


def test_precision_weights_are_inverse_variance_capped_at_the_floor():
    cov = np.stack([np.eye(3) * v for v in (0.5, 1.0, 4.0, 100.0)])
    np.testing.assert_allclose(precision_weights(cov, 1.0, 2.0), [2.0, 2.0, 0.5, 0.02])
