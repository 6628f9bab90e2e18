"""Reader for motion-capture ``.c3d`` files (through the optional ``ezc3d`` package).

* ``markers`` chooses point labels (default: every label in the file).
* One marker gives ``x, y, z`` (the marker's position).
* Three or more markers are treated as one rigid body: in every frame the
  marker set is fitted against its configuration in frame ``reference_frame``
  by Kabsch/SVD (:func:`keytraj.orientation.rigid_fit`).  The pose is the
  marker centroid (``x, y, z``) and the fitted rotation, as ``roll, pitch, yaw``
  or ``qw, qx, qy, qz`` (``orientation``), relative to the reference frame's
  marker configuration (so the orientation is the identity at ``reference_frame``).
  Two markers do not fix an orientation and are refused.
* A marker is missing in a frame when its coordinates are NaN or its
  residual is negative (ezc3d's convention for gaps); a frame missing any
  chosen marker is a dropout (NaN row).
* Time is ``k / POINT:RATE`` seconds; units come from ``POINT:UNITS``
  ("mm" or "m", otherwise unknown).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .. import orientation as _ori
from .._runtime.extras import require
from .._validation import InputError, check_frames, check_int, resolve_max_frames
from ._columns import quaternion_block
from ._demonstration import finalize

__all__ = ["read_c3d"]


def _import_ezc3d(path):
    return require("ezc3d", "c3d", "reading .c3d files", path=path)


def _check_size(path):
    """Refuse a file shorter than its header says, before ezc3d reads it.

    ezc3d reads a file cut inside its frame data as a shorter recording, and can
    loop forever on one cut inside the parameter section. The C3D header (the
    first 512-byte block, 16-bit words) gives the parameter block (byte 0), the
    magic 0x50 (byte 1), the points and analog values per frame (words 2-3), the
    first and last frame (words 4-5), the scale factor (words 7-8: negative means
    4-byte floats, else 2-byte integers) and the first data block (word 9). The
    frame-size check is made for Intel-ordered files (processor type 84), which
    is what ezc3d and most systems write; the data start is checked for all.
    """
    import os
    import struct

    try:
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            head = fh.read(512)
            param_block = head[0] if head else 0
            fh.seek(max(param_block - 1, 0) * 512)
            param_head = fh.read(4)
    except OSError as err:
        raise InputError(f"cannot read file: {err.strerror}", path=path) from None
    if len(head) < 512 or head[1] != 0x50:
        raise InputError("not a C3D file (no C3D header)", path=path)
    if param_block == 0:  # block numbers count from 1: the parameters would start at -512
        raise InputError("corrupt C3D file (its header puts the parameter section at block 0)",
                         path=path)
    n_points, n_analog, first, last = struct.unpack("<4H", head[2:10])
    scale = struct.unpack("<f", head[12:16])[0]
    data_block = struct.unpack("<H", head[16:18])[0]
    data_start = (data_block - 1) * 512
    if data_block < 2 or size < data_start:
        raise InputError(f"corrupt or truncated C3D file ({size} bytes, but its data should "
                         f"start at byte {data_start})", path=path)
    intel = len(param_head) == 4 and param_head[3] == 84
    if intel and last != 0xFFFF and last >= first:
        frames = last - first + 1
        per_frame = (4 * n_points + n_analog) * (4 if scale < 0 else 2)
        needed = data_start + frames * per_frame
        if size < needed:
            raise InputError(f"corrupt or truncated C3D file ({size} bytes, but its header "
                             f"declares {frames} frames needing {needed})", path=path)
        return frames
    return None


def check_parameters(path):
    """Walk the C3D parameter section and refuse it if it is not well formed.

    ezc3d trusts the section: a flipped byte in a dimension or a ``POINT:USED``
    record can make it allocate gigabytes, loop, or read out of bounds (a
    segmentation fault). The section (C3D manual, "The parameter section") is a
    4-byte header (processor type 84/85/86 in byte 3) and
    records: int8 name length (negative: locked; 0 ends the section), int8 id
    (negative: a group, positive: a parameter of that group), the name, an int16
    offset from itself to the next record (0: the last one), then for a group a
    description, and for a parameter int8 element size (-1 char, 1, 2 or 4 bytes),
    int8 number of dimensions (0-7), the uint8 dimensions, the data and a
    description. Every record must lie inside the section and the file, its data
    inside the record, and ``POINT:USED`` must agree with the header's point count
    (word 2) and be covered by ``POINT:LABELS``.
    """
    import os
    import struct

    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(512)
        start = (head[0] - 1) * 512
        fh.seek(start)
        section = fh.read(max(0, min(size - start, 255 * 512)))
    if len(section) < 4:
        raise InputError("corrupt C3D file (no parameter section)", path=path)
    n_blocks, proc = section[2], section[3]  # n_blocks: only a lower bound below
    if proc not in (84, 85, 86):
        raise InputError(f"corrupt C3D file (unknown processor type {proc} in the parameter "
                         "section)", path=path)
    # the section ends where the data starts (header word 9); the block count in
    # byte 2 is not trusted, some writers get it wrong
    data_start = (struct.unpack("<H", head[16:18])[0] - 1) * 512
    end = min(len(section), max(data_start - start, max(n_blocks, 1) * 512))
    order = ">" if proc == 86 else "<"

    def bad(what, at):
        return InputError(f"corrupt C3D file ({what} at byte {start + at} of the parameter "
                          "section)", path=path)

    groups, params, pos = {}, {}, 4
    while pos + 2 <= end:
        nchars, gid = struct.unpack("bb", section[pos:pos + 2])
        if nchars == 0:
            break
        n = abs(nchars)
        if gid == 0:
            raise bad("a record with group id 0", pos)
        name_end = pos + 2 + n
        if name_end + 2 > end:
            raise bad("a record running past the section", pos)
        name = section[pos + 2:name_end].decode("ascii", "replace").upper()
        offset = struct.unpack(order + "h", section[name_end:name_end + 2])[0]
        body = name_end + 2
        nxt = name_end + offset if offset > 0 else end
        if offset < 0 or nxt > end:
            raise bad(f"record {name!r} pointing outside the section", pos)
        if gid < 0:
            if body + 1 > nxt:
                raise bad(f"group {name!r} shorter than its header", pos)
            _check_description(section, body, nxt, name, bad, pos)
            groups[-gid] = name
        else:
            if body + 2 > nxt:
                raise bad(f"parameter {name!r} shorter than its header", pos)
            elem, ndim = struct.unpack("bb", section[body:body + 2])
            if elem not in (-1, 1, 2, 4) or not 0 <= ndim <= 7:
                raise bad(f"parameter {name!r} with element size {elem} and {ndim} "
                          "dimensions", pos)
            dims = list(section[body + 2:body + 2 + ndim])
            data_start = body + 2 + ndim
            nbytes = abs(elem) * int(np.prod(dims, dtype=np.int64))
            if data_start + nbytes + 1 > nxt:
                raise bad(f"parameter {name!r} declaring {nbytes} bytes of data beyond its "
                          "record", pos)
            _check_description(section, data_start + nbytes, nxt, name, bad, pos)
            params[(gid, name)] = (elem, dims, section[data_start:data_start + nbytes])
        if offset == 0:
            break
        pos = nxt
    point = next((g for g, nm in groups.items() if nm == "POINT"), None)
    if point is None:
        raise InputError("corrupt C3D file (no POINT group in the parameter section)",
                         path=path)
    used = params.get((point, "USED"))
    n_points = struct.unpack(order + "H", head[2:4])[0]
    if used is not None:
        elem, dims, data = used
        if elem != 2 or len(data) < 2:
            raise InputError("corrupt C3D file (POINT:USED is not an integer)", path=path)
        value = struct.unpack(order + "H", data[:2])[0]
        if value != n_points:
            raise InputError(f"corrupt C3D file (POINT:USED is {value} but the header "
                             f"declares {n_points} points)", path=path)
        labels = params.get((point, "LABELS"))
        n_labels = (labels[1][1] if len(labels[1]) > 1 else 1) if labels else 0
        more = sum(1 for (g, nm) in params if g == point and nm.startswith("LABELS")
                   and nm != "LABELS")
        if value and n_labels < min(value, 255) and not more:
            raise InputError(f"corrupt C3D file (POINT:USED is {value} but POINT:LABELS has "
                             f"{n_labels} labels)", path=path)


def _check_description(section, at, nxt, name, bad, pos):
    """Refuse a description whose int8 length at ``at`` is < 0 or runs past the record."""
    n = section[at] - 256 if section[at] > 127 else section[at]
    if n < 0 or at + 1 + n > nxt:
        raise bad(f"record {name!r} with a description of {n} bytes", pos)


#: Below this ratio of the second to the first singular value of the centred reference
#: markers, the markers are collinear for all purposes (float32 storage alone leaves
#: about 1e-7) and refused; below :data:`MARKER_SPREAD_WARN` the orientation about
#: their line is poorly determined and a warning says so.
MARKER_SPREAD_MIN = 1e-3
MARKER_SPREAD_WARN = 0.05


def _check_marker_spread(ref, chosen, reference_frame, path):
    """Refuse (near-)collinear reference markers, scale-aware: s2 / s1 of the centred set."""
    import warnings

    from .._validation import KeytrajWarning

    s = np.linalg.svd(ref - ref.mean(axis=0), compute_uv=False)
    ratio = float(s[1] / s[0]) if s[0] > 0 else 0.0
    if ratio < MARKER_SPREAD_MIN:
        raise InputError(f"markers {', '.join(chosen)} are collinear in reference_frame="
                         f"{reference_frame} (spread ratio {ratio:.1e} < {MARKER_SPREAD_MIN:g}): "
                         "no orientation can be fitted; choose markers that span a plane",
                         path=path)
    if ratio < MARKER_SPREAD_WARN:
        warnings.warn(f"{path}: markers {', '.join(chosen)} are nearly collinear in "
                      f"reference_frame={reference_frame} (spread ratio {ratio:.3f}); the "
                      "rotation about their line is poorly determined", KeytrajWarning,
                      stacklevel=4)


def _param(c3d, group, name):
    try:
        return c3d["parameters"][group][name]["value"]
    except KeyError:
        return None


#: Seconds a child process may take to read a C3D file, plus this per MB of file.
C3D_TIMEOUT = 60.0
_C3D_TIMEOUT_PER_MB = 2.0


def _ezc3d_arrays(path):
    """Read ``path`` with ezc3d in this process: the arrays and parameters keytraj uses."""
    ezc3d = _import_ezc3d(path)
    c3d = ezc3d.c3d(str(path))
    out = {"points": np.asarray(c3d["data"]["points"], dtype=float),
           "labels": np.array([str(v) for v in (_param(c3d, "POINT", "LABELS") or [])], dtype=str)}
    for key, value in (("rate", _param(c3d, "POINT", "RATE")),
                       ("units", _param(c3d, "POINT", "UNITS"))):
        if value is not None and np.size(value):
            out[key] = np.asarray(np.ravel(value)[0])
    try:
        out["residuals"] = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=float)
    except (KeyError, TypeError, ValueError):
        pass
    return out


def _read_isolated(path):
    """Run :func:`_ezc3d_arrays` in a forked child, so a crash in ezc3d cannot end keytraj.

    The child writes the arrays to a temporary ``.npz`` and exits; the parent reads
    it back.  A child killed by a signal (ezc3d segfaults on some corrupt parameter
    sections), one that fails, or one that takes longer than :data:`C3D_TIMEOUT`
    (ezc3d can loop on some cut files) becomes an :class:`InputError`.  Where
    ``os.fork`` does not exist the file is read in this process.
    """
    import os
    import signal
    import tempfile
    import time
    import warnings

    if not hasattr(os, "fork"):  # pragma: no cover - Windows
        return _ezc3d_arrays(path)
    _import_ezc3d(path)
    fd, tmp = tempfile.mkstemp(prefix=".keytraj-c3d.", suffix=".npz")
    os.close(fd)
    err_r, err_w = os.pipe()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # fork with threads (3.12+)
            pid = os.fork()
        if pid == 0:  # the child: never return into the caller's stack
            code = 1
            try:
                os.close(err_r)
                import faulthandler

                faulthandler.disable()  # a crash here is reported by the parent, once
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, 1)
                os.dup2(devnull, 2)
                arrays = _ezc3d_arrays(path)
                with open(tmp, "wb") as fh:
                    np.savez(fh, **arrays)
                code = 0
            except BaseException as err:  # noqa: BLE001 - reported to the parent
                msg = (str(err).strip().splitlines() or [type(err).__name__])[0][:300]
                os.write(err_w, (msg or type(err).__name__).encode("utf-8", "replace"))
            finally:
                os._exit(code)
        os.close(err_w)
        err_w = None
        limit = C3D_TIMEOUT + _C3D_TIMEOUT_PER_MB * os.path.getsize(path) / 1e6
        deadline = time.monotonic() + limit
        delay = 0.0005
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                raise InputError(f"corrupt C3D file (ezc3d did not finish reading it in "
                                 f"{limit:.0f} s)", path=path)
            time.sleep(delay)
            delay = min(delay * 2, 0.05)
        message = b""
        while chunk := os.read(err_r, 4096):
            message += chunk
        if os.WIFSIGNALED(status):
            sig = os.WTERMSIG(status)
            name = signal.Signals(sig).name if sig in signal.Signals._value2member_map_ else sig
            raise InputError(f"corrupt C3D file (the C3D reader ezc3d crashed on it with "
                             f"{name})", path=path)
        if os.WEXITSTATUS(status) != 0:
            msg = message.decode("utf-8", "replace").split(":")[0].strip() or "unreadable"
            raise InputError(f"corrupt or truncated C3D file ({msg})", path=path)
        with np.load(tmp, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    finally:
        os.close(err_r)
        if err_w is not None:
            os.close(err_w)
        if os.path.exists(tmp):
            os.unlink(tmp)


def read_c3d(path, *, markers=None, reference_frame=0, orientation="rpy", max_frames=None,
             isolated=True):
    """Read a ``.c3d`` file; see the module docstring.

    Parameters
    ----------
    max_frames : int, optional
        Refuse a file whose header declares more frames (default: sized to the machine).
    isolated : bool, default True
        Read with ezc3d in a child process (:func:`_read_isolated`), so that a corrupt
        file cannot crash the caller; False reads in this process.

    Returns
    -------
    Demonstration
        Columns ``x, y, z`` (one marker) or ``x, y, z`` plus orientation.
    """
    _import_ezc3d(path)
    frames = _check_size(path)
    check_parameters(path)
    if frames is not None:
        check_frames(frames, resolve_max_frames(max_frames), path)
    try:
        c3d = (_read_isolated if isolated else _ezc3d_arrays)(path)
        points = np.asarray(c3d["points"], dtype=float)
    except InputError:
        raise
    except MemoryError:
        raise InputError("out of memory reading the C3D file", path=path) from None
    except Exception as err:  # ezc3d raises OSError, RuntimeError, ValueError...
        msg = str(err).split(":")[0].strip() or type(err).__name__
        raise InputError(f"corrupt or truncated C3D file ({msg})", path=path) from None
    labels = [str(v).strip() for v in c3d["labels"]]
    if points.ndim != 3 or points.shape[0] < 3 or points.shape[1] != len(labels) or not labels:
        raise InputError(f"C3D file has no usable point data (points of shape {points.shape}, "
                         f"{len(labels)} labels)", path=path)
    rate = float(c3d["rate"]) if "rate" in c3d else 0.0
    if not 0 < rate < 1e6:
        raise InputError(f"C3D file has no valid POINT:RATE (got {rate:g}; expected a rate "
                         "in Hz between 0 and 1e6)", path=path)
    units = str(c3d["units"]).strip().lower() if "units" in c3d else ""
    units = units if units in ("mm", "m") else None
    if np.isinf(points[:3]).any():
        f = int(np.argwhere(np.isinf(points[:3]))[0][2])
        raise InputError(f"inf marker coordinate in frame {f}", path=path)

    if markers is None:
        chosen = list(labels)
    else:
        chosen = [markers] if isinstance(markers, str) else [str(m) for m in markers]
        unknown = [m for m in chosen if m not in labels]
        if unknown:
            raise InputError(f"marker label(s) {', '.join(map(repr, unknown))} not in the file; "
                             f"labels are: {', '.join(labels)}", path=path)
    if len(chosen) == 2 or len(chosen) == 0:
        raise InputError(f"{len(chosen)} markers ({', '.join(chosen)}) do not give a pose; "
                         "choose one marker (position) or three or more (rigid body) with "
                         f"markers=; labels are: {', '.join(labels)}", path=path)
    idx = [labels.index(m) for m in chosen]
    xyz = points[:3][:, idx, :].transpose(2, 1, 0).copy()  # (F, K, 3)
    residuals = c3d.get("residuals")
    if residuals is not None and residuals.shape == (1,) + points.shape[1:]:
        gap = residuals[0][idx, :].T < 0  # (F, K)
        xyz[gap] = np.nan
    n_frames = xyz.shape[0]
    time = np.arange(n_frames) / rate

    if len(chosen) == 1:
        return finalize(time, xyz[:, 0, :], ("x", "y", "z"), path, units)

    reference_frame = check_int(reference_frame, "reference_frame", min_value=0)
    if reference_frame >= n_frames:
        raise ValueError(f"reference_frame={reference_frame} should be < the number of "
                         f"frames {n_frames}.")
    ref = xyz[reference_frame]
    if np.isnan(ref).any():
        gone = [chosen[k] for k in range(len(chosen)) if np.isnan(ref[k]).any()]
        raise InputError(f"marker(s) {', '.join(gone)} missing in reference_frame="
                         f"{reference_frame}; choose a frame where all are visible", path=path)
    _check_marker_spread(ref, chosen, reference_frame, path)
    rotations, centroids = _ori.rigid_fit(ref, xyz)
    quat = np.full((n_frames, 4), np.nan)
    ok = ~np.isnan(centroids).any(axis=1)
    if ok.any():
        quat[ok] = Rotation.from_matrix(rotations[ok]).as_quat(scalar_first=True)
    block, names = quaternion_block(quat, orientation=orientation, path=path)
    return finalize(time, np.column_stack([centroids, block]), ("x", "y", "z") + tuple(names),
                    path, units)
