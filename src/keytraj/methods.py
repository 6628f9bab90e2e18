"""Fitting the methods by name: moved to :mod:`keytraj.baselines.methods` (an import alias)."""
from .baselines.methods import (
    METHODS,
    comparison_to_dict,
    fit_method,
    fit_methods,
    format_comparison,
    run_comparison,
)

__all__ = ["METHODS", "fit_methods", "fit_method", "run_comparison", "comparison_to_dict",
           "format_comparison"]
