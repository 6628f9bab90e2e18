"""Reading a task's demonstration files as the command line does (``learn``, ``batch``).

Kept apart from :mod:`keytraj.cli` so that library code (``keytraj.batch``) reads
inputs exactly like ``keytraj learn`` without importing the command line.
"""
from __future__ import annotations

import warnings

__all__ = ["load_inputs", "select_columns"]


def load_inputs(files, *, rate, fmt, markers, topic, frame, orientation, units,
                input_units=None, max_frames=None):
    """Read the demonstration FILES; positions end up in ``units`` when it is given.

    A file that states its units (C3D ``POINT:UNITS``, ROS bags, the tool-pose text
    layout, NPZ ``units``) is converted from them; one that does not takes
    ``input_units`` and is then converted.  With neither, ``units`` can only label
    the numbers, which is said in a warning rather than done silently.
    ``max_frames``: the bound on frames (:func:`keytraj.io.load_demonstrations`).
    """
    from dataclasses import replace

    from ._validation import KeytrajWarning
    from .io import convert_units, load_demonstrations

    demos = load_demonstrations(
        [str(f) for f in files], format=fmt, rate=rate, max_frames=max_frames,
        markers=None if markers is None else [m.strip() for m in markers.split(",") if m.strip()],
        topic=topic, frame=frame, orientation=orientation, units=None)
    out, unlabelled = [], []
    for d in demos:
        if d.units is None and input_units is not None:
            d = replace(d, units=input_units)
        if units is not None:
            if d.units is None:
                unlabelled.append(d.source)
                d = replace(d, units=units)
            elif d.units != units:
                d = convert_units(d, units)
        out.append(d)
    if unlabelled:
        more = f" and {len(unlabelled) - 1} more" if len(unlabelled) > 1 else ""
        warnings.warn(f"{unlabelled[0]}{more}: the files do not state their units; taking "
                      f"them as {units!r} without converting (pass --input-units mm to "
                      "convert from mm)", KeytrajWarning, stacklevel=2)
    return out


def select_columns(demos, columns):
    """Keep only the named columns (``--columns x,y,z``) of every demonstration."""
    if not columns:
        return demos
    from ._validation import InputError

    names = [c.strip() for c in columns.split(",") if c.strip()]
    out = []
    for d in demos:
        missing = [n for n in names if n not in d.columns]
        if missing:
            raise InputError(f"has no column {missing[0]!r} (columns: {', '.join(d.columns)})",
                             path=d.source)
        idx = [d.columns.index(n) for n in names]
        out.append(type(d)(time=d.time, data=d.data[:, idx], columns=tuple(names),
                           source=d.source, units=getattr(d, "units", None)))
    return out
