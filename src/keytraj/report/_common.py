"""Numbers the report's figures share: display thinning, the DTW-aligned band, labels."""
from __future__ import annotations

from pathlib import Path

import numpy as np

#: Demonstrations are thinned to at most this many samples each in the plots.
MAX_DISPLAY_POINTS = 1500


def thin(n: int, limit: int = MAX_DISPLAY_POINTS) -> np.ndarray:
    """Indices of at most ``limit`` evenly spread samples of ``n``, first and last kept."""
    if n <= limit:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, limit).round().astype(int))


def f32(a) -> np.ndarray:
    """``a`` as float32: plotly stores it as a base64 typed array of half the size."""
    return np.asarray(a, dtype=np.float32)


def position_columns(model) -> tuple[list, list]:
    """(position indices, angle indices) of ``model.columns_``."""
    from ..screening import _split_columns

    pos, ang = _split_columns(model.columns_)
    return list(pos), list(ang)


def aligned_band(model):
    """Every demonstration warped onto X_y,warped's time by its DTW path (Section IV-A).

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted; reads ``demonstrations_``, ``dtw_paths_``, ``reference_length_``, ``dt_``.

    Returns
    -------
    t : ndarray (L,)
        Reference time ``u * dt_`` (s), the time axis of X_gen.
    aligned : ndarray (M, L, D)
        Row u of demonstration m: the mean of its samples the path matches to u.
    """
    from ..compare import warp_onto_reference

    L = int(model.reference_length_)
    aligned = np.stack([warp_onto_reference(X, p, L)
                        for X, p in zip(model.demonstrations_, model.dtw_paths_)])
    return np.arange(L) * float(model.dt_), aligned


def demo_labels(model) -> list[str]:
    """``"X<m> (<file name>)"`` for every demonstration of the model."""
    srcs = getattr(model, "sources_", None) or []
    out = []
    for m in range(len(model.demonstrations_)):
        s = srcs[m] if m < len(srcs) and srcs[m] else None
        out.append(f"X{m + 1}" + (f" ({Path(str(s)).name})" if s else ""))
    return out
