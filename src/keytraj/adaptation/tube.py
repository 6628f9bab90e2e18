"""The variability tube: a covariance along the generalized trajectory.

keytraj weights its key-point clusters by their spread (eqs. 6-7). The same
clusters give, at each cluster time t_j, the sample covariance of the M members
kappa_{j,m} (D x D, ``ddof=1``); between cluster times the covariance is
interpolated linearly in time, which keeps it symmetric positive semi-definite
(a convex combination of such matrices). This is the tube
``covariance_`` (n, D, D) and ``std_ = sqrt(diag)`` (n, D) of a fitted model, in
the world frame and in the columns' own units (angles: the unwrapped radians of
the roll, pitch, yaw columns). It plays the part of GMR's conditional
covariance and of ProMP's variance.
"""
from __future__ import annotations

import numpy as np

__all__ = ["cluster_times", "cluster_statistics", "interpolate_covariance", "world_tube"]


def cluster_times(aligned_key_times, valid) -> np.ndarray:
    """One time (s) per key-point cluster: the median of its valid members' times.

    Parameters
    ----------
    aligned_key_times : ndarray (M, K)
    valid : ndarray (M, K) bool

    Returns
    -------
    ndarray (K,)
        NaN for a cluster without a valid member.
    """
    t = np.where(valid, aligned_key_times, np.nan)
    out = np.full(t.shape[1], np.nan)
    ok = valid.any(axis=0)
    out[ok] = np.nanmedian(t[:, ok], axis=0)
    return out


def cluster_statistics(points, valid, *, ddof=1):
    """Mean and covariance of every cluster's valid members.

    Parameters
    ----------
    points : ndarray (..., M, K, d)
        Members (NaN allowed where not ``valid``).
    valid : ndarray (M, K) bool
    ddof : int
        1: the sample covariance; 0: the maximum-likelihood one.

    Returns
    -------
    mean : ndarray (..., K, d)
    cov : ndarray (..., K, d, d)
        Zero for clusters with at most ``ddof`` valid members.
    count : ndarray (K,) int
    """
    w = valid.astype(float)
    count = w.sum(axis=0)
    X = np.where(valid[..., None], points, 0.0)
    mean = np.einsum("mk,...mkd->...kd", w, X) / np.maximum(count, 1.0)[:, None]
    R = np.where(valid[..., None], points - mean[..., None, :, :], 0.0)
    cov = np.einsum("...mki,...mkj->...kij", R, R) / np.maximum(count - ddof, 1.0)[:, None, None]
    cov[..., count <= ddof, :, :] = 0.0
    return mean, cov, count.astype(int)


def interpolate_covariance(times, cov, t) -> np.ndarray:
    """Covariances (n, D, D) at ``t`` (n,), linear in time between ``times`` (K,).

    ``times`` must be non-decreasing; outside their range the end values are held.
    """
    times = np.asarray(times, dtype=float)
    K = times.size
    if K == 1:
        return np.broadcast_to(cov[0], (t.size,) + cov.shape[1:]).copy()
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, K - 2)
    h = times[i + 1] - times[i]
    a = np.where(h > 0, (t - times[i]) / np.where(h > 0, h, 1.0), 0.0)
    a = np.clip(a, 0.0, 1.0)[:, None, None]
    return (1.0 - a) * cov[i] + a * cov[i + 1]


def world_tube(key_points, valid, aligned_key_times, time):
    """The tube of a fitted model in the world: ``(covariance (n, D, D), std (n, D))``.

    Parameters
    ----------
    key_points : ndarray (M, K, D)
        ``key_points_`` of the model.
    valid : ndarray (M, K) bool
        ``~null_mask_``.
    aligned_key_times : ndarray (M, K)
    time : ndarray (n,)
        ``time_``.
    """
    times = cluster_times(aligned_key_times, valid)
    _, cov, count = cluster_statistics(key_points, valid, ddof=1)
    keep = (count >= 2) & np.isfinite(times)
    order = np.argsort(times[keep], kind="stable")
    C = interpolate_covariance(times[keep][order], cov[keep][order], np.asarray(time, float))
    std = np.sqrt(np.maximum(np.einsum("nii->ni", C), 0.0))
    return C, std
