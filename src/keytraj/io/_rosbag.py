"""Reader for ROS bags (through the optional ``rosbags`` package; no ROS install needed).

Accepted paths: a ROS 1 ``.bag`` file, a ROS 2 bag folder (with
``metadata.yaml``), or the ``.db3`` / ``.mcap`` file inside one (its folder is
read).  ``topic`` names the topic to read (default: the only topic of a
supported type).  Supported message types:

* ``geometry_msgs/msg/PoseStamped``: ``pose.position`` and ``pose.orientation``;
* ``geometry_msgs/msg/TransformStamped``: ``transform.translation`` and ``.rotation``;
* ``tf2_msgs/msg/TFMessage``: the transforms whose ``child_frame_id`` is
  ``frame`` (default: the only child frame on the topic).

Time is the header stamp in seconds relative to the first sample; if every
stamp is zero (never set) the bag's record timestamps are used instead.
Columns are ``x, y, z`` plus orientation (``roll, pitch, yaw`` or ``qw..qz``);
units are metres (REP 103).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .._runtime.extras import require
from .._validation import InputError, check_frames, resolve_max_frames
from ._columns import quaternion_block
from ._demonstration import MIN_SAMPLES, finalize

__all__ = ["read_rosbag", "POSE_TYPES"]

POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TransformStamped",
              "tf2_msgs/msg/TFMessage")


def _import_rosbags(path):
    highlevel = require("rosbags.highlevel", "ros", "reading ROS bags", path=path)
    typesys = require("rosbags.typesys", "ros", "reading ROS bags", path=path)
    return highlevel.AnyReader, typesys.Stores, typesys.get_typestore


def _bag_path(path):
    p = Path(path)
    if p.is_file() and p.suffix in (".db3", ".mcap"):
        return p.parent
    return p


def _stamp(header):
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _pose_row(msgtype, msg, frame):
    """Return a list of ``(stamp_ns, [x, y, z, qw, qx, qy, qz])`` found in ``msg``."""
    if msgtype == "geometry_msgs/msg/PoseStamped":
        p, q = msg.pose.position, msg.pose.orientation
        return [(_stamp(msg.header), [p.x, p.y, p.z, q.w, q.x, q.y, q.z])]
    if msgtype == "geometry_msgs/msg/TransformStamped":
        msgs = [msg]
    else:
        msgs = [m for m in msg.transforms if m.child_frame_id == frame]
    out = []
    for m in msgs:
        p, q = m.transform.translation, m.transform.rotation
        out.append((_stamp(m.header), [p.x, p.y, p.z, q.w, q.x, q.y, q.z]))
    return out


def read_rosbag(path, *, topic=None, frame=None, orientation="rpy", max_frames=None):
    """Read one pose topic of a ROS bag; see the module docstring."""
    AnyReader, Stores, get_typestore = _import_rosbags(path)
    bag = _bag_path(path)
    is1 = bag.suffix == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if is1 else Stores.ROS2_HUMBLE)
    try:
        with AnyReader([bag], default_typestore=store) as reader:
            topics = {c.topic: c.msgtype for c in reader.connections}
            listing = ", ".join(f"{t} ({m})" for t, m in sorted(topics.items())) or "none"
            if topic is None:
                usable = sorted(t for t, m in topics.items() if m in POSE_TYPES)
                if len(usable) != 1:
                    raise InputError(f"{len(usable)} pose topics in the bag, pass topic= one "
                                     f"of: {listing}", path=path)
                topic = usable[0]
            if topic not in topics:
                raise InputError(f"no topic {topic!r} in the bag; topics are: {listing}",
                                 path=path)
            msgtype = topics[topic]
            if msgtype not in POSE_TYPES:
                raise InputError(f"topic {topic!r} carries {msgtype}, expected one of "
                                 f"{', '.join(POSE_TYPES)}", path=path)
            conns = [c for c in reader.connections if c.topic == topic]
            check_frames(sum(int(c.msgcount or 0) for c in conns),
                         resolve_max_frames(max_frames), path, "messages")
            decoded = [(ts, reader.deserialize(raw, c.msgtype))
                       for c, ts, raw in reader.messages(connections=conns)]
    except InputError:
        raise
    except MemoryError:
        raise InputError("out of memory reading the ROS bag", path=path) from None
    except Exception as err:  # rosbags raises several reader/serde error classes
        text = " ".join(str(err).split()) or "corrupt"  # YAML errors span lines: one line
        text = text if len(text) <= 200 else text[:197] + "..."
        raise InputError(f"not a readable ROS bag ({type(err).__name__}: {text})",
                         path=path) from None

    if msgtype == "tf2_msgs/msg/TFMessage":
        children = sorted({m.child_frame_id for _, msg in decoded for m in msg.transforms})
        if frame is None:
            if len(children) != 1:
                raise InputError(f"{len(children)} child frames on {topic!r}, pass frame= one "
                                 f"of: {', '.join(children) or 'none'}", path=path)
            frame = children[0]
        elif frame not in children:
            raise InputError(f"no transform to child frame {frame!r} on {topic!r}; child "
                             f"frames are: {', '.join(children) or 'none'}", path=path)
    rows, log_ns = [], []
    for ts, msg in decoded:
        for stamp, row in _pose_row(msgtype, msg, frame):
            rows.append((stamp, row))
            log_ns.append(ts)
    if len(rows) < MIN_SAMPLES:
        what = f"frame {frame!r} on {topic!r}" if frame is not None else f"topic {topic!r}"
        raise InputError(f"too short to use: {what} has {len(rows)} messages, need at least "
                         f"{MIN_SAMPLES}", path=path)
    stamps = np.array([s for s, _ in rows], dtype=np.int64)
    if not stamps.any():
        stamps = np.asarray(log_ns, dtype=np.int64)
    time = (stamps - stamps[0]) * 1e-9
    values = np.array([r for _, r in rows], dtype=float)
    block, names = quaternion_block(values[:, 3:7], orientation=orientation, path=path)
    return finalize(time, np.column_stack([values[:, :3], block]),
                    ("x", "y", "z") + tuple(names), path, "m")
