"""Regressions of the fuzzing suite for the C3D reader: flipped bytes, crashes and hangs of
ezc3d, degenerate markers, absurd rates and values (see tests/io/test_io_regressions.py)."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzz import fuzzlib
from fuzz import conftest as fuzz_conftest
from fuzz.fuzzlib import SRC, assert_clean, learn

corpus = fuzz_conftest.corpus   # the seed-corpus fixture of tests/fuzz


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
    for _ in range(80):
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
