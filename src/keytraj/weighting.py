"""Key-point weighting, eqs. (6) and (7) (Section IV-B).

After DTW alignment, the key points ``kappa_{j,m}`` with the same index j form
the cluster ``k_j`` (one member per demonstration m, unless that
demonstration's key point j is null).  Tight clusters mark the parts of the
task that matter for reproduction; scattered ones (approach, departure) get
small weights.  The pipeline is

1. :func:`cluster_rmse` -- the spread of every cluster, eq. (6);
2. :func:`epsilon_thresholds` -- the thresholds epsilon_min, epsilon_max;
3. :func:`weights_from_rmse` -- the piecewise-linear weights w_j, eq. (7).

The RMSE is in the units of ``key_points``; the caller chooses them (the
learner passes z-scored positions, so that millimetres and radians are
comparable).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validation import check_array, check_float

__all__ = ["cluster_rmse", "epsilon_thresholds", "weights_from_rmse", "Weights",
           "key_point_weights"]

#: 1 / Phi^{-1}(3/4): makes the median absolute deviation a consistent estimate
#: of the standard deviation for normal data.
MAD_TO_STD = 1.4826


def _cluster_rmse_kernel(key_points: np.ndarray, null_mask: np.ndarray) -> np.ndarray:
    """Kernel of eq. (6).  Prior validation is assumed.

    ``key_points`` (M, J, D) float, ``null_mask`` (M, J) bool; values at null
    positions are ignored (they may be 0 or NaN).  See
    :func:`_reference_cluster_rmse`.
    """
    member = ~null_mask
    count = member.sum(axis=0)                                  # (J,)
    kp = np.where(member[:, :, None], key_points, 0.0)
    safe = np.maximum(count, 1)[:, None]
    centroid = kp.sum(axis=0) / safe                            # (J, D)
    sq = np.where(member, ((kp - centroid[None]) ** 2).sum(axis=2), 0.0)
    rmse = np.sqrt(sq.sum(axis=0) / np.maximum(count, 1))
    rmse[count < 2] = np.nan
    return rmse


def _reference_cluster_rmse(key_points: np.ndarray, null_mask: np.ndarray) -> np.ndarray:
    """Loop version of :func:`_cluster_rmse_kernel`, the test oracle."""
    M, J, D = key_points.shape
    out = np.full(J, np.nan)
    for j in range(J):
        members = [key_points[m, j] for m in range(M) if not null_mask[m, j]]
        if len(members) < 2:
            continue
        c = sum(members) / len(members)
        out[j] = np.sqrt(sum(float(np.sum((k - c) ** 2)) for k in members) / len(members))
    return out


def cluster_rmse(key_points: ArrayLike, null_mask: ArrayLike) -> np.ndarray:
    r"""Spread of every key-point cluster, eq. (6), as a root-MEAN-square.

    .. math::

        RMSE(k_j) = \sqrt{ \frac{1}{|S_j|} \sum_{m \in S_j}
                    \lVert \kappa_{j,m} - \bar{\kappa}_j \rVert^2 },
        \qquad \bar{\kappa}_j = \frac{1}{|S_j|} \sum_{m \in S_j} \kappa_{j,m},

    where ``S_j`` are the demonstrations whose key point j is not null and the
    norm is Euclidean over the D dimensions.  Eq. (6) as printed has no
    ``1/|S_j|``: it is a root-sum-square, which grows with the number of
    members, so a cluster with null (missing) members would look tighter and
    get a larger weight only because it has fewer members.  Dividing by
    ``|S_j|`` makes the name "root-mean-square" literal and the clusters
    comparable.  Null key points are excluded, as the paper says ("the null
    key points were not used for weighting").

    Parameters
    ----------
    key_points : array-like, shape (M, J, D)
        ``kappa_{j,m}`` after DTW alignment.  Null entries may hold any value,
        NaN included.
    null_mask : array-like of bool, shape (M, J)
        True where demonstration m has no key point j.

    Returns
    -------
    ndarray, shape (J,)
        NaN for a cluster with fewer than 2 non-null members (its spread is
        unknown; :func:`weights_from_rmse` gives it weight 0, and the caller
        may override that).
    """
    kp = check_array(key_points, "key_points", ndim=3, allow_nan=True)
    mask = np.asarray(null_mask)
    if mask.dtype != bool:
        raise TypeError(f"null_mask should be a boolean array, got dtype {mask.dtype}.")
    if mask.shape != kp.shape[:2]:
        raise ValueError(f"null_mask should have shape (M, J) = {kp.shape[:2]} like "
                         f"key_points {kp.shape}, got shape {mask.shape}.")
    bad = np.isnan(kp).any(axis=2) & ~mask
    if bad.any():
        m, j = (int(v) for v in np.argwhere(bad)[0])
        raise ValueError(f"key_points should be finite where null_mask is False; "
                         f"key_points[{m}, {j}] has NaN ({int(bad.sum())} such entries).")
    return _cluster_rmse_kernel(kp, mask)


def epsilon_thresholds(rmse: ArrayLike, *, epsilon_low: float = 0.5,
                       epsilon_high: float = 2.0) -> tuple[float, float]:
    """The thresholds epsilon_min and epsilon_max of eq. (7).

    The paper adopts "values of 0.5 and 2 standard deviations of the RMSE"
    for epsilon_min and epsilon_max.  Read literally (``epsilon = 0.5 sigma``
    and ``2 sigma``, sigma the standard deviation of the clusters' RMSEs) the
    thresholds ignore the RMSEs' level: whenever the RMSEs are large compared
    with their spread (e.g. all around 10 +- 1), every cluster lies above
    ``2 sigma`` and every weight is 0.  We therefore measure in standard
    deviations *above the typical cluster*, and robustly, so that the few very
    scattered clusters (approach, departure) do not inflate the scale::

        epsilon_min = median(rmse) + epsilon_low  * s
        epsilon_max = median(rmse) + epsilon_high * s
        s = 1.4826 * median(|rmse - median(rmse)|)     (robust std, MAD)

    NaN entries are ignored.  If ``s == 0`` (more than half the clusters have
    the same RMSE) the plain standard deviation is used; if that is 0 too,
    ``epsilon_min = epsilon_max = median(rmse)`` and eq. (7) becomes a step.

    Parameters
    ----------
    rmse : array-like, shape (J,)
        From :func:`cluster_rmse`.
    epsilon_low, epsilon_high : float, default 0.5 and 2.0
        The multiples of ``s`` above the median; ``epsilon_low <= epsilon_high``.

    Returns
    -------
    epsilon_min, epsilon_max : float
    """
    rmse = check_array(rmse, "rmse", ndim=1, allow_nan=True)
    low = check_float(epsilon_low, "epsilon_low")
    high = check_float(epsilon_high, "epsilon_high")
    if low > high:
        raise ValueError(f"epsilon_low={low} should be <= epsilon_high={high}.")
    vals = rmse[~np.isnan(rmse)]
    if vals.size == 0:
        raise ValueError(f"rmse should have at least one finite value, got all "
                         f"{rmse.shape[0]} NaN (no cluster has 2 non-null members).")
    med = float(np.median(vals))
    s = MAD_TO_STD * float(np.median(np.abs(vals - med)))
    if s == 0.0:
        s = float(np.std(vals))
    if s == 0.0:
        return med, med
    return med + low * s, med + high * s


def weights_from_rmse(rmse: ArrayLike, epsilon_min: float, epsilon_max: float) -> np.ndarray:
    r"""The cluster weights w_j of eq. (7).

    .. math::

        w_j = \begin{cases}
            1 & RMSE(k_j) \le \varepsilon_{min} \\
            \frac{\varepsilon_{max} - RMSE(k_j)}{\varepsilon_{max} - \varepsilon_{min}}
              & \varepsilon_{min} < RMSE(k_j) < \varepsilon_{max} \\
            0 & RMSE(k_j) \ge \varepsilon_{max}
        \end{cases}

    Parameters
    ----------
    rmse : array-like, shape (J,)
        Non-negative; NaN (a cluster of fewer than 2 members) gives weight 0.
    epsilon_min, epsilon_max : float
        ``epsilon_min <= epsilon_max``.  When they are equal, eq. (7) is read as a
        step: 1 for ``rmse <= epsilon_min``, 0 above.

    Returns
    -------
    ndarray, shape (J,)
        Values in [0, 1].
    """
    rmse = check_array(rmse, "rmse", ndim=1, allow_nan=True, min_rows=0)
    eps_min = check_float(epsilon_min, "epsilon_min")
    eps_max = check_float(epsilon_max, "epsilon_max")
    if eps_min > eps_max:
        raise ValueError(f"epsilon_min={eps_min} should be <= epsilon_max={eps_max}.")
    neg = np.flatnonzero(rmse < 0)
    if neg.size:
        i = int(neg[0])
        raise ValueError(f"rmse should be >= 0, got rmse[{i}]={float(rmse[i])!r}.")
    w = np.zeros(rmse.shape[0])
    finite = ~np.isnan(rmse)
    r = rmse[finite]
    if eps_max > eps_min:
        wf = np.clip((eps_max - r) / (eps_max - eps_min), 0.0, 1.0)
    else:
        wf = np.zeros(r.shape[0])
    wf[r <= eps_min] = 1.0
    w[finite] = wf
    return w


@dataclass(frozen=True)
class Weights:
    """The weights of the key-point clusters (:func:`key_point_weights`).

    Attributes
    ----------
    rmse : ndarray (K,)
        eq. (6) of every cluster.
    epsilon_min, epsilon_max : float
        The thresholds of eq. (7) (:func:`epsilon_thresholds`).
    eq7 : ndarray (K,)
        eq. (7) as written.
    weights : ndarray (K,)
        The weights the spline uses: eq. (7) floored at ``min_weight``, the start and
        end clusters raised to ``endpoint_weight``.
    """

    rmse: np.ndarray
    epsilon_min: float
    epsilon_max: float
    eq7: np.ndarray
    weights: np.ndarray


def key_point_weights(key_points, null_mask, *, epsilon_low: float = 0.5,
                      epsilon_high: float = 2.0, min_weight: float = 0.1,
                      endpoint_weight: float = 1.0) -> Weights:
    """Eqs. (6)-(7) with the learner's floor and end weights.

    Eq. (7) gives exactly 0 to every cluster with RMSE >= epsilon_max; such a cluster
    would leave the spline unconstrained there, while the paper's intent is a loose
    fit of scattered parts ("weights close to zero"), so the weights are floored at
    ``min_weight``.  The start and end clusters are scattered too (approach and
    departure) yet fix where the trajectory starts and ends: they get at least
    ``endpoint_weight``.

    Parameters
    ----------
    key_points : array-like (M, K, D)
        The clusters, in normalised coordinates (z-scored positions).
    null_mask : array-like of bool (M, K)
    epsilon_low, epsilon_high : float
        :func:`epsilon_thresholds`.
    min_weight, endpoint_weight : float
        The floor and the end weights.

    Returns
    -------
    Weights
    """
    rmse = cluster_rmse(key_points, null_mask)
    eps_min, eps_max = epsilon_thresholds(rmse, epsilon_low=epsilon_low,
                                          epsilon_high=epsilon_high)
    eq7 = np.asarray(weights_from_rmse(rmse, eps_min, eps_max), dtype=float).copy()
    w = np.maximum(eq7, min_weight)
    w[0] = max(w[0], endpoint_weight)
    w[-1] = max(w[-1], endpoint_weight)
    return Weights(rmse, eps_min, eps_max, eq7, w)
