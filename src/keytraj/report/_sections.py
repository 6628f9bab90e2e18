"""The content of each section of the report, as plain values for the template.

Each function reads a :class:`~keytraj.report.RunRecord` (and the fitted learner in
it) and returns a dict that ``templates/report.html`` lays out.  Text is given as
it should read; the template escapes it once.  A table is :class:`Table`, a cell
with a number :class:`Num`, a file :class:`Name` (its short name, the path in its
``title``); a figure is a :class:`~._figures.Figure` or, when the learner lacks an
attribute it needs, a :class:`Skip`.
"""
from __future__ import annotations

import datetime as _dt
import json
from typing import NamedTuple

import numpy as np

from .._runtime.timings import format_timings
from . import _figures
from ..io import short_names
from ._common import demo_labels, position_columns


class Num(NamedTuple):
    """A table cell holding a number: the text shown and the full value (``repr``)."""

    text: str
    value: str


class Name(NamedTuple):
    """A table cell naming a file: its short name shown, its ``path`` as the ``title``."""

    text: str
    path: str


class Table(NamedTuple):
    """A table: header texts, rows of cells (str or :class:`Num`), the ``id``."""

    headers: list
    rows: list
    id: str | None = None
    cls: str = ""


class Skip(NamedTuple):
    """A panel left out because the fitted model has no ``missing`` attributes."""

    what: str
    missing: list


def fmt(v, digits: int = 4) -> str:
    """``v`` with ``digits`` significant digits ('-' for None, 'inf'/'nan' spelled out)."""
    if v is None:
        return "-"
    if isinstance(v, (float, np.floating)):
        if not np.isfinite(v):
            return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
        return f"{float(v):.{digits}g}"
    return str(v)


def num(v, digits: int = 4):
    """The cell of ``v``: a :class:`Num` with its full value, 'yes'/'no', or its text."""
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return Num(fmt(v, digits), repr(f))


def _missing(obj, *names):
    return [n for n in names if not hasattr(obj, n)]


def file_names(rec) -> dict:
    """The short name (:func:`keytraj.io.short_names`) of every input file of ``rec``."""
    sources = [str(d.source) for d in rec.demos]
    return dict(zip(sources, short_names(sources)))


def static_image(draw, *args, **kwargs) -> bytes | None:
    """The PNG of the matplotlib figure ``draw(*args, **kwargs)``; None if it cannot be drawn."""
    from .plotting import png_bytes

    try:
        return png_bytes(draw(*args, **kwargs))
    except (ValueError, AttributeError, IndexError):
        return None


def result_of(rec):
    """(time, trajectory) written: the record's, else its estimator's (or the model's)."""
    est = rec.estimator if rec.estimator is not None else rec.model
    t = rec.result_time if rec.result_time is not None else est.time_
    X = rec.result_trajectory if rec.result_trajectory is not None else est.trajectory_
    return np.asarray(t, dtype=float), np.asarray(X, dtype=float)


# ----------------------------------------------------------------------------- sections
def summary(rec) -> dict:
    """Section 1: the command, the input files, the warnings and the result."""
    from .._version import __version__

    model = rec.model
    t, X = result_of(rec)
    kept = set(range(len(rec.demos)) if rec.kept is None else rec.kept)
    names = file_names(rec)
    rows = []
    for i, d in enumerate(rec.demos):
        time = np.asarray(d.time, dtype=float)
        n = time.size
        dur = float(time[-1] - time[0]) if n > 1 else 0.0
        rate = (n - 1) / dur if dur > 0 else float("nan")
        rows.append([Name(names[str(d.source)], str(d.source)), num(n), num(rate), num(dur),
                     str(getattr(d, "units", None) or "not stated"), ", ".join(d.columns),
                     "learned from" if i in kept else "dropped by screening"])
    inputs = Table(["file", "samples", "rate (Hz)", "duration (s)", "units", "columns",
                    "used"], rows, "inputs")
    dur = float(t[-1] - t[0]) if t.size > 1 else 0.0
    unit = getattr(rec.demos[0], "units", None) if rec.demos else None
    retimed = "yes (see Robot limits)" if (rec.limits or {}).get("retimed") else "no"
    result = Table(["method", "samples", "duration (s)", "rate (Hz)", "columns", "units",
                    "retimed"],
                   [[rec.method, num(t.size), num(dur),
                     num((t.size - 1) / dur if dur > 0 else float("nan")),
                     ", ".join(model.columns_), str(unit or "not stated"), retimed]],
                   "result")
    return {"command": rec.command, "version": __version__,
            "written": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "inputs": inputs, "warnings": list(rec.warnings), "result": result}


def trajectory(figs, rec) -> dict:
    """Section 2: the path view and every dimension against time."""
    from . import plotting

    model = rec.model
    need = _missing(model, "demonstrations_", "trajectory_", "columns_")
    if need:
        view = Skip("3-D view", need)
    elif len(position_columns(model)[0]) < 2:
        view = None
    else:
        labels = demo_labels(model, file_names(rec))
        view = figs.make(_figures.trajectory_3d(model, result_of(rec), labels),
                         "fig-trajectory-3d", height=640,
                         image=static_image(plotting.generalized_figure, model))
    need = _missing(model, "demonstrations_", "dtw_paths_", "reference_length_", "dt_",
                    "time_", "trajectory_", "columns_")
    if need:
        dims = Skip("Per-dimension plots", need)
    else:
        dims = figs.make(_figures.dimensions(model), "fig-dimensions",
                         height=max(420, 190 * len(model.columns_)),
                         image=static_image(plotting.dimensions_figure, model))
    return {"view": view, "dimensions": dims, "caption": _figures.DIMENSIONS_CAPTION,
            "rests": rests(rec)}


def rests(rec) -> dict | None:
    """Section 2's stops: one row per shared rest of the learner (:mod:`keytraj.rests`).

    ``None`` when the model has no ``rests_`` (a model file saved before rests were
    kept); ``{"table": None, "searched": bool}`` when it found none (``searched``:
    its ``rest_speed`` was above 0); else ``{"table": Table}`` with the start, the
    duration, the end (s, the learned time axis), the pose held in every column, how
    many of the demonstrations rest there and the columns held still.
    """
    model = rec.model
    found = getattr(model, "rests_", None)
    if found is None:
        return None
    params = getattr(model, "params_", None) or {}
    if not found:
        return {"table": None, "searched": bool(params.get("rest_speed") or 0.0)}
    cols = list(model.columns_)
    M = len(getattr(model, "lengths_", ())) or None
    rows = []
    for k, r in enumerate(found):
        held = [c for c, h in zip(cols, np.asarray(r.held, dtype=bool)) if h]
        share = (f"{r.n_demonstrations} of {M}" if M else str(r.n_demonstrations))
        rows.append([num(k + 1), num(r.time), num(r.duration), num(r.end)]
                    + [num(v) for v in r.position] + [share, ", ".join(held)])
    return {"table": Table(["stop", "start (s)", "duration (s)", "end (s)", *cols,
                            "demonstrations", "held still"], rows, "rests-table")}


def screening(figs, rec) -> dict | None:
    """Section 3: the screening table, its rule, what it flagged, what was dropped, the boxes.

    What the screening flagged and what was left out of learning (``rec.kept``,
    the inputs table's "used" column) are separate: without ``--drop-outliers``
    a flagged demonstration is still learned from.
    """
    from . import plotting

    res = rec.screening
    if res is None:
        return None
    names = file_names(rec)
    units = [Name(names[str(u)], str(u)) if str(u) in names else str(u) for u in res.units]
    reasons = getattr(res, "reasons", None) or {}
    if isinstance(reasons, (list, tuple)) and len(reasons) == len(res.units):
        reasons = dict(zip(res.units, reasons))
    crit = list(res.rule.get("criteria", ()))
    rows = []
    for u, label in zip(res.units, units):
        st = res.statistics[u]["position"]
        row = [label, num(res.statistics[u]["n_demos"])]
        for q in ("speed", "acceleration", "jerk"):
            row.append(num(st[q]["median"]) if q in st else "-")
        row.append(num(st["roughness"]) if "roughness" in st else "-")
        for c in crit:
            row.append(num(res.scores[u][c]["z"], 3))
        flagged = u in res.flagged
        why = reasons.get(u) if isinstance(reasons, dict) else None
        if isinstance(why, (list, tuple)):
            why = "; ".join(str(w) for w in why)
        if flagged and not why:
            why = ", ".join(c for c in crit if res.scores[u][c].get("flag")) or "flagged"
        row.append("flagged" if flagged else "")
        row.append(str(why or ""))
        rows.append(row)
    table = Table(["unit", "demos", "speed median", "acceleration median", "jerk median",
                   "roughness"] + [f"z {c}" for c in crit] + ["flag", "reasons"], rows,
                  "screening-table")
    kept = set(range(len(rec.demos)) if rec.kept is None else rec.kept)
    dropped = [names[str(d.source)] for i, d in enumerate(rec.demos) if i not in kept]
    labels = [u.text if isinstance(u, Name) else u for u in units]
    try:
        extra = {"X_gen": plotting.generalized_motion(rec.model)}
    except (ValueError, AttributeError):
        extra = None
    image = static_image(plotting.screening_figure, res, extra=extra)
    return {"table": table, "criteria": crit, "threshold": res.rule.get("threshold"),
            "min_ratio": res.rule.get("min_ratio"),
            "flagged": [names.get(str(s), str(s)) for s in res.outliers],
            "flagged_units": ([str(u) for u in res.flagged] if res.groups is not None
                              else None),
            "dropped": dropped, "n_inputs": len(rec.demos),
            "boxes": figs.make(_figures.screening_boxes(res, rec.model, labels),
                               "fig-screening", height=720, image=image)}


def learned(figs, rec) -> dict:
    """Section 4: key points, aligned clusters, the HMM, the DTW paths and the weights."""
    model = rec.model
    labels = demo_labels(model, file_names(rec)) if hasattr(model, "demonstrations_") else []
    out = {}
    need = _missing(model, "demonstrations_", "candidate_key_points_", "delta_",
                    "delta_key_points_", "columns_")
    if need:
        out["key_points"] = Skip("Key points", need)
    else:
        out["key_points"] = figs.make(_figures.key_points(model), "fig-key-points")
        out["delta"] = int(model.delta_) + 1
        out["n_candidates"] = ", ".join(str(len(c)) for c in model.candidate_key_points_)
    need = _missing(model, "aligned_key_times_", "key_points_", "weights_", "time_",
                    "trajectory_", "columns_")
    if need:
        out["clusters"] = Skip("Fig. 7", need)
    else:
        dims = position_columns(model)[0] or model.columns_
        out["clusters"] = figs.make(_figures.clusters(model), "fig-clusters",
                                    height=max(400, 210 * len(dims)))
    out.update(_hmm(figs, model, labels))
    need = _missing(model, "dtw_paths_")
    out["dtw"] = (Skip("DTW", need) if need else
                  figs.make(_figures.dtw_paths(model, labels), "fig-dtw", height=460))
    need = _missing(model, "weights_")
    out["weights"] = (Skip("Weights", need) if need else
                      figs.make(_figures.weights(model), "fig-weights", height=520))
    return out


def _hmm(figs, model, labels) -> dict:
    rows = []
    for label, attr in (("states N_s", "n_states_"), ("symbols Q", "n_symbols_")):
        if hasattr(model, attr):
            rows.append([label, num(getattr(model, attr))])
    hmm = getattr(model, "hmm_", None)
    if hmm is not None:
        for label, attr in (("Baum-Welch iterations", "n_iter_"), ("converged", "converged_")):
            if hasattr(hmm, attr):
                rows.append([label, num(getattr(hmm, attr))])
    if hasattr(model, "reference_"):
        rows.append(["reference X_y (most likely)", f"demonstration {int(model.reference_) + 1}"])
    out = {"hmm": Table(["", "value"], rows, "hmm-table") if rows else
           Skip("HMM", ["n_states_", "hmm_"])}
    if hasattr(model, "log_likelihoods_"):
        ll = np.asarray(model.log_likelihoods_, dtype=float)
        out["log_likelihoods"] = Table(["demonstration", "log-likelihood"],
                                       [[labels[m] if m < len(labels) else f"X{m + 1}",
                                         num(v, 8)] for m, v in enumerate(ll)],
                                       "loglik-table")
    hist = getattr(hmm, "log_likelihood_history_", None) if hmm is not None else None
    if hist is not None and len(hist):
        out["baum_welch"] = figs.make(_figures.baum_welch(hist), "fig-baum-welch", height=340)
    return out


def comparison(figs, rec) -> dict | None:
    """Section 5: eq. (8) against the baselines and the demonstrations (Figs. 14, 15)."""
    if rec.comparison is None:
        return None
    results = rec.comparison["results"]
    names = list(results[0].names)
    rows = [[n] + [num(r.cumulative[i], 6) for r in results] for i, n in enumerate(names)]
    return {"table": Table(["trajectory"] + [r.label for r in results], rows,
                           "comparison-table"),
            "heatmap": figs.make(_figures.comparison_heatmap(results[0]),
                                 "fig-comparison-heatmap", height=560),
            "bars": figs.make(_figures.comparison_bars(results), "fig-comparison-cumulative",
                              height=max(360, 220 * len(results)))}


def limits(figs, rec) -> dict:
    """Section 6: speed and acceleration against the robot limits, and the re-timing."""
    lim = rec.limits or {}
    model = rec.model
    est = rec.estimator if rec.estimator is not None else model
    pos, _ = position_columns(model)
    cols = pos or list(range(len(model.columns_)))
    unit = lim.get("unit") or "unit"
    curves = [("as learned", np.asarray(est.time_, dtype=float),
               np.asarray(est.trajectory_, dtype=float))]
    if lim.get("retimed"):
        t, X = result_of(rec)
        curves.append(("retimed", t, X))
    out = {"given": bool(lim) and not (lim.get("max_speed") is None
                                       and lim.get("max_acc") is None),
           "max_speed": lim.get("max_speed"), "max_acc": lim.get("max_acc"), "unit": unit,
           "violations": list(lim.get("violations") or []),
           "retimed": bool(lim.get("retimed"))}
    if out["retimed"]:
        t, _ = result_of(rec)
        out["durations"] = (f"{float(t[-1] - t[0]):.2f}",
                            f"{float(est.time_[-1] - est.time_[0]):.2f}")
    out["figure"] = figs.make(_figures.limits(curves, lim, cols, unit), "fig-limits",
                              height=520)
    return out


def timings(rec) -> dict:
    """Section 7: Table II (and the baselines' Table III), and every parameter."""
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
        rows = [[s.replace("_", " "), num(c, 3), num(w, 3)] for s, (c, w) in t.items()]
        rows.append(["total", num(sum(c for c, _ in t.values()), 3),
                     num(sum(w for _, w in t.values()), 3)])
        blocks.append({"name": name, "text": format_timings(t),
                       "table": Table(["step", "CPU s", "wall s"], rows,
                                      "timings-table" if i == 0 else f"timings-table-{i}")})
    params = model.get_params() if hasattr(model, "get_params") else {}
    prow = [[k, json.dumps(v, default=str)] for k, v in sorted(params.items())]
    orow = [[k, json.dumps(v, default=str)] for k, v in sorted(rec.options.items())]
    fitted = []
    for label, attr in (("rate of the result (Hz)", "rate_"),
                        ("learning rate (Hz)", "learning_rate_"),
                        ("effective spline smoothing p", "smoothing_p_"),
                        ("velocity delay (frames)", "delay_"),
                        ("epsilon_min", "epsilon_min_"), ("epsilon_max", "epsilon_max_")):
        if hasattr(model, attr):
            fitted.append([label, num(getattr(model, attr), 6)])
    return {"blocks": blocks, "params": Table(["parameter", "value"], prow, "params-table"),
            "fitted": Table(["", "value"], fitted, "fitted-table"),
            "options": Table(["option", "value"], orow, "options-table")}
