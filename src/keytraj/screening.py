"""Screening of the demonstrators before learning (Section V-A, Figs. 5 and 10).

The paper adds "a preliminary step for evaluation of the demonstrators'
performance": for every subject the speeds, accelerations and jerks of all his
demonstrations are pooled and compared with box plots (Fig. 5).  Subject 4,
whose accelerations and jerks deviate most, is dropped before learning, and the
generalized trajectory is compared with the demonstrations the same way
(Fig. 10).

This module computes those distributions (:func:`motion_statistics`), their
summary statistics and an automatic, documented outlier rule (:func:`screen`),
and groups files by subject from their names (:func:`group_labels`).  The box
plots are :func:`keytraj.report.plotting.plot_screening`.

Beyond the paper, :func:`screen` also runs consistency checks (:data:`CHECKS`)
for what a person sees in the recordings: intermittent jerks, tracking glitches
(:func:`keytraj.preprocessing.spike_mask`, repaired by
:func:`repair_demonstrations`), marker swaps, a different or incomplete path
(DTW on positions, :func:`shape_distances`; path length, start and end), long
pauses and a wrong scale or offset, with one rule (:func:`upper_outliers`) and a
reason in words for every outlier.  :func:`warn_if_paths_differ` is the cheap
path check ``keytraj learn`` runs before fitting.

Conventions
-----------
* Every demonstration is preprocessed exactly as
  :class:`keytraj.learner.TrajectoryLearner` does it (resampling to a uniform
  rate, dropout filling, angle unwrapping, Gaussian smoothing), so that the
  screening sees the data the learner will learn from.
* Derivatives are central finite differences at the uniform rate,
  ``np.gradient(x, dt, axis=0)`` applied once for the velocity, twice for the
  acceleration and three times for the jerk (one-sided differences at the two
  ends).  The *magnitude* is the Euclidean norm over a block of columns.
* Positions (``x, y, z``, or every non-angle column when there is no ``x, y,
  z``) and orientations (``roll, pitch, yaw``) are separate blocks: their units
  differ (mm/s vs rad/s).  The orientation "speed" is the norm of the Euler-angle
  rates, not the angular velocity; it is a consistency measure, not physics.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import Sequence

import numpy as np

from ._validation import KeytrajWarning, check_float, check_int

__all__ = [
    "QUANTITIES",
    "CRITERIA",
    "MotionSamples",
    "ScreeningResult",
    "motion_statistics",
    "derivative_magnitudes",
    "screen",
    "robust_outliers",
    "group_labels",
]

#: The three quantities of Figs. 5 and 10, in order (derivative orders 1, 2, 3).
QUANTITIES = ("speed", "acceleration", "jerk")

#: What the outlier rule can be applied to: the medians of the quantities, and
#: ``roughness = median|jerk| / median|acceleration|`` (1/s), see :func:`screen`.
CRITERIA = QUANTITIES + ("roughness",)

#: The consistency constant of the modified z-score (Iglewicz and Hoaglin, 1993):
#: 0.6745 = Phi^-1(0.75), which makes MAD/0.6745 estimate sigma for normal data.
_MAD_CONSTANT = 0.6745

_POSITION_NAMES = ("x", "y", "z")


@dataclass
class MotionSamples:
    """The speed, acceleration and jerk magnitudes of one demonstration.

    Attributes
    ----------
    label : str
        The source path as given, or ``"demo <m>"`` (1-based) for plain arrays.
    position : dict of str -> ndarray (N,)
        ``{"speed", "acceleration", "jerk"}`` magnitudes of the position block
        (units/s, units/s^2, units/s^3).
    orientation : dict of str -> ndarray (N,) or None
        The same for the roll/pitch/yaw block (rad/s, ...); None without angles.
    position_columns, orientation_columns : tuple of str
        The columns of each block.
    dt : float
        The uniform sampling period (s) the derivatives were taken at.
    """

    label: str
    position: dict
    orientation: dict | None
    position_columns: tuple
    orientation_columns: tuple
    dt: float


def _split_columns(columns: Sequence[str]):
    """Return (position indices, orientation indices) of ``columns``."""
    from .preprocessing import ANGLE_COLUMNS

    names = [c.lower() for c in columns]
    angles = [i for i, c in enumerate(names) if c in ANGLE_COLUMNS]
    xyz = [i for i, c in enumerate(names) if c in _POSITION_NAMES]
    position = xyz if xyz else [i for i in range(len(names)) if i not in angles]
    return np.array(position, dtype=int), np.array(angles, dtype=int)


def derivative_magnitudes(X, dt: float) -> dict:
    """Speed, acceleration and jerk magnitudes of a uniformly sampled block.

    Parameters
    ----------
    X : array-like, shape (N, d)
        Samples at the uniform period ``dt``; N >= 2.
    dt : float
        Sampling period (s), > 0.

    Returns
    -------
    dict of str -> ndarray (N,)
        ``||d^k X / dt^k||`` for k = 1, 2, 3 under the keys of :data:`QUANTITIES`,
        with the derivatives from repeated :func:`numpy.gradient` (central
        differences inside, one-sided at the ends).

    Examples
    --------
    >>> out = derivative_magnitudes(np.arange(5.0)[:, None] ** 2, 1.0)
    >>> float(out["acceleration"][2])  # d2/dt2 of t**2 at an interior sample
    2.0
    """
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2 or X.shape[0] < 2:
        raise ValueError(f"X should be a 2-D array with at least 2 rows, got shape {X.shape}.")
    dt = check_float(dt, "dt", min_value=0.0, min_inclusive=False)
    out = {}
    d = X
    for name in QUANTITIES:
        d = np.gradient(d, dt, axis=0)
        out[name] = np.sqrt(np.sum(d * d, axis=1))
    return out


def _preprocess(raw, rate, smoothing_window):
    """The learner's step 1: uniform, filled, unwrapped, smoothed; returns (demos, dt)."""
    from .preprocessing import preprocess_demonstrations

    if rate is not None:
        rate = check_float(rate, "rate", min_value=0.0, min_inclusive=False)
    demos, rate = preprocess_demonstrations(raw, rate=rate, smoothing_window=smoothing_window)
    return demos, 1.0 / rate


def _as_raw(demos, times, columns, rate):
    from .preprocessing import as_demonstration_arrays

    return as_demonstration_arrays(demos, times=times, columns=columns,
                                   rate=100.0 if rate is None else rate)


def motion_statistics(demos, *, times=None, columns=None, rate=None,
                      smoothing_window: int = 10) -> list[MotionSamples]:
    """Speed, acceleration and jerk magnitudes of every demonstration (Fig. 5).

    Parameters
    ----------
    demos : list
        :class:`keytraj.io.Demonstration` objects or (N_m, D) arrays (at least 2),
        as accepted by :class:`keytraj.learner.TrajectoryLearner`.
    times : list of array-like, optional
        Time stamps (s) of plain arrays; default ``k / rate``.
    columns : sequence of str, optional
        Column names of plain arrays; default ``x0, x1, ...`` (all positions).
    rate : float, optional
        The uniform rate (Hz) to resample to; default the median rate of the
        recordings, as the learner does.
    smoothing_window : int, default 10
        Gaussian smoothing window (samples), as the learner's; 0 or 1 disables it.

    Returns
    -------
    list of MotionSamples
        One per demonstration, in order.
    """
    smoothing_window = check_int(smoothing_window, "smoothing_window", min_value=0)
    raw = _as_raw(demos, times, columns, rate)
    data, dt = _preprocess(raw, rate, smoothing_window)
    return _samples(raw, data, dt)


def _samples(raw, data, dt) -> list[MotionSamples]:
    """MotionSamples of preprocessed ``data`` (list of (N_m, D)) at period ``dt``."""
    cols = raw[0].columns
    pos, ang = _split_columns(cols)
    out = []
    for m, (r, x) in enumerate(zip(raw, data)):
        if x.shape[0] < 2:
            raise ValueError(f"demonstrations[{m}] should have at least 2 samples after "
                             f"resampling, got {x.shape[0]}.")
        label = str(r.source) if r.source is not None else f"demo {m + 1}"
        out.append(MotionSamples(
            label=label,
            position=derivative_magnitudes(x[:, pos], dt) if pos.size else {},
            orientation=derivative_magnitudes(x[:, ang], dt) if ang.size else None,
            position_columns=tuple(cols[i] for i in pos),
            orientation_columns=tuple(cols[i] for i in ang),
            dt=dt,
        ))
    return out


def _summary(values: np.ndarray) -> dict:
    p1, q1, med, q3, p95, p99 = np.percentile(values, [1, 25, 50, 75, 95, 99])
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "p95": float(p95),
            "max": float(values.max()), "n": int(values.size), "p1": float(p1),
            "p99": float(p99)}


def _positive_values(values) -> np.ndarray:
    """``values`` as a float array, checked: 1-D, not empty, finite and > 0."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0:
        raise ValueError(f"values should be a non-empty 1-D array, got shape {v.shape}.")
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"values should be finite and > 0, got {v.tolist()}.")
    return v


def robust_outliers(values, *, threshold: float = 3.5, min_ratio: float = 1.5):
    """Flag values far above the others on a log scale (the screening rule).

    With ``l = log(values)``, ``med = median(l)`` and ``MAD = median(|l - med|)``,
    the modified z-score (Iglewicz and Hoaglin) is

    .. math:: z = 0.6745 \\, (l - med) / MAD,

    and a value is an outlier when ``z > threshold`` **and**
    ``values / exp(med) > min_ratio``.  Only the upper side is flagged: a
    demonstrator who is jerkier than the others is inconsistent (and may exceed
    the robot's limits, Section V-A); a smoother one is not.  The ratio guard
    keeps a tiny MAD (two or three almost identical subjects) from flagging a
    subject that is only a few per cent above the others; with MAD = 0 the
    z-score is infinite for any value above the median and the ratio alone
    decides.

    Parameters
    ----------
    values : array-like, shape (K,)
        Positive statistics, one per demonstration or group; K >= 3 to flag
        anything (with 2 values both z-scores are +-0.6745).
    threshold : float, default 3.5
        The modified z-score above which a value is an outlier.
    min_ratio : float, default 1.5
        How many times the median a value must also be.

    Returns
    -------
    flags : ndarray (K,) bool
    z : ndarray (K,)
    ratio : ndarray (K,)
        ``values / exp(median(log values))``.
    """
    v = _positive_values(values)
    threshold = check_float(threshold, "threshold", min_value=0.0)
    min_ratio = check_float(min_ratio, "min_ratio", min_value=1.0)
    lv = np.log(v)
    med = float(np.median(lv))
    dev = lv - med
    mad = float(np.median(np.abs(dev)))
    if mad > 0:
        z = _MAD_CONSTANT * dev / mad
    else:
        z = np.where(dev > 0, np.inf, np.where(dev < 0, -np.inf, 0.0))
    ratio = np.exp(dev)
    flags = (z > threshold) & (ratio > min_ratio)
    return flags, z, ratio


@dataclass
class ScreeningResult:
    """The outcome of :func:`screen`.

    Attributes
    ----------
    samples : list of MotionSamples
        Per demonstration, in input order.
    sources : list of str
        The demonstrations' labels (source paths as given, or ``"demo <m>"``).
    groups : list of str or None
        The group label of every demonstration, None when screened per demo.
    units : list of str
        The screened units, in order: the group labels (first-appearance order),
        or the sources.
    statistics : dict
        ``unit -> {"n_demos", "position": {quantity: summary}, "orientation": ...}``,
        each summary ``{"median", "q1", "q3", "p95", "max", "n"}`` of the pooled
        samples of the unit.
    scores : dict
        ``unit -> {criterion: {"value", "z", "ratio", "flag"}}`` for every
        criterion of the outlier rule.
    flagged : list of str
        The units flagged as inconsistent.
    outliers : list of str
        The sources of every flagged demonstration (all demos of a flagged group).
    rule : dict
        The rule's parameters (criteria, threshold, min_ratio, checks).
    reasons : dict
        ``source -> [reason, ...]`` for every outlier, in words (e.g.
        ``"jerk p99 4.8x the median demonstration's"``), and for demonstrations
        with repairable tracking glitches.
    demo_stats : dict
        ``source -> {"position": {quantity: {"median", "p95", "p99"}},
        "orientation": ..., "checks": {measure: value}}`` per demonstration.
    check_scores : dict
        ``check -> {"values", "z", "ratio", "flags"}`` of :func:`consistency_checks`.
    spikes : dict
        ``source -> number of spike frames`` for demonstrations with tracking glitches.
    """

    samples: list
    sources: list
    groups: list | None
    units: list
    statistics: dict
    scores: dict
    flagged: list
    outliers: list
    rule: dict = field(default_factory=dict)
    reasons: dict = field(default_factory=dict)
    demo_stats: dict = field(default_factory=dict)
    check_scores: dict = field(default_factory=dict)
    spikes: dict = field(default_factory=dict)

    def members(self, unit) -> list[int]:
        """Indices of the demonstrations in ``unit``."""
        if self.groups is None:
            return [i for i, s in enumerate(self.sources) if s == unit]
        return [i for i, g in enumerate(self.groups) if g == unit]

    def pooled(self, unit, quantity: str, block: str = "position") -> np.ndarray:
        """All samples of ``quantity`` (see :data:`QUANTITIES`) of ``unit``, concatenated."""
        parts = []
        for i in self.members(unit):
            b = getattr(self.samples[i], block)
            if b:
                parts.append(b[quantity])
        return np.concatenate(parts) if parts else np.empty(0)

    def kept(self) -> list[int]:
        """Indices of the demonstrations that were not flagged."""
        bad = set(self.outliers)
        return [i for i, s in enumerate(self.sources) if s not in bad]

    def to_dict(self) -> dict:
        """JSON-ready ``{"outliers": [...], "statistics": {...}, ...}``."""
        def clean(x):
            if isinstance(x, dict):
                return {str(k): clean(v) for k, v in x.items()}
            if isinstance(x, (list, tuple)):
                return [clean(v) for v in x]
            if isinstance(x, (np.floating, float)):
                x = float(x)
                return x if np.isfinite(x) else (None if np.isnan(x) else
                                                 ("inf" if x > 0 else "-inf"))
            if isinstance(x, (np.integer,)):
                return int(x)
            if isinstance(x, np.bool_):
                return bool(x)
            return x

        return clean({
            "outliers": list(self.outliers),
            "reasons": {k: list(v) for k, v in self.reasons.items()},
            "stats": self.demo_stats,
            "spikes": dict(self.spikes),
            "checks": self.check_scores,
            "flagged": list(self.flagged),
            "grouped": self.groups is not None,
            "groups": None if self.groups is None else dict(zip(self.sources, self.groups)),
            "statistics": self.statistics,
            "scores": self.scores,
            "rule": self.rule,
        })

    def format_table(self) -> str:
        """A fixed-width text table: one row per unit, medians and p95 of |a| and |j|."""
        head = ["unit", "demos", "speed med", "acc med", "acc p95", "jerk med", "jerk p95",
                "jerk p99", "rough"]
        crit = list(self.rule.get("criteria", ()))
        short = {"speed": "spd", "acceleration": "acc", "jerk": "jerk",
                 "roughness": "rough"}
        head += [("z ori " if c.startswith("orientation.") else "z ")
                 + short[c.rpartition(".")[2]] for c in crit] + ["flag"]
        rows = []
        for u in self.units:
            st = self.statistics[u]["position"]
            row = [str(u), str(self.statistics[u]["n_demos"])]
            for q, k in (("speed", "median"), ("acceleration", "median"),
                         ("acceleration", "p95"), ("jerk", "median"), ("jerk", "p95"),
                         ("jerk", "p99")):
                row.append(f"{st[q][k]:.4g}" if q in st else "-")
            row.append(f"{st['roughness']:.3g}" if "roughness" in st else "-")
            for c in crit:
                z = self.scores[u][c]["z"]
                row.append("inf" if np.isinf(z) else f"{z:.2f}")
            row.append("OUTLIER" if u in self.flagged else "")
            rows.append(row)
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        fmt = lambda r: "  ".join(  # noqa: E731
            c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
        lines = [fmt(head), fmt(["-" * w for w in widths])] + [fmt(r) for r in rows]
        lines.append(f"rule: {', '.join(crit)}: modified z-score of the log > "
                     f"{self.rule.get('threshold')} and > {self.rule.get('min_ratio')} x the "
                     f"median unit (medians in unit/s^k; rough = med|j| / med|a|, 1/s)")
        if self.rule.get("checks"):
            lines.append("checks: " + ", ".join(self.rule["checks"]) + ": one-sided robust "
                         "z-score of the log vs the lower median > "
                         f"{self.rule.get('threshold')} and a minimum ratio per check "
                         "(keytraj.screening.CHECK_LIMITS)")
        if self.outliers:
            lines.append("outliers: " + ", ".join(self.outliers))
        else:
            lines.append("outliers: none")
        for src, why in self.reasons.items():
            lines.append(f"  {src}: " + "; ".join(why))
        return "\n".join(lines)


def screen(demos, *, groups=None, times=None, columns=None, rate=None,
           smoothing_window: int = 10, criteria=("jerk", "roughness"),
           threshold: float = 3.5, min_ratio: float | None = None,
           checks: bool = True) -> ScreeningResult:
    """Screen the demonstrations (or demonstrators) for inconsistency (Section V-A).

    For every unit (a demonstration, or a group of them when ``groups`` is
    given) the samples of all its demonstrations are pooled, as the paper pools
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

    Why the default, median jerk *or* roughness: the paper drops the subject
    whose accelerations and jerks "have the greatest deviations", but also
    notes that the kept subjects' speeds "varied significantly".  Traversing a
    path c times faster multiplies the motion's |a| by c^2 and |j| by c^3,
    while tremor does not scale, so neither quantity alone is tempo-robust.  On
    the synthetic panel data (8 seeds x duration scales 0.3, 0.6, 1.0, per
    group and per demo): at natural durations (scale 0.6-1.0, where tremor
    dominates) the median jerk separates the jerky subject by >= 4.5x while the
    others stay within 1.4x, but for fast, short demonstrations (scale 0.3) the
    kept subjects' jerks differ by up to 2x through tempo alone and the jerky
    one is missed; roughness separates it there (>= 1.9x vs <= 1.4x) but not
    at full length.  Flagging on either gives the exact answer in 91 of the 96
    configurations (with and without a jerky subject); the misses are one seed
    where a normal subject (fast at scale 0.3, tremulous at 0.6) is flagged
    although no jerky subject is present, and one full-length per-demo case
    where the jerky demos stay below z = 3.5.  ``"acceleration"`` (weakest
    separation) and ``"orientation.jerk"`` remain available.

    Per demonstration (no ``groups``, at least 4 demonstrations, ``checks``)
    a flagged value must also be :data:`PAPER_AT_SPEED` (2) times what the
    demonstrations *at the same speed* show: divided by what a log-log
    repeated-median fit on the mean speed predicts (:func:`tempo_corrected`).
    Subjects 2x faster than the others are then not flagged (with the raw
    medians alone the fastest subject of a clean set reaches 1.7-2.1x, see
    ``benchmarks/screening.py``).  Per group the paper's rule is kept exactly
    as above.

    The consistency checks (``checks=True``, issue 9) look for what a person
    sees in the box plots and in the paths, per demonstration:
    :data:`CHECKS`, each a positive, dimensionless value compared across the
    demonstrations by :func:`upper_outliers` (logs, lower median, one-sided
    MAD, a minimum ratio per check from :data:`CHECK_LIMITS`):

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
    ``result.reasons``.

    Why the robust statistics: logs make the scale multiplicative (twice as
    rough is as far above as half as rough is below); the median and MAD of 3
    or 4 units with one far value are set by the other ones, so the outlier
    cannot mask itself.  With 3 or 4 units the MAD can be tiny (two nearly equal
    subjects) and the z-score then flags ordinary spread; the ``min_ratio``
    guard requires a real, 50% difference as well.  Only the upper side is
    flagged (a smoother demonstrator is not inconsistent in the sense of the
    paper).  With fewer than 3 units nothing can be flagged and a
    :class:`KeytrajWarning` says so.

    Parameters
    ----------
    demos : list
        Demonstrations, as for :func:`motion_statistics`.
    groups : sequence of hashable, optional
        One label per demonstration (e.g. from :func:`group_labels`); flagged
        groups have all their demonstrations listed as outliers.
    times, columns, rate, smoothing_window
        See :func:`motion_statistics`.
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
    smoothing_window = check_int(smoothing_window, "smoothing_window", min_value=0)
    raw = _as_raw(demos, times, columns, rate)
    from .preprocessing import gaussian_smooth

    unsmoothed, dt = _preprocess(raw, rate, 0)
    data = [gaussian_smooth(x, smoothing_window) for x in unsmoothed]  # the learner's order
    samples = _samples(raw, data, dt)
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
                                                "min_ratio": min_ratio})
    for u in units:
        entry = {"n_demos": len(result.members(u))}
        for block in ("position", "orientation"):
            if getattr(samples[0], block):
                entry[block] = {q: _summary(result.pooled(u, q, block)) for q in QUANTITIES}
                entry[block]["roughness"] = (entry[block]["jerk"]["median"]
                                             / max(entry[block]["acceleration"]["median"],
                                                   np.finfo(float).tiny))
        result.statistics[u] = entry
    tiny = np.finfo(float).tiny
    flagged = np.zeros(len(units), dtype=bool)
    if len(units) < 3:
        warnings.warn(f"screening needs at least 3 demonstrations or groups to flag "
                      f"outliers, got {len(units)}; nothing was flagged.", KeytrajWarning,
                      stacklevel=2)
    speeds = None
    if groups is None and checks and len(units) >= 4:
        # per demonstration: compare with demonstrations at the same speed (tempo)
        speeds = np.array([max(float(np.mean(smp.position["speed"])), tiny)
                           if smp.position else 1.0 for smp in samples])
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
    what = "group" if groups is not None else "demonstration"
    reasons = {s: [] for s in sources}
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
            reasons[sources[i]].extend(
                [w if groups is None else f"{what} {u}: {w}" for w in why])
    if checks:
        try:
            length_units = getattr(demos[0], "units", None)
        except (TypeError, IndexError, KeyError):
            length_units = None
        _apply_checks(result, raw, data, unsmoothed, dt, threshold, reasons, length_units,
                      smoothing_window)
    bad = {s for s, why in reasons.items() if why and not _only_spikes(why)}
    bad |= {sources[i] for u in result.flagged for i in result.members(u)}
    result.outliers = [s for s in sources if s in bad]
    if groups is None:
        result.flagged = [u for u in units if u in bad]
    result.reasons = {s: reasons[s] for s in sources if reasons[s]}
    return result


_GLITCH = "tracking glitch:"

#: Per demonstration, a value flagged by the paper's rule must also be this many
#: times the median of the values at the same speed (see :func:`screen`).
PAPER_AT_SPEED = 2.0


def _only_spikes(why):
    return all(w.startswith(_GLITCH) for w in why)


def _apply_checks(result, raw, data, unsmoothed, dt, threshold, reasons, units,
                  smoothing_window):
    """Run :func:`consistency_checks` and add its findings to ``result`` and ``reasons``."""
    sources = result.sources
    stats = {}
    for i, smp in enumerate(result.samples):
        entry = {}
        for block in ("position", "orientation"):
            b = getattr(smp, block)
            if b:
                entry[block] = {q: dict(zip(("median", "p95", "p99"),
                                            map(float, np.percentile(b[q], [50, 95, 99]))))
                                for q in QUANTITIES}
        stats[sources[i]] = entry
    result.demo_stats = stats
    if len(sources) < 3:
        return
    measures, scores, why, spikes = consistency_checks(data, unsmoothed, dt, raw[0].columns,
                                                       units=units, threshold=threshold,
                                                       smoothing_window=smoothing_window)
    if result.groups is not None:
        # motion quality is a property of the demonstrator: judge the jerk tails per group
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


def group_labels(paths, regex: str, *, strict: bool = True) -> list[str]:
    """Group labels from file names: the first capture group of ``regex``.

    Parameters
    ----------
    paths : sequence of str or path-like
        The files (only the final name component is searched, with
        :func:`re.search`).
    regex : str
        A regular expression with at least one capture group, e.g. ``r"_s(\\d+)_"``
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
    >>> group_labels(["a/panel_s1_d1.csv", "a/panel_s2_d1.csv"], r"_s(\\d+)_")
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


# =============================================================================
# Consistency checks (issue 9): what a person sees in the box plots and paths.
# =============================================================================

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

_SHAPE_POINTS = 100          # samples per demonstration for the DTW shape distance
_STILL_FRACTION = 0.1        # "still": speed below this fraction of the p95 speed


def upper_outliers(values, *, min_ratio: float, threshold: float = 3.5, floor=None):
    """The consistency rule: flag values far above the consistent majority.

    With ``l = log(values)`` sorted, ``h = ceil(K / 2)`` and the reference
    ``ref = l_(h)`` (the lower median), the spread is the one-sided MAD of the
    lower half, ``s = median(ref - l_(1..h)) / 0.6745`` (for normal data it
    estimates sigma, as the ordinary MAD does), and

    .. math:: z = (l - ref) / s, \\qquad ratio = \\exp(l - ref).

    A value is flagged when ``z > threshold`` and ``ratio > min_ratio`` and
    ``value > floor``.  Only the upper half sets the reference and the spread, so
    up to half of the units can be bad (e.g. 6 of the 12 peg recordings) without
    masking themselves, and only large values are bad by construction of the
    statistics.  ``s = 0`` makes ``z`` infinite above the reference, and the
    ratio and the floor then decide.

    Parameters
    ----------
    values : array-like (K,)
        Finite, > 0.
    min_ratio : float
        >= 1.
    threshold : float, default 3.5
    floor : float, optional
        Absolute lower limit of a flagged value.

    Returns
    -------
    flags : ndarray (K,) bool
    z : ndarray (K,)
    ratio : ndarray (K,)
        ``values / exp(ref)``: "how many times the median unit".

    Examples
    --------
    >>> flags, z, ratio = upper_outliers([1.0, 1.1, 0.9, 1.05, 5.0], min_ratio=2.0)
    >>> flags.tolist(), round(float(ratio[-1]), 2)
    ([False, False, False, False, True], 4.76)
    """
    v = _positive_values(values)
    min_ratio = check_float(min_ratio, "min_ratio", min_value=1.0)
    threshold = check_float(threshold, "threshold", min_value=0.0)
    lv = np.log(v)
    srt = np.sort(lv)
    h = (lv.size + 1) // 2
    ref = float(srt[h - 1])
    s = float(np.median(ref - srt[:h])) / _MAD_CONSTANT
    dev = lv - ref
    if s > 0:
        z = dev / s
    else:
        z = np.where(dev > 0, np.inf, np.where(dev < 0, -np.inf, 0.0))
    ratio = np.exp(dev)
    flags = (z > threshold) & (ratio > min_ratio)
    if floor is not None:
        flags &= v > floor
    if lv.size < 3:
        flags[:] = False
    return flags, z, ratio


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
    from .dtw import dtw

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
    if units == "m":
        return f"{value * 1000:.0f} mm" if abs(value) < 1 else f"{value:.2f} m"
    if units == "mm":
        return f"{value:.0f} mm"
    return f"{value:.3g} (position units)"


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


def tempo_corrected(values, speeds) -> np.ndarray:
    """``values`` divided by what the demonstrations' speeds predict (log-log Theil-Sen).

    A faster demonstration of the same motion has a heavier jerk tail (the
    motion's jerk grows as speed cubed, the tremor's does not), so the jerk tail
    is compared with what the other demonstrations show *at the same speed*:
    ``log v`` is regressed on ``log speed`` with :func:`scipy.stats.siegelslopes`
    (Siegel's repeated medians: robust to up to half of the points being bad)
    and the residual factor is returned.  With fewer
    than 4 values, or equal speeds, ``values / median(values)``.

    Parameters
    ----------
    values, speeds : array-like (M,)
        Positive.

    Returns
    -------
    ndarray (M,)
        ``exp(log v - (a + b log speed))``.
    """
    from scipy.stats import siegelslopes

    lv = np.log(np.asarray(values, dtype=float))
    ls = np.log(np.asarray(speeds, dtype=float))
    if lv.size < 4 or np.ptp(ls) == 0:
        return np.exp(lv - np.median(lv))
    slope, intercept = siegelslopes(lv, ls)[:2]
    return np.exp(lv - (intercept + slope * ls))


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


def _demo_measures(smoothed, raw_uniform, dt, pos, ang, smoothing_window):
    """Per-demonstration motion, spike, jump and pause measures.

    Spikes are found on the unsmoothed samples first; a demonstration with
    spikes has its motion measures taken after interpolating over them (and
    smoothing again), so that a glitch counts as a glitch only.
    """
    from .preprocessing import SPIKE_HALF_WINDOW, _interpolate_rows, gaussian_smooth, spike_mask

    out = []
    half = max(1, int(round(SPIKE_HALF_WINDOW / dt)))
    for x, u in zip(smoothed, raw_uniform):
        up = u[:, pos]
        if up.shape[0] >= 3:
            mask, resid, scale = spike_mask(up, half_window=half)
        else:
            mask, resid, scale = np.zeros(up.shape[0], bool), np.zeros(up.shape[0]), 1.0
        frames = np.arange(up.shape[0], dtype=float)
        if mask.any() and not mask.all():
            x = gaussian_smooth(_interpolate_rows(frames, u, mask), smoothing_window)
        p = x[:, pos]
        m = derivative_magnitudes(p, dt)
        d = {"jerk_p99_ratio": _tail(m["jerk"]), "path_length": _path_length(p),
             "mean_speed": float(np.mean(m["speed"]))}
        d["jerk_tail"] = d["jerk_p99_ratio"]
        if ang.size:
            mo = derivative_magnitudes(x[:, ang], dt)
            d["ori_jerk_p99_ratio"] = d["orientation_jerk_tail"] = _tail(mo["jerk"])
        d["spike_frames"] = int(mask.sum())
        d["spike_max"] = float(resid[mask].max()) if mask.any() else 0.0
        d["spike_ratio"] = float(resid.max() / scale) if resid.size else 0.0
        # jumps on the path with its spikes taken out
        clean = _interpolate_rows(frames, up, mask) if mask.any() and not mask.all() else up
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
                       threshold: float = 3.5, smoothing_window: int = 10):
    """Apply :func:`upper_outliers` to every check of :data:`CHECKS`, per demonstration.

    Parameters
    ----------
    smoothed : list of ndarray (N_m, D)
        The learner's preprocessed demonstrations (uniform, filled, smoothed).
    raw_uniform : list of ndarray (N_m, D)
        The same without smoothing (spikes are found there).
    dt : float
        Their sampling period (s).
    columns : sequence of str
    units : str, optional
        "mm" or "m", for the reasons' lengths.
    threshold : float, default 3.5
    smoothing_window : int, default 10
        The window ``smoothed`` was made with (to smooth again after a repair).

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
    measures = _demo_measures(smoothed, raw_uniform, dt, pos, ang, smoothing_window)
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
            reasons[i].insert(0, f"tracking glitch: {d['spike_frames']} frames up to "
                                 f"{_fmt_length(d['spike_max'], units)} off the path "
                                 "(repairable: learn --repair-spikes)")
    for i, d in enumerate(measures):
        d.update({k: float(paths[k][i]) for k in ("start", "end", "shape")})
    return measures, scores, reasons, [d["spike_frames"] for d in measures]


def shared_path_check(demos, *, n_points: int = _SHAPE_POINTS) -> list[tuple[str, str]]:
    """Which demonstrations do not follow the others' path (cheap; used before learning).

    Positions only (``x, y, z`` or the non-angle columns), every demonstration
    sampled at ``n_points`` instants (rows with NaN dropped), then the
    ``shape``, ``start`` and ``end`` checks of :data:`CHECKS` with the rule of
    :func:`upper_outliers`.  No resampling or smoothing: a few milliseconds for
    a dozen demonstrations.

    Parameters
    ----------
    demos : list of Demonstration or (N_m, D) arrays
    n_points : int, default 100

    Returns
    -------
    list of (str, str)
        ``(source or "demo <m>", reason)`` of every inconsistent demonstration.
    """
    raw = _as_raw(demos, None, None, None)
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
    units = getattr(demos[0], "units", None)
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


def warn_if_paths_differ(demos) -> list[str]:
    """Warn in one line when the demonstrations do not share one path.

    Calls :func:`shared_path_check`; learning from demonstrations of different
    paths averages them into a path none of them follows.

    Returns
    -------
    list of str
        The inconsistent demonstrations' labels (empty: no warning).
    """
    bad = shared_path_check(demos)
    if bad:
        names = ", ".join(PurePath(s).name for s, _ in bad)
        warnings.warn(f"the demonstrations do not share one path: {len(bad)} of {len(demos)} "
                      f"({names}) start, end or run elsewhere than the others; their average "
                      "follows none of them (keytraj screen gives the reasons; learn "
                      "--drop-outliers drops them)", KeytrajWarning, stacklevel=2)
    return [s for s, _ in bad]


def repair_demonstrations(demos, *, threshold=None, warn: bool = True):
    """Interpolate over the tracking glitches of every demonstration (``learn --repair-spikes``).

    Each demonstration is repaired on its own samples by
    :func:`keytraj.preprocessing.repair_spikes` on its position columns, with a
    running median of ``2 h + 1`` samples, ``h = round(SPIKE_HALF_WINDOW * rate)``
    (at least 1) at the file's median sampling rate: excursions of up to about
    40 ms are glitches.  The rest of the demonstration is kept as recorded.

    Parameters
    ----------
    demos : list of Demonstration (or anything with ``time``, ``data``, ``columns``)
    threshold : float, optional
        Default :data:`keytraj.preprocessing.SPIKE_THRESHOLD`.
    warn : bool, default True
        Emit one :class:`KeytrajWarning` naming the repaired files and frames.

    Returns
    -------
    list
        The demonstrations, repaired ones replaced by copies (same type).
    """
    from dataclasses import is_dataclass, replace

    from .preprocessing import SPIKE_HALF_WINDOW, SPIKE_THRESHOLD, repair_spikes

    threshold = SPIKE_THRESHOLD if threshold is None else threshold
    out, notes = [], []
    for m, d in enumerate(demos):
        t = np.asarray(d.time, dtype=float)
        x = np.asarray(d.data, dtype=float)
        pos, _ = _split_columns(d.columns)
        steps = np.diff(t[np.isfinite(t)])
        steps = steps[steps > 0]
        if x.shape[0] < 3 or not pos.size or not steps.size:
            out.append(d)
            continue
        half = max(1, int(round(SPIKE_HALF_WINDOW / float(np.median(steps)))))
        _, ang = _split_columns(d.columns)
        finite = np.all(np.isfinite(x), axis=1)
        work = x.copy()
        for j in ang:   # interpolate angles on their continuous branch, then wrap back
            work[finite, j] = np.unwrap(x[finite, j])
        fixed, rows = repair_spikes(t, work, pos, half_window=half, threshold=threshold)
        if ang.size:
            fixed[:, ang] = np.where(rows[:, None], np.angle(np.exp(1j * fixed[:, ang])),
                                     x[:, ang])
        if rows.any():
            name = getattr(d, "source", None) or f"demo {m + 1}"
            notes.append(f"{PurePath(str(name)).name} ({int(rows.sum())} frames)")
            d = replace(d, data=fixed) if is_dataclass(d) else fixed
        out.append(d)
    if notes and warn:
        warnings.warn("repaired tracking glitches by linear interpolation: "
                      + ", ".join(notes), KeytrajWarning, stacklevel=2)
    return out


__all__ += ["repair_demonstrations", "tempo_corrected"]
__all__ += ["CHECKS", "CHECK_LIMITS", "upper_outliers", "shape_distances", "path_measures",
            "consistency_checks", "shared_path_check", "warn_if_paths_differ"]
