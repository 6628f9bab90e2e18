"""numba kernels of the inverse kinematics: one damped step, and the null-space pull.

Why kernels: Pinocchio's forward kinematics and Jacobian take about 1 us each per
call, but NumPy's per-call overhead on 6 x 6 matrices (``np.linalg.solve`` alone
about 12 us) made one Newton step cost 60 us, beyond the 1 s budget for 6,000
samples (benchmarks/README.md).  These kernels do the small linear algebra in one
compiled call; :func:`reference_step` and :func:`reference_null_step` are the NumPy
versions they are tested against.  Prior validation of data is assumed.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["lm_iteration", "null_step", "reference_step", "reference_null_step"]


@numba.njit(cache=True)
def _cholesky_solve(H, g, k):
    """Solve ``H[:k, :k] x = g[:k]`` for a symmetric positive definite H, in place of g."""
    for j in range(k):
        s = H[j, j]
        for p in range(j):
            s -= H[j, p] * H[j, p]
        if s <= 0.0:
            return False
        d = math.sqrt(s)
        H[j, j] = d
        for i in range(j + 1, k):
            s = H[i, j]
            for p in range(j):
                s -= H[i, p] * H[j, p]
            H[i, j] = s / d
    for i in range(k):
        s = g[i]
        for p in range(i):
            s -= H[i, p] * g[p]
        g[i] = s / H[i, i]
    for i in range(k - 1, -1, -1):
        s = g[i]
        for p in range(i + 1, k):
            s -= H[p, i] * g[p]
        g[i] = s / H[i, i]
    return True


@numba.njit(cache=True)
def lm_iteration(jlog, jac, err, trans, rot, w, m, free_axis, theta, lo, hi, tol_p, tol_r,
                 out_theta, out_a):
    """Errors of ``theta``, and the next damped, limit-constrained step (see ``_ik``).

    Parameters
    ----------
    jlog : ndarray (6, 6)
        ``Jlog6`` of the inverse of the error transform.
    jac : ndarray (6, n)
        The TCP frame's Jacobian in its own frame.
    err : ndarray (6,)
        ``log6`` of the error transform (linear, angular).
    trans, rot : ndarray (3,), (3, 3)
        The error transform's translation and rotation.
    w : ndarray (6,)
        Row weights.
    m : int
        Task rows (6, or 5 with a free tool axis).
    free_axis : bool
    theta, lo, hi : ndarray (n,)
    tol_p, tol_r : float
    out_theta : ndarray (n,)
        Receives the next angles (``theta`` itself when converged).
    out_a : ndarray (m, n)
        Receives the task Jacobian ``jlog[:m] @ jac``.

    Returns
    -------
    position_error, rotation_error, cost : float
    converged : bool
    """
    n = theta.shape[0]
    for i in range(m):
        for j in range(n):
            s = 0.0
            for p in range(6):
                s += jlog[i, p] * jac[p, j]
            out_a[i, j] = s
    p_err = math.sqrt(trans[0] ** 2 + trans[1] ** 2 + trans[2] ** 2)
    if free_axis:
        r_err = math.atan2(math.sqrt(rot[0, 2] ** 2 + rot[1, 2] ** 2), rot[2, 2])
    else:
        r_err = math.sqrt(err[3] ** 2 + err[4] ** 2 + err[5] ** 2)
    cost = 0.0
    for i in range(m):
        cost += w[i] * err[i] * err[i]
    for j in range(n):
        out_theta[j] = theta[j]
    if p_err <= tol_p and r_err <= tol_r:
        return p_err, r_err, cost, True
    lam = 0.5 * cost + 1e-9
    free = np.ones(n, dtype=np.bool_)
    idx = np.empty(n, dtype=np.int64)
    H = np.empty((n, n))
    g = np.empty(n)
    res = np.empty(m)
    for _round in range(n):
        # the task error left once the clamped joints have moved to their limits
        for i in range(m):
            s = err[i]
            for j in range(n):
                if not free[j]:
                    s -= out_a[i, j] * (out_theta[j] - theta[j])
            res[i] = s
        k = 0
        for j in range(n):
            if free[j]:
                idx[k] = j
                k += 1
        if k == 0:
            break
        for a in range(k):
            ja = idx[a]
            s = 0.0
            for i in range(m):
                s += out_a[i, ja] * w[i] * res[i]
            g[a] = s
            for b in range(a + 1):
                jb = idx[b]
                s = 0.0
                for i in range(m):
                    s += out_a[i, ja] * w[i] * out_a[i, jb]
                H[a, b] = s
                H[b, a] = s
            H[a, a] += lam
        if not _cholesky_solve(H, g, k):
            break
        any_out = False
        for a in range(k):
            j = idx[a]
            v = out_theta[j] + g[a]
            if v < lo[j] or v > hi[j]:
                any_out = True
        if not any_out:
            for a in range(k):
                out_theta[idx[a]] += g[a]
            break
        # put the joints that would leave their range on the limit; solve for the rest
        for a in range(k):
            j = idx[a]
            v = out_theta[j] + g[a]
            if v < lo[j]:
                out_theta[j] = lo[j]
                free[j] = False
            elif v > hi[j]:
                out_theta[j] = hi[j]
                free[j] = False
    return p_err, r_err, cost, False


@numba.njit(cache=True)
def null_step(a, theta, lo, hi, velocity, dt, rate, fraction, motion):
    """``(I - A^+ A) pull``, a pull toward mid-range, capped.

    The pull is ``-rate dt (theta - mid) (1 + 10 u^4)`` with ``u = (theta - mid) / half``
    the position in the range (-1 to 1): gentle in the middle, eleven times
    stronger at a limit.

    ``a`` is the (m, n) task Jacobian, m < n.  Unbounded joints are pulled toward 0
    (their "half range" is pi).  The step is scaled down so that no joint moves more
    than ``fraction * velocity * dt``, nor more than what its speed limit leaves
    beside ``motion`` (n,), the joint's step of the previous sample.  Returns zeros
    when ``A A^T`` is singular.
    """
    m, n = a.shape
    pull = np.empty(n)
    half = np.empty(n)
    for j in range(n):
        if math.isfinite(lo[j]) and math.isfinite(hi[j]):
            mid = 0.5 * (lo[j] + hi[j])
            half[j] = 0.5 * (hi[j] - lo[j])
        else:
            mid = 0.0
            half[j] = math.pi
        u = (theta[j] - mid) / half[j]
        pull[j] = -rate * dt * (theta[j] - mid) * (1.0 + 10.0 * u ** 4)
    AAt = np.empty((n, n))
    rhs = np.empty(n)
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += a[i, j] * pull[j]
        rhs[i] = s
        for k in range(i + 1):
            s = 0.0
            for j in range(n):
                s += a[i, j] * a[k, j]
            AAt[i, k] = s
            AAt[k, i] = s
    step = np.zeros(n)
    if not _cholesky_solve(AAt, rhs, m):
        return step
    scale = 1.0
    for j in range(n):
        s = pull[j]
        for i in range(m):
            s -= a[i, j] * rhs[i]
        step[j] = s
        cap = fraction * velocity[j] * dt
        if not math.isfinite(cap):
            cap = 0.01 * half[j]
        else:
            cap = min(cap, max(0.0, 0.9 * velocity[j] * dt - abs(motion[j])))
        r = abs(s) / max(cap, 1e-12)
        if r > scale:
            scale = r
    for j in range(n):
        step[j] /= scale
    return step


# ----------------------------------------------------------------------------- oracles
def reference_step(jlog, jac, err, trans, rot, w, m, free_axis, theta, lo, hi, tol_p, tol_r):
    """NumPy version of :func:`lm_iteration`: returns ``(theta, A, p, r, cost, converged)``."""
    A = (jlog @ jac)[:m]
    e = err[:m]
    W = w[:m]
    p_err = float(np.linalg.norm(trans))
    if free_axis:
        r_err = float(np.arctan2(np.hypot(rot[0, 2], rot[1, 2]), rot[2, 2]))
    else:
        r_err = float(np.linalg.norm(err[3:]))
    cost = float(e @ (W * e))
    theta = np.array(theta, dtype=float)
    if p_err <= tol_p and r_err <= tol_r:
        return theta, A, p_err, r_err, cost, True
    lam = 0.5 * cost + 1e-9
    start = theta.copy()
    free = np.ones(theta.shape[0], dtype=bool)
    for _ in range(theta.shape[0]):
        if not free.any():
            break
        res = e - A[:, ~free] @ (theta[~free] - start[~free])
        Af = A[:, free]
        H = Af.T @ (W[:, None] * Af) + lam * np.eye(int(free.sum()))
        step = np.linalg.solve(H, Af.T @ (W * res))
        new = theta[free] + step
        out = (new < lo[free]) | (new > hi[free])
        if not out.any():
            theta[free] = new
            break
        ids = np.flatnonzero(free)[out]
        theta[ids] = np.clip(new[out], lo[ids], hi[ids])
        free[ids] = False
    return theta, A, p_err, r_err, cost, False


def reference_null_step(a, theta, lo, hi, velocity, dt, rate, fraction, motion):
    """NumPy version of :func:`null_step`."""
    finite = np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(finite, 0.5 * (lo + hi), 0.0)
    half = np.where(finite, 0.5 * (hi - lo), np.pi)
    u = (theta - mid) / half
    pull = -rate * dt * (theta - mid) * (1.0 + 10.0 * u ** 4)
    step = pull - np.linalg.pinv(a) @ (a @ pull)
    cap = fraction * velocity * dt
    cap = np.where(np.isfinite(cap),
                   np.minimum(cap, np.maximum(0.0, 0.9 * velocity * dt - np.abs(motion))),
                   0.01 * half)
    scale = max(1.0, float(np.max(np.abs(step) / np.maximum(cap, 1e-12))))
    return step / scale
