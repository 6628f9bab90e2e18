"""keytraj.io._npz: the .npz demonstration reader, each array check beside the accepted case."""
import numpy as np
import pytest

from keytraj._validation import InputError
from keytraj.io import load_demonstration

N = 12


def _npz(tmp_path, name="d.npz", **arrays):
    base = {"data": np.arange(2.0 * N).reshape(N, 2), "columns": np.array(["x", "y"])}
    base.update(arrays)
    base = {k: v for k, v in base.items() if v is not None}
    p = tmp_path / name
    np.savez(p, **base)
    return p


def test_time_from_the_archive_or_from_the_rate(tmp_path):
    t = np.cumsum(np.full(N, 0.02))
    d = load_demonstration(_npz(tmp_path, time=t))
    np.testing.assert_array_equal(d.time, t)
    np.testing.assert_array_equal(d.data, np.arange(2.0 * N).reshape(N, 2))
    assert d.columns == ("x", "y") and d.units is None
    p = _npz(tmp_path, "r.npz")
    np.testing.assert_allclose(load_demonstration(p).time, np.arange(N) / 100.0)
    np.testing.assert_allclose(load_demonstration(p, rate=50).time, np.arange(N) / 50.0)


@pytest.mark.parametrize("dtype", [np.int8, np.uint16, np.int64, np.float32, np.bool_])
def test_numeric_data_kinds_are_read_as_float64(tmp_path, dtype):
    data = (np.arange(2 * N).reshape(N, 2) % 2).astype(dtype)
    d = load_demonstration(_npz(tmp_path, data=data))
    assert d.data.dtype == np.float64
    np.testing.assert_array_equal(d.data, data.astype(float))


@pytest.mark.parametrize("data, message", [
    (np.zeros(N), r"'data' should be a numeric \(N, D\) array, got dtype float64 shape \(12,\)"),
    (np.zeros((N, 2, 1)), r"got dtype float64 shape \(12, 2, 1\)"),
    (np.zeros((N, 2), complex), r"got dtype complex128 shape \(12, 2\)"),
    (np.full((N, 2), "a"), r"got dtype <U1 shape \(12, 2\)"),
])
def test_data_refusals(tmp_path, data, message):
    with pytest.raises(InputError, match=message):
        load_demonstration(_npz(tmp_path, data=data))


@pytest.mark.parametrize("columns, message", [
    (np.array(["x"]), r"'columns' should be 2 strings, got dtype <U1 shape \(1,\)"),
    (np.array(["x", "y", "z"]), r"got dtype <U1 shape \(3,\)"),
    (np.array([["x", "y"]]), r"got dtype <U1 shape \(1, 2\)"),
    (np.array([1, 2]), r"got dtype int64 shape \(2,\)"),
    (np.array([b"x", b"y"]), r"got dtype \|S1 shape \(2,\)"),
])
def test_columns_refusals(tmp_path, columns, message):
    with pytest.raises(InputError, match=message):
        load_demonstration(_npz(tmp_path, columns=columns))


@pytest.mark.parametrize("time, message", [
    (np.arange(N - 1.0), r"'time' should be a numeric array of shape \(12,\), got dtype "
                         r"float64 shape \(11,\)"),
    (np.arange(N + 1.0), r"shape \(13,\)"),
    (np.arange(N * 1.0)[:, None], r"shape \(12, 1\)"),
    (np.array(["0"] * N), r"got dtype <U1 shape \(12,\)"),
])
def test_time_refusals(tmp_path, time, message):
    with pytest.raises(InputError, match=message):
        load_demonstration(_npz(tmp_path, time=time))


def test_units(tmp_path):
    assert load_demonstration(_npz(tmp_path, units=np.array("mm"))).units == "mm"
    assert load_demonstration(_npz(tmp_path, units=np.array("m"))).units == "m"
    with pytest.raises(InputError, match="'units' should be 'mm' or 'm', got 'cm'"):
        load_demonstration(_npz(tmp_path, units=np.array("cm")))


def test_missing_arrays_are_listed(tmp_path):
    p = tmp_path / "m.npz"
    np.savez(p, time=np.arange(3.0), other=np.zeros(2))
    with pytest.raises(InputError) as err:
        load_demonstration(p)
    assert str(err.value) == (f"{p}: missing array(s) data, columns; found other, time "
                              "(expected data, columns, optionally time)")
    np.savez(p, data=np.zeros((N, 1)))
    with pytest.raises(InputError, match=r"missing array\(s\) columns; found data "):
        load_demonstration(p)


def test_float128_values(tmp_path):
    if np.finfo(np.longdouble).max <= np.finfo(np.float64).max:
        pytest.skip("long double is float64 on this platform: no value is too large")
    data = np.ones((N, 2), dtype=np.longdouble)
    d = load_demonstration(_npz(tmp_path, data=data))          # in range: read as float64
    np.testing.assert_array_equal(d.data, np.ones((N, 2)))
    data[2, 0] = np.nan                                         # a dropout, not an error
    d = load_demonstration(_npz(tmp_path, data=data))
    assert np.isnan(d.data[2, 0]) and np.isfinite(np.delete(d.data, 2, axis=0)).all()
    data[3, 1] = np.longdouble("1e400")
    data[7, 0] = np.longdouble("-1e500")
    with pytest.raises(InputError, match=r"'data' value 1e\+400 at index 3, 1 is too large "
                                         "for 64-bit floats"):      # the first of the two
        load_demonstration(_npz(tmp_path, data=data))
    time = np.arange(N, dtype=np.longdouble)
    time[5] = np.longdouble("1e700")
    with pytest.raises(InputError, match=r"'time' value 1e\+700 at index 5 is too large"):
        load_demonstration(_npz(tmp_path, time=time))


def test_rows_of_data_and_time_are_bounded_from_the_header(tmp_path):
    p = _npz(tmp_path, time=np.arange(N * 1.0))
    assert load_demonstration(p, max_frames=N).n_samples == N
    with pytest.raises(InputError, match=f"{N} rows of 'data' is more than the limit of "
                                         f"{N - 1}"):
        load_demonstration(p, max_frames=N - 1)
    q = _npz(tmp_path, "t.npz", data=None, columns=None)
    np.savez(q, data=np.zeros((N, 1)), columns=np.array(["x"]), time=np.arange(N + 5.0))
    with pytest.raises(InputError, match=f"{N + 5} rows of 'time' is more than the limit "
                                         f"of {N}"):
        load_demonstration(q, max_frames=N)
