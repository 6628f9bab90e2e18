"""Reading a task's demonstration files as the command line does (``learn``, ``batch``).

Kept apart from :mod:`keytraj.cli` so that library code (``keytraj.batch``) reads
inputs exactly like ``keytraj learn`` without importing the command line.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

__all__ = ["InputOptions", "load_inputs", "select_columns", "check_paths"]


@dataclass(frozen=True)
class InputOptions:
    """How to read a task's demonstration files: the input options of every command.

    Attributes
    ----------
    rate : float, optional
        Hz, for tables without a time column.
    fmt : str, optional
        The reader (:data:`keytraj.io.FORMATS`); default from the extension.
    markers : str, optional
        C3D marker labels, comma-separated.
    topic, frame : str, optional
        ROS bags: the topic, and the child frame of a ``tf2_msgs/TFMessage``.
    orientation : {"rpy", "quat"}
        How quaternion orientation is learned and written.
    units : {"mm", "m"}, optional
        Convert positions to these units.
    input_units : {"mm", "m"}, optional
        The units of files that do not state theirs.
    columns : str, optional
        Learn only these columns (comma-separated, e.g. ``"x,y,z"``).
    max_frames : int, optional
        Refuse inputs of more samples than this, before reading them.
    """

    rate: float | None = None
    fmt: str | None = None
    markers: str | None = None
    topic: str | None = None
    frame: str | None = None
    orientation: str = "rpy"
    units: str | None = None
    input_units: str | None = None
    columns: str | None = None
    max_frames: int | None = None

    def read(self, files):
        """Read ``files`` with these options (:func:`load_inputs`)."""
        return load_inputs(files, rate=self.rate, fmt=self.fmt, markers=self.markers,
                           topic=self.topic, frame=self.frame, orientation=self.orientation,
                           units=self.units, input_units=self.input_units,
                           max_frames=self.max_frames, columns=self.columns)

    def to_dict(self) -> dict:
        """The options as a plain dict (for a content hash or a summary)."""
        from dataclasses import asdict

        return asdict(self)


def check_paths(files) -> None:
    """Refuse, one by one, input paths that cannot be demonstrations.

    A path that does not exist (a shell pattern that matched nothing reaches the
    command unexpanded, ``nothere/*.csv``), and a folder that is not a ROS 2 bag, each
    get their own message naming the path, before anything is read.
    """
    from pathlib import Path

    from ._validation import InputError

    for f in files:
        p = Path(f)
        if not p.exists():
            if any(ch in str(f) for ch in "*?["):
                raise InputError("matches no file (the shell passed the pattern on "
                                 "unexpanded)", path=str(f))
            raise InputError("no such file", path=str(f))
        if p.is_dir() and not (p / "metadata.yaml").is_file():
            raise InputError("is a directory, expected a demonstration file (or a ROS 2 bag "
                             "folder with metadata.yaml)", path=str(f))


def load_inputs(files, *, rate, fmt, markers, topic, frame, orientation, units,
                input_units=None, max_frames=None, columns=None):
    """Read the demonstration FILES; positions end up in ``units`` when it is given.

    A file that states its units (C3D ``POINT:UNITS``, ROS bags, the tool-pose text
    layout, NPZ ``units``) is converted from them; one that does not takes
    ``input_units`` and is then converted.  With neither, ``units`` can only label
    the numbers, which is said in a warning rather than done silently.
    ``max_frames``: the bound on frames (:func:`keytraj.io.load_demonstrations`).
    ``columns`` (``"x,y,z"``): keep only these (:func:`select_columns`); a warning
    about columns that are not kept (gimbal lock of roll-pitch-yaw angles read from
    quaternions) is then not shown.
    """
    from dataclasses import replace

    from ._validation import GimbalLockWarning, KeytrajWarning
    from .io import convert_units, load_demonstrations

    check_paths(files)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        demos = load_demonstrations(
            [str(f) for f in files], format=fmt, rate=rate, max_frames=max_frames,
            markers=None if markers is None else [m.strip() for m in markers.split(",")
                                                  if m.strip()],
            topic=topic, frame=frame, orientation=orientation, units=None)
    demos = select_columns(demos, columns)
    angles_kept = any(c.lower() in ("roll", "pitch", "yaw") for c in demos[0].columns)
    for w in caught:
        if issubclass(w.category, GimbalLockWarning) and not angles_kept:
            continue
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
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
