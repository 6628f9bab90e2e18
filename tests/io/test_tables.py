"""keytraj.io: the CSV and text readers, the set loader, units, and the real tool demos."""
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from keytraj._validation import InputError, KeytrajWarning
from keytraj.io import Demonstration, convert_units, load_demonstration, load_demonstrations

TOOL_DEMOS = Path(os.environ.get(
    "KEYTRAJ_CONTOUR_DATA",
    Path(__file__).resolve().parents[3] / "shared" / "data" / "tool-demos" / "contour"))


def _csv(tmp_path, text, name="d.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _table(n=20, header="t,x,y", fmt=None):
    rows = [header] + [f"{k * 0.01},{k},{2 * k}" for k in range(n)]
    return "\n".join(rows) + "\n"


# ----------------------------------------------------------------- readers
def test_csv_with_time_column(tmp_path):
    d = load_demonstration(_csv(tmp_path, _table()))
    assert isinstance(d, Demonstration)
    assert d.columns == ("x", "y")
    np.testing.assert_allclose(d.time, np.arange(20) * 0.01)
    np.testing.assert_allclose(d.data, np.column_stack([np.arange(20), 2 * np.arange(20)]))
    assert d.units is None and d.source.endswith("d.csv")


def test_csv_without_time_uses_rate(tmp_path):
    text = "x,y\n" + "".join(f"{k},{k}\n" for k in range(15))
    p = _csv(tmp_path, text)
    np.testing.assert_allclose(load_demonstration(p).time, np.arange(15) / 100)
    np.testing.assert_allclose(load_demonstration(p, rate=50).time, np.arange(15) / 50)


def test_nan_rows_are_dropouts_and_duplicate_times_allowed(tmp_path):
    lines = ["t,x,y"] + [f"{k // 2 * 0.01},{k},{k}" for k in range(20)]
    lines[4] = "0.01,,"
    lines[9] = "0.04,nan,NaN"
    d = load_demonstration(_csv(tmp_path, "\n".join(lines)))
    assert np.isnan(d.data[[3, 8]]).all() and np.isfinite(d.data[[0, 1, 2, 4]]).all()


def test_whitespace_text_with_quaternion_columns_any_order(tmp_path):
    rng = np.random.default_rng(0)
    rot = Rotation.from_euler("xyz", np.column_stack([np.linspace(0, 0.5, 30),
                                                      np.linspace(0, 0.3, 30),
                                                      np.linspace(3.0, 3.4, 30)]))
    q = rot.as_quat()  # x y z w
    q[rng.random(30) < 0.5] *= -1
    lines = ["time  x y z qx qy qz qw  force"]
    for k in range(30):
        lines.append(" ".join(repr(float(v)) for v in [k * 0.003, 1.0, 2.0, 3.0, *q[k], 9.0]))
    p = tmp_path / "d.dat"
    p.write_text("\n".join(lines) + "\n")
    d = load_demonstration(p)
    assert d.columns == ("x", "y", "z", "roll", "pitch", "yaw", "force")
    want = np.unwrap(rot.as_euler("xyz"), axis=0)
    np.testing.assert_allclose(d.data[:, 3:6], want, atol=1e-9)
    dq = load_demonstration(p, orientation="quat")
    assert dq.columns == ("x", "y", "z", "qw", "qx", "qy", "qz", "force")
    quat = dq.data[:, 3:7]
    assert np.all(np.sum(quat[1:] * quat[:-1], axis=1) > 0)
    np.testing.assert_allclose(np.abs(np.sum(quat * rot.as_quat(scalar_first=True), axis=1)),
                               1.0, atol=1e-12)


def test_tool_pose_layout_keeps_only_pose(tmp_path):
    head = ("TimeStamp " + " ".join(f"read_tf.outport_pose.{i}" for i in range(7))
            + " jr3.force.x jr3.torque.z")
    lines = [head] + [f"{k * 0.002} {k} 0 0 1 0 0 0 5 6" for k in range(12)]
    p = tmp_path / "demo.txt"
    p.write_text("\n".join(lines))
    d = load_demonstration(p)
    assert d.columns == ("x", "y", "z", "roll", "pitch", "yaw") and d.units == "m"
    np.testing.assert_allclose(d.data[:, 3:], 0, atol=1e-12)
    assert load_demonstration(p, units="mm").data[5, 0] == pytest.approx(5000)


def test_convert_units(tmp_path):
    d = Demonstration(np.arange(3.0), np.array([[1.0, 2.0, 0.5]] * 3), ("x", "roll", "y"),
                      "s", "m")
    mm = convert_units(d, "mm")
    np.testing.assert_allclose(mm.data[0], [1000, 2.0, 500])
    assert mm.units == "mm" and d.data[0, 0] == 1.0
    np.testing.assert_allclose(convert_units(mm, "m").data, d.data)
    with pytest.raises(InputError, match="units of the file are unknown"):
        convert_units(Demonstration(d.time, d.data, d.columns, "s"), "m")


# ----------------------------------------------------------------- errors
@pytest.mark.parametrize("text, match", [
    ("", "file is empty"),
    ("\n\n", "file is empty"),
    ("1,2,3\n4,5,6\n", r"no header: the first row \(line 1\) is numeric"),
    (_table().replace("0.05,5,10", "0.05,5,abc"), r"non-numeric value 'abc' at line 7, column 'y'"),
    (_table().replace("0.05,5,10", "0.05,5"), "line 7 has 2 fields, expected 3"),
    (_table().replace("0.05,5,10", "0.01,5,10"), r"time goes backwards at line 7 \(t=0.01"),
    (_table().replace("0.05,5,10", "0.05,inf,10"), r"inf value at line 7, column 'x'"),
    (_table(n=9), "too short to use: 9 valid samples"),
    ("t,x\n" + "".join(f"{k},nan\n" for k in range(12)), "too short to use: 0 valid"),
    ("t,x,qw,qx\n" + "".join(f"{k},1,1,0\n" for k in range(12)),
     "incomplete quaternion: found qw, qx but not qy, qz"),
    ("t,qw,qx,qy,qz\n" + "".join(f"{k},{0 if k == 4 else 1},0,0,0\n" for k in range(12)),
     "quaternion of zero norm at line 6"),
])
def test_csv_errors(tmp_path, text, match):
    p = _csv(tmp_path, text)
    with pytest.raises(InputError, match=match) as err:
        load_demonstration(p)
    assert err.value.path == str(p) and "\n" not in str(err.value)


def test_file_errors(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_demonstration(tmp_path / "missing.csv")
    with pytest.raises(InputError, match="is a directory, expected"):
        load_demonstration(tmp_path)
    with pytest.raises(InputError, match="is a directory, expected a file"):
        load_demonstration(tmp_path, format="csv")
    with pytest.raises(InputError, match="unknown file type '.xyz'"):
        load_demonstration(_csv(tmp_path, "a", "d.xyz"))
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a readable .npz"):
        load_demonstration(bad)
    np.savez(tmp_path / "m.npz", time=np.arange(12.0))
    with pytest.raises(InputError, match="missing array.*data, columns"):
        load_demonstration(tmp_path / "m.npz")


def test_load_demonstrations_checks_set(tmp_path):
    a = _csv(tmp_path, _table(), "a.csv")
    b = _csv(tmp_path, _table(header="t,x,z"), "b.csv")
    with pytest.raises(InputError, match="at least 2 demonstrations to learn from, got 1"):
        load_demonstrations([a])
    with pytest.raises(InputError, match=r"columns \(x, z\) differ"):
        load_demonstrations([a, b])
    demos = load_demonstrations([a, a], rate=10)
    assert len(demos) == 2 and demos[0].columns == demos[1].columns


def test_argument_errors(tmp_path):
    p = _csv(tmp_path, _table())
    with pytest.raises(ValueError, match="orientation should be 'rpy' or 'quat', got 'euler'"):
        load_demonstration(p, orientation="euler")
    with pytest.raises(ValueError, match="format should be one of"):
        load_demonstration(p, format="xls")
    with pytest.raises(ValueError, match="rate=0.0 should be > 0"):
        load_demonstration(_csv(tmp_path, "x\n" + "1\n" * 12, "r.csv"), rate=0)


# ----------------------------------------------------------------- real data
@pytest.mark.skipif(not TOOL_DEMOS.is_dir(),
                    reason=f"real contour demonstrations not found in {TOOL_DEMOS} (set "
                           "KEYTRAJ_CONTOUR_DATA to the folder holding data_demo_*.dat)")
def test_real_contour_demos_load_irregular_and_continuous():
    paths = [TOOL_DEMOS / f"data_demo_{c}_{i}.dat" for c in "cdef" for i in (1, 2)]
    # d_* and f_* hold the tool near pitch = +-90 deg: the gimbal-lock warning is expected
    with pytest.warns(KeytrajWarning, match="gimbal lock"):
        demos = load_demonstrations(paths)
    for d in demos:
        assert d.columns == ("x", "y", "z", "roll", "pitch", "yaw") and d.units == "m"
        assert 2200 <= d.n_samples <= 3200 and 4.5 <= d.time[-1] <= 7.5
        steps = np.diff(d.time)
        assert steps.min() >= 0 and np.ptp(steps) > 0.1 * np.median(steps)  # irregular
        assert np.abs(np.diff(d.data[:, 3:], axis=0)).max() < 1.0
    for d in load_demonstrations(paths, orientation="quat"):
        q = d.data[:, 3:]
        assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)
        assert np.abs(np.diff(q, axis=0)).max() < 0.5


@pytest.mark.parametrize("end", ["\n", "\r\n", "\r"])
def test_lines_are_bounded_before_parsing(tmp_path, end):
    """A row per line at most: \\r\\n counts once, a lone \\r once (old Mac)."""
    text = end.join(["t,x"] + [f"{k * 0.01},{k}" for k in range(12)]) + end    # 13 lines
    p = tmp_path / "a.csv"
    p.write_bytes(text.encode())
    assert load_demonstration(p, max_frames=13).n_samples == 12
    with pytest.raises(InputError, match="13 lines is more than the limit of 12"):
        load_demonstration(p, max_frames=12)


def test_fast_and_slow_paths_read_the_same(tmp_path):
    rows = "".join(f"{k * 0.01},{k * 1.5},{-k}\n" for k in range(15))
    fast = _csv(tmp_path, "t,x,y\n" + rows, "fast.csv")
    slow = _csv(tmp_path, "# a comment\nt,x,y\n" + rows, "slow.csv")
    a, b = load_demonstration(fast), load_demonstration(slow)
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.time, b.time)
    # line numbers of the slow path count the comment
    bad = _csv(tmp_path, "# c\nt,x,y\n" + rows.replace("0.03,4.5,-3", "0.03,4.5,z"), "b.csv")
    with pytest.raises(InputError, match="non-numeric value 'z' at line 6, column 'y'"):
        load_demonstration(bad)
    bad = _csv(tmp_path, "t,x,y\n" + rows.replace("0.03,4.5,-3", "0.03,4.5,z"), "c.csv")
    with pytest.raises(InputError, match="non-numeric value 'z' at line 5, column 'y'"):
        load_demonstration(bad)


def test_text_file_refusals(tmp_path):
    p = tmp_path / "a.csv"
    p.write_bytes(b"t,x\n0,1\x00\n")
    with pytest.raises(InputError, match=r"not a text file \(contains NUL bytes\)"):
        load_demonstration(p)
    p.write_bytes(b"t,x\n0,\xff\n")
    with pytest.raises(InputError, match=r"not a text file \(cannot decode as UTF-8\)"):
        load_demonstration(p)
    p.write_bytes(b"\xef\xbb\xbft,x\n" + b"".join(b"%d,%d\n" % (k, k) for k in range(12)))
    assert load_demonstration(p).columns == ("x",)           # a UTF-8 BOM is fine
    p.write_text("t,,x\n" + "".join(f"{k},1,{k}\n" for k in range(12)))
    with pytest.raises(InputError, match=r"empty column name at position 2 of the header "
                                         r"\(line 1\)"):
        load_demonstration(p)
    p.write_text("t,x\n")
    with pytest.raises(InputError, match="too short to use: a header but no data rows"):
        load_demonstration(p)


def test_the_common_case_takes_the_fast_path(tmp_path, monkeypatch):
    from keytraj.io import _table

    def no_slow_path(*args):
        raise AssertionError("the slow path was taken")

    monkeypatch.setattr(_table, "_split", no_slow_path)
    for text, name in (("t,x,y\n" + "".join(f"{k},{k},1\n" for k in range(12)), "a.csv"),
                       ("t x y\n" + "".join(f"{k} {k} 1\n" for k in range(12)), "a.dat")):
        assert load_demonstration(_csv(tmp_path, text, name)).n_samples == 12


@pytest.mark.parametrize("suffix, sep", [(".csv", ","), (".dat", " ")])
def test_blank_lines_keep_the_line_numbers(tmp_path, suffix, sep):
    """A blank line in the body: the slow path, whose messages count it."""
    rows = [sep.join(map(str, (k * 0.01, k))) for k in range(12)]
    rows[8] = sep.join(("0.01", "8"))                      # time goes back on line 11
    text = "t" + sep + "x\n" + "\n".join(rows[:5]) + "\n\n" + "\n".join(rows[5:]) + "\n"
    p = tmp_path / f"a{suffix}"
    p.write_text(text)
    with pytest.raises(InputError, match=r"time goes backwards at line 11 "):
        load_demonstration(p)
