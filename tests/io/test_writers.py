"""keytraj.io.write_trajectory: CSV, JSON and NPZ, read back; atomic replacement; errors."""
import json
import os

import numpy as np
import pytest

from keytraj.io import load_demonstration, write_trajectory


def test_npz_round_trip_through_writer(tmp_path):
    t = np.cumsum(np.random.default_rng(1).uniform(0.001, 0.005, 40))
    data = np.random.default_rng(2).normal(size=(40, 3))
    data[7] = np.nan
    out = write_trajectory(tmp_path / "o.npz", t, data, ("x", "y", "z"), metadata={"k": 3})
    d = load_demonstration(out)
    np.testing.assert_array_equal(d.time, t)
    np.testing.assert_array_equal(d.data, data)
    with np.load(out) as npz:
        meta = json.loads(str(npz["metadata"]))
    assert meta["k"] == 3 and "keytraj_version" in meta


def test_csv_and_json_writers(tmp_path):
    t = np.linspace(0, 1, 12)
    data = np.column_stack([np.sin(t), np.cos(t)])
    out = write_trajectory(tmp_path / "o.csv", t, data, ["x", "y"])
    d = load_demonstration(out)
    np.testing.assert_array_equal(d.data, data)
    np.testing.assert_array_equal(d.time, t)
    assert out.read_text().splitlines()[0] == "t,x,y"
    data[3, 1] = np.nan
    js = write_trajectory(tmp_path / "o.json", t, data, ["x", "y"],
                          metadata={"sources": ["a.csv"], "k": np.int64(4)})
    doc = json.loads(js.read_text())
    assert doc["columns"] == ["t", "x", "y"] and doc["metadata"]["k"] == 4
    assert doc["samples"][3]["y"] is None and doc["samples"][2]["x"] == data[2, 0]


def test_write_is_atomic_and_leaves_old_file_on_failure(tmp_path):
    target = tmp_path / "o.json"
    target.write_text("old")
    with pytest.raises(TypeError, match="JSON-serialisable"):
        write_trajectory(target, np.arange(3.0), np.zeros((3, 1)), ["x"],
                         metadata={"bad": object()})
    assert target.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["o.json"]  # no temporary left behind


def test_writer_argument_errors(tmp_path):
    with pytest.raises(ValueError, match="cannot tell the output format"):
        write_trajectory(tmp_path / "o.xyz", np.arange(3.0), np.zeros((3, 1)), ["x"])
    with pytest.raises(ValueError, match=r"data should have shape .* \(3, 2\)"):
        write_trajectory(tmp_path / "o.csv", np.arange(3.0), np.zeros((3, 1)), ["x", "y"])


def test_csv_is_repr_exact_and_has_no_metadata(tmp_path):
    t = np.array([0.0, 0.1, 1 / 3])
    data = np.array([[np.pi], [np.nan], [-1e-300]])
    out = write_trajectory(tmp_path / "o.CSV", t, data, ["x"], metadata={"k": 3})
    assert out.read_text() == ("t,x\n0.0,3.141592653589793\n0.1,nan\n"
                               "0.3333333333333333,-1e-300\n")


def test_json_document_layout(tmp_path):
    out = write_trajectory(tmp_path / "o.json", [0.0, 0.5], [[1.0, np.nan], [2.0, 3.0]],
                           ("x", "y"), metadata={"keytraj_version": "given", "p": (1, 2),
                                                 "a": np.arange(2), "path": tmp_path,
                                                 "s": {4}, "f": np.float32(0.5)})
    doc = json.loads(out.read_text())
    assert doc == {"format": "keytraj.trajectory", "columns": ["t", "x", "y"],
                   "samples": [{"t": 0.0, "x": 1.0, "y": None}, {"t": 0.5, "x": 2.0, "y": 3.0}],
                   "metadata": {"keytraj_version": "given", "p": [1, 2], "a": [0, 1],
                                "path": str(tmp_path), "s": [4], "f": 0.5}}


def test_version_is_filled_in_only_when_missing(tmp_path):
    from keytraj.io._writers import _version

    out = write_trajectory(tmp_path / "o.npz", [0.0, 1.0], [[1.0], [2.0]], ["x"])
    with np.load(out) as npz:
        assert json.loads(str(npz["metadata"])) == {"keytraj_version": _version()}
        assert list(npz["columns"]) == ["x"] and npz["data"].shape == (2, 1)


@pytest.mark.parametrize("fmt", ["csv", "json", "npz"])
def test_format_argument_overrides_the_extension(tmp_path, fmt):
    out = write_trajectory(tmp_path / "o.dat", np.arange(12.0), np.arange(12.0)[:, None],
                           ["x"], format=fmt)
    if fmt == "json":
        assert json.loads(out.read_text())["columns"] == ["t", "x"]
    else:
        d = load_demonstration(out, format="csv" if fmt == "csv" else "npz")
        np.testing.assert_array_equal(d.data[:, 0], np.arange(12.0))


def test_writer_refusals(tmp_path):
    t, x = np.arange(3.0), np.zeros((3, 1))
    with pytest.raises(ValueError, match="format should be one of csv, json, npz, rosbag2, "
                                         "got 'xls'"):
        write_trajectory(tmp_path / "o.csv", t, x, ["x"], format="xls")
    with pytest.raises(ValueError, match="extension ''"):
        write_trajectory(tmp_path / "o", t, x, ["x"])
    with pytest.raises(ValueError, match=r"distinct and not include 't', got \('t',\)"):
        write_trajectory(tmp_path / "o.csv", t, x, ["t"])
    with pytest.raises(ValueError, match=r"distinct and not include 't', got \('x', 'x'\)"):
        write_trajectory(tmp_path / "o.csv", t, np.zeros((3, 2)), ["x", "x"])
    with pytest.raises(FileNotFoundError, match="the folder .*nope does not exist"):
        write_trajectory(tmp_path / "nope" / "o.csv", t, x, ["x"])
    with pytest.raises(TypeError, match="JSON-serialisable, got object"):
        write_trajectory(tmp_path / "o.csv", t, x, ["x"], metadata={"o": object()})
    assert os.listdir(tmp_path) == []


def test_empty_trajectory_is_written(tmp_path):
    with pytest.raises(ValueError):
        write_trajectory(tmp_path / "o.csv", np.zeros(0), np.zeros((0, 1)), ["x"])
    out = write_trajectory(tmp_path / "o.csv", [0.0], np.zeros((1, 1)), ["x"])
    assert out.read_text() == "t,x\n0.0,0.0\n"


def test_poses_for_the_bag_writer():
    from keytraj.io._writers import _poses

    data = np.array([[1.0, 2.0, 1.0, 2.0, 0.0, 5.0], [3.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    pos, quat = _poses(data, ["x", "qw", "qx", "qy", "qz", "z"])
    np.testing.assert_array_equal(pos, [[1.0, 0.0, 5.0], [3.0, 0.0, 0.0]])
    # normalised; a zero quaternion becomes the identity
    np.testing.assert_allclose(quat, [[2 / 3, 1 / 3, 2 / 3, 0.0], [1.0, 0.0, 0.0, 0.0]],
                               rtol=1e-15)
    # a unit quaternion stays, a short one is scaled up to unit length
    _, quat = _poses(np.array([[1.0, 0.0, 0.0, 0.0], [0.3, 0.4, 0.0, 0.0]]),
                     ["qw", "qx", "qy", "qz"])
    np.testing.assert_allclose(quat, [[1.0, 0.0, 0.0, 0.0], [0.6, 0.8, 0.0, 0.0]], rtol=1e-15)
    pos, quat = _poses(np.array([[1.0, 2.0, 3.0]]), ["y", "z", "w"])
    np.testing.assert_array_equal(pos, [[0.0, 1.0, 2.0]])
    np.testing.assert_array_equal(quat, [[1.0, 0.0, 0.0, 0.0]])
    _, quat = _poses(np.array([[0.0, 0.0, np.pi / 2]]), ["roll", "pitch", "yaw"])
    np.testing.assert_allclose(quat, [[np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)]], atol=1e-15)
