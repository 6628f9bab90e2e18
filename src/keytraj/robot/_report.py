"""The HTML report of ``keytraj robot``: is the path feasible, and where does it fail.

Sections, in order:

1. **Summary** - robot, input, base, TCP, the result of every check and the table
   of violations with their spans (plain HTML).
2. **Robot** - a 3-D view in the trajectory's frame: the TCP path, coloured
   where a check fails, and the robot drawn as a chain through its joint origins
   to the TCP at five poses along the path (first, quartiles, last).
3. **Joints** - every joint against time (degrees) with its position limits.
4. **Margins** - the singularity margin (smallest singular value) with its
   threshold, and the distance to the nearest joint limit, along the path.

Self-contained: one page (:data:`PAGE`, a :class:`string.Template`) with its own
style, plotly figures from ``Figure.to_html`` with fixed ids, plotly.js inlined
once, in the first figure.
"""
from __future__ import annotations

import html
from pathlib import Path
from string import Template

import numpy as np

from .._runtime.files import atomic_write
from .._version import __version__
from ._poses import UNIT_TO_METRES
from ._solve import pose_list

__all__ = ["render_robot_report", "write_robot_report", "robot_poses", "PAGE"]

#: Largest number of samples drawn per line (evenly spread, first and last kept).
MAX_DISPLAY_POINTS = 1500

PAGE = Template("""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="keytraj $version">
<title>keytraj robot report</title>
<style>
body{font:15px/1.45 system-ui,sans-serif;color:#1b1b1b;max-width:74rem;margin:auto;
padding:0 1.2rem 2.5rem}
h2{margin-top:1.8em;padding-bottom:.15em;border-bottom:1px solid #ccc}
nav a{padding-right:.9em}
table{border-collapse:collapse;font-size:.88em;margin:.4em 0 1em}
td,th{padding:.2em .55em;border:1px solid #d8d8d8;text-align:left}
th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums}
pre{white-space:pre-wrap;background:#f5f5f5;padding:.5em}.note{color:#666}
</style>
</head><body>
<h1>keytraj robot report</h1><nav>$nav</nav>
$body
</body></html>
""")

_PLOTLY_CONFIG = {"displaylogo": False, "responsive": True,
                  "toImageButtonOptions": {"format": "png"}}


def _every(n, limit=MAX_DISPLAY_POINTS):
    """Every k-th of ``n`` sample indices, at most about ``limit``, the last included."""
    step = max(1, -(-n // limit))
    return np.r_[np.arange(0, n - 1, step), n - 1] if n > 1 else np.arange(n)


def _cell(value):
    """A table cell: numbers right-aligned with 4 significant digits, text escaped."""
    if isinstance(value, (float, int, np.floating, np.integer)) and not isinstance(value, bool):
        return f'<td class="num">{float(value):.4g}</td>'
    return f"<td>{html.escape(str(value))}</td>"


def _table(headers, rows, table_id):
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(_cell(c) for c in r) + "</tr>" for r in rows)
    return (f'<table id="{table_id}"><thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table>")


def _figure_div(fig, fig_id, height, with_plotlyjs):
    """One figure as a ``<div>`` with a fixed id (no random uuid).

    plotly.js is inlined when ``with_plotlyjs`` (the page's first figure).
    """
    fig.update_layout(template="plotly_white", height=height,
                      margin=dict(l=60, r=20, t=50, b=50))
    div = fig.to_html(full_html=False, include_plotlyjs=bool(with_plotlyjs), div_id=fig_id,
                      config=_PLOTLY_CONFIG, default_height=f"{height}px",
                      default_width="100%")
    return f'<div class="figure">{div}</div>'


#: Poses drawn along the path (fractions of its samples).
POSE_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)


def robot_poses(solver, theta, base, units):
    """Joint origins and the TCP of each row of ``theta``, in the trajectory's frame.

    Returns
    -------
    ndarray (K, n + 2, 3)
        The root frame's origin, each joint's origin, then the TCP, in trajectory units.
    """
    pin = solver.pin
    robot = solver.robot
    scale = UNIT_TO_METRES[units]
    T_world = np.array(base, dtype=float)
    T_world[:3, 3] *= scale
    T_world = T_world @ np.linalg.inv(robot.root_placement)
    out = []
    for th in np.atleast_2d(theta):
        q = th if solver.simple else robot.configuration(th)
        pin.framesForwardKinematics(solver.model, solver.data, q)
        pts = [robot.root_placement[:3, 3]]
        pts += [np.array(solver.data.oMi[j].translation) for j in range(1, solver.model.njoints)]
        pts.append(np.array(solver.data.oMf[solver.fid].translation))
        P = np.array(pts) @ T_world[:3, :3].T + T_world[:3, 3]
        out.append(P / scale)
    return np.array(out)


def _summary(joints, feas, placement, command):
    rows = [("robot", feas.robot), ("input", feas.source), ("samples", str(len(joints.time))),
            ("duration", f"{joints.time[-1] - joints.time[0]:.2f} s"),
            ("units", feas.units),
            ("base (x, y, z, roll, pitch, yaw deg)",
             ", ".join(f"{v:.4g}" for v in pose_list(feas.base))),
            ("TCP in the tool frame", ", ".join(f"{v:.4g}" for v in pose_list(feas.tcp))),
            ("TCP orientation from", feas.tool_orientation),
            ("free tool axis", f"yes (the TCP's {feas.tool_axis})" if feas.free_tool_axis
             else "no"),
            ("retimed", f"{feas.time_scale:.3g} times slower" if feas.time_scale > 1 else "no"),
            ("feasible", "yes" if feas.feasible else "NO")]
    if placement is not None:
        rows.append(("base found by --place-base", f"{placement.screened} of "
                     f"{placement.candidates} candidates within reach, {placement.refined} "
                     f"solved in full, worst margin {placement.margin:.3g}"))
    parts = ['<section id="summary"><h2>1. Summary</h2>']
    if command:
        parts.append(f"<pre>{html.escape(command)}</pre>")
    parts.append(_table(["", ""], [list(r) for r in rows], "robot-summary"))
    parts.append(_table(["check", "result"], [[k, v] for k, v in feas.checks.items()],
                        "robot-checks"))
    if feas.violations:
        parts.append(_table(
            ["check", "from (s)", "to (s)", "worst at (s)", "reason"],
            [[v.check, v.start, v.end, v.peak_time, v.detail] for v in feas.violations],
            "robot-violations"))
    else:
        parts.append('<p class="note">No violation: the robot can run this path.</p>')
    parts.append("</section>")
    return "".join(parts)


def _robot_3d(solver, joints, feas, path_xyz):
    import plotly.graph_objects as go

    fig = go.Figure()
    idx = _every(len(joints.time))
    bad = np.zeros(len(joints.time), dtype=bool)
    for v in feas.violations:
        bad |= (joints.time >= v.start) & (joints.time <= v.end)
    fig.add_trace(go.Scatter3d(x=path_xyz[idx, 0], y=path_xyz[idx, 1], z=path_xyz[idx, 2],
                               mode="lines", name="TCP path", line=dict(color="#1f77b4",
                                                                        width=4)))
    if bad.any():
        b = np.flatnonzero(bad)
        fig.add_trace(go.Scatter3d(x=path_xyz[b, 0], y=path_xyz[b, 1], z=path_xyz[b, 2],
                                   mode="markers", name="violations",
                                   marker=dict(color="#d62728", size=3)))
    N = len(joints.time)
    ks = sorted({int(round(f * (N - 1))) for f in POSE_FRACTIONS})
    poses = robot_poses(solver, joints.positions[ks], feas.base, feas.units)
    colors = ["#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"]
    for c, (k, P) in enumerate(zip(ks, poses)):
        fig.add_trace(go.Scatter3d(x=P[:, 0], y=P[:, 1], z=P[:, 2], mode="lines+markers",
                                   name=f"robot at {joints.time[k]:.2f} s",
                                   line=dict(color=colors[c % len(colors)], width=7),
                                   marker=dict(size=4)))
    fig.update_layout(title=f"{feas.robot}: the TCP path and the arm at {len(ks)} poses "
                            f"({feas.units})",
                      scene=dict(aspectmode="data", xaxis_title="x", yaxis_title="y",
                                 zaxis_title="z"))
    return fig, "robot-3d", 620


def _joints(joints, robot):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    n = len(joints.names)
    fig = make_subplots(rows=n, cols=1, shared_xaxes=True, subplot_titles=joints.names,
                        vertical_spacing=0.25 / max(n, 1))
    idx = _every(len(joints.time), 4000)
    t = joints.time[idx]
    deg = np.rad2deg(joints.positions[idx])
    for j in range(n):
        fig.add_trace(go.Scatter(x=t, y=deg[:, j], mode="lines", name=joints.names[j],
                                 line=dict(color="#1f77b4"), showlegend=False),
                      row=j + 1, col=1)
        for lim in (robot.lower[j], robot.upper[j]):
            if np.isfinite(lim):
                fig.add_trace(go.Scatter(x=[t[0], t[-1]], y=[np.rad2deg(lim)] * 2,
                                         mode="lines", line=dict(color="#d62728", dash="dash"),
                                         showlegend=False, hoverinfo="skip"),
                              row=j + 1, col=1)
    fig.update_yaxes(title_text="deg")
    fig.update_xaxes(title_text="time (s)", row=n, col=1)
    fig.update_layout(title="Joint angles and their limits (dashed)")
    return fig, "robot-joints", 170 * n + 80


def _margins(joints, feas):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, subplot_titles=(
        "singularity margin: smallest singular value (linear rows / reach)",
        "distance to the nearest joint limit (fraction of its range)"))
    idx = _every(len(joints.time), 4000)
    t = joints.time[idx]
    fig.add_trace(go.Scatter(x=t, y=feas.sigma_min[idx], mode="lines", name="sigma_min"),
                  row=1, col=1)
    fig.add_trace(go.Scatter(x=[t[0], t[-1]], y=[feas.min_singular_value] * 2, mode="lines",
                             name="threshold", line=dict(color="#d62728", dash="dash")),
                  row=1, col=1)
    lim = np.where(np.isfinite(feas.limit_margin), feas.limit_margin, np.nan)
    fig.add_trace(go.Scatter(x=t, y=lim[idx], mode="lines", name="limit margin"), row=2, col=1)
    fig.update_xaxes(title_text="time (s)", row=2, col=1)
    return fig, "robot-margins", 560


def render_robot_report(solver, joints, feas, path_xyz, *, placement=None, command=None):
    """The report as one HTML string (see the module docstring).

    Parameters
    ----------
    solver : PoseSolver
        The robot and TCP the path was solved with.
    joints : JointTrajectory
    feas : Feasibility
    path_xyz : ndarray (N, 3)
        The TCP path in the trajectory's frame and units (the retimed one if retimed).
    placement : Placement, optional
    command : str, optional
        The command line, shown at the top.
    """
    figures = [("robot", "2. Robot",
                _robot_3d(solver, joints, feas, np.asarray(path_xyz, dtype=float))),
               ("joints", "3. Joints", _joints(joints, solver.robot)),
               ("margins", "4. Margins", _margins(joints, feas))]
    body = [_summary(joints, feas, placement, command)]
    for k, (anchor, title, (fig, fig_id, height)) in enumerate(figures):
        body.append(f'<section id="{anchor}"><h2>{title}</h2>'
                    f"{_figure_div(fig, fig_id, height, k == 0)}</section>")
    nav = " ".join(f'<a href="#{a}">{t}</a>' for a, t in (
        ("summary", "Summary"), ("robot", "Robot"), ("joints", "Joints"),
        ("margins", "Margins")))
    return PAGE.substitute(version=html.escape(__version__), nav=nav, body="".join(body))


def write_robot_report(path, solver, joints, feas, path_xyz, **kw) -> Path:
    """Write :func:`render_robot_report` to ``path`` atomically."""
    text = render_robot_report(solver, joints, feas, path_xyz, **kw).encode("utf-8")
    return atomic_write(Path(path), lambda fh: fh.write(text))
