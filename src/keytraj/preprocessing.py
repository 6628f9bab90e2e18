r"""Preprocessing of the demonstrations and the LBG feature vectors (Section II).

The paper (Section V-A) preprocesses the tracker data by "smoothing of the
recorded trajectories with a Gaussian filter of length 10" and "removing NaNs"
(Tables II-III), then builds, for every sample n of demonstration m, the
feature vector of Section II-B

.. math::

    \alpha_{n,m} = [\hat{x}_{n,m}, \hat{v}_{n,m}]^T \in R^{2D},

the positions/orientations and the delayed-difference velocities, each
normalised to zero mean and unit variance "for each dimension of the
trajectories" with statistics taken over all demonstrations together.

The order used by :class:`keytraj.learner.TrajectoryLearner` is

1. :func:`resample_uniform` -- irregular, duplicated stamps onto a uniform grid;
2. :func:`fill_gaps` -- linear interpolation across tracker dropouts (NaN);
3. :func:`unwrap_angles` -- roll, pitch and yaw made continuous, and every
   demonstration put on the same 2*pi branch as the first;
4. :func:`gaussian_smooth` -- the "Gaussian filter of length 10";
5. :func:`features` -- velocities (delay ``p``) and the z-scored alpha vectors.

All functions take ``(N, D)`` arrays (rows are samples, columns dimensions),
return new arrays and never modify their input.  Times are in seconds.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import warnings
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ._validation import InputError, KeytrajWarning, check_array, check_float, check_int

__all__ = [
    "ANGLE_COLUMNS",
    "FeatureStats",
    "resample_uniform",
    "fill_gaps",
    "gaussian_smooth",
    "unwrap_angles",
    "velocities",
    "zscore_fit",
    "features",
]

#: Column names (compared case-insensitively) that hold angles in radians.
ANGLE_COLUMNS = ("roll", "pitch", "yaw")


# ----------------------------------------------------------------------------- helpers
def _as_2d(X: np.ndarray) -> tuple[np.ndarray, bool]:
    """Return ``(X2d, was_1d)`` with a 1-D array viewed as one column."""
    if X.ndim == 1:
        return X[:, None], True
    return X, False


def _check_data(X, name: str, *, allow_nan: bool, min_rows: int = 1) -> np.ndarray:
    arr = check_array(X, name, allow_nan=allow_nan, min_rows=min_rows)
    if arr.ndim not in (1, 2):
        raise ValueError(f"{name} should be a 1-D (N,) or 2-D (N, D) array, got an array "
                         f"with shape {arr.shape}.")
    return arr


def _check_times(t, name: str, n: int | None = None, *, strict: bool) -> np.ndarray:
    t = check_array(t, name, ndim=1)
    if n is not None and t.shape[0] != n:
        raise ValueError(f"{name} should have one time stamp per sample ({n}), got shape "
                         f"{t.shape}.")
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0 if strict else d < 0)
    if bad.size:
        i = int(bad[0])
        what = "strictly increasing" if strict else "non-decreasing"
        raise ValueError(f"{name} should be {what}; got {name}[{i + 1}]={float(t[i + 1])!r} after "
                         f"{name}[{i}]={float(t[i])!r}.")
    return t


# ----------------------------------------------------------------------------- resampling
def _average_duplicates(t: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kernel: merge rows of sorted ``t`` that share a stamp (NaN-ignoring mean).

    Prior validation is assumed: ``t`` (N,) non-decreasing, ``X`` (N, D).
    A column that is NaN in every row of a group stays NaN.
    """
    starts = np.flatnonzero(np.r_[True, np.diff(t) > 0])
    finite = np.isfinite(X)
    sums = np.add.reduceat(np.where(finite, X, 0.0), starts, axis=0)
    counts = np.add.reduceat(finite.astype(np.int64), starts, axis=0)
    Xu = np.full(sums.shape, np.nan)
    np.divide(sums, counts, out=Xu, where=counts > 0)
    return t[starts], Xu


def _interp_with_gaps(tu: np.ndarray, Xu: np.ndarray, t_new: np.ndarray) -> np.ndarray:
    """Kernel: linear interpolation that only bridges two adjacent finite samples.

    Prior validation is assumed: ``tu`` (n,) strictly increasing with n >= 2,
    ``Xu`` (n, D), ``t_new`` (K,) inside ``[tu[0], tu[-1]]``.  A grid point
    that coincides with a sample takes that sample's value; a grid point
    strictly between two samples is NaN if either of them is NaN.
    """
    n = tu.shape[0]
    i = np.clip(np.searchsorted(tu, t_new, side="right") - 1, 0, n - 2)
    frac = np.clip((t_new - tu[i]) / (tu[i + 1] - tu[i]), 0.0, 1.0)[:, None]
    left, right = Xu[i], Xu[i + 1]
    out = left + frac * (right - left)
    out = np.where(frac == 0.0, left, out)
    return np.where(frac == 1.0, right, out)


def resample_uniform(t: ArrayLike, X: ArrayLike, *,
                     rate: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Linearly resample a demonstration onto a uniform time grid.

    Parameters
    ----------
    t : array-like, shape (N,)
        Time stamps in seconds, non-decreasing.  Duplicated stamps (trackers
        produce them) are merged first: their rows are averaged, each column
        over its finite values.
    X : array-like, shape (N, D) or (N,)
        Samples; NaN marks a dropout.
    rate : float, optional
        Output rate in Hz.  Default: ``1 / median(diff(unique(t)))``.

    Returns
    -------
    t_new : ndarray, shape (K,)
        ``t[0] + k / rate`` for ``k = 0, ..., floor((t[-1] - t[0]) * rate)``.
    X_new : ndarray, shape (K, D) or (K,)
        Linear interpolation between the two samples around each grid point.
        Dropouts are kept: a grid point between two samples of which one is NaN
        is NaN (per column), for :func:`fill_gaps` to handle.

    Raises
    ------
    ValueError
        If ``t`` is decreasing somewhere, has fewer than 2 distinct stamps, or
        does not match ``X``; if ``rate`` is not positive.
    """
    t = check_array(t, "t", ndim=1)
    X = _check_data(X, "X", allow_nan=True)
    if X.shape[0] != t.shape[0]:
        raise ValueError(f"t and X should have the same number of samples, got t.shape = "
                         f"{t.shape} and X.shape = {X.shape}.")
    t = _check_times(t, "t", strict=False)
    X2, was_1d = _as_2d(X)
    tu, Xu = _average_duplicates(t, X2)
    if tu.shape[0] < 2:
        raise ValueError(f"t should contain at least 2 distinct time stamps, got "
                         f"{tu.shape[0]} (t[0]={float(t[0])!r}).")
    if rate is None:
        rate = 1.0 / float(np.median(np.diff(tu)))
    else:
        rate = check_float(rate, "rate", min_value=0.0, min_inclusive=False)
    n_steps = int(math.floor((tu[-1] - tu[0]) * rate + 1e-9))
    t_new = tu[0] + np.arange(n_steps + 1) / rate
    t_new = np.minimum(t_new, tu[-1])  # guard the rounding of the last step
    X_new = _interp_with_gaps(tu, Xu, t_new)
    return t_new, (X_new[:, 0] if was_1d else X_new)


# ----------------------------------------------------------------------------- gaps
def _fill_gaps_kernel(X: np.ndarray, max_gap: int | None) -> np.ndarray:
    """Kernel: fill NaN runs of every column of ``X`` (N, D) in place.

    Prior validation is assumed: every column has at least one finite value.
    """
    n = X.shape[0]
    idx = np.arange(n)
    for j in range(X.shape[1]):
        col = X[:, j]
        nan = np.isnan(col)
        if not nan.any():
            continue
        ok = ~nan
        filled = np.interp(idx, idx[ok], col[ok])  # holds the end values outside
        if max_gap is not None:
            # label each NaN run and drop the runs longer than max_gap
            edges = np.diff(np.r_[0, nan.astype(np.int8), 0])
            starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
            for a, b in zip(starts, stops):
                if b - a > max_gap:
                    filled[a:b] = np.nan
        X[:, j] = filled
    return X


def fill_gaps(X: ArrayLike, *, max_gap: int | None = None) -> np.ndarray:
    """Fill NaN dropouts ("removing NaNs", Tables II-III) column by column.

    Interior runs of NaN are interpolated linearly between the finite samples
    on either side (in sample index, i.e. in time on a uniform grid); leading
    and trailing runs are held at the nearest finite value.

    Parameters
    ----------
    X : array-like, shape (N, D) or (N,)
        Uniformly sampled data with NaN dropouts.
    max_gap : int, optional
        Fill only runs of at most ``max_gap`` consecutive NaN samples; longer
        runs are left NaN (as MATLAB's ``fillmissing(..., 'MaxGap', ...)``).
        Default: fill every run.

    Returns
    -------
    ndarray, same shape as ``X``

    Raises
    ------
    ValueError
        If a column has no finite value at all (the message names the column
        index).
    """
    X = _check_data(X, "X", allow_nan=True)
    if max_gap is not None:
        max_gap = check_int(max_gap, "max_gap", min_value=0)
    X2, was_1d = _as_2d(X.copy())
    empty = np.flatnonzero(np.isnan(X2).all(axis=0))
    if empty.size:
        raise ValueError(f"X column {int(empty[0])} is NaN in all {X2.shape[0]} samples; "
                         "there is nothing to interpolate from (expected at least one "
                         "finite value per column).")
    out = _fill_gaps_kernel(X2, max_gap)
    return out[:, 0] if was_1d else out


# ----------------------------------------------------------------------------- smoothing
def _gaussian_kernel(window: int) -> np.ndarray:
    """Taps of the Gaussian of ``window`` samples, ``sigma = window / 5`` (unnormalised)."""
    sigma = window / 5.0
    radius = window // 2
    offsets = np.arange(-radius, radius + 1, dtype=float)
    return np.exp(-0.5 * (offsets / sigma) ** 2)


def gaussian_smooth(X: ArrayLike, window: int = 10) -> np.ndarray:
    """Gaussian moving average, MATLAB's ``smoothdata(X, 'gaussian', window)``.

    The paper smooths "with a Gaussian filter of length 10".  We read this as
    MATLAB's ``smoothdata`` with the ``'gaussian'`` method and a window of 10
    samples, whose conventions are:

    * the Gaussian's standard deviation is one fifth of the window,
      ``sigma = window / 5`` (the window spans +-2.5 sigma);
    * the taps are normalised to sum to 1;
    * at the ends the window is truncated ("shrink") and the remaining taps
      are renormalised, so the ends are neither pulled toward zero (as zero
      padding would) nor flattened (as edge replication would).  This is the
      normalised convolution ``conv(X, g) / conv(1, g)``.

    For an odd ``window`` the taps sit at offsets ``-(window-1)/2 ...
    (window-1)/2``, exactly MATLAB's.  For an even ``window`` MATLAB centres
    the window on the current and the previous sample (offsets ``-window/2 ...
    window/2 - 1``), which delays the signal by half a sample; we keep the
    kernel symmetric instead, with offsets ``-window/2 ... window/2``
    (``window + 1`` taps, the outer two at 2.5 sigma weigh 4.4 % of the
    centre).  Away from the ends this equals
    ``scipy.ndimage.gaussian_filter1d(X, window / 5, radius=window // 2)``.

    Parameters
    ----------
    X : array-like, shape (N, D) or (N,)
        Uniformly sampled data without NaN (call :func:`fill_gaps` first).
    window : int, default 10
        Window length in samples; ``window <= 1`` returns a copy unchanged.

    Returns
    -------
    ndarray, same shape as ``X``
    """
    X = _check_data(X, "X", allow_nan=False)
    window = check_int(window, "window")
    if window <= 1:
        return X.copy()
    g = _gaussian_kernel(window)
    # zero-padded centred convolution: the "full" result sliced at the kernel's
    # radius (np.convolve's "same" returns max(N, taps) samples, wrong for N < taps);
    # np.convolve instead of scipy.ndimage keeps 0.14 s of imports off start-up
    n, r = X.shape[0], g.size // 2

    def conv(v):
        return np.convolve(v, g, mode="full")[r:r + n]

    den = conv(np.ones(n))
    if X.ndim == 1:
        return conv(X) / den
    return np.column_stack([conv(X[:, d]) for d in range(X.shape[1])]) / den[:, None]


# ----------------------------------------------------------------------------- angles
def unwrap_angles(X: ArrayLike, columns: Sequence[str], *,
                  reference: ArrayLike | None = None) -> np.ndarray:
    """Unwrap the roll, pitch and yaw columns along time.

    Each column named ``roll``, ``pitch`` or ``yaw`` (case-insensitive, see
    :data:`ANGLE_COLUMNS`) is made continuous with :func:`numpy.unwrap`
    (jumps larger than pi become jumps smaller than pi), skipping NaN samples.
    Other columns are copied unchanged.

    With ``reference``, each angle column is then shifted by the multiple of
    2*pi that brings its first finite sample within pi of the reference
    value.  Passing the first demonstration's start puts all demonstrations
    on the same branch, so that averaging across them (key-point centroids,
    the spline) is meaningful: a yaw of 3.13 in one demonstration and -3.13
    in another become 3.13 and 3.153, whose mean is ~pi, not 0.

    Parameters
    ----------
    X : array-like, shape (N, D)
        Angles in radians.
    columns : sequence of str, length D
        The column names.
    reference : array-like, shape (n_angles,), optional
        One value per angle column, in the order the angle columns appear in
        ``columns``.

    Returns
    -------
    ndarray, shape (N, D)
    """
    X = check_array(X, "X", ndim=2, allow_nan=True)
    columns = list(columns)
    if len(columns) != X.shape[1]:
        raise ValueError(f"columns should name the {X.shape[1]} columns of X, got "
                         f"{len(columns)} names: {columns!r}.")
    angles = [j for j, c in enumerate(columns) if str(c).lower() in ANGLE_COLUMNS]
    out = X.copy()
    if reference is not None:
        reference = check_array(reference, "reference", ndim=1, min_rows=0)
        if reference.shape[0] != len(angles):
            raise ValueError(f"reference should have one value per angle column "
                             f"({len(angles)}: {[columns[j] for j in angles]}), got shape "
                             f"{reference.shape}.")
    for a, j in enumerate(angles):
        ok = np.isfinite(out[:, j])
        if not ok.any():
            continue
        vals = np.unwrap(out[ok, j])
        if reference is not None:
            vals = vals + 2.0 * np.pi * np.round((reference[a] - vals[0]) / (2.0 * np.pi))
        out[ok, j] = vals
    return out


# ----------------------------------------------------------------------------- velocities
def _effective_delay(n: int, p: int) -> int:
    """The delay used for ``n`` samples: ``p``, or ``max(1, (n-2)//2)`` if ``n < 2p + 2``."""
    return p if n >= 2 * p + 2 else max(1, (n - 2) // 2)


def _velocities_kernel(X: np.ndarray, t: np.ndarray, p: int) -> np.ndarray:
    """Kernel: delayed central differences, held constant at the ends.

    Prior validation is assumed: ``X`` (N, D), ``t`` (N,) strictly increasing,
    ``1 <= p`` and ``N >= 2p + 1``.  See :func:`_reference_velocities`.
    """
    n = X.shape[0]
    V = np.empty_like(X)
    dx = X[2 * p:] - X[:n - 2 * p]
    dt = (t[2 * p:] - t[:n - 2 * p])[:, None]
    V[p:n - p] = dx / dt
    V[:p] = V[p]
    V[n - p:] = V[n - p - 1]
    return V


def _reference_velocities(X: np.ndarray, t: np.ndarray, p: int) -> np.ndarray:
    """Loop version of :func:`_velocities_kernel`, the test oracle."""
    n, d = X.shape
    V = np.zeros((n, d))
    for i in range(p, n - p):
        for k in range(d):
            V[i, k] = (X[i + p, k] - X[i - p, k]) / (t[i + p] - t[i - p])
    for i in range(p):
        V[i] = V[p]
    for i in range(n - p, n):
        V[i] = V[n - p - 1]
    return V


def velocities(X: ArrayLike, t: ArrayLike, p: int = 20) -> np.ndarray:
    """Velocities with a delay of ``p`` samples (Section II-B).

    .. math::

        v_n = (x_{n+p} - x_{n-p}) / (t_{n+p} - t_{n-p}),

    for ``n = p, ..., N-p-1`` (0-based); the first ``p`` samples are held at
    ``v_p`` and the last ``p`` at ``v_{N-p-1}`` (the paper's ``v_{p+1}`` and
    ``v_{N_m-p}``, 1-based).  The paper uses p = 20 frames (200 ms at 100 Hz).

    Parameters
    ----------
    X : array-like, shape (N, D) or (N,)
    t : array-like, shape (N,)
        Strictly increasing times in seconds.
    p : int, default 20
        The delay.  If ``N < 2p + 2`` it is reduced to ``max(1, (N - 2) // 2)``
        with a :class:`~keytraj._validation.KeytrajWarning`.

    Returns
    -------
    V : ndarray, same shape as ``X``
        In units of ``X`` per second.

    Raises
    ------
    ValueError
        If ``N < 3`` or ``t`` is not strictly increasing.
    """
    X = _check_data(X, "X", allow_nan=False)
    p = check_int(p, "p", min_value=1)
    n = X.shape[0]
    if n < 3:
        raise ValueError(f"X should have at least 3 samples to compute velocities, got "
                         f"shape {X.shape}.")
    t = _check_times(t, "t", n, strict=True)
    p_used = _effective_delay(n, p)
    if p_used != p:
        warnings.warn(f"p={p} needs at least 2p+2={2 * p + 2} samples, got N={n}; using "
                      f"p={p_used}.", KeytrajWarning, stacklevel=2)
    X2, was_1d = _as_2d(X)
    V = _velocities_kernel(X2, t, p_used)
    return V[:, 0] if was_1d else V


# ----------------------------------------------------------------------------- features
def _as_array_list(arrays, name: str, *, ndim: int) -> list[np.ndarray]:
    if isinstance(arrays, np.ndarray) and arrays.ndim == ndim:
        arrays = [arrays]
    try:
        arrays = list(arrays)
    except TypeError:
        raise TypeError(f"{name} should be a list of arrays, got "
                        f"{type(arrays).__name__}.") from None
    if not arrays:
        raise ValueError(f"{name} should contain at least one array, got an empty list.")
    return [check_array(a, f"{name}[{i}]", ndim=ndim) for i, a in enumerate(arrays)]


def zscore_fit(arrays) -> tuple[np.ndarray, np.ndarray]:
    """Per-column mean and standard deviation over all demonstrations stacked.

    Parameters
    ----------
    arrays : list of array-like, each (N_m, D), or one array (N, D)

    Returns
    -------
    mean : ndarray, shape (D,)
    scale : ndarray, shape (D,)
        The population standard deviation (``ddof=0``); 1 for a constant
        column (all values equal), so that ``(x - mean) / scale`` is 0 there
        instead of a division by zero.
    """
    arrays = _as_array_list(arrays, "arrays", ndim=2)
    d = arrays[0].shape[1]
    for i, a in enumerate(arrays):
        if a.shape[1] != d:
            raise ValueError(f"arrays[{i}] should have {d} columns like arrays[0], got shape "
                             f"{a.shape}.")
    stacked = np.concatenate(arrays, axis=0)
    mean = stacked.mean(axis=0)
    scale = stacked.std(axis=0)
    scale[np.ptp(stacked, axis=0) == 0] = 1.0
    return mean, scale


@dataclasses.dataclass(frozen=True)
class FeatureStats:
    """Normalisation of the alpha vectors (Section II-B), from all demonstrations.

    ``x_hat = (x - position_mean) / position_scale`` and
    ``v_hat = (v - velocity_mean) / velocity_scale``.

    Attributes
    ----------
    position_mean, position_scale : ndarray, shape (D,)
    velocity_mean, velocity_scale : ndarray, shape (D,)
    p : int
        The velocity delay actually used.
    """

    position_mean: np.ndarray
    position_scale: np.ndarray
    velocity_mean: np.ndarray
    velocity_scale: np.ndarray
    p: int

    def __post_init__(self):
        for f in ("position_mean", "position_scale", "velocity_mean", "velocity_scale"):
            object.__setattr__(self, f, np.asarray(getattr(self, f), dtype=float))
        p = self.p
        if isinstance(p, np.ndarray):
            p = p.item()
        if not isinstance(p, numbers.Integral):
            raise TypeError(f"p should be an integer, got {p!r}.")
        object.__setattr__(self, "p", int(p))


def features(X_list, t_list, p: int = 20) -> tuple[list[np.ndarray], FeatureStats]:
    """The normalised position-velocity vectors alpha of Section II-B.

    ``alpha_{n,m} = [x_hat_{n,m}, v_hat_{n,m}]``, where the velocities come
    from :func:`velocities` with delay ``p`` and both halves are z-scored per
    dimension with the statistics of all demonstrations together ("the
    vectors from all trajectories"), see :func:`zscore_fit`.

    Parameters
    ----------
    X_list : list of array-like, each (N_m, D)
        Preprocessed demonstrations without NaN.
    t_list : list of array-like, each (N_m,)
        Their strictly increasing times in seconds.
    p : int, default 20
        Velocity delay.  One delay is used for every demonstration: if the
        shortest has ``N < 2p + 2`` samples, ``p`` becomes
        ``max(1, (N - 2) // 2)`` with a :class:`~keytraj._validation.KeytrajWarning`.

    Returns
    -------
    alpha_list : list of ndarray, each (N_m, 2D)
    stats : FeatureStats
    """
    X_list = _as_array_list(X_list, "X_list", ndim=2)
    t_list = _as_array_list(t_list, "t_list", ndim=1)
    p = check_int(p, "p", min_value=1)
    if len(t_list) != len(X_list):
        raise ValueError(f"t_list should have one time vector per demonstration "
                         f"({len(X_list)}), got {len(t_list)}.")
    d = X_list[0].shape[1]
    for m, (X, t) in enumerate(zip(X_list, t_list)):
        if X.shape[1] != d:
            raise ValueError(f"X_list[{m}] should have {d} columns like X_list[0], got shape "
                             f"{X.shape}.")
        if X.shape[0] < 3:
            raise ValueError(f"X_list[{m}] should have at least 3 samples to compute "
                             f"velocities, got shape {X.shape}.")
        _check_times(t, f"t_list[{m}]", X.shape[0], strict=True)
    shortest = min(X.shape[0] for X in X_list)
    p_used = _effective_delay(shortest, p)
    if p_used != p:
        warnings.warn(f"p={p} needs at least 2p+2={2 * p + 2} samples, but the shortest "
                      f"demonstration has N={shortest}; using p={p_used} for all.",
                      KeytrajWarning, stacklevel=2)
    V_list = [_velocities_kernel(X, t, p_used) for X, t in zip(X_list, t_list)]
    x_mean, x_scale = zscore_fit(X_list)
    v_mean, v_scale = zscore_fit(V_list)
    alpha = [np.ascontiguousarray(np.hstack([(X - x_mean) / x_scale, (V - v_mean) / v_scale]))
             for X, V in zip(X_list, V_list)]
    return alpha, FeatureStats(x_mean, x_scale, v_mean, v_scale, p_used)


# ----------------------------------------------------------------------------- spikes
#: Default half-width (s) of the median filter that defines a spike: excursions
#: shorter than about this long are spikes (4 frames at 100 Hz).
SPIKE_HALF_WINDOW = 0.04

#: Default threshold: a frame is a spike when it lies this many times the
#: demonstration's p95 frame-to-frame step off its median-filtered path.
SPIKE_THRESHOLD = 5.0


def _spike_kernel(X: np.ndarray, half: int, threshold: float):
    """Residuals, scale and spike mask of one (N, d) block; no validation.

    ``r_n = ||x_n - med_n||`` with ``med`` the running median over ``2 half + 1``
    rows (edges repeated); ``scale`` is the 95th percentile of ``||med_{n+1} -
    med_n||``, the demonstration's own fast frame-to-frame step; spikes are the
    rows with ``r_n > threshold * scale``.
    """
    from scipy.ndimage import median_filter

    med = median_filter(X, size=(2 * half + 1, 1), mode="nearest")
    resid = np.sqrt(np.sum((X - med) ** 2, axis=1))
    steps = np.sqrt(np.sum(np.diff(med, axis=0) ** 2, axis=1))
    scale = float(np.percentile(steps, 95)) if steps.size else 0.0
    scale = max(scale, np.finfo(float).tiny)
    return resid, scale, resid > threshold * scale


def spike_mask(X: ArrayLike, *, half_window: int, threshold: float = SPIKE_THRESHOLD):
    """Find tracking glitches: rows that jump off the path and come back.

    A row ``n`` is a spike when ``||x_n - med_n|| > threshold * s95``, where
    ``med`` is the running median of ``2 half_window + 1`` rows and ``s95`` the
    95th percentile of the median path's frame-to-frame steps.  The running
    median removes any excursion of at most ``half_window`` rows and keeps
    steps, turns and held samples, so the residual of a smooth or stair-cased
    recording stays below one frame step; a glitch of a few frames sits its
    full height off the median path.  Comparing it with the demonstration's own
    step makes the test independent of units and, to first order, of tempo.

    Parameters
    ----------
    X : array-like, shape (N, d)
        Positions at (roughly) uniform steps, no NaN; N >= 3.
    half_window : int
        Half-width (rows) of the running median, >= 1.
    threshold : float, default 5.0

    Returns
    -------
    mask : ndarray (N,) bool
        True on spike rows.
    residual : ndarray (N,)
        ``||x_n - med_n||`` (units of X).
    scale : float
        ``s95`` (units of X per row).
    """
    X = _check_data(X, "X", allow_nan=False, min_rows=3)
    X, _ = _as_2d(X)
    half = check_int(half_window, "half_window", min_value=1)
    threshold = check_float(threshold, "threshold", min_value=0.0, min_inclusive=False)
    resid, scale, mask = _spike_kernel(X, half, threshold)
    return mask, resid, scale


def _interpolate_rows(t: np.ndarray, X: np.ndarray, bad: np.ndarray) -> np.ndarray:
    """Replace the rows ``bad`` of X by linear interpolation in t over the good rows."""
    out = X.copy()
    good = ~bad
    for j in range(X.shape[1]):
        out[bad, j] = np.interp(t[bad], t[good], X[good, j])
    return out


def repair_spikes(t: ArrayLike, X: ArrayLike, position: Sequence[int], *,
                  half_window: int, threshold: float = SPIKE_THRESHOLD):
    """Interpolate every column linearly over the spike rows of the ``position`` block.

    The spikes are found by :func:`spike_mask` on ``X[:, position]``, each spike
    row widened by one row on both sides (the frames where the glitch starts and
    ends are usually partly off too), and all columns of those rows are replaced
    by linear interpolation in ``t`` between the nearest good rows.  NaN rows
    (dropouts) are left as they are and are not used for the test.

    Parameters
    ----------
    t : array-like, shape (N,)
        Increasing time stamps (s).
    X : array-like, shape (N, D)
    position : sequence of int
        The position columns (e.g. x, y, z) the spikes are detected on.
    half_window : int
    threshold : float, default 5.0
        See :func:`spike_mask`.

    Returns
    -------
    X_repaired : ndarray (N, D)
        A new array.
    repaired : ndarray (N,) bool
        The rows that were replaced.

    Examples
    --------
    >>> x = np.c_[np.arange(20.0)]
    >>> x[10] += 50.0
    >>> fixed, rows = repair_spikes(np.arange(20.0), x, [0], half_window=2)
    >>> float(fixed[10, 0]), np.flatnonzero(rows).tolist()
    (10.0, [9, 10, 11])
    """
    X = _check_data(X, "X", allow_nan=True, min_rows=3)
    X, was_1d = _as_2d(X)
    t = _check_times(t, "t", X.shape[0], strict=False)
    position = np.asarray(position, dtype=int).ravel()
    if position.size == 0 or position.min() < 0 or position.max() >= X.shape[1]:
        raise ValueError(f"position should hold column indices in 0..{X.shape[1] - 1}, "
                         f"got {position.tolist()}.")
    finite = np.all(np.isfinite(X), axis=1)
    repaired = np.zeros(X.shape[0], dtype=bool)
    if finite.sum() < 3:
        return (X[:, 0] if was_1d else X.copy()), repaired
    idx = np.flatnonzero(finite)
    mask, _, _ = spike_mask(X[np.ix_(idx, position)], half_window=half_window,
                            threshold=threshold)
    if not mask.any():
        return (X[:, 0] if was_1d else X.copy()), repaired
    wide = mask.copy()
    wide[1:] |= mask[:-1]
    wide[:-1] |= mask[1:]
    if wide.all():
        return (X[:, 0] if was_1d else X.copy()), repaired
    repaired[idx[wide]] = True
    out = X.copy()
    out[idx] = _interpolate_rows(t[idx], X[idx], wide)
    return (out[:, 0] if was_1d else out), repaired


__all__ += ["spike_mask", "repair_spikes", "SPIKE_HALF_WINDOW", "SPIKE_THRESHOLD"]


@dataclasses.dataclass
class _Raw:
    time: np.ndarray
    data: np.ndarray
    columns: tuple
    source: str | None


def as_demonstration_arrays(demonstrations, *, times=None, columns=None, rate=100.0):
    """Normalise the accepted input forms to a list of (time, data, columns, source).

    Parameters
    ----------
    demonstrations : list
        Either :class:`keytraj.io.Demonstration` objects (anything with ``time``,
        ``data`` and ``columns`` attributes) or array-likes of shape (N_m, D).
    times : list of array-like, optional
        Time stamps (seconds) for plain arrays; default ``k / rate``.
    columns : sequence of str, optional
        Column names for plain arrays; default ``x0, x1, ...``.
    rate : float
        Sampling rate (Hz) assumed for plain arrays without ``times``.

    Returns
    -------
    list of _Raw
    """
    if isinstance(demonstrations, np.ndarray) and demonstrations.ndim == 2:
        raise ValueError("demonstrations should be a list of (N_m, D) arrays, got a single "
                         f"array with shape {demonstrations.shape}.")
    demos = list(demonstrations)
    if len(demos) < 2:
        raise ValueError(f"demonstrations should hold at least 2 demonstrations, got {len(demos)}.")
    if times is not None and len(times) != len(demos):
        raise ValueError(f"times should have one entry per demonstration ({len(demos)}), "
                         f"got {len(times)}.")
    out = []
    for m, d in enumerate(demos):
        if hasattr(d, "data") and hasattr(d, "time"):
            data = np.asarray(d.data, dtype=float)
            t = np.asarray(d.time, dtype=float)
            cols = tuple(d.columns)
            source = getattr(d, "source", None)
        else:
            data = np.asarray(d, dtype=float)
            if data.ndim == 1:
                data = data[:, None]
            cols = None
            source = None
            t = (np.asarray(times[m], dtype=float) if times is not None
                 else np.arange(data.shape[0]) / rate)
        if data.ndim != 2:
            raise ValueError(f"demonstrations[{m}] should be a 2-D array (N_m, D), got shape "
                             f"{data.shape}.")
        if cols is None:
            cols = (tuple(columns) if columns is not None
                    else tuple(f"x{i}" for i in range(data.shape[1])))
        if len(cols) != data.shape[1]:
            raise ValueError(f"demonstrations[{m}] has {data.shape[1]} columns but {len(cols)} "
                             "column names were given.")
        if t.shape != (data.shape[0],):
            raise ValueError(f"times of demonstrations[{m}] should have shape ({data.shape[0]},), "
                             f"got {t.shape}.")
        if np.isinf(data).any():
            raise ValueError(f"demonstrations[{m}] contains inf values.")
        out.append(_Raw(t, data, cols, source))
    first = out[0].columns
    for m, r in enumerate(out[1:], start=1):
        if r.columns != first:
            raise ValueError(f"demonstrations[{m}] has columns {list(r.columns)}, expected the "
                             f"columns of demonstrations[0], {list(first)}.")
    return out


#: Dropouts longer than this (s) are still interpolated, but with a warning.
LONG_DROPOUT = 0.25


def median_rate(raw):
    """The recordings' rate (Hz): 1 / the median time step of all of them together.

    Rounded to an integer when within 0.01 % of one (a tracker's 100 Hz comes out
    as 100.0000000002 from its float time stamps); 100 Hz without usable steps.
    """
    steps = np.concatenate([np.diff(np.unique(r.time)) for r in raw])
    steps = steps[steps > 0]
    rate = 1.0 / float(np.median(steps)) if steps.size else 100.0
    if abs(rate - round(rate)) < 1e-4 * rate:
        rate = float(round(rate))
    return rate


#: Recordings whose own rates differ by more than this factor get a warning: one output
#: rate then misrepresents some of them.
RATE_SPREAD = 2.0


def recording_rate(raw) -> tuple[float, str | None]:
    """The recordings' own rate (Hz): their samples over their duration, all together.

    ``sum_m (n_m - 1) / sum_m (t_m,last - t_m,first)`` over the distinct finite time
    stamps of every recording.  Unlike ``1 / median step``, this is the rate at which
    the recordings actually deliver samples when the steps are irregular: a tracker
    that sends bursts 0.3 ms apart every 4.6 ms has a median step of 0.3 ms (3333 Hz)
    but delivers 585 samples per second.  Rounded to an integer when within 0.01 % of
    one (a tracker's 100 Hz comes out as 100.0000000002 from its float time stamps);
    100 Hz without usable time stamps.

    Parameters
    ----------
    raw : list
        Objects with a ``time`` array and a ``source`` (:func:`as_demonstration_arrays`).

    Returns
    -------
    rate : float
    message : str or None
        A warning when the recordings' own rates differ by more than a factor of
        :data:`RATE_SPREAD` (one output rate then misrepresents some of them).
    """
    samples, spans, rates = 0, 0.0, []
    for m, r in enumerate(raw):
        t = np.unique(np.asarray(r.time, dtype=float))
        t = t[np.isfinite(t)]
        if t.size >= 2 and t[-1] > t[0]:
            samples += t.size - 1
            spans += float(t[-1] - t[0])
            name = r.source if r.source is not None else f"demonstrations[{m}]"
            rates.append(((t.size - 1) / float(t[-1] - t[0]), name))
    rate = samples / spans if spans > 0 else 100.0
    if abs(rate - round(rate)) < 1e-4 * rate:
        rate = float(round(rate))
    message = None
    if rates:
        (lo, slow), (hi, fast) = min(rates), max(rates)
        if hi > RATE_SPREAD * lo:
            message = (f"the recordings' rates differ by more than {RATE_SPREAD:g}x "
                       f"({lo:.4g} Hz in {slow}, {hi:.4g} Hz in {fast}); the result is "
                       f"sampled at {rate:.4g} Hz (--rate to choose)")
    return rate, message


def output_rate(raw, rate=None, *, stacklevel: int = 2) -> float:
    """The rate (Hz) of a learned output: ``rate`` when given, else the recordings' own.

    The recordings' own rate is :func:`recording_rate`; its warning (rates more than
    :data:`RATE_SPREAD` apart) is then issued as a :class:`KeytrajWarning`, with
    ``stacklevel`` counted from the caller as :func:`warnings.warn` counts it (1: the
    caller's line, 2: its caller's).  The rule of ``rate_`` of
    :class:`~keytraj.learner.TrajectoryLearner` and of the DBA baseline.
    """
    if rate is not None:
        return float(rate)
    value, message = recording_rate(raw)
    if message is not None:
        warnings.warn(message, KeytrajWarning, stacklevel=stacklevel + 1)
    return value


def preprocess_demonstrations(raw, *, rate=None, smoothing_window=10):
    """Step 1 of Fig. 1: unwrapping, uniform resampling, dropout filling, smoothing.

    Parameters
    ----------
    raw : list
        Output of :func:`as_demonstration_arrays` (objects with ``time``, ``data``,
        ``columns`` and ``source``).
    rate : float, optional
        Target rate (Hz); ``None``: the recordings' own rate, :func:`recording_rate`
        (what :class:`~keytraj.learner.TrajectoryLearner` uses).
    smoothing_window : int
        Gaussian window in samples (:func:`keytraj.preprocessing.gaussian_smooth`).

    Returns
    -------
    demos : list of ndarray (N_m, D)
    rate : float
        The rate used.

    Raises
    ------
    InputError
        Naming the demonstration's file, when its time stamps cannot be resampled
        (all equal, or a glitch that would make the uniform grid absurdly long).

    Notes
    -----
    Angle columns (roll, pitch, yaw) are unwrapped on the raw samples, *before*
    resampling, so that interpolating or averaging across a +-pi wrap cannot make 0
    out of 3.13 and -3.13; each demonstration is then shifted by whole turns to
    start within pi of the first one, so the mean over demonstrations of 3.13 and
    -3.13 is pi. Dropouts (NaN rows) are interpolated linearly; one longer than
    :data:`LONG_DROPOUT` seconds is reported with a :class:`KeytrajWarning`.
    """
    rate = recording_rate(raw)[0] if rate is None else float(rate)
    columns = raw[0].columns
    angle_idx = [i for i, c in enumerate(columns) if c.lower() in ANGLE_COLUMNS]
    demos, reference = [], None
    for m, r in enumerate(raw):
        name = r.source if r.source is not None else f"demonstrations[{m}]"
        t = np.asarray(r.time, dtype=float)
        finite_t = t[np.isfinite(t)]
        span = float(finite_t.max() - finite_t.min()) if finite_t.size else 0.0
        if span * rate > 100 * max(len(t), 1) + 1000:
            raise InputError(f"time stamps span {span:g} s for {len(t)} samples (median step "
                             f"{np.median(np.diff(finite_t)):g} s): a time stamp is probably "
                             "wrong", path=name)
        x = np.array(r.data, dtype=float)
        if angle_idx:
            x = unwrap_angles(x, columns)
        try:
            _, x = resample_uniform(t, x, rate=rate)
            gaps = _longest_gap(x)
            if gaps > LONG_DROPOUT * rate:
                warnings.warn(f"{name}: a dropout of {gaps} frames ({gaps / rate:.2f} s) was "
                              "interpolated linearly", KeytrajWarning, stacklevel=3)
            x = fill_gaps(x)
        except InputError:
            raise
        except ValueError as exc:
            raise InputError(str(exc), path=name) from None
        if angle_idx:
            x = unwrap_angles(x, columns, reference=reference)
            if reference is None:
                reference = x[0, angle_idx].copy()
        x = gaussian_smooth(x, smoothing_window)
        demos.append(np.ascontiguousarray(x))
    return demos, rate


def _longest_gap(x):
    """Length of the longest run of rows with a NaN, (N, D) -> int."""
    bad = np.isnan(x).any(axis=1)
    if not bad.any():
        return 0
    edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())

__all__ += ["as_demonstration_arrays", "preprocess_demonstrations", "median_rate",
            "recording_rate", "output_rate", "LONG_DROPOUT", "RATE_SPREAD"]


def angle_columns(columns) -> np.ndarray:
    """Indices of the columns named ``roll``, ``pitch`` or ``yaw`` (any case), (A,) int."""
    return np.array([i for i, c in enumerate(columns) if str(c).lower() in ANGLE_COLUMNS],
                    dtype=int)


def position_columns(columns) -> np.ndarray:
    """Indices of the columns that are not angles; every column when all are angles."""
    pos = np.setdiff1d(np.arange(len(columns)), angle_columns(columns))
    return pos if pos.size else np.arange(len(columns))


def adapted_delay(shortest: int, delay: int) -> int:
    """The velocity delay p for demonstrations of at least ``shortest`` frames.

    ``delay`` itself when ``shortest >= 2 delay + 2`` (Section II-B's delayed
    differences need p frames on each side); otherwise ``max(1, (shortest - 2) // 2)``.
    """
    if shortest < 2 * delay + 2:
        return max(1, (int(shortest) - 2) // 2)
    return int(delay)


__all__ += ["angle_columns", "position_columns", "adapted_delay"]
