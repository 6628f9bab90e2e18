"""The paper's figures, drawn from a fitted :class:`~keytraj.learner.TrajectoryLearner`.

Every function reads the attributes a fit left behind (``candidate_key_points_``,
``key_points_``, ``weights_``, ``trajectory_``, ...) and never reruns any step of
the pipeline.  Each writes one PNG and returns its path; the file is written to a
temporary name in the same folder and moved into place with :func:`os.replace`,
so a reader never sees half a figure (``*_figure`` returns the Figure instead,
for the HTML report's static images).  Figures are drawn on
:class:`matplotlib.figure.Figure` with the Agg canvas: no window opens and the
global pyplot state is left alone.  matplotlib is imported inside the functions
so that ``import keytraj`` stays light.

=================================  ========================================
function                           paper
=================================  ========================================
:func:`plot_candidate_key_points`  Fig. 2, LBG candidate key points
:func:`plot_delta_key_points`      Fig. 6, key points of X_delta
:func:`plot_aligned_clusters`      Fig. 7, aligned key points and weights
:func:`plot_generalized`           Figs. 8 and 12, X_gen
:func:`plot_dimensions`            X_gen in the band of the demonstrations
:func:`plot_orientation`           Fig. 9, roll/pitch/yaw generalization
:func:`plot_screening`             Figs. 5 and 10, box plots
:func:`plot_comparison_heatmap`    Fig. 14, RMS differences
:func:`plot_cumulative`            Fig. 15, cumulative RMS differences
:func:`plot_comparison`            Figs. 14 and 15 of a comparison
:func:`plot_all`                   the model figures into one folder
=================================  ========================================
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._runtime.files import atomic_write
from .._validation import check_int

__all__ = [
    "plot_candidate_key_points",
    "plot_delta_key_points",
    "plot_aligned_clusters",
    "plot_generalized",
    "plot_dimensions",
    "plot_orientation",
    "plot_screening",
    "plot_comparison_heatmap",
    "plot_cumulative",
    "plot_comparison",
    "plot_all",
    "generalized_motion",
]

_DPI = 100
#: Fig. 9's line styles: roll dashed red, pitch solid blue, yaw dash-dotted brown.
_ANGLE_STYLE = {"roll": ("--", "tab:red"), "pitch": ("-", "tab:blue"),
                "yaw": ("-.", "tab:brown")}


# ----------------------------------------------------------------------------- helpers
def _figure(figsize):
    """A new Agg-backed Figure (no pyplot)."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - matplotlib is a core dependency
        raise ImportError("keytraj.plotting needs matplotlib; install it with "
                          "`pip install matplotlib`.") from exc
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temp file + os.replace)."""
    path = Path(os.fspath(path))
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"path should be in an existing folder, got {str(path)!r} "
                                f"(no folder {str(folder)!r}).")
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=_DPI))
    return path


def png_bytes(fig) -> bytes:
    """``fig`` as the bytes of a PNG file (the report embeds them as data URIs)."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    return buf.getvalue()


def _check_model(model, *attrs):
    missing = [a for a in attrs if not hasattr(model, a)]
    if missing:
        raise ValueError(f"model should be a fitted TrajectoryLearner (call fit first); "
                         f"{type(model).__name__} has no attribute(s) {missing}.")


def _blocks(model):
    """(position indices, angle indices) of the model's columns."""
    from ..screening import _split_columns

    return _split_columns(model.columns_)


def _track(ax, X, pos, dims, **kw):
    """Plot the rows of X in 1, 2 or 3 position coordinates on ``ax``."""
    cols = [X[:, i] for i in pos[:dims]]
    return ax.plot(*cols, **kw)


def _axes_for_path(fig, model, pos):
    dims = min(len(pos), 3)
    names = [model.columns_[i] for i in pos[:dims]]
    if dims == 3:
        ax = fig.add_subplot(projection="3d")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.set_zlabel(names[2])
    else:
        ax = fig.add_subplot()
        if dims == 2:
            ax.set_xlabel(names[0])
            ax.set_ylabel(names[1])
            ax.set_aspect("equal", adjustable="datalim")
        else:
            ax.set_xlabel("t (s)")
            ax.set_ylabel(names[0] if names else "")
    return ax, dims


def _path_rows(model, m, X, frames, dims, pos):
    """Coordinates of the given frames of X for _track: (t, x) in 1-D, else positions."""
    if dims == 1:
        t = model.times_[m] if hasattr(model, "times_") else np.arange(X.shape[0]) * model.dt_
        return [t[frames], X[frames, pos[0]]]
    return [X[frames, i] for i in pos[:dims]]


def _demo_plot(model, path, m, frames, title):
    pos, _ = _blocks(model)
    if pos.size == 0:
        raise ValueError(f"model should have position columns to plot, got columns "
                         f"{list(model.columns_)}.")
    X = model.demonstrations_[m]
    fig = _figure((6.4, 5.0))
    # Fig. 2 is drawn in the plane of the panel: with x, y, z use x-y.
    dims_avail = min(len(pos), 2)
    ax = fig.add_subplot()
    if dims_avail == 2:
        ax.set_xlabel(model.columns_[pos[0]])
        ax.set_ylabel(model.columns_[pos[1]])
        ax.set_aspect("equal", adjustable="datalim")
    else:
        ax.set_xlabel("t (s)")
        ax.set_ylabel(model.columns_[pos[0]])
    every = np.arange(X.shape[0])
    ax.plot(*_path_rows(model, m, X, every, dims_avail, pos), color="0.35", lw=1.0,
            label=f"demonstration {m + 1}")
    frames = np.asarray(frames, dtype=int)
    ax.plot(*_path_rows(model, m, X, frames, dims_avail, pos), "o", mfc="none",
            color="tab:red", ms=6, label=f"key points ({frames.size})")
    ax.set_title(title)
    ax.legend(loc="best", fontsize="small")
    return _save(fig, path)


# ----------------------------------------------------------------------------- figures
def plot_candidate_key_points(model, path, demo=None) -> Path:
    """Fig. 2: a demonstration with its LBG candidate key points (circles).

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted; reads ``demonstrations_``, ``candidate_key_points_``, ``columns_``.
    path : str or path-like
        The PNG to write.
    demo : int, optional
        0-based demonstration index; default ``model.delta_``.

    Returns
    -------
    pathlib.Path
    """
    _check_model(model, "demonstrations_", "candidate_key_points_", "columns_")
    n = len(model.demonstrations_)
    m = getattr(model, "delta_", 0) if demo is None else check_int(
        demo, "demo", min_value=0, max_value=n - 1)
    k = getattr(model, "n_clusters", None)
    title = f"Candidate key points (LBG{'' if k is None else f', k={k}'}), demonstration {m + 1}"
    return _demo_plot(model, path, m, model.candidate_key_points_[m], title)


def plot_delta_key_points(model, path) -> Path:
    """Fig. 6: X_delta (the minimum-distortion demonstration, eq. 1) and its pruned key points.

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted; reads ``delta_``, ``delta_key_points_``, ``demonstrations_``.
    path : str or path-like

    Returns
    -------
    pathlib.Path
    """
    _check_model(model, "demonstrations_", "delta_", "delta_key_points_", "columns_")
    m = int(model.delta_)
    return _demo_plot(model, path, m, model.delta_key_points_,
                      f"Key points of X_delta (demonstration {m + 1}) after pruning")


def plot_aligned_clusters(model, path) -> Path:
    """Fig. 7: the DTW-aligned key points of all demonstrations, coloured by weight.

    One panel per position coordinate (every column when there are no position
    columns): key point j of demonstration m at (``aligned_key_times_[m, j]``,
    ``key_points_[m, j, d]``), coloured by the cluster weight ``weights_[j]``
    (eq. 7), with the generalized trajectory (the spline of Section IV-C) as a line.
    Null key points are not drawn.

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted.
    path : str or path-like

    Returns
    -------
    pathlib.Path
    """
    _check_model(model, "aligned_key_times_", "key_points_", "weights_", "time_",
                 "trajectory_", "columns_")
    pos, _ = _blocks(model)
    dims = pos if pos.size else np.arange(len(model.columns_))
    T = np.asarray(model.aligned_key_times_, dtype=float)
    K = np.asarray(model.key_points_, dtype=float)
    W = np.broadcast_to(np.asarray(model.weights_, dtype=float), T.shape)
    ok = np.isfinite(T)
    fig = _figure((7.5, 2.4 * len(dims) + 0.6))
    axes = fig.subplots(len(dims), 1, sharex=True, squeeze=False)[:, 0]
    sc = None
    for ax, d in zip(axes, dims):
        ax.plot(model.time_, model.trajectory_[:, d], color="k", lw=1.2, label="X_gen")
        sc = ax.scatter(T[ok], K[..., d][ok], c=W[ok], cmap="viridis", vmin=0.0, vmax=1.0,
                        s=9, edgecolors="none", label="key points")
        ax.set_ylabel(model.columns_[d])
    axes[0].set_title("Aligned key points of all demonstrations (colour: weight w_j)")
    axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("t (s)")
    fig.colorbar(sc, ax=list(axes), label="weight w_j (eq. 7)")
    return _save(fig, path)


def plot_generalized(model, path) -> Path:
    """Figs. 8 and 12: the generalized trajectory X_gen over the demonstrations.

    3-D with ``x, y, z`` (three position columns), 2-D with two, and value
    against time with one; then the demonstrations are drawn on X_gen's time
    axis, each frame at the time its DTW path gives it
    (:func:`keytraj.report._common.demonstration_times`).

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted; reads ``trajectory_``, ``demonstrations_``, ``time_`` (and, with one
        position column, ``dtw_paths_``).
    path : str or path-like

    Returns
    -------
    pathlib.Path
    """
    return _save(generalized_figure(model), path)


def generalized_figure(model):
    """The :class:`~matplotlib.figure.Figure` of :func:`plot_generalized`."""
    from ._common import demonstration_times

    _check_model(model, "trajectory_", "time_", "demonstrations_", "columns_")
    pos, _ = _blocks(model)
    if pos.size == 0:
        raise ValueError(f"model should have position columns to plot, got columns "
                         f"{list(model.columns_)}.")
    if pos.size == 1:
        _check_model(model, "dtw_paths_", "reference_length_", "dt_")
    fig = _figure((6.8, 5.6))
    ax, dims = _axes_for_path(fig, model, pos)
    for m, X in enumerate(model.demonstrations_):
        if dims == 1:
            ax.plot(demonstration_times(model, m), X[:, pos[0]], color="0.7", lw=0.7,
                    label="demonstrations (DTW-warped onto X_gen's time)" if m == 0
                    else None)
        else:
            _track(ax, X, pos, dims, color="0.7", lw=0.7,
                   label="demonstrations" if m == 0 else None)
    if dims == 1:
        ax.plot(model.time_, model.trajectory_[:, pos[0]], color="tab:blue", lw=2.0,
                label="X_gen")
    else:
        _track(ax, model.trajectory_, pos, dims, color="tab:blue", lw=2.0, label="X_gen")
        stops = getattr(model, "rests_", None) or []
        if stops:
            at = np.array([r.position for r in stops], dtype=float)
            _track(ax, at, pos, dims, color="tab:red", ls="none", marker="D", ms=6,
                   label="stops")
    ax.set_title("Generalized trajectory")
    ax.legend(loc="best", fontsize="small")
    return fig


def plot_dimensions(model, path) -> Path:
    """Each dimension against time: X_gen in the band of the demonstrations.

    The demonstrations are warped onto X_gen's time axis
    (:func:`keytraj.report.aligned_band`): each is aligned by its DTW path to the
    reference, and reference frame u is put at the time the learner gives it, the
    time of its key-point clusters.  Drawn: the min-max band and mean +- 1 SD of
    the warped demonstrations, their mean (dotted) and X_gen (black); the band at
    most :data:`keytraj.report.MAX_DISPLAY_POINTS` reference frames.

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted; reads ``demonstrations_``, ``dtw_paths_``, ``reference_length_``,
        ``dt_``, ``time_``, ``trajectory_``, ``columns_``.
    path : str or path-like

    Returns
    -------
    pathlib.Path
    """
    return _save(dimensions_figure(model), path)


def dimensions_figure(model):
    """The :class:`~matplotlib.figure.Figure` of :func:`plot_dimensions`."""
    from ._common import aligned_band, thin

    _check_model(model, "demonstrations_", "dtw_paths_", "reference_length_", "dt_",
                 "time_", "trajectory_", "columns_")
    t, aligned = aligned_band(model)
    idx = thin(t.size)  # more points than pixels draw nothing more, slowly
    t, aligned = t[idx], aligned[:, idx]
    mean, sd = aligned.mean(axis=0), aligned.std(axis=0)
    lo, hi = aligned.min(axis=0), aligned.max(axis=0)
    cols = list(model.columns_)
    fig = _figure((9.0, 1.7 * len(cols) + 0.9))
    axes = fig.subplots(len(cols), 1, sharex=True, squeeze=False)[:, 0]
    for d, (ax, name) in enumerate(zip(axes, cols)):
        ax.fill_between(t, lo[:, d], hi[:, d], color="tab:blue", alpha=0.15, lw=0,
                        label="min-max of the warped demonstrations")
        ax.fill_between(t, mean[:, d] - sd[:, d], mean[:, d] + sd[:, d], color="tab:blue",
                        alpha=0.3, lw=0, label="mean +- 1 SD")
        ax.plot(t, mean[:, d], color="tab:blue", lw=0.8, ls=":", label="mean")
        ax.plot(model.time_, model.trajectory_[:, d], color="k", lw=1.4, label="X_gen")
        for k, r in enumerate(getattr(model, "rests_", None) or []):
            ax.axvspan(r.time, r.end, color="tab:red", alpha=0.15, lw=0,
                       label="stops" if k == 0 else None)
        ax.set_ylabel(name)
    axes[0].set_title("Each dimension against X_gen's time, in the band of the "
                      "demonstrations warped by DTW")
    axes[0].legend(loc="best", fontsize="x-small", ncol=4)
    axes[-1].set_xlabel("t (s), time of X_gen")
    return fig


def plot_orientation(model, path) -> Path:
    """Fig. 9: roll, pitch and yaw of X_gen with the aligned key points (dots).

    One panel per angle (their ranges differ: yaw near +-pi, roll and pitch
    near 0), in Fig. 9's styles: roll dashed red, pitch solid blue, yaw
    dash-dotted brown.

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted, with ``roll``/``pitch``/``yaw`` columns.
    path : str or path-like

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ValueError
        If the model has no angle columns.
    """
    _check_model(model, "aligned_key_times_", "key_points_", "time_", "trajectory_",
                 "columns_")
    _, ang = _blocks(model)
    if ang.size == 0:
        raise ValueError(f"model should have roll/pitch/yaw columns for the orientation "
                         f"figure, got columns {list(model.columns_)}.")
    T = np.asarray(model.aligned_key_times_, dtype=float)
    ok = np.isfinite(T)
    fig = _figure((7.5, 2.3 * ang.size + 0.6))
    axes = fig.subplots(ang.size, 1, sharex=True, squeeze=False)[:, 0]
    for ax, d in zip(axes, ang):
        name = model.columns_[d]
        ls, color = _ANGLE_STYLE.get(name.lower(), ("-", "k"))
        ax.plot(T[ok], model.key_points_[..., d][ok], ".", color=color, ms=3, alpha=0.5)
        ax.plot(model.time_, model.trajectory_[:, d], ls, color=color, lw=1.6, label=name)
        ax.set_ylabel(f"{name} (rad)")
        ax.legend(loc="best", fontsize="small")
    axes[0].set_title("Orientation of X_gen and the aligned key points")
    axes[-1].set_xlabel("t (s)")
    return _save(fig, path)


def generalized_motion(model) -> dict:
    """Speed/acceleration/jerk magnitudes of ``model.trajectory_`` (Fig. 10's last box).

    Returns ``{"position": {...}, "orientation": {...} or None}`` computed with
    :func:`keytraj.screening.derivative_magnitudes` at ``model.dt_``, for
    ``plot_screening(result, path, extra={"X_gen": generalized_motion(model)})``.
    """
    from ..screening import derivative_magnitudes

    _check_model(model, "trajectory_", "dt_", "columns_")
    pos, ang = _blocks(model)
    X = model.trajectory_
    return {"position": derivative_magnitudes(X[:, pos], model.dt_) if pos.size else {},
            "orientation": derivative_magnitudes(X[:, ang], model.dt_) if ang.size else None}


def plot_screening(result, path, *, extra=None, block: str = "position",
                   showfliers: bool = False) -> Path:
    """Figs. 5 and 10: box plots of speed, acceleration and jerk per unit.

    Parameters
    ----------
    result : keytraj.screening.ScreeningResult
    path : str or path-like
    extra : dict, optional
        ``label -> {"position": {quantity: samples}, ...}`` boxes appended after the
        units, e.g. ``{"X_gen": generalized_motion(model)}`` for Fig. 10.
    block : {"position", "orientation"}, default "position"
    showfliers : bool, default False
        Draw the points beyond the whiskers (many thousands for long recordings).
        Boxes span the quartiles; whiskers reach the 1st and 99th percentiles, so
        intermittent jerks or glitches show as long upper whiskers; flagged units
        (``result.flagged``) are red.  Units are labelled by their short names
        (:func:`keytraj.io.short_names`).

    Returns
    -------
    pathlib.Path
    """
    return _save(screening_figure(result, extra=extra, block=block, showfliers=showfliers),
                 path)


def screening_figure(result, *, extra=None, block: str = "position", showfliers: bool = False):
    """The :class:`~matplotlib.figure.Figure` of :func:`plot_screening`."""
    from ..screening import QUANTITIES
    from ..io import short_names

    if block not in ("position", "orientation"):
        raise ValueError(f"block should be 'position' or 'orientation', got {block!r}.")
    if not getattr(result, "units", None):
        raise ValueError("result should be a ScreeningResult from keytraj.screening.screen.")
    if block == "orientation" and result.samples[0].orientation is None:
        raise ValueError("block='orientation' needs roll/pitch/yaw columns; the screened "
                         "demonstrations have none.")
    labels = short_names(result.units)
    data = {q: [result.pooled(u, q, block) for u in result.units] for q in QUANTITIES}
    colors = ["tab:red" if u in result.flagged else "tab:blue" for u in result.units]
    for name, motion in (extra or {}).items():
        b = motion.get(block) if isinstance(motion, dict) else getattr(motion, block)
        if not b:
            raise ValueError(f"extra[{name!r}] has no {block!r} samples.")
        labels.append(str(name))
        colors.append("tab:green")
        for q in QUANTITIES:
            data[q].append(np.asarray(b[q], dtype=float))
    unit = "rad" if block == "orientation" else "unit"
    ylabels = {"speed": f"|v| ({unit}/s)", "acceleration": f"|a| ({unit}/s^2)",
               "jerk": f"|j| ({unit}/s^3)"}
    width = max(6.0, 0.45 * len(labels) + 2.0)
    fig = _figure((width, 7.5))
    axes = fig.subplots(3, 1, sharex=True)
    for ax, q in zip(axes, QUANTITIES):
        # whiskers at p1 and p99: a tail of jerks or glitches shows as a long whisker
        bp = ax.boxplot(data[q], showfliers=showfliers, patch_artist=True, widths=0.6,
                        whis=(1, 99))
        for patch, c in zip(bp["boxes"], colors):
            patch.set_facecolor(c)
            patch.set_alpha(0.45)
        ax.set_ylabel(ylabels[q])
        ax.grid(axis="y", alpha=0.3)
    axes[-1].set_xticks(np.arange(1, len(labels) + 1), labels,
                        rotation=45 if len(labels) > 8 else 0, ha="right"
                        if len(labels) > 8 else "center")
    what = "groups" if result.groups is not None else "demonstrations"
    # two lines: one would be clipped at the width of a few boxes
    axes[0].set_title(f"Distributions per {what[:-1]} ({block})\nred: flagged; "
                      "whiskers p1-p99", fontsize="medium")
    return fig


def plot_comparison_heatmap(names, matrix, path, *, title="RMS differences") -> Path:
    """Fig. 14: a colour-map table of pairwise differences (darker = smaller).

    Parameters
    ----------
    names : sequence of str, length K
        Row and column labels, e.g. ``["Gen1", "Gen2", "Gen3", "X1", ...]``.
    matrix : array-like (K, K)
        e.g. eq. (8)'s RMS differences.
    path : str or path-like
    title : str

    Returns
    -------
    pathlib.Path
    """
    names = [str(n) for n in names]
    A = np.asarray(matrix, dtype=float)
    if A.shape != (len(names), len(names)):
        raise ValueError(f"matrix should have shape ({len(names)}, {len(names)}) to match "
                         f"names, got {A.shape}.")
    if not np.all(np.isfinite(A)):
        raise ValueError("matrix should contain only finite values.")
    k = len(names)
    side = max(4.5, 0.45 * k + 2.0)
    fig = _figure((side + 1.0, side))
    ax = fig.add_subplot()
    im = ax.imshow(A, cmap="gray", interpolation="nearest")
    ax.set_xticks(np.arange(k), names, rotation=90)
    ax.set_yticks(np.arange(k), names)
    if k <= 20:
        mid = (np.nanmin(A) + np.nanmax(A)) / 2
        for i in range(k):
            for j in range(k):
                ax.text(j, i, f"{A[i, j]:.3g}", ha="center", va="center", fontsize=6,
                        color="k" if A[i, j] > mid else "w")
    fig.colorbar(im, ax=ax, label=title)
    ax.set_title(title)
    return _save(fig, path)


def plot_cumulative(names, cumulative_by_case: dict, path, *,
                    ylabel="cumulative RMS difference") -> Path:
    """Fig. 15: grouped bars of the cumulative differences of each trajectory.

    Parameters
    ----------
    names : sequence of str, length K
        The trajectories (e.g. ``["Gen1", "Gen2", "Gen3"]``), one bar group each.
    cumulative_by_case : dict of str -> array-like (K,)
        One bar per case and trajectory, e.g. ``{"linear": [...], "DTW X4": [...]}``.
    path : str or path-like
    ylabel : str

    Returns
    -------
    pathlib.Path
    """
    names = [str(n) for n in names]
    if not cumulative_by_case:
        raise ValueError("cumulative_by_case should hold at least one case, got none.")
    cases = {}
    for case, vals in cumulative_by_case.items():
        v = np.asarray(vals, dtype=float)
        if v.shape != (len(names),):
            raise ValueError(f"cumulative_by_case[{case!r}] should have shape "
                             f"({len(names)},) to match names, got {v.shape}.")
        cases[str(case)] = v
    # one panel per case: linear sums are an order of magnitude above the DTW ones,
    # so shared axes would flatten the DTW bars (the paper's Fig. 15 has one per case)
    n_cases = len(cases)
    x = np.arange(len(names))
    fig = _figure((max(6.0, 0.45 * len(names) + 2.0), 1.0 + 2.2 * n_cases))
    axes = fig.subplots(n_cases, 1, squeeze=False)[:, 0]
    for ax, (case, v) in zip(axes, cases.items()):
        best = int(np.nanargmin(v)) if np.isfinite(v).any() else -1
        colors = ["tab:orange" if i == best else "tab:blue" for i in range(len(names))]
        ax.bar(x, v, 0.7, color=colors)
        ax.set_title(case, fontsize="small", loc="left")
        ax.set_ylabel(ylabel, fontsize="x-small")
        ax.grid(axis="y", alpha=0.3)
        ax.set_xticks(x, names if ax is axes[-1] else [""] * len(names),
                      rotation=45, ha="right", fontsize="small")
    return _save(fig, path)


def plot_comparison(results, folder) -> dict:
    """Write Fig. 14 (of the first case) and Fig. 15 (all cases) into ``folder``.

    Parameters
    ----------
    results : list of keytraj.baselines.compare.ComparisonResult
        e.g. :func:`keytraj.baselines.compare.compare_all`'s ``[linear, dtw(ref), ...]``.
    folder : str or path-like
        Created if missing.

    Returns
    -------
    dict of str -> pathlib.Path
        ``{"rms_differences", "cumulative"}``.
    """
    results = list(results)
    if not results:
        raise ValueError("results should hold at least one ComparisonResult, got [].")
    folder = Path(os.fspath(folder))
    folder.mkdir(parents=True, exist_ok=True)
    first = results[0]
    return {
        "rms_differences": plot_comparison_heatmap(first.names, first.matrix,
                                                   folder / "fig14_rms_differences.png"),
        "cumulative": plot_cumulative(first.names, {r.label: r.cumulative for r in results},
                                      folder / "fig15_cumulative.png"),
    }


def plot_all(model, folder, *, screening=None) -> dict:
    """Write every model figure (Figs. 2, 6, 7, 8, 9) into ``folder``.

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted.
    folder : str or path-like
        Created if missing.
    screening : ScreeningResult, optional
        Also write Fig. 10 (the screening box plots with X_gen appended).

    Returns
    -------
    dict of str -> pathlib.Path
        ``{"candidate_key_points", "delta_key_points", "aligned_clusters",
        "generalized", "orientation" (with angle columns), "screening"}``.
    """
    _check_model(model, "trajectory_")
    folder = Path(os.fspath(folder))
    folder.mkdir(parents=True, exist_ok=True)
    out = {
        "candidate_key_points": plot_candidate_key_points(
            model, folder / "fig02_candidate_key_points.png"),
        "delta_key_points": plot_delta_key_points(model, folder / "fig06_delta_key_points.png"),
        "aligned_clusters": plot_aligned_clusters(model, folder / "fig07_aligned_clusters.png"),
        "generalized": plot_generalized(model, folder / "fig08_generalized.png"),
    }
    if _blocks(model)[1].size:
        out["orientation"] = plot_orientation(model, folder / "fig09_orientation.png")
    if screening is not None:
        out["screening"] = plot_screening(screening, folder / "fig10_screening.png",
                                          extra={"X_gen": generalized_motion(model)})
    return out
