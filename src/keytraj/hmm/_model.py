"""The Bakis HMM of Section III: likelihood, Viterbi and the Baum-Welch estimator.

:func:`forward_log_likelihood` and :func:`viterbi` validate one model and one
sequence and call the drivers; :class:`BakisHMM` trains ``lambda`` by Baum-Welch
(paper Section III-B) with an emission floor, and scores and decodes sequences.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import ArrayLike

from .._validation import InputError, check_float, check_int
from ._drivers import _PARALLEL_MIN_FRAMES, _expected_counts, _forward_many, _forward_many_parallel
from ._params import (
    _check_params,
    _check_sequence,
    _check_sequences,
    _log,
    bakis_init_from_durations,
    band_to_dense,
    dense_to_band,
)
from ._scaled import _viterbi_log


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
    extended-range forward recursion (:mod:`keytraj.hmm._extended`), so the
    result is exact either way.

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
    q = counts.shape[1]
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
        kernels because the scaled E-step flagged them for precision loss
        (diagnostic; usually 0 or a few long sequences).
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
        for it in range(1, n_iter + 1):  # noqa: B007 (read after the loop)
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
