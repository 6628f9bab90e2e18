"""Tests for keytraj.dtw: banded multidimensional DTW (paper Section IV-A, eqs. 3-4)."""
import doctest
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import keytraj.dtw as kdtw
from keytraj._validation import InputError, KeytrajWarning
from keytraj.dtw import band_width, dtw, dtw_path_to_map

HYP = settings(max_examples=60, deadline=None)


def _reference_dtw(reference, test, band=None, *, window=None):
    """Full O(R F) DTW in plain NumPy, the oracle for the kernels.

    ``band`` has the meaning of :func:`dtw` (widened silently); ``window`` overrides it
    with an explicit half-width ``w`` (possibly too narrow).  The band mask is
    ``|v (R-1) - u (F-1)| <= w (R-1)``.  Returns ``(cost, path)``; ``(inf, None)`` when no
    path lies inside the band.
    """
    r = np.asarray(reference, dtype=np.float64)
    f = np.asarray(test, dtype=np.float64)
    r = r[:, None] if r.ndim == 1 else r
    f = f[:, None] if f.ndim == 1 else f
    R, F = len(r), len(f)
    w = kdtw._resolve_band(R, F, band)[0] if window is None else int(window)
    H = np.abs(r[:, None, :] - f[None, :, :]).sum(axis=-1)
    uu, vv = np.meshgrid(np.arange(R), np.arange(F), indexing="ij")
    inside = np.abs(vv * (R - 1) - uu * (F - 1)) <= w * (R - 1)   # all True when R == 1
    G = np.full((R, F), np.inf)
    for u in range(R):
        for v in range(F):
            if not inside[u, v]:
                continue
            if u == 0 and v == 0:
                G[u, v] = H[u, v]
                continue
            cands = [G[u - 1, v - 1] if u > 0 and v > 0 else np.inf,
                     G[u - 1, v] if u > 0 else np.inf,
                     G[u, v - 1] if v > 0 else np.inf]
            G[u, v] = H[u, v] + min(cands)
    cost = G[R - 1, F - 1]
    if not np.isfinite(cost):
        return np.inf, None
    path = [(R - 1, F - 1)]
    u, v = R - 1, F - 1
    while (u, v) != (0, 0):
        cands = [G[u - 1, v - 1] if u > 0 and v > 0 else np.inf,
                 G[u - 1, v] if u > 0 else np.inf,
                 G[u, v - 1] if v > 0 else np.inf]
        k = int(np.argmin(cands))
        u, v = [(u - 1, v - 1), (u - 1, v), (u, v - 1)][k]
        path.append((u, v))
    return float(cost), np.array(path[::-1], dtype=np.int64)


def _quiet(fn, *args, **kwargs):
    """Call ``fn`` with the band-widening warning silenced (for oracle comparisons)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        return fn(*args, **kwargs)


def _assert_valid_path(path, R, F, w=None):
    path = np.asarray(path)
    assert path.ndim == 2 and path.shape[1] == 2
    assert path.dtype.kind == "i"
    assert tuple(path[0]) == (0, 0)
    assert tuple(path[-1]) == (R - 1, F - 1)
    steps = np.diff(path, axis=0)
    assert set(map(tuple, steps.tolist())) <= {(1, 0), (0, 1), (1, 1)}
    assert max(R, F) <= len(path) <= R + F - 1
    if w is not None:
        u, v = path[:, 0], path[:, 1]
        assert np.all(np.abs(v * (R - 1) - u * (F - 1)) <= w * (R - 1))


def _series(rng, n, d):
    return rng.normal(size=(n, d))


# --- conventions pinned ------------------------------------------------------
def test_docstring_examples():
    result = doctest.testmod(kdtw, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 7
    assert result.failed == 0


def test_hand_worked_1d():
    # H = [[0, 2], [0, 2], [1, 1]]; g = [[0, 2], [0, 2], [1, 1]] -> g(R, F) = 1
    cost, path = dtw([0, 0, 1], [0, 2], band=None)
    assert cost == 1.0
    assert path.tolist() == [[0, 0], [1, 0], [2, 1]]


def test_hand_worked_2d_is_city_block_and_unnormalised():
    # H = [[1, 2, 4], [1, 0, 2]] with eq. 4 (|0-3| + |0-1| = 4, not sqrt(10))
    # g = [[1, 3, 7], [2, 1, 3]]
    cost, path = dtw([[0, 0], [1, 1]], [[0, 1], [1, 1], [3, 1]], band=None)
    assert cost == 3.0
    assert path.tolist() == [[0, 0], [1, 1], [1, 2]]
    # one reference frame: the only path is the row, the cost the plain sum of H
    cost, path = dtw([[0, 0]], [[1, 2], [3, -1]])
    assert cost == 7.0
    assert path.tolist() == [[0, 0], [0, 1]]


def test_ties_prefer_diagonal_then_up_then_left():
    # all local costs equal: every path ties, the diagonal wins
    cost, path = dtw(np.zeros(4), np.zeros(4), band=None)
    assert cost == 0.0
    assert path.tolist() == [[i, i] for i in range(4)]
    # R > F with constant series: diagonal first, then (u-1, v) moves
    cost, path = dtw(np.zeros(4), np.zeros(2), band=None)
    assert path.tolist() == [[0, 0], [1, 0], [2, 0], [3, 1]]
    _, ref_path = _reference_dtw(np.zeros(4), np.zeros(2))
    assert ref_path.tolist() == path.tolist()


# --- against the brute-force oracle ------------------------------------------
@HYP
@given(R=st.integers(1, 14), F=st.integers(1, 14), D=st.integers(1, 3),
       band=st.one_of(st.none(), st.floats(0.0, 1.2)), seed=st.integers(0, 2**31 - 1))
def test_matches_reference_oracle(R, F, D, band, seed):
    rng = np.random.default_rng(seed)
    r, f = _series(rng, R, D), _series(rng, F, D)
    cost, path = _quiet(dtw, r, f, band=band)
    ref_cost, ref_path = _quiet(_reference_dtw, r, f, band)
    assert cost == pytest.approx(ref_cost, rel=1e-12, abs=1e-12)
    np.testing.assert_array_equal(path, ref_path)
    w = _quiet(band_width, R, F, band)
    _assert_valid_path(path, R, F, w)
    assert _quiet(dtw, r, f, band=band, return_path=False) == cost


@HYP
@given(R=st.integers(1, 12), F=st.integers(1, 12), seed=st.integers(0, 2**31 - 1))
def test_cost_symmetric_when_unconstrained(R, F, seed):
    rng = np.random.default_rng(seed)
    a, b = _series(rng, R, 2), _series(rng, F, 2)
    ca, pa = dtw(a, b, band=None)
    cb, pb = dtw(b, a, band=None)
    assert ca == pytest.approx(cb, rel=1e-12)
    _assert_valid_path(pa, R, F)
    _assert_valid_path(pb, F, R)


# --- against independent libraries ------------------------------------------
def _cityblock():
    """eq. 4 as a dtaidistance inner distance (its documented custom-distance API)."""
    from dtaidistance.innerdistance import CustomInnerDist

    class CityBlock(CustomInnerDist):
        @staticmethod
        def inner_dist(x, y):
            return float(np.sum(np.abs(np.asarray(x) - np.asarray(y))))

        @staticmethod
        def inner_dists(xs, ys):
            return np.sum(np.abs(xs - ys), axis=-1)

        @staticmethod
        def result(x):
            return x  # no final sqrt: the cost is the plain sum along the path

        @staticmethod
        def inner_val(x):
            return x

    return CityBlock


def _as_tuples(path):
    return [tuple(int(i) for i in p) for p in path]


@pytest.mark.parametrize("R, F, D, w", [(13, 21, 2, None), (21, 13, 3, None),
                                        (17, 17, 6, None), (1, 5, 2, None), (5, 1, 2, None),
                                        (30, 30, 4, 3), (25, 25, 2, 0), (40, 40, 1, 2)])
def test_matches_dtaidistance_cityblock_ndim(R, F, D, w):
    # dtaidistance's pure-Python ndim DTW with the sum-of-abs inner distance; its window
    # counts |i - j| < window for equal lengths, i.e. window = w + 1.
    from dtaidistance import dtw as ddtw
    from dtaidistance import dtw_ndim

    rng = np.random.default_rng(R * 100 + F)
    r, f = _series(rng, R, D), _series(rng, F, D)
    if w is not None:  # time-warped sinusoids, so that the band really binds
        r = np.sin(np.outer(np.linspace(0, 6, R), np.arange(1, D + 1))) + 0.05 * r
        f = np.sin(np.outer(np.linspace(0, 6, F) ** 1.5 / 6 ** 0.5, np.arange(1, D + 1))) \
            + 0.05 * f
    kwargs = {} if w is None else {"window": w + 1}
    d_cost, paths = dtw_ndim.warping_paths(r, f, inner_dist=_cityblock(), use_c=False, **kwargs)
    cost, path = dtw(r, f, band=None if w is None else w / R)
    assert cost == pytest.approx(d_cost, rel=1e-12)
    if w is not None:
        assert cost > dtw(r, f, band=None)[0] + 1e-6
    assert _as_tuples(path) == _as_tuples(ddtw.best_path(paths))


@pytest.mark.parametrize("n, w", [(20, 1), (20, 3), (31, 5), (40, 0)])
def test_band_matches_tslearn_sakoe_chiba_for_equal_lengths(n, w):
    from tslearn.metrics import sakoe_chiba_mask

    # for R == F our band |v - u (F-1)/(R-1)| <= w is |v - u| <= w, tslearn's radius w
    assert band_width(n, n, w / n) == w
    lo, hi = kdtw._band_bounds(n, n, w)
    mask = np.zeros((n, n), bool)
    for u in range(n):
        mask[u, lo[u]:hi[u] + 1] = True
    np.testing.assert_array_equal(mask, sakoe_chiba_mask(n, n, w))


@pytest.mark.parametrize("n, w", [(25, None), (25, 2), (30, 6)])
def test_matches_dtaidistance_abs_difference_1d(n, w):
    # dtaidistance's default inner distance is squared difference under a final sqrt;
    # inner_dist="euclidean" is |r - f| for 1-D series with no final transform = eq. 4.
    # Its window counts |i - j| < window for equal lengths, i.e. window = w + 1.
    from dtaidistance import dtw as ddtw

    rng = np.random.default_rng(n)
    r, f = rng.normal(size=n), rng.normal(size=n)
    kwargs = {} if w is None else {"window": w + 1}
    d_cost, paths = ddtw.warping_paths(r, f, inner_dist="euclidean", use_c=True, **kwargs)
    cost, path = dtw(r, f, band=None if w is None else w / n)
    assert cost == pytest.approx(d_cost, rel=1e-12)
    assert _as_tuples(path) == _as_tuples(ddtw.best_path(paths))


# --- properties ---------------------------------------------------------------
@pytest.mark.parametrize("n, D", [(1, 1), (7, 1), (50, 6)])
def test_self_distance_is_zero_on_diagonal(n, D):
    x = np.random.default_rng(n).normal(size=(n, D))
    cost, path = dtw(x, x)
    assert cost == 0.0
    np.testing.assert_array_equal(path, np.column_stack([np.arange(n)] * 2))


@pytest.mark.parametrize("R, F", [(30, 30), (20, 45), (45, 20)])
def test_full_width_band_equals_unconstrained(R, F):
    rng = np.random.default_rng(R + F)
    r, f = _series(rng, R, 3), _series(rng, F, 3)
    c0, p0 = dtw(r, f, band=None)
    for band in (1.0, 5.0, math.inf, (F - 1) / F):
        assert band_width(R, F, band) == F - 1
        c, p = dtw(r, f, band=band)
        assert c == c0
        np.testing.assert_array_equal(p, p0)
    # a narrow band can only cost more
    assert dtw(r, f, band=0.05)[0] >= c0


def test_one_dimensional_input_is_d_equals_one():
    rng = np.random.default_rng(0)
    r, f = rng.normal(size=15), rng.normal(size=19)
    c1, p1 = dtw(r, f)
    c2, p2 = dtw(r[:, None], f[:, None])
    assert c1 == c2
    np.testing.assert_array_equal(p1, p2)


@pytest.mark.parametrize("R, F", [(1, 1), (1, 6), (6, 1)])
def test_single_frame_sequences(R, F):
    rng = np.random.default_rng(R * 10 + F)
    r, f = _series(rng, R, 2), _series(rng, F, 2)
    cost, path = dtw(r, f, band=0.1)  # no warning: the path is forced
    assert cost == pytest.approx(np.abs(r[:, None] - f[None]).sum())
    _assert_valid_path(path, R, F)
    assert len(path) == max(R, F)


# --- band width and widening ------------------------------------------------
def test_band_width_values():
    assert band_width(100, 100, 0.1) == 10
    assert band_width(100, 100, 0.07) == 7  # 0.07 * 100 = 7.000000000000001
    assert band_width(100, 100, 0.0) == 0
    assert band_width(100, 100, None) == 99
    assert band_width(5522, 5500, 0.1) == 550
    assert band_width(1, 7, 0.1) == 6
    assert band_width(7, 1, 0.5) == 0
    # R = 10, F = 100: s = 11, centres 0, 11, 22, ...: rows of half-width w touch iff
    # 2w + 1 >= 11 -> w_min = 5
    assert kdtw._min_band_width(10, 100) == 5
    # R = 100, F = 10: fractional centres need w >= 1, and 1 is enough
    assert kdtw._min_band_width(100, 10) == 1


@settings(max_examples=80, deadline=None)
@given(R=st.integers(2, 40), F=st.integers(2, 40))
def test_min_band_width_is_exactly_the_narrowest_feasible(R, F):
    w_min = kdtw._min_band_width(R, F)
    r, f = np.zeros((R, 1)), np.zeros((F, 1))
    assert np.isfinite(_reference_dtw(r, f, window=w_min)[0])
    if w_min > 0:
        assert _reference_dtw(r, f, window=w_min - 1)[0] == np.inf
    # the continuous bounds, in both directions
    s = (F - 1) / (R - 1)
    assert w_min >= (s - 1) / 2
    assert w_min >= (1 - s) / 2
    # the kernel's bounds agree with the oracle's mask
    lo, hi = kdtw._band_bounds(R, F, w_min)
    uu, vv = np.meshgrid(np.arange(R), np.arange(F), indexing="ij")
    mask = np.abs(vv * (R - 1) - uu * (F - 1)) <= w_min * (R - 1)
    np.testing.assert_array_equal(mask.argmax(axis=1), lo)
    np.testing.assert_array_equal(F - 1 - mask[:, ::-1].argmax(axis=1), hi)


def test_too_narrow_band_is_widened_with_warning():
    rng = np.random.default_rng(7)
    R, F = 10, 100
    r, f = _series(rng, R, 2), _series(rng, F, 2)
    with pytest.warns(KeytrajWarning, match=r"band=0.01 .* w=1 .* widened to w=5") as rec:
        cost, path = dtw(r, f, band=0.01)
    assert rec[0].filename == __file__  # the warning points at the caller
    _assert_valid_path(path, R, F, w=5)
    ref_cost, ref_path = _reference_dtw(r, f, window=5)
    assert cost == pytest.approx(ref_cost)
    np.testing.assert_array_equal(path, ref_path)
    with pytest.warns(KeytrajWarning, match="widened to w=5"):
        assert band_width(R, F, 0.01) == 5
    # the other direction: R >> F
    with pytest.warns(KeytrajWarning, match="widened to w=1"):
        cost, path = dtw(f, r, band=0.0)
    _assert_valid_path(path, F, R, w=1)


def test_wide_enough_band_does_not_warn():
    rng = np.random.default_rng(8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dtw(_series(rng, 50, 2), _series(rng, 60, 2), band=0.1)
        dtw(_series(rng, 1, 2), _series(rng, 60, 2), band=0.0)


# --- memory -------------------------------------------------------------------
def _band_storage(n_ref: int, n_test: int, w: int, return_path: bool = True) -> dict:
    """Shapes and dtypes of the arrays the kernel should allocate for a band ``w``.

    Returns
    -------
    dict
        ``{"directions": ((R, W) or (0, W), int8), "cost_rows": ((2, W), float64),
        "bounds": ((2, R), int64), "nbytes": int}`` with ``W = max_u (hi_u - lo_u + 1)
        <= 2 w + 1``.  Nothing of size ``R x F`` is ever allocated.
    """
    lo, hi = kdtw._band_bounds(n_ref, n_test, w)
    width = int((hi - lo).max()) + 1
    shapes = {
        "directions": ((n_ref if return_path else 0, width), np.dtype(np.int8)),
        "cost_rows": ((2, width), np.dtype(np.float64)),
        "bounds": ((2, n_ref), np.dtype(np.int64)),
    }
    shapes["nbytes"] = int(sum(math.prod(s) * d.itemsize for s, d in shapes.values()))
    return shapes


@pytest.mark.parametrize("R, F, band", [(300, 280, 0.05), (120, 400, 0.02), (400, 90, 0.1)])
def test_band_storage_grows_with_band_not_with_rf(R, F, band):
    rng = np.random.default_rng(R)
    r, f = _series(rng, R, 3), _series(rng, F, 3)
    w = _quiet(band_width, R, F, band)
    lo, hi = kdtw._band_bounds(R, F, w)
    width = int((hi - lo).max()) + 1
    assert width <= 2 * w + 1
    storage = _band_storage(R, F, w)
    cost, directions, last_row = kdtw._dtw_band_kernel(r, f, lo, hi, width, True)
    assert directions.shape == storage["directions"][0] == (R, width)
    assert directions.dtype == np.int8
    assert last_row.shape == (width,) and storage["cost_rows"][0] == (2, width)
    assert storage["nbytes"] <= R * (2 * w + 1) + 16 * (2 * w + 1) + 16 * R
    assert storage["nbytes"] < R * F  # well under even one int8 byte per cell
    # the cost-only pass keeps no direction codes at all
    _, no_dirs, _ = kdtw._dtw_band_kernel(r, f, lo, hi, width, False)
    assert no_dirs.shape == _band_storage(R, F, w, return_path=False)["directions"][0]
    assert no_dirs.size == 0
    # and the band result is the oracle's
    assert cost == pytest.approx(_reference_dtw(r, f, window=w)[0], rel=1e-12)


# --- path to map --------------------------------------------------------------
def test_path_to_map_hand_worked():
    path = [[0, 0], [1, 0], [2, 1], [3, 1], [4, 2]]
    # means would be 0.5, 2.5, 4; the boundaries are pinned to 0 and R-1
    np.testing.assert_array_equal(dtw_path_to_map(path, 3), [0.0, 2.5, 4.0])
    path = [[0, 0], [0, 1], [1, 2], [1, 3], [2, 3]]
    np.testing.assert_array_equal(dtw_path_to_map(path, 4), [0.0, 0.0, 1.0, 2.0])
    assert dtw_path_to_map([[0, 0], [1, 0]], 1).tolist() == [0.0]


@HYP
@given(R=st.integers(1, 15), F=st.integers(1, 15), seed=st.integers(0, 2**31 - 1))
def test_path_to_map_on_dtw_paths(R, F, seed):
    rng = np.random.default_rng(seed)
    _, path = dtw(_series(rng, R, 2), _series(rng, F, 2), band=None)
    m = dtw_path_to_map(path, F)
    assert m.shape == (F,) and m.dtype == np.float64
    assert m[0] == 0.0
    if F > 1:
        assert m[-1] == R - 1
    assert np.all(np.diff(m) >= 0)
    for v in range(1, F - 1):
        assert m[v] == np.mean(path[path[:, 1] == v, 0])


@pytest.mark.parametrize("path, n_test, match", [
    ([[0, 0, 0]], 1, r"path should be an array of shape \(P, 2\)"),
    ([[1, 0], [2, 1]], 2, r"path should start at \(0, 0\)"),
    ([[0, 0], [1, 1]], 3, r"end at test index n_test-1=2"),
    ([[0, 0], [2, 1]], 2, r"step by .* got \(0, 0\) -> \(2, 1\) at row 0"),
    ([[0, 0], [0, 0], [1, 1]], 2, r"step by"),
    ([[0.0, 0.0], [0.5, 1.0]], 2, r"path should hold integer indices"),
])
def test_path_to_map_rejects_bad_paths(path, n_test, match):
    with pytest.raises(ValueError, match=match):
        dtw_path_to_map(path, n_test)


# --- validation messages ------------------------------------------------------
def test_rejects_non_finite_with_named_message():
    good = np.zeros((5, 2))
    bad = good.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError, match=r"reference should not contain NaN or inf values "
                                         r"\(1 found\)"):
        dtw(bad, good)
    bad[3, 0] = np.inf
    with pytest.raises(InputError, match=r"test should not contain NaN or inf values "
                                         r"\(2 found\)"):
        dtw(good, bad)


@pytest.mark.parametrize("reference, test, match", [
    (np.zeros((4, 2)), np.zeros((4, 3)), r"same number of dimensions D, got "
                                         r"reference.shape=\(4, 2\) and test.shape=\(4, 3\)"),
    (np.zeros((2, 2, 2)), np.zeros((4, 2)), r"reference should be a 1-D \(F,\) or 2-D "
                                            r"\(F, D\) array, got an array with shape "
                                            r"\(2, 2, 2\)"),
    (np.zeros((4, 2)), np.zeros((0, 2)), r"test should have at least one frame"),
    (np.zeros(3), ["a", "b"], r"test should be a numeric array"),
])
def test_rejects_bad_shapes(reference, test, match):
    with pytest.raises(InputError, match=match):
        dtw(reference, test)


def test_rejects_bad_band_and_flags():
    x = np.zeros(4)
    with pytest.raises(ValueError, match=r"band=-0.1 should be >= 0"):
        dtw(x, x, band=-0.1)
    with pytest.raises(ValueError, match=r"band=nan should be finite"):
        dtw(x, x, band=float("nan"))
    with pytest.raises(TypeError, match=r"band should be a real number, got '0.1'"):
        dtw(x, x, band="0.1")
    with pytest.raises(TypeError, match=r"return_path should be a bool, got 1"):
        dtw(x, x, return_path=1)
    with pytest.raises(ValueError, match=r"n_ref=0 should be >= 1"):
        band_width(0, 5, 0.1)


# ---------------------------------------------------------------------------
# Coarse-to-fine (multiscale) solver above the cell budget
# ---------------------------------------------------------------------------
def _smooth_pair(rng, n_ref, n_test, d=3):
    t = np.linspace(0, 1, 400)
    base = np.cumsum(rng.normal(size=(400, d)), axis=0)
    warp = np.cumsum(rng.uniform(0.3, 1.7, size=n_test))
    warp = (warp - warp[0]) / (warp[-1] - warp[0])
    ref = np.stack([np.interp(np.linspace(0, 1, n_ref), t, base[:, k]) for k in range(d)], 1)
    test = np.stack([np.interp(warp, t, base[:, k]) for k in range(d)], 1)
    return ref, test + rng.normal(scale=0.01, size=test.shape)


def test_window_kernel_on_the_band_is_the_exact_solver():
    from keytraj.dtw import _band_bounds, _resolve_band, _window_dtw

    rng = np.random.default_rng(4)
    for n_ref, n_test in ((50, 73), (90, 41), (64, 64)):
        r, f = rng.normal(size=(n_ref, 2)), rng.normal(size=(n_test, 2))
        w = _resolve_band(n_ref, n_test, 0.2)[0]
        lo, hi = _band_bounds(n_ref, n_test, w)
        cost, path = _window_dtw(r, f, lo, hi)
        ref_cost, ref_path = dtw(r, f, band=0.2)
        assert cost == ref_cost
        np.testing.assert_array_equal(path, ref_path)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_multiscale_is_a_valid_band_path_close_to_the_exact_optimum(seed):
    rng = np.random.default_rng(seed)
    ref, test = _smooth_pair(rng, 1500, 1900)
    exact, exact_path = dtw(ref, test, band=0.1)
    cost, path = dtw(ref, test, band=0.1, max_cells=20_000, radius=8)
    # a path of the band: valid steps and ends (dtw_path_to_map checks them), cost
    # recomputed from its cells, never below the exact banded optimum
    dtw_path_to_map(path, len(test))
    assert cost == pytest.approx(np.abs(ref[path[:, 0]] - test[path[:, 1]]).sum(), rel=1e-12)
    assert cost >= exact - 1e-9
    assert cost <= exact * 1.01
    w = band_width(len(ref), len(test), 0.1)
    centre = path[:, 0] * (len(test) - 1) / (len(ref) - 1)
    assert np.all(np.abs(path[:, 1] - centre) <= w + 1e-9)
    u_exact = dtw_path_to_map(exact_path, len(test))
    u_ms = dtw_path_to_map(path, len(test))
    assert np.median(np.abs(u_exact - u_ms)) <= 1.0


def test_multiscale_only_above_the_budget_and_cost_only_mode():
    rng = np.random.default_rng(7)
    ref, test = _smooth_pair(rng, 300, 280)
    exact = dtw(ref, test, band=0.1)
    assert dtw(ref, test, band=0.1, max_cells=10**9)[0] == exact[0]
    ms_cost, _ = dtw(ref, test, band=0.1, max_cells=500, radius=4)
    assert dtw(ref, test, band=0.1, max_cells=500, radius=4, return_path=False) == ms_cost
    with pytest.raises(ValueError, match="max_cells"):
        dtw(ref, test, max_cells=0)
