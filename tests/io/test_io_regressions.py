"""Regressions of the fuzzing suite for the readers (CSV, text, NPZ, ROS bags), each rebuilt
as a named case and run through the CLI in-process; the outcome is asked of the fuzzing
oracle (:func:`fuzz.fuzzlib.classify`): ``ok``, or ``clean`` (exit 2, one
``keytraj: error: <file>: <problem>`` line, outputs untouched)."""
import io
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fuzz import fuzzlib
from fuzz import conftest as fuzz_conftest
from fuzz.fuzzlib import assert_clean, assert_ok, learn

corpus = fuzz_conftest.corpus   # the seed-corpus fixture of tests/fuzz


# --------------------------------------------------------------------------- CSV
def test_csv_carriage_return_line_ends_read_like_newlines(corpus, tmp_path):
    from keytraj.io import load_demonstration

    seed = Path(corpus["csv"][1])
    for end in (b"\r", b"\r\n"):
        bad = tmp_path / "cr.csv"
        bad.write_bytes(seed.read_bytes().replace(b"\n", end))
        a, b = load_demonstration(seed), load_demonstration(bad)
        np.testing.assert_array_equal(a.data, b.data)
        np.testing.assert_array_equal(a.time, b.time)
        assert_ok(learn(corpus, bad, tmp_path))


@pytest.mark.parametrize("fmt", ["csv", "dat"])
def test_comment_line_of_200000_characters_is_skipped(corpus, tmp_path, fmt):
    from keytraj.io import load_demonstration

    seed = Path(corpus[fmt][1])
    bad = tmp_path / f"long.{fmt}"
    bad.write_text("#" + "c" * 200_000 + "\n" + seed.read_text())
    np.testing.assert_array_equal(load_demonstration(bad).data,
                                  load_demonstration(seed).data)


@pytest.mark.parametrize("fmt", ["csv", "dat"])
def test_header_of_200000_characters_is_a_clean_error(corpus, tmp_path, fmt):
    seed = Path(corpus[fmt][1])
    lines = seed.read_text().split("\n")
    k = next(i for i, ln in enumerate(lines) if ln and not ln.startswith("#"))
    lines[k] = lines[k] + ("," if fmt == "csv" else " ") + "h" * 200_000
    bad = tmp_path / f"wide.{fmt}"
    bad.write_text("\n".join(lines))
    assert_clean(learn(corpus, bad, tmp_path, fmt), "fields, expected")


# --------------------------------------------------------------------------- NPZ
def test_np_save_output_renamed_npz(corpus, tmp_path):
    bad = tmp_path / "single.npz"
    np.save(bad.with_suffix(".npy"), np.zeros((60, 6)))
    bad.with_suffix(".npy").rename(bad)
    assert_clean(learn(corpus, bad, tmp_path, "npz"), "single NumPy array (np.save)")


def test_npz_header_declaring_10e12_rows_over_16_bytes(corpus, tmp_path):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        header = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000, 2), }"
        header += " " * ((-(10 + len(header) + 1)) % 64) + "\n"
        z.writestr("data.npy", b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little")
                   + header.encode() + bytes(16))
        z.writestr("columns.npy", _npy(np.array(["x", "y"])))
    bad = tmp_path / "huge.npz"
    bad.write_bytes(buf.getvalue())
    assert_clean(learn(corpus, bad, tmp_path, "npz"), "declares shape (1000000000000, 2)")


def _npy(a):
    b = io.BytesIO()
    np.save(b, a)
    return b.getvalue()


def test_npz_float128_value_too_large_for_float64(corpus, tmp_path):
    a = fuzzlib.npz_arrays(1)
    data = a["data"].astype(np.longdouble)
    data[5, 1] = np.longdouble(10) ** 400
    a["data"] = data
    bad = fuzzlib.write_npz(tmp_path / "f128.npz", arrays=a)
    assert_clean(learn(corpus, bad, tmp_path, "npz"), "too large for 64-bit floats")


def test_npz_of_too_many_frames_is_refused_from_its_header(corpus, tmp_path, monkeypatch):
    """The 12,000,000-frame NPZ (26 MB compressed, 5.1 GB and 59 s before a MemoryError),
    at a small scale: its rows are refused from the .npy header, before np.load."""
    from keytraj.io import _npzsafe

    a = fuzzlib.npz_arrays(1)
    a["data"] = np.zeros((5000, 6))
    a["time"] = np.arange(5000) * 0.01
    bad = tmp_path / "long.npz"
    np.savez_compressed(bad, **a)
    real = np.load

    def no_load(path, *args, **kwargs):
        assert str(path) != str(bad), "np.load should not be reached for the long file"
        return real(path, *args, **kwargs)

    monkeypatch.setattr(_npzsafe.np, "load", no_load)
    monkeypatch.setenv("KEYTRAJ_MAX_FRAMES", "1000")
    assert_clean(learn(corpus, bad, tmp_path, "npz"),
                 f"{bad}: 5000 rows of 'time' is more than the limit of 1000")


# ---------------------------------------------------------------- unclean errors
@pytest.mark.parametrize("fmt", ["csv", "dat"])
def test_one_cell_of_1e308(corpus, tmp_path, fmt):
    """Was: NumPy RuntimeWarnings with source text, then an error naming no file."""
    sep = "," if fmt == "csv" else " "
    lines = Path(corpus[fmt][1]).read_text().split("\n")
    k = [i for i, ln in enumerate(lines) if ln and ln[0].isdigit()][20]
    cells = lines[k].split(sep)
    cells[2] = "1e308"
    lines[k] = sep.join(cells)
    bad = tmp_path / f"big.{fmt}"
    bad.write_text("\n".join(lines))
    got = learn(corpus, bad, tmp_path, fmt)
    assert_clean(got, f"{bad}: value 1e+308 at line {k + 1}")
    assert "RuntimeWarning" not in got[2]


def test_broken_ros2_metadata_is_one_line(corpus, tmp_path):
    bag = tmp_path / "bag"
    shutil.copytree(corpus["ros2"][1], bag)
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("storage_identifier:", "storage_identifier: [: ,"))
    assert_clean(learn(corpus, bag, tmp_path, "ros2"), "not a readable ROS bag")


@pytest.mark.parametrize("fmt", ["csv", "dat"])
def test_time_stamps_scaled_by_1e_minus_9_name_the_file(corpus, tmp_path, fmt):
    """Was: ``X_list[1] should have at least 3 samples``."""
    sep = "," if fmt == "csv" else None
    lines = Path(corpus[fmt][1]).read_text().split("\n")
    out = []
    for ln in lines:
        cells = ln.split(sep) if sep else ln.split()
        try:
            cells[0] = repr(float(cells[0]) * 1e-9)
        except (ValueError, IndexError):
            pass
        out.append((sep or " ").join(cells))
    bad = tmp_path / f"ns.{fmt}"
    bad.write_text("\n".join(out))
    got = learn(corpus, bad, tmp_path, fmt)
    assert_clean(got, f"keytraj: error: {bad}: ")
    assert "X_list" not in got[2]


# ---------------------------------------------------------------- size
@pytest.mark.parametrize("fmt", ["npz", "c3d", "ros2"])
def test_max_frames_bounds_every_format(corpus, tmp_path, monkeypatch, fmt):
    monkeypatch.setenv("KEYTRAJ_MAX_FRAMES", "30")
    assert_clean(learn(corpus, corpus[fmt][1], tmp_path, fmt), "is more than the limit of 30")
