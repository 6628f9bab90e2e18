"""A self-contained HTML report of one adaptation: the tube as a band, the frames, the errors."""
from __future__ import annotations

import html
from pathlib import Path

import numpy as np

__all__ = ["render_adaptation_report", "write_adaptation_report"]


def _table(headers, rows):
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def render_adaptation_report(model, adapted, *, command="", result=None) -> str:
    """The report as one HTML string.

    Parameters
    ----------
    model, adapted : TrajectoryLearner
        The learned model and the result of its ``adapt``.
    command : str
        The command line, shown at the top.
    result : (time (n,), trajectory (n, D)), optional
        What was written (after ``--retime``); default the adapted trajectory.
    """
    import plotly.graph_objects as go
    from plotly.offline import get_plotlyjs
    from plotly.subplots import make_subplots

    info = adapted.adaptation_
    t, X = result if result is not None else (adapted.time_, adapted.trajectory_)
    cols = list(adapted.columns_)
    fig = make_subplots(rows=len(cols), cols=1, shared_xaxes=True, vertical_spacing=0.02)
    ta = np.asarray(adapted.time_, dtype=np.float32)
    tb = np.concatenate([ta, ta[::-1]])
    for d, name in enumerate(cols):
        first = d == 0
        lo = adapted.trajectory_[:, d] - 2 * adapted.std_[:, d]
        hi = adapted.trajectory_[:, d] + 2 * adapted.std_[:, d]
        fig.add_trace(go.Scatter(x=tb, y=np.concatenate([hi, lo[::-1]]).astype(np.float32),
                                 fill="toself", fillcolor="rgba(31,119,180,0.25)",
                                 line=dict(width=0), name="tube, +-2 SD", legendgroup="tube",
                                 showlegend=first, hoverinfo="skip"), row=d + 1, col=1)
        fig.add_trace(go.Scatter(x=np.asarray(model.time_, np.float32),
                                 y=np.asarray(model.trajectory_[:, d], np.float32),
                                 line=dict(color="grey", dash="dot"), name="learned",
                                 legendgroup="learned", showlegend=first), row=d + 1, col=1)
        fig.add_trace(go.Scatter(x=ta, y=np.asarray(adapted.trajectory_[:, d], np.float32),
                                 line=dict(color="black"), name="adapted",
                                 legendgroup="adapted", showlegend=first), row=d + 1, col=1)
        fig.update_yaxes(title_text=name, row=d + 1, col=1)
    fig.update_xaxes(title_text="t (s); the adapted trajectory on its own time axis "
                                f"({info.get('timing', 'learned')} timing)", row=len(cols), col=1)
    fig.update_layout(title="Each dimension, learned and adapted, with the tube of the new "
                            "scene", height=max(420, 170 * len(cols)))
    dist = [[k, f"{v['mahalanobis']:.2f}", f"{v['offset']:.1f}", f"{v['angle_deg']:.1f}",
             "yes" if v["outside"] else "no"] for k, v in info["frame_distances"].items()]
    errs = [[f"{e['t']:.3f}", f"{e['position']:.2e}", f"{e.get('orientation_deg', 0.0):.2e}"]
            for e in info["constraint_errors"]]
    warns = "".join(f"<li>{html.escape(w)}</li>" for w in info["warnings"]) or "<li>none</li>"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>keytraj adaptation report</title>
<style>body{{font-family:sans-serif;margin:2em}}
td,th{{padding:2px 8px;border-bottom:1px solid #ddd}}</style>
<script type="text/javascript">{get_plotlyjs()}</script></head><body>
<h1>keytraj adaptation report</h1>
<pre id="command">{html.escape(command)}</pre>
<h2>Warnings</h2><ul id="warnings">{warns}</ul>
<h2>Frames given, and how far from the demonstrated poses</h2>
{_table(["frame", "Mahalanobis", "offset", "angle (deg)", "far outside"], dist)}
<h2>Constraints met</h2>
{_table(["t (s)", "position error", "orientation error (deg)"], errs)}
<p>{t.size} samples written, {float(t[-1] - t[0]):.2f} s.</p>
<h2>Trajectory and tube</h2>
{fig.to_html(full_html=False, include_plotlyjs=False, div_id="fig-tube")}
</body></html>
"""


def write_adaptation_report(path, model, adapted, *, command="", result=None) -> Path:
    """Write :func:`render_adaptation_report` to ``path`` atomically."""
    from .._runtime.files import atomic_write

    text = render_adaptation_report(model, adapted, command=command, result=result)
    return atomic_write(Path(path), lambda fh: fh.write(text.encode("utf-8")))
