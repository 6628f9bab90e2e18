r"""Readers for delimited text: CSV (``.csv``) and whitespace-separated text (``.dat``, ``.txt``).

Both formats have one header line naming the columns, then one row per sample.
Blank lines and lines starting with ``#`` are skipped; lines may end in ``\n``,
``\r\n`` or ``\r``, and a file may have at most ``max_frames`` lines.  An empty cell, ``nan``
or ``NaN`` is a missing value (a dropout), not an error.  How the named
columns become a :class:`~keytraj.io.Demonstration` is described in
:mod:`keytraj.io._columns`.
"""
from __future__ import annotations

import csv
import io as _io

import numpy as np

from .._validation import InputError, check_frames, resolve_max_frames
from ._columns import build_demonstration

__all__ = ["read_csv", "read_text"]


def _read_lines(path, max_frames=None):
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as err:
        raise InputError(f"cannot read file: {err.strerror}", path=path) from None
    if max_frames is not None:
        # a row per line at most: bound the work before anything is parsed
        lines = raw.count(b"\n") + raw.count(b"\r") - raw.count(b"\r\n")
        check_frames(lines, max_frames, path, "lines")
    if b"\x00" in raw:
        raise InputError("not a text file (contains NUL bytes)", path=path)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError("not a text file (cannot decode as UTF-8)", path=path) from None
    # \r\n (Windows) and \r (old Mac) line ends read as \n
    return text.replace("\r\n", "\n").replace("\r", "\n")


def _split(text, path, kind):
    """Return ``(header, rows, line_numbers)`` with tokens as stripped strings."""
    if kind == "csv":
        lines = _csv_rows(text, path)
    else:
        lines = ((k + 1, line.split()) for k, line in enumerate(text.splitlines()))
    header, rows, numbers = None, [], []
    for number, tokens in lines:
        tokens = [t.strip() for t in tokens]
        if not tokens or all(t == "" for t in tokens) or tokens[0].startswith("#"):
            continue
        if header is None:
            header = (number, tokens)
            continue
        rows.append(tokens)
        numbers.append(number)
    if header is None:
        raise InputError("file is empty (no header and no data)", path=path)
    hline, names = header
    if _all_numeric(names):
        raise InputError(f"no header: the first row (line {hline}) is numeric; expected a "
                         "header row naming the columns (e.g. t,x,y,z)", path=path)
    for k, name in enumerate(names):
        if name == "":
            raise InputError(f"empty column name at position {k + 1} of the header "
                             f"(line {hline})", path=path)
    width = len(names)
    for tokens, number in zip(rows, numbers):
        if len(tokens) != width:
            raise InputError(f"line {number} has {len(tokens)} fields, expected {width} "
                             "(as many as the header)", path=path)
    if not rows:
        raise InputError("too short to use: a header but no data rows", path=path)
    return names, rows, np.asarray(numbers)


def _csv_rows(text, path):
    """``(line_number, fields)`` of every CSV record; a field may be as long as the file."""
    old = csv.field_size_limit()
    csv.field_size_limit(max(old, len(text) + 1))
    try:
        reader = csv.reader(_io.StringIO(text, newline=""))
        try:
            for row in reader:
                yield reader.line_num, row
        except csv.Error as err:
            raise InputError(f"not a valid CSV file at line {reader.line_num} ({err})",
                             path=path) from None
    finally:
        csv.field_size_limit(old)


def _all_numeric(tokens):
    try:
        for t in tokens:
            float(t)
    except ValueError:
        return False
    return True


def _to_float(names, rows, numbers, path):
    cells = [[t if t != "" else "nan" for t in row] for row in rows]
    try:
        return np.array(cells, dtype=float)
    except ValueError:
        pass
    for row, number in zip(cells, numbers):
        for name, tok in zip(names, row):
            try:
                float(tok)
            except ValueError:
                raise InputError(f"non-numeric value {tok!r} at line {number}, column "
                                 f"{name!r}", path=path) from None
    raise InputError("could not parse the numbers", path=path)  # pragma: no cover


def _fast_table(text, kind):
    """Parse the common case with NumPy's C reader: ``(names, table, line_numbers)``.

    Taken only for a header on the first line and a body without blank lines,
    comments or empty cells; anything else (and every error) goes through the
    slow path, which knows how to say where the problem is; both give the same table.
    """
    head, sep, body = text.partition("\n")  # line ends are "\n" already (_read_lines)
    if not sep or not body.strip() or "#" in text or "\n\n" in body.rstrip("\n"):
        return None
    if kind == "csv":
        if '"' in text or ",," in body or ",\n" in body or "\n," in body or \
                body.startswith(",") or body.rstrip("\n").endswith(","):
            return None
        names = [t.strip() for t in head.split(",")]
        delimiter = ","
    else:
        names = head.split()
        delimiter = None
    if not names or any(n == "" for n in names) or _all_numeric(names):
        return None
    try:
        table = np.loadtxt(_io.StringIO(body), delimiter=delimiter, ndmin=2, dtype=float)
    except ValueError:
        return None
    if table.shape[0] == 0 or table.shape[1] != len(names):
        return None
    return names, table, np.arange(2, table.shape[0] + 2)


def _read(path, kind, rate, orientation, max_frames=None):
    text = _read_lines(path, resolve_max_frames(max_frames))
    fast = _fast_table(text, kind)
    if fast is not None:
        names, table, numbers = fast
        return build_demonstration(table, names, path, rate=rate, orientation=orientation,
                                   line_numbers=numbers)
    names, rows, numbers = _split(text, path, kind)
    table = _to_float(names, rows, numbers, path)
    return build_demonstration(table, names, path, rate=rate, orientation=orientation,
                               line_numbers=numbers)


def read_csv(path, *, rate=None, orientation="rpy", max_frames=None):
    """Read a comma-separated file with a header row; see the module docstring."""
    return _read(path, "csv", rate, orientation, max_frames)


def read_text(path, *, rate=None, orientation="rpy", max_frames=None):
    """Read a whitespace-separated file with a header row; see the module docstring."""
    return _read(path, "text", rate, orientation, max_frames)
