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
(entries past the last state are 0).  A pass then costs ``O(3 T N_s)`` instead
of the dense ``O(T N_s^2)``, which is why the recursions are keytraj's own numba
kernels and hmmlearn is the tests' reference (``docs/hmm.md`` compares them).

Every likelihood and expected count is exact whatever the dynamic range: the
scaled kernels bound their own precision loss, and a sequence whose bound exceeds
``1e-12`` is redone by the extended-range kernels.

Layers
------
* :mod:`keytraj.hmm._scaled`: the scaled numba kernels (forward, precision bound,
  Baum-Welch counts) and log-space Viterbi;
* :mod:`keytraj.hmm._extended`: the extended-range kernels, the exact fallback;
* :mod:`keytraj.hmm._drivers`: the kernels over several sequences, the fallback
  choice and the threads;
* :mod:`keytraj.hmm._params`: validation of ``lambda`` and of the sequences, the
  band conversions, :func:`bakis_init_from_durations`;
* :mod:`keytraj.hmm._model`: :func:`forward_log_likelihood`, :func:`viterbi` and
  the estimator :class:`BakisHMM`;
* :mod:`keytraj.hmm._reference`: dense log-space references of each kernel, the
  tests' oracles.
"""
from ._model import BakisHMM, forward_log_likelihood, viterbi
from ._params import bakis_init_from_durations, band_to_dense, dense_to_band

__all__ = [
    "BakisHMM",
    "bakis_init_from_durations",
    "band_to_dense",
    "dense_to_band",
    "forward_log_likelihood",
    "viterbi",
]
