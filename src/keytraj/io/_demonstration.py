"""The in-memory form of one recorded demonstration, and the checks every loader shares."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .._validation import InputError

__all__ = ["Demonstration", "convert_units", "MIN_SAMPLES", "POSITION_COLUMNS",
           "ANGLE_COLUMNS", "QUATERNION_COLUMNS"]

#: A demonstration with fewer valid samples than this is "too short to use".
MIN_SAMPLES = 10
#: Column names taken as Cartesian position (converted by :func:`convert_units`).
POSITION_COLUMNS = ("x", "y", "z")
#: Column names taken as angles in radians (the learner unwraps them).
ANGLE_COLUMNS = ("roll", "pitch", "yaw")
#: Column names of a scalar-first quaternion.
QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")

#: Largest magnitude of a measurement: squares and sums of squares of it stay finite.
MAX_ABS_VALUE = 1e100
#: Largest magnitude of a time stamp in seconds (float64 still resolves 0.1 ms there).
MAX_ABS_TIME = 1e12

_UNIT_SCALE = {"m": 1.0, "mm": 1e-3}


@dataclass
class Demonstration:
    """One demonstration ``X_m = (x_1, ..., x_{N_m})`` of the paper (Sec. II).

    Attributes
    ----------
    time : ndarray, shape (N,)
        Seconds, non-decreasing; may be irregular or repeat (the learner
        resamples).  ``k / rate`` when the file had no time column.
    data : ndarray, shape (N, D)
        Measurements ``x_n``; rows with NaN are dropouts; never inf.
    columns : tuple of str, length D
        Names of the D dimensions, e.g. ``("x", "y", "z", "roll", "pitch", "yaw")``.
        ``roll``, ``pitch``, ``yaw`` are angles in radians.
    source : str
        The path as given to the loader.
    units : {"mm", "m"} or None
        Units of the ``x``, ``y``, ``z`` columns, None if unknown.
    """

    time: np.ndarray
    data: np.ndarray
    columns: tuple[str, ...]
    source: str
    units: str | None = None

    @property
    def n_samples(self) -> int:
        """N, the number of samples (rows), dropouts included."""
        return int(self.data.shape[0])

    @property
    def n_dims(self) -> int:
        """D, the number of columns."""
        return int(self.data.shape[1])

    def column(self, name: str) -> np.ndarray:
        """Return the ``(N,)`` column called ``name``."""
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"column {name!r} not in {self.columns}") from None


def _row_label(i: int, line_numbers) -> str:
    if line_numbers is None:
        return f"sample {i}"
    return f"line {int(line_numbers[i])}"


def finalize(time, data, columns, source, units=None, *, line_numbers=None) -> Demonstration:
    """Check a loaded table and wrap it as a :class:`Demonstration`.

    Parameters
    ----------
    time : array_like, shape (N,)
    data : array_like, shape (N, D)
    columns : sequence of str, length D
    source : str
    units : str or None
    line_numbers : array_like of int, shape (N,), optional
        File line of each row, so that messages say "line 12" rather than "sample 10".

    Raises
    ------
    InputError
        On inf values or values beyond :data:`MAX_ABS_VALUE`, NaN, decreasing or
        out-of-range (:data:`MAX_ABS_TIME`) time, or fewer than :data:`MIN_SAMPLES`
        valid rows.
    """
    time = np.ascontiguousarray(time, dtype=float)
    data = np.ascontiguousarray(data, dtype=float)
    columns = tuple(str(c) for c in columns)
    if data.ndim != 2 or time.shape != (data.shape[0],) or data.shape[1] != len(columns):
        raise InputError(f"inconsistent shapes: time {time.shape}, data {data.shape}, "
                         f"{len(columns)} column names", path=source)
    if len(set(columns)) != len(columns):
        dup = sorted({c for c in columns if columns.count(c) > 1})
        raise InputError(f"duplicate column names: {', '.join(dup)}", path=source)
    if data.shape[1] == 0:
        raise InputError("no data columns (only a time column)", path=source)
    inf = np.argwhere(np.isinf(data))
    if inf.size:
        i, j = inf[0]
        raise InputError(f"inf value at {_row_label(i, line_numbers)}, column {columns[j]!r}",
                         path=source)
    with np.errstate(invalid="ignore"):
        huge = np.argwhere(np.abs(data) > MAX_ABS_VALUE)
    if huge.size:
        i, j = huge[0]
        raise InputError(f"value {data[i, j]:g} at {_row_label(i, line_numbers)}, column "
                         f"{columns[j]!r} is out of range (|value| > {MAX_ABS_VALUE:g}); "
                         "learning from it would overflow", path=source)
    bad_t = np.flatnonzero(~np.isfinite(time))
    if bad_t.size:
        raise InputError(f"time is {time[bad_t[0]]} at {_row_label(bad_t[0], line_numbers)}",
                         path=source)
    far = np.flatnonzero(np.abs(time) > MAX_ABS_TIME)
    if far.size:
        raise InputError(f"time {time[far[0]]:g} at {_row_label(far[0], line_numbers)} is out "
                         f"of range (|t| > {MAX_ABS_TIME:g} s); time stamps should be seconds",
                         path=source)
    back = np.flatnonzero(np.diff(time) < 0)
    if back.size:
        i = back[0] + 1
        raise InputError(f"time goes backwards at {_row_label(i, line_numbers)} "
                         f"(t={time[i]:g} after t={time[i - 1]:g})", path=source)
    n_valid = int(np.sum(~np.isnan(data).any(axis=1)))
    if n_valid < MIN_SAMPLES:
        raise InputError(f"too short to use: {n_valid} valid samples (of {len(time)}), "
                         f"need at least {MIN_SAMPLES}", path=source)
    return Demonstration(time=time, data=data, columns=columns, source=str(source),
                         units=units)


def check_units(units, name="units"):
    """Return ``units`` if it is "mm", "m" or None, else raise ``ValueError``."""
    if units is not None and units not in _UNIT_SCALE:
        raise ValueError(f"{name} should be 'mm', 'm' or None, got {units!r}.")
    return units


def convert_units(demo: Demonstration, to: str) -> Demonstration:
    """Return a copy of ``demo`` with its ``x``, ``y``, ``z`` columns in ``to`` units.

    Parameters
    ----------
    demo : Demonstration
        Its ``units`` must be known ("mm" or "m").
    to : {"mm", "m"}

    Returns
    -------
    Demonstration
        ``x, y, z`` scaled by 1000 (m -> mm) or 1/1000 (mm -> m); other columns
        (angles, forces) untouched.  ``demo`` itself is not modified.

    Raises
    ------
    InputError
        If ``demo.units`` is None.
    """
    if to not in _UNIT_SCALE:
        raise ValueError(f"to should be 'mm' or 'm', got {to!r}.")
    if demo.units is None:
        raise InputError(f"cannot convert to {to!r}: the units of the file are unknown; "
                         "state them with units='mm' or units='m' when loading",
                         path=demo.source)
    data = demo.data.copy()
    factor = _UNIT_SCALE[demo.units] / _UNIT_SCALE[to]
    for j, name in enumerate(demo.columns):
        if name in POSITION_COLUMNS:
            data[:, j] *= factor
    return replace(demo, data=data, units=to, time=demo.time.copy())
