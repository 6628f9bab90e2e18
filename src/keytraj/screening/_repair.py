"""Interpolation over tracking glitches before learning (``learn --repair-spikes``)."""
from __future__ import annotations

import warnings
from pathlib import PurePath

import numpy as np

from .._validation import KeytrajWarning
from ._motion import _split_columns


def repair_demonstrations(demonstrations, *, threshold=None, warn: bool = True):
    """Interpolate over the tracking glitches of every demonstration (``learn --repair-spikes``).

    Each demonstration is repaired on its own samples by
    :func:`keytraj.preprocessing.repair_spikes` on its position columns, with a
    running median of ``2 h + 1`` samples, ``h = round(SPIKE_HALF_WINDOW * rate)``
    (at least 1) at the file's median sampling rate: excursions of up to about
    40 ms are glitches.  The rest of the demonstration is kept as recorded.

    Parameters
    ----------
    demonstrations : list of Demonstration (or anything with ``time``, ``data``,
        ``columns``)
    threshold : float, optional
        Default :data:`keytraj.preprocessing.SPIKE_THRESHOLD`.
    warn : bool, default True
        Emit one :class:`KeytrajWarning` naming the repaired files and frames.

    Returns
    -------
    list
        The demonstrations, repaired ones replaced by copies (same type).
    """
    from dataclasses import is_dataclass, replace

    from ..preprocessing import SPIKE_HALF_WINDOW, SPIKE_THRESHOLD, repair_spikes

    threshold = SPIKE_THRESHOLD if threshold is None else threshold
    out, notes = [], []
    for m, d in enumerate(demonstrations):
        t = np.asarray(d.time, dtype=float)
        x = np.asarray(d.data, dtype=float)
        pos, _ = _split_columns(d.columns)
        steps = np.diff(t[np.isfinite(t)])
        steps = steps[steps > 0]
        if x.shape[0] < 3 or not pos.size or not steps.size:
            out.append(d)
            continue
        half = max(1, int(round(SPIKE_HALF_WINDOW / float(np.median(steps)))))
        _, ang = _split_columns(d.columns)
        finite = np.all(np.isfinite(x), axis=1)
        work = x.copy()
        for j in ang:   # interpolate angles on their continuous branch, then wrap back
            work[finite, j] = np.unwrap(x[finite, j])
        fixed, rows = repair_spikes(t, work, pos, half_window=half, threshold=threshold)
        if ang.size:
            fixed[:, ang] = np.where(rows[:, None], np.angle(np.exp(1j * fixed[:, ang])),
                                     x[:, ang])
        if rows.any():
            name = getattr(d, "source", None) or f"demo {m + 1}"
            notes.append(f"{PurePath(str(name)).name} ({int(rows.sum())} frames)")
            d = replace(d, data=fixed) if is_dataclass(d) else fixed
        out.append(d)
    if notes and warn:
        warnings.warn("repaired tracking glitches by linear interpolation: "
                      + ", ".join(notes), KeytrajWarning, stacklevel=2)
    return out
