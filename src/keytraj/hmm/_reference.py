"""Dense NumPy references of the kernels, in log space: the tests' oracles.

Each takes the dense transition matrix (N, N) and works with log-sum-exp, so it is
exact for any dynamic range and shares no code with the band kernels of
:mod:`keytraj.hmm._scaled` and :mod:`keytraj.hmm._extended` (as dtaidistance keeps
its pure-Python DTW beside the C one).  ``O(T N^2)``: for small models only.
"""
from __future__ import annotations

import numpy as np

from ._params import _log


def _logsumexp(x, axis):
    """``log(sum(exp(x), axis))``, ``-inf`` for all-``-inf`` slices.

    Cheaper than scipy's for the many tiny calls of the references.
    """
    m = np.max(x, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.squeeze(m, axis=axis) + np.log(np.sum(np.exp(x - m), axis=axis))


def _reference_forward_log(startprob, transmat, emissionprob, seq):
    """Dense log-space forward: log alpha (T, N) and log P(O | lambda)."""
    la = _log(transmat)
    lb = _log(emissionprob)
    t_len = len(seq)
    log_alpha = np.empty((t_len, len(startprob)))
    log_alpha[0] = _log(startprob) + lb[:, seq[0]]
    for t in range(1, t_len):
        log_alpha[t] = _logsumexp(log_alpha[t - 1][:, None] + la, axis=0) + lb[:, seq[t]]
    return log_alpha, float(_logsumexp(log_alpha[-1], axis=0))


def _reference_backward_log(transmat, emissionprob, seq):
    """Dense log-space backward: log beta (T, N), log P(o_{t+1}.. | s_t = i)."""
    la = _log(transmat)
    lb = _log(emissionprob)
    t_len = len(seq)
    log_beta = np.zeros((t_len, transmat.shape[0]))
    for t in range(t_len - 2, -1, -1):
        log_beta[t] = _logsumexp(la + (lb[:, seq[t + 1]] + log_beta[t + 1])[None, :], axis=1)
    return log_beta


def _reference_viterbi(startprob, transmat, emissionprob, seq):
    """Dense log-space Viterbi: path (T,) and log P(O, S* | lambda)."""
    la = _log(transmat)
    lb = _log(emissionprob)
    t_len, n = len(seq), len(startprob)
    delta = _log(startprob) + lb[:, seq[0]]
    psi = np.zeros((t_len, n), dtype=np.int64)
    for t in range(1, t_len):
        cand = delta[:, None] + la          # cand[i, j]: from i to j
        psi[t] = np.argmax(cand, axis=0)
        delta = cand[psi[t], np.arange(n)] + lb[:, seq[t]]
    path = np.empty(t_len, dtype=np.int64)
    path[-1] = int(np.argmax(delta))
    for t in range(t_len - 1, 0, -1):
        path[t - 1] = psi[t, path[t]]
    return path, float(delta[path[-1]])


def _reference_accumulate(startprob, transmat, emissionprob, seq):
    """Dense log-space expected counts: start (N,), trans (N, N), emis (N, Q), loglik."""
    log_alpha, loglik = _reference_forward_log(startprob, transmat, emissionprob, seq)
    log_beta = _reference_backward_log(transmat, emissionprob, seq)
    gamma = np.exp(log_alpha + log_beta - loglik)
    la, lb = _log(transmat), _log(emissionprob)
    trans = np.zeros_like(transmat)
    for t in range(len(seq) - 1):
        trans += np.exp(log_alpha[t][:, None] + la
                        + (lb[:, seq[t + 1]] + log_beta[t + 1])[None, :] - loglik)
    emis = np.zeros_like(emissionprob)
    for t, o in enumerate(seq):
        emis[:, o] += gamma[t]
    return gamma[0], trans, emis, loglik
