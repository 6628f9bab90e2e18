"""Optional dependencies: importing one, or saying in one line which extra installs it.

The extras of ``pyproject.toml`` and the packages each brings:

==========  ===============================  ====================================
extra       packages                         needed for
==========  ===============================  ====================================
``c3d``     ezc3d                            reading ``.c3d`` files
``ros``     rosbags                          reading ROS bags, writing ROS 2 bags
``batch``   dask, distributed                ``keytraj batch`` on a cluster
``all``     all of the above
==========  ===============================  ====================================

A missing one raises :class:`MissingExtraError`, an :class:`~keytraj._validation.InputError`
(so the CLI prints it as one ``keytraj: error:`` line with exit status 2) whose message
names the install command for an installed package and for a clone of the source.
"""
from __future__ import annotations

import importlib

from .._validation import InputError

__all__ = ["EXTRAS", "DISTRIBUTIONS", "MissingExtraError", "install_hint", "require"]

#: The top-level modules of each extra.
EXTRAS = {"c3d": ("ezc3d",), "ros": ("rosbags",), "batch": ("dask", "distributed"),
          "robot": ("pinocchio", "example_robot_data")}
#: The distributions (PyPI names) of an extra, where they are not its modules' names.
DISTRIBUTIONS = {"robot": ("pin", "example-robot-data", "example-robot-data-loaders")}


class MissingExtraError(InputError):
    """An optional dependency is not installed; ``extra`` names what installs it."""

    def __init__(self, message: str, extra: str, path: str | None = None):
        self.extra = extra
        super().__init__(message, path=path)


def install_hint(extra: str) -> str:
    """Return the install commands of ``extra``, quoted for any shell.

    Examples
    --------
    >>> install_hint("c3d")
    "pip install 'keytraj[c3d]' (from a clone of the source: pip install '.[c3d]')"
    """
    if extra not in EXTRAS:
        raise ValueError(f"extra should be one of {', '.join(EXTRAS)}, got {extra!r}.")
    return f"pip install 'keytraj[{extra}]' (from a clone of the source: pip install '.[{extra}]')"


def require(module: str, extra: str, what: str, *, path=None, alternative: str = ""):
    """Import ``module`` and return it, or raise :class:`MissingExtraError`.

    Parameters
    ----------
    module : str
        The module to import, e.g. ``"rosbags.rosbag2"``.
    extra : {"c3d", "ros", "batch", "robot"}
        The extra that installs it.
    what : str
        What needs it, as the message's subject: ``"reading .c3d files"``.
    path : str, optional
        The file concerned; it prefixes the message.
    alternative : str, optional
        What the user can do instead, appended as ``"; or <alternative>"``.

    Raises
    ------
    MissingExtraError
        ``"<what> needs the <extra> extra (<package>): pip install 'keytraj[<extra>]' ..."``.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        missing = (getattr(err, "name", None) or module).partition(".")[0]
        hint = install_hint(extra)
        message = f"{what} needs the {extra} extra ({missing} is not installed): {hint}"
        if alternative:
            message += f"; or {alternative}"
        raise MissingExtraError(message, extra, path=path) from None
