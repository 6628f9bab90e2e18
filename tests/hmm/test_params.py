"""keytraj.hmm._params: the paper's initialisation (Section III-A) and the validation
of lambda and of the sequences."""
from __future__ import annotations

import numpy as np
import pytest

from keytraj.hmm import (
    BakisHMM,
    bakis_init_from_durations,
    dense_to_band,
    forward_log_likelihood,
    viterbi,
)

from .cases import three_state_lambda


def test_bakis_init_from_durations_hand_example():
    durations = [4, 1, 3, 5]
    counts = np.array([[3, 1, 0], [1, 0, 0], [0, 2, 1], [1, 1, 3]], dtype=float)
    c = 0.5
    pi, A, B = bakis_init_from_durations(durations, counts, emission_pseudocount=c)
    np.testing.assert_array_equal(pi, [1, 0, 0, 0])
    expected_A = np.array([
        # tau = 4: (1 - 1/4, 1/4, 1/16) / Z, Z = 1 + 1/16
        [0.75 / 1.0625, 0.25 / 1.0625, 0.0625 / 1.0625, 0],
        # tau = 1 guarded to 2: (1/2, 1/2, 1/8) / (1 + 1/8)
        [0, 0.5 / 1.125, 0.5 / 1.125, 0.125 / 1.125],
        # tau = 3, second-to-last row: (2/3, 1/3), already summing to 1
        [0, 0, 2 / 3, 1 / 3],
        # last state absorbing
        [0, 0, 0, 1],
    ])
    np.testing.assert_allclose(A, expected_A, rtol=1e-14)
    # b_i(k) = (n_ik + c) / (tau_i + Q c), Q = 3
    expected_B = np.array([[3.5, 1.5, 0.5], [1.5, 0.5, 0.5], [0.5, 2.5, 1.5],
                           [1.5, 1.5, 3.5]]) / np.array([[5.5], [2.5], [4.5], [6.5]])
    np.testing.assert_allclose(B, expected_B, rtol=1e-14)


def test_bakis_init_small_cases():
    _, A, B = bakis_init_from_durations([7], [[2, 5]], emission_pseudocount=0.0)
    np.testing.assert_array_equal(A, [[1.0]])
    np.testing.assert_allclose(B, [[2 / 7, 5 / 7]])
    _, A, B = bakis_init_from_durations([2, 2], [[1, 1], [0, 2]], emission_pseudocount=0.0)
    np.testing.assert_allclose(A, [[0.5, 0.5], [0.0, 1.0]])
    np.testing.assert_allclose(B, [[0.5, 0.5], [0.0, 1.0]])


def test_bad_transmat_outside_band():
    pi, A, B = three_state_lambda()
    A = A.copy()
    A[2, 0], A[2, 2] = 0.25, 0.75
    with pytest.raises(ValueError, match=r"transmat\[2, 0\]=0.25 is outside the Bakis band"):
        forward_log_likelihood(pi, A, B, [0, 1])
    A = np.full((4, 4), 0.25)
    with pytest.raises(ValueError, match=r"transmat\[0, 3\]=0.25 is outside the Bakis band"):
        dense_to_band(A)


@pytest.mark.parametrize("change, exc, pattern", [
    (lambda p, a, b: (p, a, b[:2]), ValueError, (r"startprob should have shape \(2,\), got "
                                                 r"shape \(3,\)")),
    (lambda p, a, b: (p, a[:2], b), ValueError, r"transmat should have shape \(3, 3\)"),
    (lambda p, a, b: (p, a * 1.1, b), ValueError, (r"each row of transmat should sum to 1, "
                                                   r"got row 0 summing to")),
    (lambda p, a, b: (p * 0.5, a, b), ValueError, r"startprob should sum to 1, got sum 0.5"),
    (lambda p, a, b: (p, a, -b), ValueError, (r"emissionprob should be nonnegative, got "
                                              r"emissionprob\[0, 0\]")),
    (lambda p, a, b: (p, a, b * np.nan), ValueError, r"emissionprob should not contain NaN"),
])
def test_bad_parameters(change, exc, pattern):
    pi, A, B = change(*three_state_lambda())
    with pytest.raises(exc, match=pattern):
        viterbi(pi, A, B, [0, 1, 2])


def test_bad_sequences():
    pi, A, B = three_state_lambda()
    model = BakisHMM(3, 4)
    with pytest.raises(ValueError, match=r"sequences\[1\]\[3\]=7 should be in \[0, 4\) "
                                         r"\(n_symbols=4\)"):
        model.fit([[0, 1], [0, 1, 2, 7]])
    with pytest.raises(ValueError, match=r"sequences\[0\]\[0\]=-1 should be in \[0, 4\)"):
        model.fit([[-1]])
    with pytest.raises(TypeError, match=r"sequences\[0\] should contain integer symbols, got "
                                        r"dtype float64"):
        model.fit([np.array([0.0, 1.0])])
    with pytest.raises(TypeError, match=r"got a single 1-D array of shape \(3,\); wrap it"):
        model.fit(np.array([0, 1, 2]))
    with pytest.raises(ValueError, match=r"sequences\[0\] should contain at least 1 symbol"):
        model.fit([[]])
    with pytest.raises(ValueError, match=r"sequences should contain at least 1 sequence"):
        model.fit([])
    with pytest.raises(ValueError, match=r"sequence should be a 1-D array of symbols, got "
                                         r"shape \(2, 2\)"):
        forward_log_likelihood(pi, A, B, [[0, 1], [1, 0]])


def test_bad_init_arguments():
    with pytest.raises(ValueError, match=r"durations\[1\]=0 should be >= 1"):
        bakis_init_from_durations([3, 0], np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"symbol_counts should have shape \(N_s, Q\) = "
                                         r"\(2, Q\) to match durations, got shape \(3, 2\)"):
        bakis_init_from_durations([3, 3], np.ones((3, 2)))
    with pytest.raises(ValueError, match=r"symbol_counts should be nonnegative, got "
                                         r"symbol_counts\[1, 0\]=-1.0"):
        bakis_init_from_durations([3, 3], [[1, 1], [-1, 1]])
    with pytest.raises(ValueError, match=r"symbol_counts\[0\] is all zero and "
                                         r"emission_pseudocount=0"):
        bakis_init_from_durations([3, 3], [[0, 0], [1, 1]], emission_pseudocount=0.0)
    with pytest.raises(ValueError, match=r"emission_pseudocount=-0.1 should be >= 0.0"):
        bakis_init_from_durations([3], [[1, 1]], emission_pseudocount=-0.1)
    with pytest.raises(TypeError, match=r"durations should be integers"):
        bakis_init_from_durations([2.5, 3], np.ones((2, 2)))
