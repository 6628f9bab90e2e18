"""Reading ``.npz`` archives within bounds (demonstrations and model files alike).

:func:`numpy.load` allocates an array of the shape its ``.npy`` header declares
before it reads a byte of data, so a 16-byte member declaring shape (10**12, 2)
asks for 14.6 TiB.  :func:`read_npz_arrays` reads every member's header first and
refuses the archive, naming the member, when

* the header declares more bytes than the member holds (its uncompressed size,
  which :mod:`zipfile` enforces: a longer stream fails its CRC check);
* the arrays together need more than ``max_bytes`` of memory (by default a quarter
  of the machine's physical memory: a zip of zeros compresses 1000 to 1);
* a member holds Python objects (``allow_pickle=False`` is kept in any case);
* the file is a single ``np.save`` array renamed to ``.npz``.
"""
from __future__ import annotations

import math
import zipfile
import zlib

import numpy as np

from .._validation import InputError, _physical_memory, check_frames

__all__ = ["read_npz_arrays", "default_max_bytes"]


def default_max_bytes() -> int:
    """Return a quarter of the machine's physical memory, in bytes."""
    return _physical_memory() // 4


def _human(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n} bytes"  # pragma: no cover


def _member_header(zf, info):
    """``(shape, dtype, header_bytes)`` of one ``.npy`` member, from its first bytes."""
    with zf.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
        else:  # pragma: no cover - read_magic accepts only these
            raise ValueError(f"unknown .npy version {version}")
        return shape, np.dtype(dtype), fh.tell()


def read_npz_arrays(path, *, what="readable .npz file", max_bytes=None, max_rows=None) -> dict:
    """Return ``{name: ndarray}`` of the archive at ``path``, within bounds.

    Parameters
    ----------
    path : str or path-like
    what : str
        How messages call the file (``"readable .npz file"``, ``"keytraj model file"``).
    max_bytes : int, optional
        Memory the arrays may take together; default :func:`default_max_bytes`.
    max_rows : dict of str -> int, optional
        Most rows (first-axis length) a named array may declare, e.g. ``{"data":
        max_frames}``; checked from its header, before it is read.

    Raises
    ------
    InputError
        Naming ``path`` and, where it applies, the member.
    """
    spath = str(path)
    max_bytes = default_max_bytes() if max_bytes is None else int(max_bytes)
    try:
        with open(spath, "rb") as fh:
            magic = fh.read(6)
    except OSError as err:
        raise InputError(f"cannot read file: {(err.strerror or str(err)).lower()}",
                         path=spath) from None
    if magic == b"\x93NUMPY":
        raise InputError(f"not a {what}: a single NumPy array (np.save), not an .npz archive "
                         "of named arrays (np.savez)", path=spath)
    if not magic.startswith(b"PK"):
        raise InputError(f"not a {what} (not a zip archive)", path=spath)
    try:
        with zipfile.ZipFile(spath) as zf:
            total = 0
            for info in zf.infolist():
                if not info.filename.endswith(".npy"):
                    continue
                name = info.filename[:-4]
                try:
                    shape, dtype, header = _member_header(zf, info)
                except (ValueError, EOFError, OSError, zipfile.BadZipFile, KeyError,
                        SyntaxError, TypeError, NotImplementedError, zlib.error) as err:
                    raise InputError(f"not a {what}: array {name!r} has a broken header "
                                     f"({_short(err)})", path=spath) from None
                if dtype.hasobject:
                    raise InputError(f"array {name!r} holds Python objects ({dtype}); keytraj "
                                     "reads only plain arrays (no pickle)", path=spath)
                nbytes = math.prod(shape) * dtype.itemsize
                if nbytes > info.file_size - header:
                    raise InputError(
                        f"array {name!r} declares shape {shape} of {dtype} "
                        f"({_human(nbytes)}) but holds only "
                        f"{_human(max(info.file_size - header, 0))}: corrupt file",
                        path=spath)
                if max_rows and name in max_rows and shape:
                    check_frames(int(shape[0]), max_rows[name], spath,
                                 f"rows of {name!r}")
                total += nbytes
                if total > max_bytes:
                    raise InputError(
                        f"the arrays need more than {_human(max_bytes)} of memory (array "
                        f"{name!r} has shape {shape}); this is more than keytraj will load "
                        "on this machine", path=spath)
        with np.load(spath, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except InputError:
        raise
    except MemoryError:
        raise InputError(f"out of memory reading the {what}", path=spath) from None
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError, TypeError,
            NotImplementedError, RuntimeError, zlib.error) as err:
        raise InputError(f"not a {what} ({_short(err)})", path=spath) from None


def _short(err) -> str:
    """One line: the exception's first line, at most 200 characters."""
    text = (str(err).strip().splitlines() or [type(err).__name__])[0]
    return text[:200]
