"""Tests for keytraj.hmm against hmmlearn, brute force, hand-worked examples and laws."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from keytraj._validation import InputError
from keytraj.hmm import (
    BakisHMM,
    _FLUSH,
    _LOSS_TOL,
    _accumulate_many,
    _accumulate_many_parallel,
    _LOG_S,
    _accumulate_one_ext,
    _backward_scaled,
    _forward_ext,
    _forward_many,
    _forward_scaled,
    _mstep_emissions,
    _split,
    _reference_accumulate,
    _reference_backward_log,
    _reference_forward_log,
    _reference_viterbi,
    _scaled_loss_bound,
    bakis_init_from_durations,
    band_to_dense,
    dense_to_band,
    forward_log_likelihood,
    viterbi,
)

hmmlearn_hmm = pytest.importorskip("hmmlearn.hmm")

SEEDS = [0, 1, 2, 3, 4]


def random_bakis(n, q, rng, *, first_state_start=False):
    """Random Bakis model: dense transmat with a random band, random emissions."""
    band = rng.dirichlet(np.ones(3), size=n)
    band[n - 1] = [1.0, 0.0, 0.0]
    if n >= 2:
        band[n - 2, 2] = 0.0
    band /= band.sum(axis=1, keepdims=True)
    transmat = band_to_dense(band)
    emissionprob = rng.dirichlet(np.ones(q), size=n)
    if first_state_start:
        startprob = np.zeros(n)
        startprob[0] = 1.0
    else:
        startprob = rng.dirichlet(np.ones(n))
    return startprob, transmat, emissionprob


def sample(startprob, transmat, emissionprob, length, rng):
    """Draw one observation sequence (length,) from the model."""
    n, q = emissionprob.shape
    cum_a, cum_b = np.cumsum(transmat, axis=1), np.cumsum(emissionprob, axis=1)
    u = rng.random((length, 2))
    s = min(int(np.searchsorted(np.cumsum(startprob), u[0, 0], side="right")), n - 1)
    out = np.empty(length, dtype=np.int64)
    for t in range(length):
        if t:
            s = min(int(np.searchsorted(cum_a[s], u[t, 0], side="right")), n - 1)
        out[t] = min(int(np.searchsorted(cum_b[s], u[t, 1], side="right")), q - 1)
    return out


def hmmlearn_model(startprob, transmat, emissionprob, **kw):
    n, q = emissionprob.shape
    ref = hmmlearn_hmm.CategoricalHMM(n_components=n, n_features=q, init_params="", **kw)
    ref.startprob_ = startprob.copy()
    ref.transmat_ = transmat.copy()
    ref.emissionprob_ = emissionprob.copy()
    return ref


def assert_same_em_step(ours, ref):
    """One Baum-Welch re-estimation by keytraj equals hmmlearn's, and so does its L."""
    np.testing.assert_allclose(ours.startprob_, ref.startprob_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ours.transmat_, ref.transmat_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ours.emissionprob_, ref.emissionprob_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ours.log_likelihood_history_[0], ref.monitor_.history[0],
                               rtol=1e-10)


# --------------------------------------------------------------------------------------
# Against hmmlearn
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
def test_forward_matches_hmmlearn(seed):
    rng = np.random.default_rng(seed)
    lam = random_bakis(6, 4, rng)
    seq = sample(*lam, 40, rng)
    ours = forward_log_likelihood(*lam, seq)
    ref = hmmlearn_model(*lam).score(seq[:, None])
    np.testing.assert_allclose(ours, ref, rtol=1e-10)


@pytest.mark.parametrize("seed", SEEDS)
def test_viterbi_matches_hmmlearn(seed):
    rng = np.random.default_rng(seed)
    lam = random_bakis(6, 4, rng)
    seq = sample(*lam, 40, rng)
    path, logp = viterbi(*lam, seq)
    ref_logp, ref_path = hmmlearn_model(*lam).decode(seq[:, None], algorithm="viterbi")
    np.testing.assert_array_equal(path, ref_path)
    np.testing.assert_allclose(logp, ref_logp, rtol=1e-10)


@pytest.mark.parametrize("seed", SEEDS)
def test_one_baum_welch_step_matches_hmmlearn(seed):
    rng = np.random.default_rng(seed)
    lam = random_bakis(5, 4, rng)
    seqs = [sample(*lam, int(rng.integers(15, 40)), rng) for _ in range(3)]
    startprob, transmat, emissionprob = random_bakis(5, 4, rng)   # a different start
    ours = BakisHMM(5, 4, n_iter=1, emission_floor=0.0).fit(
        seqs, startprob=startprob, transmat=transmat, emissionprob=emissionprob)
    ref = hmmlearn_model(startprob, transmat, emissionprob, n_iter=1, params="ste")
    ref.fit(np.concatenate(seqs)[:, None], [len(s) for s in seqs])
    assert_same_em_step(ours, ref)
    assert ours.n_iter_ == 1 and not ours.converged_


def test_score_samples_and_decode_match_hmmlearn_per_sequence():
    rng = np.random.default_rng(7)
    lam = random_bakis(5, 6, rng, first_state_start=True)
    seqs = [sample(*lam, n, rng) for n in (10, 25, 3)]
    model = BakisHMM(5, 6, n_iter=3).fit(seqs, startprob=lam[0], transmat=lam[1],
                                         emissionprob=lam[2])
    ref = hmmlearn_model(model.startprob_, model.transmat_, model.emissionprob_)
    expected = [ref.score(s[:, None]) for s in seqs]
    np.testing.assert_allclose(model.score_samples(seqs), expected, rtol=1e-10)
    np.testing.assert_allclose(model.score(seqs), sum(expected), rtol=1e-10)
    for path, s in zip(model.decode(seqs), seqs):
        np.testing.assert_array_equal(path, ref.decode(s[:, None])[1])
        assert path.dtype == np.int64


# --------------------------------------------------------------------------------------
# Hand-worked example and brute force
# --------------------------------------------------------------------------------------

def test_hand_worked_three_states():
    pi = np.array([1.0, 0.0, 0.0])
    A = np.array([[0.5, 0.3, 0.2],
                  [0.0, 0.6, 0.4],
                  [0.0, 0.0, 1.0]])
    B = np.array([[0.9, 0.1],
                  [0.2, 0.8],
                  [0.5, 0.5]])
    O = [0, 1, 1]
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


# --------------------------------------------------------------------------------------
# Kernels against their dense log-space references
# --------------------------------------------------------------------------------------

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


def test_parallel_and_serial_drivers_agree():
    rng = np.random.default_rng(3)
    pi, A, B = random_bakis(6, 5, rng, first_state_start=True)
    seqs = [sample(pi, A, B, n, rng) for n in (30, 1, 17, 44)]
    concat = np.concatenate(seqs)
    offsets = np.concatenate([[0], np.cumsum([len(s) for s in seqs])]).astype(np.int64)
    band = dense_to_band(A)
    serial = _accumulate_many(pi, band, B, concat, offsets)
    parallel = _accumulate_many_parallel(pi, band, B, concat, offsets)
    for x, y in zip(serial, parallel):
        np.testing.assert_array_equal(x, y)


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


# --------------------------------------------------------------------------------------
# Precision loss of the scaled recursions and the extended-range fallback
# --------------------------------------------------------------------------------------

def lost_mass_case():
    """Left-right model whose scaled forward provably loses the state that matters.

    For 150 frames of symbol 0, state 1 emits it with 0.5 and state 0 with 5e-7, so
    the filtered ratio alpha(0) / alpha(1) shrinks by ~1e-6 per frame and falls below
    1e-280 after ~47 frames (1e-900 after 150).  Then 100 frames of symbol 1, which
    only state 0 emits well (0.5 vs 1e-10): staying in state 0 throughout,
    log P ~ 150 log(0.9 * 5e-7) + 100 log(0.45) ~ -2271, beats any path through
    state 1 (~ -2420), so the whole likelihood is carried by the state the filter
    dropped.
    """
    pi = np.array([1.0, 0.0, 0.0])
    A = np.array([[0.9, 0.09, 0.01], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]])
    B = np.array([[5e-7, 0.5, 0.5 - 5e-7],
                  [0.5, 1e-10, 0.5 - 1e-10],
                  [0.5, 1e-10, 0.5 - 1e-10]])
    seq = np.array([0] * 150 + [1] * 100, dtype=np.int64)
    return pi, A, B, seq


def offsets_of(seqs):
    return np.concatenate([[0], np.cumsum([len(s) for s in seqs])]).astype(np.int64)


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


def test_lost_mass_counts_and_posterior_match_references():
    pi, A, B, seq = lost_mass_case()
    band = dense_to_band(A)
    for drive in (_accumulate_many, _accumulate_many_parallel):
        s_c, b_c, e_c, ll, used_ext = drive(pi, band, B, seq, offsets_of([seq]))
        assert used_ext[0]
        r_s, r_t, r_e, r_ll = _reference_accumulate(pi, A, B, seq)
        np.testing.assert_allclose(s_c[0], r_s, rtol=1e-9, atol=1e-13)
        np.testing.assert_allclose(band_to_dense(b_c[0]), r_t, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(e_c[0], r_e, rtol=1e-9, atol=1e-9)
        assert ll[0] == pytest.approx(r_ll, rel=1e-12)
    # posterior: the counts of symbol 1 are gamma_t summed over its frames; hmmlearn's
    # log-space posteriors say the same (state 0 all along)
    post = hmmlearn_model(pi, A, B, implementation="log").predict_proba(seq[:, None])
    expected = np.zeros_like(B)
    for t, o in enumerate(seq):
        expected[:, o] += post[t]
    np.testing.assert_allclose(e_c[0], expected, rtol=1e-8, atol=1e-9)
    assert post[:, 0].min() > 1 - 1e-9


def test_one_em_step_on_lost_mass_case_matches_hmmlearn_log():
    pi, A, B, seq = lost_mass_case()
    ordinary = np.array([0, 0, 2, 1, 2, 2, 0, 1], dtype=np.int64)
    seqs = [ordinary, seq]
    ours = BakisHMM(3, 3, n_iter=1, emission_floor=0.0).fit(
        seqs, startprob=pi, transmat=A, emissionprob=B)
    assert ours.n_fallback_history_ == [1]
    ref = hmmlearn_model(pi, A, B, n_iter=1, params="ste", implementation="log")
    ref.fit(np.concatenate(seqs)[:, None], [len(s) for s in seqs])
    assert_same_em_step(ours, ref)
    np.testing.assert_allclose(ours.score_samples(seqs), [ref.score(s[:, None]) for s in seqs],
                               rtol=1e-10)


def test_lost_mass_fit_is_monotone():
    pi, A, B, seq = lost_mass_case()
    seqs = [seq, seq[::2].copy(), np.concatenate([seq[:120], seq[-30:]])]
    model = BakisHMM(3, 3, n_iter=15, tol=0.0).fit(seqs, startprob=pi, transmat=A,
                                                  emissionprob=B)
    hist = np.array(model.log_likelihood_history_)
    assert model.n_fallback_history_[0] >= 1
    assert np.all(np.diff(hist) >= -1e-9 * np.abs(hist[1:]))
    ref = sum(_reference_forward_log(model.startprob_, model.transmat_,
                                     model.emissionprob_, s)[1] for s in seqs)
    assert model.score(seqs) == pytest.approx(ref, rel=1e-10)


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


def test_mixed_drivers_flag_per_sequence():
    pi, A, B, seq = lost_mass_case()
    ordinary = np.array([0, 2, 2, 1, 0, 2], dtype=np.int64)
    seqs = [ordinary, seq, ordinary[:3], seq[:40]]
    band = dense_to_band(A)
    serial = _accumulate_many(pi, band, B, np.concatenate(seqs), offsets_of(seqs))
    parallel = _accumulate_many_parallel(pi, band, B, np.concatenate(seqs), offsets_of(seqs))
    np.testing.assert_array_equal(serial[4], [False, True, False, False])
    for x, y in zip(serial, parallel):
        np.testing.assert_array_equal(x, y)
    for m, s in enumerate(seqs):
        r_s, r_t, r_e, r_ll = _reference_accumulate(pi, A, B, s)
        np.testing.assert_allclose(serial[2][m], r_e, rtol=1e-9, atol=1e-9)
        assert serial[3][m] == pytest.approx(r_ll, rel=1e-12)


# --------------------------------------------------------------------------------------
# Baum-Welch properties
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("floor", [0.0, 1e-6, 2e-3])
@pytest.mark.parametrize("use_paper_init", [True, False])
def test_fit_monotone_banded_stochastic(floor, use_paper_init):
    rng = np.random.default_rng(42)
    n, q = 6, 12
    truth = random_bakis(n, q, rng, first_state_start=True)
    seqs = [sample(*truth, int(rng.integers(40, 80)), rng) for _ in range(4)]
    init = {}
    if use_paper_init:
        tau = np.array([10, 1, 8, 12, 5, 7])
        counts = rng.integers(0, 4, size=(n, q)).astype(float)
        # with a floor, zero initial emissions are projected onto it before EM starts
        c = 0.0 if floor > 0 else 1e-3
        init = dict(zip(("startprob", "transmat", "emissionprob"),
                        bakis_init_from_durations(tau, counts, emission_pseudocount=c)))
    model = BakisHMM(n, q, n_iter=60, tol=1e-7, emission_floor=floor).fit(seqs, **init)
    hist = np.array(model.log_likelihood_history_)
    assert len(hist) == model.n_iter_
    assert np.all(np.diff(hist) >= -1e-9 * np.abs(hist[1:]))
    assert np.all(np.isfinite(hist))
    i, j = np.indices((n, n))
    outside = (j < i) | (j > i + 2)
    assert np.all(model.transmat_[outside] == 0.0)
    np.testing.assert_allclose(model.transmat_.sum(axis=1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(model.emissionprob_.sum(axis=1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(model.startprob_.sum(), 1.0, rtol=1e-12)
    assert model.emissionprob_.min() >= floor * (1 - 1e-12)
    assert model.transmat_[n - 1, n - 1] == 1.0
    # the final parameters score at least as well as the last recorded ones
    assert model.score(seqs) >= hist[-1] - 1e-9 * abs(hist[-1])


def test_convergence_rule_is_murphys():
    rng = np.random.default_rng(1)
    truth = random_bakis(4, 5, rng, first_state_start=True)
    seqs = [sample(*truth, 50, rng) for _ in range(3)]
    tol = 1e-3
    model = BakisHMM(4, 5, n_iter=200, tol=tol).fit(seqs)
    assert model.converged_
    h = model.log_likelihood_history_

    def rel(a, b):
        return abs(a - b) / ((abs(a) + abs(b) + np.finfo(float).eps) / 2)

    assert rel(h[-1], h[-2]) < tol
    assert all(rel(h[k], h[k - 1]) >= tol for k in range(1, len(h) - 1))
    capped = BakisHMM(4, 5, n_iter=2, tol=0.0).fit(seqs)
    assert capped.n_iter_ == 2 and not capped.converged_
    np.testing.assert_allclose(capped.log_likelihood_history_, h[:2])


def test_deterministic():
    rng = np.random.default_rng(9)
    truth = random_bakis(5, 6, rng, first_state_start=True)
    seqs = [sample(*truth, 30, rng) for _ in range(3)]
    a = BakisHMM(5, 6, n_iter=10).fit(seqs)
    b = BakisHMM(5, 6, n_iter=10).fit(seqs)
    np.testing.assert_array_equal(a.emissionprob_, b.emissionprob_)
    np.testing.assert_array_equal(a.transmat_, b.transmat_)


def test_unseen_symbol_scores_finite():
    rng = np.random.default_rng(2)
    n, q = 4, 6
    seqs = [rng.integers(0, q - 1, size=40) for _ in range(3)]   # symbol q-1 never seen
    model = BakisHMM(n, q, n_iter=20).fit(seqs)
    assert np.all(model.emissionprob_[:, q - 1] > 0)
    probe = np.array([0, 1, q - 1, 2, q - 1])
    assert np.isfinite(model.score([probe]))
    assert len(model.decode([probe])[0]) == len(probe)
    # without a floor the same symbol is impossible: -inf, and decode says why
    bare = BakisHMM(n, q, n_iter=20, emission_floor=0.0).fit(
        seqs, startprob=model.startprob_, transmat=model.transmat_,
        emissionprob=np.where(np.arange(q) == q - 1, 0.0, model.emissionprob_)
        / (1 - model.emissionprob_[:, [q - 1]]))
    assert bare.score_samples([probe])[0] == -np.inf
    with pytest.raises(InputError, match=r"sequences\[0\] \(length 5\) has zero probability"):
        bare.decode([probe])


def test_unvisited_state_keeps_its_row():
    n, q = 6, 3
    start, trans, emis = bakis_init_from_durations([3] * n, np.ones((n, q)))
    seqs = [np.array([0, 1]), np.array([2, 2])]    # two frames reach states 0..2 only
    model = BakisHMM(n, q, n_iter=5).fit(seqs, startprob=start, transmat=trans,
                                         emissionprob=emis)
    for attr in ("startprob_", "transmat_", "emissionprob_"):
        assert np.all(np.isfinite(getattr(model, attr)))
    np.testing.assert_array_equal(model.transmat_[3:], trans[3:])
    np.testing.assert_array_equal(model.emissionprob_[3:], emis[3:])
    # states 1, 2 are only ever occupied at the last frame: no outgoing transition counts
    np.testing.assert_array_equal(model.transmat_[1:3], trans[1:3])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([0.0, 1e-9, 1e-4, 0.01, 0.3, 1.0, 5.0]),
                min_size=2, max_size=12),
       st.sampled_from([1e-6, 1e-3, 0.02]))
def test_floored_emission_mstep_is_the_constrained_maximum(counts, floor_frac):
    q = len(counts)
    c = np.array([counts])
    floor = floor_frac / q
    if c.sum() == 0:
        c[0, 0] = 1.0
    b = _mstep_emissions(c, np.full((1, q), 1.0 / q), floor)[0]
    assert b.sum() == pytest.approx(1.0, rel=1e-12)
    assert b.min() >= floor * (1 - 1e-12)
    # KKT certificate of  max sum_k n_k log b_k  s.t.  b_k >= floor, sum b = 1:
    # n_k / b_k is one constant lambda where b_k > floor, and n_k / floor <= lambda at the floor
    free = b > floor * (1 + 1e-9)
    lam = c[0, free] / b[free]
    np.testing.assert_allclose(lam, lam[0], rtol=1e-9)
    assert np.all(c[0, ~free] / floor <= lam[0] * (1 + 1e-9))


# --------------------------------------------------------------------------------------
# Paper initialisation
# --------------------------------------------------------------------------------------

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
    pi, A, B = bakis_init_from_durations([7], [[2, 5]], emission_pseudocount=0.0)
    np.testing.assert_array_equal(A, [[1.0]])
    np.testing.assert_allclose(B, [[2 / 7, 5 / 7]])
    pi, A, B = bakis_init_from_durations([2, 2], [[1, 1], [0, 2]], emission_pseudocount=0.0)
    np.testing.assert_allclose(A, [[0.5, 0.5], [0.0, 1.0]])
    np.testing.assert_allclose(B, [[0.5, 0.5], [0.0, 1.0]])


# --------------------------------------------------------------------------------------
# Bad arguments
# --------------------------------------------------------------------------------------

def _lam():
    return bakis_init_from_durations([3, 3, 3], np.ones((3, 4)))


def test_bad_transmat_outside_band():
    pi, A, B = _lam()
    A = A.copy()
    A[2, 0], A[2, 2] = 0.25, 0.75
    with pytest.raises(ValueError, match=r"transmat\[2, 0\]=0.25 is outside the Bakis band"):
        forward_log_likelihood(pi, A, B, [0, 1])
    A = np.full((4, 4), 0.25)
    with pytest.raises(ValueError, match=r"transmat\[0, 3\]=0.25 is outside the Bakis band"):
        dense_to_band(A)


@pytest.mark.parametrize("change, exc, pattern", [
    (lambda p, a, b: (p, a, b[:2]), ValueError, r"startprob should have shape \(2,\), got "
                                                r"shape \(3,\)"),
    (lambda p, a, b: (p, a[:2], b), ValueError, r"transmat should have shape \(3, 3\)"),
    (lambda p, a, b: (p, a * 1.1, b), ValueError, r"each row of transmat should sum to 1, "
                                                  r"got row 0 summing to"),
    (lambda p, a, b: (p * 0.5, a, b), ValueError, r"startprob should sum to 1, got sum 0.5"),
    (lambda p, a, b: (p, a, -b), ValueError, r"emissionprob should be nonnegative, got "
                                             r"emissionprob\[0, 0\]"),
    (lambda p, a, b: (p, a, b * np.nan), ValueError, r"emissionprob should not contain NaN"),
])
def test_bad_parameters(change, exc, pattern):
    pi, A, B = change(*_lam())
    with pytest.raises(exc, match=pattern):
        viterbi(pi, A, B, [0, 1, 2])


def test_bad_sequences():
    pi, A, B = _lam()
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


def test_bad_estimator_arguments():
    seqs = [np.array([0, 1, 2])]
    pi, A, B = _lam()
    with pytest.raises(ValueError, match=r"n_states=0 should be >= 1"):
        BakisHMM(0, 4).fit(seqs)
    with pytest.raises(TypeError, match=r"n_iter should be an integer, got 2.5"):
        BakisHMM(3, 4, n_iter=2.5).fit(seqs)
    with pytest.raises(ValueError, match=r"emission_floor=0.25 should be < 0.25"):
        BakisHMM(3, 4, emission_floor=0.25).fit(seqs)
    with pytest.raises(ValueError, match=r"tol=-1.0 should be >= 0.0"):
        BakisHMM(3, 4, tol=-1.0).fit(seqs)
    with pytest.raises(ValueError, match=r"given all together or not at all, got "
                                         r"startprob=given, transmat=None"):
        BakisHMM(3, 4).fit(seqs, startprob=pi)
    with pytest.raises(ValueError, match=r"emissionprob should have shape \(n_states, "
                                         r"n_symbols\) = \(3, 5\), got shape \(3, 4\)"):
        BakisHMM(3, 5).fit(seqs, startprob=pi, transmat=A, emissionprob=B)
    with pytest.raises(AttributeError, match=r"not fitted yet"):
        BakisHMM(3, 4).score(seqs)
    B0 = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]], dtype=float)
    with pytest.raises(InputError, match=r"sequences\[1\] \(length 2\) has zero probability "
                                         r"under the initial model"):
        BakisHMM(3, 4, emission_floor=0.0).fit([[0, 1], [3, 3]], startprob=pi, transmat=A,
                                               emissionprob=B0)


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


def test_decode_end_in_last_state_constraint():
    # a 3-state left-right model whose data favour ending in state 1: the end-state
    # constraint moves the path's end to state 2, at a lower (but finite) probability
    start = np.array([1.0, 0.0, 0.0])
    trans = np.array([[0.8, 0.15, 0.05], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]])
    emis = np.array([[0.9, 0.05, 0.05], [0.05, 0.9, 0.05], [0.05, 0.05, 0.9]])
    seq = np.array([0, 0, 0, 1, 1, 1, 1])
    model = BakisHMM(3, 3)
    model.startprob_, model.transmat_, model.emissionprob_ = start, trans, emis
    free = model.decode([seq])[0]
    ended = model.decode([seq], end_in_last_state=True)[0]
    assert free[-1] == 1 and ended[-1] == 2
    assert np.all(np.diff(ended) >= 0)
    _, lp_free = viterbi(start, trans, emis, seq)
    # brute force over monotone paths that end in state 2
    best = -np.inf
    for a in range(1, 7):
        for b in range(a, 7):
            path = np.array([0] * a + [1] * (b - a) + [2] * (7 - b))
            lp = np.log(start[path[0]]) + np.log(emis[path, seq]).sum() + \
                np.log(trans[path[:-1], path[1:]]).sum()
            if lp > best:
                best, best_path = lp, path
    assert np.array_equal(ended, best_path) and best < lp_free


def test_decode_on_a_thread_per_core_equals_one_viterbi_per_sequence():
    """Above _PARALLEL_MIN_FRAMES frames in all, decode runs the sequences on a thread
    per core: the same paths, in order, as the public viterbi() one by one."""
    from keytraj.hmm import _PARALLEL_MIN_FRAMES

    rng = np.random.default_rng(3)
    n, q = 12, 16
    pi, A, B = random_bakis(n, q, rng, first_state_start=True)
    A = band_to_dense(np.where(dense_to_band(A) > 0, [0.995, 0.004, 0.001], 0.0))
    A /= A.sum(axis=1, keepdims=True)
    seqs = [sample(pi, A, B, length, rng) for length in (9000, 4000, 8000, 3000)]
    assert sum(map(len, seqs)) >= _PARALLEL_MIN_FRAMES
    model = BakisHMM(n, q)
    model.startprob_, model.transmat_, model.emissionprob_ = pi, A, B
    paths = model.decode(seqs)
    assert [len(p) for p in paths] == [len(s) for s in seqs]
    for p, s in zip(paths, seqs):
        np.testing.assert_array_equal(p, viterbi(pi, A, B, s)[0])
