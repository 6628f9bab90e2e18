"""Key points: pruning X_delta's candidates, Viterbi key points, the eq. (5) re-timing.

The boxes of Fig. 1 between the HMM and the alignment:

1. :func:`prune_key_points` and :func:`bounded_key_points`: the candidate key points
   of X_delta (LBG label transitions) pruned at a minimum separation (Section V-A),
   which fixes N_s;
2. :func:`key_point_frames`: key point j of a demonstration is the first frame of
   Viterbi state j, null (-1) when the state is skipped (Section III-B);
3. :func:`retimed_key_times`: the key-point times of the generalized trajectory
   from the mean state durations tau_bar_i, eq. (5).
4. :func:`retime_reference`: X_y re-timed by eq. (5) into X_y,warped, the reference
   of the DTW alignment.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["prune_key_points", "bounded_key_points", "key_point_frames", "retimed_key_times",
           "distortions", "segment_counts", "viterbi_key_points", "RetimedReference",
           "retime_reference"]


def prune_key_points(key_points, min_separation, n_frames):
    """Drop key points closer than ``min_separation`` frames to the previous kept one.

    Key points closer than ``min_separation`` to the start or the end of the
    demonstration are dropped too: they would make a state of fewer frames than the
    separation asks for (Section V-A: "key points which were closer than 20 time
    frames were eliminated").

    Parameters
    ----------
    key_points : ndarray (K,) int
        Increasing frame indices.
    min_separation : int
    n_frames : int

    Returns
    -------
    ndarray (K',) int
    """
    kept = []
    last = 0
    for k in np.asarray(key_points, dtype=np.int64):
        if k - last >= min_separation and n_frames - k >= min_separation and k > 0:
            kept.append(int(k))
            last = int(k)
    return np.asarray(kept, dtype=np.int64)


def bounded_key_points(key_points, min_separation, n_frames, max_states):
    """:func:`prune_key_points` with N_s = K' + 1 at most ``max_states``.

    The separation is raised from ``min_separation`` to the smallest value (found by
    bisection) at which at most ``max_states - 1`` key points remain.

    Parameters
    ----------
    key_points : ndarray (K,) int
        Increasing candidate frame indices.
    min_separation : int
    n_frames : int
    max_states : int or None
        ``None``: no bound (plain :func:`prune_key_points`).

    Returns
    -------
    kept : ndarray (K',) int
    separation : int
        The separation used (``min_separation`` unless the bound was active).
    """
    sep = int(min_separation)
    kept = prune_key_points(key_points, sep, n_frames)
    if max_states is None or kept.size <= max_states - 1:
        return kept, sep
    lo, hi = sep, max(sep + 1, int(n_frames))      # prune(hi) keeps nothing
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if prune_key_points(key_points, mid, n_frames).size <= max_states - 1:
            hi = mid
        else:
            lo = mid
    return prune_key_points(key_points, hi, n_frames), hi


def key_point_frames(path, n_states):
    """Key points of one Viterbi path, with null key points (Section III-B).

    Key point 0 is the first frame, key point j (1 <= j < N_s) the first frame of
    state j, key point N_s the last frame. A state the path never enters gives a
    null key point, marked -1, so every demonstration has N_s + 1 indexed key points.

    Parameters
    ----------
    path : ndarray (N,) int
        Viterbi states, non-decreasing for a left-right model.
    n_states : int

    Returns
    -------
    ndarray (N_s + 1,) int
    """
    path = np.asarray(path)
    frames = np.full(n_states + 1, -1, dtype=np.int64)
    frames[0] = 0
    frames[n_states] = path.size - 1
    change = np.flatnonzero(np.diff(path) != 0) + 1
    for n in change:
        s = int(path[n])
        if 0 < s < n_states and frames[s] < 0:
            frames[s] = n
    return frames


def retimed_key_times(mean_durations):
    """Eq. (5): key-point times (0-based frames) from the mean state durations.

    t_kappa_1 = 0 and t_kappa_j = sum_{i<j} tau_bar_i (the paper's 1-based
    ``1 + sum`` shifted to 0-based frames); the generalized length is
    L = round(sum_i tau_bar_i) frames (at least 2), and the last key point is its
    last frame, L - 1.

    Parameters
    ----------
    mean_durations : ndarray (N_s,)
        tau_bar_i, mean frames spent in state i.

    Returns
    -------
    key_times : ndarray (N_s + 1,)
        Non-decreasing key-point frames in [0, L - 1]: a cumulative sum that passes
        L - 1 (the rounding of L, or short final states) is clipped to L - 1.
    L : int
        The generalized length in frames.
    """
    mean_durations = np.asarray(mean_durations, dtype=float)
    cum = np.concatenate([[0.0], np.cumsum(mean_durations)])
    L = max(int(round(cum[-1])), 2)
    # the end key point is the last frame of X_gen; clipping keeps the times
    # non-decreasing when the last states are short on average (most paths end
    # before reaching them)
    key_times = np.minimum(cum, L - 1)
    key_times[-1] = L - 1
    return key_times, L


def distortions(features, centroids, labels) -> np.ndarray:
    """Eq. (1): the time-normalised distortion of every demonstration, (M,).

    ``D_m = (1 / N_m) sum_n || alpha_{n,m} - mu_{l_{n,m}} ||^2``, with ``features[m]``
    (N_m, F), ``centroids`` (k, F) and ``labels[m]`` (N_m,) the LBG labels.  X_delta is
    the demonstration of least distortion.
    """
    return np.array([float(np.mean(np.sum((a - centroids[lab]) ** 2, axis=1)))
                     for a, lab in zip(features, labels)])


def segment_counts(observations, key_points, n_symbols: int):
    """Section III-A: the state durations and symbol counts of X_delta's segments.

    Parameters
    ----------
    observations : ndarray (N,) int
        X_delta's symbols.
    key_points : ndarray (N_s - 1,) int
        Its pruned key points, which cut it into N_s segments (states).
    n_symbols : int
        Q.

    Returns
    -------
    durations : ndarray (N_s,) int
        Frames in each segment.
    counts : ndarray (N_s, Q)
        How often each symbol occurs in each segment.
    """
    n = observations.shape[0]
    bounds = np.concatenate([[0], key_points, [n]])
    counts = np.zeros((bounds.size - 1, n_symbols))
    for i in range(bounds.size - 1):
        counts[i] = np.bincount(observations[bounds[i]:bounds[i + 1]], minlength=n_symbols)
    return np.diff(bounds), counts


def viterbi_key_points(state_paths, n_states: int, demonstrations):
    """Section III-B: the key points of every demonstration from its Viterbi path.

    Parameters
    ----------
    state_paths : list of ndarray (N_m,) int
    n_states : int
        N_s.
    demonstrations : list of ndarray (N_m, D)

    Returns
    -------
    frames : ndarray (M, N_s + 1) int
        :func:`key_point_frames` of every path (-1: null key point).
    durations : ndarray (M, N_s) int
        tau_{i,m}, frames spent in each state (0 where skipped).
    points : ndarray (M, N_s + 1, D)
        The pose at each key point (NaN for null key points).
    """
    M, D = len(state_paths), demonstrations[0].shape[1]
    frames = np.full((M, n_states + 1), -1, dtype=np.int64)
    durations = np.zeros((M, n_states), dtype=np.int64)
    points = np.full((M, n_states + 1, D), np.nan)
    for m, path in enumerate(state_paths):
        frames[m] = key_point_frames(path, n_states)
        durations[m] = np.bincount(path, minlength=n_states)[:n_states]
        ok = frames[m] >= 0
        points[m, ok] = demonstrations[m][frames[m, ok]]
    return frames, durations, points


@dataclass(frozen=True)
class RetimedReference:
    """X_y re-timed by the mean state durations, eq. (5) (Section IV-A).

    Attributes
    ----------
    mean_durations : ndarray (N_s,)
        tau_bar_i over all demonstrations, a skipped state counting 0 frames.
    key_times : ndarray (N_s + 1,)
        The re-timed key-point frames (:func:`retimed_key_times`).
    length : int
        L, the generalized length in frames.
    time_warped : ndarray (N_y,)
        t_y,warped: the warped frame index of every frame of X_y.
    warped : ndarray (L, D)
        X_y,warped sampled at frames 0..L-1.
    """

    mean_durations: np.ndarray
    key_times: np.ndarray
    length: int
    time_warped: np.ndarray
    warped: np.ndarray


def retime_reference(state_durations, reference_frames, x_y) -> RetimedReference:
    """Eq. (5): re-time X_y by the mean state durations into X_y,warped.

    tau_bar_i is averaged over ALL demonstrations, a skipped state counting 0 frames, so
    that sum_i tau_bar_i is exactly the mean demonstration length (the paper: 5522
    against 5519); averaging only over the demonstrations that visit a state would
    inflate the length by the skipped states' durations.  X_y's own key frames are
    mapped to the re-timed key times and the frames between them linearly.

    Parameters
    ----------
    state_durations : ndarray (M, N_s) int
    reference_frames : ndarray (N_s + 1,) int
        X_y's key-point frames (-1 for a null key point, which is skipped).
    x_y : ndarray (N_y, D)
        The reference demonstration X_y.
    """
    mean_durations = np.asarray(state_durations).mean(axis=0)
    key_times, L = retimed_key_times(mean_durations)
    ok = reference_frames >= 0
    # np.interp needs increasing anchors; Viterbi key frames are strictly increasing
    time_warped = np.interp(np.arange(x_y.shape[0]), reference_frames[ok], key_times[ok])
    u = np.arange(L, dtype=float)
    warped = np.empty((L, x_y.shape[1]))
    for d in range(x_y.shape[1]):
        warped[:, d] = np.interp(u, time_warped, x_y[:, d])
    return RetimedReference(mean_durations, key_times, L, time_warped, warped)
