"""Scaled band kernels: forward, backward, precision bound, Baum-Welch counts, Viterbi.

numba kernels on the Bakis band (see :mod:`keytraj.hmm`).  Prior validation is
assumed: C-contiguous float64 ``startprob`` (N,), ``band`` (N, 3), ``emis`` (N, Q);
int64 ``seq`` (T,) with values in ``[0, Q)``.

* :func:`_forward_scaled`: Rabiner's scaled forward pass, returning the per-step
  scale factors ``c_t``, ``log P(O | lambda) = sum_t log c_t``, so long sequences
  never underflow;
* :func:`_scaled_loss_bound`: the bound on the relative error that the scaled
  forward pass's flush can cause;
* :func:`_accumulate_one`: the Baum-Welch expected counts of one sequence (start,
  band transitions, emissions), with the same bound fused into its backward pass;
* :func:`_backward_scaled`: the plain scaled backward pass (tests only);
* :func:`_viterbi_log`: Viterbi in log space.

Exactness
---------
Scaling keeps the *sum* of the filtered probabilities at 1, not each of them.  In a
left-right model the filter's mass can run ahead while the state that the later data
favour falls below 1e-308 of it; in floating point that state is lost for good and
``sum_t log c_t`` can be off by thousands of nats.  So the forward pass flushes
values below :data:`_FLUSH` (which also keeps subnormal numbers, about 100 times
slower, out of every kernel) and records what it removed; the backward pass then
computes the posterior mass of the removed cells, a bound on the relative error
(:func:`_scaled_loss_bound`).  A sequence whose bound exceeds :data:`_LOSS_TOL` is
redone by the extended-range kernels of :mod:`keytraj.hmm._extended`, so every
likelihood and every expected count is exact whatever the dynamic range.

The backward step ``sum_d a_{i,i+d} b_{i+d}(o) beta[i+d]`` is written out in each
kernel on purpose: numba compiles a shared helper into a much slower loop
(``docs/hmm.md`` gives the measurements).
"""
from __future__ import annotations

import numba
import numpy as np

#: Normalised filtered probabilities below this are flushed to 0 in the scaled
#: forward pass, so that no kernel ever computes with subnormal numbers (each such
#: operation costs about 100 CPU cycles), and so that ``beta <= gamma / alpha`` stays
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
