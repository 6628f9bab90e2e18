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
4. :func:`turning_frames` and :func:`group_turns`: every sharp turn of every
   demonstration, and the turns of different demonstrations that are one corner of
   the task (by reference frame and by place, one turn per demonstration);
5. :func:`select_key_frames`, :func:`fill_time_gaps` and :func:`thin_in_time`: key
   points at the corners, at the reference's eq. (5) key times and no further apart
   than a maximum gap, on the reference and in the generalized time, and no closer
   in time than half the key-point separation (corners first);
6. :func:`cluster_members` and :func:`snap_to_places`: the member of cluster j in
   demonstration m is X_m at the frame G_m matches to key frame j, or, for a corner,
   its own turn there (or its frame nearest the corner); no demonstration can
   contribute a point of another stroke, and no key point is null.

7. :func:`correspond` runs 1-6 for the learner; :func:`align_by_state` is the
   paper's own alignment (``preset="paper"``), which keeps the HMM-state key points
   and only re-times them through the DTW paths (Section IV-A).

Notation: R is the reference length (frames), M the number of demonstrations,
K the number of key-point clusters.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numba
import numpy as np

from . import dtw as _dtw
from .dtw import dba_update

#: Seconds: the turns of two demonstrations at one corner map onto the reference
#: within this of each other (:func:`group_turns`), and a demonstration that passes
#: a corner without a sharp turn of its own is looked for this far around it
#: (:func:`snap_to_places`).
TURN_TOLERANCE = 0.5

#: A group of turns is a corner of the task (:func:`correspond`) when more than this
#: fraction of the demonstrations turn sharply in it.
CORNER_SHARE = 0.5

__all__ = ["coarse_indices", "upsample_map", "map_to_path", "dba_update", "refine_reference",
           "matched_frames", "average_progress", "median_progress", "turning_frames",
           "group_turns", "select_key_frames", "fill_time_gaps", "thin_in_time",
           "cluster_members", "snap_to_places", "geometric_median", "alignment_scale",
           "Correspondence", "correspond", "with_clusters", "align_by_state",
           "state_key_times",
           "cluster_centers", "TURN_TOLERANCE", "CORNER_SHARE"]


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


@numba.njit(cache=True, nogil=True)
def _chord_kernel(x, s, radius):  # pragma: no cover - compiled; tested through its wrapper
    """Kernel of :func:`_chord_neighbours`: ``(a, b)`` for every frame.

    ``x`` (n, P), its arc lengths ``s`` (n,), non-decreasing.
    """
    n, P = x.shape
    a = np.empty(n, dtype=np.int64)
    b = np.empty(n, dtype=np.int64)
    lo = -1                       # the last frame an arc length >= radius before i
    hi = 0                        # the first frame an arc length >= radius after i
    for i in range(n):
        while lo + 1 < n and s[lo + 1] <= s[i] - radius:
            lo += 1
        k = max(lo, 0)
        while k > 0:
            d = 0.0
            for p in range(P):
                d += (x[k, p] - x[i, p]) ** 2
            if np.sqrt(d) >= radius:
                break
            k -= 1
        a[i] = k
        while hi < n and s[hi] < s[i] + radius:
            hi += 1
        k = min(hi, n - 1)
        while k < n - 1:
            d = 0.0
            for p in range(P):
                d += (x[k, p] - x[i, p]) ** 2
            if np.sqrt(d) >= radius:
                break
            k += 1
        b[i] = k
    return a, b


def _chord_neighbours(x, radius: float):
    """For every frame n, the nearest frames a < n and b > n at distance >= ``radius``.

    Returns ``(a, b, valid)``; ``valid`` is False where either does not exist (a or b
    is then the first or the last frame).  The search starts at the frames an arc
    length ``radius`` away (a chord is never longer than its arc, so nothing nearer
    qualifies) and steps outwards; a numba kernel (:func:`_chord_kernel`), as the
    steps where a tool dwells are many (the NumPy version, one step of every frame
    at a time, took 0.07 s of a 1.5 s fit at the paper's size; the tests keep it as
    the reference).
    """
    x = np.ascontiguousarray(x, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])
    a, b = _chord_kernel(x, s, float(radius))
    valid = ((np.linalg.norm(x[a] - x, axis=1) >= radius)
             & (np.linalg.norm(x[b] - x, axis=1) >= radius))
    return a, b, valid


def turning_frames(x, *, radius: float, min_angle: float = np.deg2rad(45.0)) -> np.ndarray:
    """Frames where a path turns sharply, independent of its speed.

    At frame n the turning angle is the angle between ``x[n] - x[a]`` and
    ``x[b] - x[n]``, where a and b are the nearest frames before and after n at a
    distance of at least ``radius`` from it (:func:`_chord_neighbours`; distance, not
    arc length, so that a tool trembling where it stops at a corner does not hide
    the corner in the arc length of its tremor).  Frames whose angle exceeds
    ``min_angle`` form runs; each run gives its frame of largest angle (the middle of
    a dwell, where the angle is constant).  Frames with no such a or b (within
    ``radius`` of an end) have angle 0.

    Parameters
    ----------
    x : ndarray (N, P)
        Positions.
    radius : float
        Distance, in the units of ``x``.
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
    a, b, valid = _chord_neighbours(x, float(radius))
    v1 = x - x[a]
    v2 = x[b] - x
    n1 = np.linalg.norm(v1, axis=1)
    n2 = np.linalg.norm(v2, axis=1)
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


def select_key_frames(base, corners, n_reference: int, *, min_separation: float,
                      max_gap: float) -> np.ndarray:
    """Key frames on the reference: the ends, then the corners, then the base key points.

    Parameters
    ----------
    base : array_like (J,)
        The reference's own key frames (eq. 5).
    corners : array_like (C,)
        One reference frame per corner (:func:`group_turns`); each is kept, unless
        it lies within ``min_separation / 2`` of an end.
    n_reference : int
        R; frames 0 and R - 1 are always key frames.
    min_separation : float
        A base frame is kept only if it lies at least ``min_separation / 2`` from
        every frame kept so far: two clusters a frame apart would make the spline
        zig-zag between their centres.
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
    [0.0, 10.0, 29.0, 29.5, 49.0]
    """
    last = float(n_reference - 1)
    half = 0.5 * min_separation
    kept = [0.0, last] + [float(f) for f in np.unique(np.asarray(corners, dtype=float))
                          if half <= f <= last - half]
    for f in np.asarray(base, dtype=float):
        if 0 < f < last and min(abs(f - k) for k in kept) >= half:
            kept.append(float(f))
    frames = np.unique(kept)
    if max_gap > 0:
        pieces = [frames[:1]]
        for f0, f1 in zip(frames[:-1], frames[1:]):
            k = int(np.ceil((f1 - f0) / max_gap))
            pieces.append(np.linspace(f0, f1, k + 1)[1:])
        frames = np.concatenate(pieces)
    return frames


def group_turns(turns, u_of_v, positions, *, radius: float, tolerance: float,
                reference=None) -> list[dict]:
    """The sharp turns of different demonstrations that are one corner of the task.

    1. Taken in reference order, a turn of demonstration m (frame t, mapped to the
       reference frame ``u_m(t)``, at the place ``positions[m][t]``) joins the group
       whose place (the mean of its members') is nearest to its own, among the
       groups that have no turn of m yet, lie within ``radius`` of it and reached
       the reference less than ``tolerance`` frames before; otherwise it starts a
       group.
    2. Groups within ``radius`` of each other with no demonstration in common are
       merged when their reference frames are less than ``2 tolerance`` apart (a
       demonstration whose alignment is off by more than ``tolerance`` there), or
       when the reference stays within ``2 radius`` of their place from one to the
       other (a reference that dwells at the corner: the demonstrations' turns there
       map anywhere along the dwell).
    3. In the order of the groups' frames (the median of their members' reference
       frames), every demonstration's turns must come in its own order; where two
       do not, the turn is taken out of the smaller group (empty groups go).

    Near a corner the DTW path is poorly determined (the tool slows down, so many
    frames are at almost the same place), and the two corners of a short stroke
    (a stroke end and the step to the next stroke) can map onto interleaved
    reference frames; grouping by reference frame alone then mixes them.  The
    place tells them apart; one turn per demonstration and group keeps two corners
    of one demonstration apart however close.

    Parameters
    ----------
    turns : list of ndarray (T_m,) int
        :func:`turning_frames` of every demonstration.
    u_of_v : list of ndarray (N_m,)
        Reference frame of every frame of every demonstration.
    positions : list of ndarray (N_m, P)
        The position columns of every demonstration.
    radius : float
        Position units.
    tolerance : float
        Reference frames.
    reference : ndarray (L, P), optional
        The reference's position columns (for the dwell test of step 2).

    Returns
    -------
    list of dict
        In reference order: ``{"members": {m: frame}, "frame": float, "place":
        ndarray (P,)}``, ``frame`` the median of the members' reference frames.

    Examples
    --------
    >>> u = [np.arange(10.0), np.arange(10.0)]
    >>> X = [np.array([[0.0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [2, 3], [3, 3], [4, 3],
    ...                [5, 3], [6, 3]])] * 2
    >>> [sorted(g["members"].items()) for g in group_turns(
    ...     [np.array([2, 5]), np.array([2, 5])], u, X, radius=1.0, tolerance=5.0)]
    [[(0, 2), (1, 2)], [(0, 5), (1, 5)]]
    """
    items = sorted((float(u[t]), m, int(t)) for m, (ts, u) in enumerate(zip(turns, u_of_v))
                   for t in np.asarray(ts).ravel())
    groups, active = [], []
    for u, m, t in items:
        place = np.asarray(positions[m][t], dtype=float)
        active = [g for g in active if g["last"] >= u - tolerance]
        best, best_d = None, radius
        for g in active:
            if m in g["members"]:
                continue
            d = float(np.linalg.norm(g["sum"] / len(g["members"]) - place))
            if d <= best_d:
                best, best_d = g, d
        if best is None:
            best = {"members": {}, "u": [], "sum": np.zeros_like(place), "last": u}
            groups.append(best)
            active.append(best)
        best["members"][m] = t
        best["u"].append(u)
        best["sum"] = best["sum"] + place
        best["last"] = max(best["last"], u)
    merged = True
    while merged:
        merged = False
        for i in range(len(groups)):
            g = groups[i]
            for j in range(i + 1, len(groups)):
                h = groups[j]
                if set(g["members"]) & set(h["members"]):
                    continue
                pg, ph = g["sum"] / len(g["members"]), h["sum"] / len(h["members"])
                if np.linalg.norm(pg - ph) > radius:
                    continue
                lo = min(max(g["u"]), max(h["u"]))
                hi = max(min(g["u"]), min(h["u"]))
                near = hi - lo <= 2 * tolerance
                if not near and reference is not None:
                    between = reference[int(np.floor(lo)):int(np.ceil(hi)) + 1]
                    near = bool(np.all(np.linalg.norm(between - 0.5 * (pg + ph), axis=1)
                                       <= 2 * radius))
                if near:
                    g["members"].update(h["members"])
                    g["u"] += h["u"]
                    g["sum"] = g["sum"] + h["sum"]
                    del groups[j]
                    merged = True
                    break
            if merged:
                break
    out = sorted(({"members": g["members"], "frame": float(np.median(g["u"])),
                   "u": dict(zip(g["members"], g["u"]))} for g in groups),
                 key=lambda g: g["frame"])
    changed = True
    while changed:
        changed = False
        for i, g in enumerate(out):
            for h in out[i + 1:]:
                for m in set(g["members"]) & set(h["members"]):
                    if g["members"][m] > h["members"][m]:
                        small = g if len(g["members"]) < len(h["members"]) else h
                        del small["members"][m], small["u"][m]
                        changed = True
        if changed:
            out = sorted(({"members": g["members"], "frame": float(np.median(list(
                g["u"].values()))), "u": g["u"]} for g in out if g["members"]),
                key=lambda g: g["frame"])
    return [{"members": g["members"], "frame": g["frame"],
             "place": np.mean([positions[m][t] for m, t in g["members"].items()], axis=0)}
            for g in out]


def snap_to_places(frames, key_index, groups, u_of_v, positions, key_frames, window: float):
    """Cluster members at the turn groups' corners.

    For key frame ``key_index[i]``, made from turn group ``groups[i]``
    (:func:`group_turns`), the member of demonstration m is its own turn of the
    group; a demonstration without one gets its frame nearest to the group's
    place among those whose reference frame lies within ``window`` of the key
    frame (where it passes the corner without turning sharply).

    Parameters
    ----------
    frames : ndarray (M, K) int
        Members from :func:`cluster_members`; a modified copy is returned.
    key_index : ndarray (G,) int
        The column of each group's key frame in ``frames``.
    groups : list of dict
        :func:`group_turns`.
    u_of_v : list of ndarray (N_m,)
    positions : list of ndarray (N_m, P)
    key_frames : ndarray (K,)
    window : float
        Reference frames.

    Returns
    -------
    ndarray (M, K) int
        Non-decreasing along K for every m.
    """
    out = np.array(frames, copy=True)
    for j, g in zip(key_index, groups):
        for m, (u, x) in enumerate(zip(u_of_v, positions)):
            if m in g["members"]:
                out[m, j] = g["members"][m]
                continue
            near = np.flatnonzero(np.abs(u - key_frames[j]) <= window)
            if near.size:
                out[m, j] = near[np.argmin(np.linalg.norm(x[near] - g["place"], axis=1))]
    return np.maximum.accumulate(out, axis=1)


def fill_time_gaps(key_frames, progress, duration: float, max_gap: float) -> np.ndarray:
    """Key frames such that no two consecutive key times lie more than ``max_gap`` apart.

    The generalized time of reference frame u is ``progress(u) * duration``; where
    the reference runs faster than the demonstrations' median timing (a few
    reference frames for a long stretch of time), key frames evenly spaced on the
    reference leave long gaps in time, where the spline would be free.  Between two
    key frames whose times are more than ``max_gap`` apart, frames are added at
    evenly spaced times (fractional reference frames, through the inverse of
    ``progress``).

    Parameters
    ----------
    key_frames : ndarray (K,)
        Increasing reference frames.
    progress : ndarray (L,)
        Non-decreasing normalised time of every reference frame.
    duration : float
        Seconds.
    max_gap : float
        Seconds; 0 returns ``key_frames``.

    Returns
    -------
    ndarray (K',)
        Increasing, a superset of ``key_frames``.

    Examples
    --------
    >>> progress = np.r_[0.0, 0.1, 0.9, 1.0]       # frame 1 -> 2 takes 80 % of the time
    >>> fill_time_gaps(np.array([0.0, 1, 2, 3]), progress, 10.0, 2.0).tolist()
    [0.0, 1.0, 1.25, 1.5, 1.75, 2.0, 3.0]
    """
    key_frames = np.asarray(key_frames, dtype=float)
    if not max_gap > 0 or key_frames.size < 2:
        return key_frames
    frames = np.arange(len(progress), dtype=float)
    times = np.interp(key_frames, frames, progress) * duration
    pieces = [key_frames[:1]]
    # the inverse of progress (on a flat, its last frame: beyond it progress rises)
    p = np.asarray(progress, dtype=float)
    level, back = np.unique(p[::-1], return_index=True)
    first = p.size - 1 - back
    for f0, f1, t0, t1 in zip(key_frames[:-1], key_frames[1:], times[:-1], times[1:]):
        k = int(np.ceil((t1 - t0) / max_gap - 1e-9))
        if k > 1:
            inner = np.interp(np.linspace(t0, t1, k + 1)[1:-1] / duration, level,
                              frames[first])
            inner = inner[(inner > f0) & (inner < f1)]
            pieces.append(np.unique(inner))
        pieces.append([f1])
    return np.concatenate(pieces)


def thin_in_time(times, keep, min_gap: float) -> np.ndarray:
    """Which key points to keep so that no two lie closer than ``min_gap`` in time.

    The ends and the points marked in ``keep`` (the corners) are kept first; then,
    in order, every other point at least ``min_gap`` from every point kept so far.
    Where the reference is much slower than the demonstrations' median timing,
    key frames evenly spaced on it crowd into a short time; their clusters, each
    matched somewhere in the same few frames of every demonstration, scatter
    around the corner they share and pull the spline off it.

    Parameters
    ----------
    times : ndarray (K,)
        Non-decreasing key times (s).
    keep : ndarray (K,) bool
    min_gap : float
        Seconds.

    Returns
    -------
    ndarray (K,) bool

    Examples
    --------
    >>> thin_in_time(np.array([0.0, 0.01, 0.02, 0.5, 0.51, 1.0]),
    ...              np.array([False, False, True, False, False, False]), 0.05).tolist()
    [True, False, True, True, False, True]
    """
    from bisect import bisect_left

    times = np.asarray(times, dtype=float)
    out = np.asarray(keep, dtype=bool).copy()
    out[0] = out[-1] = True
    kept = sorted(times[out].tolist())
    for i in np.flatnonzero(~out).tolist():
        t = float(times[i])
        j = bisect_left(kept, t)
        near = [abs(kept[k] - t) for k in (j - 1, j) if 0 <= k < len(kept)]
        if min(near) >= min_gap:
            out[i] = True
            kept.insert(j, t)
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
    progress : ndarray (L,)
        The normalised generalized time of every reference frame
        (:func:`median_progress` or :func:`average_progress`).
    corners : ndarray (K,) bool
        The clusters made from a group of turns (:func:`group_turns`).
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
    progress: np.ndarray
    corners: np.ndarray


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
    radius = 0.0
    if turn_angle > 0:
        X = [x[:, position_columns] for x in demonstrations]
        lo = np.min([x.min(axis=0) for x in X], axis=0)
        hi = np.max([x.max(axis=0) for x in X], axis=0)
        radius = turn_radius * float(np.linalg.norm(hi - lo))
        demo_turns = [turning_frames(x, radius=radius, min_angle=np.deg2rad(turn_angle))
                      for x in X]
    turns = np.concatenate([u[t] for u, t in zip(u_of_v, demo_turns)])
    X = [x[:, position_columns] for x in demonstrations]
    window = TURN_TOLERANCE / dt
    groups = group_turns(demo_turns, u_of_v, X, radius=2.0 * radius if turn_angle > 0
                         else 0.0, tolerance=window,
                         reference=reference_refined[:, position_columns])
    # a corner of the task is one most demonstrations turn at; the turn of one or a
    # few (a demonstrator's own sharper tip) would pull every member to its place
    groups = [g for g in groups if len(g["members"]) > CORNER_SHARE * len(demonstrations)]
    key_frames = select_key_frames(reference_key_times, [g["frame"] for g in groups], L,
                                   min_separation=min_separation, max_gap=key_gap / dt)
    duration = (L - 1) * dt
    key_frames = fill_time_gaps(key_frames, progress, duration, key_gap)
    frames, _ = cluster_members(demonstrations, v_of_u, key_frames)
    index = np.searchsorted(key_frames, [g["frame"] for g in groups])
    found = (index < key_frames.size) & (key_frames[np.minimum(index, key_frames.size - 1)]
                                         == [g["frame"] for g in groups])
    frames = snap_to_places(frames, index[found], [g for g, f in zip(groups, found) if f],
                            u_of_v, X, key_frames, window)
    corners = np.zeros(key_frames.size, dtype=bool)
    corners[index[found]] = True
    times = np.interp(key_frames, np.arange(L, dtype=float), progress) * duration
    keep = thin_in_time(times, corners, 0.5 * min_separation * dt)
    key_frames, frames, corners = key_frames[keep], frames[:, keep], corners[keep]
    points = np.stack([x[f] for x, f in zip(demonstrations, frames)])
    times = np.interp(key_frames, np.arange(L, dtype=float), progress) * duration
    return Correspondence(reference_refined, int(n_updates), stride, costs, paths, st,
                          key_frames, turns, frames, points,
                          np.broadcast_to(times, frames.shape).copy(), progress, corners)


def with_clusters(c: Correspondence, demonstrations, frames, key_frames, times,
                  drop) -> Correspondence:
    """``c`` with the clusters marked in ``drop`` replaced by new ones, in time order.

    Parameters
    ----------
    c : Correspondence
    demonstrations : list of ndarray (N_m, D)
    frames : ndarray (M, A) int
        The new clusters' members.
    key_frames, times : ndarray (A,)
        Their reference frames and times (s).
    drop : ndarray (K,) bool
        The clusters of ``c`` to leave out.

    Returns
    -------
    Correspondence
        Members and key frames made non-decreasing along K (a new cluster's member
        never runs back behind the one before it).
    """
    keep = ~np.asarray(drop, dtype=bool)
    all_times = np.concatenate([c.times[0][keep], times])
    order = np.argsort(all_times, kind="stable")
    members = np.concatenate([c.frames[:, keep], frames], axis=1)[:, order]
    members = np.maximum.accumulate(members, axis=1)
    points = np.stack([x[f] for x, f in zip(demonstrations, members)])
    all_times = all_times[order]
    ref = np.maximum.accumulate(np.concatenate([c.key_frames[keep], key_frames])[order])
    return replace(c, key_frames=ref,
                   frames=members, points=points,
                   times=np.broadcast_to(all_times, members.shape).copy(),
                   corners=np.concatenate([c.corners[keep],
                                           np.zeros(len(times), dtype=bool)])[order])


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
