r"""Weighted cubic smoothing spline through the key points (Section IV-C).

The paper fits "a penalized cubic smoothing-spline regression" to the key
points of all demonstrations, each dimension over time, with the cluster
weights w_j of eq. (7), and "an empirically determined smoothing factor
lambda = 0.975".  That factor is the parameter ``p`` of MATLAB's ``csaps``,
which minimises

.. math::

    p \sum_i w_i (y_i - f(x_i))^2 + (1 - p) \int f''(t)^2 \, dt .

Dividing by ``p`` gives the form solved by
:func:`scipy.interpolate.make_smoothing_spline`,

.. math::

    \sum_i w_i (y_i - f(x_i))^2 + \lambda \int f''(t)^2 \, dt,
    \qquad \lambda = (1 - p) / p,

so the two minimisers are the same function (for ``p = 0.975``,
``lambda = 0.025641...``).  The weights multiply the squared residuals; they
are not squared (unlike ``splrep``).

Units matter: ``p`` is not scale-free, since stretching time by a factor
``c`` scales the roughness term by ``c**-3``.  keytraj fixes **time in
seconds**, as the paper's MATLAB code presumably did (``csaps`` with the
default ``normalizedsmooth=False``).

The minimiser is a natural cubic spline with knots at the distinct ``x``
(Reinsch 1967; Green & Silverman 1994, Section 2.3), for each of the D
dimensions independently.  Points are merged and dropped first, see
:func:`smoothing_spline`.

Two routes to the same function
-------------------------------
:func:`smoothing_spline` returns a :class:`scipy.interpolate.BSpline` from
:func:`scipy.interpolate.make_smoothing_spline`.  :func:`fit_evaluate`, which
the learner calls, solves the Reinsch equations itself (:func:`_reinsch`: the
pentadiagonal system by LAPACK's banded Cholesky, O(n)) and evaluates the cubic
pieces directly, because importing ``scipy.interpolate`` costs 0.3 s, a sixth of
a whole ``keytraj learn`` at the paper's size (measured 2026-12-15, SciPy 1.17).
A numba version of the solver cost 0.8 s to compile on the first run.
The tests hold the two routes, csaps and the dense Reinsch solution to the same
values (1e-8 of the data's range).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._validation import check_array, check_float

__all__ = ["smoothing_spline", "fit_evaluate", "smooth_to_lam", "effective_smoothing",
           "PAPER_STATE_DURATION", "fit_key_points"]


def smooth_to_lam(smooth: float) -> float:
    """The scipy ``lam`` of a MATLAB/csaps smoothing parameter ``p``: ``(1 - p) / p``.

    ``smooth = 1`` gives 0 (interpolation), ``smooth -> 0`` gives infinity
    (the weighted least-squares straight line).
    """
    smooth = check_float(smooth, "smooth", min_value=0.0, max_value=1.0)
    return np.inf if smooth == 0.0 else (1.0 - smooth) / smooth


# ----------------------------------------------------------------------------- kernels
def _merge_points(x: np.ndarray, Y: np.ndarray, w: np.ndarray):
    """Kernel: sort by ``x``, drop zero weights, merge equal ``x``.

    Prior validation is assumed: ``x`` (n,), ``Y`` (n, D) finite where
    ``w > 0``, ``w`` (n,) >= 0 with at least one positive entry.  Returns
    ``(xu, Yu, wu)`` with ``xu`` strictly increasing, ``wu`` the summed
    weights and ``Yu`` the weighted means of each group.
    """
    keep = w > 0
    x, Y, w = x[keep], Y[keep], w[keep]
    order = np.argsort(x, kind="stable")
    x, Y, w = x[order], Y[order], w[order]
    starts = np.flatnonzero(np.r_[True, np.diff(x) > 0])
    wu = np.add.reduceat(w, starts)
    Yu = np.add.reduceat(w[:, None] * Y, starts, axis=0) / wu[:, None]
    return x[starts], Yu, wu


def _reference_smoothing_values(x: np.ndarray, Y: np.ndarray, w: np.ndarray,
                                lam: float) -> np.ndarray:
    """Fitted values ``f(x_i)`` of the natural cubic smoothing spline (Reinsch).

    Dense Green & Silverman (1994, Section 2.3) algorithm: with ``h_i =
    x_{i+1} - x_i``, the tridiagonal ``Q`` (n, n-2) and ``R`` (n-2, n-2),

    ``(R + lam Q^T W^{-1} Q) gamma = Q^T Y``,  ``g = Y - lam W^{-1} Q gamma``,

    where ``gamma`` are the second derivatives at the interior knots.  The
    spline is then the natural cubic interpolant of ``g``.  Prior validation is
    assumed: ``x`` (n,) strictly increasing with n >= 3, ``Y`` (n, D), ``w``
    (n,) > 0, ``lam`` finite >= 0.  Used for 3 or 4 points (which scipy
    refuses) and, in the tests, as an independent oracle.
    """
    n = x.shape[0]
    h = np.diff(x)
    Q = np.zeros((n, n - 2))
    R = np.zeros((n - 2, n - 2))
    for j in range(n - 2):  # column j <-> interior knot j + 1
        Q[j, j] = 1.0 / h[j]
        Q[j + 1, j] = -1.0 / h[j] - 1.0 / h[j + 1]
        Q[j + 2, j] = 1.0 / h[j + 1]
        R[j, j] = (h[j] + h[j + 1]) / 3.0
        if j + 1 < n - 2:
            R[j, j + 1] = R[j + 1, j] = h[j + 1] / 6.0
    WinvQ = Q / w[:, None]
    gamma = np.linalg.solve(R + lam * Q.T @ WinvQ, Q.T @ Y)
    return Y - lam * WinvQ @ gamma


def _line_spline(x0: float, x1: float, y0: np.ndarray, y1: np.ndarray):
    """Degree-1 B-spline of the straight line through ``(x0, y0)`` and ``(x1, y1)``."""
    from scipy.interpolate import BSpline

    return BSpline(np.array([x0, x0, x1, x1]), np.stack([y0, y1]), 1, extrapolate=True)


def _weighted_line_ends(x: np.ndarray, Y: np.ndarray, w: np.ndarray):
    """The weighted least-squares straight line (the ``smooth = 0`` limit), n >= 2.

    Returns its values ``(y0, y1)`` at ``x[0]`` and ``x[-1]``.
    """
    xm = np.sum(w * x) / np.sum(w)
    Ym = (w @ Y) / np.sum(w)
    slope = (w * (x - xm)) @ (Y - Ym) / np.sum(w * (x - xm) ** 2)
    return Ym + slope * (x[0] - xm), Ym + slope * (x[-1] - xm)


def _fit(x: np.ndarray, Y: np.ndarray, w: np.ndarray, lam: float):
    """Kernel: the spline through merged points ``x`` (n,) increasing, ``Y`` (n, D)."""
    from scipy.interpolate import BSpline, make_interp_spline, make_smoothing_spline

    n = x.shape[0]
    if n == 1:
        return BSpline(np.array([x[0], x[0] + 1.0]), Y[:1], 0, extrapolate=True)
    if n == 2:
        return _line_spline(x[0], x[1], Y[0], Y[1])
    if np.isinf(lam):
        return _line_spline(x[0], x[-1], *_weighted_line_ends(x, Y, w))
    if n >= 5:
        return make_smoothing_spline(x, Y, w=w, lam=lam)
    g = Y if lam == 0.0 else _reference_smoothing_values(x, Y, w, lam)
    return make_interp_spline(x, g, k=3, bc_type="natural")


def _reinsch(x, Y, w, lam):
    """Natural cubic smoothing spline by the Reinsch algorithm, O(n) (G & S 1994, 2.3.3).

    Solves ``(R + lam Q^T W^{-1} Q) gamma = Q^T Y`` (see
    :func:`_reference_smoothing_values`), a symmetric positive definite
    pentadiagonal system, with LAPACK's banded Cholesky
    (:func:`scipy.linalg.solveh_banded`), then ``g = Y - lam W^{-1} Q gamma``.
    ``scipy.linalg`` costs no import here: numba has imported it already, for its
    own BLAS check, by the time a kernel has run.  Prior validation is assumed:
    ``x`` (n,) strictly increasing, ``Y`` (n, D), ``w`` (n,) > 0, ``lam`` finite
    >= 0, n >= 3.

    Returns ``g`` (n, D), the fitted values at the knots, and ``gamma`` (n, D), the
    second derivatives there (0 at both ends).
    """
    from scipy.linalg import solveh_banded

    h = np.diff(x)
    q0 = 1.0 / h[:-1]                   # Q[j, j], Q[j + 1, j], Q[j + 2, j] of column j
    q2 = 1.0 / h[1:]
    q1 = -q0 - q2
    m = q0.shape[0]
    ab = np.zeros((3, m))               # upper banded storage of R + lam Q^T W^-1 Q
    ab[2] = (h[:-1] + h[1:]) / 3.0 + lam * (q0 ** 2 / w[:-2] + q1 ** 2 / w[1:-1]
                                             + q2 ** 2 / w[2:])
    ab[1, 1:] = h[1:-1] / 6.0 + lam * (q1[:-1] * q0[1:] / w[1:-2]
                                       + q2[:-1] * q1[1:] / w[2:-1])
    ab[0, 2:] = lam * q2[:-2] * q0[2:] / w[2:-2]
    rhs = q0[:, None] * Y[:-2] + q1[:, None] * Y[1:-1] + q2[:, None] * Y[2:]
    gamma = np.zeros_like(Y)
    gamma[1:-1] = solveh_banded(ab, rhs)
    qg = np.zeros_like(Y)               # Q gamma
    qg[:-2] += q0[:, None] * gamma[1:-1]
    qg[1:-1] += q1[:, None] * gamma[1:-1]
    qg[2:] += q2[:, None] * gamma[1:-1]
    return Y - lam * qg / w[:, None], gamma


def _reinsch_clamped(x, Y, winv, lam, clamp_start, clamp_end):
    """The smoothing spline with fixed values and zero slopes at either end, O(n).

    Minimises ``sum_i (Y_i - f(x_i))**2 / winv_i + lam int f''**2`` over cubic
    splines with knots ``x`` (n,), where ``winv_i = 0`` fixes ``f(x_i) = Y_i`` (an
    infinite weight), subject to ``f'(x_0) = 0`` when ``clamp_start`` and
    ``f'(x_{n-1}) = 0`` when ``clamp_end``; a free end is natural (``f'' = 0``).
    For any cubic spline, ``f''`` is the piecewise-linear interpolant of its knot
    values ``gamma``, so ``int f''**2 = gamma^T G gamma`` with ``G`` the tridiagonal
    Gram matrix of the hat functions (``G_ii = (h_{i-1} + h_i) / 3``, ``G_{i,i+1} =
    h_i / 6``), and the continuity of ``f'`` at the interior knots and the end
    slopes read ``Q^T g = G gamma``, where column 0 of ``Q`` is ``(-1/h_0, 1/h_0)``
    and column n - 1 ``(1/h_{n-2}, -1/h_{n-2})`` (G & S 1994, Section 2.1, with the
    clamped end conditions in place of the natural ones).  The Reinsch argument then
    gives ``(G + lam Q^T W^{-1} Q) gamma = Q^T Y`` and ``g = Y - lam W^{-1} Q
    gamma`` over the columns of the free second derivatives: the interior knots and
    the clamped ends.  Prior validation is assumed: ``x`` strictly increasing,
    n >= 2, ``winv`` >= 0, ``lam`` finite >= 0; with no clamp, n >= 3.

    Returns ``g`` (n, D), the values at the knots, and ``gamma`` (n, D), the second
    derivatives there.
    """
    from scipy.linalg import solveh_banded

    n = x.shape[0]
    h = np.diff(x)
    inv = 1.0 / h
    # column j of Q has entries at rows j - 1, j, j + 1: qm, q0, qp
    qm = np.zeros(n)
    q0 = np.zeros(n)
    qp = np.zeros(n)
    qm[1:] = inv
    qp[:-1] = inv
    q0[1:-1] = -inv[:-1] - inv[1:]
    q0[0], q0[-1] = -inv[0], -inv[-1]
    gd = np.zeros(n)
    gd[:-1] += h / 3.0
    gd[1:] += h / 3.0
    go = h / 6.0                                        # G[j, j + 1]
    wp = np.concatenate([[0.0], winv, [0.0]])           # winv at rows j - 1, j, j + 1
    w_m, w_0, w_p = wp[:-2], wp[1:-1], wp[2:]
    diag = gd + lam * (qm ** 2 * w_m + q0 ** 2 * w_0 + qp ** 2 * w_p)
    off1 = go + lam * (q0[:-1] * qm[1:] * winv[:-1] + qp[:-1] * q0[1:] * winv[1:])
    off2 = lam * qp[:-2] * qm[2:] * winv[1:-1]
    lo = 0 if clamp_start else 1
    hi = n if clamp_end else n - 1
    m = hi - lo
    gamma = np.zeros_like(Y)
    if m > 0:
        ab = np.zeros((3, m))
        ab[2] = diag[lo:hi]
        ab[1, 1:] = off1[lo:hi - 1]
        ab[0, 2:] = off2[lo:hi - 2]
        Yp = np.concatenate([np.zeros((1,) + Y.shape[1:]), Y, np.zeros((1,) + Y.shape[1:])])
        rhs = (qm[:, None] * Yp[:-2] + q0[:, None] * Yp[1:-1]
               + qp[:, None] * Yp[2:])[lo:hi]
        gamma[lo:hi] = solveh_banded(ab, rhs)
    qg = q0[:, None] * gamma                            # Q gamma
    qg[:-1] += qm[1:, None] * gamma[1:]
    qg[1:] += qp[:-1, None] * gamma[:-1]
    return Y - lam * winv[:, None] * qg, gamma


def _held_values(x, Y, w, lam, x_new, holds):
    """Kernel: the spline of :func:`_values`, stopped at every hold.

    ``holds`` is a list of ``(t0, t1, value (D,), held (D,) bool)``, sorted and
    disjoint.  For every column, each hold it is held in splits the fit: between two
    holds (or a hold and an end of the data), the smoothing spline through the points
    strictly between them, with the value fixed and the slope zero where it meets a
    hold (:func:`_reinsch_clamped`); on the hold the column is constant.  A column held
    in no hold is :func:`_values`.  Prior validation is assumed, as in :func:`_values`,
    with ``x`` strictly increasing.
    """
    D = Y.shape[1]
    out = np.empty((x_new.shape[0], D))
    for d in range(D):
        mine = [(float(t0), float(t1), float(v[d])) for t0, t1, v, held in holds if held[d]]
        if not mine:
            out[:, d] = _values(x, Y[:, d:d + 1], w, lam, x_new)[:, 0]
            continue
        col = np.empty(x_new.shape[0])
        starts = [(-np.inf, None)] + [(t1, v) for _, t1, v in mine]
        stops = [(t0, v) for t0, _, v in mine] + [(np.inf, None)]
        for (a, va), (b, vb) in zip(starts, stops):
            sel = (x_new >= a) & (x_new <= b)
            inner = (x > a) & (x < b)
            xs, ys, winv = x[inner], Y[inner, d], 1.0 / w[inner]
            if va is not None:
                xs, ys, winv = np.r_[a, xs], np.r_[va, ys], np.r_[0.0, winv]
            if vb is not None:
                xs, ys, winv = np.r_[xs, b], np.r_[ys, vb], np.r_[winv, 0.0]
            if sel.any() and xs.size:
                col[sel] = _segment_values(xs, ys, winv, lam, va is not None,
                                           vb is not None, x_new[sel])
        for t0, t1, v in mine:
            col[(x_new >= t0) & (x_new <= t1)] = v
        out[:, d] = col
    return out


def _segment_values(x, y, winv, lam, clamp_start, clamp_end, x_new):
    """Values at ``x_new`` of one segment of :func:`_held_values` (``y`` (n,)).

    A free segment (no clamp) is :func:`_values`; a single point is a constant.
    """
    if x.shape[0] == 1:
        return np.full(x_new.shape[0], y[0])
    if not (clamp_start or clamp_end):
        return _values(x, y[:, None], 1.0 / winv, lam, x_new)[:, 0]
    g, gamma = _reinsch_clamped(x, y[:, None], winv, float(lam), clamp_start, clamp_end)
    return _eval_pieces(x, g, gamma, x_new)[:, 0]


def _eval_pieces(x, g, gamma, x_new):
    """Values at ``x_new`` of a natural cubic spline (G & S eq. 2.5).

    The spline has knot values ``g`` (n, D) and second derivatives ``gamma`` (n, D) at
    knots ``x`` (n,).

    Outside ``[x[0], x[-1]]`` the end pieces are continued, as
    ``BSpline(extrapolate=True)`` and csaps do.
    """
    i = np.clip(np.searchsorted(x, x_new, side="right") - 1, 0, x.shape[0] - 2)
    h = (x[i + 1] - x[i])[:, None]
    a = (x_new - x[i])[:, None]             # t - x_i
    b = (x[i + 1] - x_new)[:, None]         # x_{i+1} - t
    return ((a * g[i + 1] + b * g[i]) / h
            - a * b / 6.0 * ((1.0 + a / h) * gamma[i + 1] + (1.0 + b / h) * gamma[i]))


def _values(x: np.ndarray, Y: np.ndarray, w: np.ndarray, lam: float,
            x_new: np.ndarray) -> np.ndarray:
    """Kernel: the values at ``x_new`` of :func:`_fit`'s spline, without SciPy."""
    n = x.shape[0]
    if n == 1:
        return np.repeat(Y[:1], x_new.shape[0], axis=0)
    if n == 2 or np.isinf(lam):
        y0, y1 = (Y[0], Y[1]) if n == 2 else _weighted_line_ends(x, Y, w)
        u = ((x_new - x[0]) / (x[-1] - x[0]))[:, None]
        return (1.0 - u) * y0 + u * y1
    g, gamma = _reinsch(x, Y, w, float(lam))
    return _eval_pieces(x, g, gamma, x_new)


# ----------------------------------------------------------------------------- public API
def _validate(x, Y, weights):
    x = check_array(x, "x", ndim=1)
    Y = check_array(Y, "Y", allow_nan=True)
    if Y.ndim not in (1, 2):
        raise ValueError(f"Y should be a 1-D (n,) or 2-D (n, D) array, got an array with "
                         f"shape {Y.shape}.")
    w = check_array(weights, "weights", ndim=1)
    if Y.shape[0] != x.shape[0] or w.shape[0] != x.shape[0]:
        raise ValueError(f"x, Y and weights should have the same number of points, got "
                         f"x.shape = {x.shape}, Y.shape = {Y.shape}, "
                         f"weights.shape = {w.shape}.")
    if (w < 0).any():
        i = int(np.flatnonzero(w < 0)[0])
        raise ValueError(f"weights should be >= 0, got weights[{i}]={float(w[i])!r}.")
    if not (w > 0).any():
        raise ValueError(f"weights should have at least one positive entry, got all "
                         f"{w.shape[0]} weights equal to 0.")
    Y2 = Y[:, None] if Y.ndim == 1 else Y
    bad = np.isnan(Y2).any(axis=1) & (w > 0)
    if bad.any():
        raise ValueError(f"Y should be finite where weights > 0; {int(bad.sum())} weighted "
                         f"point(s) have NaN, the first at index {int(np.flatnonzero(bad)[0])}"
                         " (give null key points weight 0 or leave them out).")
    return x, Y, Y2, w


def smoothing_spline(x: ArrayLike, Y: ArrayLike, weights: ArrayLike, *,
                     smooth: float = 0.975):
    """Fit the weighted cubic smoothing spline of Section IV-C.

    Minimises, independently for each column d of ``Y``,

    ``smooth * sum_i w_i (Y[i, d] - f_d(x_i))**2 + (1 - smooth) * int f_d''(t)**2 dt``

    (MATLAB ``csaps(x, Y, smooth, [], w)``), via
    :func:`scipy.interpolate.make_smoothing_spline` with
    ``lam = (1 - smooth) / smooth``.  ``x`` is time in **seconds**: the value of
    ``smooth`` is tied to that unit (see the module docstring).

    Before fitting, points are prepared exactly:

    * points with weight 0 are dropped (they do not enter the objective), so
      their ``Y`` may be NaN -- convenient for null key points;
    * points sharing the same ``x`` (key points of several demonstrations at
      one time) are merged into one with the summed weight ``W = sum w_i`` and
      the weighted mean ``y_bar = sum w_i y_i / W``.  This changes the
      objective only by a constant, because for any value ``f``,
      ``sum_i w_i (y_i - f)**2 = W (y_bar - f)**2 + sum_i w_i (y_i - y_bar)**2``
      (the cross term ``2 (y_bar - f) sum_i w_i (y_i - y_bar)`` is zero), so
      the minimiser is unchanged.

    With n distinct remaining points:

    * n >= 5: :func:`~scipy.interpolate.make_smoothing_spline`;
    * n = 3 or 4 (scipy needs 5): the same minimiser, from the Reinsch normal
      equations, as a natural cubic B-spline;
    * n = 2: the straight line through both points (it has zero roughness
      and zero residual, so it is the exact minimiser for every ``smooth``);
    * n = 1: the constant ``Y`` of that point.

    ``smooth = 1`` is the natural cubic interpolant (``lam = 0``) and
    ``smooth = 0`` the weighted least-squares straight line, as in csaps.

    Parameters
    ----------
    x : array-like, shape (n,)
        Times in seconds, in any order, ties allowed.
    Y : array-like, shape (n, D) or (n,)
        Values; NaN allowed only where the weight is 0.
    weights : array-like, shape (n,)
        Non-negative weights w_i (eq. 7), at least one positive.
    smooth : float in [0, 1], default 0.975
        csaps' ``p``, the paper's "lambda = 0.975".

    Returns
    -------
    scipy.interpolate.BSpline
        Callable: ``spline(t)`` has shape ``(len(t), D)`` (or ``(len(t),)``
        for 1-D ``Y``).  Outside ``[min x, max x]`` it extrapolates with its
        end polynomial pieces, as csaps does.
    """
    x, Y, Y2, w = _validate(x, Y, weights)
    lam = smooth_to_lam(smooth)
    xu, Yu, wu = _merge_points(x, Y2, w)
    spl = _fit(xu, Yu, wu, lam)
    return _squeeze(spl) if Y.ndim == 1 else spl


def _squeeze(spl):
    """Turn a spline with coefficients (n_coef, 1) into a scalar-valued one."""
    from scipy.interpolate import BSpline

    return BSpline(spl.t, spl.c[:, 0], spl.k, extrapolate=spl.extrapolate)


def fit_evaluate(x: ArrayLike, Y: ArrayLike, weights: ArrayLike, x_new: ArrayLike, *,
                 smooth: float = 0.975) -> np.ndarray:
    """The values at ``x_new`` of :func:`smoothing_spline`, computed without SciPy.

    The same minimiser and the same extrapolation (the end cubic pieces), from the
    O(n) Reinsch solution :func:`_reinsch`; see the module notes for why.

    Parameters
    ----------
    x, Y, weights, smooth
        As in :func:`smoothing_spline`.
    x_new : array-like, shape (K,)
        Times in seconds, e.g. every sampling period of the generalized
        trajectory X_gen.

    Returns
    -------
    ndarray, shape (K, D)
        ``(K,)`` when ``Y`` is 1-D.
    """
    x, Y, Y2, w = _validate(x, Y, weights)
    lam = smooth_to_lam(smooth)
    x_new = check_array(x_new, "x_new", ndim=1, min_rows=0)
    out = _values(*_merge_points(x, Y2, w), lam, x_new)
    return out[:, 0] if Y.ndim == 1 else out


#: The paper's mean state duration (s): 5522 frames over N_s = 83 states at 100 Hz
#: (Section V-A), the time scale at which its lambda = 0.975 was chosen.
PAPER_STATE_DURATION = 5522 / 83 / 100.0


def effective_smoothing(smooth, state_duration):
    """The p of csaps, with time in seconds, equivalent to the paper's p at our time scale.

    MATLAB's ``csaps(x, y, p)`` minimises ``p sum w (y - f)^2 + (1 - p) int f''^2 dx``,
    so its p depends on the unit of x: stretching time by a factor a divides the
    roughness term by a^3. The paper's lambda = 0.975 was tuned with time in seconds
    on demonstrations whose HMM states lasted 0.665 s on average. We keep the same
    smoothing *relative to the state duration*: time is measured in units of
    ``state_duration / PAPER_STATE_DURATION``, so

        lam_seconds = (1 - p) / p * (state_duration / 0.665) ** 3.

    On data like the paper's this is the paper's setting; on a task three times
    faster it smooths 27 times less in seconds, instead of cutting its corners (the
    synthetic panel at 30 % of its length: corner errors of 40 mm with the plain
    seconds reading, under 10 mm with this one).

    Parameters
    ----------
    smooth : float in (0, 1]
        The paper's p.
    state_duration : float
        Mean state duration (s) of this fit: the generalized duration over N_s.

    Returns
    -------
    float
        p for :func:`keytraj.spline.fit_evaluate` (time in seconds).
    """
    lam = (1.0 - smooth) / smooth * (state_duration / PAPER_STATE_DURATION) ** 3
    return 1.0 / (1.0 + lam)


def fit_key_points(times, points, weights, *, duration: float, rate: float, smooth: float,
                   n_states: int, null_mask=None, holds=None, motion_duration=None):
    """Section IV-C: X_gen, the weighted smoothing spline through all key points.

    Parameters
    ----------
    times : ndarray (M, K) or (K,)
        Key-point times (s): every member of every cluster, or one time per cluster
        when ``points`` holds one point per cluster.
    points : ndarray (M, K, D) or (K, D)
        The key points (NaN where null), or one point per cluster.
    weights : ndarray (K,) or (M, K)
        Per cluster (broadcast over its members) or per point.
    duration : float
        Seconds of X_gen; it is sampled at ``rate`` from 0 to ``duration``.
    rate : float
        Hz.
    smooth : float
        The paper's p (0.975), read at the paper's time scale
        (:func:`effective_smoothing` with the mean state duration ``duration / n_states``).
    n_states : int
        N_s.
    null_mask : ndarray (M, K) bool, optional
        Null key points, left out (the paper: "not used for weighting or
        interpolation").
    holds : list of (float, float, ndarray (D,), ndarray (D,) bool), optional
        Stops ``(start, end, value, held)`` (s), sorted and disjoint: on
        ``[start, end]`` every held column is constant at its ``value``, and the
        spline meets it with that value and zero velocity from both sides (the key
        points inside a stop are left out of the held columns; see
        :func:`_held_values`).  ``None`` or empty: the plain spline.
    motion_duration : float, optional
        The duration the smoothing is read at (``duration / n_states`` is the mean
        state duration of :func:`effective_smoothing`): the duration without the
        stops, so that inserting a stop does not change how the motion is smoothed.
        Default ``duration``.

    Returns
    -------
    time : ndarray (n,)
    trajectory : ndarray (n, D)
    p : float
        The csaps p (time in seconds) that was used.
    """
    times = np.asarray(times, dtype=float)
    points = np.asarray(points, dtype=float)
    w = np.broadcast_to(np.asarray(weights, dtype=float), times.shape)
    if null_mask is not None:
        ok = ~np.asarray(null_mask)
        times, points, w = times[ok], points[ok], w[ok]
    elif times.ndim == 2:
        times, points, w = times.ravel(), points.reshape(-1, points.shape[-1]), w.ravel()
    n_out = int(round(duration * rate)) + 1
    time = np.arange(n_out) / rate
    p = effective_smoothing(smooth, (duration if motion_duration is None
                                     else motion_duration) / n_states)
    if not holds:
        return time, np.asarray(fit_evaluate(times, points, w, time, smooth=p),
                                dtype=float), p
    x, Y, Y2, w = _validate(times, points, w)
    xu, Yu, wu = _merge_points(x, Y2, w)
    values = _held_values(xu, Yu, wu, smooth_to_lam(p), time,
                          [(float(a), float(b), np.atleast_1d(np.asarray(v, dtype=float)),
                            np.atleast_1d(np.asarray(h, dtype=bool)))
                           for a, b, v, h in holds])
    return time, values.reshape(time.shape[0], -1) if Y.ndim == 2 else values[:, 0], p
