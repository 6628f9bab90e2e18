"""The eq. (8) comparison: moved to :mod:`keytraj.baselines.compare` (an import alias)."""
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

__all__ = ["rms_difference", "scale_linear", "scale_dtw", "warp_onto_reference", "scale_set",
           "default_references", "compare", "compare_all", "ComparisonResult",
           "format_summary", "POSITION_COLUMNS"]
