"""keytraj.io._c3d.check_parameters on parameter sections built record by record (the C3D
manual's layout), each rule beside the accepted case; and the child-process reader's
guards. Needs no ezc3d: check_parameters reads the bytes itself."""
import os
import struct

import numpy as np
import pytest

from keytraj._validation import InputError
from keytraj.io import _c3d
from keytraj.io._c3d import check_parameters


def group(name, gid, desc=b"", order="<"):
    """A group record: int8 name length, int8 -id, name, int16 offset, description."""
    return (struct.pack("bb", len(name), -gid) + name
            + struct.pack(order + "h", 2 + 1 + len(desc)) + bytes([len(desc)]) + desc)


def param(name, gid, elem, dims, data, desc=b"", order="<"):
    """A parameter record: ..., int8 element size, int8 dimensions, dims, data, description."""
    body = struct.pack("bb", elem, len(dims)) + bytes(dims) + data
    return (struct.pack("bb", len(name), gid) + name
            + struct.pack(order + "h", 2 + len(body) + 1 + len(desc)) + body
            + bytes([len(desc)]) + desc)


def labels(names, width=4):
    return param(b"LABELS", 1, -1, [width, len(names)],
                 b"".join(n.ljust(width) for n in names))


def c3d_file(tmp_path, records, *, points=3, n_blocks=1, data_block=None, name="p.c3d",
             last_offset_zero=True, processor=84):
    """A file: the header block, then the parameter section at block 2 holding ``records``
    (the last one's offset set to 0, "the last record"), padded to whole blocks."""
    recs = list(records)
    if last_offset_zero and recs:
        r = recs[-1]
        n = abs(struct.unpack("b", r[:1])[0])
        recs[-1] = r[:2 + n] + struct.pack("<h", 0) + r[4 + n:]
    section = bytes([1, 80, n_blocks, processor]) + b"".join(recs) + b"\0\0"
    blocks = -(-len(section) // 512)
    section += bytes(blocks * 512 - len(section))
    head = bytearray(512)
    head[0], head[1] = 2, 0x50
    head[2:10] = struct.pack((">" if processor == 86 else "<") + "4H", points, 0, 1, 10)
    head[12:16] = struct.pack("<f", -1.0)
    head[16:18] = struct.pack("<H", data_block or 2 + blocks)
    p = tmp_path / name
    p.write_bytes(bytes(head) + section)
    return p


def used(n):
    return param(b"USED", 1, 2, [], struct.pack("<H", n))


def test_a_well_formed_section_passes(tmp_path):
    p = c3d_file(tmp_path, [group(b"POINT", 1, b"points"), used(3), labels([b"A", b"B", b"C"]),
                            param(b"RATE", 1, 4, [], struct.pack("<f", 100.0), b"Hz")])
    assert check_parameters(p) is None


def test_used_against_the_header_and_the_labels(tmp_path):
    ok = [group(b"POINT", 1), used(3), labels([b"A", b"B", b"C"])]
    check_parameters(c3d_file(tmp_path, ok))
    with pytest.raises(InputError, match=r"POINT:USED is 3 but the header declares 2 points"):
        check_parameters(c3d_file(tmp_path, ok, points=2))
    short = [group(b"POINT", 1), used(3), labels([b"A", b"B"])]
    with pytest.raises(InputError) as err:
        check_parameters(c3d_file(tmp_path, short))
    assert str(err.value).endswith("corrupt C3D file (POINT:USED is 3 but POINT:LABELS has 2 "
                                   "labels)")
    # more labels in LABELS2 (files of more than 255 points): accepted
    more = short + [param(b"LABELS2", 1, -1, [4, 1], b"C   ")]
    check_parameters(c3d_file(tmp_path, more))
    # a LABELS2 of another group does not count
    other = short + [group(b"ANALOG", 2), param(b"LABELS2", 2, -1, [4, 1], b"C   ")]
    with pytest.raises(InputError, match="POINT:LABELS has 2 labels"):
        check_parameters(c3d_file(tmp_path, other))
    # no points, no labels needed; no USED at all: nothing to compare
    check_parameters(c3d_file(tmp_path, [group(b"POINT", 1), used(0)], points=0))
    check_parameters(c3d_file(tmp_path, [group(b"POINT", 1)], points=7))
    with pytest.raises(InputError, match=r"POINT:USED is not an integer"):
        check_parameters(c3d_file(tmp_path, [group(b"POINT", 1),
                                             param(b"USED", 1, 1, [], b"\x03")]))


def test_the_section_ends_where_the_data_starts_whatever_its_block_count(tmp_path):
    """Byte 2 (the block count) under-reports: the records of the second block are read."""
    pad = [param(b"PAD%d" % k, 1, 1, [200], bytes(200)) for k in range(3)]   # > 512 bytes
    recs = [group(b"POINT", 1), *pad, used(3), labels([b"A", b"B", b"C"])]
    p = c3d_file(tmp_path, recs, n_blocks=1)
    assert p.stat().st_size == 512 + 1024 and len(b"".join(recs[:4])) > 512
    assert check_parameters(p) is None
    short = [group(b"POINT", 1), *pad, used(3), labels([b"A", b"B"])]
    with pytest.raises(InputError, match="POINT:LABELS has 2 labels"):
        check_parameters(c3d_file(tmp_path, short, n_blocks=1))


def test_record_refusals(tmp_path):
    with pytest.raises(InputError, match=r"no POINT group in the parameter section"):
        check_parameters(c3d_file(tmp_path, [group(b"ANALOG", 2)]))
    with pytest.raises(InputError, match=r"a record with group id 0 at byte 516 "):
        check_parameters(c3d_file(tmp_path, [struct.pack("bb", 4, 0) + b"NAME" + b"\0\0"],
                                  last_offset_zero=False))
    # a record whose name runs past the end of the section: the section is one block
    # (the data start at block 3), and a record starts 10 bytes before its end
    pad = param(b"PAD", 1, 1, [4, 119], bytes(476))           # bytes 14 to 502
    tail = struct.pack("bb", 20, -2) + b"X" * 8               # 20 characters, 8 left
    p = c3d_file(tmp_path, [group(b"POINT", 1), pad, tail], data_block=3,
                 last_offset_zero=False)
    assert 4 + len(group(b"POINT", 1)) + len(pad) == 502
    with pytest.raises(InputError, match=r"a record running past the section at byte 1014 "):
        check_parameters(p)


def test_description_and_data_bounds(tmp_path):
    with pytest.raises(InputError, match=r"record 'POINT' with a description of -3 bytes"):
        check_parameters(c3d_file(tmp_path, [group(b"POINT", 1)[:-1] + b"\xfd", used(0)],
                                  points=0))
    big = param(b"BIG", 1, 4, [10], bytes(8))       # declares 40 bytes, its record holds 8
    with pytest.raises(InputError, match=r"parameter 'BIG' declaring 40 bytes of data beyond "
                                         "its record"):
        check_parameters(c3d_file(tmp_path, [group(b"POINT", 1), big, used(3)]))
    odd = param(b"ODD", 1, 3, [], b"abc")
    with pytest.raises(InputError, match=r"parameter 'ODD' with element size 3 and 0 "
                                         "dimensions"):
        check_parameters(c3d_file(tmp_path, [group(b"POINT", 1), odd]))


# ---------------------------------------------------------- the reader's guards
def test_child_output_is_silenced(tmp_path, monkeypatch, capfd):
    """Whatever ezc3d prints in the child (on stdout or stderr) never reaches the user."""
    pytest.importorskip("ezc3d")

    def noisy(path):
        os.write(1, b"noise on stdout\n")
        os.write(2, b"noise on stderr\n")
        raise RuntimeError("cannot read: details")

    p = tmp_path / "a.c3d"
    p.write_bytes(b"x")
    monkeypatch.setattr(_c3d, "_ezc3d_arrays", noisy)
    with pytest.raises(InputError) as err:
        _c3d._read_isolated(p)
    assert str(err.value) == f"{p}: corrupt or truncated C3D file (cannot read)"
    out, errout = capfd.readouterr()
    assert "noise" not in out and "noise" not in errout


def test_child_timeout_grows_with_the_file(tmp_path, monkeypatch):
    pytest.importorskip("ezc3d")
    import time

    p = tmp_path / "a.c3d"
    p.write_bytes(bytes(500_000))                         # 0.5 MB
    monkeypatch.setattr(_c3d, "C3D_TIMEOUT", 0.3)
    monkeypatch.setattr(_c3d, "_C3D_TIMEOUT_PER_MB", 2.4)     # + 1.2 s
    monkeypatch.setattr(_c3d, "_ezc3d_arrays", lambda path: time.sleep(60))
    with pytest.raises(InputError, match=r"did not finish reading it in 2 s\)"):
        _c3d._read_isolated(p)


def test_in_process_reader_error_keeps_the_first_part_of_the_message(tmp_path, monkeypatch):
    pytest.importorskip("ezc3d")
    from fuzz import fuzzlib

    p = fuzzlib.write_c3d(tmp_path / "a.c3d")

    def fails(path):
        raise RuntimeError("Could not read the file: at byte 12: bad")

    monkeypatch.setattr(_c3d, "_ezc3d_arrays", fails)
    with pytest.raises(InputError) as err:
        _c3d.read_c3d(p, isolated=False)
    assert str(err.value) == f"{p}: corrupt or truncated C3D file (Could not read the file)"

    def empty(path):
        raise OSError("")

    monkeypatch.setattr(_c3d, "_ezc3d_arrays", empty)
    with pytest.raises(InputError, match=r"corrupt or truncated C3D file \(OSError\)"):
        _c3d.read_c3d(p, isolated=False)


def test_reference_frame_bounds(tmp_path):
    pytest.importorskip("ezc3d")
    from fuzz import fuzzlib

    from keytraj.io import load_demonstration

    p = fuzzlib.write_c3d(tmp_path / "a.c3d")            # 60 frames, 3 markers
    d = load_demonstration(p, reference_frame=59)
    np.testing.assert_allclose(d.data[59, 3:], 0.0, atol=1e-6)   # identity at the reference
    for bad in (60, 65):
        with pytest.raises(ValueError, match=rf"reference_frame={bad} should be < the number "
                                             "of frames 60"):
            load_demonstration(p, reference_frame=bad)


def test_big_endian_sections_are_read_big_endian(tmp_path):
    """Processor type 86 (MIPS): offsets, POINT:USED and the header's point count are
    big-endian."""
    recs = [group(b"POINT", 1, order=">"),
            param(b"USED", 1, 2, [], struct.pack(">H", 3), order=">"),
            param(b"LABELS", 1, -1, [4, 3], b"A   B   C   ", order=">")]
    assert check_parameters(c3d_file(tmp_path, recs, processor=86)) is None
    recs[1] = param(b"USED", 1, 2, [], struct.pack(">H", 4), order=">")
    with pytest.raises(InputError, match="POINT:USED is 4 but the header declares 3 points"):
        check_parameters(c3d_file(tmp_path, recs, processor=86))
    with pytest.raises(InputError, match="unknown processor type 87"):
        check_parameters(c3d_file(tmp_path, recs, processor=87))


def test_record_bounds(tmp_path):
    point = group(b"POINT", 1)
    # a negative offset to the next record
    neg = bytearray(param(b"RATE", 1, 4, [], struct.pack("<f", 100.0)))
    neg[2 + 4:2 + 4 + 2] = struct.pack("<h", -8)
    with pytest.raises(InputError, match=r"record 'RATE' pointing outside the section at byte "
                                         r"526 "):
        check_parameters(c3d_file(tmp_path, [point, bytes(neg)], last_offset_zero=False))
    # an offset past the end of the section
    far = bytearray(param(b"RATE", 1, 4, [], struct.pack("<f", 100.0)))
    far[2 + 4:2 + 4 + 2] = struct.pack("<h", 2000)
    with pytest.raises(InputError, match=r"record 'RATE' pointing outside the section"):
        check_parameters(c3d_file(tmp_path, [point, bytes(far)], last_offset_zero=False))
    # a parameter record that ends right after its offset: no room for its sizes
    stub = struct.pack("bb", 4, 1) + b"RATE" + struct.pack("<h", 2)
    with pytest.raises(InputError, match=r"parameter 'RATE' shorter than its header"):
        check_parameters(c3d_file(tmp_path, [point, stub, used(3)], last_offset_zero=False))
    # a group record that ends right after its offset: no room for its description
    gstub = struct.pack("bb", 5, -1) + b"POINT" + struct.pack("<h", 2)
    with pytest.raises(InputError, match=r"group 'POINT' shorter than its header"):
        check_parameters(c3d_file(tmp_path, [gstub, used(3)], last_offset_zero=False))
    # a description that runs past its record (8 characters in a record holding 2)
    long_desc = bytearray(group(b"POINT", 1, b"ab"))
    long_desc[2 + 5 + 2] = 8
    with pytest.raises(InputError, match=r"record 'POINT' with a description of 8 bytes"):
        check_parameters(c3d_file(tmp_path, [bytes(long_desc), used(3)],
                                  last_offset_zero=False))
    exact = group(b"POINT", 1, b"ab")          # the description fills the record exactly
    assert check_parameters(c3d_file(tmp_path, [exact, used(0)], points=0)) is None


def test_parameter_section_at_block_0_is_refused(tmp_path):
    """Was ``keytraj: error: invalid argument``, naming no file (a seek to byte -512)."""
    from keytraj.io import load_demonstration

    p = c3d_file(tmp_path, [group(b"POINT", 1), used(3), labels([b"A", b"B", b"C"])])
    raw = bytearray(p.read_bytes())
    raw[0] = 0
    p.write_bytes(bytes(raw))
    pytest.importorskip("ezc3d")
    with pytest.raises(InputError) as err:
        load_demonstration(p)
    assert str(err.value) == (f"{p}: corrupt C3D file (its header puts the parameter "
                              "section at block 0)")
