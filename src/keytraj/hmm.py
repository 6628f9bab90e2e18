"""Discrete left-right Bakis HMM for key point identification (paper Section III).

Notation follows the paper: ``N_s`` hidden states, ``Q`` observation symbols
(codebook size), ``lambda = (pi, A, B)`` with ``pi_i = P(s_1 = i)``,
``a_ij = P(s_{t+1} = j | s_t = i)`` and ``b_i(k) = P(q_k at t | s_t = i)``.
Sequences ``O_m = (o_1, ..., o_{N_m})`` are 1-D integer arrays with values in
``[0, Q)``; several demonstrations are always passed as a *list* of such arrays.

Bakis topology and band storage
-------------------------------
Only the transitions ``i -> i``, ``i -> i+1`` and ``i -> i+2`` are allowed
(Section III-A).  Public functions take the transition matrix dense, shape
``(N_s, N_s)``, and check that it has no mass outside that band; the kernels
work on the band array ``band`` of shape ``(N_s, 3)`` with
``band[i, 0] = a_ii``, ``band[i, 1] = a_{i,i+1}``, ``band[i, 2] = a_{i,i+2}``
(entries past the last state are 0).

Why our own kernels
-------------------
A dense HMM costs ``O(T N_s^2)`` per pass, the band ``O(3 T N_s)``.  hmmlearn's
dense ``CategoricalHMM`` is about 50x slower or worse at the paper's scale
(``N_s = 80``, ``Q = 256``, 12 sequences x 5500 frames): measured with
``python benchmarks/bench_hmm.py`` on 2 cores, one EM iteration takes 0.041 s
here vs 5.1 s in hmmlearn (~125x), scoring 0.019 s vs 1.1 s (~60x), Viterbi
0.010 s vs 0.66 s (~60x).  hmmlearn also has no emission floor (its issues
#154, #336, #423: zero rows, NaN start probabilities, unseen symbols scoring
``-inf``).  So the recursions are numba kernels restricted to the band:

* :func:`_forward_scaled`: scaled forward pass returning per-step scale factors
  ``c_t``, ``log P(O | lambda) = sum_t log c_t``, so 8000-frame sequences never
  underflow;
* :func:`_backward_scaled`: the matching scaled backward pass (tests only);
* :func:`_viterbi_log`: Viterbi in log space;
* :func:`_accumulate_one` / :func:`_accumulate_many`: Baum-Welch expected
  counts (start, band transitions, emissions) over several sequences.

Exactness: scaled fast path, extended-range fallback
----------------------------------------------------
Scaling keeps the *sum* of the filtered probabilities at 1, not each of them.
In a left-right model the filter's mass can run ahead while the state that the
later data favour falls below 1e-308 of it; in floating point that state is lost
for good and ``sum_t log c_t`` can be off by thousands of nats (measured on the
pipeline's sequences: -35993 instead of -22990).  So the scaled forward flushes
values below ``_FLUSH`` (which also keeps subnormal numbers, ~100x slower, out
of every kernel) but records what it removed; the backward pass then computes
the posterior mass of the removed cells, a bound on the relative error
(:func:`_scaled_loss_bound`).  A sequence whose bound exceeds ``_LOSS_TOL =
1e-12`` is redone by the extended-range kernels :func:`_forward_ext` /
:func:`_accumulate_one_ext` (every value a double with an extra integer exponent,
exact for any dynamic range, ~3x slower), so every likelihood and every expected
count is exact whatever the dynamic range.  The check costs about one extra pass
for scoring and little in the E-step (fused with the backward pass).  A long
sequence flagged once goes straight to the fallback in the later iterations of a
fit.

Each kernel has a dense NumPy reference (``_reference_*``, log space with
log-sum-exp) that the tests use as an oracle.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from numpy.typing import ArrayLike

from ._validation import InputError, check_array, check_float, check_int

__all__ = [
    "BakisHMM",
    "bakis_init_from_durations",
    "band_to_dense",
    "dense_to_band",
    "forward_log_likelihood",
    "viterbi",
]

#: Tolerance on ``sum(row) == 1`` for probability vectors given by a user.
_SUM_TOL = 1e-6


# --------------------------------------------------------------------------------------
# Kernels.  Prior validation is assumed: C-contiguous float64 ``startprob`` (N,),
# ``band`` (N, 3), ``emis`` (N, Q); int64 ``seq`` with values in [0, Q).
# --------------------------------------------------------------------------------------

#: Normalised filtered probabilities below this are flushed to 0 in the scaled
#: forward pass, so that no kernel ever computes with subnormal numbers (each such
#: operation costs ~100 CPU cycles: without the flush one E-step on the pipeline's
#: data took 0.9 s instead of 0.04 s), and so that ``beta <= gamma / alpha`` stays
#: far from overflow.  The forward pass records in ``alpha`` what it flushed and
#: which zero cells are still reachable; the backward pass then measures the posterior mass
#: that the flush removed and sends the sequence to the extended-range kernels if it is
#: not negligible (see :func:`_scaled_loss_bound`).
_FLUSH = 1e-280

#: Bound on the relative error of ``P(O | lambda)`` (equivalently on the posterior
#: mass of the flushed cells) above which a sequence is redone in extended range.
_LOSS_TOL = 1e-12

#: Smallest positive double, 2**-1074: the absolute underflow error of one
#: floating-point product is at most half of it.
_TINY = 5e-324


@numba.njit(cache=True, nogil=True)
def _forward_scaled(startprob, band, emis, seq):
    """Scaled forward pass on the band (Rabiner's scaling) with a recorded flush.

    Returns ``alpha`` (T, N) and ``scale`` (T,), ``scale[t] = P(o_t | o_1..o_{t-1})``
    (the computed ``c_t``).  The recursion runs on two work rows; a normalised
    value below ``_FLUSH`` is set to 0 there, and ``alpha`` records each cell:

    * ``alpha[t, j] >= _FLUSH``: the filtered probability ``P(s_t = j | o_1..o_t)``
      (these rows sum to 1 up to the flushed mass);
    * ``0 < alpha[t, j] < _FLUSH``: the value that was flushed (``_TINY`` if a
      positive value underflowed to 0);
    * ``alpha[t, j] == -1``: reachable in exact arithmetic (a reachable
      predecessor through a nonzero ``a_ij b_j(o_t)``), but computed exactly 0
      because its predecessors were flushed; nothing was removed here;
    * ``alpha[t, j] == 0``: unreachable.

    If the sequence is impossible, ``scale[t] == 0`` from the first impossible
    frame on and the remaining rows of ``alpha`` are 0.
    """
    n = startprob.shape[0]
    t_len = seq.shape[0]
    alpha = np.zeros((t_len, n))
    scale = np.zeros(t_len)
    prev = np.zeros(n)
    cur = np.zeros(n)
    o = seq[0]
    c = 0.0
    for i in range(n):
        v = startprob[i] * emis[i, o]
        cur[i] = v
        c += v
    scale[0] = c
    if c <= 0.0:
        return alpha, scale
    for i in range(n):
        x = cur[i] / c
        if x >= _FLUSH:
            alpha[0, i] = x
            prev[i] = x
        else:
            prev[i] = 0.0
            if x > 0.0:
                alpha[0, i] = x
            elif startprob[i] > 0.0 and emis[i, o] > 0.0:
                alpha[0, i] = _TINY             # the product or the division underflowed
    for t in range(1, t_len):
        o = seq[t]
        c = 0.0
        for j in range(n):
            # predecessors of j in the band: j (d=0), j-1 (d=1), j-2 (d=2)
            v = prev[j] * band[j, 0]
            if j >= 1:
                v += prev[j - 1] * band[j - 1, 1]
            if j >= 2:
                v += prev[j - 2] * band[j - 2, 2]
            v *= emis[j, o]
            cur[j] = v
            c += v
        scale[t] = c
        if c <= 0.0:
            return alpha, scale
        for j in range(n):
            v = cur[j]
            x = v / c
            if x >= _FLUSH:
                alpha[t, j] = x
                cur[j] = x
                continue
            cur[j] = 0.0
            if x > 0.0:
                alpha[t, j] = x
            elif v > 0.0:                           # the division underflowed
                alpha[t, j] = _TINY
            elif emis[j, o] > 0.0:                  # exact 0: unreachable or behind a flush
                if ((prev[j] > 0.0 and band[j, 0] > 0.0)
                        or (j >= 1 and prev[j - 1] > 0.0 and band[j - 1, 1] > 0.0)
                        or (j >= 2 and prev[j - 2] > 0.0 and band[j - 2, 2] > 0.0)):
                    alpha[t, j] = _TINY             # a product underflowed
                elif ((alpha[t - 1, j] != 0.0 and band[j, 0] > 0.0)
                      or (j >= 1 and alpha[t - 1, j - 1] != 0.0 and band[j - 1, 1] > 0.0)
                      or (j >= 2 and alpha[t - 1, j - 2] != 0.0 and band[j - 2, 2] > 0.0)):
                    alpha[t, j] = -1.0
        tmp = prev
        prev = cur
        cur = tmp
    return alpha, scale


# The backward step sum_d a_{i,i+d} b_{i+d}(o) beta[i+d] is written out in each
# kernel below on purpose: factored into a shared @njit helper (inlined or not) it
# made the E-step 3.4x and the scored forward pass 5x slower (bench_hmm.py: 0.027 ->
# 0.091 s per Baum-Welch iteration, 0.021 -> 0.118 s per forward), measured 2026-12-12.
@numba.njit(cache=True)
def _backward_scaled(band, emis, seq, scale):
    """Scaled backward pass on the band, using the forward ``scale`` (T,).

    Returns ``beta`` (T, N) with ``beta[t, i] = P(o_{t+1}..o_T | s_t = i) /
    prod_{u > t} scale[u]``, so that ``alpha[t] * beta[t]`` is the posterior
    ``gamma_t``.  Requires all ``scale > 0``.  Plain (no flush, no guard), kept
    for the tests; the estimator uses the fused, guarded :func:`_accumulate_one`.
    """
    n = band.shape[0]
    t_len = seq.shape[0]
    beta = np.zeros((t_len, n))
    for i in range(n):
        beta[t_len - 1, i] = 1.0
    for t in range(t_len - 2, -1, -1):
        o = seq[t + 1]
        inv_c = 1.0 / scale[t + 1]
        for i in range(n):
            v = band[i, 0] * emis[i, o] * beta[t + 1, i]
            if i + 1 < n:
                v += band[i, 1] * emis[i + 1, o] * beta[t + 1, i + 1]
            if i + 2 < n:
                v += band[i, 2] * emis[i + 2, o] * beta[t + 1, i + 2]
            beta[t, i] = v * inv_c
    return beta


@numba.njit(cache=True, nogil=True)
def _scaled_loss_bound(band, emis, seq, alpha, scale):
    """Bound ``E`` on ``|P / P_scaled - 1|`` for the output of :func:`_forward_scaled`.

    Write the computed forward recursion as ``alpha_t = (M_t alpha_{t-1} - d_t) /
    c_t``, with ``d_t`` what the flush and underflow removed at frame ``t``, and
    ``beta_t`` the scaled backward variable built with the same ``c_t``.  Then
    ``G_t = alpha_t . beta_t`` obeys ``G_{t-1} - G_t = (d_t / c_t) . beta_t``
    exactly, ``G_{T-1} = 1`` and ``G_0 = P / P_scaled``: the relative error of the
    scaled likelihood (and the error of the posteriors) is ``sum_t (d_t / c_t) .
    beta_t``, the posterior mass of what was removed.  ``d_t / c_t`` is the
    flushed value ``0 < alpha[t, j] < _FLUSH``, plus at most ``u_t = 4 _TINY (1 +
    1/c_t)`` from product underflow in a cell with a positive computed
    predecessor, so the function returns ``E = sum_t sum_j (d_tj + u_t)
    beta_t(j)`` over the cells with ``alpha[t, j] > 0``.  The cells with
    ``alpha == -1`` remove nothing themselves, but their ``beta`` is needed for
    their predecessors'.

    In a left-right model the cells at the front of the filter fall below
    1e-280 on every ordinary sequence and are harmless (``E ~ 1e-50`` or far
    less), so a forward-only test (``alpha < 1e-290``) would flag everything; a
    cell left *behind* the filter matters when the later data favour it, and
    then its ``beta ~ gamma / alpha`` is astronomically large, which ``E`` sees.
    ``E`` is conservative: an overflowing ``beta`` (``gamma / alpha > 1e308``
    at a cell) flags the sequence even if that cell's posterior is negligible.

    ``beta`` of an unreachable cell (``alpha == 0``) is set to 0: it reaches a
    reachable predecessor only through a zero ``a_ij b_j(o)``, and would otherwise
    overflow (it grows by ``1 / c_t`` every frame) and give ``0 * inf = NaN``.
    Values of ``beta`` below ``_FLUSH`` are flushed too, which changes ``G`` by
    at most ``_FLUSH`` per cell.

    Returns ``E`` (``inf`` or NaN if some ``beta`` overflowed); stops as soon as
    ``E > _LOSS_TOL``.  Requires all ``scale > 0``.  Cost: about one forward pass.
    """
    n = band.shape[0]
    t_len = seq.shape[0]
    beta_next = np.empty(n)
    beta = np.empty(n)
    s_all = 0.0
    s_fl = 0.0
    for i in range(n):
        a = alpha[t_len - 1, i]
        beta_next[i] = 0.0 if a == 0.0 else 1.0
        if a > 0.0:
            s_all += 1.0
            if a < _FLUSH:
                s_fl += a
    bound = 4.0 * _TINY * (1.0 + 1.0 / scale[t_len - 1]) * s_all + s_fl
    for t in range(t_len - 2, -1, -1):
        o_next = seq[t + 1]
        inv_c = 1.0 / scale[t + 1]
        s_all = 0.0
        s_fl = 0.0
        for i in range(n):
            a = alpha[t, i]
            if a == 0.0:                                # unreachable
                beta[i] = 0.0
                continue
            v = band[i, 0] * emis[i, o_next] * beta_next[i]
            if i + 1 < n:
                v += band[i, 1] * emis[i + 1, o_next] * beta_next[i + 1]
            if i + 2 < n:
                v += band[i, 2] * emis[i + 2, o_next] * beta_next[i + 2]
            v *= inv_c
            if v < _FLUSH:
                v = 0.0
            beta[i] = v
            if a > 0.0:
                s_all += v
                if a < _FLUSH:
                    s_fl += a * v
        bound += 4.0 * _TINY * (1.0 + 1.0 / scale[t]) * s_all + s_fl
        if not bound <= _LOSS_TOL:
            return bound
        for i in range(n):
            beta_next[i] = beta[i]
    return bound


@numba.njit(cache=True, nogil=True)
def _viterbi_log(log_startprob, log_band, log_emis, seq, final_state=-1):
    """Viterbi on the band in log space (``-inf`` for zero probabilities).

    Returns the state path (T,) int64 and its joint log-probability
    ``log P(O, S* | lambda)``.  Ties go to the first maximum in the order
    ``j``, ``j - 1``, ``j - 2`` (stay before advancing), and at the last frame
    to the lowest state.  ``final_state >= 0`` makes the path end in that state
    (Rabiner's end-state constraint for left-right models) whenever it is
    reachable; otherwise the best final state is taken.
    """
    n = log_startprob.shape[0]
    t_len = seq.shape[0]
    delta = np.empty(n)
    new = np.empty(n)
    # back-pointers as the step d = j - predecessor in {0, 1, 2}: int8, (T, N) bytes
    psi = np.zeros((t_len, n), dtype=np.int8)
    o = seq[0]
    for i in range(n):
        delta[i] = log_startprob[i] + log_emis[i, o]
    for t in range(1, t_len):
        o = seq[t]
        for j in range(n):
            best = delta[j] + log_band[j, 0]
            arg = j
            if j >= 1:
                v = delta[j - 1] + log_band[j - 1, 1]
                if v > best:
                    best = v
                    arg = j - 1
            if j >= 2:
                v = delta[j - 2] + log_band[j - 2, 2]
                if v > best:
                    best = v
                    arg = j - 2
            new[j] = best + log_emis[j, o]
            psi[t, j] = j - arg
        for j in range(n):
            delta[j] = new[j]
    path = np.empty(t_len, dtype=np.int64)
    best = delta[0]
    arg = 0
    for i in range(1, n):
        if delta[i] > best:
            best = delta[i]
            arg = i
    if final_state >= 0 and delta[final_state] > -np.inf:
        best = delta[final_state]
        arg = final_state
    path[t_len - 1] = arg
    for t in range(t_len - 1, 0, -1):
        arg = arg - psi[t, arg]
        path[t - 1] = arg
    return path, best


@numba.njit(cache=True, nogil=True)
def _accumulate_one(startprob, band, emis, seq, start_counts, trans_counts, emis_counts):
    """Add one sequence's Baum-Welch expected counts in place (scaled, fast path).

    ``start_counts`` (N,) += gamma_1; ``trans_counts`` (N, 3) += sum_t xi_t in band
    form; ``emis_counts`` (N, Q) += sum_t gamma_t(i) [o_t = k].  The backward
    pass is fused with the accumulation, so only two beta rows are kept, and it
    accumulates the precision bound ``E`` of :func:`_scaled_loss_bound` (same
    recursion, same flush and guards; flushed cells add nothing to the counts).

    Returns ``(loglik, bound)``; ``loglik = -inf`` (nothing added, ``bound = 0``)
    if the sequence is impossible under the model.  If ``not bound <=
    _LOSS_TOL`` the scaled recursion has lost precision (in a left-right model a
    state left behind by the filter can fall to a relative probability below
    1e-300 and later carry the whole likelihood); the pass then stops early and
    both ``loglik`` and the partly added counts are meaningless: the caller
    zeroes them and redoes the sequence with :func:`_accumulate_one_ext`.
    """
    n = startprob.shape[0]
    t_len = seq.shape[0]
    alpha, scale = _forward_scaled(startprob, band, emis, seq)
    loglik = 0.0
    for t in range(t_len):
        if scale[t] <= 0.0:
            return -np.inf, 0.0
        loglik += np.log(scale[t])
    beta_next = np.empty(n)
    beta = np.empty(n)
    s_all = 0.0
    s_fl = 0.0
    o_last = seq[t_len - 1]
    for i in range(n):
        a = alpha[t_len - 1, i]
        beta_next[i] = 0.0 if a == 0.0 else 1.0
        if a > 0.0:
            s_all += 1.0
            if a < _FLUSH:
                s_fl += a
            else:
                emis_counts[i, o_last] += a
    bound = 4.0 * _TINY * (1.0 + 1.0 / scale[t_len - 1]) * s_all + s_fl
    for t in range(t_len - 2, -1, -1):
        o_next = seq[t + 1]
        o = seq[t]
        inv_c = 1.0 / scale[t + 1]
        s_all = 0.0
        s_fl = 0.0
        for i in range(n):
            al = alpha[t, i]
            if al >= _FLUSH:
                a = al * inv_c
                w0 = band[i, 0] * emis[i, o_next] * beta_next[i]
                v = w0
                trans_counts[i, 0] += a * w0
                if i + 1 < n:
                    w1 = band[i, 1] * emis[i + 1, o_next] * beta_next[i + 1]
                    v += w1
                    trans_counts[i, 1] += a * w1
                if i + 2 < n:
                    w2 = band[i, 2] * emis[i + 2, o_next] * beta_next[i + 2]
                    v += w2
                    trans_counts[i, 2] += a * w2
                v *= inv_c
                if v < _FLUSH:
                    v = 0.0
                beta[i] = v
                s_all += v
                emis_counts[i, o] += al * v
                continue
            if al == 0.0:               # unreachable: see _scaled_loss_bound
                beta[i] = 0.0
                continue
            v = band[i, 0] * emis[i, o_next] * beta_next[i]
            if i + 1 < n:
                v += band[i, 1] * emis[i + 1, o_next] * beta_next[i + 1]
            if i + 2 < n:
                v += band[i, 2] * emis[i + 2, o_next] * beta_next[i + 2]
            v *= inv_c
            if v < _FLUSH:
                v = 0.0
            beta[i] = v
            if al > 0.0:                # flushed: weigh what was removed
                s_all += v
                s_fl += al * v
        bound += 4.0 * _TINY * (1.0 + 1.0 / scale[t]) * s_all + s_fl
        if not bound <= _LOSS_TOL:
            return loglik, bound
        for i in range(n):
            beta_next[i] = beta[i]
    for i in range(n):
        if alpha[0, i] >= _FLUSH:
            start_counts[i] += alpha[0, i] * beta_next[i]
    return loglik, bound


# --------------------------------------------------------------------------------------
# Extended-range kernels: the exact fallback when the scaled pass loses precision.
#
# Every forward and backward variable is a pair ``(m, k)`` standing for ``m * S**k``
# with ``S = 2**-256`` and ``m`` in ``[S, 1)`` (or ``m = 0``): a double with an extra
# integer exponent, the scaling trick of phylogenetic likelihood codes.  A state left
# behind by the filter is then kept at 1e-5000 or 1e-500000 of the filter's mass as
# exactly as any other, so nothing is ever flushed and no bound is needed.  Products
# of two or three mantissas stay above ``S**3 ~ 6e-232`` and are renormalised at once,
# so no subnormal number ever occurs; a sum drops a term only when it is below
# ``S = 8.6e-78`` of another (rounding).  Measured on the pipeline's sequences (paper
# size and 1M frames, ``N_s`` 97-128): 2.9-3.6x the cost of the scaled E-step, against
# 5.8-7.4x for the log-space kernels they replace, whose counts were also off by up to
# 4.6e-7 relative (rounding of ``exp(log alpha + log beta - log P)`` with ``|log P| ~
# 6e5``); these agree with the scaled kernel to 2e-13 where both apply.
# --------------------------------------------------------------------------------------

#: One level of the extended exponent: ``(m, k)`` is ``m * _S**k``.
_S = 2.0 ** -256
_INV_S = 2.0 ** 256
_LOG_S = -256.0 * np.log(2.0)
#: "no term" marker for a level.
_NO_LEVEL = 1 << 60


@numba.njit(cache=True)
def _norm(x, k):
    """``(x, k)`` with ``x > 0`` -> ``(m, k')``, ``x S**k == m S**k'``, ``S <= m < 1``."""
    while x < _S:
        x *= _INV_S
        k += 1
    while x >= 1.0:
        x *= _S
        k -= 1
    return x, k


@numba.njit(cache=True)
def _add3(x0, k0, x1, k1, x2, k2):
    """Sum of up to three normalised terms (``x == 0``: absent) as ``(sum, level)``.

    ``sum`` is relative to the lowest level present (the largest terms); a term two
    or more levels above it is below ``S`` of it and dropped.  ``(0.0, 0)`` if all
    three are absent.
    """
    kmin = _NO_LEVEL
    if x0 > 0.0:
        kmin = k0
    if x1 > 0.0 and k1 < kmin:
        kmin = k1
    if x2 > 0.0 and k2 < kmin:
        kmin = k2
    if kmin == _NO_LEVEL:
        return 0.0, 0
    v = 0.0
    if x0 > 0.0:
        v += x0 if k0 == kmin else (x0 * _S if k0 == kmin + 1 else 0.0)
    if x1 > 0.0:
        v += x1 if k1 == kmin else (x1 * _S if k1 == kmin + 1 else 0.0)
    if x2 > 0.0:
        v += x2 if k2 == kmin else (x2 * _S if k2 == kmin + 1 else 0.0)
    return v, kmin


@numba.njit(cache=True)
def _value(x, k):
    """``x * S**k`` as a plain double, for ``0 <= x < 1/S`` and a result <= about 1.

    Results below about 1e-300, and any ``x`` below 1e-290 (then the result is below
    ``1e-290 / S**2 ~ 1e-136``: only the backward pass's unnormalised products of
    three or four mantissas get there, with parameters near 1e-77), are returned as
    0 without forming them, so no subnormal number is ever computed.
    """
    if x < 1e-290:
        return 0.0
    while k < 0:
        x *= _INV_S
        k += 1
    if k == 0:
        return x
    if k == 1:
        return x * _S if x > 1e-222 else 0.0
    if k == 2:
        return x * (_S * _S) if x > 1e-145 else 0.0
    return 0.0


def _split(x):
    """``x >= 0`` (any shape) -> mantissas ``m`` in ``[S, 1)`` or 0, and levels ``k``.

    Exact (a power-of-two rescaling): ``x = frac * 2**e`` with ``frac`` in ``[1/2,
    1)``, so ``k = floor(-e / 256)`` puts ``m = x * 2**(256 k)`` in ``[S, 1)``.
    """
    x = np.asarray(x, dtype=float)
    e = np.frexp(x)[1].astype(np.int64)
    k = np.where(x > 0.0, (-e) // 256, 0)
    return np.ascontiguousarray(np.ldexp(x, (256 * k).astype(np.int32))), k


def _forward_ext(startprob, band, emis, seq):
    """Forward filter in extended range: exact for any dynamic range.

    The filtered probabilities ``P(s_t = j | o_1..o_t)`` are ``am[t, j] *
    S**ak[t, j]`` (each row sums to 1, so ``ak >= -1``, and -1 only for a value
    of exactly 1); ``log_c[t] = log P(o_t | o_1..o_{t-1})``, so ``log P(O |
    lambda) = sum_t log_c[t]``.  From the first impossible frame on ``log_c`` is
    ``-inf`` and the rest of the arrays 0.

    Returns ``am`` (T, N) float64, ``ak`` (T, N) int32, ``log_c`` (T,).
    """
    return _forward_ext_kernel(startprob, *_split(band), *_split(emis), seq)


@numba.njit(cache=True, nogil=True)
def _forward_ext_kernel(startprob, bm, bk, em, ek, seq):
    """:func:`_forward_ext` on the split parameters (``band = bm S**bk``, ``emis = em S**ek``)."""
    n = startprob.shape[0]
    t_len = seq.shape[0]
    am = np.zeros((t_len, n))
    ak = np.zeros((t_len, n), dtype=np.int32)
    log_c = np.zeros(t_len)
    vm = np.zeros(n)
    vk = np.zeros(n, dtype=np.int64)
    o = seq[0]
    for i in range(n):
        x = startprob[i] * em[i, o]
        if x > 0.0:
            vm[i], vk[i] = _norm(x, ek[i, o])
    for t in range(t_len):
        if t > 0:
            o = seq[t]
            for j in range(n):
                vm[j] = 0.0
                e = em[j, o]
                if e == 0.0:
                    continue
                # predecessors of j in the band: j (d = 0), j - 1 (d = 1), j - 2 (d = 2);
                # products of two mantissas lie in [S**2, 1), so terms at one level add
                # as they are (the usual case) and only mixed levels need _add3.  This
                # fast path is written out here and in _backward_ext_kernel on purpose:
                # moved into _add3 (plain or inline="always") the extended-range E-step
                # took 4.2-4.7 s instead of 4.0-4.1 s on the 1M-frame sequences
                # (2026-12-15, same minutes, same results to the bit)
                x0 = am[t - 1, j] * bm[j, 0]
                k0 = ak[t - 1, j] + bk[j, 0]
                x1 = 0.0
                k1 = k0
                if j >= 1:
                    x1 = am[t - 1, j - 1] * bm[j - 1, 1]
                    k1 = ak[t - 1, j - 1] + bk[j - 1, 1]
                x2 = 0.0
                k2 = k0
                if j >= 2:
                    x2 = am[t - 1, j - 2] * bm[j - 2, 2]
                    k2 = ak[t - 1, j - 2] + bk[j - 2, 2]
                if x0 > 0.0 and (x1 == 0.0 or k1 == k0) and (x2 == 0.0 or k2 == k0):
                    vm[j], vk[j] = _norm((x0 + x1 + x2) * e, k0 + ek[j, o])
                    continue
                if x0 > 0.0:
                    x0, k0 = _norm(x0, k0)
                if x1 > 0.0:
                    x1, k1 = _norm(x1, k1)
                if x2 > 0.0:
                    x2, k2 = _norm(x2, k2)
                v, kk = _add3(x0, k0, x1, k1, x2, k2)
                if v > 0.0:
                    vm[j], vk[j] = _norm(v * e, kk + ek[j, o])
        # c_t: the sum relative to the lowest level present; then normalise
        kmin = _NO_LEVEL
        for j in range(n):
            if vm[j] > 0.0 and vk[j] < kmin:
                kmin = vk[j]
        if kmin == _NO_LEVEL:
            for u in range(t, t_len):
                log_c[u] = -np.inf
            return am, ak, log_c
        c = 0.0
        for j in range(n):
            if vm[j] > 0.0:
                c += _value(vm[j], vk[j] - kmin)
        log_c[t] = np.log(c) + kmin * _LOG_S
        inv = 1.0 / c
        for j in range(n):
            if vm[j] > 0.0:
                am[t, j], ak[t, j] = _norm(vm[j] * inv, vk[j] - kmin)
    return am, ak, log_c


def _accumulate_one_ext(startprob, band, emis, seq, start_counts, trans_counts, emis_counts):
    """Extended-range version of :func:`_accumulate_one`; returns ``log P(O | lambda)``.

    The forward variables come from :func:`_forward_ext`; the scaled backward
    variable ``beta_t(i) = P(o_{t+1}..o_T | s_t = i) / prod_{u > t} c_u`` is kept
    as ``(m, k)`` too (any sign of ``k``: it is huge exactly where the filter left a
    state behind), and ``xi_t(i, d) = alpha_t(i) a_{i,i+d} b_{i+d}(o_{t+1})
    beta_{t+1}(i+d) / c_{t+1}`` is formed from the pairs, ``gamma_t(i) = sum_d
    xi_t(i, d)`` (``t < T``).  Exact whatever the dynamic range (a posterior below
    ``S**2 ~ 7e-155``, or with extreme parameters below 1e-136, may be dropped).  Adds nothing and returns ``-inf`` if the
    sequence is impossible.
    """
    bm, bk = _split(band)
    em, ek = _split(emis)
    am, ak, log_c = _forward_ext_kernel(startprob, bm, bk, em, ek, seq)
    loglik = float(np.sum(log_c))
    if loglik == -np.inf:
        return loglik
    _backward_ext_kernel(bm, bk, em, ek, seq, am, ak, log_c, start_counts, trans_counts,
                         emis_counts)
    return loglik


@numba.njit(cache=True, nogil=True)
def _backward_ext_kernel(bm, bk, em, ek, seq, am, ak, log_c, start_counts, trans_counts,
                         emis_counts):
    """The backward pass and the counts of :func:`_accumulate_one_ext` (adds in place)."""
    n = am.shape[1]
    t_len = seq.shape[0]
    nm = np.ones(n)                         # beta_{t+1} as (nm, nk); beta_T = 1
    nk = np.zeros(n, dtype=np.int64)
    cm = np.zeros(n)
    ck = np.zeros(n, dtype=np.int64)
    o_last = seq[t_len - 1]
    for i in range(n):
        if am[t_len - 1, i] > 0.0:
            emis_counts[i, o_last] += _value(am[t_len - 1, i], ak[t_len - 1, i])
    for t in range(t_len - 2, -1, -1):
        o_next = seq[t + 1]
        o = seq[t]
        # c_{t+1} = exp(log_c) = (1 / inv_c) * S**lev, 1 <= inv_c < 1/S
        lev = int(np.floor(log_c[t + 1] / _LOG_S))
        inv_c = 1.0 / np.exp(log_c[t + 1] - lev * _LOG_S)
        for i in range(n):
            cm[i] = 0.0
            ck[i] = 0
            y0 = bm[i, 0] * em[i, o_next] * nm[i]
            q0 = bk[i, 0] + ek[i, o_next] + nk[i]
            y1 = 0.0
            q1 = q0
            if i + 1 < n:
                y1 = bm[i, 1] * em[i + 1, o_next] * nm[i + 1]
                q1 = bk[i, 1] + ek[i + 1, o_next] + nk[i + 1]
            y2 = 0.0
            q2 = q0
            if i + 2 < n:
                y2 = bm[i, 2] * em[i + 2, o_next] * nm[i + 2]
                q2 = bk[i, 2] + ek[i + 2, o_next] + nk[i + 2]
            # products of three mantissas lie in [S**3, 1): one level adds as it is
            if y0 > 0.0 and (y1 == 0.0 or q1 == q0) and (y2 == 0.0 or q2 == q0):
                v, kk = y0 + y1 + y2, q0
            else:
                if y0 > 0.0:
                    y0, q0 = _norm(y0, q0)
                if y1 > 0.0:
                    y1, q1 = _norm(y1, q1)
                if y2 > 0.0:
                    y2, q2 = _norm(y2, q2)
                v, kk = _add3(y0, q0, y1, q1, y2, q2)
            if v == 0.0:
                continue
            cm[i], ck[i] = _norm(v * inv_c, kk - lev)
            a = am[t, i]
            if a > 0.0:
                g = a * inv_c                  # xi_t(i, d) = g y_d S**(ak + q_d - lev)
                base = ak[t, i] - lev
                x0 = _value(g * y0, base + q0) if y0 > 0.0 else 0.0
                x1 = _value(g * y1, base + q1) if y1 > 0.0 else 0.0
                x2 = _value(g * y2, base + q2) if y2 > 0.0 else 0.0
                trans_counts[i, 0] += x0
                trans_counts[i, 1] += x1
                trans_counts[i, 2] += x2
                emis_counts[i, o] += x0 + x1 + x2
        for i in range(n):
            nm[i] = cm[i]
            nk[i] = ck[i]
    for i in range(n):
        if am[0, i] > 0.0 and nm[i] > 0.0:
            start_counts[i] += _value(am[0, i] * nm[i], ak[0, i] + nk[i])


def _accumulate_many(startprob, band, emis, seqs, offsets):
    """Expected counts of every sequence; ``seqs`` concatenated, ``offsets`` (M+1,).

    Each sequence goes through the scaled :func:`_accumulate_one`; if that flags
    precision loss, its counts are discarded and it is redone by the extended-range
    :func:`_accumulate_one_ext`.  (Sending the sequences flagged in the two
    previous iterations straight to the fallback was measured slower at 2M frames,
    65 s against 53 s of Baum-Welch: there the flagged set changes between
    iterations.  At 1M frames it settles on two sequences, whose failed scaled
    passes such a hint would spare.)  Returns per-sequence counts
    ``start`` (M, N), ``trans`` (M, N, 3), ``emis`` (M, N, Q), log-likelihoods (M,)
    and ``used_ext`` (M,) bool; the caller sums over M.

    A Python loop over numba kernels that release the GIL: the loop costs a few
    microseconds per sequence, and a jitted driver cost 1.3 s more to compile on
    the first run (measured 2026-12-15).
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


# Serial drivers, and threaded ones that run one sequence per task on a thread per
# core (the kernels release the GIL).  Measured on 2 cores on the pipeline's real
# sequences (107 states, Q = 256, 12 x 4403-6874 frames, first E-step with 5
# sequences redone by the fallback): serial 0.244 s, numba prange 0.218 s, threads
# 0.123 s.  prange gained little (0.97-1.4x) because the per-sequence work is uneven
# and allocation-heavy; a pool of threads balances the slow fallback sequences.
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


def _accumulate_many_parallel(startprob, band, emis, seqs, offsets):
    """:func:`_accumulate_many` with one thread per core."""
    return _threaded(_accumulate_many, startprob, band, emis, seqs, offsets)


def _forward_many_parallel(startprob, band, emis, seqs, offsets):
    """:func:`_forward_many` with one thread per core."""
    return _threaded(_forward_many, startprob, band, emis, seqs, offsets)


#: Total number of frames above which the threaded drivers are used.
_PARALLEL_MIN_FRAMES = 20000


# --------------------------------------------------------------------------------------
# Dense NumPy references (log space), used by the tests as oracles.
# --------------------------------------------------------------------------------------

def _log(x):
    with np.errstate(divide="ignore"):
        return np.log(x)


def _logsumexp(x, axis):
    """``log(sum(exp(x), axis))`` with ``-inf`` for all-``-inf`` slices (cheaper than scipy's
    for the many tiny calls of the references)."""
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


# --------------------------------------------------------------------------------------
# Validation and conversions.
# --------------------------------------------------------------------------------------

def dense_to_band(transmat: ArrayLike) -> np.ndarray:
    """Band form (N_s, 3) of a dense Bakis transition matrix (N_s, N_s).

    ``band[i, d] = a_{i, i+d}`` for ``d = 0, 1, 2``; entries past the last state
    are 0.  Raises ``ValueError`` naming the first entry with mass outside the band.
    """
    a = check_array(transmat, "transmat", ndim=2)
    n = a.shape[0]
    if a.shape != (n, n):
        raise ValueError(f"transmat should be square (N_s, N_s), got shape {a.shape}.")
    i_idx, j_idx = np.nonzero(a)
    bad = (j_idx < i_idx) | (j_idx > i_idx + 2)
    if bad.any():
        i, j = int(i_idx[bad][0]), int(j_idx[bad][0])
        raise ValueError(
            f"transmat[{i}, {j}]={float(a[i, j])} is outside the Bakis band: only "
            f"transmat[i, i], transmat[i, i+1] and transmat[i, i+2] may be nonzero "
            f"({int(bad.sum())} entries outside the band).")
    band = np.zeros((n, 3))
    for d in range(3):
        idx = np.arange(n - d)
        band[idx, d] = a[idx, idx + d]
    return band


def band_to_dense(band: ArrayLike) -> np.ndarray:
    """Dense (N_s, N_s) transition matrix from its band form (N_s, 3); zeros elsewhere."""
    b = check_array(band, "band", ndim=2)
    if b.shape[1] != 3:
        raise ValueError(f"band should have shape (N_s, 3), got shape {b.shape}.")
    n = b.shape[0]
    a = np.zeros((n, n))
    for d in range(3):
        idx = np.arange(n - d)
        a[idx, idx + d] = b[idx, d]
    return a


def _check_stochastic(x, name, shape):
    """Nonnegative array of ``shape`` whose last axis sums to 1."""
    arr = check_array(x, name, ndim=len(shape))
    if arr.shape != shape:
        raise ValueError(f"{name} should have shape {shape}, got shape {arr.shape}.")
    if (arr < 0).any():
        idx = tuple(int(v) for v in np.argwhere(arr < 0)[0])
        raise ValueError(f"{name} should be nonnegative, got {name}"
                         f"[{', '.join(map(str, idx))}]={float(arr[idx])}.")
    sums = arr.sum(axis=-1)
    off = np.abs(sums - 1.0) > _SUM_TOL
    if np.any(off):
        if arr.ndim == 1:
            raise ValueError(f"{name} should sum to 1, got sum {float(sums)!r}.")
        row = int(np.argmax(off))
        raise ValueError(f"each row of {name} should sum to 1, got row {row} "
                         f"summing to {float(sums[row])!r}.")
    return arr


def _check_params(startprob, transmat, emissionprob):
    """Validate lambda; return C-contiguous (startprob, band, emissionprob)."""
    e = check_array(emissionprob, "emissionprob", ndim=2)
    n, q = e.shape
    if n < 1 or q < 1:
        raise ValueError(f"emissionprob should have shape (N_s, Q) with N_s, Q >= 1, "
                         f"got shape {e.shape}.")
    e = _check_stochastic(e, "emissionprob", (n, q))
    s = _check_stochastic(startprob, "startprob", (n,))
    a = check_array(transmat, "transmat", ndim=2)
    if a.shape != (n, n):
        raise ValueError(f"transmat should have shape ({n}, {n}) to match emissionprob "
                         f"with N_s={n} states, got shape {a.shape}.")
    a = _check_stochastic(a, "transmat", (n, n))
    band = dense_to_band(a)
    return s, band, e


def _check_sequence(seq, name, n_symbols):
    """One observation sequence as a C-contiguous int64 array (T,), T >= 1."""
    arr = np.asarray(seq)
    if arr.ndim != 1:
        raise ValueError(f"{name} should be a 1-D array of symbols, got shape {arr.shape}.")
    if arr.shape[0] < 1:
        raise ValueError(f"{name} should contain at least 1 symbol, got an empty array.")
    if not (np.issubdtype(arr.dtype, np.integer) and arr.dtype != np.bool_):
        raise TypeError(f"{name} should contain integer symbols, got dtype {arr.dtype}.")
    bad = (arr < 0) | (arr >= n_symbols)
    if bad.any():
        t = int(np.argmax(bad))
        raise ValueError(f"{name}[{t}]={int(arr[t])} should be in [0, {n_symbols}) "
                         f"(n_symbols={n_symbols}).")
    return np.ascontiguousarray(arr, dtype=np.int64)


def _check_sequences(sequences, n_symbols):
    """List of sequences -> (list of int64 arrays, concatenation, offsets (M+1,))."""
    if isinstance(sequences, np.ndarray) and sequences.ndim == 1 \
            and sequences.dtype != object:
        raise TypeError(
            f"sequences should be a list of 1-D integer arrays, got a single 1-D array "
            f"of shape {sequences.shape}; wrap it in a list: [sequence].")
    if isinstance(sequences, (str, bytes)) or not isinstance(sequences, (Sequence, np.ndarray)):
        raise TypeError(f"sequences should be a list of 1-D integer arrays, got "
                        f"{type(sequences).__name__}.")
    if len(sequences) < 1:
        raise ValueError("sequences should contain at least 1 sequence, got 0.")
    seqs = [_check_sequence(s, f"sequences[{m}]", n_symbols) for m, s in enumerate(sequences)]
    offsets = np.zeros(len(seqs) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(s) for s in seqs])
    return seqs, np.concatenate(seqs), offsets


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


#: Most frames per group of sequences in :func:`_expected_counts` (a long sequence
#: is a group of its own).
_GROUP_FRAMES = 20000


# --------------------------------------------------------------------------------------
# Public functions.
# --------------------------------------------------------------------------------------

def bakis_init_from_durations(durations: ArrayLike, symbol_counts: ArrayLike, *,
                              emission_pseudocount: float = 1e-3):
    """Initial Bakis parameters from state durations (paper Section III-A).

    For state ``i`` with duration ``tau_i`` (in frames) in the selected
    demonstration ``X_delta``::

        a_ii      = (1 - 1/tau_i)   / Z_i
        a_{i,i+1} = (1/tau_i)       / Z_i
        a_{i,i+2} = (1/(4 tau_i))   / Z_i
        b_i(k)    = (n_ik + c) / (sum_k n_ik + Q c)
        pi        = [1, 0, ..., 0]

    ``Z_i`` normalises row ``i`` over the entries that exist: row ``N_s - 2`` has
    no ``a_{i,i+2}``, and the last state is absorbing (``a_{N_s N_s} = 1``).

    Parameters
    ----------
    durations : array_like of int, shape (N_s,)
        ``tau_i >= 1``.  A duration of 1 would give ``a_ii = 0``, which
        Baum-Welch can never make nonzero, so ``max(tau_i, 2)`` is used in the
        transition formulas (only there).
    symbol_counts : array_like, shape (N_s, Q)
        Nonnegative ``n_ik = n_{i,delta}(q_k)``, the number of times symbol ``k``
        is observed in state ``i`` of ``O_delta``.  The paper divides by
        ``tau_i``; we divide by the row sum ``sum_k n_ik``, which equals ``tau_i``
        when the counts come from the same segmentation as the durations, and
        keeps the row stochastic otherwise (e.g. counts pooled over several
        demonstrations).
    emission_pseudocount : float, default 1e-3
        ``c >= 0`` added to every count, so a symbol never seen in state ``i``
        (or never seen at all) keeps a small nonzero probability.

    Returns
    -------
    startprob : ndarray, shape (N_s,)
    transmat : ndarray, shape (N_s, N_s)
        Dense, exactly zero outside the band.
    emissionprob : ndarray, shape (N_s, Q)

    Examples
    --------
    >>> pi, a, b = bakis_init_from_durations([4, 1, 3], [[3, 1], [0, 1], [1, 2]],
    ...                                      emission_pseudocount=0.0)
    >>> a[0] * (1 + 1 / 16)          # (1 - 1/4, 1/4, 1/16)
    array([0.75  , 0.25  , 0.0625])
    >>> a[1], a[2]                   # tau = 1 -> 2; last rows renormalised
    (array([0. , 0.5, 0.5]), array([0., 0., 1.]))
    """
    tau = np.asarray(durations)
    if tau.ndim != 1 or tau.shape[0] < 1:
        raise ValueError(f"durations should be a 1-D array of length N_s >= 1, got shape "
                         f"{tau.shape}.")
    if not np.issubdtype(tau.dtype, np.integer):
        tau_f = check_array(tau, "durations", ndim=1)
        if np.any(tau_f != np.round(tau_f)):
            raise TypeError(f"durations should be integers (frames), got {tau.tolist()}.")
        tau = tau_f.astype(np.int64)
    if (tau < 1).any():
        i = int(np.argmax(tau < 1))
        raise ValueError(f"durations[{i}]={int(tau[i])} should be >= 1.")
    n = tau.shape[0]
    counts = check_array(symbol_counts, "symbol_counts", ndim=2)
    if counts.shape[0] != n or counts.shape[1] < 1:
        raise ValueError(f"symbol_counts should have shape (N_s, Q) = ({n}, Q) to match "
                         f"durations, got shape {counts.shape}.")
    if (counts < 0).any():
        i, k = (int(v) for v in np.argwhere(counts < 0)[0])
        raise ValueError(f"symbol_counts should be nonnegative, got symbol_counts[{i}, {k}]"
                         f"={float(counts[i, k])}.")
    c = check_float(emission_pseudocount, "emission_pseudocount", min_value=0.0)

    t = np.maximum(tau, 2).astype(np.float64)
    band = np.stack([1.0 - 1.0 / t, 1.0 / t, 1.0 / (4.0 * t)], axis=1)
    band[n - 1, 1:] = 0.0
    if n >= 2:
        band[n - 2, 2] = 0.0
    band[n - 1, 0] = 1.0
    band /= band.sum(axis=1, keepdims=True)
    transmat = band_to_dense(band)

    num = counts + c
    den = num.sum(axis=1, keepdims=True)
    if (den <= 0).any():
        i = int(np.argmax(den[:, 0] <= 0))
        raise ValueError(f"symbol_counts[{i}] is all zero and emission_pseudocount=0, so "
                         f"state {i} would have no emission distribution; use "
                         f"emission_pseudocount > 0.")
    emissionprob = num / den
    startprob = np.zeros(n)
    startprob[0] = 1.0
    return startprob, transmat, emissionprob


def forward_log_likelihood(startprob: ArrayLike, transmat: ArrayLike,
                           emissionprob: ArrayLike, sequence: ArrayLike) -> float:
    """``log P(O | lambda)`` by the scaled forward recursion on the band.

    ``alpha_1(i) = pi_i b_i(o_1)``, ``alpha_{t+1}(j) = sum_{i=j-2}^{j} alpha_t(i)
    a_ij b_j(o_{t+1})``; each step is normalised by ``c_t = sum_j alpha_t(j)``
    and ``log P(O | lambda) = sum_t log c_t`` (Rabiner's scaling), so long
    sequences do not underflow.  A backward check bounds the error that
    underflow of a state's *relative* probability can cause (a left-right filter
    can leave behind, below 1e-308, the state that later carries the whole
    likelihood); if the bound exceeds 1e-12 the sequence is recomputed by the
    extended-range forward recursion (:func:`_forward_ext`), so the result is
    exact either way.

    Parameters
    ----------
    startprob : array_like, shape (N_s,)
    transmat : array_like, shape (N_s, N_s)
        Dense Bakis matrix; mass outside ``i -> i, i+1, i+2`` raises ``ValueError``.
    emissionprob : array_like, shape (N_s, Q)
    sequence : array_like of int, shape (T,)
        Symbols in ``[0, Q)``.

    Returns
    -------
    float
        ``-inf`` if the sequence is impossible under the model.
    """
    s, band, e = _check_params(startprob, transmat, emissionprob)
    seq = _check_sequence(sequence, "sequence", e.shape[1])
    offsets = np.array([0, seq.shape[0]], dtype=np.int64)
    return float(_forward_many(s, band, e, seq, offsets)[0][0])


def viterbi(startprob: ArrayLike, transmat: ArrayLike, emissionprob: ArrayLike,
            sequence: ArrayLike):
    """Most likely state path (Viterbi, in log space on the band).

    Parameters
    ----------
    startprob, transmat, emissionprob : array_like
        As in :func:`forward_log_likelihood`.
    sequence : array_like of int, shape (T,)

    Returns
    -------
    path : ndarray of int64, shape (T,)
        ``S* = argmax_S P(O, S | lambda)``; among equal scores the predecessor
        order is ``j`` (stay), ``j - 1``, ``j - 2``.
    log_prob : float
        ``log P(O, S* | lambda)``.

    Raises
    ------
    InputError
        If the sequence is impossible under the model (no path has nonzero probability).
    """
    s, band, e = _check_params(startprob, transmat, emissionprob)
    seq = _check_sequence(sequence, "sequence", e.shape[1])
    return _viterbi_checked(s, band, e, seq, "sequence")


def _viterbi_checked(s, band, e, seq, name):
    path, logp = _viterbi_log(_log(s), _log(band), _log(e), seq, -1)
    if not np.isfinite(logp):
        raise InputError(f"{name} (length {seq.shape[0]}) has zero probability under the "
                         f"model: no state path can emit it.")
    return path, float(logp)


def _mstep_emissions(counts, previous, floor):
    """Emission M-step with a floor: rows (N_s, Q) maximising sum_k n_ik log b_ik.

    Maximises the expected complete-data log-likelihood subject to ``b_ik >=
    floor`` and ``sum_k b_ik = 1`` (exact KKT solution ``b_ik = max(floor,
    n_ik / lambda_i)``), so EM stays monotone, unlike clipping and renormalising.
    Rows with no expected occupancy keep ``previous``.
    """
    n, q = counts.shape
    out = previous.copy()
    occupied = counts.sum(axis=1) > 0
    c = counts[occupied]
    if floor <= 0.0:
        out[occupied] = c / c.sum(axis=1, keepdims=True)
        return out
    free = c > 0                    # entries not clamped at the floor
    for _ in range(q + 1):
        lam = (c * free).sum(axis=1) / (1.0 - floor * (q - free.sum(axis=1)))
        new_free = free & (c > floor * lam[:, None])
        if np.array_equal(new_free, free):
            break
        free = new_free
    b = np.where(free, c / lam[:, None], floor)
    out[occupied] = b / b.sum(axis=1, keepdims=True)   # removes rounding only
    return out


def _floor_emissions(emis, floor):
    """Project given emissions onto the floored set (same KKT rule, n = b)."""
    if floor <= 0.0 or (emis >= floor).all():
        return emis
    return _mstep_emissions(emis, emis, floor)


# --------------------------------------------------------------------------------------
# Estimator.
# --------------------------------------------------------------------------------------

class BakisHMM:
    """Discrete left-right Bakis HMM trained by Baum-Welch (paper Section III-B).

    Parameters
    ----------
    n_states : int
        ``N_s >= 1``.
    n_symbols : int
        ``Q >= 1``, the codebook size.
    n_iter : int, default 100
        Maximum number of EM iterations.
    tol : float, default 1e-4
        Convergence threshold of Murphy's HMM toolbox (``em_converged``), which
        the paper used: stop when ``|L - L_prev| / ((|L| + |L_prev| + eps) / 2)
        < tol``, with ``L`` the total log-likelihood of all sequences.
    emission_floor : float, default 1e-6
        Lower bound on every re-estimated ``b_i(k)``, ``0 <= floor < 1/Q``, so
        that an unseen symbol never scores ``-inf``.  The M-step maximises under
        this constraint (see :func:`_mstep_emissions`), which keeps EM monotone.
        Initial emissions below the floor are projected onto it before the
        first iteration.  Use 0 for plain maximum likelihood (as hmmlearn).

    Attributes
    ----------
    startprob_ : ndarray, shape (N_s,)
    band_ : ndarray, shape (N_s, 3)
        The transitions in band form, ``band_[i, d] = a_{i, i+d}``: what is stored.
    transmat_ : ndarray, shape (N_s, N_s)
        Dense view of ``band_`` (a property; exactly zero outside ``i -> i, i+1,
        i+2``), for plots and small models.
    emissionprob_ : ndarray, shape (N_s, Q)
    log_likelihood_history_ : list of float
        Total ``sum_m log P(O_m | lambda)`` of the parameters entering each
        iteration (as hmmlearn's monitor and Murphy's ``LL``); non-decreasing.
    n_fallback_history_ : list of int
        For each iteration, how many sequences went through the extended-range
        kernels: flagged for precision loss by the scaled E-step in this iteration
        or an earlier one (diagnostic; usually 0 or a few long sequences).
    n_iter_ : int
        Number of re-estimations performed.
    converged_ : bool
        Whether the ``tol`` rule was met before ``n_iter``.
    """

    def __init__(self, n_states, n_symbols, *, n_iter=100, tol=1e-4, emission_floor=1e-6):
        self.n_states = n_states
        self.n_symbols = n_symbols
        self.n_iter = n_iter
        self.tol = tol
        self.emission_floor = emission_floor

    def _check_hyper(self):
        n = check_int(self.n_states, "n_states", min_value=1)
        q = check_int(self.n_symbols, "n_symbols", min_value=1)
        n_iter = check_int(self.n_iter, "n_iter", min_value=1)
        tol = check_float(self.tol, "tol", min_value=0.0)
        floor = check_float(self.emission_floor, "emission_floor", min_value=0.0,
                            max_value=1.0 / q, max_inclusive=False)
        return n, q, n_iter, tol, floor

    def _default_init(self, seqs, n, q):
        """Uniform-ish Bakis init: split every sequence into N_s equal segments."""
        counts = np.zeros((n, q))
        for s in seqs:
            states = (np.arange(len(s)) * n) // len(s)
            np.add.at(counts, (states, s), 1.0)
        mean_len = np.mean([len(s) for s in seqs])
        durations = np.full(n, max(int(round(mean_len / n)), 1))
        return bakis_init_from_durations(durations, counts, emission_pseudocount=1.0)

    def fit(self, sequences, *, startprob=None, transmat=None, emissionprob=None):
        """Baum-Welch on all sequences.

        Parameters
        ----------
        sequences : list of array_like of int, each shape (N_m,)
            Symbols in ``[0, n_symbols)``.
        startprob, transmat, emissionprob : array_like, optional
            Initial ``lambda``, all three or none; shapes (N_s,), (N_s, N_s) Bakis,
            (N_s, Q).  Usually from :func:`bakis_init_from_durations`.  If omitted,
            each sequence is cut into ``N_s`` equal segments and the same formulas
            are applied (pseudo-count 1).

        Returns
        -------
        self
        """
        n, q, n_iter, tol, floor = self._check_hyper()
        seqs, concat, offsets = _check_sequences(sequences, q)
        given = [p is not None for p in (startprob, transmat, emissionprob)]
        if any(given) and not all(given):
            raise ValueError("startprob, transmat and emissionprob should be given all "
                             "together or not at all, got "
                             + ", ".join(f"{k}={'given' if g else 'None'}" for k, g in
                                         zip(("startprob", "transmat", "emissionprob"),
                                             given)) + ".")
        if not any(given):
            startprob, transmat, emissionprob = self._default_init(seqs, n, q)
        s, band, e = _check_params(startprob, transmat, emissionprob)
        if e.shape != (n, q):
            raise ValueError(f"emissionprob should have shape (n_states, n_symbols) = "
                             f"({n}, {q}), got shape {e.shape}.")
        s, band, e = s.copy(), band.copy(), np.ascontiguousarray(_floor_emissions(e, floor))

        history = []
        n_ext = []
        converged = False
        it = 0
        for it in range(1, n_iter + 1):
            start_c, trans_c, emis_c, loglik, used_ext = _expected_counts(s, band, e, concat,
                                                                          offsets)
            n_ext.append(int(used_ext.sum()))
            if not np.all(np.isfinite(loglik)):
                m = int(np.argmax(~np.isfinite(loglik)))
                raise InputError(f"sequences[{m}] (length {len(seqs[m])}) has zero "
                                 f"probability under the initial model; check startprob, "
                                 f"transmat and emissionprob (or use emission_floor > 0).")
            total = float(loglik.sum())
            # M-step (Rabiner eqs. 40a-c); rows with zero expected occupancy keep their values.
            s = start_c / start_c.sum()
            rows = trans_c.sum(axis=1)
            occ = rows > 0
            band = band.copy()
            band[occ] = trans_c[occ] / rows[occ, None]
            e = np.ascontiguousarray(_mstep_emissions(emis_c, e, floor))
            if history:
                prev = history[-1]
                avg = (abs(total) + abs(prev) + np.finfo(float).eps) / 2.0
                history.append(total)
                if abs(total - prev) / avg < tol:
                    converged = True
                    break
            else:
                history.append(total)
        self.startprob_ = s
        self.band_ = band
        self.emissionprob_ = e
        self.log_likelihood_history_ = history
        self.n_fallback_history_ = n_ext
        self.n_iter_ = it
        self.converged_ = converged
        return self

    @property
    def transmat_(self):
        """Dense ``A`` (N_s, N_s), built from ``band_`` on each access.

        The model itself is stored in band form only (``band_``, (N_s, 3)): at
        N_s = 88,000 states the dense matrix would take 57.6 GiB.
        """
        if not hasattr(self, "band_"):
            raise AttributeError("This BakisHMM is not fitted yet; call fit(sequences) first.")
        return band_to_dense(self.band_)

    @transmat_.setter
    def transmat_(self, value):
        self.band_ = dense_to_band(value)

    def _fitted(self):
        if not hasattr(self, "emissionprob_"):
            raise AttributeError("This BakisHMM is not fitted yet; call fit(sequences) first.")
        return self.startprob_, self.band_, self.emissionprob_

    def score_samples(self, sequences) -> np.ndarray:
        """Forward log-likelihood ``log P(O_m | lambda)`` of each sequence, shape (M,)."""
        s, band, e = self._fitted()
        _, concat, offsets = _check_sequences(sequences, e.shape[1])
        drive = _forward_many_parallel if concat.shape[0] >= _PARALLEL_MIN_FRAMES \
            else _forward_many
        return drive(s, band, e, concat, offsets)[0]

    def score(self, sequences) -> float:
        """Total log-likelihood ``sum_m log P(O_m | lambda)``."""
        return float(self.score_samples(sequences).sum())

    def decode(self, sequences, *, end_in_last_state=False) -> list[np.ndarray]:
        """Viterbi state path of each sequence, a list of int64 arrays (N_m,).

        ``end_in_last_state=True`` constrains every path to end in the last state
        when that state is reachable (a left-right model of whole movements).
        """
        s, band, e = self._fitted()
        seqs, concat, _ = _check_sequences(sequences, e.shape[1])
        ls, lband, le = _log(s), _log(band), _log(e)
        final = s.shape[0] - 1 if end_in_last_state else -1

        def one(seq):
            return _viterbi_log(ls, lband, le, seq, final)

        workers = min(len(seqs), os.cpu_count() or 1)
        if concat.shape[0] < _PARALLEL_MIN_FRAMES or workers <= 1:
            results = [one(seq) for seq in seqs]
        else:                   # the kernel releases the GIL: a thread per core
            with ThreadPoolExecutor(max_workers=workers) as pool:
                results = list(pool.map(one, seqs))
        for m, (seq, (_, logp)) in enumerate(zip(seqs, results)):
            if not np.isfinite(logp):
                raise InputError(f"sequences[{m}] (length {seq.shape[0]}) has zero "
                                 f"probability under the model: no state path can emit it.")
        return [path for path, _ in results]
