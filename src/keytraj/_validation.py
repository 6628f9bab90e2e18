"""Argument checks shared by every stage.

Each check raises with a message that names the argument, what was expected and
what was given, in the manner of scikit-learn (``n_samples=3 should be >=
n_clusters=8``).  Input *data* problems raise :class:`InputError`, which the CLI
turns into a one-line message and exit status 2.
"""
from __future__ import annotations

import numbers

import numpy as np

__all__ = [
    "InputError",
    "KeytrajWarning",
    "GimbalLockWarning",
    "check_int",
    "check_float",
    "check_array",
    "Interval",
    "Options",
    "validate_params",
]


class InputError(ValueError):
    """Bad input data: a file, or an array that cannot be learned from.

    Parameters
    ----------
    message : str
        What is wrong, in one line.
    path : str, optional
        The file the problem is in; it prefixes the message.
    """

    def __init__(self, message: str, path: str | None = None):
        self.path = None if path is None else str(path)
        self.reason = message
        super().__init__(message if path is None else f"{path}: {message}")


class KeytrajWarning(UserWarning):
    """A default was adapted to the data (for example, fewer clusters than asked)."""


class GimbalLockWarning(KeytrajWarning):
    """Roll-pitch-yaw angles read from quaternions come close to gimbal lock."""


def check_int(value, name: str, *, min_value: int | None = None,
              max_value: int | None = None) -> int:
    """Return ``value`` as int, or raise ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} should be an integer, got {value!r} of type "
                        f"{type(value).__name__}.")
    value = int(value)
    if min_value is not None and value < min_value:
        raise ValueError(f"{name}={value} should be >= {min_value}.")
    if max_value is not None and value > max_value:
        raise ValueError(f"{name}={value} should be <= {max_value}.")
    return value


def check_float(value, name: str, *, min_value: float | None = None,
                max_value: float | None = None, min_inclusive: bool = True,
                max_inclusive: bool = True) -> float:
    """Return ``value`` as a finite float, or raise ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} should be a real number, got {value!r} of type "
                        f"{type(value).__name__}.")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name}={value} should be finite.")
    if min_value is not None:
        if value < min_value or (not min_inclusive and value == min_value):
            op = ">=" if min_inclusive else ">"
            raise ValueError(f"{name}={value} should be {op} {min_value}.")
    if max_value is not None:
        if value > max_value or (not max_inclusive and value == max_value):
            op = "<=" if max_inclusive else "<"
            raise ValueError(f"{name}={value} should be {op} {max_value}.")
    return value


def check_array(x, name: str, *, ndim: int | None = None, dtype=np.float64,
                allow_nan: bool = False, min_rows: int = 1) -> np.ndarray:
    """Return ``x`` as a C-contiguous array of ``dtype`` after shape checks.

    Raises ``ValueError`` with the expected and the given shape.
    """
    arr = np.ascontiguousarray(np.asarray(x, dtype=dtype))
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} should be a {ndim}-D array, got an array with "
                         f"shape {arr.shape}.")
    if arr.ndim >= 1 and arr.shape[0] < min_rows:
        raise ValueError(f"{name} should have at least {min_rows} rows, got "
                         f"shape {arr.shape}.")
    if np.issubdtype(arr.dtype, np.floating):
        bad = ~np.isfinite(arr) if not allow_nan else np.isinf(arr)
        if bad.any():
            what = "NaN or inf" if not allow_nan else "inf"
            raise ValueError(f"{name} should not contain {what} values "
                             f"({int(bad.sum())} found).")
    return arr


class Interval:
    """A parameter constraint: an integer or a real number in a range.

    ``Interval(int, 2, None)`` is an integer >= 2; ``Interval(float, 0, 1, low_open=True)``
    a finite real in (0, 1].  :func:`validate_params` checks it with :func:`check_int` or
    :func:`check_float`, so the messages are theirs (``n_clusters=1 should be >= 2.``).
    """

    def __init__(self, kind, low=None, high=None, *, low_open=False, high_open=False):
        if kind not in (int, float):
            raise ValueError(f"kind should be int or float, got {kind!r}.")
        self.kind, self.low, self.high = kind, low, high
        self.low_open, self.high_open = low_open, high_open

    def check(self, value, name):
        """Return ``value`` checked and converted, or raise naming ``name``."""
        if self.kind is int:
            return check_int(value, name, min_value=self.low, max_value=self.high)
        return check_float(value, name, min_value=self.low, max_value=self.high,
                           min_inclusive=not self.low_open, max_inclusive=not self.high_open)

    def describe(self) -> str:
        """In words: ``an integer >= 2``, ``a real number in (0.0, 1.0]``."""
        what = "an integer" if self.kind is int else "a real number"
        if self.low is not None and self.high is not None:
            lo = "(" if self.low_open else "["
            hi = ")" if self.high_open else "]"
            return f"{what} in {lo}{self.low}, {self.high}{hi}"
        if self.low is not None:
            return f"{what} {'>' if self.low_open else '>='} {self.low}"
        if self.high is not None:
            return f"{what} {'<' if self.high_open else '<='} {self.high}"
        return what


class Options:
    """A parameter constraint: one of a fixed set of values (strings, usually)."""

    def __init__(self, *values):
        self.values = values

    def check(self, value, name):
        """Return ``value`` if it is one of the options, or raise naming ``name``."""
        if isinstance(value, str) and value in self.values:
            return value
        shown = ", ".join(repr(v) for v in self.values)
        raise ValueError(f"{name} should be one of {shown}, got {value!r}.")

    def describe(self) -> str:
        """In words: ``'auto'`` or ``one of 'dtw', 'state'``."""
        shown = ", ".join(repr(v) for v in self.values)
        return shown if len(self.values) == 1 else f"one of {shown}"


def validate_params(params: dict, constraints: dict) -> dict:
    """Check every parameter against its declared constraints; return the checked values.

    Parameters
    ----------
    params : dict
        ``{name: value}``.
    constraints : dict
        ``{name: [constraint, ...]}``: the value must satisfy one of them.  A constraint is
        ``None`` (the value may be None), an :class:`Interval` or an :class:`Options`.
        A name without constraints is passed through.

    Returns
    -------
    dict
        The values, ints and floats converted (``np.int64(3)`` -> ``3``).

    Raises
    ------
    TypeError, ValueError
        From the last constraint tried, when none is satisfied; for a value that fits
        neither an :class:`Options` nor an :class:`Interval` of the list, the message
        names both (``band should be 'auto' or a real number >= 0.0, got 'x'.``).
    """
    out = dict(params)
    for name, allowed in constraints.items():
        value = params.get(name)
        if value is None:
            if None in allowed:
                continue
            raise TypeError(f"{name} should not be None.")
        checks = [c for c in allowed if c is not None]
        if len(checks) == 1:
            out[name] = checks[0].check(value, name)
            continue
        errors = []
        for c in checks:
            try:
                out[name] = c.check(value, name)
                break
            except (TypeError, ValueError) as exc:
                errors.append(exc)
        else:
            # a value of the right kind for an Interval gets the Interval's message
            kinds = [c for c in checks if isinstance(c, Interval)]
            if kinds and not isinstance(value, str):
                raise errors[checks.index(kinds[0])]
            raise ValueError(f"{name} should be " + " or ".join(c.describe() for c in checks)
                             + f", got {value!r}.")
    return out


# ------------------------------------------------------------------ resource bounds
#: Memory the learning pipeline needs per frame (at the learning rate), in bytes: an
#: upper estimate from peak-RSS measurements of fits (see docs/reliability.md), so that
#: :func:`default_max_frames` frames fit in the machine's memory.
BYTES_PER_FRAME = 4_000
#: Never less than this, whatever the machine says.
_MIN_DEFAULT_FRAMES = 100_000


def _physical_memory() -> int:
    """Bytes of physical memory (``os.sysconf``), or 4 GiB when it cannot be told."""
    import os

    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 4 << 30


def default_max_frames() -> int:
    """The default ``max_frames``: half the physical memory over :data:`BYTES_PER_FRAME`.

    Environment variable ``KEYTRAJ_MAX_FRAMES`` overrides it.
    """
    import os

    env = os.environ.get("KEYTRAJ_MAX_FRAMES")
    if env:
        try:
            return check_int(int(env), "KEYTRAJ_MAX_FRAMES", min_value=1)
        except ValueError:
            raise ValueError(f"KEYTRAJ_MAX_FRAMES should be a positive integer, got "
                             f"{env!r}.") from None
    return max(_MIN_DEFAULT_FRAMES, _physical_memory() // 2 // BYTES_PER_FRAME)


def resolve_max_frames(max_frames=None) -> int:
    """``max_frames`` checked, or :func:`default_max_frames` for None."""
    if max_frames is None:
        return default_max_frames()
    return check_int(max_frames, "max_frames", min_value=1)


def check_frames(n_frames, max_frames, path, what="frames"):
    """Raise :class:`InputError` naming ``path`` if ``n_frames > max_frames``."""
    if n_frames > max_frames:
        raise InputError(f"{n_frames} {what} is more than the limit of {max_frames} "
                         "(--max-frames, default sized to this machine's memory); split "
                         "the recording, resample it, or raise --max-frames", path=path)


def out_of_memory_message(what="learning") -> str:
    """What to say on a ``MemoryError``."""
    return (f"out of memory while {what}; use shorter or fewer demonstrations, a lower "
            "--learning-rate, or a lower --max-frames so that such input is refused "
            "before it is read")


def name_the_file(exc, sources):
    """Return ``exc`` as an :class:`InputError` naming the file for ``X_list[i]`` messages.

    Deep checks name the i-th array (``X_list[1] should ...``); the user knows files.
    Other exceptions are returned unchanged.
    """
    import re

    if isinstance(exc, InputError) and exc.path is not None:
        return exc
    m = re.match(r"^\s*\w+\[(\d+)\]\s*(.*)$", str(exc), re.S)
    if m and sources is not None and int(m.group(1)) < len(sources) \
            and sources[int(m.group(1))] is not None:
        return InputError(m.group(2).rstrip("."), path=str(sources[int(m.group(1))]))
    return exc
