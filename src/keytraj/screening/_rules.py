"""The outlier rules: which values lie far above the others, on a log scale.

* :func:`robust_outliers`: the paper's screening rule (Section V-A), the modified
  z-score of the logs (Iglewicz and Hoaglin) with a minimum ratio to the median;
* :func:`upper_outliers`: the rule of the consistency checks, against the lower
  median and the one-sided spread of the lower half, so that up to half of the
  units can be bad without masking themselves;
* :func:`tempo_corrected`: values divided by what the demonstrations' speeds
  predict, so that a faster demonstrator is not judged as a jerkier one.

Logs make the scale multiplicative (twice as rough is as far above as half as rough
is below); the median and MAD of 3 or 4 units with one far value are set by the
other ones, so the outlier cannot mask itself.  Only the upper side is flagged.
"""
from __future__ import annotations

import numpy as np

from .._validation import check_float

#: The consistency constant of the modified z-score (Iglewicz and Hoaglin, 1993):
#: 0.6745 = Phi^-1(0.75), which makes MAD/0.6745 estimate sigma for normal data.
_MAD_CONSTANT = 0.6745

def _positive_values(values) -> np.ndarray:
    """``values`` as a float array, checked: 1-D, not empty, finite and > 0."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0:
        raise ValueError(f"values should be a non-empty 1-D array, got shape {v.shape}.")
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"values should be finite and > 0, got {v.tolist()}.")
    return v


def robust_outliers(values, *, threshold: float = 3.5, min_ratio: float = 1.5):
    r"""Flag values far above the others on a log scale (the screening rule).

    With ``l = log(values)``, ``med = median(l)`` and ``MAD = median(|l - med|)``,
    the modified z-score (Iglewicz and Hoaglin) is

    .. math:: z = 0.6745 \, (l - med) / MAD,

    and a value is an outlier when ``z > threshold`` **and**
    ``values / exp(med) > min_ratio``.  Only the upper side is flagged: a
    demonstrator who is jerkier than the others is inconsistent (and may exceed
    the robot's limits, Section V-A); a smoother one is not.  The ratio guard
    keeps a tiny MAD (two or three almost identical subjects) from flagging a
    subject that is only a few per cent above the others; with MAD = 0 the
    z-score is infinite for any value above the median and the ratio alone
    decides.

    Parameters
    ----------
    values : array-like, shape (K,)
        Positive statistics, one per demonstration or group; K >= 3 to flag
        anything (with 2 values both z-scores are +-0.6745).
    threshold : float, default 3.5
        The modified z-score above which a value is an outlier.
    min_ratio : float, default 1.5
        How many times the median a value must also be.

    Returns
    -------
    flags : ndarray (K,) bool
    z : ndarray (K,)
    ratio : ndarray (K,)
        ``values / exp(median(log values))``.
    """
    v = _positive_values(values)
    threshold = check_float(threshold, "threshold", min_value=0.0)
    min_ratio = check_float(min_ratio, "min_ratio", min_value=1.0)
    lv = np.log(v)
    med = float(np.median(lv))
    dev = lv - med
    mad = float(np.median(np.abs(dev)))
    if mad > 0:
        z = _MAD_CONSTANT * dev / mad
    else:
        z = np.where(dev > 0, np.inf, np.where(dev < 0, -np.inf, 0.0))
    ratio = np.exp(dev)
    flags = (z > threshold) & (ratio > min_ratio)
    return flags, z, ratio



def upper_outliers(values, *, min_ratio: float, threshold: float = 3.5, floor=None):
    r"""The consistency rule: flag values far above the consistent majority.

    With ``l = log(values)`` sorted, ``h = ceil(K / 2)`` and the reference
    ``ref = l_(h)`` (the lower median), the spread is the one-sided MAD of the
    lower half, ``s = median(ref - l_(1..h)) / 0.6745`` (for normal data it
    estimates sigma, as the ordinary MAD does), and

    .. math:: z = (l - ref) / s, \qquad ratio = \exp(l - ref).

    A value is flagged when ``z > threshold`` and ``ratio > min_ratio`` and
    ``value > floor``.  Only the upper half sets the reference and the spread, so
    up to half of the units can be bad (e.g. 6 of the 12 peg recordings) without
    masking themselves, and only large values are bad by construction of the
    statistics.  ``s = 0`` makes ``z`` infinite above the reference, and the
    ratio and the floor then decide.

    Parameters
    ----------
    values : array-like (K,)
        Finite, > 0.
    min_ratio : float
        >= 1.
    threshold : float, default 3.5
    floor : float, optional
        Absolute lower limit of a flagged value.

    Returns
    -------
    flags : ndarray (K,) bool
    z : ndarray (K,)
    ratio : ndarray (K,)
        ``values / exp(ref)``: "how many times the median unit".

    Examples
    --------
    >>> flags, z, ratio = upper_outliers([1.0, 1.1, 0.9, 1.05, 5.0], min_ratio=2.0)
    >>> flags.tolist(), round(float(ratio[-1]), 2)
    ([False, False, False, False, True], 4.76)
    """
    v = _positive_values(values)
    min_ratio = check_float(min_ratio, "min_ratio", min_value=1.0)
    threshold = check_float(threshold, "threshold", min_value=0.0)
    lv = np.log(v)
    srt = np.sort(lv)
    h = (lv.size + 1) // 2
    ref = float(srt[h - 1])
    s = float(np.median(ref - srt[:h])) / _MAD_CONSTANT
    dev = lv - ref
    if s > 0:
        z = dev / s
    else:
        z = np.where(dev > 0, np.inf, np.where(dev < 0, -np.inf, 0.0))
    ratio = np.exp(dev)
    flags = (z > threshold) & (ratio > min_ratio)
    if floor is not None:
        flags &= v > floor
    if lv.size < 3:
        flags[:] = False
    return flags, z, ratio



def tempo_corrected(values, speeds) -> np.ndarray:
    """``values`` divided by what the demonstrations' speeds predict (log-log Theil-Sen).

    A faster demonstration of the same motion has a heavier jerk tail (the
    motion's jerk grows as speed cubed, the tremor's does not), so the jerk tail
    is compared with what the other demonstrations show *at the same speed*:
    ``log v`` is regressed on ``log speed`` with :func:`scipy.stats.siegelslopes`
    (Siegel's repeated medians: robust to up to half of the points being bad)
    and the residual factor is returned.  With fewer
    than 4 values, or equal speeds, ``values / median(values)``.

    Parameters
    ----------
    values, speeds : array-like (M,)
        Positive.

    Returns
    -------
    ndarray (M,)
        ``exp(log v - (a + b log speed))``.
    """
    from scipy.stats import siegelslopes

    lv = np.log(np.asarray(values, dtype=float))
    ls = np.log(np.asarray(speeds, dtype=float))
    if lv.size < 4 or np.ptp(ls) == 0:
        return np.exp(lv - np.median(lv))
    slope, intercept = siegelslopes(lv, ls)[:2]
    return np.exp(lv - (intercept + slope * ls))
