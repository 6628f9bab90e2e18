"""The report's plotly figures, one function each, drawn from a fitted learner.

Every function returns a :class:`plotly.graph_objects.Figure`; :class:`Figures`
turns it into a :class:`Figure`: the ``<div>`` with a fixed id (no random uuid,
so a report is reproducible) that calls the plotly.js the page inlines once, its
title, and optionally a static PNG shown instead when JavaScript is off.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._common import aligned_band, f32, position_columns, thin

PLOTLY_CONFIG = {"displaylogo": False, "responsive": True,
                 "toImageButtonOptions": {"format": "png"}}


class Figure(NamedTuple):
    """One figure of the page: plotly's ``<div>``, its title, a static PNG or None."""

    html: str
    title: str
    image: bytes | None = None


class Figures:
    """Turns plotly figures into :class:`Figure` snippets with fixed ids (no random uuids)."""

    def __init__(self):
        self.count = 0

    def make(self, fig, fig_id: str, height: int = 480, image: bytes | None = None) -> Figure:
        """The :class:`Figure` of ``fig``, ``height`` pixels high.

        Parameters
        ----------
        fig : plotly.graph_objects.Figure
        fig_id : str
            The ``id`` of its ``<div>``.
        height : int
            Pixels.
        image : bytes, optional
            A PNG of the same content, shown when JavaScript is off.
        """
        from markupsafe import Markup

        fig.update_layout(template="plotly_white", height=height,
                          margin=dict(l=60, r=20, t=50, b=50))
        self.count += 1
        div = fig.to_html(full_html=False, include_plotlyjs=False, div_id=fig_id,
                          config=PLOTLY_CONFIG, default_height=f"{height}px",
                          default_width="100%")
        return Figure(Markup(div), str(fig.layout.title.text or fig_id), image)


def _has(obj, *names):
    return obj is not None and all(hasattr(obj, n) for n in names)


def trajectory_3d(model, result, labels):
    """The demonstrations, X_gen (``result``: the trajectory written) and the key points.

    3-D with three position columns, x-y with two; the key points are coloured by
    their cluster's weight w_j (eq. 7); ``labels`` name the demonstrations.
    """
    import plotly.graph_objects as go

    pos, _ = position_columns(model)
    dims = pos[:3]
    names = [model.columns_[i] for i in dims]
    kind = go.Scatter3d if len(dims) == 3 else go.Scatter

    def xyz(X):
        keys = ("x", "y", "z")
        return {keys[k]: f32(X[:, d]) for k, d in enumerate(dims)}

    fig = go.Figure()
    for m, X in enumerate(model.demonstrations_):
        idx = thin(X.shape[0])
        fig.add_trace(kind(mode="lines", name=labels[m], line=dict(width=2),
                           opacity=0.55, **xyz(X[idx]), legendgroup=f"demo{m}",
                           hoverinfo="name"))
    fig.add_trace(kind(mode="lines", name="X_gen (generalized)",
                       line=dict(color="black", width=6), **xyz(result[1])))
    if _has(model, "key_points_", "weights_"):
        K = np.asarray(model.key_points_, dtype=float)
        W = np.broadcast_to(np.asarray(model.weights_, dtype=float), K.shape[:2])
        ok = np.isfinite(K[..., dims[0]])
        if _has(model, "null_mask_"):
            ok &= ~np.asarray(model.null_mask_, dtype=bool)
        pts = K[ok]
        fig.add_trace(kind(mode="markers", name="key points (colour: w_j)",
                           **xyz(pts), text=[f"cluster {j + 1}" for j in np.nonzero(ok)[1]],
                           marker=dict(size=3 if len(dims) == 3 else 5, color=f32(W[ok]),
                                       colorscale="Viridis", cmin=0, cmax=1,
                                       colorbar=dict(title="w_j", orientation="h", y=-0.08,
                                                     len=0.5, thickness=14))))
    stops = getattr(model, "rests_", None) or []
    if stops:
        at = {("x", "y", "z")[k]: [float(r.position[d]) for r in stops]
              for k, d in enumerate(dims)}                 # a few points: plain lists
        fig.add_trace(kind(mode="markers", name="stops (shared rests)", **at,
                           text=[f"stop {k + 1}: {r.time:.2f} s for {r.duration:.2f} s"
                                 for k, r in enumerate(stops)], hoverinfo="text+name",
                           marker=dict(symbol="diamond", size=7 if len(dims) == 3 else 11,
                                       color="#d62728", line=dict(color="black", width=1))))
    if len(dims) == 3:
        fig.update_layout(scene=dict(xaxis_title=names[0], yaxis_title=names[1],
                                     zaxis_title=names[2], aspectmode="data"))
    else:
        fig.update_layout(xaxis_title=names[0], yaxis_title=names[1])
        fig.update_yaxes(scaleanchor="x", scaleratio=1)
    fig.update_layout(title="Demonstrations, X_gen and key points (click a legend entry "
                            "to hide it)", legend=dict(itemsizing="constant"))
    return fig


#: What the per-dimension figure shows, for its caption and its static image.
DIMENSIONS_CAPTION = (
    "The demonstrations are warped onto X_gen's time axis: each is aligned by its DTW "
    "path to the reference, and reference frame u is drawn at the time the learner gives "
    "it (the time of the key-point clusters there, through which the spline X_gen "
    "passes). X_gen is drawn as it was learned, before any re-timing. Shaded spans: "
    "its stops, where most demonstrations rest.")


def dimensions(model):
    """Each dimension against X_gen's time: X_gen and the band of the aligned demonstrations.

    The band is :func:`~._common.aligned_band`: the demonstrations warped by their
    DTW paths onto the reference, whose frames are put on X_gen's time axis.  The
    variability tube of :mod:`keytraj.adaptation` (``std_``, from the key-point clusters'
    spread) is drawn around X_gen as +- 2 standard deviations, when the model has it.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    t, aligned = aligned_band(model)
    mean, sd = aligned.mean(axis=0), aligned.std(axis=0)
    lo, hi = aligned.min(axis=0), aligned.max(axis=0)
    cols = list(model.columns_)
    fig = make_subplots(rows=len(cols), cols=1, shared_xaxes=True, vertical_spacing=0.03)
    idx = thin(t.size)
    tt = f32(t[idx])
    tb = np.concatenate([tt, tt[::-1]])
    std = getattr(model, "std_", None)
    if std is not None and np.shape(std) != np.shape(model.trajectory_):
        std = None
    gi = thin(model.time_.size)
    for d, name in enumerate(cols):
        r = d + 1
        first = d == 0
        fig.add_trace(go.Scatter(x=tb, y=f32(np.concatenate([hi[idx, d], lo[idx, d][::-1]])),
                                 fill="toself", fillcolor="rgba(31,119,180,0.12)",
                                 line=dict(width=0), name="min-max of aligned demos",
                                 legendgroup="minmax", showlegend=first, hoverinfo="skip"),
                      row=r, col=1)
        fig.add_trace(go.Scatter(
            x=tb, y=f32(np.concatenate([mean[idx, d] + sd[idx, d],
                                        (mean[idx, d] - sd[idx, d])[::-1]])),
            fill="toself", fillcolor="rgba(31,119,180,0.30)", line=dict(width=0),
            name="mean +- 1 SD of aligned demos", legendgroup="sd", showlegend=first,
            hoverinfo="skip"), row=r, col=1)
        fig.add_trace(go.Scatter(x=tt, y=f32(mean[idx, d]), line=dict(color="#1f77b4",
                                 width=1, dash="dot"), name="mean of aligned demos",
                                 legendgroup="mean", showlegend=first), row=r, col=1)
        if std is not None:
            tg = f32(model.time_[gi])
            mid, half = model.trajectory_[gi, d], 2 * std[gi, d]
            fig.add_trace(go.Scatter(
                x=np.concatenate([tg, tg[::-1]]),
                y=f32(np.concatenate([mid + half, (mid - half)[::-1]])), fill="toself",
                fillcolor="rgba(214,39,40,0.18)", line=dict(width=0),
                name="tube of X_gen, +- 2 SD", legendgroup="tube", showlegend=first,
                hoverinfo="skip"), row=r, col=1)
        fig.add_trace(go.Scatter(x=f32(model.time_), y=f32(model.trajectory_[:, d]),
                                 line=dict(color="black", width=2), name="X_gen",
                                 legendgroup="gen", showlegend=first), row=r, col=1)
        fig.update_yaxes(title_text=name, row=r, col=1)
    for r in getattr(model, "rests_", None) or []:
        fig.add_vrect(x0=float(r.time), x1=float(r.end), fillcolor="rgba(214,39,40,0.15)",
                      line_width=0, layer="below", row="all", col=1)
    fig.update_xaxes(title_text="t (s), time of X_gen", row=len(cols), col=1)
    fig.update_layout(title="Each dimension against time, with the band of the "
                            "demonstrations warped onto X_gen's time by DTW")
    return fig


def _box_stats(x):
    """(q1, median, q3, lower fence, upper fence) of the finite values of ``x``, or None."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    iqr = q3 - q1
    lo = x[x >= q1 - 1.5 * iqr].min()
    hi = x[x <= q3 + 1.5 * iqr].max()
    return q1, med, q3, lo, hi


def screening_boxes(res, model, labels):
    """Figs. 5 and 10: speed, acceleration and jerk per unit, with X_gen's when known.

    ``labels`` name the units (``res.units``) on the axis.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from ..screening import QUANTITIES
    from .plotting import generalized_motion

    units = list(labels)
    data = {q: [res.pooled(u, q) for u in res.units] for q in QUANTITIES}
    flags = [u in res.flagged for u in res.units]
    try:
        gen = generalized_motion(model)["position"]
    except (ValueError, AttributeError):
        gen = {}
    if gen:
        units.append("X_gen")
        flags.append(None)
        for q in QUANTITIES:
            data[q].append(np.asarray(gen[q]))
    fig = make_subplots(rows=len(QUANTITIES), cols=1, shared_xaxes=True,
                        vertical_spacing=0.05)
    colors = ["#d62728" if f else ("#2ca02c" if f is None else "#1f77b4") for f in flags]
    for r, q in enumerate(QUANTITIES, start=1):
        stats = [_box_stats(x) for x in data[q]]
        ok = [i for i, s in enumerate(stats) if s is not None]
        for i in ok:
            q1, med, q3, lo, hi = stats[i]
            fig.add_trace(go.Box(x=[units[i]], q1=[q1], median=[med], q3=[q3],
                                 lowerfence=[lo], upperfence=[hi], name=units[i],
                                 marker_color=colors[i], showlegend=False), row=r, col=1)
        fig.update_yaxes(title_text={"speed": "|v| (unit/s)", "acceleration":
                                     "|a| (unit/s^2)", "jerk": "|j| (unit/s^3)"}[q],
                         type="log", row=r, col=1)
    fig.update_layout(title="Speed, acceleration and jerk per unit (Figs. 5 and 10); red: "
                            "flagged, green: X_gen")
    return fig


def key_points(model):
    """Figs. 2 and 6: X_delta with its LBG candidate key points, and after pruning."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    pos, _ = position_columns(model)
    dims = pos[:2] if len(pos) >= 2 else [0]
    m = int(model.delta_)
    X = model.demonstrations_[m]
    cand = np.asarray(model.candidate_key_points_[m], dtype=int)
    kept = np.asarray(model.delta_key_points_, dtype=int)
    fig = make_subplots(rows=1, cols=2, subplot_titles=(
        f"Fig. 2: LBG candidate key points ({cand.size})",
        f"Fig. 6: key points of X_delta after pruning ({kept.size})"))
    idx = thin(X.shape[0])

    def xy(rows):
        if len(dims) == 2:
            return dict(x=f32(X[rows, dims[0]]), y=f32(X[rows, dims[1]]))
        return dict(x=f32(rows * float(model.dt_)), y=f32(X[rows, dims[0]]))

    for c, frames in ((1, cand), (2, kept)):
        fig.add_trace(go.Scatter(mode="lines", **xy(idx), line=dict(color="grey", width=1),
                                 name=f"X_delta = demonstration {m + 1}", showlegend=c == 1),
                      row=1, col=c)
        fig.add_trace(go.Scatter(mode="markers", **xy(frames), name="key points",
                                 marker=dict(color="#d62728", size=7, symbol="circle-open"),
                                 showlegend=c == 1), row=1, col=c)
        fig.update_xaxes(title_text=model.columns_[dims[0]] if len(dims) == 2 else "t (s)",
                         row=1, col=c)
        fig.update_yaxes(title_text=model.columns_[dims[-1]], row=1, col=c)
    return fig


def clusters(model):
    """Fig. 7: the DTW-aligned key points of all demonstrations, coloured by weight, and X_gen."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    pos, _ = position_columns(model)
    dims = pos or list(range(len(model.columns_)))
    T = np.asarray(model.aligned_key_times_, dtype=float)
    K = np.asarray(model.key_points_, dtype=float)
    W = np.broadcast_to(np.asarray(model.weights_, dtype=float), T.shape)
    ok = np.isfinite(T)
    fig = make_subplots(rows=len(dims), cols=1, shared_xaxes=True, vertical_spacing=0.04)
    for r, d in enumerate(dims, start=1):
        fig.add_trace(go.Scatter(x=f32(model.time_), y=f32(model.trajectory_[:, d]),
                                 line=dict(color="black", width=1.5), name="X_gen",
                                 showlegend=r == 1), row=r, col=1)
        fig.add_trace(go.Scatter(x=f32(T[ok]), y=f32(K[..., d][ok]), mode="markers",
                                 name="aligned key points", showlegend=r == 1,
                                 marker=dict(size=5, color=f32(W[ok]), colorscale="Viridis",
                                             cmin=0, cmax=1, showscale=r == 1,
                                             colorbar=dict(title="w_j", x=1.0, y=0.5,
                                                           len=0.6))), row=r, col=1)
        fig.update_yaxes(title_text=model.columns_[d], row=r, col=1)
    fig.update_xaxes(title_text="t (s)", row=len(dims), col=1)
    fig.update_layout(title="Fig. 7: key points of all demonstrations after DTW alignment, "
                            "coloured by their cluster's weight",
                      legend=dict(orientation="h", y=1.0, yanchor="bottom", x=1.0,
                                  xanchor="right"))
    return fig


def baum_welch(history):
    """The total log-likelihood of every Baum-Welch iteration."""
    import plotly.graph_objects as go

    fig = go.Figure(go.Scatter(y=np.asarray(history, dtype=float),
                               x=np.arange(1, len(history) + 1),
                               mode="lines+markers", name="total log-likelihood"))
    fig.update_layout(title="Baum-Welch: total log-likelihood per iteration",
                      xaxis_title="iteration", yaxis_title="log-likelihood")
    return fig


def dtw_paths(model, labels):
    """Fig. 12: the warping path of every demonstration onto the reference.

    ``labels`` name the demonstrations.
    """
    import plotly.graph_objects as go

    fig = go.Figure()
    costs = getattr(model, "dtw_costs_", None)
    for m, p in enumerate(model.dtw_paths_):
        p = np.asarray(p)
        idx = thin(p.shape[0])
        label = labels[m] + ("" if costs is None else f", cost {float(costs[m]):.4g}")
        fig.add_trace(go.Scatter(x=p[idx, 1].astype(np.int32), y=p[idx, 0].astype(np.int32),
                                 mode="lines", name=label))
    fig.update_layout(title="Fig. 12: DTW warping paths of each demonstration onto "
                            "X_y,warped", xaxis_title="frame of the demonstration",
                      yaxis_title="frame of the reference X_y,warped")
    return fig


def weights(model):
    """Eqs. (6)-(7): the weight w_j and the RMSE of every key-point cluster."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    w = np.asarray(model.weights_, dtype=float)
    j = np.arange(1, w.size + 1)
    rmse = getattr(model, "cluster_rmse_", None)
    fig = make_subplots(rows=2 if rmse is not None else 1, cols=1, shared_xaxes=True)
    fig.add_trace(go.Bar(x=j, y=w, name="w_j (used)", marker_color="#2ca02c"), row=1, col=1)
    if hasattr(model, "eq7_weights_"):
        fig.add_trace(go.Scatter(x=j, y=np.asarray(model.eq7_weights_, dtype=float),
                                 mode="markers", name="eq. (7) weight"), row=1, col=1)
    fig.update_yaxes(title_text="weight", row=1, col=1)
    if rmse is not None:
        fig.add_trace(go.Bar(x=j, y=np.asarray(rmse, dtype=float), name="cluster RMSE (eq. 6)",
                             marker_color="#7f7f7f"), row=2, col=1)
        for attr, name in (("epsilon_min_", "epsilon_min"), ("epsilon_max_", "epsilon_max")):
            if hasattr(model, attr):
                v = float(getattr(model, attr))
                fig.add_trace(go.Scatter(x=[j[0], j[-1]], y=[v, v], mode="lines",
                                         line=dict(dash="dash"), name=name), row=2, col=1)
        fig.update_yaxes(title_text="RMSE (normalised)", row=2, col=1)
    fig.update_xaxes(title_text="key-point cluster j", row=2 if rmse is not None else 1, col=1)
    fig.update_layout(title="Weights of the key-point clusters (eqs. 6-7)")
    return fig


def comparison_heatmap(result):
    """Fig. 14: the eq. (8) differences of one scaling case as a grey map."""
    import plotly.graph_objects as go

    names = list(result.names)
    heat = go.Figure(go.Heatmap(z=np.asarray(result.matrix, dtype=float), x=names, y=names,
                                colorscale="Greys", colorbar=dict(title="eq. (8)")))
    heat.update_layout(title=f"Fig. 14: eq. (8) differences, {result.label} scaling",
                       yaxis=dict(autorange="reversed"))
    return heat


def comparison_bars(results):
    """Fig. 15: the cumulative eq. (8) differences, one panel per scaling case."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    names = list(results[0].names)
    bars = make_subplots(rows=len(results), cols=1, shared_xaxes=True,
                         subplot_titles=[r.label for r in results], vertical_spacing=0.06)
    for r_i, r in enumerate(results, start=1):
        best = int(np.argmin(r.cumulative))
        bars.add_trace(go.Bar(x=names, y=np.asarray(r.cumulative, dtype=float),
                              marker_color=["#ff7f0e" if i == best else "#1f77b4"
                                            for i in range(len(names))], showlegend=False),
                       row=r_i, col=1)
    bars.update_layout(title="Fig. 15: cumulative eq. (8) differences to the "
                             "demonstrations (orange: smallest)")
    return bars


def limits(curves, lim, cols, unit):
    """Speed and acceleration of the position columns ``cols`` of each ``(label, t, X)``."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from ..limits import speed_and_acceleration

    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    for (label, t, X), color in zip(curves, ("#1f77b4", "#ff7f0e")):
        v, a = speed_and_acceleration(t, X[:, cols])
        idx = thin(t.size, 4000)
        fig.add_trace(go.Scatter(x=f32(t[idx]), y=f32(v[idx]), name=f"speed, {label}",
                                 line=dict(color=color)), row=1, col=1)
        fig.add_trace(go.Scatter(x=f32(t[idx]), y=f32(a[idx]), name=f"acceleration, {label}",
                                 line=dict(color=color, dash="dot")), row=2, col=1)
    t_end = max(float(c[1][-1]) for c in curves)
    for row, key in ((1, "max_speed"), (2, "max_acc")):
        if lim.get(key) is not None:
            fig.add_trace(go.Scatter(x=[0, t_end], y=[lim[key]] * 2, mode="lines",
                                     line=dict(color="#d62728", dash="dash"),
                                     name=f"--{key.replace('_', '-')} {lim[key]:g}"),
                          row=row, col=1)
    fig.update_yaxes(title_text=f"speed ({unit}/s)", row=1, col=1)
    fig.update_yaxes(title_text=f"acceleration ({unit}/s^2)", row=2, col=1)
    fig.update_xaxes(title_text="t (s)", row=2, col=1)
    fig.update_layout(title="Speed and acceleration of the position columns")
    return fig
