"""The screening of Section V-A: :func:`screen`, step by step, and :func:`group_labels`."""
from __future__ import annotations

import re
import warnings
from pathlib import PurePath

import numpy as np

from .._validation import KeytrajWarning, check_float, check_int
from ._checks import _GLITCH, CHECK_LIMITS, _jerk_reason, _jerk_tail_rule, consistency_checks
from ._motion import (
    QUANTITIES,
    _as_raw,
    _common_unit,
    _preprocess,
    _samples,
    _split_columns,
    _summary,
)
from ._result import ScreeningResult
from ._rules import robust_outliers, tempo_corrected

#: What the outlier rule can be applied to: the medians of the quantities, and
#: ``roughness = median|jerk| / median|acceleration|`` (1/s), see :func:`screen`.
CRITERIA = QUANTITIES + ("roughness",)

#: Per demonstration, a value flagged by the paper's rule must also be this many
#: times the median of the values at the same speed (see :func:`screen`).
PAPER_AT_SPEED = 2.0


def screen(demonstrations, *, groups=None, times=None, columns=None, rate=None,
           learning_rate: float | None = 100.0,
           smoothing_window: int = 10, criteria=("jerk", "roughness"),
           threshold: float = 3.5, min_ratio: float | None = None,
           checks: bool = True) -> ScreeningResult:
    """Screen the demonstrations (or demonstrators) for inconsistency (Section V-A).

    The demonstrations are resampled at the learner's ``learning_rate`` (100 Hz by
    default) and smoothed as the learner does, so the speeds, accelerations and
    jerks are those of the samples the learner learns from, in the demonstrations'
    units (``result.length_unit``, per s, s^2, s^3).  For every unit (a
    demonstration, or a group of them when ``groups`` is given) the samples of
    all its demonstrations are pooled, as the paper pools
    each subject's trajectories for Fig. 5, and summarised (median, quartiles,
    95th percentile, max).  A unit is flagged when, for at least one of the
    ``criteria``, its value is an upper outlier across units by
    :func:`robust_outliers`: modified z-score of the log > ``threshold`` (3.5,
    Iglewicz and Hoaglin's recommendation) **and** more than ``min_ratio``
    times the median unit.

    Criteria (position block unless prefixed ``"orientation."``):

    ``"speed"``, ``"acceleration"``, ``"jerk"``
        The unit's median magnitude.
    ``"roughness"``
        ``median|jerk| / median|acceleration|`` of the unit, in 1/s.  For a
        sinusoidal motion of frequency f it equals 2 pi f: it measures how
        high-frequency the acceleration is, independently of the amplitude of
        a subject's motion or tremor, and grows only linearly with tempo.

    The default flags on the median jerk *or* the roughness: traversing a path c
    times faster multiplies the motion's |a| by c^2 and |j| by c^3 while tremor
    does not scale, so neither quantity alone is tempo-robust
    (``docs/screening.md`` gives the rates measured on synthetic sets).

    Per demonstration (no ``groups``, at least 4 demonstrations, ``checks``) a
    flagged value must also be :data:`PAPER_AT_SPEED` times what the
    demonstrations *at the same speed* show: divided by what a log-log
    repeated-median fit on the mean speed predicts (:func:`tempo_corrected`).
    Per group the paper's rule is kept exactly as above.

    The consistency checks (``checks=True``, :data:`CHECKS`) look for what a
    person sees in the box plots and in the paths, per demonstration, each a
    positive, dimensionless value compared across the demonstrations by
    :func:`upper_outliers` with a minimum ratio per check (:data:`CHECK_LIMITS`):

    * intermittent jerks: p99/median of |jerk|, over what demonstrations at
      the same speed show (per group when ``groups`` are given);
    * a marker swap: the largest frame-to-frame step over the p95 step;
    * a different path (mirrored, reversed, elsewhere): the DTW distance to
      the nearest half of the others, per path length;
    * incompleteness or a wrong scale: path length vs the median (either way),
      and start and end points vs the nearest half of the others';
    * a long pause: the longest still period (speed < 10 % of its p95) as a
      fraction of the demonstration.

    Tracking glitches (a few frames off the path and back,
    :func:`keytraj.preprocessing.spike_mask`) get a reason too, but they are
    not outliers: they are repaired (:func:`repair_demonstrations`,
    ``learn --repair-spikes``).  Every outlier gets its reasons in words in
    ``result.reasons``.  With fewer than 3 units the paper's rule cannot flag
    any, and a :class:`~keytraj.KeytrajWarning` says so: with 2 groups of 3 or
    more demonstrations the per-demonstration checks still run (the warning says
    that too), with fewer than 3 demonstrations nothing can be flagged.

    Flagged is not dropped: ``result.outliers`` are what the screening found;
    a run drops them only when asked (``learn --drop-outliers``), and
    :meth:`ScreeningResult.outcome` states both.

    Parameters
    ----------
    demonstrations : list
        Demonstrations, as for :func:`motion_statistics`.
    groups : sequence of hashable, optional
        One label per demonstration (e.g. from :func:`group_labels`); flagged
        groups have all their demonstrations listed as outliers.
    times, columns, rate, learning_rate, smoothing_window
        See :func:`motion_statistics`: ``learning_rate`` is the learner's (default
        100 Hz), ``rate`` only the rate of plain arrays without ``times``.
    criteria : str or sequence of str, default ("jerk", "roughness")
        Names from :data:`CRITERIA`, optionally prefixed ``"orientation."``.
    threshold : float, default 3.5
    min_ratio : float, optional
        See :func:`robust_outliers`; default 1.5.
    checks : bool, default True
        Also run the consistency checks.

    Returns
    -------
    ScreeningResult
    """
    threshold, min_ratio, parsed = _check_rule(criteria, threshold, min_ratio)
    smoothing_window = check_int(smoothing_window, "smoothing_window", min_value=0)
    raw = _as_raw(demonstrations, times, columns, rate)
    from ..preprocessing import gaussian_smooth

    unsmoothed, used = _preprocess(raw, rate, learning_rate, 0)
    dt = 1.0 / used
    data = [gaussian_smooth(x, smoothing_window) for x in unsmoothed]  # the learner's order
    result = _new_result(_samples(raw, data, dt), groups, parsed, threshold, min_ratio)
    result.rate = used
    result.length_unit = _common_unit(demonstrations)
    if not result.rule["applied"]:
        warnings.warn(_too_few_units(result, checks), KeytrajWarning, stacklevel=2)
    _apply_paper_rule(result, parsed, _speeds_for_tempo(result, checks), threshold, min_ratio)
    reasons = _paper_reasons(result, parsed)
    if checks:
        result.demo_stats = _demo_stats(result)
        if len(result.sources) >= 3:
            _apply_checks(result, raw, rate, data, unsmoothed, dt, threshold, reasons,
                          result.length_unit, smoothing_window)
    _collect_outliers(result, reasons)
    return result


def _check_rule(criteria, threshold, min_ratio):
    """Validated ``threshold``, ``min_ratio`` and ``[(name, block, quantity), ...]``."""
    threshold = check_float(threshold, "threshold", min_value=0.0)
    if min_ratio is None:
        min_ratio = 1.5
    min_ratio = check_float(min_ratio, "min_ratio", min_value=1.0)
    criteria = (criteria,) if isinstance(criteria, str) else tuple(criteria)
    if not criteria:
        raise ValueError("criteria should name at least one of "
                         f"{CRITERIA}, got ().")
    parsed = []
    for c in criteria:
        block, _, q = str(c).rpartition(".")
        block = block or "position"
        if block not in ("position", "orientation") or q not in CRITERIA:
            raise ValueError(f"criteria should hold names from {CRITERIA}, optionally "
                             f"prefixed 'orientation.', got {c!r}.")
        parsed.append((str(c), block, q))
    return threshold, min_ratio, parsed


def _new_result(samples, groups, parsed, threshold, min_ratio):
    """The result's units, sources and pooled statistics, before any rule is applied.

    Per demonstration, sources that repeat get ``" [m]"`` (1-based) appended so
    that every unit has its own name.
    """
    sources = [s.label for s in samples]
    if groups is not None:
        groups = [str(g) for g in groups]
        if len(groups) != len(samples):
            raise ValueError(f"groups should have one label per demonstration "
                             f"({len(samples)}), got {len(groups)}.")
        units = list(dict.fromkeys(groups))
    else:
        if len(set(sources)) != len(sources):
            sources = [f"{s} [{m + 1}]" for m, s in enumerate(sources)]
            for s, lab in zip(samples, sources):
                s.label = lab
        units = list(sources)
    for _, block, _ in parsed:
        if block == "orientation" and samples[0].orientation is None:
            raise ValueError("criteria ask for the orientation block, but the "
                             f"demonstrations have no roll/pitch/yaw columns "
                             f"(columns: {samples[0].position_columns}).")
        if block == "position" and not samples[0].position:
            raise ValueError("criteria ask for the position block, but the demonstrations "
                             "have only angle columns.")
    result = ScreeningResult(samples=samples, sources=sources, groups=groups, units=units,
                             statistics={}, scores={u: {} for u in units}, flagged=[],
                             outliers=[], rule={"criteria": [c for c, _, _ in parsed],
                                                "statistic": "median per unit; roughness "
                                                "= median|jerk| / median|acceleration|",
                                                "threshold": threshold,
                                                "min_ratio": min_ratio,
                                                "applied": len(units) >= 3})
    for u in units:
        result.statistics[u] = _unit_statistics(result, u)
    return result


def _unit_statistics(result, unit):
    """``{"n_demos", block: {quantity: summary, "roughness": value}}`` of one unit."""
    entry = {"n_demos": len(result.members(unit))}
    for block in ("position", "orientation"):
        if getattr(result.samples[0], block):
            entry[block] = {q: _summary(result.pooled(unit, q, block)) for q in QUANTITIES}
            entry[block]["roughness"] = (entry[block]["jerk"]["median"]
                                         / max(entry[block]["acceleration"]["median"],
                                               np.finfo(float).tiny))
    return entry


def _too_few_units(result, checks):
    """The warning when the paper's rule has fewer than 3 units to compare."""
    n_units, n_demos = len(result.units), len(result.sources)
    if result.groups is None or not checks or n_demos < 3:
        return (f"screening needs at least 3 demonstrations or groups to flag outliers, "
                f"got {n_units}; nothing was flagged.")
    names = ", ".join(result.units)
    return (f"screening by group needs at least 3 groups to compare the demonstrators, "
            f"got {n_units} ({names}): no group is flagged for its motion; the "
            f"{n_demos} demonstrations are still checked one by one (path, glitches, "
            f"pauses).")


def _speeds_for_tempo(result, checks):
    """Mean speed of every demonstration when the paper's rule is corrected for tempo.

    Only per demonstration, with the checks on and at least 4 demonstrations;
    otherwise None.
    """
    if result.groups is not None or not checks or len(result.units) < 4:
        return None
    tiny = np.finfo(float).tiny
    return np.array([max(float(np.mean(smp.position["speed"])), tiny)
                     if smp.position else 1.0 for smp in result.samples])


def _apply_paper_rule(result, parsed, speeds, threshold, min_ratio):
    """Score every unit on every criterion; set ``result.scores`` and ``result.flagged``."""
    tiny = np.finfo(float).tiny
    units = result.units
    flagged = np.zeros(len(units), dtype=bool)
    for name, block, q in parsed:
        st = [result.statistics[u][block][q] for u in units]
        vals = np.array([v if q == "roughness" else v["median"] for v in st])
        flags, z, ratio = robust_outliers(np.maximum(vals, tiny), threshold=threshold,
                                          min_ratio=min_ratio)
        at_speed = None
        if speeds is not None:
            corrected = tempo_corrected(np.maximum(vals, tiny), speeds)
            at_speed = corrected / np.median(corrected)
            flags &= at_speed > PAPER_AT_SPEED
        if len(units) < 3:
            flags[:] = False
        flagged |= flags
        for i, u in enumerate(units):
            result.scores[u][name] = {"value": float(vals[i]), "z": float(z[i]),
                                      "ratio": float(ratio[i]), "flag": bool(flags[i])}
            if at_speed is not None:
                result.scores[u][name]["at_speed"] = float(at_speed[i])
    result.flagged = [u for u, f in zip(units, flagged) if f]


def _paper_reasons(result, parsed):
    """``source -> [reason, ...]`` for the units the paper's rule flagged (others empty)."""
    grouped = result.groups is not None
    what = "group" if grouped else "demonstration"
    reasons = {s: [] for s in result.sources}
    for u in result.flagged:
        why = []
        for name, block, q in parsed:
            sc = result.scores[u][name]
            if sc["flag"]:
                label = ("orientation " if block == "orientation" else "") + (
                    q if q == "roughness" else f"median {q}")
                why.append(f"{label} {sc['ratio']:.1f}x the median {what}'s"
                           + (f", {sc['at_speed']:.1f}x at its speed" if "at_speed" in sc
                              else ""))
        for i in result.members(u):
            reasons[result.sources[i]].extend(
                [f"{what} {u}: {w}" if grouped else w for w in why])
    return reasons


def _demo_stats(result):
    """``source -> {block: {quantity: {"median", "p95", "p99"}}}`` per demonstration."""
    stats = {}
    for source, smp in zip(result.sources, result.samples):
        entry = {}
        for block in ("position", "orientation"):
            b = getattr(smp, block)
            if b:
                entry[block] = {q: dict(zip(("median", "p95", "p99"),
                                            map(float, np.percentile(b[q], [50, 95, 99]))))
                                for q in QUANTITIES}
        stats[source] = entry
    return stats


def _glitches(raw, rate, unsmoothed, used, columns):
    """Per demonstration ``(frames, max_offset, ratio, bad)`` for the checks.

    Tracking glitches last a few samples of the tracker, which resampling at a lower
    learning rate can step over; so they are found (:func:`keytraj.preprocessing.
    spike_mask`, a running median over :data:`~keytraj.preprocessing.SPIKE_HALF_WINDOW`
    s) on the recordings resampled at their own rate (``rate``, else
    :func:`keytraj.preprocessing.recording_rate`), and ``bad`` marks the frames at the
    screening rate ``used`` that such a spike frame falls on (less than one recording
    step away): the frames :func:`consistency_checks` interpolates over before
    measuring the motion.  At
    equal rates ``bad`` is the spike mask itself.
    """
    from ..preprocessing import SPIKE_HALF_WINDOW, recording_rate, spike_mask

    native_rate = float(rate) if rate is not None else recording_rate(raw)[0]
    native = unsmoothed
    if native_rate != used:
        native, native_rate = _preprocess(raw, native_rate, None, 0)
    pos, _ = _split_columns(columns)
    half = max(1, round(SPIKE_HALF_WINDOW * native_rate))
    out = []
    for u, x in zip(native, unsmoothed):
        up = u[:, pos]
        if up.shape[0] < 3:
            out.append((0, 0.0, 0.0, None))
            continue
        mask, resid, scale = spike_mask(up, half_window=half)
        bad = None
        if mask.any() and not mask.all():
            k = np.flatnonzero(mask).astype(float)
            j = np.arange(x.shape[0], dtype=float)
            # |j / used - k / native| < 1 / native, in whole multiples of the rates
            bad = np.zeros(x.shape[0], dtype=bool)
            for kk in k:
                bad |= np.abs(j * native_rate - kk * used) < used
            if not bad.any() or bad.all():
                bad = None
        out.append((int(mask.sum()), float(resid[mask].max()) if mask.any() else 0.0,
                    float(resid.max() / scale), bad))
    return out


def _apply_checks(result, raw, rate, data, unsmoothed, dt, threshold, reasons, units,
                  smoothing_window):
    """Run :func:`consistency_checks` and add its findings to ``result`` and ``reasons``."""
    sources = result.sources
    measures, scores, why, spikes = consistency_checks(
        data, unsmoothed, dt, raw[0].columns, units=units, threshold=threshold,
        smoothing_window=smoothing_window,
        glitches=_glitches(raw, rate, unsmoothed, result.rate, raw[0].columns))
    if result.groups is not None:
        why = _group_jerk_tails(result, scores, why, threshold, reasons)
    for i, ws in enumerate(why):
        reasons[sources[i]].extend(ws)
    for i, d in enumerate(measures):
        result.demo_stats[sources[i]]["checks"] = {
            k: d[k] for k in ("path_length", "start", "end", "shape", "jerk_p99_ratio",
                              "spike_frames", "spike_ratio", "max_jump", "jumps", "pause",
                              "pause_s") if k in d}
    result.check_scores = scores
    result.spikes = {sources[i]: n for i, n in enumerate(spikes) if n}
    result.rule["checks"] = [c for c in CHECK_LIMITS if c in scores] + ["spikes"]


def _group_jerk_tails(result, scores, why, threshold, reasons):
    """Judge the jerk tails per group, not per demonstration.

    Motion quality is a property of the demonstrator: the median jerk tail of each
    group goes through the jerk-tail rule, a flagged group's demonstrations get the
    group's reason, and the per-demonstration jerk-tail reasons are dropped from
    ``why``, which is returned.
    """
    sources = result.sources
    for name in ("jerk_tail", "orientation_jerk_tail"):
        if name not in scores:
            continue
        block = "orientation" if name.startswith("orientation") else "position"
        per_demo = np.asarray(scores[name]["values"])
        per_corr = np.asarray(scores[name]["corrected"])
        vals = np.array([float(np.median(per_demo[result.members(u)]))
                         for u in result.units])
        corr = np.array([float(np.median(per_corr[result.members(u)]))
                         for u in result.units])
        flags, z, ratio, at_speed = _jerk_tail_rule(vals, corr, threshold)
        label = "orientation jerk" if block == "orientation" else "jerk"
        for k, u in enumerate(result.units):
            result.scores[u][name] = {"value": float(vals[k]), "z": float(z[k]),
                                      "ratio": float(ratio[k]),
                                      "at_speed": float(at_speed[k]),
                                      "flag": bool(flags[k])}
            if flags[k]:
                if u not in result.flagged:
                    result.flagged.append(u)
                for i in result.members(u):
                    reasons[sources[i]].append(f"group {u}: " + _jerk_reason(
                        label, vals[k], ratio[k], at_speed[k], "group"))
        drop = {"jerk_tail": "jerk p99", "orientation_jerk_tail": "orientation jerk p99"}
        why = [[w for w in ws if not w.startswith(drop[name] + " ")] for ws in why]
    result.flagged = [u for u in result.units if u in result.flagged]
    return why


def _collect_outliers(result, reasons):
    """Set ``outliers``, ``flagged`` per demonstration, and ``reasons``.

    ``outliers`` are every demonstration with a reason other than a glitch, and every
    member of a flagged unit.
    """
    sources = result.sources
    bad = {s for s, why in reasons.items() if why and not _only_glitches(why)}
    bad |= {sources[i] for u in result.flagged for i in result.members(u)}
    result.outliers = [s for s in sources if s in bad]
    if result.groups is None:
        result.flagged = [u for u in result.units if u in bad]
    result.reasons = {s: reasons[s] for s in sources if reasons[s]}


def _only_glitches(why):
    return all(w.startswith(_GLITCH) for w in why)


def group_labels(paths, regex: str, *, strict: bool = True) -> list[str]:
    r"""Group labels from file names: the first capture group of ``regex``.

    Parameters
    ----------
    paths : sequence of str or path-like
        The files (only the final name component is searched, with
        :func:`re.search`).
    regex : str
        A regular expression with at least one capture group, e.g. ``r"_s(\d+)_"``
        for ``panel_s1_d1.csv``.
    strict : bool, default True
        A name that does not match raises ``ValueError`` naming the file (a typo
        in the pattern should not silently make every file its own group).  With
        ``strict=False`` it becomes its own group, labelled by its file name.

    Returns
    -------
    list of str
        One label per path.

    Examples
    --------
    >>> group_labels(["a/panel_s1_d1.csv", "a/panel_s2_d1.csv"], r"_s(\d+)_")
    ['1', '2']
    """
    try:
        pattern = re.compile(regex)
    except (re.error, TypeError) as exc:
        raise ValueError(f"regex should be a valid regular expression, got {regex!r} "
                         f"({exc}).") from None
    if pattern.groups < 1:
        raise ValueError(f"regex should have a capture group, e.g. r'_s(\\d+)_', got "
                         f"{regex!r}.")
    labels = []
    for p in paths:
        name = PurePath(str(p)).name
        mt = pattern.search(name)
        if mt is None or mt.group(1) is None:
            if strict:
                raise ValueError(f"file name {name!r} ({p}) does not match the group "
                                 f"pattern {regex!r}.")
            labels.append(name)
        else:
            labels.append(mt.group(1))
    return labels
