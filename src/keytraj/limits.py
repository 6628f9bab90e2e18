"""Robot limits: checking a trajectory against speed/acceleration bounds, and retiming it.

Section V-A remarks that the speeds and accelerations of the demonstrations
"can also be exploited as criteria regarding the motor capabilities of the
robot learner": if the demonstrated accelerations exceed what the robot's
motors provide, "the executed task will differ from the demonstrated task".
:func:`check_limits` finds where a trajectory (typically ``X_gen``) exceeds a
Cartesian speed or acceleration bound, and :func:`retime` slows it down along the
same path until it does not.

Conventions
-----------
* Only the position columns are checked: ``x, y, z`` when present, otherwise
  every column that is not ``roll``, ``pitch`` or ``yaw``.  With
  ``columns=None`` every column is a position.
* Speed and acceleration are the Euclidean norms of the first and second
  derivatives, by central finite differences in time,
  ``v = np.gradient(X, t, axis=0)``, ``a = np.gradient(v, t, axis=0)``
  (one-sided at the ends), the same differences as
  :func:`keytraj.screening.derivative_magnitudes`.
* Units are the trajectory's: with positions in mm, ``max_speed`` is in mm/s
  and ``max_acc`` in mm/s^2.
* Messages give values to 3 significant digits in those units (never fewer digits
  than the integer part: ``812 mm/s``, ``0.163 m/s``), and a peak with as many more
  digits (up to 10) as it takes to tell it from its limit (:func:`format_value`).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ._validation import check_array, check_float, check_int

#: Relative slack under which a value counts as equal to its limit (float round-off).
_RTOL = 1e-9

__all__ = [
    "Violation",
    "format_value",
    "warn_violations",
    "speed_and_acceleration",
    "check_limits",
    "format_violations",
    "required_time_scale",
    "retime",
    "scale_time",
    "LimitResult",
    "apply_limits",
]


@dataclass(frozen=True)
class Violation:
    """One interval where a quantity exceeds its limit.

    Attributes
    ----------
    quantity : {"speed", "acceleration"}
    start, end : float
        Time (s) of the first and the last sample above the limit.
    peak : float
        The largest value in the interval.
    peak_time : float
        When the peak occurs (s).
    limit : float
    unit : str
        The position unit, e.g. ``"mm"`` (the quantity's unit is unit/s or unit/s^2).
    """

    quantity: str
    start: float
    end: float
    peak: float
    peak_time: float
    limit: float
    unit: str = "mm"

    def __str__(self) -> str:
        """One line: ``speed 812 mm/s > 500 mm/s from 3.20 s to 3.45 s``."""
        u = f"{self.unit}/s" if self.quantity == "speed" else f"{self.unit}/s^2"
        for digits in range(3, 11):    # enough digits to tell the peak from the limit
            peak, limit = format_value(self.peak, digits), format_value(self.limit, digits)
            if peak != limit:
                break
        return (f"{self.quantity} {peak} {u} > {limit} {u} "
                f"from {self.start:.2f} s to {self.end:.2f} s")


def format_value(value: float, digits: int = 3) -> str:
    """Return ``value`` with ``digits`` significant digits, and never fewer than its integer part.

    Fixed notation without trailing zeros for magnitudes from 1e-4 on; below that,
    scientific notation.

    Examples
    --------
    >>> [format_value(v) for v in (812.4, 2500.4, 0.1634, 0.1, 0.5, 12.0, 0.0)]
    ['812', '2500', '0.163', '0.1', '0.5', '12', '0']
    >>> format_value(0.10004, 5), format_value(3.2e-6)
    ('0.10004', '3.2e-06')
    """
    value = float(value)
    if value == 0.0 or not math.isfinite(value):
        return f"{value:g}"
    exponent = math.floor(math.log10(abs(value)))
    if exponent >= digits - 1:
        return f"{value:.0f}"
    if exponent < -4:
        return _strip(f"{value:.{digits - 1}e}")
    return _strip(f"{value:.{digits - 1 - exponent}f}")


def _strip(text: str) -> str:
    """Drop the trailing zeros of a mantissa (``0.100`` -> ``0.1``, ``3.20e-06`` -> ``3.2e-06``)."""
    mantissa, e, exp = text.partition("e")
    if "." in mantissa:
        mantissa = mantissa.rstrip("0").rstrip(".")
    return mantissa + e + exp


def warn_violations(violations) -> None:
    """Issue one :class:`~keytraj._validation.KeytrajWarning` per violation.

    The CLI prints each as ``keytraj: warning: limit exceeded: speed 0.163 m/s > 0.1
    m/s from 1.63 s to 5.10 s``; the report records it with the run's other warnings.
    """
    from ._validation import KeytrajWarning

    for v in violations:
        warnings.warn(f"limit exceeded: {v}", KeytrajWarning, stacklevel=2)


def _position_indices(columns: Sequence[str] | None, n_dims: int) -> np.ndarray:
    if columns is None:
        return np.arange(n_dims)
    from .preprocessing import ANGLE_COLUMNS

    columns = tuple(columns)
    if len(columns) != n_dims:
        raise ValueError(f"columns should name the {n_dims} columns of trajectory, got "
                         f"{len(columns)}: {list(columns)}.")
    names = [c.lower() for c in columns]
    xyz = [i for i, c in enumerate(names) if c in ("x", "y", "z")]
    if xyz:
        return np.array(xyz, dtype=int)
    pos = [i for i, c in enumerate(names) if c not in ANGLE_COLUMNS]
    if not pos:
        raise ValueError(f"columns should contain position columns (x, y, z or any non-angle "
                         f"column), got only angles: {list(columns)}.")
    return np.array(pos, dtype=int)


def _check_time_traj(time, trajectory):
    t = check_array(time, "time", ndim=1, min_rows=3)
    X = np.asarray(trajectory, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    X = check_array(X, "trajectory", ndim=2, min_rows=3)
    if X.shape[0] != t.shape[0]:
        raise ValueError(f"trajectory should have one row per time stamp ({t.shape[0]}), got "
                         f"shape {X.shape}.")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ValueError(f"time should be strictly increasing, got time[{k}]={t[k]} and "
                         f"time[{k + 1}]={t[k + 1]}.")
    return t, X


def _limit(value, name):
    if value is None:
        return None
    return check_float(value, name, min_value=0.0, min_inclusive=False)


def speed_and_acceleration(time, X) -> tuple[np.ndarray, np.ndarray]:
    """Speed ``||dX/dt||`` and acceleration ``||d2X/dt2||`` by finite differences.

    Parameters
    ----------
    time : ndarray (N,)
        Strictly increasing (s); need not be uniform.
    X : ndarray (N, d)
        Positions.

    Returns
    -------
    speed, acceleration : ndarray (N,)

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> v, a = speed_and_acceleration(t, np.c_[3 * t, 4 * t])
    >>> round(float(v[5]), 9), round(abs(float(a[5])), 9)
    (5.0, 0.0)
    """
    t, X = _check_time_traj(time, X)
    v = np.gradient(X, t, axis=0)
    a = np.gradient(v, t, axis=0)
    return np.sqrt(np.sum(v * v, axis=1)), np.sqrt(np.sum(a * a, axis=1))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of the runs of True in ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def check_limits(time, trajectory, columns=None, *, max_speed=None, max_acc=None,
                 unit: str = "mm") -> list[Violation]:
    """Intervals where the trajectory's speed or acceleration exceeds a limit.

    Parameters
    ----------
    time : array-like (N,)
        Strictly increasing time stamps (s), N >= 3.
    trajectory : array-like (N, D)
        E.g. ``model.trajectory_``.
    columns : sequence of str, optional
        The D column names; selects the position columns (see the module notes).
        None: every column is a position.
    max_speed : float, optional
        Speed limit (unit/s), > 0; None: not checked.
    max_acc : float, optional
        Acceleration limit (unit/s^2), > 0; None: not checked.
    unit : str, default "mm"
        The position unit, used only in the messages.

    Returns
    -------
    list of Violation
        Speed intervals first, then acceleration intervals, each in time order.
        Empty when the trajectory is within the limits (a value equal to the
        limit, up to a relative 1e-9 for round-off, is within it).
    """
    t, X = _check_time_traj(time, trajectory)
    max_speed, max_acc = _limit(max_speed, "max_speed"), _limit(max_acc, "max_acc")
    pos = _position_indices(columns, X.shape[1])
    speed, acc = speed_and_acceleration(t, X[:, pos])
    out = []
    for name, values, limit in (("speed", speed, max_speed), ("acceleration", acc, max_acc)):
        if limit is None:
            continue
        for i, j in _runs(values > limit * (1.0 + _RTOL)):
            k = i + int(np.argmax(values[i:j + 1]))
            out.append(Violation(name, float(t[i]), float(t[j]), float(values[k]),
                                 float(t[k]), limit, unit))
    return out


def format_violations(violations) -> str:
    """One line per violation, e.g. ``speed 812 mm/s > 500 mm/s from 3.20 s to 3.45 s``.

    Returns ``"within limits"`` for an empty list.
    """
    violations = list(violations)
    if not violations:
        return "within limits"
    return "\n".join(str(v) for v in violations)


def required_time_scale(time, trajectory, columns=None, *, max_speed=None,
                        max_acc=None) -> float:
    """Return the uniform time-scaling factor s >= 1 that brings the trajectory within limits.

    Stretching time by s (``t' = s t``) divides speeds by s and accelerations by
    s^2, so ``s = max(1, v_peak / max_speed, sqrt(a_peak / max_acc))``.

    Parameters
    ----------
    time, trajectory, columns, max_speed, max_acc
        As for :func:`check_limits`.

    Returns
    -------
    float
        1.0 when the trajectory already satisfies the limits.
    """
    t, X = _check_time_traj(time, trajectory)
    max_speed, max_acc = _limit(max_speed, "max_speed"), _limit(max_acc, "max_acc")
    pos = _position_indices(columns, X.shape[1])
    speed, acc = speed_and_acceleration(t, X[:, pos])
    s = 1.0
    if max_speed is not None:
        s = max(s, float(speed.max()) / max_speed)
    if max_acc is not None:
        s = max(s, float(np.sqrt(acc.max() / max_acc)))
    return s


def _resample_scaled(t, X, spline, scale, dt):
    """Sample X(t0 + (t' - t0) / scale) at period ``dt``, with both ends hit exactly.

    The scale is rounded up so that the new duration is a whole number of ``dt``.
    """
    duration = t[-1] - t[0]
    n_steps = max(int(np.ceil(scale * duration / dt - 1e-6)), X.shape[0] - 1)
    new_time = t[0] + np.arange(n_steps + 1) * dt
    tau = t[0] + np.linspace(0.0, duration, n_steps + 1)
    Y = spline(tau)
    Y[0], Y[-1] = X[0], X[-1]
    return new_time, Y, n_steps * dt / duration


def scale_time(time, trajectory, scale) -> tuple[np.ndarray, np.ndarray, float]:
    """The same path traversed ``scale`` times slower, resampled at the original period.

    The resampling of :func:`retime` (a not-a-knot cubic spline through the samples,
    evaluated at the median period ``dt``, both ends kept exactly), for callers
    that choose the scale themselves, e.g. from joint speed limits.

    Parameters
    ----------
    time : array-like (N,)
        Strictly increasing (s).
    trajectory : array-like (N, D)
    scale : float
        >= 1; rounded up so that the new duration is a whole number of ``dt``.

    Returns
    -------
    new_time : ndarray (N',)
    new_trajectory : ndarray (N', D)
    scale : float
        The scale used (the new duration over the old).
    """
    from scipy.interpolate import CubicSpline

    t, X = _check_time_traj(time, trajectory)
    scale = check_float(scale, "scale", min_value=1.0)
    dt = float(np.median(np.diff(t)))
    spline = CubicSpline(t, X, axis=0, bc_type="not-a-knot")
    return _resample_scaled(t, X, spline, scale, dt)


def retime(time, trajectory, *, max_speed=None, max_acc=None, columns=None,
           max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Slow a trajectory down along the same path until it satisfies the limits.

    Uniform time scaling: the path is kept and traversed s times slower,
    ``X'(t0 + s (t - t0)) = X(t)``, which divides every speed by s and every
    acceleration by s^2 (:func:`required_time_scale`).  The slowed trajectory is
    resampled at the original period ``dt`` (the median step of ``time``) by a
    C2 cubic spline through the original samples (scipy's ``CubicSpline``,
    not-a-knot), so the new samples lie on a smooth curve through the old ones:
    the start and the end are kept exactly and the interior samples stay within
    the spline's interpolation error (~ a dt^2 / 8) of the original polyline.

    Because finite differences on a finer grid (relative to the path) see the
    curve's derivatives slightly differently, the result is checked with
    :func:`check_limits` and s is enlarged by the remaining excess until it
    passes (usually 0 or 1 extra round; at most ``max_iter``).  A trajectory
    already within the limits is returned unchanged (it is never sped up).

    Every column (angles included) is retimed; only the position columns are
    checked.

    Parameters
    ----------
    time : array-like (N,)
        Strictly increasing (s).
    trajectory : array-like (N, D)
    max_speed, max_acc : float, optional
        Limits (unit/s, unit/s^2); at least one is required.
    columns : sequence of str, optional
        Column names, to select the position columns; None: all are positions.
    max_iter : int, default 50

    Returns
    -------
    new_time : ndarray (N',)
        ``time[0] + k dt``, N' >= N.
    new_trajectory : ndarray (N', D)

    Raises
    ------
    RuntimeError
        If the limits are still violated after ``max_iter`` rounds.
    """
    from scipy.interpolate import CubicSpline

    t, X = _check_time_traj(time, trajectory)
    max_speed, max_acc = _limit(max_speed, "max_speed"), _limit(max_acc, "max_acc")
    if max_speed is None and max_acc is None:
        raise ValueError("retime needs max_speed or max_acc, got neither.")
    max_iter = check_int(max_iter, "max_iter", min_value=1)
    pos = _position_indices(columns, X.shape[1])
    kw = dict(max_speed=max_speed, max_acc=max_acc)
    scale = required_time_scale(t, X[:, pos], **kw)
    if scale <= 1.0:
        return t.copy(), X.copy()
    dt = float(np.median(np.diff(t)))
    spline = CubicSpline(t, X, axis=0, bc_type="not-a-knot")
    for _ in range(max_iter):
        new_time, Y, scale = _resample_scaled(t, X, spline, scale, dt)
        extra = required_time_scale(new_time, Y[:, pos], **kw)
        if extra <= 1.0 + _RTOL:
            return new_time, Y
        scale *= extra * (1.0 + 1e-9)
    raise RuntimeError(f"retime did not meet the limits after max_iter={max_iter} rounds "
                       f"(time scale reached {scale:.4g}); the finite differences may be "
                       "dominated by noise: smooth the trajectory first.")


_retime_path = retime      # apply_limits' flag of the same name shadows it there


@dataclass(frozen=True)
class LimitResult:
    """A trajectory checked against the robot limits, and retimed if asked.

    Attributes
    ----------
    time : ndarray (n,)
        The time stamps of the trajectory to write (retimed when ``retimed``).
    trajectory : ndarray (n, D)
    violations : list of Violation
        Where the trajectory as learned (before any retiming) exceeds a limit.
    retimed : bool
        Whether ``time`` and ``trajectory`` were slowed down to meet the limits.
    max_speed, max_acc : float or None
        The limits, in ``unit``/s and ``unit``/s^2.
    unit : str
        The position unit of the trajectory.
    """

    time: np.ndarray
    trajectory: np.ndarray
    violations: list
    retimed: bool
    max_speed: float | None = None
    max_acc: float | None = None
    unit: str = "units"


def apply_limits(time, trajectory, columns=None, *, max_speed=None, max_acc=None,
                 retime=False, unit="units") -> LimitResult:
    """Check ``trajectory`` against the limits; slow it down along its path if asked.

    Parameters
    ----------
    time : array_like (n,)
    trajectory : array_like (n, D)
    columns : sequence of str, optional
        The column names (which columns are positions: see the module notes).
    max_speed, max_acc : float, optional
        The robot limits; without either the trajectory is returned as it is.
    retime : bool
        Retime (:func:`retime`) when a limit is exceeded.
    unit : str
        The position unit, for the messages.

    Returns
    -------
    LimitResult
    """
    if max_speed is None and max_acc is None:
        return LimitResult(time, trajectory, [], False, unit=unit)
    violations = check_limits(time, trajectory, columns, max_speed=max_speed,
                              max_acc=max_acc, unit=unit)
    new_time, new_traj = time, trajectory
    if violations and retime:
        new_time, new_traj = _retime_path(time, trajectory, max_speed=max_speed,
                                          max_acc=max_acc, columns=columns)
    return LimitResult(new_time, new_traj, violations, bool(violations and retime),
                       max_speed=max_speed, max_acc=max_acc, unit=unit)
