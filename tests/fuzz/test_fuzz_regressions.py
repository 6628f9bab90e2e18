"""Every case of issue 8 ("No input, model file or output target may crash, hang, leak a
traceback or damage a file"), rebuilt from its description, as a named regression test.

Each runs the command in-process (``keytraj.cli`` through ``CliRunner``, except where a
crash could take the test process down: then in a subprocess) and asks the fuzzing
oracle (:func:`fuzzlib.classify`) for the outcome: ``ok`` or ``clean`` (exit 2, one
``keytraj: error: <file>: <problem>`` line, outputs untouched).
"""
import contextlib
import errno
import io
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fuzz import fuzzlib

SRC = str(Path(__file__).resolve().parents[2] / "src")


def outcome(argv, outputs, inputs, names=None):
    """Run ``keytraj argv`` in-process; return ``(outcome, reason, stderr)``."""
    before = [fuzzlib._digest(p) for p in outputs]
    inputs_before = [fuzzlib._digest(p) for p in inputs]
    code, out, err, exc = fuzzlib.invoke([str(a) for a in argv])
    names = [str(p) for p in (names or list(inputs) + list(outputs))]
    got, reason = fuzzlib.classify(code, out, err, exc, outputs, before, inputs, inputs_before,
                                   names)
    return got, reason, err


def learn(corpus, bad, tmp_path, fmt="csv", extra=()):
    out, model = tmp_path / "out.csv", tmp_path / "model.npz"
    out.write_bytes(fuzzlib.SENTINEL)
    model.write_bytes(fuzzlib.SENTINEL)
    argv = ["learn", corpus[fmt][0], bad, "-o", out, "--model", model, "-q", *extra]
    return outcome(argv, [out, model], [corpus[fmt][0], bad])


def assert_clean(result, match=None):
    got, reason, err = result
    assert got == "clean", f"{reason}\n{err}"
    if match is not None:
        assert match in err, err


def assert_ok(result):
    got, reason, err = result
    assert got == "ok", f"{reason}\n{err}"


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


# --------------------------------------------------------------------------- C3D
def _c3d_flip(corpus, tmp_path, at, mask):
    raw = bytearray(Path(corpus["c3d"][1]).read_bytes())
    raw[at] ^= mask
    bad = tmp_path / "flip.c3d"
    bad.write_bytes(bytes(raw))
    return bad


def test_c3d_byte_681_xor_e6_is_a_clean_error_in_a_subprocess(corpus, tmp_path):
    """The flipped byte is a parameter's description length (-26): ezc3d crashed, or spent
    a minute and gigabytes, on it. Run as a user would, in a process of its own."""
    bad = _c3d_flip(corpus, tmp_path, 681, 0xE6)
    out = tmp_path / "out.csv"
    env = dict(os.environ, PYTHONPATH=SRC)
    res = subprocess.run([sys.executable, "-m", "keytraj", "learn", str(corpus["c3d"][0]),
                          str(bad), "-o", str(out)], capture_output=True, text=True,
                         timeout=300, env=env)
    assert res.returncode == 2, (res.returncode, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert lines == [f"keytraj: error: {bad}: corrupt C3D file (record 'USED' with a "
                     "description of -26 bytes at byte 669 of the parameter section)"]
    assert not out.exists()


def test_c3d_80_random_parameter_flips_never_crash(corpus, tmp_path):
    """Every one-byte flip of the parameter section: a Demonstration or an InputError."""
    from keytraj._validation import InputError
    from keytraj.io import load_demonstration

    raw = Path(corpus["c3d"][1]).read_bytes()
    start, stop = (raw[0] - 1) * 512, (int.from_bytes(raw[16:18], "little") - 1) * 512
    rng = np.random.default_rng(80)
    seen = {"ok": 0, "error": 0}
    for k in range(80):
        bad = _c3d_flip(corpus, tmp_path, int(rng.integers(start, stop)),
                        int(rng.integers(1, 256)))
        try:
            d = load_demonstration(bad)
            assert np.isfinite(d.time).all() and d.n_samples == fuzzlib.N_FRAMES
            seen["ok"] += 1
        except InputError as err:
            assert str(err).startswith(f"{bad}: ")
            seen["error"] += 1
    assert seen["error"] > 0 and sum(seen.values()) == 80


def test_c3d_reader_process_that_dies_is_a_clean_error(corpus, tmp_path, monkeypatch):
    """Whatever ezc3d does in the child (here: it is killed by SIGSEGV), keytraj lives on."""
    import signal

    from keytraj._validation import InputError
    from keytraj.io import _c3d

    monkeypatch.setattr(_c3d, "_ezc3d_arrays",
                        lambda path: os.kill(os.getpid(), signal.SIGSEGV))
    with pytest.raises(InputError, match="ezc3d crashed on it with SIGSEGV"):
        _c3d.read_c3d(corpus["c3d"][1])
    monkeypatch.setattr(_c3d, "C3D_TIMEOUT", 0.5)
    monkeypatch.setattr(_c3d, "_C3D_TIMEOUT_PER_MB", 0.0)
    monkeypatch.setattr(_c3d, "_ezc3d_arrays", lambda path: __import__("time").sleep(60))
    with pytest.raises(InputError, match="did not finish reading it in 0 s"):
        _c3d.read_c3d(corpus["c3d"][1])


def test_c3d_in_a_child_reads_the_same_as_in_process(corpus):
    from keytraj.io import _c3d

    a = _c3d.read_c3d(corpus["c3d"][0])
    b = _c3d.read_c3d(corpus["c3d"][0], isolated=False)
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.time, b.time)


def _c3d_with(tmp_path, name, fn):
    import ezc3d

    p = fuzzlib.write_c3d(tmp_path / name, 1)
    c = ezc3d.c3d(str(p))
    fn(c)
    c.write(str(p))
    return p


def test_c3d_collinear_markers_are_refused(corpus, tmp_path):
    """M3 = 2 M2 - M1: float32 rounding left a singular value of 1.6e-7 that passed."""
    def collinear(c):
        pts = c["data"]["points"]
        pts[:3, 2] = 2 * pts[:3, 1] - pts[:3, 0]
        c["data"]["points"] = pts

    bad = _c3d_with(tmp_path, "line.c3d", collinear)
    assert_clean(learn(corpus, bad, tmp_path, "c3d"), "are collinear in reference_frame=0")


def test_c3d_nearly_collinear_markers_warn(corpus, tmp_path):
    from keytraj._validation import KeytrajWarning
    from keytraj.io import load_demonstration

    def nearly(c):
        pts = c["data"]["points"]
        off = np.cross(pts[:3, 1] - pts[:3, 0], [0, 0, 1.0], axisa=0, axisb=0).T
        off /= np.linalg.norm(off, axis=0)
        pts[:3, 2] = 2 * pts[:3, 1] - pts[:3, 0] + 1.0 * off  # 1 mm off an 80 mm line
        c["data"]["points"] = pts

    p = _c3d_with(tmp_path, "near.c3d", nearly)
    with pytest.warns(KeytrajWarning, match="nearly collinear"):
        load_demonstration(p)


@pytest.mark.parametrize("rate", [1e9, 0.0, -100.0])
def test_c3d_absurd_rate(corpus, tmp_path, rate):
    """A rate of 1e9 made ``X_list[1] should have at least 3 samples``. (ezc3d aborts
    writing a rate of 0, so the bytes of a distinctive rate are replaced instead.)"""
    import struct

    def set_rate(c):
        c["parameters"]["POINT"]["RATE"]["value"] = [123.25]

    bad = _c3d_with(tmp_path, "rate.c3d", set_rate)
    raw = bad.read_bytes()
    assert raw.count(struct.pack("<f", 123.25)) >= 1
    bad.write_bytes(raw.replace(struct.pack("<f", 123.25), struct.pack("<f", rate)))
    assert_clean(learn(corpus, bad, tmp_path, "c3d"), "POINT:RATE")


def test_c3d_inf_coordinates_name_the_file(corpus, tmp_path):
    """Was: ``points should not contain inf values`` with no file."""
    def inf(c):
        pts = c["data"]["points"]
        pts[1, 2, 7] = np.inf
        c["data"]["points"] = pts

    bad = _c3d_with(tmp_path, "inf.c3d", inf)
    assert_clean(learn(corpus, bad, tmp_path, "c3d"), "inf marker coordinate in frame 7")


# ------------------------------------------------------------------------- models
def _model_arrays(corpus):
    z = np.load(corpus["model"][0], allow_pickle=False)
    arrays = {k: z[k] for k in z.files}
    return arrays, json.loads(str(arrays["__meta__"]))


def _plot(corpus, model, tmp_path):
    figs = tmp_path / "figs"
    figs.mkdir(exist_ok=True)
    (figs / "fig08_generalized.png").write_bytes(fuzzlib.SENTINEL)
    return outcome(["plot", "--model", model, "--out", figs], [figs], [model])


def _model_case(corpus, tmp_path, edit):
    arrays, meta = _model_arrays(corpus)
    edit(arrays, meta)
    bad = tmp_path / "bad_model.npz"
    np.savez_compressed(bad, **arrays)
    return bad


def _set_meta(arrays, meta):
    arrays["__meta__"] = np.array(json.dumps(meta))


MODEL_CASES = {
    "meta_json_list": lambda a, m: a.__setitem__("__meta__", np.array(json.dumps([1, 2]))),
    "timings_list": lambda a, m: (m["scalars"].__setitem__("timings_", [1, 2]),
                                  _set_meta(a, m)),
    "lengths_1e12": lambda a, m: a.__setitem__("lengths_", np.full_like(a["lengths_"],
                                                                        10 ** 12)),
    "trajectory_2_columns": lambda a, m: a.__setitem__("trajectory_", a["trajectory_"][:, :2]),
    "trajectory_1d": lambda a, m: a.__setitem__("trajectory_", a["trajectory_"].ravel()),
    "key_points_missing_column": lambda a, m: a.__setitem__("key_points_",
                                                            a["key_points_"][..., :-1]),
    "reversed_offsets": lambda a, m: a.__setitem__(
        "dtw_paths_.offsets", a["dtw_paths_.offsets"][::-1].copy()),
    "trajectory_strings": lambda a, m: a.__setitem__("trajectory_",
                                                     a["trajectory_"].astype(str)),
    "arrays_disagree": lambda a, m: a.__setitem__("time_", a["time_"][:-3]),
}


@pytest.mark.parametrize("case", sorted(MODEL_CASES))
def test_malformed_model(corpus, tmp_path, case):
    bad = _model_case(corpus, tmp_path, MODEL_CASES[case])
    assert_clean(_plot(corpus, bad, tmp_path), f"{bad}: ")


@pytest.mark.parametrize("cut", [0, 1, 100, -1000])
def test_empty_or_truncated_model(corpus, tmp_path, cut):
    """Was: exit 1 with only ``Aborted!`` (click's answer to an EOFError)."""
    raw = Path(corpus["model"][0]).read_bytes()
    bad = tmp_path / "cut.npz"
    bad.write_bytes(raw[:cut])
    got = _plot(corpus, bad, tmp_path)
    assert_clean(got)
    assert "Aborted" not in got[2]


@pytest.mark.parametrize("member,shape", [("trajectory_", (10 ** 12, 6)),
                                          ("lengths_", (10 ** 12,))])
def test_model_declared_shape_1e12(corpus, tmp_path, member, shape):
    bad = tmp_path / "declared.npz"
    bad.write_bytes(fuzzlib._set_npy_shape(Path(corpus["model"][0]).read_bytes(), member,
                                           shape))
    assert_clean(_plot(corpus, bad, tmp_path), f"declares shape {shape}")


def test_model_with_more_trajectory_frames_than_the_limit(corpus, tmp_path, monkeypatch):
    """The 30M x 6 compressed trajectory_ (5.7 GB, 31 s) at a small scale: rows are
    bounded by max_frames before the arrays are used, and the arrays' total size by a
    memory budget before they are read (the budget is shown with a small max_bytes)."""
    from keytraj._validation import InputError
    from keytraj.io._npzsafe import read_npz_arrays

    def long(a, m):
        a["trajectory_"] = np.zeros((5000, a["trajectory_"].shape[1]))
        a["time_"] = np.arange(5000) * 0.01

    bad = _model_case(corpus, tmp_path, long)
    monkeypatch.setenv("KEYTRAJ_MAX_FRAMES", "1000")
    assert_clean(_plot(corpus, bad, tmp_path), "5000 frames (trajectory_) is more than "
                                               "the limit of 1000")
    with pytest.raises(InputError, match="need more than 1.0 KiB of memory"):
        read_npz_arrays(bad, max_bytes=1024)


def test_failed_plot_leaves_no_figure_behind(corpus, tmp_path, monkeypatch):
    """Was: 9 failed plot runs left 1-4 finished PNGs behind."""
    from keytraj.report import plotting

    def boom(model, path):
        raise ValueError("x and y must have same first dimension")

    monkeypatch.setattr(plotting, "plot_generalized", boom)
    got = _plot(corpus, corpus["model"][0], tmp_path)
    assert_clean(got, "the model's arrays do not fit together")
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["fig08_generalized.png"]
    fresh = tmp_path / "new_figs"
    res = fuzzlib.invoke(["plot", "--model", str(corpus["model"][0]), "--out", str(fresh)])
    assert res[0] == 2 and not fresh.exists()


# --------------------------------------------------------------- memory and size
def test_frames_beyond_max_frames_are_refused_before_fitting(corpus, tmp_path, monkeypatch):
    """2 CSVs of 2,000,000 frames ran out of memory in the HMM: the loader refuses
    frames beyond --max-frames (default sized to the machine) before anything is fit."""
    from keytraj import learner

    def never(*a, **k):
        raise AssertionError("fit should not be reached")

    monkeypatch.setattr(learner.TrajectoryLearner, "fit", never)
    assert_clean(learn(corpus, corpus["csv"][1], tmp_path, extra=["--max-frames", "100"]),
                 "120 frames in this and the files before it is more than the limit of 100")
    got = learn(corpus, corpus["csv"][1], tmp_path, extra=["--max-frames", "50"])
    assert_clean(got, "61 lines is more than the limit of 50")
    assert f"keytraj: error: {corpus['csv'][0]}: " in got[2]


@pytest.mark.parametrize("fmt", ["npz", "c3d", "ros2"])
def test_max_frames_bounds_every_format(corpus, tmp_path, monkeypatch, fmt):
    monkeypatch.setenv("KEYTRAJ_MAX_FRAMES", "30")
    assert_clean(learn(corpus, corpus[fmt][1], tmp_path, fmt), "is more than the limit of 30")


def test_default_max_frames_fits_the_machine():
    from keytraj import _validation as v

    frames = v.default_max_frames()
    assert frames >= v._MIN_DEFAULT_FRAMES
    assert frames * v.BYTES_PER_FRAME <= max(v._physical_memory(),
                                             v._MIN_DEFAULT_FRAMES * v.BYTES_PER_FRAME)


def test_memory_error_in_the_pipeline_is_a_clean_error(corpus, tmp_path, monkeypatch):
    from keytraj import learner

    def oom(self, *a, **k):
        raise MemoryError()

    monkeypatch.setattr(learner.TrajectoryLearner, "fit", oom)
    got = learn(corpus, corpus["csv"][1], tmp_path)
    assert_clean(got, "out of memory while learning; use shorter or fewer demonstrations")


# ------------------------------------------------------------------------- hangs
def test_fifo_input_is_refused_at_once(corpus, tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    env = dict(os.environ, PYTHONPATH=SRC)
    res = subprocess.run([sys.executable, "-m", "keytraj", "learn", str(corpus["csv"][0]),
                          str(fifo), "-o", str(tmp_path / "o.csv")], capture_output=True,
                         text=True, timeout=120, env=env)
    assert res.returncode == 2
    assert res.stderr.strip() == (f"keytraj: error: {fifo}: is a FIFO (named pipe), expected "
                                  "a regular file")


# ----------------------------------------------------------------------- outputs
@contextlib.contextmanager
def read_only(folder):
    """Make ``folder`` unwritable, for root too (chattr +i) when the file system allows."""
    folder.mkdir(exist_ok=True)
    if os.geteuid() != 0:
        folder.chmod(0o555)
        try:
            yield
        finally:
            folder.chmod(0o755)
        return
    if shutil.which("chattr") is None or subprocess.run(
            ["chattr", "+i", str(folder)], capture_output=True).returncode != 0:
        pytest.skip("running as root without chattr +i: no folder is read-only")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", str(folder)], check=True)


@pytest.mark.parametrize("flag", ["--model", "--plot"])
def test_read_only_target_is_refused_before_the_output_is_replaced(corpus, tmp_path, flag):
    ro = tmp_path / "ro"
    target = ro / ("model.npz" if flag == "--model" else "figs")
    out = tmp_path / "out.csv"
    out.write_bytes(fuzzlib.SENTINEL)
    with read_only(ro):
        got = outcome(["learn", *corpus["csv"], "-o", out, flag, target],
                      [out], corpus["csv"], names=[target])
    assert_clean(got, f"keytraj: error: {target}: cannot write the ")
    assert ".tmp" not in got[2]
    assert out.read_bytes() == fuzzlib.SENTINEL


def test_late_write_failure_leaves_every_output_untouched(corpus, tmp_path, monkeypatch):
    """The model or a figure failing after the trajectory was written: nothing replaced."""
    from keytraj.report import plotting

    out, model = tmp_path / "out.csv", tmp_path / "model.npz"

    def fail(model, folder, **kw):  # one figure written, then the next one fails
        Path(folder).mkdir()
        plotting.plot_generalized.__globals__["atomic_write"](
            Path(folder) / "a.png", lambda fh: fh.write(b"png"))
        raise OSError(errno.EACCES, "Permission denied", str(Path(folder) / "b.png"))

    monkeypatch.setattr(plotting, "plot_all", fail)
    for p in (out, model):
        p.write_bytes(fuzzlib.SENTINEL)
    figs = tmp_path / "figs"
    got = outcome(["learn", *corpus["csv"], "-o", out, "--model", model, "--plot", figs, "-q"],
                  [out, model], corpus["csv"], names=[figs / "b.png"])
    assert_clean(got, f"{figs / 'b.png'}: permission denied")
    assert not figs.exists()


def test_disk_full_names_the_output(corpus, tmp_path, monkeypatch):
    """Was: ``[Errno 28] No space left on device`` naming nothing."""
    from keytraj._runtime import files as _files

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    out = tmp_path / "out.csv"
    monkeypatch.setattr(_files.os, "fsync", full)
    got = outcome(["learn", *corpus["csv"], "-o", out], [], corpus["csv"],
                  names=[out])
    assert_clean(got, f"keytraj: error: {out}: no space left on device")
    assert not list(tmp_path.glob(".*.tmp"))


def test_output_that_is_an_input_is_refused(corpus, tmp_path):
    demo = tmp_path / "demo1.csv"
    shutil.copy(corpus["csv"][1], demo)
    got = outcome(["learn", corpus["csv"][0], demo, "-o", demo], [demo], [corpus["csv"][0]])
    assert_clean(got, "the output would overwrite the input")
    model = tmp_path / "m.npz"
    got = outcome(["learn", corpus["csv"][0], demo, "-o", tmp_path / "o.csv", "--model",
                   tmp_path / "." / "demo1.csv"], [demo], [corpus["csv"][0]])
    assert_clean(got, "the model would overwrite the input")
    assert not model.exists()


def test_check_output_targets_refuses_duplicates_and_non_regular(tmp_path):
    from keytraj._runtime.files import check_output_targets
    from keytraj._validation import InputError

    with pytest.raises(InputError, match="given as both the output and the report"):
        check_output_targets([(tmp_path / "a.csv", "output"), (tmp_path / "a.csv", "report")])
    os.mkfifo(tmp_path / "p.csv")
    with pytest.raises(InputError, match="is not a regular file"):
        check_output_targets([(tmp_path / "p.csv", "output")])
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="exists and is not a folder"):
        check_output_targets([(tmp_path / "f", "plot folder", "folder")])
    assert check_output_targets([(None, "model"), (tmp_path / "ok.csv", "output")])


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


def test_deep_error_names_the_file_not_x_list():
    from keytraj._validation import InputError, name_the_file

    err = name_the_file(ValueError("X_list[1] should not contain NaN or inf values (3 found)."),
                        ["a.csv", "b.csv"])
    assert isinstance(err, InputError)
    assert str(err) == "b.csv: should not contain NaN or inf values (3 found)"
    other = ValueError("something else")
    assert name_the_file(other, ["a.csv"]) is other


def test_numpy_warning_is_one_line_without_source_text(corpus, tmp_path, monkeypatch):
    from keytraj import learner

    real = learner.TrajectoryLearner.fit

    def noisy(self, *a, **k):
        for _ in range(3):
            np.float64(1e308) * np.float64(10)
        return real(self, *a, **k)

    monkeypatch.setattr(learner.TrajectoryLearner, "fit", noisy)
    out = tmp_path / "o.csv"
    code, stdout, stderr, exc = fuzzlib.invoke(["learn", *map(str, corpus["csv"]), "-o",
                                                str(out), "-q"])
    assert exc is None and code == 0
    lines = [ln for ln in stderr.splitlines() if "RuntimeWarning" in ln]
    assert lines == ["keytraj: warning: RuntimeWarning: overflow encountered in "
                     "scalar multiply"]
    assert "np.float64" not in stderr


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
