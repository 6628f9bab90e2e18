"""Deprecated: the synthetic data sets are :mod:`keytraj.datasets` since keytraj 0.3."""
import warnings

from . import datasets as _datasets

warnings.warn("keytraj.synthetic is deprecated; use keytraj.datasets", DeprecationWarning,
              stacklevel=2)
globals().update({name: getattr(_datasets, name) for name in _datasets.__all__})
__all__ = list(_datasets.__all__)
