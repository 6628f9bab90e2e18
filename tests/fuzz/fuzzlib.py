"""The fuzzing machinery shared by ``tests/fuzz`` and ``benchmarks/fuzz.py``.

* :func:`make_corpus` writes one small, valid seed of every input format (CSV,
  ``.dat``, NPZ, C3D through ezc3d, ROS 1 bag and ROS 2 bag folder through rosbags)
  and a model file saved by ``keytraj learn --model``.
* :data:`MUTATORS` maps a format to the mutations that apply to it: truncation,
  byte flips, inserted lines, extreme values, wrong shapes and dtypes, declared
  sizes, broken metadata.  Each takes the seed's bytes (or arrays) and a
  ``numpy.random.Generator`` and returns a description and the mutated file.
* :func:`run_case` runs the command on a mutated file in-process (``keytraj.cli.main``
  through click's ``CliRunner``) and :func:`classify` sorts the run into

  ``ok``
      exit 0, no traceback, the outputs written;
  ``clean``
      exit 2, exactly one ``keytraj: error: <file>: <problem>`` line on stderr (after
      any ``keytraj: warning:`` lines) naming one of the user's paths, no traceback,
      the outputs (pre-filled with a sentinel) and inputs untouched, no temporary
      file left behind;
  ``failure``
      anything else: an exception escaping the CLI, another exit status, a
      traceback, several error lines, a message naming no user path, a changed
      output, a stale temporary file, or a run longer than the time limit.

Everything is deterministic for a given seed.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import re
import shutil
import signal
import struct
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

N_FRAMES = 60
RATE = 100.0
#: Seconds one in-process run may take before it counts as a hang.
TIME_LIMIT = 60
SENTINEL = b"sentinel: an output from before this run\n"

FORMATS = ("csv", "dat", "npz", "c3d", "ros1", "ros2", "model")


# ------------------------------------------------------------------------- the corpus
def _motion(k):
    """A smooth 6-D tool motion, demonstration ``k``: positions in mm, angles in rad."""
    t = np.arange(N_FRAMES) / RATE
    s = t / t[-1]
    xyz = np.column_stack([200 * s + 3 * k, 50 * np.sin(2 * np.pi * s), 20 * s ** 2])
    rpy = np.column_stack([0.3 * s, -0.2 * s, 0.5 * np.sin(np.pi * s) + 0.01 * k])
    return t, xyz, rpy


def write_csv(path, k=0):
    t, xyz, rpy = _motion(k)
    rows = np.column_stack([t, xyz])
    text = "t,x,y,z\n" + "".join(",".join(f"{v:.6f}" for v in r) + "\n" for r in rows)
    Path(path).write_text(text)
    return path


def write_dat(path, k=0):
    t, xyz, rpy = _motion(k)
    rows = np.column_stack([t, xyz, rpy])
    text = "# a tracker log\nt x y z roll pitch yaw\n" + "".join(
        " ".join(f"{v:.6f}" for v in r) + "\n" for r in rows)
    Path(path).write_text(text)
    return path


def npz_arrays(k=0):
    t, xyz, rpy = _motion(k)
    return {"time": t, "data": np.column_stack([xyz, rpy]),
            "columns": np.array(["x", "y", "z", "roll", "pitch", "yaw"]),
            "units": np.array("mm")}


def npz_bytes(arrays, compress=False) -> bytes:
    """An ``.npz`` of ``arrays`` that is byte-for-byte the same on every run.

    ``np.savez`` stamps each member with the current time; here every member is
    dated 1980-01-01, so that a seed and its mutations do not depend on the clock.
    """
    buf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, "w", compression=method) as z:
        for name, value in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = method
            z.writestr(info, member.getvalue())
    return buf.getvalue()


def write_npz(path, k=0, arrays=None):
    Path(path).write_bytes(npz_bytes(npz_arrays(k) if arrays is None else arrays))
    return path


def write_c3d(path, k=0):
    import ezc3d
    from scipy.spatial.transform import Rotation

    t, xyz, rpy = _motion(k)
    body = np.array([[0.0, 0, 0], [80, 0, 0], [0, 50, 0]])
    rot = Rotation.from_euler("xyz", rpy).as_matrix()
    markers = np.einsum("fij,kj->fki", rot, body - body.mean(0)) + xyz[:, None, :]
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [RATE]
    c["parameters"]["POINT"]["LABELS"]["value"] = ("A", "B", "C")
    c.add_parameter("POINT", "UNITS", "mm")
    pts = np.ones((4, 3, N_FRAMES))
    pts[:3] = markers.transpose(2, 1, 0)
    c["data"]["points"] = pts
    c.write(str(path))
    return path


def _pose_msgs(ts, k, ros1):
    from scipy.spatial.transform import Rotation

    t, xyz, rpy = _motion(k)
    T = ts.types
    quats = Rotation.from_euler("xyz", rpy).as_quat()
    out = []
    for i in range(N_FRAMES):
        ns = int(round((3.0 + t[i]) * 1e9))
        stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)
        header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="world",
                                          **({"seq": i} if ros1 else {}))
        x, y, z, w = quats[i]
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](*(xyz[i] / 1000)),
            orientation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))
        out.append((ns, T["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)))
    return out


def write_ros1(path, k=0):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as w:
        msgs = _pose_msgs(ts, k, True)
        c = w.add_connection("/tool", msgs[0][1].__msgtype__, typestore=ts)
        for t, m in msgs:
            w.write(c, t, ts.serialize_ros1(m, m.__msgtype__))
    return path


def write_ros2(path, k=0):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(path, version=9) as w:
        msgs = _pose_msgs(ts, k, False)
        c = w.add_connection("/tool", msgs[0][1].__msgtype__, typestore=ts)
        for t, m in msgs:
            w.write(c, t, ts.serialize_cdr(m, m.__msgtype__))
    return path


_WRITERS = {"csv": (write_csv, ".csv"), "dat": (write_dat, ".dat"), "npz": (write_npz, ".npz"),
            "c3d": (write_c3d, ".c3d"), "ros1": (write_ros1, ".bag"), "ros2": (write_ros2, "")}


def make_corpus(folder) -> dict:
    """Write two valid demonstrations of every format and one model file into ``folder``.

    Returns ``{format: [path, path]}`` and ``"model": [path]``.
    """
    from click.testing import CliRunner

    from keytraj.cli import cli

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    corpus = {}
    for fmt, (writer, ext) in _WRITERS.items():
        corpus[fmt] = [writer(folder / f"seed{k}_{fmt}{ext}", k) for k in range(2)]
    model = folder / "seed_model.npz"
    res = CliRunner().invoke(cli, ["learn", *map(str, corpus["csv"]), "-o",
                                   str(folder / "seed_out.csv"), "--model", str(model), "-q"])
    if res.exit_code != 0:
        raise RuntimeError(f"the model seed could not be made: {res.output}")
    # the model records CPU times and the corpus paths: fix them, so that the seed (and
    # every mutation of it) is the same on every run
    z = np.load(model, allow_pickle=False)
    arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["__meta__"]))
    meta["scalars"]["timings_"] = {k: [0.0, 0.0] for k in meta["scalars"]["timings_"]}
    meta["scalars"]["sources_"] = [f"seed{k}_csv.csv" for k in range(2)]
    arrays["__meta__"] = np.array(json.dumps(meta))
    model.write_bytes(npz_bytes(arrays, compress=True))
    corpus["model"] = [model]
    return corpus


# -------------------------------------------------------------------------- mutators
EXTREMES = ["1e308", "-1e308", "inf", "-inf", "nan", "1e-320", "9" * 400, "0x1p10", "",
            "1e100", "-0", "1,5", "NaN", "1e", "--1", "\u00e9", "18446744073709551617"]
GARBAGE_LINES = ["", "#", "# comment", "1,2", "a,b,c,d", "nan,nan,nan,nan", "t,x,y,z",
                 "x" * 200_000, "#" + "c" * 200_000, "\x00\x01", "1 2 3", ",,,", '"', '"a,b',
                 "0,0,0,0,0,0,0,0,0", "\t", "\ufeff1,2,3,4", "1e308,1e308,1e308,1e308"]


def truncate(raw, rng):
    n = int(rng.integers(0, max(len(raw), 1)))
    return f"truncated to {n} of {len(raw)} bytes", raw[:n]


def flip(raw, rng, start=0, stop=None):
    raw = bytearray(raw)
    stop = len(raw) if stop is None else min(stop, len(raw))
    if stop <= start:
        return "no byte to flip", bytes(raw)
    k = int(rng.integers(1, 4))
    where = sorted(int(i) for i in rng.integers(start, stop, size=k))
    for i in where:
        raw[i] ^= int(rng.integers(1, 256))
    return f"{k} byte(s) flipped at {where}", bytes(raw)


def _lines(raw):
    return raw.decode("utf-8", "replace").split("\n")


def insert_line(raw, rng):
    lines = _lines(raw)
    i = int(rng.integers(0, len(lines) + 1))
    g = GARBAGE_LINES[int(rng.integers(len(GARBAGE_LINES)))]
    lines.insert(i, g)
    return f"line {i + 1} inserted: {g[:30]!r}", "\n".join(lines).encode("utf-8", "replace")


def extreme_value(raw, rng, sep=","):
    lines = _lines(raw)
    body = [i for i, line in enumerate(lines) if line and not line.startswith("#")][1:]
    i = body[int(rng.integers(len(body)))]
    cells = lines[i].split(sep) if sep else lines[i].split()
    j = int(rng.integers(len(cells)))
    v = EXTREMES[int(rng.integers(len(EXTREMES)))]
    cells[j] = v
    lines[i] = (sep or " ").join(cells)
    return f"line {i + 1} cell {j + 1} = {v[:20]!r}", "\n".join(lines).encode("utf-8", "replace")


def line_ends(raw, rng):
    end = ["\r", "\r\n", "\n\n", "\r\r\n"][int(rng.integers(4))]
    return f"line ends {end!r}", raw.replace(b"\n", end.encode())


def scale_time(raw, rng, sep=","):
    """Multiply the time column by a factor (1e-9: nanoseconds read as seconds...)."""
    factor = [1e-9, 1e9, -1.0, 0.0, 1e300][int(rng.integers(5))]
    lines = _lines(raw)
    out = []
    for line in lines:
        cells = line.split(sep) if sep else line.split()
        try:
            cells[0] = repr(float(cells[0]) * factor)
        except (ValueError, IndexError):
            pass
        out.append((sep or " ").join(cells))
    return f"time x {factor:g}", "\n".join(out).encode()


def _npz_bytes(arrays):
    return npz_bytes(arrays, compress=True)


def npz_shapes(raw, rng):
    """Wrong shapes and dtypes of one array of the seed's NPZ."""
    a = npz_arrays(0)
    name = ["time", "data", "columns", "units"][int(rng.integers(4))]
    v = a[name]
    choices = [
        ("1-D", lambda v: np.ravel(v)), ("3-D", lambda v: np.asarray(v)[None]),
        ("transposed", lambda v: np.asarray(v).T), ("empty", lambda v: np.asarray(v)[:0]),
        ("one row", lambda v: np.asarray(v)[:1]), ("strings", lambda v: np.asarray(v).astype(str)),
        ("complex", lambda v: np.asarray(v, dtype=complex) if np.asarray(v).dtype.kind != "U"
         else v), ("bool", lambda v: np.asarray(v).astype(bool)),
        ("float128", lambda v: np.asarray(v, dtype=np.longdouble) * np.longdouble(1e300) ** 20
         if np.asarray(v).dtype.kind == "f" else v),
        ("int8", lambda v: np.asarray(v).astype(np.int8) if np.asarray(v).dtype.kind == "f"
         else v),
        ("0-d", lambda v: np.asarray(np.ravel(v)[0])), ("missing", None),
        ("bytes", lambda v: np.asarray(v).astype("S")),
        ("huge", lambda v: np.full_like(v, 1e308) if np.asarray(v).dtype.kind == "f" else v),
        ("nan", lambda v: np.full_like(v, np.nan) if np.asarray(v).dtype.kind == "f" else v),
    ]
    what, fn = choices[int(rng.integers(len(choices)))]
    if fn is None:
        del a[name]
    else:
        try:
            with np.errstate(all="ignore"):
                a[name] = fn(v)
        except (ValueError, TypeError, OverflowError, IndexError):
            a[name] = v
    return f"array {name!r}: {what}", _npz_bytes(a)


def _set_npy_shape(raw, member, shape):
    """The NPZ ``raw`` with the header of ``member`` declaring ``shape`` (data unchanged)."""
    src = zipfile.ZipFile(io.BytesIO(raw))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == member + ".npy":
                head_len = struct.unpack("<H", data[8:10])[0]
                header = data[10:10 + head_len].decode("latin1")
                header = re.sub(r"'shape': \([^)]*\)", f"'shape': {tuple(shape)!r}", header)
                header = header.rstrip("\n").rstrip() + " "
                pad = (-(10 + len(header) + 1)) % 64
                header = header + " " * pad + "\n"
                data = data[:8] + struct.pack("<H", len(header)) + header.encode("latin1") + \
                    data[10 + head_len:]
            dst.writestr(zipfile.ZipInfo(info.filename, date_time=(1980, 1, 1, 0, 0, 0)), data)
    return buf.getvalue()


def declared_shape(raw, rng, members=("data", "time")):
    member = members[int(rng.integers(len(members)))]
    shape = [(10 ** 12, 2), (10 ** 6, 10 ** 6), (2 ** 62,), (0,), (N_FRAMES, 10 ** 9),
             (N_FRAMES * 2, 6), (3,)][int(rng.integers(7))]
    try:
        return f"{member!r} declares shape {shape}", _set_npy_shape(raw, member, shape)
    except KeyError:
        return "no such member", raw


def npy_renamed(raw, rng):
    buf = io.BytesIO()
    np.save(buf, npz_arrays(0)["data"])
    return "np.save output renamed .npz", buf.getvalue()


def zip_flip(raw, rng):
    """Flip bytes in the zip directory or a local header (not the compressed data)."""
    end = raw.rfind(b"PK\x01\x02")
    start = max(end - 200, 0) if rng.random() < 0.5 else 0
    return flip(raw, rng, start, start + 400)


def c3d_header(raw, rng):
    return flip(raw, rng, 0, 512)


def c3d_params(raw, rng):
    start = (raw[0] - 1) * 512 if raw and raw[0] else 512
    data_block = struct.unpack("<H", raw[16:18])[0] if len(raw) >= 18 else 3
    return flip(raw, rng, start, max(start + 1, (data_block - 1) * 512))


def c3d_declared(raw, rng):
    """Edit a size the header declares: points, analogs, first/last frame, data start."""
    raw = bytearray(raw)
    word = [1, 2, 3, 4, 8][int(rng.integers(5))]
    value = int([0, 1, 2, 255, 4096, 65535][int(rng.integers(6))])
    raw[2 * word:2 * word + 2] = struct.pack("<H", value)
    return f"header word {word + 1} = {value}", bytes(raw)


def c3d_values(raw, rng):
    """Extreme float32 values in the frame data."""
    data_block = struct.unpack("<H", raw[16:18])[0]
    start = (data_block - 1) * 512
    raw = bytearray(raw)
    v = [np.inf, -np.inf, np.nan, 3e38, 1e-45, 0.0][int(rng.integers(6))]
    n = int(rng.integers(1, 6))
    for i in rng.integers(start, max(start + 1, len(raw) - 4), size=n):
        i = start + ((int(i) - start) // 4) * 4
        raw[i:i + 4] = struct.pack("<f", v)
    return f"{n} float32 values set to {v}", bytes(raw)


def c3d_collinear(raw, rng):
    """Marker C moved onto the line through A and B (C = 2B - A) in every frame."""
    import ezc3d
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "x.c3d"
        p.write_bytes(raw)
        c = ezc3d.c3d(str(p))
        pts = c["data"]["points"]
        pts[:3, 2] = 2 * pts[:3, 1] - pts[:3, 0]
        c["data"]["points"] = pts
        c.write(str(p))
        return "collinear markers (C = 2B - A)", p.read_bytes()


def yaml_edit(raw, rng):
    """Broken ROS 2 metadata: a garbage line, a cut, a huge count, a bad key."""
    text = raw.decode("utf-8", "replace")
    k = int(rng.integers(5))
    if k == 0:
        lines = text.split("\n")
        i = int(rng.integers(len(lines)))
        lines.insert(i, ["  : :", "- [", "\t bad", "key: {", "message_count: x"][i % 5])
        return f"metadata.yaml: line {i + 1} inserted", "\n".join(lines).encode()
    if k == 1:
        return truncate(raw, rng)
    if k == 2:
        return "metadata.yaml: message_count 10**15", re.sub(
            r"message_count: \d+", "message_count: 1000000000000000", text).encode()
    if k == 3:
        return "metadata.yaml: version 999", re.sub(r"version: \d+", "version: 999",
                                                   text).encode()
    return flip(raw, rng)


def _meta(raw):
    z = np.load(io.BytesIO(raw), allow_pickle=False)
    arrays = {k: z[k] for k in z.files}
    return arrays, json.loads(str(arrays["__meta__"]))


def model_meta(raw, rng):
    """Broken ``__meta__``: a list, a missing or retyped key."""
    arrays, meta = _meta(raw)
    k = int(rng.integers(8))
    if k == 0:
        arrays["__meta__"] = np.array(json.dumps([1, 2, 3]))
        what = "__meta__ a JSON list"
    elif k == 1:
        meta["scalars"]["timings_"] = [1, 2]
        what = "timings_ a list"
    elif k == 2:
        key = sorted(meta["scalars"])[int(rng.integers(len(meta["scalars"])))]
        del meta["scalars"][key]
        what = f"scalar {key} removed"
    elif k == 3:
        key = sorted(meta["scalars"])[int(rng.integers(len(meta["scalars"])))]
        meta["scalars"][key] = ["x", None, 1e308][int(rng.integers(3))]
        what = f"scalar {key} retyped"
    elif k == 4:
        meta["params"]["no_such_param"] = 1
        what = "unknown parameter"
    elif k == 5:
        meta["format_version"] = "one"
        what = "format_version a string"
    elif k == 6:
        arrays["__meta__"] = np.array("{not json")
        what = "__meta__ not JSON"
    else:
        meta["scalars"]["delta_"] = 10 ** 12
        what = "delta_ 10**12"
    if k not in (0, 6):
        arrays["__meta__"] = np.array(json.dumps(meta))
    return what, _npz_bytes(arrays)


def model_arrays(raw, rng):
    """Wrong shapes, dtypes and values of the model's arrays."""
    arrays, meta = _meta(raw)
    names = sorted(k for k in arrays if k != "__meta__")
    k = int(rng.integers(9))
    if k == 0:
        arrays["trajectory_"] = arrays["trajectory_"][:, :2]
        what = "trajectory_ cut to 2 columns"
    elif k == 1:
        arrays["trajectory_"] = arrays["trajectory_"].ravel()
        what = "trajectory_ 1-D"
    elif k == 2:
        arrays["key_points_"] = arrays["key_points_"][..., :-1]
        what = "key_points_ missing a column"
    elif k == 3:
        name = [n for n in names if n.endswith(".offsets")][int(rng.integers(7))]
        arrays[name] = arrays[name][::-1].copy()
        what = f"{name} reversed"
    elif k == 4:
        arrays["trajectory_"] = arrays["trajectory_"].astype(str)
        what = "trajectory_ strings"
    elif k == 5:
        arrays["lengths_"] = np.full_like(arrays["lengths_"], 10 ** 12)
        what = "lengths_ 10**12"
    elif k == 6:
        arrays["time_"] = arrays["time_"][:-5]
        what = "time_ shorter than trajectory_"
    elif k == 7:
        name = names[int(rng.integers(len(names)))]
        del arrays[name]
        what = f"{name} removed"
    else:
        name = names[int(rng.integers(len(names)))]
        a = arrays[name]
        arrays[name] = a.reshape(-1)[:0] if rng.random() < 0.5 else np.asarray(a).T.copy()
        what = f"{name} emptied or transposed"
    return what, _npz_bytes(arrays)


def model_declared(raw, rng):
    member = ["trajectory_", "time_", "lengths_", "key_points_"][int(rng.integers(4))]
    shape = [(10 ** 12,), (10 ** 12, 6), (30_000_000, 6)][int(rng.integers(3))]
    return f"{member!r} declares shape {shape}", _set_npy_shape(raw, member, shape)


_TEXT = [truncate, flip, insert_line, extreme_value, line_ends, scale_time]
MUTATORS = {
    "csv": _TEXT,
    "dat": [truncate, flip, insert_line, lambda r, g: extreme_value(r, g, sep=None), line_ends,
            lambda r, g: scale_time(r, g, sep=None)],
    "npz": [truncate, flip, zip_flip, npz_shapes, declared_shape, npy_renamed],
    "c3d": [truncate, flip, c3d_header, c3d_params, c3d_params, c3d_declared, c3d_values,
            c3d_collinear],
    "ros1": [truncate, flip, flip],
    "ros2": [truncate, flip, yaml_edit, yaml_edit],
    "model": [truncate, flip, zip_flip, model_meta, model_arrays, model_arrays,
              model_declared],
}


# ---------------------------------------------------------------------------- running
@dataclass
class Case:
    """One mutation: its format, description, and the command that was run."""

    fmt: str
    what: str
    argv: list
    outcome: str = ""
    reason: str = ""
    stderr: str = ""
    extra: dict = field(default_factory=dict)


def _digest(path):
    p = Path(path)
    if p.is_dir():
        h = hashlib.sha256()
        for q in sorted(p.rglob("*")):
            h.update(str(q.relative_to(p)).encode())
            if q.is_file():
                h.update(q.read_bytes())
        return h.hexdigest()
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.exists() else None


def mutate_into(corpus, fmt, mutator, rng, folder):
    """Apply ``mutator`` to the seed of ``fmt``; return (description, the mutated input path)."""
    folder = Path(folder)
    seed = Path(corpus[fmt][-1])
    if fmt == "ros2":
        target = folder / "bad_ros2"
        shutil.copytree(seed, target)
        db = next(target.glob("*.db3"))
        is_yaml = mutator is yaml_edit
        victim = target / "metadata.yaml" if is_yaml else db
        what, new = mutator(victim.read_bytes(), rng)
        victim.write_bytes(new)
        return f"{victim.name}: {what}", target
    target = folder / ("bad" + seed.suffix)
    what, new = mutator(seed.read_bytes(), rng)
    target.write_bytes(new)
    return what, target


def command_for(corpus, fmt, bad, folder):
    """The argv, the output paths (pre-filled with :data:`SENTINEL`) and the input paths."""
    folder = Path(folder)
    if fmt == "model":
        out = folder / "figs"
        out.mkdir()
        (out / "fig08_generalized.png").write_bytes(SENTINEL)
        return ["plot", "--model", str(bad), "--out", str(out)], [out], [bad]
    out, model = folder / "out.csv", folder / "model.npz"
    out.write_bytes(SENTINEL)
    model.write_bytes(SENTINEL)
    good = corpus[fmt][0]
    argv = ["learn", str(good), str(bad), "-o", str(out), "--model", str(model), "-q"]
    return argv, [out, model], [good, bad]


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout()


def invoke(argv):
    """Run ``keytraj argv`` in-process: ``(exit_code, stdout, stderr, exception)``."""
    from click.testing import CliRunner

    from keytraj.cli import cli

    runner = CliRunner()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(TIME_LIMIT)
    try:
        res = runner.invoke(cli, argv, catch_exceptions=True)
    except _Timeout:
        return None, "", "", _Timeout(f"no answer in {TIME_LIMIT} s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    exc = res.exception if not isinstance(res.exception, SystemExit) else None
    if isinstance(exc, _Timeout):
        exc = _Timeout(f"no answer in {TIME_LIMIT} s")
    return res.exit_code, res.stdout, res.stderr, exc


_ERROR = re.compile(r"^keytraj: error: (.+)$")


def classify(code, stdout, stderr, exc, outputs, before, inputs, inputs_before, names):
    """``(outcome, reason)`` of one run; see the module docstring.

    ``before`` / ``inputs_before``: digests of the outputs and inputs before the run;
    ``names``: the user's paths, one of which the error line must name.
    """
    if exc is not None:
        return "failure", f"{type(exc).__name__}: {exc}"[:300]
    text = stderr + stdout
    if "Traceback" in text or re.search(r'File ".*", line \d+', text):
        return "failure", "a traceback or source location in the output"
    changed_in = [str(p) for p, d in zip(inputs, inputs_before) if _digest(p) != d]
    if changed_in:
        return "failure", f"input changed: {changed_in[0]}"
    stale = [str(q) for p in outputs for q in (Path(p).parent.glob(".*.tmp"))]
    stale += [str(q) for p in outputs if Path(p).is_dir() for q in Path(p).glob(".*.tmp")]
    if stale:
        return "failure", f"temporary file left behind: {stale[0]}"
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    if code == 0:
        if any(not ln.startswith("keytraj: warning: ") for ln in lines):
            return "failure", f"exit 0 with stderr line {lines[0][:120]!r}"
        if any(_digest(p) == d for p, d in zip(outputs, before)):
            return "failure", "exit 0 but an output was not written"
        return "ok", ""
    if code != 2:
        return "failure", f"exit status {code}"
    rest = [ln for ln in lines if not ln.startswith("keytraj: warning: ")]
    if len(rest) != 1 or not _ERROR.match(rest[0]):
        return "failure", f"{len(rest)} non-warning stderr lines: {rest[:2]!r}"[:300]
    message = _ERROR.match(rest[0]).group(1)
    if not any(message.startswith(f"{n}: ") or message.startswith(f"{n} (and ")
               for n in names):
        return "failure", f"the error names none of the user's paths: {rest[0][:200]!r}"
    bare = message
    for n in sorted(names, key=len, reverse=True):
        bare = bare.replace(n, "")
    if re.search(r"\.tmp\b|\.keytraj-", bare):
        return "failure", f"the error names a temporary file: {rest[0][:200]!r}"
    changed = [str(p) for p, d in zip(outputs, before) if _digest(p) != d]
    if changed:
        return "failure", f"output changed by a failed run: {changed[0]}"
    return "clean", ""


def run_case(corpus, fmt, mutator, rng, folder) -> Case:
    """Mutate the seed of ``fmt`` with ``mutator``, run the command, classify the run."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    what, bad = mutate_into(corpus, fmt, mutator, rng, folder)
    argv, outputs, inputs = command_for(corpus, fmt, bad, folder)
    case = Case(fmt, what, argv)
    before = [_digest(p) for p in outputs]
    inputs_before = [_digest(p) for p in inputs]
    code, out, err, exc = invoke(argv)
    names = [str(p) for p in inputs + outputs]
    case.outcome, case.reason = classify(code, out, err, exc, outputs, before, inputs,
                                         inputs_before, names)
    case.stderr = err.strip().splitlines()[-1] if err.strip() else ""
    return case


def sample(corpus, n, seed, workdir):
    """``n`` cases, formats and mutators drawn in turn from ``numpy`` seed ``seed``."""
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n):
        fmt = FORMATS[i % len(FORMATS)]
        mutators = MUTATORS[fmt]
        mutator = mutators[int(rng.integers(len(mutators)))]
        folder = Path(workdir) / f"case{i:05d}"
        try:
            cases.append(run_case(corpus, fmt, mutator, rng, folder))
        finally:
            shutil.rmtree(folder, ignore_errors=True)
    return cases


def counts(cases):
    """``{format: {"ok": n, "clean": n, "failure": n}}``."""
    table = {f: {"ok": 0, "clean": 0, "failure": 0} for f in FORMATS}
    for c in cases:
        table[c.fmt][c.outcome] += 1
    return table


def env_has(module):
    try:
        __import__(module)
        return True
    except ImportError:
        return False


os.environ.setdefault("MPLBACKEND", "Agg")


# ------------------------------------------------------- helpers of the regression tests
SRC = str(Path(__file__).resolve().parents[2] / "src")  # for subprocesses


def outcome(argv, outputs, inputs, names=None):
    """Run ``keytraj argv`` in-process; return ``(outcome, reason, stderr)``."""
    before = [_digest(p) for p in outputs]
    inputs_before = [_digest(p) for p in inputs]
    code, out, err, exc = invoke([str(a) for a in argv])
    names = [str(p) for p in (names or list(inputs) + list(outputs))]
    got, reason = classify(code, out, err, exc, outputs, before, inputs, inputs_before, names)
    return got, reason, err


def learn(corpus, bad, tmp_path, fmt="csv", extra=()):
    """``keytraj learn`` on a seed of ``fmt`` and ``bad``, outputs pre-filled; see outcome."""
    out, model = tmp_path / "out.csv", tmp_path / "model.npz"
    out.write_bytes(SENTINEL)
    model.write_bytes(SENTINEL)
    argv = ["learn", corpus[fmt][0], bad, "-o", out, "--model", model, "-q", *extra]
    return outcome(argv, [out, model], [corpus[fmt][0], bad])


def assert_clean(result, match=None):
    """The run is a clean error (one ``keytraj: error:`` line naming a file), with ``match``."""
    got, reason, err = result
    assert got == "clean", f"{reason}\n{err}"
    if match is not None:
        assert match in err, err


def assert_ok(result):
    """The run succeeded and wrote its outputs."""
    got, reason, err = result
    assert got == "ok", f"{reason}\n{err}"
