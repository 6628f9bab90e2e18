"""Tests for the C3D reader: files written with ezc3d in tmp_path."""
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from keytraj._validation import InputError
from keytraj.io import load_demonstration

ezc3d = pytest.importorskip("ezc3d")


def _write_c3d(path, xyz, labels, rate=100.0, units="mm", residuals=None):
    """xyz: (F, K, 3) -> a .c3d file."""
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    c.add_parameter("POINT", "UNITS", units)
    pts = np.ones((4, xyz.shape[1], xyz.shape[0]))
    pts[:3] = xyz.transpose(2, 1, 0)
    c["data"]["points"] = pts
    if residuals is not None:
        c["data"]["meta_points"]["residuals"] = residuals.T[None]
        c["data"]["meta_points"]["camera_masks"] = np.zeros((7,) + residuals.T.shape, bool)
    c.write(str(path))
    return path


def test_single_marker_round_trip_float32(tmp_path):
    rng = np.random.default_rng(0)
    xyz = rng.uniform(-500, 500, size=(25, 2, 3))
    p = _write_c3d(tmp_path / "a.c3d", xyz, ["TIP", "OTHER"], rate=200.0)
    d = load_demonstration(p, markers=["TIP"])
    assert d.columns == ("x", "y", "z") and d.units == "mm"
    np.testing.assert_allclose(d.time, np.arange(25) / 200.0)
    np.testing.assert_allclose(d.data, xyz[:, 0].astype(np.float32), rtol=1e-6)
    dm = load_demonstration(p, markers="TIP", units="m")
    np.testing.assert_allclose(dm.data, xyz[:, 0] / 1000, rtol=1e-6)


def test_three_markers_recover_known_rotation_and_gaps(tmp_path):
    n = 40
    body = np.array([[0.0, 0, 0], [100, 0, 0], [0, 60, 0], [20, 30, 40]])  # mm
    truth = Rotation.from_euler("xyz", np.column_stack([np.linspace(0, 0.6, n),
                                                        np.linspace(0, -0.4, n),
                                                        np.linspace(0, 2.5, n)]))
    centre = np.column_stack([np.linspace(0, 300, n), np.zeros(n), 50 + np.zeros(n)])
    xyz = (np.einsum("fij,kj->fki", truth.as_matrix(), body - body.mean(0))
           + centre[:, None, :])
    residuals = np.zeros((n, 4))
    residuals[10, 2] = -1.0  # gap by residual
    xyz[20, 1] = np.nan  # gap by NaN
    p = _write_c3d(tmp_path / "b.c3d", xyz, ["A", "B", "C", "D"], residuals=residuals)
    d = load_demonstration(p)  # every marker: rigid body
    assert d.columns == ("x", "y", "z", "roll", "pitch", "yaw")
    assert np.isnan(d.data[[10, 20]]).all()
    ok = ~np.isnan(d.data).any(axis=1)
    assert ok.sum() == n - 2
    np.testing.assert_allclose(d.data[ok, :3], centre[ok], atol=1e-3)
    np.testing.assert_allclose(d.data[ok, 3:], truth.as_euler("xyz")[ok], atol=1e-5)
    # another reference frame: orientation relative to that frame's configuration
    dq = load_demonstration(p, markers=["A", "B", "C"], reference_frame=5, orientation="quat")
    rel = truth * truth[5].inv()
    got = Rotation.from_quat(dq.data[ok, 3:], scalar_first=True)
    assert np.max((got * rel[ok].inv()).magnitude()) < 1e-5


def test_c3d_errors(tmp_path, monkeypatch):
    xyz = np.random.default_rng(1).normal(size=(15, 3, 3))
    p = _write_c3d(tmp_path / "c.c3d", xyz, ["A", "B", "C"])
    with pytest.raises(InputError, match=r"marker label\(s\) 'Z' not in the file; labels are: "
                                         "A, B, C"):
        load_demonstration(p, markers=["A", "Z"])
    with pytest.raises(InputError, match="2 markers .* do not give a pose"):
        load_demonstration(p, markers=["A", "B"])
    raw = p.read_bytes()
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(InputError, match="corrupt or truncated C3D"):
        load_demonstration(bad)
    bad.write_bytes(b"garbage" * 100)
    with pytest.raises(InputError, match="not a C3D file"):
        load_demonstration(bad)
    short = _write_c3d(tmp_path / "s.c3d", xyz[:6], ["A", "B", "C"])
    with pytest.raises(InputError, match="too short to use"):
        load_demonstration(short, markers="A")
    monkeypatch.setitem(sys.modules, "ezc3d", None)
    with pytest.raises(InputError, match=r"reading \.c3d files needs the c3d extra \(ezc3d is not "
                                         r"installed\): pip install 'keytraj\[c3d\]'"):
        load_demonstration(p)


# ----------------------------------------------------------------- declared size
def _fuzz_seed(tmp_path):
    """The 60-frame, 3-marker float file of the fuzzing corpus (ezc3d pads it to 4608 bytes:
    header and parameters 1536, then 60 frames of 3 points x 4 words x 4 bytes = 2880)."""
    from fuzz import fuzzlib

    p = fuzzlib.write_c3d(tmp_path / "seed.c3d")
    assert p.stat().st_size == 4608
    return p


def test_c3d_cut_to_90_percent_is_refused_not_read_as_54_frames(tmp_path):
    raw = _fuzz_seed(tmp_path).read_bytes()
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(raw[:int(0.9 * len(raw))])
    with pytest.raises(InputError) as err:
        load_demonstration(cut)
    assert str(err.value) == (f"{cut}: corrupt or truncated C3D file (4147 bytes, but its "
                              "header declares 60 frames needing 4416)")


def test_c3d_cut_exactly_at_its_last_frame_is_read_whole(tmp_path):
    raw = _fuzz_seed(tmp_path).read_bytes()
    exact = tmp_path / "exact.c3d"
    exact.write_bytes(raw[:4416])                       # 1536 + 60 * 3 * 4 * 4
    assert load_demonstration(exact).n_samples == 60
    exact.write_bytes(raw[:4415])
    with pytest.raises(InputError, match=r"\(4415 bytes, but its header declares 60 frames "
                                         r"needing 4416\)"):
        load_demonstration(exact)


def _header(tmp_path, *, points=3, analog=0, first=1, last=60, scale=-1.0, data_block=4,
            param_block=2, processor=84, size=None, name="h.c3d"):
    """A C3D header block and parameter-section start with the given words, padded to
    ``size`` bytes: what :func:`keytraj.io._c3d._check_size` reads."""
    import struct

    head = bytearray(512)
    head[0], head[1] = param_block, 0x50
    head[2:10] = struct.pack("<4H", points, analog, first, last)
    head[12:16] = struct.pack("<f", scale)
    head[16:18] = struct.pack("<H", data_block)
    params = bytes([1, 80, 1, processor]) + bytes(508)
    body = bytes(head) + params
    size = len(body) if size is None else size
    p = tmp_path / name
    p.write_bytes(body[:size] + bytes(max(0, size - len(body))))
    return p


@pytest.mark.parametrize("points, analog, scale, per_frame", [
    (3, 0, -1.0, 48),      # 4 words per point, 4-byte floats
    (3, 0, 0.1, 24),       # 2-byte integers
    (2, 5, -1.0, 52),      # analog words count once each
    (1, 4, 0.5, 16),
    (0, 6, -0.01, 24),
])
def test_check_size_words_per_frame(tmp_path, points, analog, scale, per_frame):
    from keytraj.io._c3d import _check_size

    needed = 3 * 512 + 10 * per_frame
    ok = _header(tmp_path, points=points, analog=analog, last=10, scale=scale, size=needed)
    assert _check_size(ok) == 10
    short = _header(tmp_path, points=points, analog=analog, last=10, scale=scale,
                    size=needed - 1, name="short.c3d")
    with pytest.raises(InputError, match=rf"\({needed - 1} bytes, but its header declares 10 "
                                         rf"frames needing {needed}\)"):
        _check_size(short)


def test_check_size_frame_range(tmp_path):
    from keytraj.io._c3d import _check_size

    # frames first..last inclusive
    assert _check_size(_header(tmp_path, first=5, last=5, size=1536 + 48)) == 1
    assert _check_size(_header(tmp_path, first=3, last=7, size=1536 + 5 * 48)) == 5
    with pytest.raises(InputError, match="declares 5 frames needing 1776"):
        _check_size(_header(tmp_path, first=3, last=7, size=1536 + 5 * 48 - 1))
    # no frame count to check: last < first, last = 0xFFFF (more than 65535 frames)
    assert _check_size(_header(tmp_path, first=8, last=7, size=1536)) is None
    assert _check_size(_header(tmp_path, first=1, last=0xFFFF, size=1536)) is None
    # only Intel-ordered files (processor type 84) are checked frame by frame
    assert _check_size(_header(tmp_path, processor=85, size=1536)) is None
    assert _check_size(_header(tmp_path, processor=86, size=1536)) is None


def test_check_size_data_start(tmp_path):
    from keytraj.io._c3d import _check_size

    with pytest.raises(InputError) as err:
        _check_size(_header(tmp_path, data_block=1, size=4000))
    assert str(err.value).endswith("corrupt or truncated C3D file (4000 bytes, but its data "
                                   "should start at byte 0)")
    with pytest.raises(InputError, match=r"\(1535 bytes, but its data should start at byte "
                                         r"1536\)"):
        _check_size(_header(tmp_path, last=0xFFFF, size=1535))
    assert _check_size(_header(tmp_path, data_block=2, last=0xFFFF, size=1024)) is None
    with pytest.raises(InputError, match="not a C3D file"):
        _check_size(_header(tmp_path, size=511))
    bad = _header(tmp_path, size=1536)
    raw = bytearray(bad.read_bytes())
    raw[1] = 0x51
    bad.write_bytes(bytes(raw))
    with pytest.raises(InputError, match=r"not a C3D file \(no C3D header\)"):
        _check_size(bad)


def test_header_frame_count_is_bounded_by_max_frames(tmp_path):
    p = _fuzz_seed(tmp_path)
    assert load_demonstration(p, max_frames=60).n_samples == 60
    with pytest.raises(InputError, match="60 frames is more than the limit of 59"):
        load_demonstration(p, max_frames=59)
