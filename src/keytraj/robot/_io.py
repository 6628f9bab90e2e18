"""Files of ``keytraj robot``: the input trajectory, the joint trajectory, the summary.

Input (:func:`read_cartesian_path`)
    * a model written by ``keytraj learn --model`` (``.npz`` with ``__meta__``):
      its ``time_``, ``trajectory_`` and ``columns_``; units from ``units=``;
    * a trajectory written by ``keytraj learn``: ``.json`` (``keytraj.trajectory``,
      units from its metadata), ``.npz`` (units from the ``units`` array or the
      metadata), ``.csv`` (no units: ``units=`` says them), or any file the
      :mod:`keytraj.io` readers take (``.dat`` tool-pose text is in metres).
Joint trajectory (:func:`write_joint_trajectory`)
    * ``csv``: header ``t,<joint names>``, radians (metres for prismatic joints);
    * ``rosbag2``: a ROS 2 bag folder with one ``trajectory_msgs/msg/JointTrajectory``
      on ``/keytraj/joint_trajectory``: ``joint_names``, and one point per sample
      with positions, velocities, accelerations (finite differences) and
      ``time_from_start``; the header stamp is 0 and ``frame_id`` the robot's
      root link.
Summary (:func:`write_summary`)
    :meth:`Feasibility.to_dict` as JSON, plus the placement when one was searched.
Every file is written atomically (:mod:`keytraj._runtime.files`).
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from .._runtime.files import atomic_write
from .._validation import InputError
from ._solve import CartesianPath, JointTrajectory, as_cartesian_path

__all__ = ["read_cartesian_path", "write_joint_trajectory", "write_summary",
           "JOINT_TOPIC", "JOINT_FORMATS"]

JOINT_TOPIC = "/keytraj/joint_trajectory"
JOINT_FORMATS = ("csv", "rosbag2")


def _is_model(path: Path) -> bool:
    try:
        with zipfile.ZipFile(path) as zf:
            return "__meta__.npy" in zf.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


def _npz_metadata_units(path):
    try:
        with np.load(path, allow_pickle=False) as f:
            if "metadata" in f.files:
                return json.loads(str(f["metadata"])).get("units")
    except (OSError, ValueError, json.JSONDecodeError):
        return None
    return None


def _read_json(path, units):
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a readable JSON trajectory ({type(exc).__name__}: {exc})",
                         path=str(path)) from None
    if not isinstance(doc, dict) or doc.get("format") != "keytraj.trajectory":
        raise InputError("not a keytraj trajectory (expected \"format\": "
                         "\"keytraj.trajectory\", as written by keytraj learn -o x.json)",
                         path=str(path))
    names = [c for c in doc.get("columns", []) if c != "t"]
    try:
        rows = [[np.nan if s.get(c) is None else float(s[c]) for c in ["t", *names]]
                for s in doc["samples"]]
    except (KeyError, TypeError, ValueError, AttributeError):
        raise InputError("samples should be objects holding every column",
                         path=str(path)) from None
    arr = np.array(rows, dtype=float).reshape(-1, len(names) + 1)
    own = (doc.get("metadata") or {}).get("units")
    return as_cartesian_path((arr[:, 0], arr[:, 1:], names),
                             units=_agree(own, units, path), source=str(path))


def _agree(own, units, path):
    if own is not None and units is not None and own != units:
        raise InputError(f"the file states its units as {own!r}, but --units {units} was "
                         "given", path=str(path))
    return own or units


def read_cartesian_path(path, *, units=None) -> CartesianPath:
    """The trajectory in ``path`` (see the module docstring) as a :class:`CartesianPath`."""
    from ..io import load_demonstration

    p = Path(path)
    if p.suffix.lower() == ".json":
        return _read_json(p, units)
    if p.suffix.lower() == ".npz" and p.is_file() and _is_model(p):
        from ..learner import TrajectoryLearner

        model = TrajectoryLearner.load(p)
        return as_cartesian_path(model, units=units, source=str(p))
    demo = load_demonstration(p, orientation="quat")
    own = demo.units
    if own is None and p.suffix.lower() == ".npz":
        own = _npz_metadata_units(p)
    return as_cartesian_path((demo.time, demo.data, demo.columns),
                             units=_agree(own, units, p), source=str(p))


def _write_joint_bag(folder, time, data, names, metadata):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    from ._checks import joint_derivatives

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Duration = T["builtin_interfaces/msg/Duration"]
    Point, Traj = (T["trajectory_msgs/msg/JointTrajectoryPoint"],
                   T["trajectory_msgs/msg/JointTrajectory"])
    v, a = joint_derivatives(time, data) if len(time) >= 3 else (np.zeros_like(data),) * 2
    points = []
    for t, q, qd, qdd in zip(time - time[0], data, v, a):
        ns = int(round(float(t) * 1e9))
        points.append(Point(positions=np.asarray(q, dtype=np.float64),
                            velocities=np.asarray(qd, dtype=np.float64),
                            accelerations=np.asarray(qdd, dtype=np.float64),
                            effort=np.zeros(0, dtype=np.float64),
                            time_from_start=Duration(sec=ns // 1_000_000_000,
                                                     nanosec=ns % 1_000_000_000)))
    msg = Traj(header=Header(stamp=Time(sec=0, nanosec=0),
                             frame_id=str(metadata.get("frame_id", "base_link"))),
               joint_names=list(names), points=points)
    with Writer(folder, version=9) as writer:
        writer.set_custom_data("keytraj.metadata", json.dumps(metadata))
        conn = writer.add_connection(JOINT_TOPIC, Traj.__msgtype__, typestore=ts)
        writer.write(conn, 0, ts.serialize_cdr(msg, Traj.__msgtype__))


def write_joint_trajectory(path, joints: JointTrajectory, *, format="csv", metadata=None):
    """Write ``joints`` as CSV or as a ROS 2 bag folder, atomically.

    Parameters
    ----------
    path : str or path-like
    joints : JointTrajectory
    format : {"csv", "rosbag2"}
    metadata : dict, optional
        Stored in the bag's custom data (``keytraj.metadata``); ``frame_id`` names
        the header frame.

    Returns
    -------
    pathlib.Path
    """
    from ..io import write_trajectory
    from ..io._writers import _atomic_bag

    if format not in JOINT_FORMATS:
        raise ValueError(f"format should be one of {', '.join(JOINT_FORMATS)}, got {format!r}.")
    target = Path(path)
    if format == "csv":
        return write_trajectory(target, joints.time, joints.positions, joints.names,
                                format="csv")
    try:
        import rosbags.rosbag2  # noqa: F401
    except ImportError:
        raise InputError("writing ROS 2 bags needs the rosbags package: pip install "
                         "keytraj[ros]", path=str(target)) from None
    _atomic_bag(target, np.asarray(joints.time, dtype=float),
                np.asarray(joints.positions, dtype=float), tuple(joints.names),
                dict(metadata or {}), write=_write_joint_bag)
    return target


def write_summary(path, feasibility, placement=None):
    """Write the JSON summary (``-`` is not handled here: the CLI prints it)."""
    doc = summary_dict(feasibility, placement)
    text = json.dumps(doc, indent=2).encode("utf-8")
    return atomic_write(Path(path), lambda fh: fh.write(text))


def summary_dict(feasibility, placement=None) -> dict:
    """:meth:`Feasibility.to_dict`, with ``placement`` when a base was searched."""
    doc = feasibility.to_dict()
    if placement is not None:
        doc["placement"] = placement.to_dict()
    return doc
