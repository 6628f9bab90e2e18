"""Extended-range kernels: the exact fallback when the scaled pass loses precision.

Every forward and backward variable is a pair ``(m, k)`` standing for ``m * S**k``
with ``S = 2**-256`` and ``m`` in ``[S, 1)`` (or ``m = 0``): a double with an extra
integer exponent, the scaling trick of phylogenetic likelihood codes.  A state left
behind by the filter is then kept at 1e-5000 or 1e-500000 of the filter's mass as
exactly as any other, so nothing is ever flushed and no bound is needed.  Products of
two or three mantissas stay above ``S**3 ~ 6e-232`` and are renormalised at once, so
no subnormal number ever occurs; a sum drops a term only when it is below ``S =
8.6e-78`` of another (rounding).  These kernels agree with the scaled ones of
:mod:`keytraj.hmm._scaled` to rounding where both apply, and cost about three times
as much (``docs/hmm.md``).

* :func:`_forward_ext` (:func:`_forward_ext_kernel` on split parameters): the
  forward filter and ``log c_t``;
* :func:`_accumulate_one_ext` (:func:`_backward_ext_kernel`): the Baum-Welch
  expected counts of one sequence.

Prior validation is assumed, as for the scaled kernels.
"""
from __future__ import annotations

import numba
import numpy as np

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
                # inside _add3 it is slower (docs/hmm.md)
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
    ``S**2 ~ 7e-155``, or with extreme parameters below 1e-136, may be dropped).  Adds
    nothing and returns ``-inf`` if the sequence is impossible.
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
