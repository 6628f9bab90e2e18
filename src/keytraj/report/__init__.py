"""One self-contained HTML report of a run: why the trajectory looks as it does.

:func:`write_report` turns a :class:`RunRecord` -- a fitted
:class:`~keytraj.learner.TrajectoryLearner` and what happened around it (the
inputs, the screening, the robot limits, an optional comparison, the warnings;
:meth:`RunRecord.from_run` makes it from a :class:`keytraj.run.Run`) -- into one
HTML file, in this order:

1. **Summary** - the command line, the keytraj version, the input files (rate,
   length, units, columns), every warning of the run, the result's length.
   Plain HTML: readable with JavaScript disabled.
2. **Trajectory** - an interactive 3-D view of the demonstrations and X_gen with
   the key points coloured by their cluster's weight w_j (eq. 7), and every
   dimension against time with the band of the demonstrations.
3. **Screening** - the table with flagged units and reasons, what was flagged and
   what was left out of learning (two things: without ``--drop-outliers`` the
   flagged demonstrations are learned from), and the box plots of speed,
   acceleration and jerk (Figs. 5 and 10).
4. **How it was learned** - key points (Figs. 2 and 6), aligned clusters (Fig. 7),
   the HMM (N_s, Q, Baum-Welch iterations, log-likelihoods), the DTW alignment
   (Fig. 12) and the weights (eqs. 6-7).
5. **Comparison** - eq. (8) against the baselines and the demonstrations
   (Figs. 14 and 15), when a comparison was run.
6. **Robot limits** - speed and acceleration against the limits, and the re-timing.
7. **Timings** (Table II) and all parameters.

Every plot against time is on X_gen's time axis: the demonstrations are warped onto
it by their DTW paths and the learner's map from reference frames to time
(:func:`aligned_band`), the map by which the spline times the key-point clusters.
Files are named by their short names: the file name, with as many parent folders as
make it unique.

The page is the Jinja2 template ``templates/report.html`` (package data), filled
with the values of :mod:`._sections`; every value is escaped once, by the
template.  The plots are plotly figures (:mod:`._figures`); plotly.js is inlined
once, so the file opens without a network connection.  Arrays are stored as
float32 (plotly's base64 typed arrays) and the demonstrations are thinned for
display to :data:`MAX_DISPLAY_POINTS` samples each, which keeps a report at the
paper's size (12 demonstrations of 5500 samples) under 8 MB.  Each panel reads the
learner's attributes and is left out, with a note, when one is missing.  Without
JavaScript the plots are hidden and in their place stand static PNGs (data URIs,
drawn by :mod:`keytraj.report.plotting`) of the 3-D view, the per-dimension band and
the box plots, and a one-line note for every other plot.

Numbers in the tables carry their full value in a ``data-value`` attribute, so
that a program (the browser tests) can compare them with ``--json`` output.

The paper's figures as PNG files (matplotlib) are :mod:`keytraj.report.plotting`.
"""
from ._common import MAX_DISPLAY_POINTS, aligned_band
from ._record import RunRecord, record_warnings
from ._render import render_report, write_report

__all__ = ["RunRecord", "write_report", "render_report", "record_warnings",
           "aligned_band", "MAX_DISPLAY_POINTS"]
