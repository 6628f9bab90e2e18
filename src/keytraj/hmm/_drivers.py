"""Drivers: the kernels over several sequences, with the fallback and the threads.

Sequences arrive concatenated, ``seqs`` (sum N_m,) int64, with ``offsets`` (M+1,),
after validation (:mod:`keytraj.hmm._params`).  Each sequence goes through the
scaled kernel first; one whose precision bound exceeds
:data:`~keytraj.hmm._scaled._LOSS_TOL` is redone by the extended-range kernel, so
every result is exact.

* :func:`_forward_many`: log-likelihoods (scoring, ``forward_log_likelihood``);
* :func:`_accumulate_many`: per-sequence Baum-Welch expected counts;
* :func:`_expected_counts`: the E-step: summed counts, in groups of sequences,
  on a thread per core above :data:`_PARALLEL_MIN_FRAMES` frames;
* :func:`_threaded`, :func:`_forward_many_parallel`: one sequence per task on a
  thread per core.

The drivers are Python loops over numba kernels that release the GIL: threads
balance the uneven per-sequence work (the fallback sequences are slower) better
than ``numba.prange``, and a jitted driver would cost more to compile than the
loop costs to run (``docs/hmm.md``).
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ._extended import _accumulate_one_ext, _forward_ext
from ._scaled import _LOSS_TOL, _accumulate_one, _forward_scaled, _scaled_loss_bound

#: Total number of frames above which the threaded drivers are used.
_PARALLEL_MIN_FRAMES = 20000

#: Most frames per group of sequences in :func:`_expected_counts` (a long sequence
#: is a group of its own).
_GROUP_FRAMES = 20000


def _accumulate_many(startprob, band, emis, seqs, offsets):
    """Expected counts of every sequence; ``seqs`` concatenated, ``offsets`` (M+1,).

    Each sequence goes through the scaled :func:`_accumulate_one`; if that flags
    precision loss, its counts are discarded and it is redone by the extended-range
    :func:`_accumulate_one_ext`, in every iteration of a fit (no sequence is sent
    to the fallback because it was flagged before: ``docs/hmm.md``).  Returns
    per-sequence counts ``start`` (M, N), ``trans`` (M, N, 3), ``emis`` (M, N, Q),
    log-likelihoods (M,) and ``used_ext`` (M,) bool; the caller sums over M.
    """
    n = startprob.shape[0]
    q = emis.shape[1]
    m_seq = offsets.shape[0] - 1
    start = np.zeros((m_seq, n))
    trans = np.zeros((m_seq, n, 3))
    emis_c = np.zeros((m_seq, n, q))
    loglik = np.zeros(m_seq)
    used_ext = np.zeros(m_seq, dtype=np.bool_)
    for m in range(m_seq):
        seq = seqs[offsets[m]:offsets[m + 1]]
        ll, bound = _accumulate_one(startprob, band, emis, seq, start[m], trans[m],
                                    emis_c[m])
        if bound <= _LOSS_TOL:
            loglik[m] = ll
            continue
        start[m], trans[m], emis_c[m] = 0.0, 0.0, 0.0
        used_ext[m] = True
        loglik[m] = _accumulate_one_ext(startprob, band, emis, seq, start[m], trans[m],
                                        emis_c[m])
    return start, trans, emis_c, loglik, used_ext


def _forward_many(startprob, band, emis, seqs, offsets):
    """Forward log-likelihood (M,) of every sequence (``-inf`` if impossible), and ``used_ext``.

    Scaled forward plus the backward check :func:`_scaled_loss_bound`; a flagged
    sequence is redone with :func:`_forward_ext` (``used_ext[m] = True``).  The
    check doubles the cost of the scaled forward, still cheaper than the
    extended-range forward on every sequence.
    """
    m_seq = offsets.shape[0] - 1
    out = np.zeros(m_seq)
    used_ext = np.zeros(m_seq, dtype=np.bool_)
    for m in range(m_seq):
        seq = seqs[offsets[m]:offsets[m + 1]]
        out[m], bound = _scored_forward(startprob, band, emis, seq)
        if not bound <= _LOSS_TOL:
            out[m] = float(np.sum(_forward_ext(startprob, band, emis, seq)[2]))
            used_ext[m] = True
    return out, used_ext


def _scored_forward(startprob, band, emis, seq):
    """Scaled ``log P(O | lambda)`` (``-inf`` if impossible) and its precision bound."""
    alpha, scale = _forward_scaled(startprob, band, emis, seq)
    if not np.all(scale > 0.0):
        return -np.inf, 0.0
    return float(np.sum(np.log(scale))), _scaled_loss_bound(band, emis, seq, alpha, scale)


def _threaded(kernel, startprob, band, emis, seqs, offsets):
    """``kernel`` (a serial driver) on every sequence, one task each, on a thread per core.

    Returns the same tuple the kernel returns for all sequences at once.
    """
    m_seq = offsets.shape[0] - 1
    lengths = np.diff(offsets)
    order = [int(m) for m in np.argsort(-lengths, kind="stable")]  # longest first

    def one(m):
        seq = seqs[offsets[m]:offsets[m + 1]]
        return kernel(startprob, band, emis, seq, np.array([0, seq.shape[0]], dtype=np.int64))

    workers = max(1, min(m_seq, os.cpu_count() or 1))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        parts = dict(zip(order, pool.map(one, order)))
    return tuple(np.concatenate([parts[m][i] for m in range(m_seq)])
                 for i in range(len(parts[0])))


def _forward_many_parallel(startprob, band, emis, seqs, offsets):
    """:func:`_forward_many` with one thread per core."""
    return _threaded(_forward_many, startprob, band, emis, seqs, offsets)


def _expected_counts(startprob, band, emis, concat, offsets):
    """Summed expected counts, per-sequence log-likelihoods (M,) and ``used_ext`` (M,).

    The drivers return per-sequence counts, ``(M, N_s, Q)`` for the emissions: with
    many short demonstrations that is more memory than the data (2000 sequences,
    N_s = 128, Q = 256: 0.5 GB).  So the sequences go through the kernel in groups
    of at most ``_GROUP_FRAMES`` frames (one group per task on a thread per core
    above ``_PARALLEL_MIN_FRAMES``), and the counts are summed as the groups come
    back: memory ``O(workers N_s Q)`` besides the per-sequence forward variables.
    """
    n, q = emis.shape
    m_seq = offsets.shape[0] - 1
    lengths = np.diff(offsets)
    groups, first = [], 0
    for m in range(1, m_seq + 1):
        if m == m_seq or offsets[m + 1] - offsets[first] > _GROUP_FRAMES:
            groups.append((first, m))
            first = m
    start = np.zeros(n)
    trans = np.zeros((n, 3))
    emis_c = np.zeros((n, q))
    loglik = np.zeros(m_seq)
    used_ext = np.zeros(m_seq, dtype=np.bool_)

    def one(group):
        a, b = group
        return _accumulate_many(startprob, band, emis, concat[offsets[a]:offsets[b]],
                                offsets[a:b + 1] - offsets[a])

    order = sorted(range(len(groups)), key=lambda g: -int(lengths[groups[g][0]:groups[g][1]]
                                                          .sum()))
    workers = max(1, min(len(groups), os.cpu_count() or 1))
    if concat.shape[0] < _PARALLEL_MIN_FRAMES or workers == 1:
        results = map(one, [groups[g] for g in order])
        pool = None
    else:
        pool = ThreadPoolExecutor(max_workers=workers)
        results = pool.map(one, [groups[g] for g in order])
    try:
        for g, (s_c, t_c, e_c, ll, ul) in zip(order, results):
            a, b = groups[g]
            start += s_c.sum(axis=0)
            trans += t_c.sum(axis=0)
            emis_c += e_c.sum(axis=0)
            loglik[a:b] = ll
            used_ext[a:b] = ul
    finally:
        if pool is not None:
            pool.shutdown()
    return start, trans, emis_c, loglik, used_ext
