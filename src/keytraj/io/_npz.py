"""Reader for NumPy ``.npz`` demonstrations.

Arrays: ``data`` (N, D) float, ``columns`` (D,) str, and optionally ``time``
(N,) float seconds (else ``k / rate``) and ``units`` (0-d str, "mm" or "m").
Loaded with ``allow_pickle=False`` and within bounds (:mod:`._npzsafe`): rows of
``data`` at most ``max_frames``.  Quaternion columns are interpreted as in
:mod:`keytraj.io._columns`.
"""
from __future__ import annotations

import numpy as np

from .._validation import InputError, check_frames, resolve_max_frames
from ._npzsafe import read_npz_arrays
from ._columns import _resolve_rate, build_demonstration

__all__ = ["read_npz"]


def read_npz(path, *, rate=None, orientation="rpy", max_frames=None):
    """Read an ``.npz`` demonstration; see the module docstring."""
    max_frames = resolve_max_frames(max_frames)
    arrays = read_npz_arrays(path, max_rows={"data": max_frames, "time": max_frames})
    missing = [k for k in ("data", "columns") if k not in arrays]
    if missing:
        raise InputError(f"missing array(s) {', '.join(missing)}; found "
                         f"{', '.join(sorted(arrays)) or 'none'} (expected data, columns, "
                         "optionally time)", path=path)
    data, columns = arrays["data"], arrays["columns"]
    if data.ndim != 2 or data.dtype.kind not in "biuf":
        raise InputError(f"'data' should be a numeric (N, D) array, got dtype {data.dtype} "
                         f"shape {data.shape}", path=path)
    check_frames(data.shape[0], max_frames, path)
    if columns.ndim != 1 or columns.dtype.kind != "U" or len(columns) != data.shape[1]:
        raise InputError(f"'columns' should be {data.shape[1]} strings, got dtype "
                         f"{columns.dtype} shape {columns.shape}", path=path)
    if "time" in arrays:
        time = arrays["time"]
        if time.shape != (data.shape[0],) or time.dtype.kind not in "biuf":
            raise InputError(f"'time' should be a numeric array of shape ({data.shape[0]},), "
                             f"got dtype {time.dtype} shape {time.shape}", path=path)
    else:
        time = np.arange(data.shape[0]) / _resolve_rate(rate)
    units = None
    if "units" in arrays:
        units = str(arrays["units"])
        if units not in ("mm", "m"):
            raise InputError(f"'units' should be 'mm' or 'm', got {units!r}", path=path)
    data, time = _as_float64(data, path, "data"), _as_float64(time, path, "time")
    return build_demonstration(data, list(columns), path, time=time,
                               orientation=orientation, units=units)


def _as_float64(a, path, name):
    """Return ``a`` as float64; a finite value too large for it (float128) is an error."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.asarray(a, dtype=float)
    if a.dtype.kind == "f" and a.dtype.itemsize > 8:
        bad = np.argwhere(np.isinf(out) & np.isfinite(a))
        if bad.size:
            where = ", ".join(str(int(i)) for i in bad[0])
            raise InputError(f"{name!r} value {str(a[tuple(bad[0])])} at index {where} is too "
                             "large for 64-bit floats", path=path)
    return out
