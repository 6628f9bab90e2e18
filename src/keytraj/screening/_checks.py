"""Consistency checks: what a person sees in the box plots and in the paths.

Beyond the paper's rule, each demonstration is checked for intermittent jerks,
tracking glitches (:func:`keytraj.preprocessing.spike_mask`), marker swaps, a
different or incomplete path (DTW on positions, :func:`shape_distances`; path
length, start and end), long pauses and a wrong scale or offset (:data:`CHECKS`).
Each check is a positive, dimensionless value per demonstration, compared across
the demonstrations by :func:`~keytraj.screening.upper_outliers` with a minimum
ratio per check (:data:`CHECK_LIMITS`), and every flagged demonstration gets a
reason in words.  :func:`shared_path_check` is the cheap path check that
``keytraj learn`` runs before fitting (:func:`warn_if_paths_differ`).
"""
from __future__ import annotations

import warnings
from pathlib import PurePath

import numpy as np

from .._validation import KeytrajWarning, check_int
from ._motion import _as_raw, _common_unit, _split_columns, derivative_magnitudes
from ._result import format_significant
from ._rules import tempo_corrected, upper_outliers

#: The checks of :func:`consistency_checks`, with what each measures.  All are
#: dimensionless and unchanged when a demonstration is played faster or slower
#: (for the motion checks: exactly so for a uniformly re-timed motion).
CHECKS = {
    "jerk_tail": "p99 / median of |jerk|, position (intermittent jerks); must also be "
                 "JERK_TAIL_AT_SPEED x what demonstrations at the same speed show",
    "orientation_jerk_tail": "the same for the orientation block",
    "spikes": "frames more than 5 p95 frame steps off the running-median path (glitches)",
    "jumps": "largest frame-to-frame step / p95 step (marker swaps)",
    "shape": "DTW distance to the nearest half of the others / median path length",
    "length": "path length vs the median, either way",
    "start": "start point's distance to the nearest half of the others' / median path length",
    "end": "end point's distance to the nearest half of the others' / median path length",
    "pause": "longest still period / duration",
}

#: Per check: (min_ratio, floor).  A value is flagged when it is more than
#: ``min_ratio`` times the reference (lower-median) unit, has a one-sided robust
#: z-score above the threshold, and exceeds the absolute ``floor`` (None: no floor).
CHECK_LIMITS = {
    "jerk_tail": (2.5, None),
    "orientation_jerk_tail": (2.5, None),
    "jumps": (3.0, None),
    "shape": (3.0, 0.005),
    "length": (1.25, None),
    "start": (3.0, 0.05),
    "end": (3.0, 0.05),
    "pause": (3.0, 0.05),
}

#: How the reason of a tracking glitch starts: repairable, so not an outlier.
_GLITCH = "tracking glitch:"

_SHAPE_POINTS = 100          # samples per demonstration for the DTW shape distance
_STILL_FRACTION = 0.1        # "still": speed below this fraction of the p95 speed


def shape_distances(positions, *, n_points: int = _SHAPE_POINTS, scale=None) -> np.ndarray:
    """Pairwise DTW distances between paths, per matched sample and per path length.

    Each path is sampled at ``n_points`` instants evenly spaced over its
    duration and divided by ``scale`` (default: the median path length), then
    :func:`keytraj.dtw.dtw` (unconstrained band, city-block cost, eq. 4) is run
    for every pair; the distance is ``cost / (len(path) * d)``: the mean
    per-coordinate distance between matched samples, as a fraction of the path
    length.  DTW absorbs tempo, so a 2x faster demonstration of the same path
    stays close; positions are not centred, so an offset counts.

    Parameters
    ----------
    positions : list of ndarray (N_m, d)
        No NaN, N_m >= 2.
    n_points : int, default 100
    scale : float, optional

    Returns
    -------
    ndarray (M, M)
        Symmetric, zero diagonal.
    """
    from ..dtw import dtw

    n_points = check_int(n_points, "n_points", min_value=2)
    if scale is None:
        scale = float(np.median([_path_length(p) for p in positions]))
    scale = max(float(scale), np.finfo(float).tiny)
    sampled = [np.ascontiguousarray(p[np.linspace(0, len(p) - 1, n_points).round()
                                      .astype(int)] / scale) for p in positions]
    m = len(sampled)
    out = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1, m):
            cost, path = dtw(sampled[i], sampled[j], band=None)
            out[i, j] = out[j, i] = cost / (len(path) * sampled[i].shape[1])
    return out


def _path_length(p):
    return float(np.sum(np.sqrt(np.sum(np.diff(p, axis=0) ** 2, axis=1))))


def _nearest_half(dist: np.ndarray) -> np.ndarray:
    """Each row's ``floor((M - 1) / 2)``-th smallest off-diagonal distance."""
    m = dist.shape[0]
    k = max((m - 1) // 2, 1)
    off = dist + np.diag(np.full(m, np.inf))
    return np.sort(off, axis=1)[:, k - 1]


def _pairwise(points: np.ndarray) -> np.ndarray:
    diff = points[:, None, :] - points[None, :, :]
    return np.sqrt(np.sum(diff * diff, axis=2))


def _longest_run(mask: np.ndarray) -> int:
    if not mask.any():
        return 0
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())


def _fmt_length(value, units):
    """A length in words, with three significant digits: ``"37.2 mm"``.

    In metres, lengths below 1 m are given in mm; without units, in "position units".
    """
    if units == "m":
        if abs(value) < 1:
            return f"{format_significant(value * 1000)} mm"
        return f"{format_significant(value)} m"
    if units == "mm":
        return f"{format_significant(value)} mm"
    return f"{format_significant(value)} (position units)"


def path_measures(positions) -> dict:
    """Completeness and shape measures of a set of paths (positions only).

    Parameters
    ----------
    positions : list of ndarray (N_m, d)

    Returns
    -------
    dict of ndarray (M,)
        ``"path_length"``; ``"start"``, ``"end"``: distance of the first and last
        sample to the nearest half of the others' first and last samples (the
        ``floor((M-1)/2)``-th nearest, so that a consistent half is not judged
        by the rest); ``"shape"``: :func:`shape_distances` to the nearest half of
        the others; and ``"scale"``, the median path length.
    """
    lengths = np.array([_path_length(p) for p in positions])
    scale = max(float(np.median(lengths)), np.finfo(float).tiny)
    starts = np.array([p[0] for p in positions])
    ends = np.array([p[-1] for p in positions])
    return {
        "path_length": lengths,
        "start": _nearest_half(_pairwise(starts)),
        "end": _nearest_half(_pairwise(ends)),
        "shape": _nearest_half(shape_distances(positions, scale=scale)),
        "scale": scale,
    }


def _tail(samples):
    med = float(np.median(samples))
    return float(np.percentile(samples, 99)) / max(med, np.finfo(float).tiny)


def _check_values(name, per_demo, measures):
    """The positive values the rule is applied to, for one check."""
    tiny = 1e-12
    if name in ("start", "end"):
        return np.maximum(measures[name] / measures["scale"], tiny)
    if name == "shape":
        return np.maximum(measures[name], tiny)
    if name == "length":
        rel = measures["path_length"] / measures["scale"]
        return np.exp(np.abs(np.log(np.maximum(rel, tiny))))
    return np.maximum(np.array([d[name] for d in per_demo]), tiny)


#: A jerk tail must also be this many times what the demonstrations at the same
#: speed show (:func:`tempo_corrected`), so that a faster subject is not flagged.
JERK_TAIL_AT_SPEED = 2.5


def _jerk_tail_rule(raw, corrected, threshold):
    """flags, z, ratio, at_speed of the jerk-tail check (see :data:`CHECKS`)."""
    min_ratio, floor = CHECK_LIMITS["jerk_tail"]
    flags, z, ratio = upper_outliers(raw, min_ratio=min_ratio, threshold=threshold,
                                     floor=floor)
    lc = np.sort(np.log(corrected))
    at_speed = corrected / np.exp(lc[(lc.size + 1) // 2 - 1])
    return flags & (at_speed > JERK_TAIL_AT_SPEED), z, ratio, at_speed


def _jerk_reason(label, tail, ratio, at_speed, what):
    return (f"{label} p99 {tail:.1f}x its median: {ratio:.1f}x the median {what}'s, "
            f"{at_speed:.1f}x what {what}s at its speed show (intermittent jerks)")


def _reason(name, value, ratio, demo, measures, units, what):
    scale = measures["scale"]
    if name == "jumps":
        return (f"position jumps {_fmt_length(demo['max_jump'], units)} in one frame, "
                f"{ratio:.1f}x the median {what}'s largest step (marker swap?)")
    if name == "shape":
        pct = (f"{100 * value:.2g}" if value < 0.1 else f"{100 * value:.0f}")
        return (f"DTW distance {ratio:.1f}x the median (does not follow the others' path: "
                f"{pct} % of the path length)")
    if name == "length":
        rel = demo["path_length"] / scale
        return f"path length {rel:.2f}x the median"
    if name == "start":
        return f"path starts {_fmt_length(value * scale, units)} away from where the others start"
    if name == "end":
        return f"path ends {_fmt_length(value * scale, units)} away from where the others end"
    if name == "pause":
        return (f"still for {demo['pause_s']:.1f} s ({100 * value:.0f} % of the "
                f"demonstration), {ratio:.1f}x the median")
    return f"{name} {ratio:.1f}x the median"


def _demo_measures(smoothed, raw_uniform, dt, pos, ang, smoothing_window, glitches=None):
    """Per-demonstration motion, spike, jump and pause measures.

    A demonstration with spikes has its motion and jump measures taken after
    interpolating over them (and smoothing again), so that a glitch counts as a
    glitch only.  ``glitches`` (one per demonstration, see :func:`consistency_checks`)
    gives spikes found elsewhere and the frames to interpolate over; without it the
    spikes are found on ``raw_uniform``.
    """
    from ..preprocessing import SPIKE_HALF_WINDOW, _interpolate_rows, gaussian_smooth, spike_mask

    out = []
    half = max(1, int(round(SPIKE_HALF_WINDOW / dt)))
    for m, (x, u) in enumerate(zip(smoothed, raw_uniform)):
        up = u[:, pos]
        rows = np.arange(up.shape[0], dtype=float)
        if glitches is not None:
            frames, spike_max, spike_ratio, bad = glitches[m]
        else:
            if up.shape[0] >= 3:
                mask, resid, scale = spike_mask(up, half_window=half)
            else:
                mask, resid, scale = np.zeros(up.shape[0], bool), np.zeros(up.shape[0]), 1.0
            frames = int(mask.sum())
            spike_max = float(resid[mask].max()) if mask.any() else 0.0
            spike_ratio = float(resid.max() / scale) if resid.size else 0.0
            bad = mask if mask.any() and not mask.all() else None
        clean = up
        if bad is not None:
            x = gaussian_smooth(_interpolate_rows(rows, u, bad), smoothing_window)
            clean = _interpolate_rows(rows, up, bad)
        p = x[:, pos]
        m = derivative_magnitudes(p, dt)
        d = {"jerk_p99_ratio": _tail(m["jerk"]), "path_length": _path_length(p),
             "mean_speed": float(np.mean(m["speed"]))}
        d["jerk_tail"] = d["jerk_p99_ratio"]
        if ang.size:
            mo = derivative_magnitudes(x[:, ang], dt)
            d["ori_jerk_p99_ratio"] = d["orientation_jerk_tail"] = _tail(mo["jerk"])
        d["spike_frames"] = int(frames)
        d["spike_max"] = float(spike_max)
        d["spike_ratio"] = float(spike_ratio)
        # jumps on the path with its spikes taken out
        steps = np.sqrt(np.sum(np.diff(clean, axis=0) ** 2, axis=1))
        p95 = max(float(np.percentile(steps, 95)), np.finfo(float).tiny) if steps.size else 1.0
        d["max_jump"] = float(steps.max()) if steps.size else 0.0
        d["jumps"] = d["max_jump"] / p95
        speed = m["speed"]
        still = speed < _STILL_FRACTION * np.percentile(speed, 95)
        run = _longest_run(still)
        d["pause"] = run / max(len(speed), 1)
        d["pause_s"] = run * dt
        d["_smoothed"] = x
        out.append(d)
    return out


def consistency_checks(smoothed, raw_uniform, dt, columns, *, units=None,
                       threshold: float = 3.5, smoothing_window: int = 10, glitches=None):
    """Apply :func:`upper_outliers` to every check of :data:`CHECKS`, per demonstration.

    Parameters
    ----------
    smoothed : list of ndarray (N_m, D)
        The learner's preprocessed demonstrations (uniform, filled, smoothed).
    raw_uniform : list of ndarray (N_m, D)
        The same without smoothing (spikes are found there when ``glitches`` is
        not given).
    dt : float
        Their sampling period (s).
    columns : sequence of str
    units : str, optional
        "mm" or "m", for the reasons' lengths.
    threshold : float, default 3.5
    smoothing_window : int, default 10
        The window ``smoothed`` was made with (to smooth again after a repair).
    glitches : list, optional
        Per demonstration, the tracking glitches found at another rate (what
        :func:`~keytraj.screening.screen` does: at the recordings' own rate), as
        ``(frames, max_offset, ratio, bad)``: the number of spike frames, the
        largest offset from the median path, the largest offset over the p95
        step, and the frames of ``raw_uniform`` to interpolate over (None: none).
        By default the spikes are found on ``raw_uniform``, at its rate.

    Returns
    -------
    measures : list of dict
        Per demonstration, every measure (see :func:`_demo_measures`).
    scores : dict
        ``check -> {"values", "z", "ratio", "flags"}`` (lists, one per demo).
    reasons : list of list of str
        Per demonstration, the reasons it is flagged (empty: not flagged).
    spikes : list of int
        Per demonstration, the number of spike frames found.
    """
    pos, ang = _split_columns(columns)
    measures = _demo_measures(smoothed, raw_uniform, dt, pos, ang, smoothing_window,
                              glitches)
    paths = path_measures([d.pop("_smoothed")[:, pos] for d in measures])
    reasons = [[] for _ in smoothed]
    scores = {}
    speeds = np.maximum([d["mean_speed"] for d in measures], 1e-12)
    for name, (min_ratio, floor) in CHECK_LIMITS.items():
        if name == "orientation_jerk_tail" and not ang.size:
            continue
        vals = _check_values(name, measures, paths)
        if name in ("jerk_tail", "orientation_jerk_tail"):
            corrected = tempo_corrected(vals, speeds)
            flags, z, ratio, at_speed = _jerk_tail_rule(vals, corrected, threshold)
            scores[name] = {"values": vals.tolist(), "z": z.tolist(),
                            "ratio": ratio.tolist(), "at_speed": at_speed.tolist(),
                            "corrected": corrected.tolist(), "flags": flags.tolist()}
            label = "jerk" if name == "jerk_tail" else "orientation jerk"
            for i in np.flatnonzero(flags):
                reasons[i].append(_jerk_reason(label, vals[i], ratio[i], at_speed[i],
                                               "demonstration"))
            continue
        flags, z, ratio = upper_outliers(vals, min_ratio=min_ratio, threshold=threshold,
                                         floor=floor)
        scores[name] = {"values": vals.tolist(), "z": z.tolist(), "ratio": ratio.tolist(),
                        "flags": flags.tolist()}
        for i in np.flatnonzero(flags):
            reasons[i].append(_reason(name, vals[i], ratio[i], measures[i], paths, units,
                                      "demonstration"))
    for i, d in enumerate(measures):
        if d["spike_frames"]:
            reasons[i].insert(0, f"{_GLITCH} {d['spike_frames']} frames up to "
                                 f"{_fmt_length(d['spike_max'], units)} off the path "
                                 "(repairable: learn --repair-spikes)")
    for i, d in enumerate(measures):
        d.update({k: float(paths[k][i]) for k in ("start", "end", "shape")})
    return measures, scores, reasons, [d["spike_frames"] for d in measures]


def shared_path_check(demonstrations, *, n_points: int = _SHAPE_POINTS) -> list[tuple[str, str]]:
    """Which demonstrations do not follow the others' path (cheap; used before learning).

    Positions only (``x, y, z`` or the non-angle columns), every demonstration
    sampled at ``n_points`` instants (rows with NaN dropped), then the
    ``shape``, ``start`` and ``end`` checks of :data:`CHECKS` with the rule of
    :func:`upper_outliers`.  No resampling or smoothing: a few milliseconds for
    a dozen demonstrations.

    Parameters
    ----------
    demonstrations : list of Demonstration or (N_m, D) arrays
    n_points : int, default 100

    Returns
    -------
    list of (str, str)
        ``(source or "demo <m>", reason)`` of every inconsistent demonstration.
    """
    raw = _as_raw(demonstrations, None, None, None)
    pos, _ = _split_columns(raw[0].columns)
    paths, labels = [], []
    for m, r in enumerate(raw):
        x = np.asarray(r.data, dtype=float)[:, pos]
        x = x[np.all(np.isfinite(x), axis=1)]
        if x.shape[0] < 2:
            return []
        idx = np.linspace(0, x.shape[0] - 1, min(x.shape[0], 4 * n_points)).round().astype(int)
        paths.append(x[idx])
        labels.append(str(r.source) if r.source is not None else f"demo {m + 1}")
    if len(paths) < 3:
        return []
    units = _common_unit(demonstrations)
    meas = path_measures(paths)
    out = {}
    for name in ("shape", "start", "end"):
        min_ratio, floor = CHECK_LIMITS[name]
        vals = _check_values(name, None, meas)
        flags, _, ratio = upper_outliers(vals, min_ratio=min_ratio, floor=floor)
        for i in np.flatnonzero(flags):
            out.setdefault(i, []).append(_reason(name, vals[i], ratio[i], {}, meas, units,
                                                 "demonstration"))
    return [(labels[i], "; ".join(out[i])) for i in sorted(out)]


def warn_if_paths_differ(demonstrations) -> list[str]:
    """Warn in one line when the demonstrations do not share one path.

    Calls :func:`shared_path_check`; learning from demonstrations of different
    paths averages them into a path none of them follows.

    Returns
    -------
    list of str
        The inconsistent demonstrations' labels (empty: no warning).
    """
    bad = shared_path_check(demonstrations)
    if bad:
        names = ", ".join(PurePath(s).name for s, _ in bad)
        warnings.warn(f"the demonstrations do not share one path: {len(bad)} of "
                      f"{len(demonstrations)} "
                      f"({names}) start, end or run elsewhere than the others; their average "
                      "follows none of them (keytraj screen gives the reasons; learn "
                      "--drop-outliers drops them)", KeytrajWarning, stacklevel=2)
    return [s for s, _ in bad]
