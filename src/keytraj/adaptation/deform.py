r"""Deforming a trajectory to meet start, goal and via constraints exactly.

Given samples ``X0`` (n, d) of a trajectory, precision matrices ``W_i`` (n, d, d)
(the inverse of the tube's covariance: where the demonstrations agree, change
is expensive) and linear equality constraints ``C vec(X) = b``, the deformation
``Delta`` minimises

.. math::

    J(\Delta) = \sum_i \Delta_i^T W_i \Delta_i
               + \lambda \sum_i \lVert \Delta_{i-1} - 2 \Delta_i + \Delta_{i+1} \rVert^2
    \quad \text{subject to} \quad C \operatorname{vec}(X_0 + \Delta) = b,

the change weighted by the variability plus the change of shape (second
differences). A rigid frame leaves the second-difference norm unchanged
(``||R a|| = ||a||``), so this shape term is the same in the world and in the
frame the task belongs to. The minimiser solves the KKT system

.. math::

    H \Delta = C^T \nu, \quad C \Delta = r = b - C \operatorname{vec}(X_0),
    \qquad H = W + \lambda D_2^T D_2,

by eliminating ``Delta``: ``(C H^{-1} C^T) nu = r``. ``H`` is symmetric positive
definite and banded (the samples interleaved, bandwidth 3d - 1), so LAPACK's
banded Cholesky solves it in O(n d^3) (:func:`scipy.linalg.solveh_banded`); the
``c`` constraints add ``c`` right-hand sides and a ``c x c`` solve. The
constraints hold to round-off; one step of iterative refinement removes what
the elimination leaves.

A constraint at a time between two samples constrains their linear
interpolation, so the trajectory read by linear interpolation passes through it.
"""
from __future__ import annotations

import numpy as np

__all__ = ["constraint_rows", "deform", "default_stiffness"]


def constraint_rows(n, d, times, t_targets, dims=None):
    """Rows of ``C`` (c, n d) for values at ``t_targets`` (linear interpolation in ``times``).

    Parameters
    ----------
    n, d : int
        Samples and dimensions; ``vec(X)[i * d + a] = X[i, a]``.
    times : ndarray (n,)
        Increasing sample times.
    t_targets : ndarray (c0,)
        Times of the constrained points, within ``[times[0], times[-1]]``.
    dims : sequence of int, optional
        The dimensions constrained at every time (default all d).

    Returns
    -------
    C : ndarray (c0 * len(dims), n d)
    """
    dims = list(range(d)) if dims is None else list(dims)
    rows = []
    for t in np.atleast_1d(t_targets):
        i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, n - 2))
        a = (t - times[i]) / (times[i + 1] - times[i])
        if a >= 1.0 - 1e-12:
            i, a = i + 1, 0.0
        for dim in dims:
            row = np.zeros(n * d)
            row[i * d + dim] = 1.0 - a
            if a > 0.0:
                row[(i + 1) * d + dim] = a
            rows.append(row)
    return np.array(rows).reshape(-1, n * d)


def _banded_hessian(W, lam):
    """Upper banded storage of ``H = blockdiag(W) + lam D2^T D2 (x) I_d``."""
    n, d, _ = W.shape
    N = n * d
    u = 2 * d + d - 1
    ab = np.zeros((u + 1, N))
    # block-diagonal W: H[i d + a, i d + b] for b >= a, offset b - a
    for a in range(d):
        for b in range(a, d):
            off = b - a
            ab[u - off, np.arange(n) * d + b] += W[:, a, b]
    # D2^T D2 on the sample index (pentadiagonal), per dimension: offsets 0, d, 2d
    diag0 = np.zeros(n)                 # rows [1, -2, 1] of D2, squared and summed
    diag1 = np.zeros(max(n - 1, 0))
    diag2 = np.ones(max(n - 2, 0))
    if n >= 3:
        diag0[:-2] += 1.0
        diag0[1:-1] += 4.0
        diag0[2:] += 1.0
        diag1[:-1] -= 2.0
        diag1[1:] -= 2.0
    for a in range(d):
        idx = np.arange(n) * d + a
        ab[u, idx] += lam * diag0
        ab[u - d, idx[1:]] += lam * diag1
        if n > 2:
            ab[u - 2 * d, idx[2:]] += lam * diag2
    return ab


def _hessian_matvec(W, lam, x):
    """``H x`` for ``x`` (n d,) or (n d, c): the refinement step's residual."""
    n, d, _ = W.shape
    X = x.reshape(n, d, -1)
    out = np.einsum("nab,nbc->nac", W, X)
    D2 = X[:-2] - 2 * X[1:-1] + X[2:]
    acc = np.zeros_like(X)
    acc[:-2] += D2
    acc[1:-1] -= 2 * D2
    acc[2:] += D2
    return (out + lam * acc).reshape(x.shape)


def default_stiffness(W, dt, tau):
    """The weight lambda of a deformation that fades over about ``tau`` seconds.

    Between constraints the change obeys ``W Delta + lambda D2^T D2 Delta = 0``,
    whose solutions decay over ``(lambda / w)^(1/4)`` samples; ``lambda = w_ref (tau /
    dt)^4`` with ``w_ref`` the median of ``tr(W_i) / d`` makes that ``tau`` seconds where
    the precision is typical, longer where the tube is wide, shorter where narrow.
    """
    d = W.shape[-1]
    w_ref = float(np.median(np.trace(W, axis1=-2, axis2=-1) / d))
    return w_ref * (tau / dt) ** 4


def deform(X0, W, C, b, lam):
    """The constrained deformation of ``X0``: see the module docstring.

    Parameters
    ----------
    X0 : ndarray (n, d)
    W : ndarray (n, d, d)
        Symmetric positive definite precisions.
    C : ndarray (c, n d)
        Linearly independent constraint rows (:func:`constraint_rows`).
    b : ndarray (c,)
    lam : float
        > 0, the weight of the second differences.

    Returns
    -------
    X : ndarray (n, d)
        ``X0 + Delta`` with ``C vec(X) = b`` to round-off.
    """
    from scipy.linalg import cho_factor, cho_solve, cholesky_banded, cho_solve_banded

    n, d = X0.shape
    if C.shape[0] == 0:
        return X0.copy()
    r = b - C @ X0.reshape(-1)
    ab = _banded_hessian(W, lam)
    try:
        cb = cholesky_banded(ab)
        Y = cho_solve_banded((cb, False), C.T)        # H^-1 C^T, (n d, c)
    except np.linalg.LinAlgError:                     # round-off on a very stiff H: LU
        from scipy.linalg import solve_banded

        u = ab.shape[0] - 1
        full = np.zeros((2 * u + 1, ab.shape[1]))
        full[:u + 1] = ab
        for o in range(1, u + 1):                     # the lower band mirrors the upper
            full[u + o, :-o] = ab[u - o, o:]
        Y = solve_banded((u, u), full, C.T)
    G = C @ Y
    G = 0.5 * (G + G.T)
    fac = cho_factor(G)
    nu = cho_solve(fac, r)
    delta = Y @ nu
    # one refinement step on the constraint residual
    r2 = r - C @ delta
    delta += Y @ cho_solve(fac, r2)
    return X0 + delta.reshape(n, d)
