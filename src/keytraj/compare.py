"""Deprecated since keytraj 0.3: the eq. (8) comparison is :mod:`keytraj.baselines.compare`."""
import warnings

from .baselines.compare import (
    POSITION_COLUMNS,
    ComparisonResult,
    compare,
    compare_all,
    default_references,
    format_summary,
    rms_difference,
    scale_dtw,
    scale_linear,
    scale_set,
    warp_onto_reference,
)

warnings.warn("keytraj.compare is deprecated; use keytraj.baselines.compare", DeprecationWarning,
              stacklevel=2)
__all__ = ["rms_difference", "scale_linear", "scale_dtw", "warp_onto_reference", "scale_set",
           "default_references", "compare", "compare_all", "ComparisonResult",
           "format_summary", "POSITION_COLUMNS"]
