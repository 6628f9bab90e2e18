"""The extended-range kernels of keytraj.hmm._extended against the references and
hand-worked cases far below the double range."""
from __future__ import annotations

import numpy as np
import pytest

from keytraj.hmm import (
    band_to_dense,
    dense_to_band,
    forward_log_likelihood,
)
from keytraj.hmm._extended import (
    _LOG_S,
    _accumulate_one_ext,
    _forward_ext,
    _split,
)
from keytraj.hmm._reference import (
    _reference_accumulate,
    _reference_forward_log,
)

from .cases import SEEDS, random_bakis, sample


@pytest.mark.parametrize("seed", SEEDS)
def test_extended_range_kernels_match_references(seed):
    rng = np.random.default_rng(seed)
    n, q = 6, 5
    pi, A, B = random_bakis(n, q, rng, first_state_start=seed % 2 == 0)
    B[rng.integers(0, n), rng.integers(0, q)] = 0.0          # some zero emissions
    B /= B.sum(axis=1, keepdims=True)
    seq = sample(pi, A, B, 50, rng)
    band = dense_to_band(A)
    am, ak, log_c = _forward_ext(pi, band, B, seq)
    r_log_alpha, r_ll = _reference_forward_log(pi, A, B, seq)
    # the pairs (am, ak) are the filtered probabilities alpha_t / P(o_1..o_t)
    np.testing.assert_array_equal(am > 0, np.isfinite(r_log_alpha))
    fin = np.isfinite(r_log_alpha)
    assert np.all((am[fin] >= 2.0 ** -256) & (am[fin] < 1.0)) and np.all(ak >= -1)
    r_filtered = r_log_alpha - np.cumsum(log_c)[:, None]
    np.testing.assert_allclose(np.log(am[fin]) + ak[fin] * _LOG_S, r_filtered[fin], rtol=0,
                               atol=1e-11)
    assert np.sum(log_c) == pytest.approx(r_ll, rel=1e-12)
    counts = np.zeros(n), np.zeros((n, 3)), np.zeros((n, q))
    ll2 = _accumulate_one_ext(pi, band, B, seq, *counts)
    r_s, r_t, r_e, _ = _reference_accumulate(pi, A, B, seq)
    assert ll2 == pytest.approx(r_ll, rel=1e-12)
    np.testing.assert_allclose(counts[0], r_s, rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(band_to_dense(counts[1]), r_t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(counts[2], r_e, rtol=1e-9, atol=1e-12)
    # impossible sequence: -inf, nothing added
    z = np.zeros(n), np.zeros((n, 3)), np.zeros((n, q))
    assert _accumulate_one_ext(np.zeros(n), band, B, seq, *z) == -np.inf
    assert all(not c.any() for c in z)


def test_split_is_an_exact_power_of_two_rescaling():
    x = np.array([0.0, 5e-324, 1e-310, 1e-300, 2.0 ** -256, 1e-77, 0.3, 1.0, 7.5, 1e300])
    m, k = _split(x)
    assert m[0] == 0.0 and k[0] == 0
    assert np.all((m[1:] >= 2.0 ** -256) & (m[1:] < 1.0))
    # m * 2**(-256 k) == x exactly (ldexp back; Python ints keep the huge exponents)
    np.testing.assert_array_equal(np.ldexp(m, (-256 * k).astype(np.int32)), x)


def test_extended_range_keeps_states_far_below_the_double_range():
    """A state left 1e-3000 behind the filter, which later carries the likelihood.

    Hand-worked: state 0 emits symbol 0 with probability 1e-200 and symbol 1 with
    1 - 1e-200; state 1 the reverse.  From state 0 the chain moves to state 1 with
    probability 1/2 per frame and then stays.  After 15 frames of symbol 0 the
    filter sits in state 1 and state 0 is 2**-15 * 1e-3000 of it, then 20 frames of
    symbol 1 are only possible (up to 1e-200 per frame) from state 0.  The exact
    likelihood is that of the path that stays in state 0 all along,
    ``34 log(1/2) + 15 log(1e-200) + 20 log(1 - 1e-200)``: every other path
    has at least one more factor 1e-200.
    """
    pi = np.array([1.0, 0.0])
    A = np.array([[0.5, 0.5], [0.0, 1.0]])
    B = np.array([[1e-200, 1.0 - 1e-200], [1.0 - 1e-200, 1e-200]])
    seq = np.array([0] * 15 + [1] * 20, dtype=np.int64)
    ll_exact = 34 * np.log(0.5) + 15 * np.log(1e-200) + 20 * np.log1p(-1e-200)
    am, ak, log_c = _forward_ext(pi, dense_to_band(A), B, seq)
    # after the 15 zeros, state 0 is 0.5**13 * 1e-2800 of state 1 (which holds the
    # mass from the first switch on), 36 levels of 2**-256 down
    assert ak[14, 0] == 36
    assert np.log(am[14, 0]) + ak[14, 0] * _LOG_S == pytest.approx(
        13 * np.log(0.5) + 14 * np.log(1e-200), rel=1e-12)
    assert np.sum(log_c) == pytest.approx(ll_exact, rel=1e-13)
    counts = np.zeros(2), np.zeros((2, 3)), np.zeros((2, 2))
    assert _accumulate_one_ext(pi, dense_to_band(A), B, seq, *counts) == \
        pytest.approx(ll_exact, rel=1e-13)
    # the posterior is state 0 at every frame: 34 self-transitions, all symbols in state 0
    np.testing.assert_allclose(counts[0], [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(counts[1][0], [34.0, 0.0, 0.0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(counts[2], [[15.0, 20.0], [0.0, 0.0]], rtol=1e-12, atol=1e-12)
    assert forward_log_likelihood(pi, A, B, seq) == pytest.approx(ll_exact, rel=1e-13)
