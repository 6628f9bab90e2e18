"""Tests of keytraj.spline against csaps (MATLAB's csaps algorithm) and exact laws."""
import csaps
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import make_smoothing_spline

from keytraj.spline import (
    _reference_smoothing_values,
    fit_evaluate,
    smooth_to_lam,
    smoothing_spline,
)


def _data(n, d=3, seed=0):
    rng = np.random.default_rng(seed)
    # jittered grid: random but not near-coincident knots (see test_clustered_times)
    x = np.linspace(0.0, 5.0, n) + rng.uniform(-0.3, 0.3, n) * 5.0 / n
    Y = rng.normal(size=(n, d))
    w = rng.uniform(0.1, 2.0, n)
    return x, Y, w


def _csaps(x, Y, w, p, x_new):
    return csaps.CubicSmoothingSpline(x, Y.T, weights=w, smooth=p)(x_new).T


@pytest.mark.parametrize("n", [3, 4, 5, 12, 60])
@pytest.mark.parametrize("p", [0.2, 0.5, 0.9, 0.975, 0.9999, 1.0])   # 0.5: lam = 1
def test_matches_csaps_with_weights(n, p):
    x, Y, w = _data(n, seed=n)
    grid = np.linspace(x[0], x[-1], 101)
    ref = _csaps(x, Y, w, p, grid)
    ours = smoothing_spline(x, Y, w, smooth=p)(grid)
    assert ours.shape == (101, 3)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-8 * np.abs(ref).max())


def _reinsch_condition(x, w, lam):
    """2-norm condition number of the Reinsch system ``R + lam Q^T W^-1 Q`` that both
    routes solve (Green & Silverman 1994, 2.3.3), merged knots ``x`` (n >= 3)."""
    n = x.shape[0]
    h = np.diff(x)
    Q = np.zeros((n, n - 2))
    R = np.zeros((n - 2, n - 2))
    for j in range(n - 2):
        Q[j, j], Q[j + 1, j], Q[j + 2, j] = 1 / h[j], -1 / h[j] - 1 / h[j + 1], 1 / h[j + 1]
        R[j, j] = (h[j] + h[j + 1]) / 3
        if j + 1 < n - 2:
            R[j, j + 1] = R[j + 1, j] = h[j + 1] / 6
    eig = np.linalg.eigvalsh(R + lam * Q.T @ (Q / w[:, None]))    # symmetric positive definite
    return float(eig[-1] / eig[0])


def _solver_tolerance(x, w, p, scale):
    """How far two backward-stable solutions of the same spline may differ.

    A backward-stable solve of a system of condition number kappa is off by about
    kappa * eps (relative) in the worst case; two of them (LAPACK's banded Cholesky and
    scipy's B-spline route, or the dense solve) by twice that.  A factor of 10 covers
    the few steps around the solve (merging, the end conditions, the piece evaluation).
    The last digits depend on the CPU (OpenBLAS's kernel, numba's target); the bound
    does not.  Measured on one machine: differences of 0.001-3 kappa eps.
    """
    eps = np.finfo(float).eps
    kappa = 1.0 if x.shape[0] < 3 or p in (0.0, 1.0) else \
        _reinsch_condition(x, w, smooth_to_lam(p))
    return max(10.0 * kappa * eps, 1e-14) * scale


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 12, 60, 2000])
@pytest.mark.parametrize("p", [0.0, 0.2, 0.975, 1.0])
def test_fit_evaluate_equals_the_scipy_route(n, p):
    """fit_evaluate's own Reinsch solver and piece evaluation against the BSpline of
    smoothing_spline (scipy's make_smoothing_spline for n >= 5), inside the knots,
    at them, and extrapolated on both sides."""
    x, Y, w = _data(n, d=2, seed=n + 7)
    grid = np.concatenate([np.linspace(x[0] - 1.0, x[-1] + 1.0, 301), x])
    ref = smoothing_spline(x, Y, w, smooth=p)(grid)
    ours = fit_evaluate(x, Y, w, grid, smooth=p)
    # the extrapolated ends reach 1 time unit beyond the knots: the values there are
    # the end pieces' and carry the same relative error as the data's range
    scale = max(1.0, np.abs(ref).max())
    tol = _solver_tolerance(x, w, p, scale)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=tol)
    if n >= 3 and 0 < p:
        dense = _reference_smoothing_values(x, Y, w, smooth_to_lam(p))
        np.testing.assert_allclose(ours[-n:], dense, rtol=0, atol=tol)
    one_d = fit_evaluate(x, Y[:, 0], w, grid, smooth=p)
    np.testing.assert_allclose(one_d, ours[:, 0], rtol=0, atol=tol)


def test_clustered_times_like_aligned_key_points():
    """12 demonstrations x 15 clusters, key times on a 10 ms grid, ties and zero weights.

    (Knots much closer than this, e.g. 1e-4 s apart, make the problem ill-conditioned;
    csaps and scipy then differ from the dense Reinsch solution by ~1e-7.)
    """
    rng = np.random.default_rng(11)
    centres = np.linspace(0.0, 30.0, 15)
    x = np.round((centres[None, :] + rng.normal(0, 0.05, (12, 15))).ravel(), 2)
    Y = np.sin(x)[:, None] + rng.normal(0, 0.05, (x.size, 2))
    w = np.repeat(rng.uniform(0.0, 1.0, 15)[None], 12, axis=0).ravel()
    w[w < 0.1] = 0.0
    grid = np.arange(0.0, 30.0, 0.01)
    keep = w > 0
    xu = np.unique(x[keep])
    wu = np.array([w[keep][x[keep] == v].sum() for v in xu])
    Yu = np.array([w[keep][x[keep] == v] @ Y[keep][x[keep] == v] for v in xu]) / wu[:, None]
    ref = _csaps(xu, Yu, wu, 0.975, grid)
    ours = fit_evaluate(x, Y, w, grid)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-8 * np.abs(ref).max())


def test_lam_mapping_is_exact():
    assert smooth_to_lam(0.975) == pytest.approx(0.025 / 0.975, rel=1e-15)
    assert smooth_to_lam(1.0) == 0.0 and smooth_to_lam(0.0) == np.inf
    x, Y, w = _data(20)
    direct = make_smoothing_spline(x, Y, w=w, lam=0.025 / 0.975)
    grid = np.linspace(0, 5, 33)
    np.testing.assert_allclose(smoothing_spline(x, Y, w)(grid), direct(grid), atol=1e-14)


@pytest.mark.parametrize("n", [3, 7, 30])
def test_reinsch_reference_agrees_with_scipy(n):
    x, Y, w = _data(max(n, 5), seed=2)
    lam = 0.3
    g = _reference_smoothing_values(x, Y, w, lam)
    np.testing.assert_allclose(g, make_smoothing_spline(x, Y, w=w, lam=lam)(x), atol=1e-10)


@pytest.mark.parametrize("n", [3, 4, 9])
def test_interpolating_limit_passes_through_points(n):
    x, Y, w = _data(n, seed=3)
    np.testing.assert_allclose(smoothing_spline(x, Y, w, smooth=1.0)(x), Y, atol=1e-12)
    err = [np.abs(smoothing_spline(x, Y, w, smooth=1 - e)(x) - Y).max()
           for e in (1e-3, 1e-6, 1e-9)]
    assert err[0] > err[1] > err[2] and err[2] < 1e-6


def test_heavier_weight_pulls_the_curve_closer():
    x, Y, w = _data(15, d=1, seed=4)
    y = Y[:, 0]
    i = 7
    before = abs(smoothing_spline(x, y, w, smooth=0.5)(x[i]) - y[i])
    w2 = w.copy()
    w2[i] *= 10.0
    after = abs(smoothing_spline(x, y, w2, smooth=0.5)(x[i]) - y[i])
    assert after < 0.5 * before


def test_duplicated_x_merged_exactly():
    x, Y, w = _data(10, seed=5)
    # split point 4 into three key points at the same time with the same weighted mean
    wd = np.array([0.5, 1.0, 2.5])
    Yd = Y[4] + np.array([[1.0, -2.0, 0.5], [-0.5, 1.0, 0.0], [0.0, 0.0, -0.1]])
    Y4 = (wd @ Yd) / wd.sum()
    x_dup = np.r_[np.delete(x, 4), x[4], x[4], x[4]]
    Y_dup = np.vstack([np.delete(Y, 4, axis=0), Yd])
    w_dup = np.r_[np.delete(w, 4), wd]
    merged_Y = Y.copy()
    merged_Y[4] = Y4
    merged_w = w.copy()
    merged_w[4] = wd.sum()
    grid = np.linspace(x[0], x[-1], 57)
    expected = smoothing_spline(x, merged_Y, merged_w)(grid)
    np.testing.assert_allclose(smoothing_spline(x_dup, Y_dup, w_dup)(grid), expected,
                               atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(0.05, 1.0))
def test_order_and_ties_do_not_matter(seed, p):
    """Law: the fit depends only on the multiset of (x, y, w); ties merge exactly."""
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 8, size=14).astype(float)  # many ties
    y = rng.normal(size=14)
    w = rng.uniform(0.1, 3.0, size=14)
    grid = np.linspace(x.min(), x.max(), 21)
    perm = rng.permutation(14)
    a = smoothing_spline(x, y, w, smooth=p)(grid)
    b = smoothing_spline(x[perm], y[perm], w[perm], smooth=p)(grid)
    np.testing.assert_allclose(a, b, atol=1e-9)
    xu = np.unique(x)
    wu = np.array([w[x == v].sum() for v in xu])
    yu = np.array([(w[x == v] * y[x == v]).sum() for v in xu]) / wu
    if xu.size >= 2:
        ref = csaps.CubicSmoothingSpline(xu, yu, weights=wu, smooth=p)(grid)
        np.testing.assert_allclose(a, ref, atol=1e-8 * max(1.0, np.abs(ref).max()))


def test_zero_weight_points_have_no_effect_and_may_be_nan():
    x, Y, w = _data(12, seed=6)
    grid = np.linspace(x[0], x[-1], 40)
    base = smoothing_spline(x, Y, w)(grid)
    x2 = np.r_[x, 1.234, 2.5]
    Y2 = np.vstack([Y, np.full((1, 3), np.nan), [[100.0, -100.0, 50.0]]])
    w2 = np.r_[w, 0.0, 0.0]
    np.testing.assert_allclose(smoothing_spline(x2, Y2, w2)(grid), base, atol=1e-12)


def test_few_points_fallbacks():
    one = smoothing_spline([2.0, 2.0], [[1.0, 5.0], [3.0, 7.0]], [1.0, 3.0])
    np.testing.assert_allclose(one([0.0, 2.0, 9.0]), [[2.5, 6.5]] * 3)
    line = smoothing_spline([0.0, 2.0], [1.0, 5.0], [1.0, 0.2], smooth=0.3)
    np.testing.assert_allclose(line([0.0, 1.0, 2.0, 3.0]), [1.0, 3.0, 5.0, 7.0])


def test_smooth_zero_is_weighted_least_squares_line():
    x, Y, w = _data(10, d=1, seed=7)
    y = Y[:, 0]
    slope, icpt = np.polyfit(x, y, 1, w=np.sqrt(w))  # polyfit squares its weights
    grid = np.linspace(x[0], x[-1], 9)
    np.testing.assert_allclose(smoothing_spline(x, y, w, smooth=0.0)(grid),
                               slope * grid + icpt, atol=1e-12)
    np.testing.assert_allclose(smoothing_spline(x, y, w, smooth=0.0)(grid),
                               csaps.CubicSmoothingSpline(x, y, weights=w, smooth=0.0)(grid),
                               atol=1e-10)


def test_fit_evaluate_shapes():
    x, Y, w = _data(8, seed=8)
    out = fit_evaluate(x, Y, w, np.linspace(0, 5, 11))
    assert out.shape == (11, 3)
    np.testing.assert_allclose(out, smoothing_spline(x, Y, w)(np.linspace(0, 5, 11)))
    assert fit_evaluate(x, Y[:, 0], w, [1.0, 2.0]).shape == (2,)


def test_errors():
    x, Y, w = _data(6)
    with pytest.raises(ValueError, match=r"weights should be >= 0, got weights\[2\]=-1.0"):
        smoothing_spline(x, Y, np.r_[w[:2], -1.0, w[3:]])
    with pytest.raises(ValueError, match="at least one positive entry, got all 6"):
        smoothing_spline(x, Y, np.zeros(6))
    with pytest.raises(ValueError, match=r"Y should be finite where weights > 0; 1 weighted "
                                         r"point\(s\) have NaN, the first at index 3"):
        Yn = Y.copy()
        Yn[3, 1] = np.nan
        smoothing_spline(x, Yn, w)
    with pytest.raises(ValueError, match=r"same number of points, got x.shape = \(6,\), "
                                         r"Y.shape = \(5, 3\)"):
        smoothing_spline(x, Y[:5], w)
    # more values than times, or fewer weights, is just as wrong
    with pytest.raises(ValueError, match=r"same number of points, got x.shape = \(5,\), "
                                         r"Y.shape = \(6, 3\)"):
        smoothing_spline(x[:5], Y, w[:5])
    with pytest.raises(ValueError, match=r"weights.shape = \(5,\)"):
        smoothing_spline(x, Y, w[:5])
    with pytest.raises(ValueError, match=r"smooth=-0.5 should be >= 0.0"):
        smooth_to_lam(-0.5)
    with pytest.raises(ValueError, match=r"smooth=1.5 should be <= 1.0"):
        smoothing_spline(x, Y, w, smooth=1.5)
    with pytest.raises(ValueError, match="x should not contain NaN"):
        smoothing_spline(np.r_[x[:5], np.nan], Y, w)


# ------------------------------------------------------------------ stops (holds)
from scipy.interpolate import CubicSpline  # noqa: E402

from keytraj.spline import (  # noqa: E402
    _eval_pieces,
    _held_values,
    _reinsch,
    _reinsch_clamped,
    _values,
    fit_key_points,
)


def _roughness_form(x, bc):
    """``K`` with ``int f''^2 = g^T K g`` for the cubic spline through the values g at the
    knots x with boundary conditions ``bc`` (scipy's CubicSpline; f'' is piecewise
    linear, so the integral over each piece is exact)."""
    n = x.shape[0]

    def q(g):
        c2 = CubicSpline(x, g, bc_type=bc).derivative(2)
        a, b, h = c2(x[:-1]), c2(x[1:]), np.diff(x)
        return float(np.sum(h * (a * a + a * b + b * b) / 3.0))

    E = np.eye(n)
    diag = np.array([q(E[i]) for i in range(n)])
    K = np.diag(diag)
    for i in range(n):
        for j in range(i + 1, n):
            K[i, j] = K[j, i] = 0.5 * (q(E[i] + E[j]) - diag[i] - diag[j])
    return K


def _constrained_oracle(x, y, w, lam, bc, fixed):
    """Minimiser over the knot values g of sum_free w (y - g)^2 + lam g^T K g with
    g = y at the ``fixed`` knots: the dense normal equations."""
    K = _roughness_form(x, bc)
    free = ~fixed
    A = np.diag(np.where(free, w, 0.0)) + lam * K
    g = y.copy()
    rhs = np.where(free, w * y, 0.0) - A[:, fixed] @ y[fixed]
    if not free.any():
        return g, 1.0
    g[free] = np.linalg.solve(A[np.ix_(free, free)], rhs[free])
    return g, np.linalg.cond(A[np.ix_(free, free)])


@pytest.mark.parametrize("clamp", [(True, True), (True, False), (False, True)])
@pytest.mark.parametrize("n", [2, 3, 9, 25])
def test_clamped_smoothing_spline_is_the_constrained_minimiser(clamp, n):
    """_reinsch_clamped against a dense oracle built on scipy's CubicSpline: the ends
    with infinite weight (fixed values) where clamped, slope 0 there, natural where free."""
    if n == 2 and not all(clamp):
        n = 3
    rng = np.random.default_rng(n)
    x = np.sort(rng.uniform(0.0, 4.0, n)) + np.arange(n) * 0.05
    y = rng.normal(size=n)
    w = rng.uniform(0.5, 2.0, n)
    lam = 0.2
    winv = 1.0 / w
    fixed = np.zeros(n, dtype=bool)
    fixed[0], fixed[-1] = clamp
    winv[fixed] = 0.0
    bc = ((1, 0.0) if clamp[0] else (2, 0.0), (1, 0.0) if clamp[1] else (2, 0.0))
    g, gamma = _reinsch_clamped(x, y[:, None], winv, lam, *clamp)
    ref, cond = _constrained_oracle(x, y, w, lam, bc, fixed)
    tol = 10 * cond * np.finfo(float).eps * max(1.0, np.abs(y).max())
    np.testing.assert_allclose(g[:, 0], ref, rtol=0, atol=tol)
    # the pieces are the clamped/natural cubic spline through g, and its second
    # derivatives are gamma
    cs = CubicSpline(x, g[:, 0], bc_type=bc)
    grid = np.linspace(x[0], x[-1], 97)
    np.testing.assert_allclose(_eval_pieces(x, g, gamma, grid)[:, 0], cs(grid),
                               rtol=0, atol=tol)
    np.testing.assert_allclose(gamma[:, 0], cs(x, 2), rtol=0,
                               atol=tol / np.diff(x).min() ** 2)
    for end, is_clamped in zip((x[0], x[-1]), clamp):
        if is_clamped:
            assert abs(cs(end, 1)) <= tol / np.diff(x).min()


def test_clamped_solver_without_clamps_is_the_reinsch_solver():
    x, Y, w = _data(30, d=2, seed=4)
    g1, gamma1 = _reinsch(x, Y, w, 0.05)
    g2, gamma2 = _reinsch_clamped(x, Y, 1.0 / w, 0.05, False, False)
    tol = _solver_tolerance(x, w, 1.0 / 1.05, np.abs(Y).max())
    np.testing.assert_allclose(g2, g1, rtol=0, atol=tol)
    np.testing.assert_allclose(gamma2, gamma1, rtol=0, atol=tol / np.diff(x).min() ** 2)


def _held_case(seed=5):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 10.0, 41)
    Y = np.column_stack([np.sin(x), np.cos(0.5 * x)]) + rng.normal(0, 0.02, (41, 2))
    return x, Y, rng.uniform(0.5, 1.5, 41)


def test_a_hold_stops_every_held_column_and_meets_it_at_zero_velocity():
    x, Y, w = _held_case()
    grid = np.arange(0.0, 10.0 + 1e-9, 0.001)
    value = np.array([0.3, -0.4])
    out = _held_values(x, Y, w, 0.01, grid, [(4.0, 5.5, value, np.array([True, True]))])
    hold = (grid >= 4.0) & (grid <= 5.5)
    assert np.all(out[hold] == value)                     # exactly still
    v = np.gradient(out, grid, axis=0)
    for t in (4.0, 5.5):                                  # continuous, slope 0 there
        k = np.searchsorted(grid, t)
        np.testing.assert_allclose(out[k - 3:k + 4], np.broadcast_to(value, (7, 2)),
                                   atol=1e-4)
        assert np.abs(v[k - 3:k + 4]).max() < 0.05
    # away from the hold, the fit still follows the data
    far = (grid < 3.0) | (grid > 6.5)
    assert np.abs(out[far] - np.column_stack([np.sin(grid), np.cos(0.5 * grid)])[far]
                  ).max() < 0.1


def test_a_column_that_is_not_held_ignores_the_hold():
    x, Y, w = _held_case()
    grid = np.linspace(0.0, 10.0, 501)
    out = _held_values(x, Y, w, 0.01, grid, [(4.0, 5.5, np.zeros(2), np.array([True, False]))])
    free = _values(x, Y, w, 0.01, grid)
    np.testing.assert_array_equal(out[:, 1], free[:, 1])
    assert not np.allclose(out[:, 0], free[:, 0])


def test_holds_at_the_ends_and_back_to_back():
    x, Y, w = _held_case()
    grid = np.linspace(0.0, 10.0, 1001)
    a, b, c = np.array([1.0, 1.0]), np.array([0.0, 0.5]), np.array([-1.0, 0.2])
    held = np.array([True, True])
    out = _held_values(x, Y, w, 0.01, grid, [(0.0, 1.0, a, held), (5.0, 6.0, b, held),
                                             (6.0 + 1e-9, 7.0, c, held),
                                             (9.0, 10.0, a, held)])
    for (t0, t1), v in (((0.0, 1.0), a), ((5.0, 6.0), b), ((6.01, 7.0), c), ((9.0, 10.0), a)):
        sel = (grid >= t0) & (grid <= t1)
        assert np.all(out[sel] == v)
    assert np.isfinite(out).all()


def test_fit_key_points_without_holds_is_unchanged():
    """The paper's path: with no holds, bit for bit the plain spline."""
    x, Y, w = _held_case()
    plain = fit_key_points(x, Y, w, duration=10.0, rate=50.0, smooth=0.975, n_states=8)
    empty = fit_key_points(x, Y, w, duration=10.0, rate=50.0, smooth=0.975, n_states=8,
                           holds=[])
    assert plain[2] == empty[2]
    np.testing.assert_array_equal(plain[1], empty[1])
    # motion_duration only sets the smoothing: the same as duration by default
    again = fit_key_points(x, Y, w, duration=10.0, rate=50.0, smooth=0.975, n_states=8,
                           motion_duration=10.0)
    np.testing.assert_array_equal(plain[1], again[1])
    held = fit_key_points(x, Y, w, duration=12.0, rate=50.0, smooth=0.975, n_states=8,
                          motion_duration=10.0,
                          holds=[(4.0, 5.0, np.zeros(2), np.array([True, True]))])
    assert held[2] == plain[2] and held[0][-1] == pytest.approx(12.0)
    assert np.all(held[1][(held[0] >= 4.0) & (held[0] <= 5.0)] == 0.0)
