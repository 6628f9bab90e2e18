"""Tests for the ROS bag reader and the ROS 2 bag writer (bags written with rosbags in tmp_path)."""
import json
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from keytraj._validation import InputError
from keytraj.io import load_demonstration, write_trajectory

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from ruamel.yaml import YAML  # noqa: E402  (a rosbags dependency)

N = 15
_TS1 = get_typestore(Stores.ROS1_NOETIC)
_TS2 = get_typestore(Stores.ROS2_HUMBLE)
TIMES = 3.0 + np.cumsum(np.random.default_rng(0).uniform(0.005, 0.02, N))
POS = np.random.default_rng(1).normal(size=(N, 3))
ROT = Rotation.from_euler("xyz", np.column_stack([np.linspace(0, 0.5, N), np.linspace(0, 0.2, N),
                                                  np.linspace(2.9, 3.6, N)]))


def _msgs(ts, kind, n=N):
    T = ts.types
    out = []
    for k in range(n):
        sec, ns = int(TIMES[k]), int(round((TIMES[k] % 1) * 1e9))
        stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=ns)
        extra = {"seq": k} if ts is _TS1 else {}
        header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="world", **extra)
        x, y, z, w = ROT[k].as_quat()
        quat = T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)
        if kind == "pose":
            pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](*POS[k]),
                                               orientation=quat)
            msg = T["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)
        else:
            def tf(child, off):
                transform = T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](*(POS[k] + off)), rotation=quat)
                return T["geometry_msgs/msg/TransformStamped"](
                    header=header, child_frame_id=child, transform=transform)
            msg = T["tf2_msgs/msg/TFMessage"](transforms=[tf("tool", 0.0), tf("other", 5.0)])
        out.append((int(TIMES[k] * 1e9), msg))
    return out


def _write_ros2(path, kind="pose", topic="/tool", n=N, storage=StoragePlugin.SQLITE3):
    ts = _TS2
    msgs = _msgs(ts, kind, n)
    with Writer2(path, version=9, storage_plugin=storage) as w:
        c = w.add_connection(topic, msgs[0][1].__msgtype__, typestore=ts)
        w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        for t, m in msgs:
            w.write(c, t, ts.serialize_cdr(m, m.__msgtype__))
    return path


def _write_ros1(path, kind="pose", topic="/tool"):
    ts = _TS1
    msgs = _msgs(ts, kind)
    with Writer1(path) as w:
        c = w.add_connection(topic, msgs[0][1].__msgtype__, typestore=ts)
        for t, m in msgs:
            w.write(c, t, ts.serialize_ros1(m, m.__msgtype__))
    return path


def _check(d, offset=0.0):
    assert d.columns == ("x", "y", "z", "roll", "pitch", "yaw") and d.units == "m"
    np.testing.assert_allclose(d.time, TIMES - TIMES[0], atol=2e-9)
    np.testing.assert_allclose(d.data[:, :3], POS + offset, atol=1e-12)
    np.testing.assert_allclose(d.data[:, 3:], np.unwrap(ROT.as_euler("xyz"), axis=0), atol=1e-9)


def test_ros2_pose_bag_sqlite_and_mcap(tmp_path):
    _check(load_demonstration(_write_ros2(tmp_path / "b2", topic="/tool")))
    bag = _write_ros2(tmp_path / "m2", storage=StoragePlugin.MCAP)
    _check(load_demonstration(bag, topic="/tool"))
    _check(load_demonstration(next(bag.glob("*.mcap"))))  # the storage file names its folder


def test_ros1_bag_and_tf_frames(tmp_path):
    _check(load_demonstration(_write_ros1(tmp_path / "a.bag")))
    tfbag = _write_ros2(tmp_path / "tf", kind="tf", topic="/tf")  # noetic store lacks tf2_msgs
    _check(load_demonstration(tfbag, topic="/tf", frame="tool"))
    _check(load_demonstration(tfbag, frame="other"), offset=5.0)
    with pytest.raises(InputError, match="2 child frames on '/tf', pass frame= one of: other, "
                                         "tool"):
        load_demonstration(tfbag)
    with pytest.raises(InputError, match="no transform to child frame 'cam'"):
        load_demonstration(tfbag, frame="cam")


def test_bag_errors(tmp_path, monkeypatch):
    bag = _write_ros2(tmp_path / "b")
    with pytest.raises(InputError, match=r"no topic '/pose' in the bag; topics are: /chatter "
                                         r"\(std_msgs/msg/String\), /tool"):
        load_demonstration(bag, topic="/pose")
    with pytest.raises(InputError, match="carries std_msgs/msg/String"):
        load_demonstration(bag, topic="/chatter")
    short = _write_ros2(tmp_path / "s", n=6)
    with pytest.raises(InputError, match="too short to use: topic '/tool' has 6 messages"):
        load_demonstration(short)
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\n" + b"\0" * 50)
    with pytest.raises(InputError, match="not a readable ROS bag"):
        load_demonstration(junk)
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    with pytest.raises(InputError, match=r"reading ROS bags needs the ros extra \(rosbags is not "
                                         r"installed\): pip install 'keytraj\[ros\]'"):
        load_demonstration(bag)


def test_write_rosbag2_round_trip_and_path_message(tmp_path):
    rpy = np.unwrap(ROT.as_euler("xyz"), axis=0)
    data = np.column_stack([POS, rpy])
    cols = ("x", "y", "z", "roll", "pitch", "yaw")
    t = TIMES - TIMES[0]
    out = write_trajectory(tmp_path / "out_bag", t, data, cols, format="rosbag2",
                           metadata={"k": 5})
    d = load_demonstration(out, topic="/keytraj/trajectory")
    np.testing.assert_allclose(d.time, t, atol=2e-9)
    np.testing.assert_allclose(d.data, data, atol=1e-9)
    from rosbags.highlevel import AnyReader
    with AnyReader([out]) as reader:
        conns = [c for c in reader.connections if c.topic == "/keytraj/path"]
        (msg,) = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conns)]
        assert len(msg.poses) == N and msg.poses[3].pose.position.x == POS[3, 0]
    info = YAML(typ="safe").load((out / "metadata.yaml").read_text())
    custom = info["rosbag2_bagfile_information"]["custom_data"]
    assert json.loads(custom["keytraj.metadata"])["k"] == 5
    # overwrite an existing bag atomically; a non-bag folder is never replaced
    out2 = write_trajectory(out, t, data[:, :3] + 1, ("x", "y", "z"), format="rosbag2")
    d2 = load_demonstration(out2)
    np.testing.assert_allclose(d2.data[:, :3], POS + 1, atol=1e-12)
    np.testing.assert_allclose(d2.data[:, 3:], 0, atol=1e-12)  # identity orientation
    (tmp_path / "keep").mkdir()
    with pytest.raises(FileExistsError, match="not a ROS 2 bag folder"):
        write_trajectory(tmp_path / "keep", t, data, cols, format="rosbag2")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep", "out_bag"]


def test_written_bag_stamps_frames_and_path(tmp_path):
    """Header stamps split into seconds and nanoseconds, the record times, the frame id
    from the metadata, and the Path message at the last pose's stamp."""
    from rosbags.highlevel import AnyReader

    t = np.array([0.0, 0.25, 1.5, 2.000000001, 3.75])
    data = np.column_stack([t, 2 * t, np.zeros(5)])
    out = write_trajectory(tmp_path / "bag", t + 7.0, data, ("x", "y", "z"), format="rosbag2",
                           metadata={"frame_id": "tool0"})
    with AnyReader([out]) as reader:
        by_topic = {}
        for c, stamp, raw in reader.messages():
            by_topic.setdefault(c.topic, []).append((stamp, reader.deserialize(raw, c.msgtype)))
    poses = by_topic["/keytraj/trajectory"]
    want_ns = np.round((t + 7.0) * 1e9).astype(np.int64)
    assert [s for s, _ in poses] == want_ns.tolist()
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in poses] == [
        (int(n // 10 ** 9), int(n % 10 ** 9)) for n in want_ns]
    assert poses[3][1].header.stamp.sec == 9 and poses[3][1].header.stamp.nanosec == 1
    assert {m.header.frame_id for _, m in poses} == {"tool0"}
    ((stamp, path),) = by_topic["/keytraj/path"]
    assert stamp == want_ns[-1] and path.header.stamp.sec == 10
    assert path.header.stamp.nanosec == 750_000_000 and path.header.frame_id == "tool0"
    assert [p.pose.position.y for p in path.poses] == (2 * t).tolist()


def test_negative_stamps_split_by_floor_division(tmp_path):
    """-1.5 s is sec = -2 and nanosec = 500000000 (nanosec is unsigned in ROS)."""
    from rosbags.highlevel import AnyReader

    t = np.array([-1.5, -0.25, 0.5])
    out = write_trajectory(tmp_path / "bag", t, np.zeros((3, 1)), ["x"], format="rosbag2")
    with AnyReader([out]) as reader:
        conns = [c for c in reader.connections if c.topic == "/keytraj/trajectory"]
        stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in
                  (reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conns))]
    assert stamps == [(-2, 500_000_000), (-1, 750_000_000), (0, 500_000_000)]
