"""Compile the Baum-Welch kernels in a second process on a first run.

On the first ``keytraj learn`` after installing, numba compiles every kernel before
using it and caches the machine code (see :mod:`keytraj._runtime.numba_cache`): about 10 s
at the paper's size, all of it in one process on one core, while the machine has
more.  The HMM kernels are more than half of it (about 6 s), and the pipeline
needs them only after the screening check's DTW and LBG, which take the first 4 s
to compile.  So, when those kernels are not cached yet, the command starts a child
process that compiles them (a tiny Baum-Welch fit that needs every one of them,
with the very argument types of the pipeline's calls), and the learner waits for it
just before Baum-Welch (:func:`wait`), then loads the kernels from the cache.
Measured on 2 cores at the paper's size: 6.6 s for the child alone, 5.8 s for the
command once the HMM kernels are cached, so about 8 s instead of 10-12 s for the
whole first run.

Nothing happens when the kernels are cached (every later run), with one core, when
``KEYTRAJ_NO_WARMUP`` is set, or if numba's cache layout is not the expected one:
then the command compiles what it needs itself, as before.  A child that fails or
hangs costs at most the wait (:data:`TIMEOUT`); the results never depend on it.
"""
from __future__ import annotations

import os
import subprocess
import sys

__all__ = ["start", "wait", "compile_hmm_kernels", "hmm_kernels_cached"]

#: Longest wait for the child (s); it is then killed and the learner compiles.
TIMEOUT = 120.0

_pending: subprocess.Popen | None = None


def _hmm_dispatchers():
    from ..hmm import _extended, _scaled

    return (_scaled._accumulate_one, _scaled._forward_scaled, _scaled._scaled_loss_bound,
            _extended._forward_ext_kernel, _extended._backward_ext_kernel,
            _scaled._viterbi_log)


def hmm_kernels_cached() -> bool:
    """Whether numba's cache holds an index for every Baum-Welch kernel.

    Reads numba's cache locator (a private attribute of its dispatchers); if that is
    not where this numba keeps it, answers ``True``, so that nothing is started.
    """
    try:
        return all(os.path.exists(d._cache._cache_file._index_path)
                   for d in _hmm_dispatchers())
    except Exception:  # another numba version's internals
        return True


def compile_hmm_kernels():
    """Run every Baum-Welch kernel once, with the pipeline's argument types.

    The case is the tests' "lost mass" sequence, on which the scaled E-step loses
    precision, so the extended-range fallback is compiled too.
    """
    import numpy as np

    from ..hmm import BakisHMM

    pi = np.array([1.0, 0.0, 0.0])
    a = np.array([[0.9, 0.09, 0.01], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]])
    b = np.array([[5e-7, 0.5, 0.5 - 5e-7], [0.5, 1e-10, 0.5 - 1e-10],
                  [0.5, 1e-10, 0.5 - 1e-10]])
    seq = np.array([0] * 150 + [1] * 100, dtype=np.int64)
    model = BakisHMM(3, 3, n_iter=2).fit([seq, seq[:100]], startprob=pi, transmat=a,
                                         emissionprob=b)
    model.score_samples([seq])
    model.decode([seq], end_in_last_state=True)


def start() -> bool:
    """Start the compiling child if the Baum-Welch kernels are not cached yet.

    Returns whether a child was started.  The child inherits the environment, so it
    uses the same numba cache (``NUMBA_CACHE_DIR`` included).
    """
    global _pending
    if (_pending is not None or os.environ.get("KEYTRAJ_NO_WARMUP")
            or (os.cpu_count() or 1) < 2 or hmm_kernels_cached()):
        return False
    try:
        _pending = subprocess.Popen(
            [sys.executable, "-c",
             "import keytraj._runtime.warmup as w; w.compile_hmm_kernels()"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
    except OSError:
        return False
    return True


def wait() -> None:
    """Wait for the child started by :func:`start`, if any (at most :data:`TIMEOUT`)."""
    global _pending
    proc, _pending = _pending, None
    if proc is None:
        return
    try:
        proc.wait(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
