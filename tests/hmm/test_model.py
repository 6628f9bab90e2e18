"""keytraj.hmm's public functions and BakisHMM against hmmlearn, and the laws of
Baum-Welch (Section III-B)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from keytraj._validation import InputError
from keytraj.hmm import (
    BakisHMM,
    bakis_init_from_durations,
    band_to_dense,
    dense_to_band,
    forward_log_likelihood,
    viterbi,
)
from keytraj.hmm._drivers import _PARALLEL_MIN_FRAMES
from keytraj.hmm._model import _mstep_emissions
from keytraj.hmm._reference import _reference_forward_log

from .cases import (
    SEEDS,
    assert_same_em_step,
    hmmlearn_model,
    lost_mass_case,
    random_bakis,
    sample,
    three_state_lambda,
)

pytest.importorskip("hmmlearn.hmm")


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


def test_bad_estimator_arguments():
    seqs = [np.array([0, 1, 2])]
    pi, A, B = three_state_lambda()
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
