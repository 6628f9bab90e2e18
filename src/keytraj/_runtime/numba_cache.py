"""Where numba caches keytraj's compiled kernels (imported by ``keytraj/__init__``).

Every kernel is ``@numba.njit(cache=True)``: the first process compiles them (a few
seconds) and writes the machine code next to the sources, in
``keytraj/__pycache__``; later processes load it in milliseconds.  When the package
directory is read-only (a system-wide or container install, a read-only volume),
nothing can be written there, every process would compile again, so the cache goes
to a user cache directory instead:

* ``$NUMBA_CACHE_DIR`` if the user set it (numba's own setting, left alone);
* else ``$KEYTRAJ_CACHE_DIR/numba``;
* else ``$XDG_CACHE_HOME/keytraj/numba``, by default ``~/.cache/keytraj/numba``
  (the platformdirs location on Linux; ``~/Library/Caches`` on macOS,
  ``%LOCALAPPDATA%`` on Windows).

``NUMBA_CACHE_DIR`` must be set before numba reads its configuration, so this module
runs before any kernel module imports numba; if numba was imported first, its
configuration is updated in place.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

__all__ = ["user_cache_dir", "package_cache_writable", "configure"]


def user_cache_dir() -> Path:
    """The user cache directory for keytraj's numba kernels (see the module notes)."""
    if os.environ.get("KEYTRAJ_CACHE_DIR"):
        return Path(os.environ["KEYTRAJ_CACHE_DIR"]) / "numba"
    if sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    elif os.name == "nt":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "keytraj" / "numba"


def package_cache_writable(package_dir) -> bool:
    """Whether numba can write its cache in ``package_dir/__pycache__``.

    Tries what numba tries (create the folder, then a temporary file in it), so the
    answer holds for root too, for whom permission bits do not count.
    """
    cache = Path(package_dir) / "__pycache__"
    try:
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=cache):
            pass
    except OSError:
        return False
    return True


def configure(package_dir=None) -> str | None:
    """Point numba at the user cache when the package directory is read-only.

    Returns the cache directory set, or ``None`` when nothing was changed (the
    package directory is writable, or ``NUMBA_CACHE_DIR`` is already set).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    package_dir = Path(__file__).resolve().parents[1] if package_dir is None else package_dir
    if package_cache_writable(package_dir):
        return None
    target = user_cache_dir()
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        user = os.getuid() if hasattr(os, "getuid") else "user"
        target = Path(tempfile.gettempdir()) / f"keytraj-numba-{user}"
        target.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(target)
    config = sys.modules.get("numba.core.config")
    if config is not None:          # numba was imported before keytraj
        config.CACHE_DIR = str(target)
    return str(target)


configure()
