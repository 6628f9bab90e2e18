"""keytraj.io._npzsafe.read_npz_arrays: every bound checked from the .npy headers, at and
one step beside its limit, on archives built member by member."""
import io
import zipfile

import numpy as np
import pytest

from keytraj._validation import InputError
from keytraj.io import _npzsafe
from keytraj.io._npzsafe import _human, default_max_bytes, read_npz_arrays


def _npy(shape, dtype="<f8", data=None):
    """The bytes of a ``.npy`` member declaring ``shape`` and holding ``data`` (bytes)."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": np.dtype(dtype).str, "fortran_order": False, "shape": tuple(shape)})
    if data is None:
        data = np.zeros(shape, dtype=dtype).tobytes()
    return buf.getvalue() + data


def _archive(path, members):
    with zipfile.ZipFile(path, "w") as zf:
        for name, raw in members.items():
            zf.writestr(name, raw)
    return path


def test_valid_archive_reads_every_array(tmp_path):
    p = tmp_path / "a.npz"
    np.savez(p, a=np.arange(6.0).reshape(3, 2), b=np.array("m"), c=np.arange(4, dtype=np.int8))
    got = read_npz_arrays(p)
    assert sorted(got) == ["a", "b", "c"]
    np.testing.assert_array_equal(got["a"], np.arange(6.0).reshape(3, 2))
    assert got["b"] == "m" and got["c"].dtype == np.int8


def test_declared_size_counts_the_item_size(tmp_path):
    """8 float64 declared over 8 bytes: 64 bytes needed, not 8 (an 8x looser guard)."""
    p = _archive(tmp_path / "a.npz", {"a.npy": _npy((8,), data=b"\0" * 8)})
    with pytest.raises(InputError) as err:
        read_npz_arrays(p)
    assert str(err.value) == (f"{p}: array 'a' declares shape (8,) of float64 (64 bytes) but "
                              "holds only 8 bytes: corrupt file")


@pytest.mark.parametrize("dtype, n_items, n_bytes", [("<f8", 2, 15), ("<i4", 3, 11),
                                                     ("<u2", 5, 9), ("|u1", 7, 6)])
def test_declared_size_one_byte_more_than_held(tmp_path, dtype, n_items, n_bytes):
    p = _archive(tmp_path / "a.npz", {"x.npy": _npy((n_items,), dtype, b"\0" * n_bytes)})
    with pytest.raises(InputError, match=rf"declares shape \({n_items},\) of .* \("
                                         rf"{n_bytes + 1} bytes\) but holds only {n_bytes} "
                                         "bytes: corrupt file"):
        read_npz_arrays(p)


def test_declared_size_equal_to_what_is_held_is_read(tmp_path):
    p = _archive(tmp_path / "a.npz", {"x.npy": _npy((2, 3), "<i4")})
    np.testing.assert_array_equal(read_npz_arrays(p)["x"], np.zeros((2, 3), np.int32))


def test_huge_declared_shape_is_refused_before_any_allocation(tmp_path):
    p = _archive(tmp_path / "a.npz", {"data.npy": _npy((10 ** 12, 2), data=b"\0" * 16)})
    with pytest.raises(InputError, match=r"declares shape \(1000000000000, 2\) of float64 "
                                         r"\(14\.6 TiB\) but holds only 16 bytes"):
        read_npz_arrays(p)


def test_memory_cap_is_the_sum_over_the_arrays(tmp_path):
    """Two arrays of 800 bytes: 1600 in all. Each alone is under a cap of 1599."""
    p = tmp_path / "a.npz"
    np.savez(p, a=np.zeros(100), b=np.ones(100))
    assert sorted(read_npz_arrays(p, max_bytes=1600)) == ["a", "b"]       # at the cap
    with pytest.raises(InputError) as err:
        read_npz_arrays(p, max_bytes=1599)                                 # one byte under
    assert str(err.value) == (f"{p}: the arrays need more than 1.6 KiB of memory (array 'b' "
                              "has shape (100,)); this is more than keytraj will load on "
                              "this machine")
    with pytest.raises(InputError, match=r"more than 799 bytes of memory \(array 'a'"):
        read_npz_arrays(p, max_bytes=799)


def test_many_small_arrays_add_up(tmp_path):
    p = tmp_path / "a.npz"
    np.savez(p, **{f"m{k}": np.zeros(10) for k in range(10)})              # 10 x 80 bytes
    assert len(read_npz_arrays(p, max_bytes=800)) == 10
    with pytest.raises(InputError, match=r"more than 799 bytes of memory \(array 'm9'"):
        read_npz_arrays(p, max_bytes=799)


def test_default_cap_is_a_quarter_of_physical_memory(tmp_path, monkeypatch):
    monkeypatch.setattr(_npzsafe, "_physical_memory", lambda: 4 * 2 ** 30)
    assert default_max_bytes() == 2 ** 30
    monkeypatch.setattr(_npzsafe, "_physical_memory", lambda: 3203)
    assert default_max_bytes() == 800                                      # floor of 3203/4
    p = tmp_path / "a.npz"
    np.savez(p, a=np.zeros(100))
    assert "a" in read_npz_arrays(p)                                       # 800 <= 800
    np.savez(p, a=np.zeros(101))
    with pytest.raises(InputError, match="more than 800 bytes of memory"):
        read_npz_arrays(p)


def test_rows_limit_at_and_beyond(tmp_path):
    p = tmp_path / "a.npz"
    np.savez(p, data=np.zeros((5, 2)), other=np.zeros((9, 1)), units=np.array("mm"))
    got = read_npz_arrays(p, max_rows={"data": 5, "units": 0})   # a 0-d array has no rows
    assert got["data"].shape == (5, 2)
    with pytest.raises(InputError) as err:
        read_npz_arrays(p, max_rows={"data": 4})
    assert str(err.value).startswith(f"{p}: 5 rows of 'data' is more than the limit of 4 ")


def test_refusals_name_the_file(tmp_path):
    p = tmp_path / "o.npz"
    np.savez(p, a=np.array([{"k": 1}], dtype=object))
    with pytest.raises(InputError) as err:
        read_npz_arrays(p)
    assert str(err.value) == (f"{p}: array 'a' holds Python objects (object); keytraj reads "
                              "only plain arrays (no pickle)")
    single = tmp_path / "s.npz"
    with open(single, "wb") as fh:
        np.save(fh, np.zeros(3))
    with pytest.raises(InputError) as err:
        read_npz_arrays(single, what="keytraj model file")
    assert str(err.value) == (f"{single}: not a keytraj model file: a single NumPy array "
                              "(np.save), not an .npz archive of named arrays (np.savez)")
    text = tmp_path / "t.npz"
    text.write_bytes(b"PX not a zip")
    with pytest.raises(InputError) as err:
        read_npz_arrays(text)
    assert str(err.value) == f"{text}: not a readable .npz file (not a zip archive)"
    with pytest.raises(InputError) as err:
        read_npz_arrays(tmp_path / "missing.npz")
    assert str(err.value) == f"{tmp_path / 'missing.npz'}: cannot read file: no such file or " \
                             "directory"


def test_broken_header_and_broken_zip(tmp_path):
    p = _archive(tmp_path / "a.npz", {"x.npy": b"\x93NUMPY\x01\x00garbage"})
    with pytest.raises(InputError, match=r"not a readable \.npz file: array 'x' has a broken "
                                         r"header \("):
        read_npz_arrays(p)
    raw = (tmp_path / "b.npz")
    np.savez(raw, a=np.zeros(3))
    raw.write_bytes(raw.read_bytes()[:40])
    with pytest.raises(InputError, match=r"not a readable \.npz file \("):
        read_npz_arrays(raw)


def test_members_that_are_not_arrays_are_not_counted(tmp_path):
    p = _archive(tmp_path / "a.npz", {"readme.txt": b"x" * 5000, "a.npy": _npy((2,))})
    got = read_npz_arrays(p, max_bytes=16)
    np.testing.assert_array_equal(got["a"], [0.0, 0.0])


def test_memory_error_while_loading(tmp_path, monkeypatch):
    p = tmp_path / "a.npz"
    np.savez(p, a=np.zeros(3))

    def oom(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(_npzsafe.np, "load", oom)
    with pytest.raises(InputError) as err:
        read_npz_arrays(p, what="keytraj model file")
    assert str(err.value) == f"{p}: out of memory reading the keytraj model file"


@pytest.mark.parametrize("n, text", [(0, "0 bytes"), (1023, "1023 bytes"), (1024, "1.0 KiB"),
                                     (1536, "1.5 KiB"), (2 ** 20 - 1, "1024.0 KiB"),
                                     (2 ** 20, "1.0 MiB"), (5 * 2 ** 30, "5.0 GiB"),
                                     (2 ** 40, "1.0 TiB"), (3 * 2 ** 50, "3.0 PiB"),
                                     (2 ** 70, "1048576.0 PiB")])
def test_human_sizes(n, text):
    assert _human(n) == text


def test_short_error_text():
    from keytraj.io._npzsafe import _short

    assert _short(ValueError("first\nsecond")) == "first"
    assert _short(ValueError("x" * 300)) == "x" * 200
    assert _short(ValueError("")) == "ValueError"


def test_header_only_member_holds_0_bytes(tmp_path):
    p = _archive(tmp_path / "a.npz", {"a.npy": _npy((1,), data=b"")})
    with pytest.raises(InputError, match=r"declares shape \(1,\) of float64 \(8 bytes\) but "
                                         r"holds only 0 bytes: corrupt file"):
        read_npz_arrays(p)


@pytest.mark.parametrize("version", [(1, 0), (2, 0), (3, 0)])
def test_every_npy_header_version_is_read_and_checked(tmp_path, version):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.arange(4.0), version=version)
    raw = buf.getvalue()
    assert raw[6:8] == bytes(version)
    p = _archive(tmp_path / "a.npz", {"a.npy": raw})
    np.testing.assert_array_equal(read_npz_arrays(p)["a"], np.arange(4.0))
    with pytest.raises(InputError, match=r"holds only 31 bytes"):
        read_npz_arrays(_archive(tmp_path / "b.npz", {"a.npy": raw[:-1]}))


def test_members_after_a_non_array_member_are_checked(tmp_path):
    p = _archive(tmp_path / "a.npz", {"readme.txt": b"x", "b.npy": _npy((10 ** 9,), data=b"")})
    with pytest.raises(InputError, match=r"array 'b' declares shape \(1000000000,\)"):
        read_npz_arrays(p)
