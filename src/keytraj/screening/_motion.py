"""Speed, acceleration and jerk of the demonstrations, as the learner sees them (Fig. 5).

Every demonstration is preprocessed exactly as
:class:`keytraj.learner.TrajectoryLearner` does it (resampling to a uniform rate,
dropout filling, angle unwrapping, Gaussian smoothing), so that the screening sees
the data the learner will learn from.  Derivatives are central finite differences
at the uniform rate, ``np.gradient(x, dt, axis=0)`` applied once for the velocity,
twice for the acceleration and three times for the jerk (one-sided differences at
the two ends).  The *magnitude* is the Euclidean norm over a block of columns:
positions (``x, y, z``, or every non-angle column when there is no ``x, y, z``) and
orientations (``roll, pitch, yaw``) are separate blocks, since their units differ.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import check_float, check_int

#: The three quantities of Figs. 5 and 10, in order (derivative orders 1, 2, 3).
QUANTITIES = ("speed", "acceleration", "jerk")

_POSITION_NAMES = ("x", "y", "z")


@dataclass
class MotionSamples:
    """The speed, acceleration and jerk magnitudes of one demonstration.

    Attributes
    ----------
    label : str
        The source path as given, or ``"demo <m>"`` (1-based) for plain arrays.
    position : dict of str -> ndarray (N,)
        ``{"speed", "acceleration", "jerk"}`` magnitudes of the position block
        (units/s, units/s^2, units/s^3).
    orientation : dict of str -> ndarray (N,) or None
        The same for the roll/pitch/yaw block (rad/s, ...); None without angles.
    position_columns, orientation_columns : tuple of str
        The columns of each block.
    dt : float
        The uniform sampling period (s) the derivatives were taken at.
    """

    label: str
    position: dict
    orientation: dict | None
    position_columns: tuple
    orientation_columns: tuple
    dt: float


def _split_columns(columns: Sequence[str]):
    """Return (position indices, orientation indices) of ``columns``."""
    from ..preprocessing import ANGLE_COLUMNS

    names = [c.lower() for c in columns]
    angles = [i for i, c in enumerate(names) if c in ANGLE_COLUMNS]
    xyz = [i for i, c in enumerate(names) if c in _POSITION_NAMES]
    position = xyz if xyz else [i for i in range(len(names)) if i not in angles]
    return np.array(position, dtype=int), np.array(angles, dtype=int)


def derivative_magnitudes(X, dt: float) -> dict:
    """Speed, acceleration and jerk magnitudes of a uniformly sampled block.

    Parameters
    ----------
    X : array-like, shape (N, d)
        Samples at the uniform period ``dt``; N >= 2.
    dt : float
        Sampling period (s), > 0.

    Returns
    -------
    dict of str -> ndarray (N,)
        ``||d^k X / dt^k||`` for k = 1, 2, 3 under the keys of :data:`QUANTITIES`,
        with the derivatives from repeated :func:`numpy.gradient` (central
        differences inside, one-sided at the ends).

    Examples
    --------
    >>> out = derivative_magnitudes(np.arange(5.0)[:, None] ** 2, 1.0)
    >>> float(out["acceleration"][2])  # d2/dt2 of t**2 at an interior sample
    2.0
    """
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2 or X.shape[0] < 2:
        raise ValueError(f"X should be a 2-D array with at least 2 rows, got shape {X.shape}.")
    dt = check_float(dt, "dt", min_value=0.0, min_inclusive=False)
    out = {}
    d = X
    for name in QUANTITIES:
        d = np.gradient(d, dt, axis=0)
        out[name] = np.sqrt(np.sum(d * d, axis=1))
    return out


def _preprocess(raw, rate, learning_rate, smoothing_window):
    """The learner's step 1: uniform, filled, unwrapped, smoothed; returns (demos, rate).

    The uniform rate is the learner's: ``learning_rate``; if None, ``rate``; if None
    too, the recordings' own rate (:func:`keytraj.preprocessing.recording_rate`).
    """
    from ..preprocessing import preprocess_demonstrations, recording_rate

    if rate is not None:
        rate = check_float(rate, "rate", min_value=0.0, min_inclusive=False)
    if learning_rate is not None:
        rate = check_float(learning_rate, "learning_rate", min_value=0.0, min_inclusive=False)
    elif rate is None:
        rate = recording_rate(raw)[0]
    demos, rate = preprocess_demonstrations(raw, rate=rate, smoothing_window=smoothing_window)
    return demos, rate


def _common_unit(demonstrations):
    """The length unit ("mm", "m") every demonstration states, else None."""
    try:
        units = {getattr(d, "units", None) for d in demonstrations}
    except TypeError:                   # not iterable: the validation will say so
        return None
    return units.pop() if len(units) == 1 else None


def _as_raw(demos, times, columns, rate):
    from ..preprocessing import as_demonstration_arrays

    return as_demonstration_arrays(demos, times=times, columns=columns,
                                   rate=100.0 if rate is None else rate)


def motion_statistics(demonstrations, *, times=None, columns=None, rate=None,
                      learning_rate: float | None = 100.0,
                      smoothing_window: int = 10) -> list[MotionSamples]:
    """Speed, acceleration and jerk magnitudes of every demonstration (Fig. 5).

    The demonstrations are resampled as :class:`keytraj.learner.TrajectoryLearner`
    resamples them for learning, so the magnitudes are those of the samples the
    learner learns from (finite differences of irregular raw samples would give
    other, larger accelerations and jerks).

    Parameters
    ----------
    demonstrations : list
        :class:`keytraj.io.Demonstration` objects or (N_m, D) arrays (at least 2),
        as accepted by :class:`keytraj.learner.TrajectoryLearner`.
    times : list of array-like, optional
        Time stamps (s) of plain arrays; default ``k / rate``.
    columns : sequence of str, optional
        Column names of plain arrays; default ``x0, x1, ...`` (all positions).
    rate : float, optional
        The rate (Hz) of plain arrays without ``times`` (default 100), as the
        learner's ``rate``.
    learning_rate : float or None, default 100
        The uniform rate (Hz) to resample to: the learner's ``learning_rate``.
        ``None``: ``rate``, or the recordings' own rate
        (:func:`keytraj.preprocessing.recording_rate`) when ``rate`` is None too, as the
        learner does with ``learning_rate=None``.
    smoothing_window : int, default 10
        Gaussian smoothing window (samples at ``learning_rate``), as the learner's;
        0 or 1 disables it.

    Returns
    -------
    list of MotionSamples
        One per demonstration, in order.
    """
    smoothing_window = check_int(smoothing_window, "smoothing_window", min_value=0)
    raw = _as_raw(demonstrations, times, columns, rate)
    data, used = _preprocess(raw, rate, learning_rate, smoothing_window)
    return _samples(raw, data, 1.0 / used)


def _samples(raw, data, dt) -> list[MotionSamples]:
    """MotionSamples of preprocessed ``data`` (list of (N_m, D)) at period ``dt``."""
    cols = raw[0].columns
    pos, ang = _split_columns(cols)
    out = []
    for m, (r, x) in enumerate(zip(raw, data)):
        if x.shape[0] < 2:
            raise ValueError(f"demonstrations[{m}] should have at least 2 samples after "
                             f"resampling, got {x.shape[0]}.")
        label = str(r.source) if r.source is not None else f"demo {m + 1}"
        out.append(MotionSamples(
            label=label,
            position=derivative_magnitudes(x[:, pos], dt) if pos.size else {},
            orientation=derivative_magnitudes(x[:, ang], dt) if ang.size else None,
            position_columns=tuple(cols[i] for i in pos),
            orientation_columns=tuple(cols[i] for i in ang),
            dt=dt,
        ))
    return out


def _summary(values: np.ndarray) -> dict:
    p1, q1, med, q3, p95, p99 = np.percentile(values, [1, 25, 50, 75, 95, 99])
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "p95": float(p95),
            "max": float(values.max()), "n": int(values.size), "p1": float(p1),
            "p99": float(p99)}
