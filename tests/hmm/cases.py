"""Models, samples and reference helpers shared by the tests of keytraj.hmm."""
from __future__ import annotations

import numpy as np

from keytraj.hmm import bakis_init_from_durations, band_to_dense
from keytraj.hmm._drivers import _accumulate_many, _threaded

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
    """hmmlearn's CategoricalHMM holding exactly this lambda (no initialisation)."""
    from hmmlearn import hmm as hmmlearn_hmm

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
    """The offsets (M+1,) of ``seqs`` concatenated, as the drivers take them."""
    return np.concatenate([[0], np.cumsum([len(s) for s in seqs])]).astype(np.int64)


def three_state_lambda():
    """A valid 3-state, 4-symbol lambda from the paper's initialisation."""
    return bakis_init_from_durations([3, 3, 3], np.ones((3, 4)))


def accumulate_many_parallel(startprob, band, emis, seqs, offsets):
    """``_accumulate_many`` on a thread per core, one sequence per task (``_threaded``)."""
    return _threaded(_accumulate_many, startprob, band, emis, seqs, offsets)
