"""The scaled band kernels of keytraj.hmm._scaled against hand-worked examples,
brute-force enumeration and the dense log-space references."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from keytraj.hmm import (
    band_to_dense,
    dense_to_band,
    forward_log_likelihood,
    viterbi,
)
from keytraj.hmm._drivers import (
    _accumulate_many,
    _forward_many,
)
from keytraj.hmm._reference import (
    _reference_accumulate,
    _reference_backward_log,
    _reference_forward_log,
    _reference_viterbi,
)
from keytraj.hmm._scaled import (
    _FLUSH,
    _LOSS_TOL,
    _TINY,
    _accumulate_one,
    _backward_scaled,
    _forward_scaled,
    _scaled_loss_bound,
)

from .cases import SEEDS, hmmlearn_model, lost_mass_case, offsets_of, random_bakis, sample

pytest.importorskip("hmmlearn.hmm")


def test_hand_worked_three_states():
    pi = np.array([1.0, 0.0, 0.0])
    A = np.array([[0.5, 0.3, 0.2],
                  [0.0, 0.6, 0.4],
                  [0.0, 0.0, 1.0]])
    B = np.array([[0.9, 0.1],
                  [0.2, 0.8],
                  [0.5, 0.5]])
    O = [0, 1, 1]  # noqa: E741 (the paper's observation sequence)
    # alpha_1(i) = pi_i b_i(o_1)
    a1 = [0.9, 0.0, 0.0]
    # alpha_2(j) = sum_i alpha_1(i) a_ij b_j(o_2), o_2 = 1
    a2 = [a1[0] * 0.5 * 0.1, a1[0] * 0.3 * 0.8, a1[0] * 0.2 * 0.5]
    # alpha_3(j), o_3 = 1
    a3 = [a2[0] * 0.5 * 0.1,
          (a2[0] * 0.3 + a2[1] * 0.6) * 0.8,
          (a2[0] * 0.2 + a2[1] * 0.4 + a2[2] * 1.0) * 0.5]
    p = sum(a3)
    assert p == pytest.approx(0.20943)
    assert forward_log_likelihood(pi, A, B, O) == pytest.approx(np.log(p), rel=1e-12)

    alpha, scale = _forward_scaled(pi, dense_to_band(A), B, np.array(O, dtype=np.int64))
    np.testing.assert_allclose(np.cumprod(scale), [sum(a1), sum(a2), sum(a3)])
    np.testing.assert_allclose(alpha[2], np.array(a3) / p)

    # Viterbi: delta_3 = [0.00225, max(.045*.3, .216*.6)*.8, max(.045*.2, .216*.4, .09)*.5]
    path, logp = viterbi(pi, A, B, O)
    np.testing.assert_array_equal(path, [0, 1, 1])
    assert logp == pytest.approx(np.log(0.9 * 0.3 * 0.8 * 0.6 * 0.8), rel=1e-12)
    assert np.exp(logp) == pytest.approx(0.10368)


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_kernels_against_brute_force_enumeration(seed):
    rng = np.random.default_rng(seed)
    n, q, t_len = 3, 3, 5
    pi, A, B = random_bakis(n, q, rng)
    seq = sample(pi, A, B, t_len, rng)
    joint = {}
    for path in itertools.product(range(n), repeat=t_len):
        p = pi[path[0]] * B[path[0], seq[0]]
        for t in range(1, t_len):
            p *= A[path[t - 1], path[t]] * B[path[t], seq[t]]
        joint[path] = p
    total = sum(joint.values())
    best = max(joint, key=joint.get)
    assert forward_log_likelihood(pi, A, B, seq) == pytest.approx(np.log(total), rel=1e-12)
    vpath, vlogp = viterbi(pi, A, B, seq)
    np.testing.assert_array_equal(vpath, best)
    assert vlogp == pytest.approx(np.log(joint[best]), rel=1e-12)

    # expected counts by enumeration
    start = np.zeros(n)
    trans = np.zeros((n, n))
    emis = np.zeros((n, q))
    for path, p in joint.items():
        w = p / total
        start[path[0]] += w
        for t in range(t_len - 1):
            trans[path[t], path[t + 1]] += w
        for t in range(t_len):
            emis[path[t], seq[t]] += w
    s_c, b_c, e_c, ll, used_ext = _accumulate_many(pi, dense_to_band(A), B, seq,
                                                   np.array([0, t_len], dtype=np.int64))
    assert not used_ext[0]
    np.testing.assert_allclose(s_c[0], start, atol=1e-14)
    np.testing.assert_allclose(band_to_dense(b_c[0]), trans, atol=1e-14)
    np.testing.assert_allclose(e_c[0], emis, atol=1e-14)
    assert ll[0] == pytest.approx(np.log(total), rel=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_scaled_kernels_match_log_space_references(seed):
    rng = np.random.default_rng(seed)
    pi, A, B = random_bakis(7, 5, rng)
    seq = sample(pi, A, B, 60, rng)
    band = dense_to_band(A)
    alpha, scale = _forward_scaled(pi, band, B, seq)
    beta = _backward_scaled(band, B, seq, scale)
    log_alpha, ll = _reference_forward_log(pi, A, B, seq)
    log_beta = _reference_backward_log(A, B, seq)
    log_c = np.log(scale)
    assert log_c.sum() == pytest.approx(ll, rel=1e-12)
    # alpha_hat_t = alpha_t / prod_{u<=t} c_u ;  beta_hat_t = beta_t / prod_{u>t} c_u
    np.testing.assert_allclose(alpha, np.exp(log_alpha - np.cumsum(log_c)[:, None]),
                               rtol=1e-9, atol=1e-300)
    suffix = np.concatenate([np.cumsum(log_c[::-1])[::-1][1:], [0.0]])
    np.testing.assert_allclose(beta, np.exp(log_beta - suffix[:, None]), rtol=1e-9)

    s_c, b_c, e_c, lls, used_ext = _accumulate_many(pi, band, B, seq,
                                                    np.array([0, len(seq)], dtype=np.int64))
    assert not used_ext[0]
    r_s, r_t, r_e, r_ll = _reference_accumulate(pi, A, B, seq)
    np.testing.assert_allclose(s_c[0], r_s, rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(band_to_dense(b_c[0]), r_t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(e_c[0], r_e, rtol=1e-9, atol=1e-12)
    assert lls[0] == pytest.approx(r_ll, rel=1e-12)

    path, logp = viterbi(pi, A, B, seq)
    r_path, r_logp = _reference_viterbi(pi, A, B, seq)
    np.testing.assert_array_equal(path, r_path)
    assert logp == pytest.approx(r_logp, rel=1e-12)


def test_long_sequence_does_not_underflow():
    rng = np.random.default_rng(5)
    n, q = 10, 16
    pi, A, B = random_bakis(n, q, rng, first_state_start=True)
    A = band_to_dense(np.where(dense_to_band(A) > 0, [0.999, 0.0008, 0.0002], 0.0))
    A /= A.sum(axis=1, keepdims=True)
    seq = sample(pi, A, B, 8000, rng)
    ll = forward_log_likelihood(pi, A, B, seq)
    _, ref = _reference_forward_log(pi, A, B, seq)
    assert np.isfinite(ll)
    assert ll < -5000          # a plain product of probabilities would be exactly 0.0
    assert ll == pytest.approx(ref, rel=1e-11)
    assert ll == pytest.approx(hmmlearn_model(pi, A, B).score(seq[:, None]), rel=1e-11)
    path, logp = viterbi(pi, A, B, seq)
    assert np.isfinite(logp) and logp <= ll
    assert np.all(np.diff(path) >= 0) and np.all(np.diff(path) <= 2)


def test_scaled_forward_loses_the_mass_and_is_flagged():
    pi, A, B, seq = lost_mass_case()
    band = dense_to_band(A)
    alpha, scale = _forward_scaled(pi, band, B, seq)
    _, ref = _reference_forward_log(pi, A, B, seq)
    # the filter drops state 0 (marked -1: reachable, computed 0 behind a flush) ...
    assert 0 < alpha[47, 0] < _FLUSH and np.all(alpha[60:, 0] == -1.0)
    # ... and the plain scaled likelihood is off by ~150 nats
    assert np.log(scale).sum() < ref - 100
    assert not _scaled_loss_bound(band, B, seq, alpha, scale) <= _LOSS_TOL
    # the public forward redoes it in extended range and is exact
    ll, used_ext = _forward_many(pi, band, B, seq, offsets_of([seq]))
    assert used_ext[0]
    assert ll[0] == pytest.approx(ref, rel=1e-12)
    assert forward_log_likelihood(pi, A, B, seq) == pytest.approx(ref, rel=1e-12)
    hl = hmmlearn_model(pi, A, B, implementation="log").score(seq[:, None])
    assert forward_log_likelihood(pi, A, B, seq) == pytest.approx(hl, rel=1e-10)
    assert ref == pytest.approx(150 * np.log(0.9 * 5e-7) + 100 * np.log(0.45), rel=1e-3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_flag_stays_off_on_ordinary_long_data(seed):
    """Data drawn from the model: the front of the filter is flushed (harmless) yet
    no sequence needs the log path, and the scaled result equals the log reference."""
    rng = np.random.default_rng(seed)
    n, q = 25, 32
    pi, A, B = random_bakis(n, q, rng, first_state_start=True)
    A = band_to_dense(np.where(dense_to_band(A) > 0, [0.98, 0.015, 0.005], 0.0))
    A /= A.sum(axis=1, keepdims=True)
    seqs = [sample(pi, A, B, 2500, rng) for _ in range(2)]
    band = dense_to_band(A)
    alpha, _ = _forward_scaled(pi, band, B, seqs[0])
    assert np.any((alpha > 0) & (alpha < _FLUSH)) and np.any(alpha == -1.0)
    ll, used_ext = _forward_many(pi, band, B, np.concatenate(seqs), offsets_of(seqs))
    assert not used_ext.any()
    *_, ll_e, used_e = _accumulate_many(pi, band, B, np.concatenate(seqs), offsets_of(seqs))
    assert not used_e.any()
    ref = [_reference_forward_log(pi, A, B, s)[1] for s in seqs]
    np.testing.assert_allclose(ll, ref, rtol=1e-11)
    np.testing.assert_allclose(ll_e, ref, rtol=1e-11)


# --------------------------------------------------------------------------------------
# The precision bound, value against its definition
# --------------------------------------------------------------------------------------

def loss_bound_by_definition(A, B, seq, alpha, scale):
    """``E`` of ``_scaled_loss_bound`` from its docstring, in dense NumPy.

    ``beta_{T-1} = 1`` on the cells with ``alpha != 0``; ``beta_t = A (b(o_{t+1})
    beta_{t+1}) / c_{t+1}``, 0 where ``alpha == 0`` and flushed below ``_FLUSH``;
    ``E = sum_t sum_{j: alpha_tj > 0} (d_tj + u_t) beta_t(j)`` with ``d_tj`` the
    flushed value (``0 < alpha < _FLUSH``) and ``u_t = 4 _TINY (1 + 1/c_t)``,
    summed from the last frame back and returned as soon as it exceeds
    ``_LOSS_TOL`` (the kernel stops there).
    """
    t_len = len(seq)
    beta = np.where(alpha[-1] != 0.0, 1.0, 0.0)
    total = 0.0
    for t in range(t_len - 1, -1, -1):
        if t < t_len - 1:
            with np.errstate(over="ignore", invalid="ignore"):   # inf: the kernel's too
                beta = A @ (B[:, seq[t + 1]] * beta) / scale[t + 1]
            beta = np.where((alpha[t] == 0.0) | (beta < _FLUSH), 0.0, beta)
        pos = alpha[t] > 0.0
        flushed = np.where(alpha[t] < _FLUSH, alpha[t], 0.0)
        total += float(np.sum(((flushed + 4.0 * _TINY * (1.0 + 1.0 / scale[t])) * beta)[pos]))
        if t < t_len - 1 and not total <= _LOSS_TOL:
            return total
    return total


def bound_cases():
    """(name, startprob, transmat, emissionprob, seq): flushes that matter a little,
    too much and infinitely, tiny scale factors, and ordinary data."""
    pi, A, B, seq = lost_mass_case()
    # 48 frames of symbol 0 leave state 0 flushed behind the filter; every frame of
    # symbol 1 after them multiplies its weight by ~5e9: E ~ 1.4e-13 after 28 of them,
    # 6e-4 after 29, and beta overflows after the 100 of the whole case
    cases = [("flushed at the last frame", pi, A, B, seq[:48]),
             ("flushed, below the tolerance", pi, A, B, np.r_[seq[:48], seq[-28:]]),
             ("flushed, above the tolerance", pi, A, B, np.r_[seq[:48], seq[-29:]]),
             ("flushed, beta overflows", pi, A, B, seq)]
    # symbol 0 is unlikely, symbol 2 even more: the underflow terms u_t = 4 _TINY
    # (1 + 1/c_t) are what E is made of, the largest at the last frame
    B2 = np.array([[1e-150, 1 - 1e-150 - 1e-200, 1e-200],
                   [1e-100, 1 - 1e-100 - 1e-200, 1e-200]])
    cases.append(("tiny scale factors", np.array([1.0, 0.0]),
                  np.array([[0.5, 0.5], [0.0, 1.0]]), B2,
                  np.array([0, 1] * 30 + [2], dtype=np.int64)))
    # state 1 is never reached (a_01 = 0); its beta would grow by 1/c_t ~ 1e10 per
    # frame, overflow, and make 0 * inf = NaN at state 0 if it were not set to 0
    B4 = np.array([[1e-10, 1 - 1e-10], [1 - 1e-10, 1e-10], [1e-10, 1 - 1e-10]])
    cases.append(("a state never reached", np.array([1.0, 0.0, 0.0]),
                  np.array([[0.5, 0.0, 0.5], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]]), B4,
                  np.zeros(50, dtype=np.int64)))
    rng = np.random.default_rng(0)
    pi3, A3, B3 = random_bakis(25, 32, rng, first_state_start=True)
    A3 = band_to_dense(np.where(dense_to_band(A3) > 0, [0.98, 0.015, 0.005], 0.0))
    A3 /= A3.sum(axis=1, keepdims=True)
    cases.append(("ordinary long data", pi3, A3, B3, sample(pi3, A3, B3, 2500, rng)))
    return cases


@pytest.mark.parametrize("case", bound_cases(), ids=lambda c: c[0])
def test_loss_bound_equals_its_definition(case):
    """The bound is what its docstring defines (each scale factor at its frame: the
    backward step divides by c_{t+1}, the underflow term of frame t uses c_t), the
    E-step's fused bound is the same number, and the drivers take the scaled result
    exactly when the bound is <= _LOSS_TOL (pinned by moving the tolerance onto the
    bound itself)."""
    import keytraj.hmm._drivers as drivers

    _, pi, A, B, seq = case
    band = dense_to_band(A)
    alpha, scale = _forward_scaled(pi, band, B, seq)
    assert np.all(scale > 0.0)
    bound = _scaled_loss_bound(band, B, seq, alpha, scale)
    with np.errstate(over="ignore", invalid="ignore"):
        expected = loss_bound_by_definition(A, B, seq, alpha, scale)
    if np.isfinite(expected):
        assert bound > 0.0
        assert bound == pytest.approx(expected, rel=1e-12)
        if case[0].startswith("flushed, ") and "tolerance" in case[0]:
            assert (bound <= _LOSS_TOL) == case[0].endswith("below the tolerance")
    else:                                   # an overflowing beta flags the sequence
        assert not np.isfinite(bound) and not bound <= _LOSS_TOL
    n, q = B.shape
    counts = np.zeros(n), np.zeros((n, 3)), np.zeros((n, q))
    ll, fused = _accumulate_one(pi, band, B, seq, *counts)
    if np.isfinite(bound):
        assert fused == pytest.approx(bound, rel=1e-13)
    else:
        assert not np.isfinite(fused)
    assert ll == pytest.approx(float(np.sum(np.log(scale))), rel=1e-12)
    if not bound <= _LOSS_TOL:
        return
    offsets = np.array([0, len(seq)], dtype=np.int64)
    for tol, used in ((bound, False), (np.nextafter(bound, 0.0), True)):
        drivers._LOSS_TOL = tol
        try:
            assert drivers._forward_many(pi, band, B, seq, offsets)[1][0] == used
            assert drivers._accumulate_many(pi, band, B, seq, offsets)[4][0] == used
        finally:
            drivers._LOSS_TOL = _LOSS_TOL
