"""keytraj.io: the checks every reader shares (finalize), the column rules, the loader's
choices and limits, each pinned at and beside its boundary."""
import numpy as np
import pytest

from keytraj._validation import InputError
from keytraj.io import Demonstration, convert_units, guess_format, load_demonstration
from keytraj.io import load_demonstrations
from keytraj.io._demonstration import MAX_ABS_TIME, MAX_ABS_VALUE, MIN_SAMPLES, finalize


def _rows(n, x=None):
    t = np.arange(n) * 0.01
    X = np.c_[np.arange(n, dtype=float), np.zeros(n)] if x is None else x
    return t, X


# ------------------------------------------------------------------ finalize
def test_minimum_number_of_valid_samples():
    t, X = _rows(MIN_SAMPLES)
    assert finalize(t, X, ("x", "y"), "s").n_samples == MIN_SAMPLES
    X = X.copy()
    X[3, 1] = np.nan                 # a dropout row: 9 valid of 10
    with pytest.raises(InputError) as err:
        finalize(t, X, ("x", "y"), "s")
    assert str(err.value) == "s: too short to use: 9 valid samples (of 10), need at least 10"
    t, X = _rows(MIN_SAMPLES + 1)
    X[3, 1] = np.nan
    d = finalize(t, X, ("x", "y"), "s")
    assert np.isnan(d.data[3, 1]) and d.n_samples == MIN_SAMPLES + 1 and d.n_dims == 2


def test_largest_value_and_time():
    t, X = _rows(12)
    X = X.copy()
    X[4, 0] = MAX_ABS_VALUE
    X[5, 1] = -MAX_ABS_VALUE
    finalize(t, X, ("x", "y"), "s")
    X[4, 0] = np.nextafter(MAX_ABS_VALUE, np.inf)
    X[9, 1] = -2e100
    with pytest.raises(InputError, match=r"value 1e\+100 at sample 4, column 'x' is out of "
                                         r"range \(\|value\| > 1e\+100\)"):
        finalize(t, X, ("x", "y"), "s")
    t2 = t + MAX_ABS_TIME - t[-1]
    assert finalize(t2, _rows(12)[1], ("x", "y"), "s").time[-1] == MAX_ABS_TIME
    t2[-1] = np.nextafter(MAX_ABS_TIME, np.inf)
    with pytest.raises(InputError, match=r"time 1e\+12 at sample 11 is out of range "
                                         r"\(\|t\| > 1e\+12 s\)"):
        finalize(t2, _rows(12)[1], ("x", "y"), "s")
    t2[-2:] = [2e12, 3e12]                         # the first of two is named
    with pytest.raises(InputError, match=r"time 2e\+12 at sample 10 is out of range"):
        finalize(t2, _rows(12)[1], ("x", "y"), "s")


def test_time_may_repeat_but_not_go_back():
    t, X = _rows(12)
    t = t.copy()
    t[5] = t[4]
    assert finalize(t, X, ("x", "y"), "s").time[5] == t[4]
    t[5] = t[4] - 0.005
    t[9] = 0.0
    with pytest.raises(InputError) as err:
        finalize(t, X, ("x", "y"), "s", line_numbers=np.arange(2, 14))
    assert str(err.value) == "s: time goes backwards at line 7 (t=0.035 after t=0.04)"
    t[5] = np.nan
    with pytest.raises(InputError, match="time is nan at sample 5"):
        finalize(t, X, ("x", "y"), "s")


def test_finalize_refusals():
    t, X = _rows(12)
    with pytest.raises(InputError, match=r"inconsistent shapes: time \(11,\), data \(12, 2\), "
                                         "2 column names"):
        finalize(t[:-1], X, ("x", "y"), "s")
    with pytest.raises(InputError, match="inconsistent shapes"):
        finalize(t, X, ("x",), "s")
    with pytest.raises(InputError, match="duplicate column names: x"):
        finalize(t, X, ("x", "x"), "s")
    with pytest.raises(InputError, match=r"no data columns \(only a time column\)"):
        finalize(t, np.zeros((12, 0)), (), "s")
    X = X.copy()
    X[2, 1] = -np.inf
    with pytest.raises(InputError, match="inf value at line 9, column 'y'"):
        finalize(t, X, ("x", "y"), "s", line_numbers=np.arange(7, 19))


def test_demonstration_accessors():
    t, X = _rows(12)
    d = finalize(t, X, ("x", "y"), "s", "mm")
    np.testing.assert_array_equal(d.column("y"), X[:, 1])
    with pytest.raises(KeyError, match=r"column 'z' not in \('x', 'y'\)"):
        d.column("z")
    assert d.units == "mm" and d.source == "s"


def test_convert_units_factors_and_refusals():
    d = Demonstration(np.arange(2.0), np.array([[1.0, 2.0, 3.0, 0.5]] * 2),
                      ("x", "y", "z", "roll"), "s", "mm")
    m = convert_units(d, "m")
    np.testing.assert_array_equal(m.data[0], [0.001, 0.002, 0.003, 0.5])
    assert convert_units(d, "mm").data is not d.data            # always a copy
    np.testing.assert_array_equal(convert_units(d, "mm").data, d.data)
    with pytest.raises(ValueError, match="to should be 'mm' or 'm', got 'cm'"):
        convert_units(d, "cm")
    with pytest.raises(ValueError, match="units should be 'mm', 'm' or None, got 'km'"):
        load_demonstration("any.csv", units="km")


# ------------------------------------------------------------------- columns
def _csv(tmp_path, header, rows, name="d.csv"):
    p = tmp_path / name
    p.write_text(header + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return p


@pytest.mark.parametrize("name", ["t", "T", "time", "Time", "TIMESTAMP", "timestamp"])
def test_time_column_names(tmp_path, name):
    rows = [(k * 0.5, k) for k in range(12)]
    d = load_demonstration(_csv(tmp_path, f"{name},x", rows))
    assert d.columns == ("x",)
    np.testing.assert_array_equal(d.time, np.arange(12) * 0.5)


def test_several_time_columns_are_refused(tmp_path):
    rows = [(k, k, k) for k in range(12)]
    with pytest.raises(InputError, match="several time columns: t, Time; keep one"):
        load_demonstration(_csv(tmp_path, "t,Time,x", rows))


def test_other_columns_keep_their_order_and_the_quaternion_takes_the_first_place(tmp_path):
    rows = [(k * 0.01, 1, 0, 0, 0, k, 7) for k in range(12)]
    d = load_demonstration(_csv(tmp_path, "t,QX,qw,qy,qz,x,force", rows), orientation="quat")
    assert d.columns == ("qw", "qx", "qy", "qz", "x", "force")
    # QX (first in the file) is 1: after reordering to w, x, y, z it is the x part
    np.testing.assert_allclose(d.data[0, :4], [0.0, 1.0, 0.0, 0.0])
    np.testing.assert_array_equal(d.data[:, 4], np.arange(12))


def test_pose_layout_needs_all_seven_of_one_prefix(tmp_path):
    head = ",".join(["t"] + [f"a.pose.{i}" for i in range(6)] + ["b.pose.6"])
    rows = [(k * 0.01, k, 0, 0, 1, 0, 0, 0) for k in range(12)]
    d = load_demonstration(_csv(tmp_path, head, rows))       # no complete layout: plain columns
    assert d.columns == tuple(f"a.pose.{i}" for i in range(6)) + ("b.pose.6",)
    assert d.units is None
    head = ",".join(["t"] + [f"tool_pose.{i}" for i in range(7)])
    d = load_demonstration(_csv(tmp_path, head, rows, "p.csv"))
    assert d.columns == ("x", "y", "z", "roll", "pitch", "yaw") and d.units == "m"


# -------------------------------------------------------------------- loader
@pytest.mark.parametrize("name, fmt", [("a.CSV", "csv"), ("a.Dat", "text"), ("a.txt", "text"),
                                       ("a.NPZ", "npz"), ("a.c3d", "c3d"), ("a.bag", "rosbag"),
                                       ("a.db3", "rosbag"), ("a.mcap", "rosbag")])
def test_guess_format(name, fmt):
    assert guess_format(name) == fmt


def test_guess_format_folders(tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "metadata.yaml").write_text("x")
    assert guess_format(tmp_path / "bag") == "rosbag"
    with pytest.raises(InputError, match="is a directory, expected a demonstration file"):
        guess_format(tmp_path)
    with pytest.raises(InputError, match=r"unknown file type '\(no extension\)'"):
        guess_format(tmp_path / "README")


def test_empty_file(tmp_path):
    (tmp_path / "e.csv").write_bytes(b"")
    with pytest.raises(InputError, match="file is empty"):
        load_demonstration(tmp_path / "e.csv")


def test_units_declared_or_converted(tmp_path):
    p = _csv(tmp_path, "t,x", [(k * 0.01, k) for k in range(12)])
    assert load_demonstration(p).units is None
    d = load_demonstration(p, units="mm")                   # declared, not converted
    assert d.units == "mm" and d.data[5, 0] == 5.0
    head = ",".join(["t"] + [f"tool_pose.{i}" for i in range(7)])
    q = _csv(tmp_path, head, [(k * 0.01, k, 0, 0, 1, 0, 0, 0) for k in range(12)], "q.csv")
    assert load_demonstration(q, units="mm").data[5, 0] == 5000.0   # stated "m": converted


def test_frames_of_all_files_together_are_bounded(tmp_path):
    a = _csv(tmp_path, "t,x", [(k * 0.01, k) for k in range(12)], "a.csv")
    b = _csv(tmp_path, "t,x", [(k * 0.01, k) for k in range(13)], "b.csv")
    assert len(load_demonstrations([a, b], max_frames=25)) == 2
    with pytest.raises(InputError) as err:
        load_demonstrations([a, b], max_frames=24)
    assert str(err.value).startswith(f"{b}: 25 frames in this and the files before it is more "
                                     "than the limit of 24")


def test_units_of_a_set_must_agree(tmp_path):
    a = _csv(tmp_path, "t,x", [(k * 0.01, k) for k in range(12)], "a.csv")
    np.savez(tmp_path / "b.npz", data=np.zeros((12, 1)), columns=np.array(["x"]),
             units=np.array("m"))
    np.savez(tmp_path / "c.npz", data=np.zeros((12, 1)), columns=np.array(["x"]),
             units=np.array("mm"))
    assert len(load_demonstrations([a, tmp_path / "b.npz"])) == 2    # unknown + m: fine
    with pytest.raises(InputError, match=r"units 'mm' differ from 'm' in .*b\.npz; pass units= "
                                         "to convert"):
        load_demonstrations([tmp_path / "b.npz", tmp_path / "c.npz"])
    got = load_demonstrations([tmp_path / "b.npz", tmp_path / "c.npz"], units="m")
    assert [d.units for d in got] == ["m", "m"]
