"""Numbers the report's figures share: display thinning, the DTW-aligned band, labels."""
from __future__ import annotations


import numpy as np

from ..io import short_names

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


def generalized_times(model) -> np.ndarray:
    """The time (s) on X_gen's axis of every frame u of the DTW reference.

    The spline of Section IV-C puts key-point cluster j at the time of its frame
    on the reference, so this is the one map that puts the demonstrations and
    X_gen on the same time axis.

    - ``correspondence="state"`` (the paper, Section IV-A): the reference is
      X_y,warped, re-timed by eq. (5) to the mean duration; frame u is at ``u * dt_``.
    - ``correspondence="dtw"``: the refined reference's frame u is at the timing of
      the demonstrations there (:func:`keytraj.correspondence.median_progress`, or
      :func:`~keytraj.correspondence.average_progress` with ``timing="mean"``)
      times the mean duration ``(L - 1) * dt_``.  The learner times its key-point
      clusters by the same map (``aligned_key_times_`` is this function at
      ``reference_key_frames_``).

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted; reads ``reference_length_``, ``dt_``, ``params_`` and, for ``"dtw"``,
        ``dtw_paths_`` and ``lengths_``.  A model without ``params_`` (written before
        the presets) used the state correspondence.

    Returns
    -------
    ndarray (L,)
        Non-decreasing, from 0 to ``(L - 1) * dt_``.
    """
    from .. import correspondence as corr

    L = int(model.reference_length_)
    dt = float(model.dt_)
    params = getattr(model, "params_", None) or {}
    if params.get("correspondence", "state") != "dtw":
        return np.arange(L) * dt
    if params.get("timing") == "median":
        progress = corr.median_progress(model.dtw_paths_, model.lengths_, L)
    else:
        progress = corr.average_progress([corr.matched_frames(p, L) for p in model.dtw_paths_],
                                         model.lengths_)
    return progress * ((L - 1) * dt)


def aligned_band(model):
    """Every demonstration warped onto X_gen's time by its DTW path (Section IV-A).

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted; reads ``demonstrations_``, ``dtw_paths_``, ``reference_length_``,
        ``dt_`` (and what :func:`generalized_times` reads).

    Returns
    -------
    t : ndarray (L,)
        The time of every reference frame u on X_gen's axis
        (:func:`generalized_times`).
    aligned : ndarray (M, L, D)
        Row u of demonstration m: the mean of its samples the path matches to u.
    """
    from ..baselines.compare import warp_onto_reference

    L = int(model.reference_length_)
    aligned = np.stack([warp_onto_reference(X, p, L)
                        for X, p in zip(model.demonstrations_, model.dtw_paths_)])
    return generalized_times(model), aligned


def demonstration_times(model, m: int) -> np.ndarray:
    """The time on X_gen's axis of every frame of demonstration m, through its DTW path.

    Frame v is matched to the reference frames ``u_of_v(v)``
    (:func:`keytraj.dtw.dtw_path_to_map`) and put at their time,
    :func:`generalized_times`.

    Returns
    -------
    ndarray (N_m,)
        Non-decreasing.
    """
    from ..dtw import dtw_path_to_map

    n = int(np.asarray(model.demonstrations_[m]).shape[0])
    u = dtw_path_to_map(np.asarray(model.dtw_paths_[m]), n)
    t = generalized_times(model)
    return np.interp(u, np.arange(t.size, dtype=float), t)


def demo_labels(model, names=None) -> list[str]:
    """``"X<m> (<short name>)"`` for every demonstration the model learned from.

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted; reads ``demonstrations_`` and ``sources_``.
    names : dict of str -> str, optional
        The short name of each source (default: :func:`short_names` of the model's
        sources).  A demonstration given as an array is ``X<m>`` alone.
    """
    n = len(model.demonstrations_)
    srcs = list(getattr(model, "sources_", None) or [])[:n]
    srcs += [None] * (n - len(srcs))
    given = [str(s) for s in srcs if s]
    if names is None:
        names = dict(zip(given, short_names(given)))
    return [f"X{m + 1}" + (f" ({names.get(str(s), str(s))})" if s else "")
            for m, s in enumerate(srcs)]
