"""Key-point correspondence through DTW to a refined reference (keytraj's default).

The paper groups key points by HMM state index (Section III-B): key point j of every
demonstration is the first frame of state j, and "the key points with the same index
correspond to identical spatial positions".  That holds while every demonstration's
Viterbi path cuts the task at the same places.  On tasks with repeated, similar
strokes (a serpentine fill, zig-zags) the states drift by a whole stroke from one
subject to another, and a cluster then averages opposite ends of a stroke.

keytraj's default keeps the paper's HMM (it picks X_y and re-times it, eq. 5) but
takes the correspondences from the alignment that the paper already computes:

1. :func:`refine_reference`: starting from X_y,warped, a few DTW barycenter
   averaging (DBA) updates (Petitjean, Ketterlin & Gancarski 2011) turn the single
   reference demonstration into the average shape of all of them, with the
   banded multidimensional DTW of eqs. (3)-(4);
2. :func:`matched_frames`: through each final warping path G_m, the demonstration
   frame matched to every reference frame;
3. :func:`median_progress` (the default) or :func:`average_progress`: the median or
   mean over demonstrations of their timing at each reference frame, so the
   generalized timing is a central timing (what eq. 5 approximates with mean state
   durations);
4. :func:`turning_frames` and :func:`select_key_frames`: key points at the
   reference's eq. (5) key times, at every sharp turn of any demonstration (mapped
   onto the reference), and no further apart than a maximum gap;
5. :func:`cluster_members`: the member of cluster j in demonstration m is X_m at
   the frame G_m matches to key frame j; no demonstration can contribute a point of
   another stroke, and no key point is null.

6. :func:`correspond` runs 1-5 for the learner; :func:`align_by_state` is the
   paper's own alignment (``preset="paper"``), which keeps the HMM-state key points
   and only re-times them through the DTW paths (Section IV-A).

Notation: R is the reference length (frames), M the number of demonstrations,
K the number of key-point clusters.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import dtw as _dtw
from .dtw import dba_update

__all__ = ["coarse_indices", "upsample_map", "map_to_path", "dba_update", "refine_reference",
           "matched_frames", "average_progress",
           "median_progress", "snap_to_turns", "geometric_median",
           "turning_frames", "select_key_frames", "cluster_members", "alignment_scale",
           "Correspondence", "correspond", "align_by_state", "state_key_times",
           "cluster_centers"]


def matched_frames(path, n_reference: int) -> np.ndarray:
    """Mean test frame matched to every reference frame by a warping path.

    The inverse view of :func:`keytraj.dtw.dtw_path_to_map`.

    Parameters
    ----------
    path : ndarray (P, 2) int
        Warping path rows (u, v) = (reference frame, test frame) from (0, 0) to
        (R - 1, F - 1), as returned by :func:`keytraj.dtw.dtw`.
    n_reference : int
        R.

    Returns
    -------
    v_of_u : ndarray (R,) float
        Non-decreasing; ``v_of_u[0] = 0`` and ``v_of_u[-1] = F - 1``.

    Examples
    --------
    >>> matched_frames([[0, 0], [0, 1], [1, 2], [2, 2]], 3).tolist()
    [0.0, 2.0, 2.0]
    """
    p = np.asarray(path)
    return _dtw.dtw_path_to_map(p[:, ::-1], n_reference)


def coarse_indices(n: int, stride: int) -> np.ndarray:
    """Frames kept by a coarse pass: every ``stride``-th frame and the last one."""
    return np.unique(np.concatenate([np.arange(0, int(n), int(stride)), [int(n) - 1]]))


def upsample_map(v_coarse, ref_index, test_index, n_reference: int) -> np.ndarray:
    """A coarse frame map at full resolution, by linear interpolation.

    Parameters
    ----------
    v_coarse : ndarray (R_c,)
        Coarse test frame (possibly fractional) matched to each coarse reference frame.
    ref_index, test_index : ndarray (R_c,), (F_c,) int
        The full-resolution frames of the coarse frames (:func:`coarse_indices`).
    n_reference : int
        R.

    Returns
    -------
    ndarray (R,)
        Full-resolution test frame matched to each reference frame; non-decreasing.
    """
    v_full = np.interp(v_coarse, np.arange(test_index.size, dtype=float), test_index)
    return np.interp(np.arange(int(n_reference), dtype=float), ref_index, v_full)


def map_to_path(v_of_u, n_test: int) -> np.ndarray:
    """A warping path (u, v) through the rounded frame map, steps (1,0), (0,1), (1,1).

    Parameters
    ----------
    v_of_u : ndarray (R,)
        Non-decreasing, from 0 to ``n_test - 1``.
    n_test : int

    Returns
    -------
    ndarray (P, 2) int64
        From (0, 0) to (R - 1, n_test - 1).

    Examples
    --------
    >>> map_to_path(np.array([0.0, 2.0, 2.0]), 3).tolist()
    [[0, 0], [1, 1], [1, 2], [2, 2]]
    """
    v = np.clip(np.rint(np.maximum.accumulate(np.asarray(v_of_u, float))), 0, n_test - 1)
    v = v.astype(np.int64)
    v[0], v[-1] = 0, n_test - 1
    v = np.maximum.accumulate(v)
    # row u >= 1 holds v[u-1]+1 .. v[u] (a diagonal step into it, then along it), or
    # v[u] alone when the map does not advance
    jump = np.diff(v)
    counts = np.maximum(jump, 1)
    start = np.where(jump >= 1, v[:-1] + 1, v[1:])
    offset = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    u_col = np.repeat(np.arange(1, v.size, dtype=np.int64), counts)
    v_col = np.repeat(start, counts) + offset
    return np.concatenate([np.zeros((1, 2), dtype=np.int64),
                           np.column_stack([u_col, v_col]).astype(np.int64)])


def refine_reference(reference, series, align, *, n_iter: int = 3, tol: float = 1e-3):
    """DTW barycenter averaging started from ``reference`` (step 1 above).

    :func:`keytraj.dtw.dtw_barycenter` from ``reference`` with the caller's aligner;
    an update that raises the summed DTW cost is discarded and ends the updates
    (DBA's update is not guaranteed to descend under a band), one that leaves it
    unchanged is kept.

    Parameters
    ----------
    reference : ndarray (R, D)
        The start, X_y,warped in keytraj (normalised coordinates).
    series : list of ndarray (N_m, D)
        The demonstrations, in the same coordinates.
    align : callable
        ``align(reference, series) -> list of (cost, path)``, the banded DTW of
        eqs. (3)-(4) of every series against ``reference``.
    n_iter : int, default 3
        Maximum barycenter updates; 0 keeps ``reference`` and only aligns.
    tol : float, default 1e-3
        Stop when the summed DTW cost falls by this fraction or less.

    Returns
    -------
    barycenter : ndarray (R, D)
    results : list of (cost, path)
        The alignment of every series against ``barycenter``.
    n_updates : int
        Barycenter updates kept.
    """
    barycenter, info = _dtw.dtw_barycenter(list(series), np.asarray(reference, dtype=float),
                                           n_iter, tol, align=align, accept_equal=True)
    return barycenter, info["alignments"], info["n_updates"]


def average_progress(v_of_u, lengths) -> np.ndarray:
    """Mean normalised time of the demonstrations at every reference frame.

    Parameters
    ----------
    v_of_u : list of ndarray (R,)
        :func:`matched_frames` of every demonstration.
    lengths : array_like (M,)
        N_m.

    Returns
    -------
    ndarray (R,)
        ``mean_m v_m(u) / (N_m - 1)``, non-decreasing from 0 to 1.  Multiplied by
        the mean duration it is the generalized time of reference frame u: the
        average of the demonstrations' own timings, which is what the linear
        scaling of eq. (8) compares against.
    """
    fr = [np.asarray(v, dtype=float) / max(int(n) - 1, 1) for v, n in zip(v_of_u, lengths)]
    return np.mean(fr, axis=0)


def median_progress(paths, lengths, n_reference: int) -> np.ndarray:
    """Normalised generalized time of every reference frame, by the median timing.

    At each normalised time tau, demonstration m is at reference frame
    ``u_m(tau) = u_of_v_m(tau (N_m - 1))``; the generalized trajectory is put at the
    median of those frames over m, which is where the sum of distances to the
    demonstrations at tau (eq. 8 with linear scaling) is smallest when the path is
    locally straight.  The median of non-decreasing functions is non-decreasing;
    inverting it gives the normalised time of every reference frame.

    Parameters
    ----------
    paths : list of ndarray (P_m, 2)
        Warping paths (u, v) against the reference.
    lengths : array_like (M,)
        N_m.
    n_reference : int
        R.

    Returns
    -------
    ndarray (R,)
        Non-decreasing from 0 to 1.
    """
    tau = np.linspace(0.0, 1.0, int(n_reference))
    u_tau = np.empty((len(paths), tau.size))
    for m, (path, n) in enumerate(zip(paths, lengths)):
        u_of_v = _dtw.dtw_path_to_map(path, int(n))
        u_tau[m] = np.interp(tau * (int(n) - 1), np.arange(int(n), dtype=float), u_of_v)
    med = np.median(u_tau, axis=0)
    # strictly increasing for the inversion (flats are dwells: their frames share
    # the time of the dwell's middle)
    xp = med + np.arange(tau.size) * 1e-9
    out = np.interp(np.arange(int(n_reference), dtype=float), xp, tau)
    out[0], out[-1] = 0.0, 1.0
    return out


def turning_frames(x, *, radius: float, min_angle: float = np.deg2rad(45.0)) -> np.ndarray:
    """Frames where a path turns sharply, independent of its speed.

    At frame n the turning angle is the angle between ``x[n] - x[a]`` and
    ``x[b] - x[n]``, where a and b are the frames an arc length ``radius`` before
    and after n.  Frames whose angle exceeds ``min_angle`` form runs; each run gives
    its frame of largest angle (the middle of a dwell, where the angle is constant).

    Parameters
    ----------
    x : ndarray (N, P)
        Positions.
    radius : float
        Arc length, in the units of ``x``.
    min_angle : float, default 45 degrees
        Radians.

    Returns
    -------
    ndarray (K,) int
        Increasing frames.

    Examples
    --------
    >>> path = [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]]
    >>> turning_frames(path, radius=1.0).tolist()
    [2]
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    if n < 3 or not radius > 0:
        return np.zeros(0, dtype=np.int64)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])
    a = np.clip(np.searchsorted(s, s - radius, side="right") - 1, 0, n - 1)
    b = np.clip(np.searchsorted(s, s + radius, side="left"), 0, n - 1)
    v1 = x - x[a]
    v2 = x[b] - x
    n1 = np.linalg.norm(v1, axis=1)
    n2 = np.linalg.norm(v2, axis=1)
    valid = (n1 > 0.5 * radius) & (n2 > 0.5 * radius)
    cos = np.einsum("ij,ij->i", v1, v2) / np.where(valid, n1 * n2, 1.0)
    angle = np.where(valid, np.arccos(np.clip(cos, -1.0, 1.0)), 0.0)
    hot = angle > min_angle
    if not hot.any():
        return np.zeros(0, dtype=np.int64)
    edges = np.diff(np.concatenate([[0], hot.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    out = []
    for s0, s1 in zip(starts, stops):
        seg = angle[s0:s1]
        best = np.flatnonzero(seg >= seg.max() - 1e-9)
        out.append(s0 + int(best[best.size // 2]))
    return np.asarray(out, dtype=np.int64)


def _merge_close(frames, min_separation):
    """Merge sorted frames closer than ``min_separation`` into their median."""
    if frames.size == 0:
        return frames
    frames = np.sort(frames)
    groups = np.split(frames, np.flatnonzero(np.diff(frames) >= min_separation) + 1)
    return np.array([float(np.median(g)) for g in groups])


def select_key_frames(base, turns, n_reference: int, *, min_separation: float,
                      max_gap: float) -> np.ndarray:
    """Key frames on the reference: the ends, then turns, then the base key points.

    Parameters
    ----------
    base : array_like (J,)
        The reference's own key frames (eq. 5).
    turns : array_like (T,)
        Turning frames of every demonstration, mapped onto the reference.
    n_reference : int
        R; frames 0 and R - 1 are always key frames.
    min_separation : float
        Turns closer than this are merged (their median). Then, in the order
        ends, turns, base, a frame is kept only if it lies at least
        ``min_separation / 2`` from every frame kept so far: two clusters a frame
        apart would make the spline zig-zag between their centres.
    max_gap : float
        Consecutive key frames further apart get evenly spaced frames between them.

    Returns
    -------
    ndarray (K,) float
        Strictly increasing, from 0 to R - 1.

    Examples
    --------
    >>> select_key_frames([10, 30, 31], [29.0, 29.5], 50, min_separation=4,
    ...                   max_gap=0).tolist()
    [0.0, 10.0, 29.25, 49.0]
    """
    last = float(n_reference - 1)
    turns = _merge_close(np.asarray(turns, dtype=float), min_separation)
    base = np.asarray(base, dtype=float)
    kept = [0.0, last]
    for f in np.concatenate([turns, base]):
        if 0 < f < last and min(abs(f - k) for k in kept) >= 0.5 * min_separation:
            kept.append(float(f))
    frames = np.unique(kept)
    if max_gap > 0:
        pieces = [frames[:1]]
        for f0, f1 in zip(frames[:-1], frames[1:]):
            k = int(np.ceil((f1 - f0) / max_gap))
            pieces.append(np.linspace(f0, f1, k + 1)[1:])
        frames = np.concatenate(pieces)
    return frames


def snap_to_turns(frames, turns, u_of_v, key_frames, window: float) -> np.ndarray:
    """Move cluster members onto the demonstration's own turning frames.

    DTW matches a corner of the reference to within a few frames of the corner of
    each demonstration; at a sharp turn those frames are millimetres off the turn.
    Where demonstration m has a turning frame whose reference frame lies within
    ``window`` of key frame j, its member of cluster j becomes that turning frame.

    Parameters
    ----------
    frames : ndarray (M, K) int
        Members from :func:`cluster_members`; a modified copy is returned.
    turns : list of ndarray (T_m,) int
        :func:`turning_frames` of every demonstration.
    u_of_v : list of ndarray (N_m,)
        Reference frame of every demonstration frame
        (:func:`keytraj.dtw.dtw_path_to_map`).
    key_frames : ndarray (K,)
    window : float
        Reference frames.

    Returns
    -------
    ndarray (M, K) int
        Still non-decreasing along K for every m.
    """
    out = np.array(frames, copy=True)
    for m, (t, u) in enumerate(zip(turns, u_of_v)):
        if t.size == 0:
            continue
        ut = u[t]
        idx = np.clip(np.searchsorted(ut, key_frames), 1, max(t.size - 1, 1))
        cand = np.stack([idx - 1, np.minimum(idx, t.size - 1)])
        dist = np.abs(ut[cand] - key_frames[None, :])
        best = cand[np.argmin(dist, axis=0), np.arange(key_frames.size)]
        close = np.abs(ut[best] - key_frames) <= window
        out[m, close] = t[best[close]]
        out[m] = np.maximum.accumulate(out[m])
    return out


def geometric_median(points, *, n_iter: int = 50, tol: float = 1e-9) -> np.ndarray:
    """Geometric median of every cluster (Weiszfeld's algorithm), (M, K, D) -> (K, D).

    The point that minimises the sum of Euclidean distances to the M members, the
    quantity eq. (8) sums; unlike the mean, one member far from the others moves it
    little.  Starts from the mean; a member the iterate lands on counts with the
    tiny distance ``tol`` (the usual safeguard).
    """
    P = np.asarray(points, dtype=float)
    g = P.mean(axis=0)
    for _ in range(int(n_iter)):
        d = np.maximum(np.linalg.norm(P - g[None], axis=2), tol)
        w = 1.0 / d
        new = (w[..., None] * P).sum(axis=0) / w.sum(axis=0)[..., None]
        if np.max(np.abs(new - g)) <= tol * (1.0 + np.max(np.abs(g))):
            g = new
            break
        g = new
    return g


def cluster_members(series, v_of_u, key_frames) -> tuple[np.ndarray, np.ndarray]:
    """The key points of every demonstration at the reference's key frames.

    Parameters
    ----------
    series : list of ndarray (N_m, D)
    v_of_u : list of ndarray (R,)
        :func:`matched_frames` of every demonstration.
    key_frames : ndarray (K,)
        Reference frames, possibly fractional.

    Returns
    -------
    frames : ndarray (M, K) int
        The demonstration frame matched to each key frame (``v_m`` interpolated
        linearly between reference frames, then rounded to the nearest frame).
    points : ndarray (M, K, D)
        ``series[m][frames[m]]``.
    """
    R = v_of_u[0].shape[0]
    u = np.arange(R, dtype=float)
    M, K, D = len(series), len(key_frames), series[0].shape[1]
    frames = np.empty((M, K), dtype=np.int64)
    points = np.empty((M, K, D))
    for m, (x, v) in enumerate(zip(series, v_of_u)):
        f = np.clip(np.rint(np.interp(key_frames, u, v)), 0, x.shape[0] - 1).astype(np.int64)
        frames[m] = f
        points[m] = x[f]
    return frames, points


def alignment_scale(demonstrations, position_columns, angle_weight: float):
    """Offset and scale (D,) of the coordinates the correspondence DTW runs on.

    The paper z-scores every dimension (eq. 4 on x_hat).  That lets a dimension that
    barely varies weigh like one that carries the task: a tool's yaw swinging by a few
    degrees, z-scored, outweighs a 30 mm step between two strokes of a fill, and DTW
    then matches a stroke end to its neighbour.  Here the position columns share one
    scale, the root-mean-square of their standard deviations, so the geometry is kept;
    each angle column is scaled to its standard deviation divided by ``angle_weight``.
    A column that does not vary gets scale 1.

    Parameters
    ----------
    demonstrations : list of ndarray (N_m, D)
    position_columns : ndarray (P,) int
    angle_weight : float > 0

    Returns
    -------
    mean, scale : ndarray (D,)
    """
    X = np.concatenate(demonstrations, axis=0)
    mean = X.mean(axis=0)
    std = X.std(axis=0)
    pos = np.asarray(position_columns)
    scale = np.empty_like(std)
    scale[pos] = np.sqrt(np.mean(std[pos] ** 2))
    ang = np.setdiff1d(np.arange(std.size), pos)
    scale[ang] = std[ang] / angle_weight
    scale[~(scale > 0)] = 1.0
    return mean, scale


def state_key_times(u_of_v, state_key_frames, null_mask, dt: float) -> np.ndarray:
    """Times (s) of the HMM-state key points through the alignment (K_m^DTW), (M, N_s + 1).

    ``u_of_v[m]`` is the reference frame of every frame of demonstration m
    (:func:`keytraj.dtw.dtw_path_to_map`); NaN for null key points.
    """
    out = np.full(state_key_frames.shape, np.nan)
    for m, u in enumerate(u_of_v):
        ok = ~null_mask[m]
        out[m, ok] = u[state_key_frames[m, ok]] * dt
    return out


def align_by_state(demonstrations, reference, state_key_frames, null_mask, *, dt: float,
                   align):
    """Section IV-A as in the paper: DTW against X_y,warped re-times the state key points.

    Parameters
    ----------
    demonstrations : list of ndarray (N_m, D)
        In the coordinates of the alignment (z-scored positions).
    reference : ndarray (L, D)
        X_y,warped in the same coordinates.
    state_key_frames, null_mask : ndarray (M, N_s + 1)
        The Viterbi key points (:func:`keytraj.keypoints.viterbi_key_points`).
    dt : float
        Seconds per frame.
    align : callable
        ``align(reference, series) -> list of (cost, path)``, the banded DTW of eqs.
        (3)-(4).

    Returns
    -------
    paths : list of ndarray (P_m, 2)
    costs : ndarray (M,)
    key_times : ndarray (M, N_s + 1)
        The key-point times (s) through G_m; NaN for null key points.
    """
    from . import dtw as _dtw

    results = align(reference, demonstrations)
    paths = [path for _, path in results]
    u_of_v = [_dtw.dtw_path_to_map(path, x.shape[0]) for x, path in zip(demonstrations, paths)]
    return (paths, np.asarray([cost for cost, _ in results]),
            state_key_times(u_of_v, state_key_frames, null_mask, dt))


@dataclass(frozen=True)
class Correspondence:
    """The key-point clusters through the DTW alignment (:func:`correspond`).

    Attributes
    ----------
    reference_refined : ndarray (L, D)
        X_y,warped after the DBA updates (the average shape), in data units.
    refine_updates : int
    stride : int
        The alignment ran on every ``stride``-th frame (then interpolated).
    costs : ndarray (M,)
    paths : list of ndarray (P_m, 2)
        G_m as (u, v) = (reference frame, demonstration frame), at full resolution.
    state_key_times : ndarray (M, N_s + 1)
        The paper's key points timed through the same alignment (for the baselines).
    key_frames : ndarray (K,)
        The key frames on the reference (eq. 5 key times, turns, gaps).
    turn_frames : ndarray
        Every demonstration's sharp turns, mapped onto the reference.
    frames : ndarray (M, K) int
        The member of cluster j in demonstration m.
    points : ndarray (M, K, D)
    times : ndarray (M, K)
        Every member at its cluster's time (s), non-decreasing along K.
    """

    reference_refined: np.ndarray
    refine_updates: int
    stride: int
    costs: np.ndarray
    paths: list
    state_key_times: np.ndarray
    key_frames: np.ndarray
    turn_frames: np.ndarray
    frames: np.ndarray
    points: np.ndarray
    times: np.ndarray


def correspond(demonstrations, reference_warped, reference_key_times, state_key_frames,
               state_null_mask, *, dt: float, position_columns, align, angle_weight: float,
               alignment_frames: int, refine_iter: int, timing: str, turn_angle: float,
               turn_radius: float, key_gap: float, min_separation: float) -> Correspondence:
    """The default correspondence of keytraj: key-point clusters through the DTW alignment.

    X_y,warped is refined by DBA into the average shape, every demonstration is
    aligned to it, and cluster j takes from each demonstration the frame its warping
    path matches to key frame j of the reference (steps 1-5 of the module notes).  The
    key frames are the eq. (5) key times of X_y,warped, every sharp turn of any
    demonstration (mapped onto the reference), and evenly spaced frames where they
    would be more than ``key_gap`` apart.  A cluster's time is the demonstrations'
    median (``timing="median"``) or mean normalised time there times the generalized
    duration, so key-point times never run backwards.

    Parameters
    ----------
    demonstrations : list of ndarray (N_m, D)
        The preprocessed demonstrations X_m.
    reference_warped : ndarray (L, D)
        X_y,warped (:func:`keytraj.keypoints.retime_reference`).
    reference_key_times : ndarray (N_s + 1,)
        Its eq. (5) key-point frames.
    state_key_frames, state_null_mask : ndarray (M, N_s + 1)
        The Viterbi key points.
    dt : float
        Seconds per frame.
    position_columns : ndarray (P,) int
        Which columns are positions (the turn test and the alignment scale use them).
    align : callable
        ``align(reference, series) -> list of (cost, path)``, the banded DTW of
        eqs. (3)-(4) with the alignment band.
    angle_weight, alignment_frames, refine_iter, timing, turn_angle, turn_radius, key_gap
        The learner's parameters of the same names.
    min_separation : float
        Frames; turns closer than this are merged (:func:`select_key_frames`).

    Returns
    -------
    Correspondence
    """
    from . import dtw as _dtw

    lengths = np.array([x.shape[0] for x in demonstrations])
    mean, scale = alignment_scale(demonstrations, position_columns, angle_weight)
    L = reference_warped.shape[0]
    frames_max = int(alignment_frames)
    stride = (max(1, -(-int(lengths.max()) // frames_max)) if frames_max else 1)
    ref_idx = coarse_indices(L, stride)
    idx = [coarse_indices(n, stride) for n in lengths]
    tests = [np.ascontiguousarray((x[i] - mean) / scale) for x, i in zip(demonstrations, idx)]
    ref0 = np.ascontiguousarray((reference_warped[ref_idx] - mean) / scale)
    refined, results, n_updates = refine_reference(ref0, tests, align, n_iter=refine_iter)
    reference_refined = np.column_stack([
        np.interp(np.arange(L, dtype=float), ref_idx, refined[:, d] * scale[d] + mean[d])
        for d in range(refined.shape[1])])
    costs = np.asarray([cost for cost, _ in results])
    v_of_u = [upsample_map(matched_frames(path, ref_idx.size), ref_idx, i, L)
              for (_, path), i in zip(results, idx)]
    paths = [map_to_path(v, int(n)) for v, n in zip(v_of_u, lengths)]
    u_of_v = [_dtw.dtw_path_to_map(path, int(n)) for path, n in zip(paths, lengths)]
    if timing == "median":
        progress = median_progress(paths, lengths, L)
    else:
        progress = average_progress(v_of_u, lengths)
    st = state_key_times(u_of_v, state_key_frames, state_null_mask, dt)

    demo_turns = [np.zeros(0, dtype=np.int64)] * len(tests)
    if turn_angle > 0:
        X = [x[:, position_columns] for x in demonstrations]
        lo = np.min([x.min(axis=0) for x in X], axis=0)
        hi = np.max([x.max(axis=0) for x in X], axis=0)
        radius = turn_radius * float(np.linalg.norm(hi - lo))
        demo_turns = [turning_frames(x, radius=radius, min_angle=np.deg2rad(turn_angle))
                      for x in X]
    turns = np.concatenate([u[t] for u, t in zip(u_of_v, demo_turns)])
    gap = key_gap / dt
    key_frames = select_key_frames(reference_key_times, turns, L,
                                   min_separation=min_separation, max_gap=gap)
    frames, _ = cluster_members(demonstrations, v_of_u, key_frames)
    frames = snap_to_turns(frames, demo_turns, u_of_v, key_frames, window=min_separation)
    points = np.stack([x[f] for x, f in zip(demonstrations, frames)])
    duration = (L - 1) * dt
    times = np.interp(key_frames, np.arange(L, dtype=float), progress) * duration
    return Correspondence(reference_refined, int(n_updates), stride, costs, paths, st,
                          key_frames, turns, frames, points,
                          np.broadcast_to(times, frames.shape).copy())


def cluster_centers(points, position_columns) -> np.ndarray:
    """The point the spline fits for each cluster, (M, K, D) -> (K, D).

    The geometric median of the members' positions (:func:`geometric_median`: one
    member far from the others moves it little) and the mean of the other columns
    (angles).
    """
    points = np.asarray(points, dtype=float)
    centers = points.mean(axis=0)
    centers[:, position_columns] = geometric_median(points[:, :, position_columns])
    return centers
