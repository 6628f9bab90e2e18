"""Progress bars on stderr for the steps that can take more than a couple of seconds.

The bars are tqdm's, written to ``sys.stderr`` only, so they never mix into
``--json`` or any other standard output.  They are off unless switched on with
:func:`enabled` (the command line does so when stderr is a terminal and ``-q`` is
not given), so a library user or a test sees nothing.
"""
from __future__ import annotations

import sys
from contextlib import contextmanager

__all__ = ["enabled", "is_enabled", "bar", "track"]

_ON = False


def is_enabled() -> bool:
    """Whether progress bars are shown now."""
    return _ON


@contextmanager
def enabled(flag: bool = True):
    """Show progress bars inside the ``with`` block when ``flag`` is true."""
    global _ON
    old, _ON = _ON, bool(flag)
    try:
        yield
    finally:
        _ON = old


def bar(total=None, desc=None, unit="step"):
    """A tqdm bar on stderr (a no-op bar when progress is off)."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, disable=not _ON,
                leave=False, dynamic_ncols=True)


def track(iterable, desc=None, total=None, unit="it"):
    """``iterable`` wrapped in a progress bar on stderr (unchanged when progress is off)."""
    if not _ON:
        return iterable
    from tqdm.auto import tqdm

    return tqdm(iterable, desc=desc, total=total, unit=unit, file=sys.stderr, leave=False,
                dynamic_ncols=True)
