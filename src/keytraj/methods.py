"""Deprecated since keytraj 0.3: fitting methods by name is :mod:`keytraj.baselines.methods`.

The alias keeps the old contract of :func:`fit_methods` and :func:`fit_method`: they
always fit (and return) the TrajectoryLearner, even for ``"gmr"`` and ``"dba"``, which
:mod:`keytraj.baselines.methods` fits without it unless asked (``with_learner=True``).
"""
import warnings

from .baselines import methods as _methods
from .baselines.methods import METHODS, comparison_to_dict, format_comparison, run_comparison

warnings.warn("keytraj.methods is deprecated; use keytraj.baselines.methods", DeprecationWarning,
              stacklevel=2)
__all__ = ["METHODS", "fit_methods", "fit_method", "run_comparison", "comparison_to_dict",
           "format_comparison"]


def fit_methods(demos, names, *, rate=None, gmr_components=None, random_state=0,
                params=None):
    """:func:`keytraj.baselines.methods.fit_methods` with ``with_learner=True``."""
    return _methods.fit_methods(demos, names, rate=rate, gmr_components=gmr_components,
                                random_state=random_state, params=params, with_learner=True)


def fit_method(method, demos, *, rate=None, gmr_components=None, **params):
    """:func:`keytraj.baselines.methods.fit_method` with ``with_learner=True``."""
    return _methods.fit_method(method, demos, rate=rate, gmr_components=gmr_components,
                               with_learner=True, **params)
