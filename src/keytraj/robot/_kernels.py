"""numba kernels of the inverse kinematics: the pose error, one damped step, the null space.

Why kernels: Pinocchio's forward kinematics and Jacobian take about 1 us each per
call, but NumPy's per-call overhead on 6 x 6 matrices (``np.linalg.solve`` alone
about 12 us) made one Newton step cost 60 us, beyond the 1 s budget for 6,000
samples (benchmarks/README.md); Pinocchio's own ``SE3`` operations (``actInv``,
``log6``, ``Jlog6``) cost another 4 us per step in object creation.  These kernels
do the small linear algebra in one compiled call; :func:`reference_step` and
:func:`reference_null_step` are the NumPy versions they are tested against, and
Pinocchio's ``log6`` is the oracle of :func:`se3_error`.  Prior validation of data
is assumed.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["lm_iteration", "se3_error", "clip_into", "null_step",
           "spaced_samples",
           "reference_step", "reference_null_step"]

#: Below this rotation angle (rad) the logarithm uses its Taylor series.
_SMALL_ANGLE = 1e-4
#: Below this angle (rad) the factor of the linear part of log6 uses its series.
_SERIES_ANGLE = 1e-2
#: Within this of pi (rad) the rotation axis is read from the symmetric part.
_NEAR_PI = 1e-3


@numba.njit(cache=True)
def _cholesky_factor(H, k):
    """Lower Cholesky factor of the symmetric positive definite ``H[:k, :k]``, in place."""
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
    return True


@numba.njit(cache=True)
def _cholesky_substitute(L, g, k):
    """Solve ``L L^T x = g[:k]`` with the factor of :func:`_cholesky_factor`, in place of g."""
    for i in range(k):
        s = g[i]
        for p in range(i):
            s -= L[i, p] * g[p]
        g[i] = s / L[i, i]
    for i in range(k - 1, -1, -1):
        s = g[i]
        for p in range(i + 1, k):
            s -= L[p, i] * g[p]
        g[i] = s / L[i, i]


@numba.njit(cache=True)
def _cholesky_solve(H, g, k):
    """Solve ``H[:k, :k] x = g[:k]`` for a symmetric positive definite H, in place of g."""
    if not _cholesky_factor(H, k):
        return False
    _cholesky_substitute(H, g, k)
    return True


@numba.njit(cache=True)
def _damped_step(err, trans, rot, w, m, free_axis, theta, lo, hi, tol_p, tol_r, out_theta,
                 out_a):
    """The step of :func:`lm_iteration` once the error and task Jacobian are known."""
    n = theta.shape[0]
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
def clip_into(theta, lo, hi):
    """Clip ``theta`` to ``[lo, hi]`` in place."""
    for j in range(theta.shape[0]):
        if theta[j] < lo[j]:
            theta[j] = lo[j]
        elif theta[j] > hi[j]:
            theta[j] = hi[j]


@numba.njit(cache=True)
def _log3(R, out):
    """The rotation vector of ``R`` (3, 3) into ``out`` (3,); returns its angle.

    ``theta / (2 sin theta) vee(R - R^T)``, the angle from ``atan2`` of the skew
    and the trace parts, with the Taylor series
    ``(1 + theta^2 / 6) / 2`` of the factor below :data:`_SMALL_ANGLE`, and within
    :data:`_NEAR_PI` of pi the axis from the symmetric part (``R = 2 u u^T - I``
    at pi), signed by the skew part.
    """
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    vx = 0.5 * (R[2, 1] - R[1, 2])
    vy = 0.5 * (R[0, 2] - R[2, 0])
    vz = 0.5 * (R[1, 0] - R[0, 1])
    sn = math.sqrt(vx * vx + vy * vy + vz * vz)
    theta = math.atan2(sn, c)     # not acos(c): that loses half the digits near 0 and pi
    c = min(1.0, max(-1.0, c))
    if theta < _SMALL_ANGLE:
        f = 1.0 + theta * theta / 6.0
    elif theta > math.pi - _NEAR_PI:
        # the largest diagonal entry gives the best-conditioned axis component
        d = 1.0 - c
        k = 0
        if R[1, 1] > R[k, k]:
            k = 1
        if R[2, 2] > R[k, k]:
            k = 2
        u = np.empty(3)
        u[k] = math.sqrt(max(0.0, (R[k, k] - c) / d))
        for i in range(3):
            if i != k:
                u[i] = 0.5 * (R[i, k] + R[k, i]) / (d * u[k])
        norm = math.sqrt(u[0] ** 2 + u[1] ** 2 + u[2] ** 2)
        sign = 1.0 if u[0] * vx + u[1] * vy + u[2] * vz >= 0.0 else -1.0
        for i in range(3):
            out[i] = sign * theta * u[i] / norm
        return theta
    else:
        f = theta / sn
    out[0] = f * vx
    out[1] = f * vy
    out[2] = f * vz
    return theta


@numba.njit(cache=True)
def se3_error(M, T, free_axis, out_err, out_trans, out_rot):
    """``log6(M^-1 T)`` of two (4, 4) rigid transforms (Pinocchio's ``log6``).

    ``out_err`` (6,) receives the twist, linear part first; ``out_trans`` (3,) and
    ``out_rot`` (3, 3) the translation and rotation of ``M^-1 T``.  The linear part
    is ``V(omega)^-1 p`` with ``V^-1 = I - [omega]/2 + c(theta) [omega]^2``,
    ``c = (1 - (theta/2) cot(theta/2)) / theta^2`` (its series
    ``1/12 + theta^2/720 + theta^4/30240`` below 0.01 rad, where the closed form
    cancels).

    With ``free_axis`` the target is first turned about its own z axis to the
    TCP's rotation about it: ``omega`` is the smallest rotation taking the TCP's z
    onto the target's, ``atan2(|z x z_T|, z . z_T) (z x z_T) / |z x z_T|``, whose
    z component is 0 (``out_rot`` stays ``M^-1 T``, of which only the third column
    is used then).  The error is then small near a solution whatever the free
    rotation, as the Newton step without ``Jlog6`` needs.
    """
    for i in range(3):
        s = 0.0
        for k in range(3):
            s += M[k, i] * (T[k, 3] - M[k, 3])
        out_trans[i] = s
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += M[k, i] * T[k, j]
            out_rot[i, j] = s
    w = np.empty(3)
    if free_axis:
        ax, ay, cz = -out_rot[1, 2], out_rot[0, 2], out_rot[2, 2]
        sn = math.sqrt(ax * ax + ay * ay)
        theta = math.atan2(sn, cz)
        if sn > 1e-300:
            f = theta / sn
            w[0], w[1] = f * ax, f * ay
        else:       # aligned (0) or opposite (pi, about x)
            w[0], w[1] = theta, 0.0
        w[2] = 0.0
    else:
        theta = _log3(out_rot, w)
    if theta < _SERIES_ANGLE:
        t2 = theta * theta
        c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    else:
        h = 0.5 * theta
        c = (1.0 - h * math.cos(h) / math.sin(h)) / (theta * theta)
    p = out_trans
    # [w] p and [w]^2 p
    wp0 = w[1] * p[2] - w[2] * p[1]
    wp1 = w[2] * p[0] - w[0] * p[2]
    wp2 = w[0] * p[1] - w[1] * p[0]
    ww0 = w[1] * wp2 - w[2] * wp1
    ww1 = w[2] * wp0 - w[0] * wp2
    ww2 = w[0] * wp1 - w[1] * wp0
    out_err[0] = p[0] - 0.5 * wp0 + c * ww0
    out_err[1] = p[1] - 0.5 * wp1 + c * ww1
    out_err[2] = p[2] - 0.5 * wp2 + c * ww2
    out_err[3] = w[0]
    out_err[4] = w[1]
    out_err[5] = w[2]


@numba.njit(cache=True)
def lm_iteration(M, T, jac, w, m, free_axis, theta, lo, hi, tol_p, tol_r, out_theta, out_a):
    """Errors of ``theta``, and the next damped, limit-constrained step (see ``_ik``).

    The task Jacobian is the TCP frame's own (``jac[:m]``), without ``Jlog6``:
    ``Jlog6(X) = I + O(|log X|)``, so the Newton step keeps its quadratic
    convergence near a solution, and at a solution the two are the same.

    Parameters
    ----------
    M, T : ndarray (4, 4)
        The TCP's pose at ``theta`` and the target, in the same frame.
    jac : ndarray (6, n)
        The TCP frame's Jacobian in its own frame (linear rows first).
    w : ndarray (6,)
        Row weights.
    m : int
        Task rows (6, or 5 with a free tool axis).
    free_axis : bool
        The rotation about the TCP's z is free (:func:`se3_error`).
    theta, lo, hi : ndarray (n,)
    tol_p, tol_r : float
    out_theta : ndarray (n,)
        Receives the next angles (``theta`` itself when converged).
    out_a : ndarray (m, n)
        Receives the task Jacobian.

    Returns
    -------
    position_error, rotation_error, cost : float
    converged : bool
    """
    err = np.empty(6)
    trans = np.empty(3)
    rot = np.empty((3, 3))
    se3_error(M, T, free_axis, err, trans, rot)
    n = theta.shape[0]
    for i in range(m):
        for j in range(n):
            out_a[i, j] = jac[i, j]
    return _damped_step(err, trans, rot, w, m, free_axis, theta, lo, hi, tol_p, tol_r,
                        out_theta, out_a)


@numba.njit(cache=True)
def null_step(a, theta, lo, hi, velocity, dt, rate, fraction, motion, ramp, last, out_task):
    """The warm start's two parts on a redundant arm: ``A^+ A motion`` and a capped pull.

    ``motion`` (n,) is the previous sample's joint step; only its task part
    ``A^+ A motion`` goes to ``out_task`` (n,): carrying its null-space part too
    would turn the pull below into an acceleration (a self-motion that keeps
    going once started).  The returned null-space step is ``(I - A^+ A) pull``,
    the pull toward mid-range being ``-rate dt (theta - mid) (1 + 10 u^4)`` with
    ``u = (theta - mid) / half`` the position in the range (-1 to 1): gentle in
    the middle, eleven times stronger at a limit.

    ``a`` is the (m, n) task Jacobian, m < n.  Unbounded joints are pulled toward 0
    (their "half range" is pi).  The step is scaled down so that no joint moves more
    than ``fraction * velocity * dt``, nor more than what its speed limit leaves
    beside the task motion.  Then it changes from ``last`` (n,), the previous
    sample's null-space step, by at most ``ramp * dt^2`` per joint (scaled as a
    whole), so that it starts and stops smoothly; ``last`` receives the new step.
    When ``A A^T`` is singular, ``out_task`` is ``motion`` and the step zeros.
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
    L = np.empty((m, m))
    rhs = np.empty(m)
    rm = np.empty(m)
    for i in range(m):
        s = 0.0
        r = 0.0
        for j in range(n):
            s += a[i, j] * pull[j]
            r += a[i, j] * motion[j]
        rhs[i] = s
        rm[i] = r
        for k in range(i + 1):
            s = 0.0
            for j in range(n):
                s += a[i, j] * a[k, j]
            L[i, k] = s
            L[k, i] = s
    step = np.zeros(n)
    if not _cholesky_factor(L, m):
        for j in range(n):
            out_task[j] = motion[j]
            last[j] = 0.0
        return step
    _cholesky_substitute(L, rhs, m)
    _cholesky_substitute(L, rm, m)
    scale = 1.0
    for j in range(n):
        s = pull[j]
        t = 0.0
        for i in range(m):
            s -= a[i, j] * rhs[i]
            t += a[i, j] * rm[i]
        out_task[j] = t
        step[j] = s
        cap = fraction * velocity[j] * dt
        if not math.isfinite(cap):
            cap = 0.01 * half[j]
        else:
            cap = min(cap, max(0.0, 0.9 * velocity[j] * dt - abs(t)))
        r = abs(s) / max(cap, 1e-12)
        if r > scale:
            scale = r
    change = 1.0
    for j in range(n):
        step[j] /= scale
        r = abs(step[j] - last[j]) / (ramp[j] * dt * dt)
        if r > change:
            change = r
    for j in range(n):
        step[j] = last[j] + (step[j] - last[j]) / change
        last[j] = step[j]
    return step


@numba.njit(cache=True)
def spaced_samples(theta, step):
    """Indices 0 = k_0 < k_1 < ... = N - 1 of the samples to check.

    Each is the first sample where some joint has moved ``step`` (rad) or more since the
    previous index; the last sample closes the list.
    """
    N, n = theta.shape
    out = np.empty(N, dtype=np.int64)
    out[0] = 0
    count = 1
    last = 0
    for k in range(1, N):
        far = k == N - 1
        if not far:
            for j in range(n):
                if abs(theta[k, j] - theta[last, j]) >= step:
                    far = True
                    break
        if far:
            out[count] = k
            count += 1
            last = k
    return out[:count]


# ----------------------------------------------------------------------------- oracles
def reference_step(jac, err, trans, rot, w, m, free_axis, theta, lo, hi, tol_p, tol_r):
    """NumPy version of the step of :func:`lm_iteration`.

    For a given error ``err`` (6,) and error transform (``trans``, ``rot``); returns
    ``(theta, A, p, r, cost, converged)``.
    """
    A = jac[:m]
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


def reference_null_step(a, theta, lo, hi, velocity, dt, rate, fraction, motion, ramp, last):
    """NumPy version of :func:`null_step`: returns ``(step, task_motion)``."""
    finite = np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(finite, 0.5 * (lo + hi), 0.0)
    half = np.where(finite, 0.5 * (hi - lo), np.pi)
    u = (theta - mid) / half
    pull = -rate * dt * (theta - mid) * (1.0 + 10.0 * u ** 4)
    P = np.linalg.pinv(a) @ a
    task = P @ motion
    step = pull - P @ pull
    cap = fraction * velocity * dt
    cap = np.where(np.isfinite(cap),
                   np.minimum(cap, np.maximum(0.0, 0.9 * velocity * dt - np.abs(task))),
                   0.01 * half)
    step = step / max(1.0, float(np.max(np.abs(step) / np.maximum(cap, 1e-12))))
    change = max(1.0, float(np.max(np.abs(step - last) / (ramp * dt * dt))))
    return last + (step - last) / change, task
