"""One self-contained HTML report of a run: why the trajectory looks as it does.

:func:`write_report` turns a fitted :class:`~keytraj.learner.TrajectoryLearner`
and what happened around it (the inputs, the screening, the robot limits, an
optional comparison, the warnings) into one HTML file, in this order:

1. **Summary** - the command line, the keytraj version, the input files (rate,
   length, units, columns), every warning of the run, the result's length.
   Plain HTML: readable with JavaScript disabled.
2. **Trajectory** - an interactive 3-D view of the demonstrations and X_gen with
   the key points coloured by their cluster's weight w_j (eq. 7), and every
   dimension against time with the band of the DTW-aligned demonstrations.
3. **Screening** - the table with flagged units and reasons, and the box plots of
   speed, acceleration and jerk (Figs. 5 and 10).
4. **How it was learned** - key points (Figs. 2 and 6), aligned clusters (Fig. 7),
   the HMM (N_s, Q, Baum-Welch iterations, log-likelihoods), the DTW alignment
   (Fig. 12) and the weights (eqs. 6-7).
5. **Comparison** - eq. (8) against the baselines and the demonstrations
   (Figs. 14 and 15), when a comparison was run.
6. **Robot limits** - speed and acceleration against the limits, and the re-timing.
7. **Timings** (Table II) and all parameters.

The plots are plotly figures; plotly.js is inlined once, so the file opens
without a network connection.  Arrays are stored as float32 (plotly's base64
typed arrays) and the demonstrations are thinned for display to
:data:`MAX_DISPLAY_POINTS` samples each, which keeps a report at the paper's
size (12 demonstrations of 5500 samples) near 6 MB.  Each panel reads the
learner's attributes and is left out, with a note, when one is missing.

Numbers in the tables carry their full value in a ``data-value`` attribute, so
that a program (the browser tests) can compare them with ``--json`` output.
"""
from __future__ import annotations

import datetime as _dt
import html
import json
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._runtime.files import atomic_write
from ._runtime.timings import format_timings
from ._validation import KeytrajWarning
from ._version import __version__

__all__ = ["RunRecord", "write_report", "render_report", "record_warnings",
           "aligned_band", "MAX_DISPLAY_POINTS"]

#: Demonstrations are thinned to at most this many samples each in the plots.
MAX_DISPLAY_POINTS = 1500

_PLOTLY_CONFIG = {"displaylogo": False, "responsive": True,
                  "toImageButtonOptions": {"format": "png"}}


@dataclass
class RunRecord:
    """Everything a report shows about one run.

    Attributes
    ----------
    model : TrajectoryLearner
        Fitted.
    demos : list of Demonstration
        Every demonstration read (before screening), for the inputs table.
    command : str
        The command line that reproduces the run.
    kept : list of int, optional
        Indices into ``demos`` of the demonstrations learned from (default: all).
    screening : ScreeningResult, optional
    method : str
        The generalized trajectory written (``"keytraj"`` or a baseline).
    estimator : fitted estimator, optional
        The baseline of ``method`` (default: the model).
    result_time, result_trajectory : ndarray, optional
        The trajectory written, after ``--retime`` (default: the estimator's).
    limits : dict, optional
        ``{"max_speed", "max_acc", "unit", "violations": [Violation],
        "retimed": bool}``.
    comparison : dict, optional
        :func:`keytraj.methods.run_comparison`'s result.
    warnings : list of str
        Every warning of the run, in order.
    options : dict
        Every option of the command (shown with the parameters).
    """

    model: object
    demos: list
    command: str = ""
    kept: list | None = None
    screening: object = None
    method: str = "keytraj"
    estimator: object = None
    result_time: object = None
    result_trajectory: object = None
    limits: dict | None = None
    comparison: dict | None = None
    warnings: list = field(default_factory=list)
    options: dict = field(default_factory=dict)


@contextmanager
def record_warnings():
    """Collect the messages of every :class:`KeytrajWarning` shown in the block.

    The warnings are still shown as usual (the previous ``warnings.showwarning``
    is called); the yielded list receives each message as it is shown.
    """
    seen = []
    old = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, KeytrajWarning):
            seen.append(str(message))
        return old(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    try:
        yield seen
    finally:
        warnings.showwarning = old


# ----------------------------------------------------------------------------- numbers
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
    from .compare import warp_onto_reference

    L = int(model.reference_length_)
    aligned = np.stack([warp_onto_reference(X, p, L)
                        for X, p in zip(model.demonstrations_, model.dtw_paths_)])
    return np.arange(L) * float(model.dt_), aligned


def _thin(n, limit=MAX_DISPLAY_POINTS):
    """Indices of at most ``limit`` evenly spread samples of ``n``, first and last kept."""
    if n <= limit:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, limit).round().astype(int))


def _f32(a):
    return np.asarray(a, dtype=np.float32)


def _fmt(v, digits=4):
    if v is None:
        return "-"
    if isinstance(v, (float, np.floating)):
        if not np.isfinite(v):
            return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
        return f"{float(v):.{digits}g}"
    return str(v)


def _num(v, digits=4):
    """A table cell holding a number, with its full value in ``data-value``."""
    if isinstance(v, (bool, np.bool_)):
        return f"<td>{'yes' if v else 'no'}</td>"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return f"<td>{html.escape(str(v))}</td>"
    return f'<td class="num" data-value="{f!r}">{html.escape(_fmt(v, digits))}</td>'


def _table(headers, rows, *, cls="", table_id=None):
    tid = f' id="{table_id}"' if table_id else ""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(c if c.startswith("<td") else
                                    f"<td>{html.escape(c)}</td>" for c in r) + "</tr>"
                   for r in rows)
    return (f'<table class="{cls}"{tid}><thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table>")


def _esc(s):
    return html.escape(str(s))


# ----------------------------------------------------------------------------- figures
class _Figures:
    """Turns plotly figures into ``<div>`` snippets with fixed ids (no random uuids)."""

    def __init__(self):
        self.count = 0

    def html(self, fig, fig_id, height=480):
        fig.update_layout(template="plotly_white", height=height,
                          margin=dict(l=60, r=20, t=50, b=50))
        self.count += 1
        return ('<div class="figure">' + fig.to_html(
            full_html=False, include_plotlyjs=False, div_id=fig_id, config=_PLOTLY_CONFIG,
            default_height=f"{height}px", default_width="100%") + "</div>")


def _positions(model):
    from .screening import _split_columns

    pos, ang = _split_columns(model.columns_)
    return list(pos), list(ang)


def _has(obj, *names):
    return obj is not None and all(hasattr(obj, n) for n in names)


def _skip(what, missing):
    return (f'<p class="skipped">{_esc(what)}: not shown, the fitted model has no '
            f"{_esc(', '.join(missing))}.</p>")


def _missing(obj, *names):
    return [n for n in names if not hasattr(obj, n)]


def _trajectory_3d(figs, model, rec):
    import plotly.graph_objects as go

    pos, _ = _positions(model)
    need = _missing(model, "demonstrations_", "trajectory_", "columns_")
    if need:
        return _skip("3-D view", need)
    if len(pos) < 2:
        return "<p>The data have fewer than two position columns: no path view.</p>"
    dims = pos[:3]
    names = [model.columns_[i] for i in dims]
    kind = go.Scatter3d if len(dims) == 3 else go.Scatter
    labels = _demo_labels(model, rec)

    def xyz(X):
        keys = ("x", "y", "z")
        return {keys[k]: _f32(X[:, d]) for k, d in enumerate(dims)}

    fig = go.Figure()
    for m, X in enumerate(model.demonstrations_):
        idx = _thin(X.shape[0])
        fig.add_trace(kind(mode="lines", name=labels[m], line=dict(width=2),
                           opacity=0.55, **xyz(X[idx]), legendgroup=f"demo{m}",
                           hoverinfo="name"))
    fig.add_trace(kind(mode="lines", name="X_gen (generalized)",
                       line=dict(color="black", width=6), **xyz(_result(model, rec)[1])))
    if _has(model, "key_points_", "weights_"):
        K = np.asarray(model.key_points_, dtype=float)
        W = np.broadcast_to(np.asarray(model.weights_, dtype=float), K.shape[:2])
        ok = np.isfinite(K[..., dims[0]])
        if _has(model, "null_mask_"):
            ok &= ~np.asarray(model.null_mask_, dtype=bool)
        pts = K[ok]
        fig.add_trace(kind(mode="markers", name="key points (colour: w_j)",
                           **xyz(pts), text=[f"cluster {j + 1}" for j in np.nonzero(ok)[1]],
                           marker=dict(size=3 if len(dims) == 3 else 5, color=_f32(W[ok]),
                                       colorscale="Viridis", cmin=0, cmax=1,
                                       colorbar=dict(title="w_j", orientation="h", y=-0.08,
                                                     len=0.5, thickness=14))))
    if len(dims) == 3:
        fig.update_layout(scene=dict(xaxis_title=names[0], yaxis_title=names[1],
                                     zaxis_title=names[2], aspectmode="data"))
    else:
        fig.update_layout(xaxis_title=names[0], yaxis_title=names[1])
        fig.update_yaxes(scaleanchor="x", scaleratio=1)
    fig.update_layout(title="Demonstrations, X_gen and key points (click a legend entry "
                            "to hide it)", legend=dict(itemsizing="constant"))
    return figs.html(fig, "fig-trajectory-3d", height=640)


def _dimensions(figs, model, rec):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    need = _missing(model, "demonstrations_", "dtw_paths_", "reference_length_", "dt_",
                    "time_", "trajectory_", "columns_")
    if need:
        return _skip("Per-dimension plots", need)
    t, aligned = aligned_band(model)
    mean, sd = aligned.mean(axis=0), aligned.std(axis=0)
    lo, hi = aligned.min(axis=0), aligned.max(axis=0)
    cols = list(model.columns_)
    fig = make_subplots(rows=len(cols), cols=1, shared_xaxes=True, vertical_spacing=0.03)
    idx = _thin(t.size)
    tt = _f32(t[idx])
    tb = np.concatenate([tt, tt[::-1]])
    for d, name in enumerate(cols):
        r = d + 1
        first = d == 0
        fig.add_trace(go.Scatter(x=tb, y=_f32(np.concatenate([hi[idx, d], lo[idx, d][::-1]])),
                                 fill="toself", fillcolor="rgba(31,119,180,0.12)",
                                 line=dict(width=0), name="min-max of aligned demos",
                                 legendgroup="minmax", showlegend=first, hoverinfo="skip"),
                      row=r, col=1)
        fig.add_trace(go.Scatter(
            x=tb, y=_f32(np.concatenate([mean[idx, d] + sd[idx, d],
                                         (mean[idx, d] - sd[idx, d])[::-1]])),
            fill="toself", fillcolor="rgba(31,119,180,0.30)", line=dict(width=0),
            name="mean +- 1 SD of aligned demos", legendgroup="sd", showlegend=first,
            hoverinfo="skip"), row=r, col=1)
        fig.add_trace(go.Scatter(x=tt, y=_f32(mean[idx, d]), line=dict(color="#1f77b4",
                                 width=1, dash="dot"), name="mean of aligned demos",
                                 legendgroup="mean", showlegend=first), row=r, col=1)
        fig.add_trace(go.Scatter(x=_f32(model.time_), y=_f32(model.trajectory_[:, d]),
                                 line=dict(color="black", width=2), name="X_gen",
                                 legendgroup="gen", showlegend=first), row=r, col=1)
        fig.update_yaxes(title_text=name, row=r, col=1)
    fig.update_xaxes(title_text="t (s), time of the DTW reference X_y,warped", row=len(cols),
                     col=1)
    fig.update_layout(title="Each dimension against time, with the band of the "
                            "demonstrations aligned by DTW")
    return figs.html(fig, "fig-dimensions", height=max(420, 190 * len(cols)))


def _demo_labels(model, rec):
    srcs = getattr(model, "sources_", None) or []
    out = []
    for m in range(len(model.demonstrations_)):
        s = srcs[m] if m < len(srcs) and srcs[m] else None
        out.append(f"X{m + 1}" + (f" ({Path(str(s)).name})" if s else ""))
    return out


def _result(model, rec):
    est = rec.estimator if rec.estimator is not None else model
    t = rec.result_time if rec.result_time is not None else est.time_
    X = rec.result_trajectory if rec.result_trajectory is not None else est.trajectory_
    return np.asarray(t, dtype=float), np.asarray(X, dtype=float)


# ----------------------------------------------------------------------------- sections
def _summary(rec):
    model = rec.model
    t, X = _result(model, rec)
    kept = set(range(len(rec.demos)) if rec.kept is None else rec.kept)
    rows = []
    for i, d in enumerate(rec.demos):
        time = np.asarray(d.time, dtype=float)
        n = time.size
        dur = float(time[-1] - time[0]) if n > 1 else 0.0
        rate = (n - 1) / dur if dur > 0 else float("nan")
        rows.append([str(d.source), _num(n), _num(rate), _num(dur),
                     str(getattr(d, "units", None) or "not stated"), ", ".join(d.columns),
                     "learned from" if i in kept else "dropped by screening"])
    inputs = _table(["file", "samples", "rate (Hz)", "duration (s)", "units", "columns",
                     "used"], rows, table_id="inputs")
    warns = "".join(f"<li>{_esc(w)}</li>" for w in rec.warnings)
    warn_html = (f'<ul class="warnings" id="warnings">{warns}</ul>' if warns
                 else '<p id="warnings">No warning.</p>')
    dur = float(t[-1] - t[0]) if t.size > 1 else 0.0
    unit = getattr(rec.demos[0], "units", None) if rec.demos else None
    retimed = "yes (see Robot limits)" if (rec.limits or {}).get("retimed") else "no"
    result = _table(["method", "samples", "duration (s)", "rate (Hz)", "columns", "units",
                     "retimed"],
                    [[rec.method, _num(t.size), _num(dur),
                      _num((t.size - 1) / dur if dur > 0 else float("nan")),
                      ", ".join(model.columns_), str(unit or "not stated"), retimed]],
                    table_id="result")
    return f"""
<section id="summary"><h2>1. Summary</h2>
<p>Reproduce with:</p><pre id="command">{_esc(rec.command)}</pre>
<p>keytraj <span id="version">{_esc(__version__)}</span>, report written
{_esc(_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC'))}.</p>
<h3>Input files</h3>{inputs}
<h3>Warnings of the run</h3>{warn_html}
<h3>Result</h3>{result}
<noscript><p class="note">The interactive plots below need JavaScript; the tables do
not.</p></noscript>
</section>"""


def _screening(figs, rec):
    res = rec.screening
    if res is None:
        return ('<section id="screening"><h2>3. Screening</h2><p>Not run.</p></section>')
    reasons = getattr(res, "reasons", None) or {}
    if isinstance(reasons, (list, tuple)) and len(reasons) == len(res.units):
        reasons = dict(zip(res.units, reasons))
    crit = list(res.rule.get("criteria", ()))
    rows = []
    for u in res.units:
        st = res.statistics[u]["position"]
        row = [str(u), _num(res.statistics[u]["n_demos"])]
        for q in ("speed", "acceleration", "jerk"):
            row.append(_num(st[q]["median"]) if q in st else "-")
        row.append(_num(st["roughness"]) if "roughness" in st else "-")
        for c in crit:
            row.append(_num(res.scores[u][c]["z"], 3))
        flagged = u in res.flagged
        why = reasons.get(u) if isinstance(reasons, dict) else None
        if isinstance(why, (list, tuple)):
            why = "; ".join(str(w) for w in why)
        if flagged and not why:
            why = ", ".join(c for c in crit if res.scores[u][c].get("flag")) or "flagged"
        row.append("flagged" if flagged else "")
        row.append(str(why or ""))
        rows.append(row)
    table = _table(["unit", "demos", "speed median", "acceleration median", "jerk median",
                    "roughness"] + [f"z {c}" for c in crit] + ["flag", "reasons"], rows,
                   table_id="screening-table")
    rule = (f"rule: {', '.join(crit)}: modified z-score of the log &gt; "
            f"{_esc(res.rule.get('threshold'))} and &gt; {_esc(res.rule.get('min_ratio'))} "
            "x the median unit. Medians in unit/s, unit/s^2, unit/s^3.")
    out = ", ".join(res.outliers) or "none"
    return f"""
<section id="screening"><h2>3. Screening (Section V-A)</h2>{table}
<p>{rule}</p><p>Dropped before learning: <span id="outliers">{_esc(out)}</span></p>
{_boxes(figs, rec)}</section>"""


def _box_stats(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    iqr = q3 - q1
    lo = x[x >= q1 - 1.5 * iqr].min()
    hi = x[x <= q3 + 1.5 * iqr].max()
    return q1, med, q3, lo, hi


def _boxes(figs, rec):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from .plotting import generalized_motion
    from .screening import QUANTITIES

    res = rec.screening
    units = [str(u) for u in res.units]
    data = {q: [res.pooled(u, q) for u in res.units] for q in QUANTITIES}
    flags = [u in res.flagged for u in res.units]
    try:
        gen = generalized_motion(rec.model)["position"]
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
    return figs.html(fig, "fig-screening", height=720)


def _learned(figs, model):
    parts = ['<section id="learned"><h2>4. How it was learned</h2>']
    parts.append(_key_points(figs, model))
    parts.append(_clusters(figs, model))
    parts.append(_hmm(figs, model))
    parts.append(_dtw(figs, model))
    parts.append(_weights(figs, model))
    parts.append("</section>")
    return "".join(parts)


def _key_points(figs, model):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    need = _missing(model, "demonstrations_", "candidate_key_points_", "delta_",
                    "delta_key_points_", "columns_")
    if need:
        return "<h3>Key points (Figs. 2 and 6)</h3>" + _skip("Key points", need)
    pos, _ = _positions(model)
    dims = pos[:2] if len(pos) >= 2 else [0]
    m = int(model.delta_)
    X = model.demonstrations_[m]
    cand = np.asarray(model.candidate_key_points_[m], dtype=int)
    kept = np.asarray(model.delta_key_points_, dtype=int)
    fig = make_subplots(rows=1, cols=2, subplot_titles=(
        f"Fig. 2: LBG candidate key points ({cand.size})",
        f"Fig. 6: key points of X_delta after pruning ({kept.size})"))
    idx = _thin(X.shape[0])

    def xy(rows):
        if len(dims) == 2:
            return dict(x=_f32(X[rows, dims[0]]), y=_f32(X[rows, dims[1]]))
        return dict(x=_f32(rows * float(model.dt_)), y=_f32(X[rows, dims[0]]))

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
    n_cand = [len(c) for c in model.candidate_key_points_]
    txt = (f"<p>X_delta, the demonstration of least LBG distortion (eq. 1), is demonstration "
           f"{m + 1}. Candidate key points per demonstration: "
           f"{', '.join(str(n) for n in n_cand)}.</p>")
    return "<h3>Key points (Figs. 2 and 6)</h3>" + txt + figs.html(fig, "fig-key-points")


def _clusters(figs, model):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    need = _missing(model, "aligned_key_times_", "key_points_", "weights_", "time_",
                    "trajectory_", "columns_")
    if need:
        return "<h3>Aligned key-point clusters (Fig. 7)</h3>" + _skip("Fig. 7", need)
    pos, _ = _positions(model)
    dims = pos or list(range(len(model.columns_)))
    T = np.asarray(model.aligned_key_times_, dtype=float)
    K = np.asarray(model.key_points_, dtype=float)
    W = np.broadcast_to(np.asarray(model.weights_, dtype=float), T.shape)
    ok = np.isfinite(T)
    fig = make_subplots(rows=len(dims), cols=1, shared_xaxes=True, vertical_spacing=0.04)
    for r, d in enumerate(dims, start=1):
        fig.add_trace(go.Scatter(x=_f32(model.time_), y=_f32(model.trajectory_[:, d]),
                                 line=dict(color="black", width=1.5), name="X_gen",
                                 showlegend=r == 1), row=r, col=1)
        fig.add_trace(go.Scatter(x=_f32(T[ok]), y=_f32(K[..., d][ok]), mode="markers",
                                 name="aligned key points", showlegend=r == 1,
                                 marker=dict(size=5, color=_f32(W[ok]), colorscale="Viridis",
                                             cmin=0, cmax=1, showscale=r == 1,
                                             colorbar=dict(title="w_j", x=1.0, y=0.5,
                                                           len=0.6))), row=r, col=1)
        fig.update_yaxes(title_text=model.columns_[d], row=r, col=1)
    fig.update_xaxes(title_text="t (s)", row=len(dims), col=1)
    fig.update_layout(title="Fig. 7: key points of all demonstrations after DTW alignment, "
                            "coloured by their cluster's weight",
                      legend=dict(orientation="h", y=1.0, yanchor="bottom", x=1.0,
                                  xanchor="right"))
    return ("<h3>Aligned key-point clusters (Fig. 7)</h3>"
            + figs.html(fig, "fig-clusters", height=max(400, 210 * len(dims))))


def _hmm(figs, model):
    import plotly.graph_objects as go

    rows = []
    for label, attr in (("states N_s", "n_states_"), ("symbols Q", "n_symbols_")):
        if hasattr(model, attr):
            rows.append([label, _num(getattr(model, attr))])
    hmm = getattr(model, "hmm_", None)
    if hmm is not None:
        for label, attr in (("Baum-Welch iterations", "n_iter_"), ("converged", "converged_")):
            if hasattr(hmm, attr):
                rows.append([label, _num(getattr(hmm, attr))])
    if hasattr(model, "reference_"):
        rows.append(["reference X_y (most likely)", f"demonstration {int(model.reference_) + 1}"])
    out = "<h3>The HMM</h3>"
    out += _table(["", "value"], rows, table_id="hmm-table") if rows else _skip(
        "HMM", ["n_states_", "hmm_"])
    if hasattr(model, "log_likelihoods_"):
        ll = np.asarray(model.log_likelihoods_, dtype=float)
        out += _table(["demonstration", "log-likelihood"],
                      [[f"X{m + 1}", _num(v, 8)] for m, v in enumerate(ll)],
                      table_id="loglik-table")
    hist = getattr(hmm, "log_likelihood_history_", None) if hmm is not None else None
    if hist is not None and len(hist):
        fig = go.Figure(go.Scatter(y=np.asarray(hist, dtype=float), x=np.arange(1, len(hist) + 1),
                                   mode="lines+markers", name="total log-likelihood"))
        fig.update_layout(title="Baum-Welch: total log-likelihood per iteration",
                          xaxis_title="iteration", yaxis_title="log-likelihood")
        out += figs.html(fig, "fig-baum-welch", height=340)
    return out


def _dtw(figs, model):
    import plotly.graph_objects as go

    need = _missing(model, "dtw_paths_")
    if need:
        return "<h3>DTW alignment (Fig. 12)</h3>" + _skip("DTW", need)
    fig = go.Figure()
    costs = getattr(model, "dtw_costs_", None)
    for m, p in enumerate(model.dtw_paths_):
        p = np.asarray(p)
        idx = _thin(p.shape[0])
        label = f"X{m + 1}" + ("" if costs is None else f" (cost {float(costs[m]):.4g})")
        fig.add_trace(go.Scatter(x=p[idx, 1].astype(np.int32), y=p[idx, 0].astype(np.int32),
                                 mode="lines", name=label))
    fig.update_layout(title="Fig. 12: DTW warping paths of each demonstration onto "
                            "X_y,warped", xaxis_title="frame of the demonstration",
                      yaxis_title="frame of the reference X_y,warped")
    return "<h3>DTW alignment (Fig. 12)</h3>" + figs.html(fig, "fig-dtw", height=460)


def _weights(figs, model):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    need = _missing(model, "weights_")
    if need:
        return "<h3>Weights (eqs. 6-7)</h3>" + _skip("Weights", need)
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
    return "<h3>Weights (eqs. 6-7)</h3>" + figs.html(fig, "fig-weights", height=520)


def _comparison(figs, rec):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    if rec.comparison is None:
        return ('<section id="comparison"><h2>5. Comparison</h2><p>Not run (add '
                "<code>--compare</code>; it is off by default because GMM/GMR is slow).</p>"
                "</section>")
    results = rec.comparison["results"]
    names = list(results[0].names)
    rows = [[n] + [_num(r.cumulative[i], 6) for r in results] for i, n in enumerate(names)]
    table = _table(["trajectory"] + [r.label for r in results], rows,
                   table_id="comparison-table")
    first = results[0]
    heat = go.Figure(go.Heatmap(z=np.asarray(first.matrix, dtype=float), x=names, y=names,
                                colorscale="Greys", colorbar=dict(title="eq. (8)")))
    heat.update_layout(title=f"Fig. 14: eq. (8) differences, {first.label} scaling",
                       yaxis=dict(autorange="reversed"))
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
    return f"""
<section id="comparison"><h2>5. Comparison (Section VI, eq. 8)</h2>
<p>Cumulative eq. (8) differences of each trajectory to the demonstrations, per
scaling case (the numbers of <code>keytraj compare --json</code>'s
<code>cumulative</code>).</p>{table}
{figs.html(heat, "fig-comparison-heatmap", height=560)}
{figs.html(bars, "fig-comparison-cumulative", height=max(360, 220 * len(results)))}
</section>"""


def _limits(figs, rec):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from .limits import speed_and_acceleration

    lim = rec.limits or {}
    model = rec.model
    est = rec.estimator if rec.estimator is not None else model
    pos, _ = _positions(model)
    cols = pos or list(range(len(model.columns_)))
    unit = lim.get("unit") or "unit"
    curves = [("as learned", np.asarray(est.time_, dtype=float),
               np.asarray(est.trajectory_, dtype=float))]
    if lim.get("retimed"):
        t, X = _result(model, rec)
        curves.append(("retimed", t, X))
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    for (label, t, X), color in zip(curves, ("#1f77b4", "#ff7f0e")):
        v, a = speed_and_acceleration(t, X[:, cols])
        idx = _thin(t.size, 4000)
        fig.add_trace(go.Scatter(x=_f32(t[idx]), y=_f32(v[idx]), name=f"speed, {label}",
                                 line=dict(color=color)), row=1, col=1)
        fig.add_trace(go.Scatter(x=_f32(t[idx]), y=_f32(a[idx]), name=f"acceleration, {label}",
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
    if not lim or (lim.get("max_speed") is None and lim.get("max_acc") is None):
        said = ("<p>No limit given (<code>--max-speed</code>, <code>--max-acc</code>): the "
                "profiles are shown for reference.</p>")
    else:
        viol = lim.get("violations") or []
        items = "".join(f"<li>{_esc(v)}</li>" for v in viol)
        said = (f"<p>Limits: speed {_esc(lim.get('max_speed'))}, acceleration "
                f"{_esc(lim.get('max_acc'))} ({_esc(unit)}).</p>"
                + (f'<ul id="violations">{items}</ul>' if viol
                   else '<p id="violations">Within the limits.</p>'))
        if lim.get("retimed"):
            t, _ = _result(model, rec)
            said += (f"<p>--retime: {float(t[-1] - t[0]):.2f} s instead of "
                     f"{float(est.time_[-1] - est.time_[0]):.2f} s, the same path.</p>")
        elif viol:
            said += "<p>Not retimed (add <code>--retime</code>).</p>"
    return (f'<section id="limits"><h2>6. Robot limits</h2>{said}'
            f'{figs.html(fig, "fig-limits", height=520)}</section>')


def _timings(rec):
    model = rec.model
    blocks = []
    tables = [("keytraj (Table II)", getattr(model, "timings_", None))]
    if rec.estimator is not None and rec.estimator is not model:
        tables.append((f"{rec.method}", getattr(rec.estimator, "timings_", None)))
    if rec.comparison:
        for name, t in rec.comparison.get("timings", {}).items():
            if "Gen1" not in name:
                tables.append((f"{name} (Table III)", t))
    for i, (name, t) in enumerate(tables):
        if not t:
            continue
        rows = [[s.replace("_", " "), _num(c, 3), _num(w, 3)] for s, (c, w) in t.items()]
        rows.append(["total", _num(sum(c for c, _ in t.values()), 3),
                     _num(sum(w for _, w in t.values()), 3)])
        blocks.append(f"<h3>CPU times, {_esc(name)}</h3>"
                      + _table(["step", "CPU s", "wall s"], rows,
                               table_id="timings-table" if i == 0 else f"timings-table-{i}")
                      + f'<pre class="hidden-text">{_esc(format_timings(t))}</pre>')
    params = {}
    if hasattr(model, "get_params"):
        params.update(model.get_params())
    prow = [[k, _esc(json.dumps(v, default=str))] for k, v in sorted(params.items())]
    orow = [[k, _esc(json.dumps(v, default=str))] for k, v in sorted(rec.options.items())]
    fitted = []
    for label, attr in (("rate of the result (Hz)", "rate_"),
                        ("learning rate (Hz)", "learning_rate_"),
                        ("effective spline smoothing p", "smoothing_p_"),
                        ("velocity delay (frames)", "delay_"),
                        ("epsilon_min", "epsilon_min_"), ("epsilon_max", "epsilon_max_")):
        if hasattr(model, attr):
            fitted.append([label, _num(getattr(model, attr), 6)])
    return f"""
<section id="timings"><h2>7. Timings and parameters</h2>{''.join(blocks)}
<h3>Learner parameters</h3>{_table(['parameter', 'value'], prow, table_id='params-table')}
<h3>Values the fit chose</h3>{_table(['', 'value'], fitted, table_id='fitted-table')}
<h3>Command options</h3>{_table(['option', 'value'], orow, table_id='options-table')}
</section>"""


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:0 auto;max-width:1200px;
padding:0 1.5em 3em;color:#222;line-height:1.4}
h1{margin-top:.8em}h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:2em}
nav a{margin-right:1em}table{border-collapse:collapse;margin:.5em 0 1em;font-size:.9em}
th,td{border:1px solid #ddd;padding:.25em .6em;text-align:left;vertical-align:top}
td.num{text-align:right;font-variant-numeric:tabular-nums}th{background:#f4f4f4}
pre{background:#f6f8fa;padding:.6em;overflow-x:auto;white-space:pre-wrap}
.warnings li{color:#8a4b00}.skipped,.note{color:#777;font-style:italic}
.figure{margin:1em 0}.hidden-text{display:none}
"""


def render_report(rec: RunRecord) -> str:
    """The report of ``rec`` as one HTML string (see the module docstring)."""
    from plotly.offline import get_plotlyjs

    model = rec.model
    if not hasattr(model, "trajectory_"):
        raise ValueError("model should be a fitted TrajectoryLearner (call fit first).")
    figs = _Figures()
    body = [_summary(rec),
            '<section id="trajectory"><h2>2. Trajectory</h2>',
            _trajectory_3d(figs, model, rec), _dimensions(figs, model, rec), "</section>",
            _screening(figs, rec), _learned(figs, model), _comparison(figs, rec),
            _limits(figs, rec), _timings(rec)]
    nav = " ".join(f'<a href="#{a}">{t}</a>' for a, t in (
        ("summary", "Summary"), ("trajectory", "Trajectory"), ("screening", "Screening"),
        ("learned", "How it was learned"), ("comparison", "Comparison"),
        ("limits", "Robot limits"), ("timings", "Timings")))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="keytraj {_esc(__version__)}">
<title>keytraj report</title><style>{_CSS}</style>
<script type="text/javascript">{get_plotlyjs()}</script>
</head><body>
<h1>keytraj report</h1><nav>{nav}</nav>
{''.join(body)}
</body></html>
"""


def write_report(path, rec: RunRecord) -> Path:
    """Write the report of ``rec`` to ``path`` atomically (temp file + rename).

    Parameters
    ----------
    path : str or path-like
        The HTML file; its folder must exist.
    rec : RunRecord

    Returns
    -------
    Path
    """
    text = render_report(rec).encode("utf-8")
    return atomic_write(Path(path), lambda fh: fh.write(text))
