"""Banded multidimensional dynamic time warping (paper Section IV-A, eqs. 3 and 4).

Notation follows the paper: a reference sequence ``r_1 .. r_R`` (here 0-based rows
``u = 0 .. R-1`` of ``reference``) and a test sequence ``f_1 .. f_F`` (rows
``v = 0 .. F-1`` of ``test``), both with ``D`` dimensions.

Conventions
-----------
Local cost, eq. (4)
    ``H(u, v) = sum_d |r_u^(d) - f_v^(d)|``: the sum over dimensions of the
    per-dimension absolute differences (the paper writes the 2-norm of each scalar
    difference, which is its absolute value).  This is the city-block (l1) distance
    between the frames, *not* their Euclidean distance.
Recurrence, eq. (3)
    ``g(u, v) = H(u, v) + min(g(u-1, v-1), g(u-1, v), g(u, v-1))`` with the boundary
    conditions ``g_1 = (1, 1)`` and ``g_end = (R, F)`` (0-based: the path starts at
    ``(0, 0)`` and ends at ``(R-1, F-1)``).  The returned cost is ``g(R, F)``: the plain
    sum of the local costs along the path, with no normalisation by its length.
    Ties are broken in the order diagonal, then ``(u-1, v)``, then ``(u, v-1)``, as in
    tslearn.
Band (the paper's shape-preserving constraint, after Sakoe and Chiba)
    Row ``u`` may only use the test indices ``v`` with
    ``|v - u (F-1)/(R-1)| <= w``, a band of half-width ``w`` test frames around the
    *normalised* diagonal from ``(0, 0)`` to ``(R-1, F-1)``, so unequal lengths work.
    ``w = min(F-1, max(ceil(band * F), w_min))`` where ``w_min`` is the narrowest
    half-width for which a warping path exists (see :func:`band_width`).

Layers
------
``_dtw_window_kernel`` and ``_backtrack_window_kernel`` are numba kernels over
validated, contiguous arrays (``_dtw_band_kernel`` and ``_backtrack_kernel`` call them
with rows of a fixed stride); :func:`dtw` validates and calls them. The tests compare
them with a plain NumPy O(R F) oracle (``tests/test_dtw.py``) and with dtaidistance.
"""
from __future__ import annotations

import math
import numbers
import warnings

import numba
import numpy as np
from numpy.typing import ArrayLike

from ._validation import InputError, KeytrajWarning, check_array, check_float, check_int

__all__ = ["dtw", "dtw_many", "dtw_path_to_map", "band_width", "dtw_barycenter", "dba_update",
           "MULTISCALE_RADIUS"]

# Direction codes stored (as int8) for the backtracking.
_START, _DIAG, _UP, _LEFT = 0, 1, 2, 3


# ---------------------------------------------------------------------------
# Band geometry
# ---------------------------------------------------------------------------
def _min_band_width(n_ref: int, n_test: int) -> int:
    """Narrowest integer half-width ``w`` for which a warping path exists.

    Prior validation of ``n_ref >= 1`` and ``n_test >= 1`` is assumed.  See
    :func:`band_width` for the derivation.
    """
    R, F = n_ref, n_test
    if R == 1:
        return F - 1  # the single row must hold every test frame
    if F == 1:
        return 0
    u = np.arange(R - 1, dtype=np.int64)
    num = u * (F - 1)                       # c_u = num / (R-1)
    floor_cu = num // (R - 1)
    ceil_cnext = -((-(num + (F - 1))) // (R - 1))
    # consecutive rows touch: lo_{u+1} <= hi_u + 1  <=>  2w >= ceil(c_{u+1}) - floor(c_u) - 1
    gap = int((ceil_cnext - floor_cu - 1).max())
    w = max(0, -(-gap // 2))
    # every row non-empty: a fractional centre needs w >= 1 (only integer w are used)
    if (F - 1) % (R - 1) != 0:
        w = max(w, 1)
    return min(w, F - 1)


def _resolve_band(n_ref: int, n_test: int, band) -> tuple[int, int, int]:
    """Validate ``band`` and return ``(w, w_requested, w_min)`` without warning."""
    n_ref = check_int(n_ref, "n_ref", min_value=1)
    n_test = check_int(n_test, "n_test", min_value=1)
    w_min = _min_band_width(n_ref, n_test)
    full = n_test - 1
    if band is None:
        return full, full, w_min
    if isinstance(band, numbers.Real) and not isinstance(band, bool) and math.isinf(band) \
            and band > 0:
        return full, full, w_min
    band = check_float(band, "band", min_value=0.0)
    if band >= 1.0:
        return full, full, w_min
    # round() guards against 0.07 * 100 = 7.000000000000001 becoming 8
    w_req = min(math.ceil(round(band * n_test, 9)), full)
    return max(w_req, w_min), w_req, w_min


def _warn_widened(n_ref, n_test, band, w_req, w_min, stacklevel):
    warnings.warn(
        f"band={band} gives a half-width of w={w_req} test frames, narrower than the "
        f"w={w_min} needed for a warping path to exist between R={n_ref} reference and "
        f"F={n_test} test frames; the band was widened to w={w_min}.",
        KeytrajWarning, stacklevel=stacklevel + 1)


def band_width(n_ref: int, n_test: int, band: float | None) -> int:
    """Half-width ``w`` (in test frames) of the DTW band actually used.

    Parameters
    ----------
    n_ref : int
        Length ``R >= 1`` of the reference sequence.
    n_test : int
        Length ``F >= 1`` of the test sequence.
    band : float or None
        Requested half-width as a fraction of ``F`` (``>= 0``).  ``None`` or a value
        ``>= 1`` means unconstrained.

    Returns
    -------
    w : int
        ``min(F - 1, max(ceil(band * F), w_min))``; ``F - 1`` when unconstrained (that
        band holds every cell).  Row ``u`` of the cost matrix may use the test indices
        ``v`` with ``|v - u (F-1)/(R-1)| <= w``.

    Warns
    -----
    KeytrajWarning
        If ``ceil(band * F) < w_min`` and the band is widened to ``w_min`` (never when
        ``R == 1``, where the only path is the single row).

    Notes
    -----
    ``w_min`` is the narrowest half-width for which a monotone, continuous path from
    ``(0, 0)`` to ``(R-1, F-1)`` stays inside the band.  With the centre
    ``c_u = u s``, ``s = (F-1)/(R-1)``, row ``u`` holds the interval
    ``lo_u = max(0, ceil(c_u - w)) .. hi_u = min(F-1, floor(c_u + w))``.  Both bounds
    are non-decreasing in ``u``, every cell is reached from ``(u, lo_u)`` by horizontal
    moves, and a path exists if and only if every row is non-empty and consecutive rows
    touch, ``lo_{u+1} <= hi_u + 1`` (a diagonal step).  In the continuous limit:

    * row direction (``F > R``): the windows of rows ``u`` and ``u+1`` are shifted by
      ``s``, so they touch iff ``2w + 1 >= s``, i.e. ``w >= (s - 1)/2``;
    * column direction (``F < R``): the windows of columns ``v`` and ``v+1``, of
      half-width ``w/s`` rows, are shifted by ``1/s``, so ``w/s >= (1/s - 1)/2``, i.e.
      ``w >= (1 - s)/2 < 1/2``, met by any ``w >= 1``.

    Because ``w`` is an integer and the centres are fractional, the exact rule used is
    ``w_min = max_u ceil((ceil(c_{u+1}) - floor(c_u) - 1)/2)``, raised to 1 when some
    ``c_u`` is fractional (so that no row is empty), computed in integer arithmetic.
    ``R == 1``: ``w_min = F - 1``; ``F == 1``: ``w_min = 0``.

    Examples
    --------
    >>> band_width(100, 100, 0.1)
    10
    >>> band_width(100, 100, None)
    99
    """
    w, w_req, w_min = _resolve_band(n_ref, n_test, band)
    if w_req < w_min and n_ref > 1:
        _warn_widened(n_ref, n_test, band, w_req, w_min, stacklevel=2)
    return w


def _band_bounds(n_ref: int, n_test: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """First and last allowed test index of every row, each ``(R,)`` int64."""
    R, F = n_ref, n_test
    if R == 1:
        return np.zeros(1, np.int64), np.full(1, min(w, F - 1), np.int64)
    num = np.arange(R, dtype=np.int64) * (F - 1)
    span = w * (R - 1)
    lo = np.maximum(0, -((span - num) // (R - 1)))          # ceil((num - span)/(R-1))
    hi = np.minimum(F - 1, (num + span) // (R - 1))
    return np.ascontiguousarray(lo), np.ascontiguousarray(hi)


# ---------------------------------------------------------------------------
# Kernels
# ---------------------------------------------------------------------------
def _dtw_band_kernel(reference, test, lo, hi, width, store_directions):
    """Banded DTW forward pass, eqs. (3) and (4).

    Prior validation is assumed: ``reference`` (R, D) and ``test`` (F, D) C-contiguous
    float64 and finite; ``lo``, ``hi`` (R,) int64 band bounds with a path inside them;
    ``width >= max(hi - lo + 1)``.  :func:`_dtw_window_kernel` with rows of a
    fixed stride ``width`` (a Python wrapper: jitted, it cost 0.6 s more to compile
    on the first run and nothing less to run).

    Returns
    -------
    cost : float
        ``g(R-1, F-1)``.
    directions : ndarray, int8, (R, width) or (0, width)
        ``directions[u, v - lo[u]]`` is the predecessor code of cell ``(u, v)``:
        0 start, 1 diagonal, 2 ``(u-1, v)``, 3 ``(u, v-1)``.
    last_row : ndarray, float64, (width,)
        Accumulated costs of the last row (one of the two rows ever stored).
    """
    n_ref = reference.shape[0]
    starts = np.arange(n_ref + 1, dtype=np.int64) * width
    cost, flat, last = _dtw_window_kernel(reference, test, lo, hi, starts, store_directions)
    return cost, flat.reshape((n_ref if store_directions else 0, width)), last


def _backtrack_kernel(directions, lo, n_test):
    """Follow the direction codes from ``(R-1, F-1)`` back to ``(0, 0)``.

    Returns the path, ``(P, 2)`` int64 of ``(u, v)`` in increasing order.
    """
    starts = np.arange(directions.shape[0] + 1, dtype=np.int64) * directions.shape[1]
    return _backtrack_window_kernel(directions.reshape(-1), lo, starts, n_test)


@numba.njit(cache=True, nogil=True)
def _dtw_window_kernel(reference, test, lo, hi, starts, store_directions):
    """DTW restricted to an arbitrary window, eqs. (3) and (4), with ragged storage.

    Same recurrence and tie order as :func:`_dtw_band_kernel`, but row ``u`` holds
    the test indices ``lo[u] .. hi[u]`` of a window of any shape (the projection
    of a coarse path in :func:`_multiscale_dtw`), and the direction codes are
    stored flat: cell ``(u, v)`` at ``starts[u] + v - lo[u]``, ``starts`` (R + 1,)
    the cumulative row widths.  Memory is the number of cells in the window,
    never ``R x max width``.  ``lo`` and ``hi`` must be non-decreasing with a path
    inside them.

    Returns ``(cost, directions, last_row)``: ``directions`` (starts[R],) int8, or
    empty when not ``store_directions`` (then memory is two cost rows), and the
    accumulated costs of the last row.
    """
    n_ref, n_dim = reference.shape
    inf = np.inf
    width = 0
    for u in range(n_ref):
        if hi[u] - lo[u] + 1 > width:
            width = hi[u] - lo[u] + 1
    prev = np.full(width, inf)
    cur = np.full(width, inf)
    directions = np.zeros(starts[n_ref] if store_directions else 0, dtype=np.int8)
    plo = 0
    phi = -1
    for u in range(n_ref):
        ulo = lo[u]
        uhi = hi[u]
        base = starts[u]
        for v in range(ulo, uhi + 1):
            h = 0.0
            for d in range(n_dim):
                h += abs(reference[u, d] - test[v, d])
            if u == 0 and v == 0:
                best = 0.0
                code = _START
            else:
                best = inf
                code = _START
                if plo <= v - 1 <= phi:
                    x = prev[v - 1 - plo]
                    if x < best:
                        best = x
                        code = _DIAG
                if plo <= v <= phi:
                    x = prev[v - plo]
                    if x < best:
                        best = x
                        code = _UP
                if v - 1 >= ulo:
                    x = cur[v - 1 - ulo]
                    if x < best:
                        best = x
                        code = _LEFT
            cur[v - ulo] = h + best
            if store_directions:
                directions[base + v - ulo] = code
        prev, cur = cur, prev
        plo = ulo
        phi = uhi
    return prev[hi[n_ref - 1] - lo[n_ref - 1]], directions, prev


@numba.njit(cache=True, nogil=True)
def _backtrack_window_kernel(directions, lo, starts, n_test):
    """:func:`_backtrack_kernel` for the flat storage of :func:`_dtw_window_kernel`."""
    n_ref = lo.shape[0]
    path = np.empty((n_ref + n_test - 1, 2), dtype=np.int64)
    u = n_ref - 1
    v = n_test - 1
    k = n_ref + n_test - 2
    while True:
        path[k, 0] = u
        path[k, 1] = v
        code = directions[starts[u] + v - lo[u]]
        if code == _START:
            break
        if code == _DIAG:
            u -= 1
            v -= 1
        elif code == _UP:
            u -= 1
        else:
            v -= 1
        k -= 1
    return path[k:].copy()


@numba.njit(cache=True, nogil=True)
def _project_path(path, n_ref, n_test, radius):
    """Window (lo, hi), each (R,) int64, around a path of the half-length sequences.

    Coarse cell ``(U, V)`` covers the fine rows ``2U, 2U + 1`` and columns ``2V,
    2V + 1`` (clipped to ``R - 1``, ``F - 1``); the covered cells are then widened
    by ``radius`` rows and columns each way.  Both bounds are non-decreasing and the
    projected cells form a connected staircase, so a warping path lies inside.
    """
    lo = np.full(n_ref, n_test, dtype=np.int64)
    hi = np.full(n_ref, -1, dtype=np.int64)
    for k in range(path.shape[0]):
        for du in range(2):
            u = 2 * path[k, 0] + du
            if u >= n_ref:
                continue
            v0 = 2 * path[k, 1]
            v1 = min(v0 + 1, n_test - 1)
            if v0 < lo[u]:
                lo[u] = v0
            if v1 > hi[u]:
                hi[u] = v1
    # a fine row can be missed only past the coarse end (odd R): copy its neighbour
    for u in range(1, n_ref):
        if hi[u] < 0:
            lo[u] = lo[u - 1]
            hi[u] = hi[u - 1]
    out_lo = np.empty(n_ref, dtype=np.int64)
    out_hi = np.empty(n_ref, dtype=np.int64)
    for u in range(n_ref):
        out_lo[u] = max(0, lo[max(0, u - radius)] - radius)
        out_hi[u] = min(n_test - 1, hi[min(n_ref - 1, u + radius)] + radius)
    out_lo[0] = 0
    out_hi[n_ref - 1] = n_test - 1
    return out_lo, out_hi


def _window_ok(lo, hi, n_test):
    """Whether a warping path from (0, 0) to (R-1, F-1) lies inside the window."""
    return bool(lo[0] == 0 and hi[-1] == n_test - 1 and np.all(lo <= hi)
                and np.all(lo[1:] <= hi[:-1] + 1) and np.all(np.diff(lo) >= 0)
                and np.all(np.diff(hi) >= 0))


def _halve(x):
    """Mean of consecutive frame pairs, (N, D) -> (ceil(N / 2), D); an odd last frame stays."""
    n = x.shape[0]
    h = n // 2
    out = np.empty(((n + 1) // 2, x.shape[1]))
    out[:h] = 0.5 * (x[0:2 * h:2] + x[1:2 * h:2])
    if n % 2:
        out[h] = x[n - 1]
    return out


def _window_dtw(ref, tst, lo, hi):
    """Cost and path of DTW inside the window ``lo .. hi`` (ragged storage)."""
    starts = np.zeros(lo.shape[0] + 1, dtype=np.int64)
    np.cumsum(hi - lo + 1, out=starts[1:])
    cost, directions, _ = _dtw_window_kernel(ref, tst, lo, hi, starts, True)
    return float(cost), _backtrack_window_kernel(directions, lo, starts, tst.shape[0])


def _multiscale_dtw(ref, tst, band, max_cells, radius):
    """Coarse-to-fine DTW (as FastDTW, Salvador and Chan 2007) inside the band.

    Both sequences are halved (pair means) until the band of the coarse pair holds
    at most ``max_cells`` cells; that level is solved exactly with the same
    fractional ``band``; each finer level is then solved inside the projection of
    the coarser path widened by ``radius`` frames, intersected with its own band
    (kept unintersected in the rare case the intersection would leave no path).
    Cost and memory are ``O((R + F) radius)`` per level, so linear in the length.
    Returns ``(cost, path)`` at full resolution.
    """
    levels = [(ref, tst)]
    while True:
        r, f = levels[-1]
        w = _resolve_band(r.shape[0], f.shape[0], band)[0]
        cells = r.shape[0] * (2 * w + 1)
        if cells <= max_cells or min(r.shape[0], f.shape[0]) <= 4 * radius + 4:
            break
        levels.append((_halve(r), _halve(f)))
    r, f = levels[-1]
    w = _resolve_band(r.shape[0], f.shape[0], band)[0]
    lo, hi = _band_bounds(r.shape[0], f.shape[0], w)
    cost, path = _window_dtw(r, f, lo, hi)
    for r, f in reversed(levels[:-1]):
        n_r, n_f = r.shape[0], f.shape[0]
        lo, hi = _project_path(path, n_r, n_f, int(radius))
        w = _resolve_band(n_r, n_f, band)[0]
        blo, bhi = _band_bounds(n_r, n_f, w)
        lo2, hi2 = np.maximum(lo, blo), np.minimum(hi, bhi)
        if _window_ok(lo2, hi2, n_f):
            lo, hi = lo2, hi2
        cost, path = _window_dtw(r, f, lo, hi)
    return cost, path


# ---------------------------------------------------------------------------
# Validating wrappers
# ---------------------------------------------------------------------------
def _as_series(x, name: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} should be a numeric array, got {type(x).__name__}: "
                         f"{exc}") from None
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise InputError(f"{name} should be a 1-D (F,) or 2-D (F, D) array, got an array "
                         f"with shape {arr.shape}.")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise InputError(f"{name} should have at least one frame and one dimension, got "
                         f"shape {arr.shape}.")
    try:
        return check_array(arr, name, ndim=2)
    except ValueError as exc:
        raise InputError(str(exc)) from None


#: Default ``radius`` (frames at each level) of the coarse-to-fine solver.
MULTISCALE_RADIUS = 16


def dtw(reference: ArrayLike, test: ArrayLike, *, band: float | None = 0.1,
        return_path: bool = True, max_cells: int | None = None,
        radius: int = MULTISCALE_RADIUS):
    """Banded multidimensional DTW of ``test`` against ``reference`` (eqs. 3 and 4).

    Parameters
    ----------
    reference : array_like, shape (R, D) or (R,)
        Reference sequence ``r_1 .. r_R``; a 1-D input is one dimension (D = 1).
    test : array_like, shape (F, D) or (F,)
        Test sequence ``f_1 .. f_F`` with the same D.
    band : float or None, default 0.1
        Half-width of the band as a fraction of ``F``: row ``u`` may use the test
        indices ``v`` with ``|v - u (F-1)/(R-1)| <= w``,
        ``w = min(F-1, max(ceil(band * F), w_min))`` (see :func:`band_width`).
        ``None`` or ``band >= 1`` means unconstrained.
    return_path : bool, default True
        Also backtrack the path.  ``False`` returns the cost alone and stores only
        two cost rows (O(w) memory).
    max_cells : int, optional
        Cell budget of the exact banded solver.  ``None`` (default): always exact,
        whatever the size.  Otherwise, when the band holds more than ``max_cells``
        cells (``R (2w + 1)``, which grows with the square of the length for a
        fractional band), the coarse-to-fine solver is used instead (see Notes):
        its cost is linear in ``R + F``.  The learner passes
        ``TrajectoryLearner.dtw_max_cells`` (default 2**24: exact at the paper's
        size, 5500 frames with ``band = 0.1``).
    radius : int, default 16
        Half-width (frames) by which the coarse-to-fine solver widens the projected
        path at each level; only used above ``max_cells``.

    Returns
    -------
    cost : float
        ``g(R, F)``: the sum of the local costs ``H(u, v) = sum_d |r_u^(d) - f_v^(d)|``
        (eq. 4, city-block distance) along the optimal path, not normalised.
    path : ndarray, int64, shape (P, 2)
        The warping path ``G`` as rows ``(u, v)``, from ``(0, 0)`` to ``(R-1, F-1)``,
        each step one of ``(1, 0)``, ``(0, 1)``, ``(1, 1)``;
        ``max(R, F) <= P <= R + F - 1``.  Only if ``return_path``.

    Raises
    ------
    InputError
        If an input is not 1-D or 2-D, is empty, holds NaN or inf, or the two
        dimensionalities differ.

    Warns
    -----
    KeytrajWarning
        If the band is too narrow for a path to exist and is widened.

    Notes
    -----
    Memory grows with the band, not with ``R x F``: two float64 cost rows of width
    ``W <= 2w + 1``, the int8 backtracking codes in ``(R, W)`` band storage, and the
    ``(R,)`` row bounds.  Time is ``O(R W D)``.  Ties are broken diagonal first, then
    ``(u-1, v)``, then ``(u, v-1)``.

    ``band`` stays a *fraction* of the length, so the exact band holds
    ``~ 2 band R F`` cells: quadratic.  Above ``max_cells`` the coarse-to-fine solver
    (FastDTW's scheme, Salvador and Chan 2007) halves both sequences (means of frame
    pairs) until their band fits in ``max_cells``, solves that level exactly with
    the same fractional band, and refines level by level inside the projected path
    widened by ``radius`` frames and intersected with that level's band: time and
    memory ``O((R + F) radius D)`` per level, linear in the length.  It is an
    approximation of the exact banded optimum: on the synthetic painting panel
    (12 demonstrations, forced to the multiscale solver) the key-point times it gives
    differ from the exact solver's by at most a few frames (see ``tests/test_dtw.py``
    and ``benchmarks/bench_scale.py``).

    Examples
    --------
    >>> cost, path = dtw([1, 2, 3], [1., 2., 2., 3.], band=None)
    >>> cost
    0.0
    >>> path.tolist()
    [[0, 0], [1, 1], [1, 2], [2, 3]]

    The local cost sums the absolute differences over dimensions (3 + 4 here, not
    sqrt(5) + sqrt(17)), and the total is not divided by the path length:

    >>> dtw([[0, 0]], [[1, 2], [3, -1]])[0]
    7.0
    """
    ref = _as_series(reference, "reference")
    tst = _as_series(test, "test")
    if ref.shape[1] != tst.shape[1]:
        raise InputError(f"reference and test should have the same number of dimensions "
                         f"D, got reference.shape={ref.shape} and test.shape={tst.shape}.")
    if not isinstance(return_path, (bool, np.bool_)):
        raise TypeError(f"return_path should be a bool, got {return_path!r}.")
    if max_cells is not None:
        max_cells = check_int(max_cells, "max_cells", min_value=1)
    radius = check_int(radius, "radius", min_value=1)
    n_ref, n_test = ref.shape[0], tst.shape[0]
    w, w_req, w_min = _resolve_band(n_ref, n_test, band)
    if w_req < w_min and n_ref > 1:
        _warn_widened(n_ref, n_test, band, w_req, w_min, stacklevel=2)
    if max_cells is not None and n_ref * (2 * w + 1) > max_cells:
        cost, path = _multiscale_dtw(ref, tst, band, max_cells, radius)
        return (cost, path) if return_path else cost
    lo, hi = _band_bounds(n_ref, n_test, w)
    width = int((hi - lo).max()) + 1
    cost, directions, _ = _dtw_band_kernel(ref, tst, lo, hi, width, bool(return_path))
    if not return_path:
        return float(cost)
    return float(cost), _backtrack_kernel(directions, lo, n_test)


def dtw_many(reference, tests, *, band=0.1, max_cells=None):
    """:func:`dtw` of every test series against one reference, on a thread per core.

    The alignments are independent and the kernels release the GIL, so they run in
    parallel (0.42 s -> 0.23 s on 2 cores for the paper's experiment 1).  A band too
    narrow for a path is widened, as :func:`dtw` does; instead of a warning per
    series, each distinct message is returned once.

    Parameters
    ----------
    reference : ndarray (R, D)
    tests : list of ndarray (F_m, D)
    band, max_cells
        As in :func:`dtw`.

    Returns
    -------
    results : list of (cost, path)
        In the order of ``tests``.
    widened : list of str
        The distinct band-widening messages, in the order first seen.
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", KeytrajWarning)
        workers = max(1, min(len(tests), os.cpu_count() or 1))
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(lambda x: dtw(reference, x, band=band,
                                                  max_cells=max_cells), tests))
    widened = []
    for w in caught:
        if issubclass(w.category, KeytrajWarning):
            if str(w.message) not in widened:
                widened.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return results, widened


def dtw_path_to_map(path: ArrayLike, n_test: int) -> np.ndarray:
    """Reference time index matched to each test frame by a warping path.

    Parameters
    ----------
    path : array_like of int, shape (P, 2)
        A warping path of ``(u, v)`` rows as returned by :func:`dtw`: it starts at
        ``(0, 0)``, ends at ``(R-1, n_test-1)`` and steps by ``(1, 0)``, ``(0, 1)`` or
        ``(1, 1)``.
    n_test : int
        Length ``F`` of the test sequence.

    Returns
    -------
    u_of_v : ndarray, float64, shape (F,)
        For every test index ``v``, the mean of the reference indices ``u`` the path
        matches to it; non-decreasing.  The boundaries are exact, as in the paper's
        ``g_1 = (1, 1)`` and ``g_end = (R, F)``: ``u_of_v[0] = 0`` and
        ``u_of_v[F-1] = R-1`` (when ``F == 1`` the start wins: ``u_of_v = [0]``).

    Examples
    --------
    >>> dtw_path_to_map([[0, 0], [1, 0], [2, 1], [3, 1], [4, 2]], 3).tolist()
    [0.0, 2.5, 4.0]
    """
    n_test = check_int(n_test, "n_test", min_value=1)
    arr = np.asarray(path)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise ValueError(f"path should be an array of shape (P, 2) with P >= 1, got shape "
                         f"{arr.shape}.")
    if not np.issubdtype(arr.dtype, np.integer):
        if not (np.issubdtype(arr.dtype, np.floating) and np.all(np.isfinite(arr))
                and np.all(arr == np.round(arr))):
            raise ValueError(f"path should hold integer indices, got dtype {arr.dtype}.")
    arr = arr.astype(np.int64)
    if arr[0, 0] != 0 or arr[0, 1] != 0:
        raise ValueError(f"path should start at (0, 0), got ({arr[0, 0]}, {arr[0, 1]}).")
    if arr[-1, 1] != n_test - 1:
        raise ValueError(f"path should end at test index n_test-1={n_test - 1}, got "
                         f"({arr[-1, 0]}, {arr[-1, 1]}).")
    steps = np.diff(arr, axis=0)
    bad = ~(((steps == 0) | (steps == 1)).all(axis=1) & (steps.sum(axis=1) > 0))
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"path should step by (1, 0), (0, 1) or (1, 1), got "
                         f"{tuple(arr[k].tolist())} -> {tuple(arr[k + 1].tolist())} at "
                         f"row {k}.")
    u, v = arr[:, 0], arr[:, 1]
    total = np.bincount(v, weights=u.astype(np.float64), minlength=n_test)
    count = np.bincount(v, minlength=n_test)
    u_of_v = total / count
    u_of_v[-1] = float(u[-1])
    u_of_v[0] = 0.0
    return u_of_v


# ---------------------------------------------------------------------------
# DTW barycenter averaging (Petitjean, Ketterlin and Gancarski 2011)
# ---------------------------------------------------------------------------
def dba_update(paths, series, n_reference: int) -> np.ndarray:
    """One DBA averaging step: each average frame becomes the mean of its matches.

    Parameters
    ----------
    paths : list of ndarray (P_m, 2) int
        Warping paths ``(u, v)`` of every series against the current average (u: a
        frame of the average, v: a frame of series m), each visiting every u.
    series : list of ndarray (N_m, D)
    n_reference : int
        R, the length of the average.

    Returns
    -------
    ndarray (R, D)
        Frame u is the mean of ``series[m][v]`` over every m and every ``(u, v)`` of
        ``paths[m]``.  Prior validation is assumed.

    Examples
    --------
    >>> x, y = np.array([[0.0], [10.0], [20.0]]), np.array([[2.0], [4.0]])
    >>> dba_update([[[0, 0], [0, 1], [1, 2]], [[0, 0], [1, 1]]], [x, y], 2).tolist()
    [[4.0], [12.0]]
    """
    D = series[0].shape[1]
    sums = np.zeros((n_reference, D))
    counts = np.zeros(n_reference)
    for path, x in zip(paths, series):
        path = np.asarray(path)
        u, v = path[:, 0], path[:, 1]
        counts += np.bincount(u, minlength=n_reference)
        matched = x[v]
        for d in range(D):
            sums[:, d] += np.bincount(u, weights=matched[:, d], minlength=n_reference)
    return sums / counts[:, None]


def _medoid(series, band):
    """Index of the series with the least summed DTW cost to the others.

    ``M (M - 1) / 2`` alignments (the upper triangle, mirrored); ties go to the lower
    index.  Prior validation is assumed.
    """
    M = len(series)
    cost = np.zeros((M, M))
    for i in range(M):
        for k in range(i + 1, M):
            cost[i, k] = cost[k, i] = dtw(series[i], series[k], band=band,
                                          return_path=False)
    return int(np.argmin(cost.sum(axis=1)))


def dtw_barycenter(series, init="medoid", n_iter: int = 10, tol: float = 1e-4, *,
                   align=None, band: float | None = None, align_columns=None,
                   accept_equal: bool = False, max_iter: int | None = None):
    """DTW barycenter averaging (DBA) of several multidimensional series.

    Petitjean, Ketterlin and Gancarski (2011): align every series to the current
    average ``B`` (R frames, ``B`` the reference of the alignment), then replace each
    frame ``B[u]`` by the mean of the samples matched to it (:func:`dba_update`), and
    repeat.  The alignment and the averaging are kept apart: ``align`` is any
    aligner, the banded DTW of eqs. (3)-(4) (:func:`dtw`) by default.

    The cost of an average is the sum over the series of their DTW costs to it.
    An update that raises the cost (or leaves it unchanged, unless
    ``accept_equal``) is discarded and ends the iterations; an update that lowers it
    is kept, and ends them when the decrease is at most ``tol`` times the previous
    cost.  At most ``n_iter`` updates are computed.  The average returned is thus
    the one of lowest cost seen (the later one on a tie if ``accept_equal``).

    Parameters
    ----------
    series : list of array_like (N_m, D) or (N_m,)
        At least one series, all with the same D, finite.  Scale the columns
        beforehand if their units differ (the eq. (4) cost adds them up).
    init : "medoid", int or array_like (R, D), default "medoid"
        The starting average: the medoid (the series with the least summed DTW
        cost to the others, ``M (M - 1) / 2`` alignments; default aligner only), the
        series of that index, or an explicit array.  R, the average's length, is
        the initial one's.
    n_iter : int, default 10
        Maximum number of updates (>= 0; 0 returns the initial average and its
        alignments).
    tol : float, default 1e-4
        Relative decrease of the cost at or below which the iterations stop.
    align : callable, optional
        ``align(reference, series) -> list of (cost, path)``: the alignment of every
        series against ``reference`` (R, D), paths of ``(u, v)`` rows as returned by
        :func:`dtw`.  Default: :func:`dtw` with ``band`` on ``align_columns``.
    band : float or None, default None
        Band of the default aligner (:func:`dtw`); ``None``: unconstrained.
    align_columns : sequence of int, optional
        The columns in the default aligner's cost (default: all); every column is
        averaged.
    accept_equal : bool, default False
        Whether an update that leaves the cost unchanged replaces the average
        (the iterations stop either way).
    max_iter : int, optional
        Deprecated alias of ``n_iter``.

    Returns
    -------
    barycenter : ndarray (R, D)
    info : dict
        ``init`` (the medoid's or given index, None for an array), ``costs`` (list of
        float: the cost of the initial average and of every update computed),
        ``n_iter`` (updates computed), ``n_updates`` (updates kept in
        ``barycenter``), ``converged`` (bool: stopped by the rule above, not by
        ``n_iter``) and ``alignments`` (``align(barycenter, series)``).

    Raises
    ------
    InputError
        If a series is not 1-D or 2-D, is empty or holds NaN or inf.
    ValueError
        If the series or ``init`` disagree in D, or a parameter is out of range.

    Examples
    --------
    The average of a series and a slower copy of it is the series:

    >>> b, info = dtw_barycenter([[0., 1., 2., 1.], [0., 0., 1., 2., 2., 1.]], init=0)
    >>> b.ravel().tolist(), info["costs"][-1]
    ([0.0, 1.0, 2.0, 1.0], 0.0)
    """
    if max_iter is not None:
        warnings.warn("dtw_barycenter's max_iter is deprecated; use n_iter",
                      DeprecationWarning, stacklevel=2)
        n_iter = max_iter
    if not isinstance(series, (list, tuple)) or not series:
        raise ValueError("series should be a non-empty list of (N_m, D) arrays, got "
                         f"{type(series).__name__} of length "
                         f"{len(series) if hasattr(series, '__len__') else '?'}.")
    arrays = [_as_series(x, f"series[{m}]") for m, x in enumerate(series)]
    D = arrays[0].shape[1]
    for m, x in enumerate(arrays):
        if x.shape[1] != D:
            raise ValueError(f"series[{m}] should have D={D} columns like series[0], got "
                             f"{x.shape[1]}.")
    n_iter = check_int(n_iter, "n_iter", min_value=0)
    tol = check_float(tol, "tol", min_value=0.0)
    if align is None:
        cols = (np.arange(D) if align_columns is None
                else np.array([check_int(c, "align_columns[...]", min_value=0,
                                         max_value=D - 1) for c in align_columns], dtype=int))
        if cols.size == 0:
            raise ValueError("align_columns should name at least one column, got [].")
        if band is not None:
            band = check_float(band, "band", min_value=0.0)
        aligned = [np.ascontiguousarray(x[:, cols]) for x in arrays]

        def align_all(b):
            ref = np.ascontiguousarray(b[:, cols])
            return [dtw(ref, x, band=band) for x in aligned]
    else:
        if not callable(align):
            raise TypeError(f"align should be a callable or None, got {type(align).__name__}.")
        if band is not None or align_columns is not None:
            raise ValueError("band and align_columns configure the default aligner; with "
                             f"align= they should be None, got band={band!r} and "
                             f"align_columns={align_columns!r}.")

        def align_all(b):
            return align(b, arrays)
    start = None
    if isinstance(init, str):
        if init != "medoid":
            raise ValueError(f"init should be 'medoid', an index or an (R, D) array, got "
                             f"{init!r}.")
        if align is not None:
            raise ValueError("init='medoid' uses the default aligner; with align= pass an "
                             "index or an (R, D) array as init.")
        start = _medoid(aligned, band)
        bary = arrays[start].copy()
    elif isinstance(init, (int, np.integer)):
        start = check_int(init, "init", min_value=0, max_value=len(arrays) - 1)
        bary = arrays[start].copy()
    else:
        bary = _as_series(init, "init").copy()
        if bary.shape[1] != D:
            raise ValueError(f"init should have D={D} columns, got {bary.shape[1]}.")
    return _dba_iterations(bary, arrays, align_all, n_iter, tol, accept_equal, start)


def _dba_iterations(bary, series, align_all, n_iter, tol, accept_equal, start):
    """The DBA loop of :func:`dtw_barycenter` over validated inputs."""
    alignments = align_all(bary)
    cost = float(sum(c for c, _ in alignments))
    costs, n_kept, converged, n_done = [cost], 0, False, 0
    for n_done in range(1, n_iter + 1):  # noqa: B007 (read after the loop)
        new = np.ascontiguousarray(dba_update([p for _, p in alignments], series,
                                              bary.shape[0]))
        new_alignments = align_all(new)
        new_cost = float(sum(c for c, _ in new_alignments))
        costs.append(new_cost)
        gain = cost - new_cost
        previous = cost
        if gain > 0 or (accept_equal and gain == 0):
            bary, alignments, cost, n_kept = new, new_alignments, new_cost, n_kept + 1
        if gain <= tol * previous:
            converged = True
            break
    return bary, {"init": start, "costs": costs, "n_iter": n_done, "n_updates": n_kept,
                  "converged": converged, "alignments": alignments}
