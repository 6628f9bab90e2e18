"""The paper's figures as PNG files: :mod:`keytraj.report.plotting`, by its old name.

Every name read, set or deleted here is that of :mod:`keytraj.report.plotting`, so
that a function patched through either path is the one both see.
"""
import sys
import types

from .report import plotting as _plotting


class _Alias(types.ModuleType):
    """A module whose attributes are those of :mod:`keytraj.report.plotting`."""

    def __getattr__(self, name):
        return getattr(_plotting, name)

    def __setattr__(self, name, value):
        setattr(_plotting, name, value)

    def __delattr__(self, name):
        delattr(_plotting, name)

    def __dir__(self):
        return dir(_plotting)


sys.modules[__name__].__class__ = _Alias
