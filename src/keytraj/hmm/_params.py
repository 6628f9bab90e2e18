"""The model's parameters ``lambda = (pi, A, B)``: validation, band storage, initialisation.

Public functions take the transition matrix dense, shape ``(N_s, N_s)``, and check
that it has no mass outside the Bakis band; the kernels work on the band array
(:func:`dense_to_band`).  :func:`bakis_init_from_durations` is the paper's
initialisation from state durations (Section III-A).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .._validation import check_array, check_float

#: Tolerance on ``sum(row) == 1`` for probability vectors given by a user.
_SUM_TOL = 1e-6


def _log(x):
    """``np.log(x)`` with ``-inf`` for zeros, without a warning."""
    with np.errstate(divide="ignore"):
        return np.log(x)


def dense_to_band(transmat: ArrayLike) -> np.ndarray:
    """Band form (N_s, 3) of a dense Bakis transition matrix (N_s, N_s).

    Parameters
    ----------
    transmat : array_like, shape (N_s, N_s)
        Nonzero only at ``i -> i, i+1, i+2``.

    Returns
    -------
    band : ndarray, shape (N_s, 3)
        ``band[i, d] = a_{i, i+d}`` for ``d = 0, 1, 2``; entries past the last
        state are 0.

    Raises
    ------
    ValueError
        Naming the first entry with mass outside the band.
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
    """Dense (N_s, N_s) transition matrix from its band form (N_s, 3).

    Parameters
    ----------
    band : array_like, shape (N_s, 3)
        ``band[i, d] = a_{i, i+d}``; entries past the last state are ignored.

    Returns
    -------
    transmat : ndarray, shape (N_s, N_s)
        Zero outside ``i -> i, i+1, i+2``.
    """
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
