"""keytraj: trajectory learning by demonstration with HMM key points and DTW.

The method is Vakanski, Mantegh, Irish and Janabi-Sharifi, "Trajectory Learning for
Robot Programming by Demonstration Using Hidden Markov Model and Dynamic Time
Warping", IEEE Trans. SMC-B 42(4), 2012.

Notation (the paper's symbols, used in every docstring)
-------------------------------------------------------
X_m, m = 1..M
    The demonstrations, each (N_m, D): N_m samples of a D-dimensional pose.
alpha_{n,m} = [x_hat, v_hat]
    The 2D-dimensional normalised position/velocity feature (Section II-B).
p
    The velocity delay in frames (default 20).
k
    LBG clusters for candidate key points (default 64); Q the codebook size for the
    HMM's symbols (default 256).
delta
    The minimum-distortion demonstration, eq. (1).
N_s
    Number of HMM states: key points of X_delta + 1.
pi, A, B
    Initial, transition (Bakis: i->i, i+1, i+2) and emission probabilities.
tau_{i,m}
    Frames demonstration m spends in state i; tau_bar_i their mean, eq. (5).
kappa_{j,m}, j = 1..N_s+1
    Key points; null key points mark states a demonstration skipped.
y
    The most likely demonstration, the DTW reference.
w_j
    The weight of key-point cluster j, eqs. (6)-(7).
X_gen
    The generalized trajectory.
"""
from ._version import __version__  # noqa: E402

from ._runtime import numba_cache as _numba_cache  # noqa: F401,E402  (NUMBA_CACHE_DIR before numba is imported)

#: Public names and the submodule that defines each; imported on first use
#: (PEP 562), so ``import keytraj`` and ``keytraj --help`` do not pay for NumPy,
#: numba and SciPy (about 0.6 s) before anything needs them.
_LAZY = {
    "TrajectoryLearner": "learner",
    "Demonstration": "io",
    "load_demonstration": "io",
    "load_demonstrations": "io",
    "write_trajectory": "io",
    "save_model": "model_io",
    "InputError": "_validation",
    "KeytrajWarning": "_validation",
}


def load_model(path):
    """Read a model written by :func:`save_model`: ``TrajectoryLearner.load(path)``.

    See :func:`keytraj.model_io.load_model` for the format and the errors.
    """
    from .learner import TrajectoryLearner

    return TrajectoryLearner.load(path)

__all__ = [
    "TrajectoryLearner",
    "Demonstration",
    "load_demonstration",
    "load_demonstrations",
    "write_trajectory",
    "save_model",
    "load_model",
    "InputError",
    "KeytrajWarning",
    "__version__",
]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'keytraj' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
