"""Writing a (generalized) trajectory: CSV, JSON, NPZ and ROS 2 bag folders, atomically.

Formats (``format=`` or the extension of ``path``):

``"csv"`` (``.csv``)
    Header ``t,<columns...>``, one row per sample, ``repr``-exact floats.
    ``metadata`` is not written (use JSON or NPZ to keep it).
``"json"`` (``.json``)
    ``{"format": "keytraj.trajectory", "columns": ["t", ...],
    "samples": [{"t": ..., "x": ...}, ...], "metadata": {...}}``; NaN becomes ``null``.
``"npz"`` (``.npz``)
    Arrays ``time`` (N,), ``data`` (N, D), ``columns`` (D,) str, readable by
    :func:`keytraj.io.load_demonstration`, plus ``metadata``, a 0-d str holding JSON.
``"rosbag2"`` (only by name: ``format="rosbag2"``; ``path`` is the bag *folder*, e.g. ``out_bag``)
    A ROS 2 bag (sqlite3 storage, written by ``rosbags.rosbag2.Writer``) with one
    ``geometry_msgs/msg/PoseStamped`` per sample on ``/keytraj/trajectory``
    (header stamp and record time = ``time`` in seconds) and one
    ``nav_msgs/msg/Path`` holding all poses on ``/keytraj/path`` (at the last
    time).  Position from the ``x, y, z`` columns (0 where absent), orientation
    from ``roll, pitch, yaw`` or ``qw, qx, qy, qz`` (identity if neither).
    Positions are written as given: ROS expects metres, so convert mm first
    (:func:`keytraj.io.convert_units`).  ``header.frame_id`` is
    ``metadata["frame_id"]`` if given, else ``"world"``.  ``metadata`` is stored
    as JSON in the bag's ``custom_data`` under ``keytraj.metadata``.

For every format ``metadata["keytraj_version"]`` is filled in when missing.

Atomicity: the output is first written to a temporary file (or folder) next to
``path`` and then moved over it with ``os.replace`` (a bag folder: the old
folder is moved aside, the new one moved in, the old one deleted).  If anything
fails an existing ``path`` is left untouched and the temporary is removed.  An
existing folder that is not a ROS 2 bag (no ``metadata.yaml``) is never replaced.
"""
from __future__ import annotations

import io as _io
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .._runtime.extras import require
from .._runtime.files import atomic_write, stage_commit
from .._validation import check_array
from ._demonstration import ANGLE_COLUMNS, QUATERNION_COLUMNS

__all__ = ["write_trajectory", "WRITE_FORMATS"]

WRITE_FORMATS = ("csv", "json", "npz", "rosbag2")
_EXT = {".csv": "csv", ".json": "json", ".npz": "npz"}
TRAJECTORY_TOPIC = "/keytraj/trajectory"
PATH_TOPIC = "/keytraj/path"


def _version():
    try:
        from importlib.metadata import version
        return version("keytraj")
    except Exception:  # not installed: running from a source tree
        return "unknown"


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (set, tuple)):
        return list(obj)
    raise TypeError(f"metadata values should be JSON-serialisable, got {type(obj).__name__}")


def _write_csv(fh, time, data, columns):
    buf = _io.StringIO()
    buf.write(",".join(["t", *columns]) + "\n")
    for t, row in zip(time, data):
        buf.write(",".join(repr(float(v)) for v in (t, *row)) + "\n")
    fh.write(buf.getvalue().encode("utf-8"))


def _clean(v):
    v = float(v)
    return None if math.isnan(v) else v


def _write_json(fh, time, data, columns, metadata):
    names = ["t", *columns]
    samples = [dict(zip(names, map(_clean, (t, *row)))) for t, row in zip(time, data)]
    doc = {"format": "keytraj.trajectory", "columns": names, "samples": samples,
           "metadata": metadata}
    fh.write(json.dumps(doc, default=_json_default, allow_nan=False, indent=1).encode("utf-8"))


def _write_npz(fh, time, data, columns, metadata):
    np.savez(fh, time=time, data=data, columns=np.array(columns, dtype=str),
             metadata=np.array(json.dumps(metadata, default=_json_default)))


def _poses(data, columns):
    """Return ``(N, 3)`` positions and ``(N, 4)`` wxyz quaternions for the bag writer."""
    from ..orientation import rpy_to_quaternion
    n = data.shape[0]
    pos = np.zeros((n, 3))
    for k, name in enumerate(("x", "y", "z")):
        if name in columns:
            pos[:, k] = data[:, columns.index(name)]
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    if all(c in columns for c in ANGLE_COLUMNS):
        quat = rpy_to_quaternion(data[:, [columns.index(c) for c in ANGLE_COLUMNS]])
    elif all(c in columns for c in QUATERNION_COLUMNS):
        q = data[:, [columns.index(c) for c in QUATERNION_COLUMNS]]
        norm = np.linalg.norm(q, axis=1, keepdims=True)
        quat = np.where(norm > 0, q / np.where(norm > 0, norm, 1.0), quat)
    return pos, quat


def _write_bag(bagdir: Path, time, data, columns, metadata):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Point, Quat = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]
    Pose, PoseStamped, PathMsg = (T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseStamped"],
                                  T["nav_msgs/msg/Path"])
    frame_id = str(metadata.get("frame_id", "world"))
    pos, quat = _poses(data, list(columns))
    stamps = np.round(np.asarray(time) * 1e9).astype(np.int64)
    msgs = []
    for ns, p, q in zip(stamps, pos, quat):
        header = Header(stamp=Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000)),
                        frame_id=frame_id)
        msgs.append(PoseStamped(header=header, pose=Pose(
            position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
            orientation=Quat(x=float(q[1]), y=float(q[2]), z=float(q[3]), w=float(q[0])))))
    with Writer(bagdir, version=9) as writer:
        writer.set_custom_data("keytraj.metadata", json.dumps(metadata, default=_json_default))
        c_pose = writer.add_connection(TRAJECTORY_TOPIC, PoseStamped.__msgtype__, typestore=ts)
        c_path = writer.add_connection(PATH_TOPIC, PathMsg.__msgtype__, typestore=ts)
        for ns, msg in zip(stamps, msgs):
            writer.write(c_pose, int(ns), ts.serialize_cdr(msg, PoseStamped.__msgtype__))
        # write_trajectory refuses an empty trajectory: there is a last pose
        writer.write(c_path, int(stamps[-1]),
                     ts.serialize_cdr(PathMsg(header=msgs[-1].header, poses=msgs),
                                      PathMsg.__msgtype__))


def _atomic_bag(target: Path, time, data, columns, metadata, write=None):
    """Write a bag folder atomically (see the module docstring).

    ``write(folder, time, data, columns, metadata)`` writes it (default :func:`_write_bag`).
    """
    write = _write_bag if write is None else write
    if target.exists() and not (target.is_dir() and (target / "metadata.yaml").is_file()):
        raise FileExistsError(f"{target} exists and is not a ROS 2 bag folder; not overwriting.")
    tmpdir = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"))
    new = tmpdir / target.name

    def abort():
        shutil.rmtree(tmpdir, ignore_errors=True)

    def commit():
        try:
            if target.exists():
                old = tmpdir / (target.name + ".old")
                os.replace(target, old)
                try:
                    os.replace(new, target)
                except BaseException:
                    os.replace(old, target)
                    raise
            else:
                os.replace(new, target)
        finally:
            abort()

    try:
        write(new, time, data, columns, metadata)
    except BaseException:
        abort()
        raise
    stage_commit(commit, abort)


def write_trajectory(path, time, data, columns, *, format=None, metadata=None) -> Path:
    """Write a trajectory (e.g. the generalized ``X_gen`` of Sec. IV) to ``path``, atomically.

    Parameters
    ----------
    path : str or path-like
        Output file, or bag folder for ``format="rosbag2"``.
    time : array_like, shape (N,)
        Seconds.
    data : array_like, shape (N, D)
        May contain NaN (written as ``nan`` / ``null``).
    columns : sequence of str, length D
        Names, e.g. ``("x", "y", "z", "roll", "pitch", "yaw")``; not ``"t"``.
    format : {"csv", "json", "npz", "rosbag2"}, optional
        Default from the extension (``.csv``, ``.json``, ``.npz``).
    metadata : dict, optional
        JSON-serialisable description (parameters, sources...); see the module docstring.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    target = Path(path)
    if format is None:
        format = _EXT.get(target.suffix.lower())
        if format is None:
            raise ValueError(f"path={os.fspath(path)!r}: cannot tell the output format from "
                             f"the extension {target.suffix!r}; use .csv, .json or .npz, or "
                             "pass format= one of " + ", ".join(WRITE_FORMATS) + ".")
    elif format not in WRITE_FORMATS:
        raise ValueError(f"format should be one of {', '.join(WRITE_FORMATS)}, got {format!r}.")
    time = check_array(time, "time", ndim=1)
    data = check_array(data, "data", ndim=2, allow_nan=True, min_rows=0)
    columns = tuple(str(c) for c in columns)
    if data.shape != (time.shape[0], len(columns)):
        raise ValueError(f"data should have shape (len(time), len(columns)) = "
                         f"({time.shape[0]}, {len(columns)}), got shape {data.shape}.")
    if "t" in columns or len(set(columns)) != len(columns):
        raise ValueError(f"columns should be distinct and not include 't', got {columns}.")
    metadata = dict(metadata or {})
    metadata.setdefault("keytraj_version", _version())
    if not target.parent.is_dir():
        raise FileNotFoundError(f"path={os.fspath(path)!r}: the folder {target.parent} does "
                                "not exist.")
    if format == "rosbag2":
        require("rosbags.rosbag2", "ros", "writing ROS 2 bags", path=os.fspath(path))
        _atomic_bag(target, time, data, columns, metadata)
    else:
        # serialise metadata first so a bad value fails before any file is touched
        json.dumps(metadata, default=_json_default)
        if format == "csv":  # CSV has no place for metadata (module docstring)
            atomic_write(target, lambda fh: _write_csv(fh, time, data, columns))
        else:
            writer = {"json": _write_json, "npz": _write_npz}[format]
            atomic_write(target, lambda fh: writer(fh, time, data, columns, metadata))
    return target
