"""Choosing a reader by extension, and loading a set of demonstrations."""
from __future__ import annotations

import os
import stat
from dataclasses import replace
from pathlib import Path

from .._runtime.files import check_input_path
from .._validation import InputError, check_frames, resolve_max_frames
from ._columns import check_orientation
from ._demonstration import Demonstration, check_units, convert_units

__all__ = ["load_demonstration", "load_demonstrations", "FORMATS", "guess_format"]

#: Reader names accepted by ``format=``.
FORMATS = ("csv", "text", "npz", "c3d", "rosbag")

_EXTENSIONS = {".csv": "csv", ".dat": "text", ".txt": "text", ".npz": "npz", ".c3d": "c3d",
               ".bag": "rosbag", ".db3": "rosbag", ".mcap": "rosbag"}


def guess_format(path) -> str:
    """Return the reader name for ``path`` from its extension.

    A folder holding ``metadata.yaml`` is a ROS 2 bag; any other folder is an error.
    """
    p = Path(path)
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return "rosbag"
        raise InputError("is a directory, expected a demonstration file (or a ROS 2 bag "
                         "folder with metadata.yaml)", path=str(path))
    fmt = _EXTENSIONS.get(p.suffix.lower())
    if fmt is None:
        raise InputError(f"unknown file type {p.suffix or '(no extension)'!r}; expected one of "
                         f"{', '.join(sorted(_EXTENSIONS))} or pass format= one of "
                         f"{', '.join(FORMATS)}", path=str(path))
    return fmt


def load_demonstration(path, *, format=None, rate=None, markers=None, reference_frame=0,
                       topic=None, frame=None, orientation="rpy", units=None,
                       max_frames=None) -> Demonstration:
    """Read one demonstration ``X_m`` (paper Sec. II) from a file.

    Parameters
    ----------
    path : str or path-like
        The file (or ROS 2 bag folder).
    format : {"csv", "text", "npz", "c3d", "rosbag"}, optional
        Reader to use; by default chosen from the extension: ``.csv``; ``.dat``
        and ``.txt`` (whitespace-separated text); ``.npz``; ``.c3d``; ``.bag``,
        ``.db3``, ``.mcap`` or a folder with ``metadata.yaml`` (ROS bags).
    rate : float, optional
        Sampling rate in Hz for tables without a time column (default 100).
        Ignored when the file carries time (a time column, C3D, bags).
    markers : str or list of str, optional
        C3D point labels: one (position only) or three or more (rigid body).
    reference_frame : int, default 0
        C3D frame whose marker configuration is the zero orientation.
    topic, frame : str, optional
        ROS bag topic, and for ``tf2_msgs/msg/TFMessage`` the ``child_frame_id``.
    orientation : {"rpy", "quat"}, default "rpy"
        Quaternions in the file become ``roll, pitch, yaw`` (radians, extrinsic
        x-y-z, see :mod:`keytraj.orientation`) or sign-consistent ``qw, qx, qy, qz``.
    units : {"mm", "m"}, optional
        Units wanted for ``x, y, z``.  When the file states its units (C3D
        ``POINT:UNITS``, bags in metres, the tool-pose text layout in metres)
        positions are converted to ``units``; when it does not (CSV, text, NPZ
        without ``units``) this declares them.  None keeps what the file says.
    max_frames : int, optional
        Refuse a file of more samples than this, before its data is allocated
        (default :func:`keytraj._validation.default_max_frames`, sized to the machine).

    Returns
    -------
    Demonstration

    Raises
    ------
    InputError
        For any problem with the data, with the path and a one-line reason.
    """
    fmt_given = format
    if format is not None and format not in FORMATS:
        raise ValueError(f"format should be one of {', '.join(FORMATS)}, got {format!r}.")
    check_orientation(orientation)
    check_units(units)
    spath = os.fspath(path)
    p = Path(spath)
    max_frames = resolve_max_frames(max_frames)
    st = check_input_path(spath, folder_ok=fmt_given in (None, "rosbag"))
    fmt = fmt_given or guess_format(p)
    if stat.S_ISREG(st.st_mode) and st.st_size == 0:
        raise InputError("file is empty", path=spath)

    if fmt == "csv":
        from ._table import read_csv
        demo = read_csv(spath, rate=rate, orientation=orientation, max_frames=max_frames)
    elif fmt == "text":
        from ._table import read_text
        demo = read_text(spath, rate=rate, orientation=orientation, max_frames=max_frames)
    elif fmt == "npz":
        from ._npz import read_npz
        demo = read_npz(spath, rate=rate, orientation=orientation, max_frames=max_frames)
    elif fmt == "c3d":
        from ._c3d import read_c3d
        demo = read_c3d(spath, markers=markers, reference_frame=reference_frame,
                        orientation=orientation, max_frames=max_frames)
    else:
        from ._rosbag import read_rosbag
        demo = read_rosbag(spath, topic=topic, frame=frame, orientation=orientation,
                           max_frames=max_frames)

    if units is not None:
        demo = replace(demo, units=units) if demo.units is None else convert_units(demo, units)
    return demo


def load_demonstrations(paths, **kwargs) -> list[Demonstration]:
    """Read a set of demonstrations ``{X_m}, m = 1..M`` with :func:`load_demonstration`.

    Parameters
    ----------
    paths : sequence of path-like
        At least two files.
    **kwargs
        Passed to :func:`load_demonstration` for every file; ``max_frames`` bounds
        the samples of all files together.

    Returns
    -------
    list of Demonstration
        In the order of ``paths``.

    Raises
    ------
    InputError
        If fewer than 2 paths are given, a file cannot be read, or the files do
        not all have the same columns (or units).
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = list(paths)
    if len(paths) < 2:
        raise InputError(f"need at least 2 demonstrations to learn from, got {len(paths)}",
                         path=os.fspath(paths[0]) if paths else None)
    from .._runtime.progress import track

    max_frames = resolve_max_frames(kwargs.pop("max_frames", None))
    demos, total = [], 0
    for p in track(paths, desc="reading", unit="file"):
        demos.append(load_demonstration(p, max_frames=max_frames, **kwargs))
        total += demos[-1].n_samples
        check_frames(total, max_frames, os.fspath(p), "frames in this and the files before it")
    first = demos[0]
    for m, d in enumerate(demos[1:], start=1):
        if d.columns != first.columns and sorted(d.columns) == sorted(first.columns):
            # the same columns in another order: matched by name
            order = [d.columns.index(c) for c in first.columns]
            d = demos[m] = replace(d, data=d.data[:, order], columns=first.columns)
        if d.columns != first.columns:
            raise InputError(f"columns ({', '.join(d.columns)}) differ from those of "
                             f"{first.source} ({', '.join(first.columns)})", path=d.source)
        if d.units != first.units and None not in (d.units, first.units):
            raise InputError(f"units {d.units!r} differ from {first.units!r} in "
                             f"{first.source}; pass units= to convert", path=d.source)
    return demos
